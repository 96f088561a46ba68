//! A triangle light (or each half of a parallelogram light) seen from a shading point as a
//! spherical triangle: its solid angle, and directions uniform within it (Arvo 1995, in the form of pbrt-v4's `SampleSphericalTriangle`,
//! with the solid angle by Van Oosterom and Strackee's formula and the corner angle's sine and
//! cosine from the triple product: one atan2 and one sin_cos instead of four inverse and direct
//! trigonometric calls). Sampling by solid angle removes the 1/d² and cosine variance that area
//! sampling has near a large light. Twin: `glsl/lights/spherical.glsl`, operation for operation.

use glam::{Vec2, Vec3};

use super::spherical_rectangle::{is_rectangle, spherical_rectangle, SphericalRectangle};

/// Sampling by solid angle only where the triangle looks large from the shading point: its area
/// over the squared distance to its centroid (about its solid angle when it faces the point) above
/// this. Below it area sampling is nearly as good (the 1/d² and cosine vary little over the
/// triangle) and cheaper. Measured on the Cornell box (direct light, 16 spp, CPU twin): at 0.05
/// relMSE 1.08× lower for 12% more time; at 0.15 no gain left.
pub const MIN_SPHERICAL_SIZE: f32 = 0.05;
/// Above this solid angle (steradians) the triangle nearly fills the hemisphere and the corner
/// angles degenerate (pbrt-v4's bound); below `MIN_SPHERICAL_AREA` α + β + γ − π would have lost
/// its digits in f32.
pub const MAX_SPHERICAL_AREA: f32 = 6.22;
pub const MIN_SPHERICAL_AREA: f32 = 3e-4;

/// The triangle's corners as unit directions from the shading point, the sine and cosine of its
/// angle at the first corner, and its solid angle.
pub struct SphericalTriangle {
    a: Vec3,
    b: Vec3,
    c: Vec3,
    sin_alpha: f32,
    cos_alpha: f32,
    pub area: f32,
}

/// atan2(y, x) for y ≥ 0, from additions, multiplications and one division that the GLSL twin
/// repeats exactly: GLSL's `atan` and `sin` / `cos` may be as loose as 2^-11 (Vulkan's bound; with
/// them the twins' images differed beyond 10^-4 in a fifth of the textured scene's pixels). Octant reduction to
/// |t| ≤ tan(π/8) and atan's series through t^15 (error below 3·10^-8 before the octant's
/// offset is added).
pub fn atan2_upper(y: f32, x: f32) -> f32 {
    let (ax, swap) = (x.abs(), y > x.abs());
    let t = if swap {
        x.abs() / y
    } else if ax > 0.0 {
        y / ax
    } else {
        0.0
    };
    // tan(π/8): beyond it, atan(t) = π/4 + atan((t − 1) / (t + 1)).
    let (t, offset) = if t > 0.414_213_57 { ((t - 1.0) / (t + 1.0), std::f32::consts::FRAC_PI_4) } else { (t, 0.0) };
    let t2 = t * t;
    let series = 1.0 / 15.0;
    let series = 1.0 / 13.0 - t2 * series;
    let series = 1.0 / 11.0 - t2 * series;
    let series = 1.0 / 9.0 - t2 * series;
    let series = 1.0 / 7.0 - t2 * series;
    let series = 1.0 / 5.0 - t2 * series;
    let series = 1.0 / 3.0 - t2 * series;
    let series = 1.0 - t2 * series;
    let r = offset + t * series;
    let r = if swap { std::f32::consts::FRAC_PI_2 - r } else { r };
    if x < 0.0 {
        std::f32::consts::PI - r
    } else {
        r
    }
}

/// sin and cos of θ in [0, 2π) by the same rule (quadrant reduction to |r| ≤ π/4, Taylor series
/// through r^9 and r^10: error below 10^-7).
pub fn sin_cos(theta: f32) -> (f32, f32) {
    let k = (theta * std::f32::consts::FRAC_2_PI + 0.5).floor();
    let r = theta - k * std::f32::consts::FRAC_PI_2;
    let r2 = r * r;
    let s = r * (1.0 - r2 / 6.0 * (1.0 - r2 / 20.0 * (1.0 - r2 / 42.0 * (1.0 - r2 / 72.0))));
    let c = 1.0 - r2 / 2.0 * (1.0 - r2 / 12.0 * (1.0 - r2 / 30.0 * (1.0 - r2 / 56.0 * (1.0 - r2 / 90.0))));
    match (k as i32) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// `v` without its component along unit `w`, normalised.
fn orthonormal_part(v: Vec3, w: Vec3) -> Vec3 {
    (v - v.dot(w) * w).normalize()
}

/// The spherical triangle that `corners` subtend at `p` when sampling by solid angle pays and is
/// well conditioned (`MIN_SPHERICAL_SIZE`, `MIN_SPHERICAL_AREA` .. `MAX_SPHERICAL_AREA`); None
/// where the light is to be sampled by area. NEE and the MIS weight of a BSDF ray that hits the
/// light both decide here, so they always agree on the pdf.
pub fn spherical_triangle(corners: [Vec3; 3], p: Vec3) -> Option<SphericalTriangle> {
    let (e1, e2) = (corners[1] - corners[0], corners[2] - corners[0]);
    let centroid = (corners[0] + corners[1] + corners[2]) * (1.0 / 3.0);
    if 0.5 * e1.cross(e2).length() < MIN_SPHERICAL_SIZE * centroid.distance_squared(p) {
        return None;
    }
    let [a, b, c] = corners.map(|v| (v - p).normalize_or_zero());
    let triple = a.dot(b.cross(c)).abs();
    let area = 2.0 * atan2_upper(triple, 1.0 + a.dot(b) + b.dot(c) + c.dot(a));
    if !(area > MIN_SPHERICAL_AREA && area < MAX_SPHERICAL_AREA) {
        return None;
    }
    // The angle at a, between the arcs to b and to c.
    let (n_ab, n_ac) = (a.cross(b), a.cross(c));
    let lengths = n_ab.length() * n_ac.length();
    if lengths <= 0.0 || lengths.is_nan() {
        return None;
    }
    let cos_alpha = (n_ab.dot(n_ac) / lengths).clamp(-1.0, 1.0);
    let sin_alpha = (triple / lengths).min(1.0);
    Some(SphericalTriangle { a, b, c, sin_alpha, cos_alpha, area })
}

impl SphericalTriangle {
    /// A direction uniform in the triangle's solid angle (pdf 1 / `area`): `u.x` picks the
    /// sub-triangle of area u.x · A that fixes the arc through the first corner, `u.y` the point
    /// along it.
    pub fn sample(&self, u: Vec2) -> Vec3 {
        let (a, b, c) = (self.a, self.b, self.c);
        let (sin_alpha, cos_alpha) = (self.sin_alpha, self.cos_alpha);
        // Arvo's φ is π − (α − A'): its sine and cosine from A' and α by the angle-difference
        // rules, and k1 = cos φ + cos α = cos α − cos(α − A') as −2 sin(A'/2) sin(α − A'/2),
        // which a subtraction of nearly equal cosines would round away for a thin sub-triangle.
        let (sin_half, cos_half) = sin_cos(0.5 * u.x * self.area);
        let (sin_sub, cos_sub) = (2.0 * sin_half * cos_half, 1.0 - 2.0 * sin_half * sin_half);
        let sin_phi = sin_alpha * cos_sub - cos_alpha * sin_sub;
        let cos_phi = -(cos_alpha * cos_sub + sin_alpha * sin_sub);
        let k1 = -2.0 * sin_half * (sin_alpha * cos_half - cos_alpha * sin_half);
        let k2 = sin_phi - sin_alpha * a.dot(b);
        // cos b' = N / D, but a thin sub-triangle's arc b' is too short for its cosine to carry
        // it in f32 (1 − cos b' shrinks with A' toward the spacing of floats near 1): 1 − cos b'
        // = (D − N) / D instead, with D − N = 2 sin²(A'/2) sin α (1 + cos c) in closed form.
        let d = (k2 * sin_phi + k1 * cos_phi) * sin_alpha;
        let one_minus_cos = 2.0 * sin_half * sin_half * sin_alpha * (1.0 + a.dot(b)) / d;
        // NaN or out of range (a sub-triangle of zero area): the first corner's side.
        let one_minus_cos = if one_minus_cos.is_nan() { 0.0 } else { one_minus_cos.clamp(0.0, 2.0) };
        let cos_bp = 1.0 - one_minus_cos;
        let sin_bp = (one_minus_cos * (2.0 - one_minus_cos)).sqrt();
        let cp = cos_bp * a + sin_bp * orthonormal_part(c, a);
        let cos_theta = 1.0 - u.y * (1.0 - cp.dot(b));
        let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
        cos_theta * b + sin_theta * orthonormal_part(cp, b)
    }
}

/// A triangle or parallelogram light `v0 + s·e1 + t·e2` seen from a shading point, sampled
/// uniformly in its solid angle: a rectangle by Ureña's map (`spherical_rectangle`), another
/// parallelogram as its two spherical triangles — the first corner's half and the opposite
/// corner's — the first number choosing between them in proportion to their solid angles.
pub struct SphericalLight {
    shape: Shape,
    pub area: f32,
}

enum Shape {
    Triangle(SphericalTriangle),
    Rectangle(SphericalRectangle),
    Halves { first: SphericalTriangle, second: SphericalTriangle, split: f32 },
}

/// The light as seen from `p` when sampling it by solid angle pays and is well conditioned (for a
/// parallelogram that is not a rectangle: in both halves); None where it is to be sampled by area.
pub fn spherical_light(v0: Vec3, e1: Vec3, e2: Vec3, parallelogram: bool, p: Vec3) -> Option<SphericalLight> {
    if parallelogram && is_rectangle(e1, e2) {
        let center = v0 + 0.5 * (e1 + e2);
        if e1.cross(e2).length() < MIN_SPHERICAL_SIZE * center.distance_squared(p) {
            return None;
        }
        let r = spherical_rectangle(v0, e1, e2, p)?;
        return Some(SphericalLight { area: r.area, shape: Shape::Rectangle(r) });
    }
    let first = spherical_triangle([v0, v0 + e1, v0 + e2], p)?;
    if !parallelogram {
        return Some(SphericalLight { area: first.area, shape: Shape::Triangle(first) });
    }
    let opposite = v0 + e1 + e2;
    let second = spherical_triangle([opposite, opposite - e1, opposite - e2], p)?;
    let area = first.area + second.area;
    Some(SphericalLight { area, shape: Shape::Halves { split: first.area / area, first, second } })
}

impl SphericalLight {
    /// The point that `u` picks, as its weights along e1 and e2 (pdf 1 / `area` in solid angle).
    pub fn sample(&self, v0: Vec3, e1: Vec3, e2: Vec3, p: Vec3, u: Vec2) -> Option<Vec2> {
        match &self.shape {
            Shape::Rectangle(r) => Some(r.sample(u)),
            Shape::Halves { second, split, .. } if u.x >= *split => {
                let u = Vec2::new((u.x - split) / (1.0 - split), u.y);
                let b = barycentrics_along(v0 + e1 + e2, -e1, -e2, p, second.sample(u))?;
                Some(Vec2::ONE - b)
            }
            Shape::Halves { first, split, .. } => {
                barycentrics_along(v0, e1, e2, p, first.sample(Vec2::new(u.x / split, u.y)))
            }
            Shape::Triangle(t) => barycentrics_along(v0, e1, e2, p, t.sample(u)),
        }
    }
}

/// Barycentrics (of corners 1 and 2) where the ray from `p` along `w` meets the plane of the
/// triangle `v0 + s·e1 + t·e2`, clamped into the triangle (a direction at an edge may land a
/// rounding error outside).
pub fn barycentrics_along(v0: Vec3, e1: Vec3, e2: Vec3, p: Vec3, w: Vec3) -> Option<Vec2> {
    let q = w.cross(e2);
    let det = e1.dot(q);
    if det == 0.0 {
        return None;
    }
    let s = p - v0;
    let u = (s.dot(q) / det).max(0.0);
    let v = (w.dot(s.cross(e1)) / det).max(0.0);
    let sum = u + v;
    Some(if sum > 1.0 { Vec2::new(u / sum, v / sum) } else { Vec2::new(u, v) })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn angle_between(u: Vec3, v: Vec3) -> f32 {
        u.dot(v).clamp(-1.0, 1.0).acos()
    }

    /// Lambert's closed form: the irradiance at `p` (normal `n`) from a triangle of unit radiance.
    fn lambert_irradiance(corners: [Vec3; 3], p: Vec3, n: Vec3) -> f32 {
        let v = corners.map(|c| (c - p).normalize());
        let mut sum = 0.0;
        for i in 0..3 {
            let (a, b) = (v[i], v[(i + 1) % 3]);
            sum += angle_between(a, b) * n.dot(a.cross(b).normalize());
        }
        0.5 * sum.abs()
    }

    /// A large triangle close to the point (solid angle 2.2 sr) and a smaller one: the mean of
    /// cos / pdf over directions sampled by solid angle is Lambert's irradiance (within 4σ), every
    /// direction lands inside the triangle, and near the large one the estimate's deviation is
    /// below half of area sampling's.
    #[test]
    fn solid_angle_samples_integrate_to_the_closed_form_irradiance() {
        let p = Vec3::ZERO;
        let n = Vec3::Z;
        for corners in [
            [Vec3::new(-1.0, -0.5, 0.6), Vec3::new(1.2, -0.7, 0.9), Vec3::new(0.1, 1.3, 0.5)],
            [Vec3::new(0.6, 0.4, 1.0), Vec3::new(1.2, 0.5, 1.2), Vec3::new(0.7, 1.1, 0.9)],
        ] {
            let t = spherical_triangle(corners, p).expect("well conditioned");
            let mut rng = Rng::seed(1, 2, 3);
            let count = 200_000;
            let (mut sum, mut sum2) = (0.0f64, 0.0f64);
            let (v0, e1, e2) = (corners[0], corners[1] - corners[0], corners[2] - corners[0]);
            for _ in 0..count {
                let w = t.sample(Vec2::new(rng.next_f32(), rng.next_f32()));
                assert!((w.length() - 1.0).abs() < 1e-4, "{w}");
                let b = barycentrics_along(v0, e1, e2, p, w).unwrap();
                let x = v0 + b.x * e1 + b.y * e2;
                assert!((x - p).normalize().dot(w) > 0.9999, "direction {w} lands off the triangle at {x}");
                let f = (n.dot(w).max(0.0) * t.area) as f64;
                sum += f;
                sum2 += f * f;
            }
            let mean = sum / count as f64;
            let sigma = ((sum2 / count as f64 - mean * mean) / count as f64).sqrt();
            let exact = lambert_irradiance(corners, p, n) as f64;
            // Area sampling of the same triangle: cos · cos_l · area / d².
            let (mut a_sum, mut a_sum2) = (0.0f64, 0.0f64);
            let area = 0.5 * e1.cross(e2).length();
            let nl = e1.cross(e2).normalize();
            for _ in 0..count {
                let su = rng.next_f32().sqrt();
                let v = rng.next_f32();
                let x = v0 + su * (1.0 - v) * e1 + su * v * e2;
                let (d2, w) = ((x - p).length_squared(), (x - p).normalize());
                let f = (n.dot(w).max(0.0) * nl.dot(w).abs() * area / d2) as f64;
                a_sum += f;
                a_sum2 += f * f;
            }
            let a_mean = a_sum / count as f64;
            let a_sigma = ((a_sum2 / count as f64 - a_mean * a_mean) / count as f64).sqrt();
            eprintln!(
                "solid angle {:.4}: estimate {mean:.6} ± {sigma:.2e} (area sampling {a_mean:.6} ± {a_sigma:.2e}), closed form {exact:.6}",
                t.area
            );
            assert!((mean - exact).abs() < 4.0 * sigma + 1e-6 * exact, "{mean} vs {exact}");
            assert!((a_mean - exact).abs() < 4.0 * a_sigma + 1e-6 * exact, "area sampling {a_mean} vs {exact}");
            if t.area > 1.0 {
                assert!(sigma < 0.5 * a_sigma, "solid angle sampling ±{sigma}, area sampling ±{a_sigma}");
            }
        }
    }

    /// A parallelogram light sampled by solid angle through its two halves: every point lies on
    /// it, each half gets its share of the solid angle, and the mean of cos / pdf is Lambert's
    /// irradiance of the whole (within 4σ).
    #[test]
    fn parallelogram_samples_integrate_to_the_closed_form_irradiance() {
        let (p, n) = (Vec3::ZERO, Vec3::Z);
        let (v0, e1, e2) = (Vec3::new(-1.0, -0.8, 0.7), Vec3::new(2.0, 0.2, 0.3), Vec3::new(0.3, 1.6, -0.1));
        let light = spherical_light(v0, e1, e2, true, p).expect("well conditioned");
        let halves = [[v0, v0 + e1, v0 + e2], [v0 + e1 + e2, v0 + e2, v0 + e1]];
        let first = spherical_triangle(halves[0], p).unwrap().area;
        assert!((light.area - first - spherical_triangle(halves[1], p).unwrap().area).abs() < 1e-6);
        let mut rng = Rng::seed(4, 5, 6);
        let count = 200_000;
        let (mut sum, mut sum2, mut in_first) = (0.0f64, 0.0f64, 0usize);
        for _ in 0..count {
            let b = light.sample(v0, e1, e2, p, Vec2::new(rng.next_f32(), rng.next_f32())).unwrap();
            assert!(b.cmpge(Vec2::ZERO).all() && b.cmple(Vec2::ONE).all(), "{b} lies off the parallelogram");
            in_first += (b.x + b.y <= 1.0) as usize;
            let w = (v0 + b.x * e1 + b.y * e2 - p).normalize();
            let f = (n.dot(w).max(0.0) * light.area) as f64;
            sum += f;
            sum2 += f * f;
        }
        let mean = sum / count as f64;
        let sigma = ((sum2 / count as f64 - mean * mean) / count as f64).sqrt();
        let exact = (lambert_irradiance(halves[0], p, n) + lambert_irradiance(halves[1], p, n)) as f64;
        let share = in_first as f64 / count as f64;
        let expected_share = (first / light.area) as f64;
        eprintln!(
            "estimate {mean:.6} ± {sigma:.2e}, closed form {exact:.6}; first half {share:.4} of {expected_share:.4}"
        );
        assert!((mean - exact).abs() < 4.0 * sigma, "{mean} vs {exact}");
        assert!((share - expected_share).abs() < 0.01, "first half drew {share}, its solid angle is {expected_share}");
        assert!(expected_share > 0.2 && expected_share < 0.8, "the halves should both matter: {expected_share}");
    }

    /// The twins' own sin / cos agree with the standard library's to 2·10^-7 and atan2 to 5·10^-7
    /// (relative, past 1) over their domains.
    #[test]
    fn portable_trigonometry_matches_the_standard_library() {
        for i in 0..=20_000 {
            let theta = i as f32 / 20_000.0 * (std::f32::consts::TAU - 1e-3);
            let (s, c) = sin_cos(theta);
            assert!((s - theta.sin()).abs() < 2e-7 && (c - theta.cos()).abs() < 2e-7, "{theta}: {s} {c}");
            for x in [-3.0f32, -1.0, -0.01, 0.0, 0.02, 0.7, 1.0, 5.0] {
                let y = i as f32 / 20_000.0 * 4.0;
                let (ours, std) = (atan2_upper(y, x), y.atan2(x));
                assert!((ours - std).abs() < 5e-7 * std.abs().max(1.0), "atan2({y}, {x}): {ours} vs {std}");
            }
        }
    }

    /// A triangle that looks small from the point is left to area sampling, and one seen edge-on has
    /// no solid angle to sample.
    #[test]
    fn small_and_edge_on_triangles_are_sampled_by_area() {
        let far = [Vec3::new(3.0, 2.0, 5.0), Vec3::new(3.4, 2.1, 5.2), Vec3::new(3.1, 2.5, 4.9)];
        assert!(spherical_triangle(far, Vec3::ZERO).is_none());
        let edge_on = [Vec3::new(-1.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0)];
        assert!(spherical_triangle(edge_on, Vec3::new(0.0, 0.2, 0.0)).is_none());
        assert!(spherical_triangle(edge_on, Vec3::new(0.0, 0.2, 0.3)).is_some());
    }

    /// The sampled point barely moves when the shading point moves by an ulp (the GPU and CPU twins
    /// differ by about that much): 20k points under a 2 × 1 quad light, as the textured scene's.
    /// Carried by cos b', thin sub-triangles (u.x below ~0.02) moved their point by up to 1.6·10^-3
    /// of its distance, in 0.6% of the samples.
    #[test]
    fn sampled_points_are_stable_under_an_ulp_of_the_shading_point() {
        let v = Vec3::new;
        let quad = [
            [v(-1.0, 3.0, -1.0), v(1.0, 3.0, -1.0), v(1.0, 3.0, 0.0)],
            [v(-1.0, 3.0, -1.0), v(1.0, 3.0, 0.0), v(-1.0, 3.0, 0.0)],
        ];
        let mut rng = crate::rng::Rng::seed(1, 2, 3);
        let (mut sampled, mut worst) = (0, 0f32);
        for _ in 0..20_000 {
            let p = v(rng.next_f32() * 6.0 - 3.0, rng.next_f32() * 1.5, rng.next_f32() * 3.0 - 2.0);
            let u = Vec2::new(rng.next_f32(), rng.next_f32());
            let point = |t: &[Vec3; 3], p: Vec3| {
                let st = spherical_triangle(*t, p)?;
                let (v0, e1, e2) = (t[0], t[1] - t[0], t[2] - t[0]);
                let b = barycentrics_along(v0, e1, e2, p, st.sample(u))?;
                Some(v0 + b.x * e1 + b.y * e2)
            };
            for t in &quad {
                if let (Some(x), Some(y)) = (point(t, p), point(t, p * (1.0 + 1.2e-7))) {
                    sampled += 1;
                    worst = worst.max((x - y).length() / (x - p).length());
                }
            }
        }
        assert!(sampled > 10_000, "only {sampled} points sampled by solid angle");
        assert!(worst < 1e-4, "a point moved {worst:.2e} of its distance for an ulp of the shading point");
    }

    /// Pearson's χ² of sampled points over a 12 × 12 barycentric grid of the triangle (144 cells, each
    /// expected in proportion to the solid angle it subtends, from Van Oosterom and Strackee in f64):
    /// the directions are uniform in solid angle. Area sampling's points fail the same test.
    #[test]
    fn sampled_directions_pass_chi_square_against_the_cells_solid_angles() {
        use glam::DVec3;
        let p = Vec3::ZERO;
        let corners = [Vec3::new(-1.0, -0.5, 0.6), Vec3::new(1.2, -0.7, 0.9), Vec3::new(0.1, 1.3, 0.5)];
        let (v0, e1, e2) = (corners[0], corners[1] - corners[0], corners[2] - corners[0]);
        let n = 12usize;
        let solid_angle = |a: DVec3, b: DVec3, c: DVec3| {
            let (a, b, c) = (a.normalize(), b.normalize(), c.normalize());
            2.0 * a.dot(b.cross(c)).abs().atan2(1.0 + a.dot(b) + b.dot(c) + c.dot(a))
        };
        let at = |i: usize, j: usize| (v0 + (i as f32 / n as f32) * e1 + (j as f32 / n as f32) * e2).as_dvec3();
        // Cell (i, j, upper): barycentric square (i, j) split along its anti-diagonal.
        let cell_of = |b: Vec2| {
            let (x, y) = (b.x * n as f32, b.y * n as f32);
            let (i, j) = ((x as usize).min(n - 1), (y as usize).min(n - 1));
            let upper = x - i as f32 + y - j as f32 > 1.0;
            (i * n + j) * 2 + upper as usize
        };
        let mut expected = vec![0.0f64; 2 * n * n];
        for i in 0..n {
            for j in 0..n - i {
                expected[(i * n + j) * 2] = solid_angle(at(i, j), at(i + 1, j), at(i, j + 1));
                if i + j + 1 < n {
                    expected[(i * n + j) * 2 + 1] = solid_angle(at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                }
            }
        }
        let total: f64 = expected.iter().sum();
        let t = spherical_triangle(corners, p).unwrap();
        assert!((total - t.area as f64).abs() < 1e-4 * total, "cells {total} vs triangle {}", t.area);
        let chi_square = |points: &dyn Fn(&mut crate::rng::Rng) -> Vec2| {
            let mut rng = crate::rng::Rng::seed(7, 8, 9);
            let count = 400_000;
            let mut observed = vec![0u32; 2 * n * n];
            for _ in 0..count {
                observed[cell_of(points(&mut rng))] += 1;
            }
            let (mut chi2, mut cells) = (0.0, 0);
            for (o, e) in observed.iter().zip(&expected) {
                if *e > 0.0 {
                    let e = e / total * count as f64;
                    chi2 += (*o as f64 - e).powi(2) / e;
                    cells += 1;
                }
            }
            (chi2, cells - 1)
        };
        let (chi2, dof) = chi_square(&|rng| {
            let w = t.sample(Vec2::new(rng.next_f32(), rng.next_f32()));
            barycentrics_along(v0, e1, e2, p, w).unwrap()
        });
        // Mean dof, standard deviation √(2 dof): 5σ above the mean is p ≈ 3·10^-6.
        let bound = dof as f64 + 5.0 * (2.0 * dof as f64).sqrt();
        eprintln!("χ² {chi2:.1} over {dof} degrees of freedom (bound {bound:.1})");
        assert!(chi2 < bound, "solid-angle samples: χ² {chi2:.1} over {dof} degrees of freedom");
        let (area_chi2, _) = chi_square(&|rng| {
            let su = rng.next_f32().sqrt();
            let v = rng.next_f32();
            Vec2::new(su * (1.0 - v), su * v)
        });
        assert!(area_chi2 > 10.0 * bound, "area sampling passes as solid-angle sampling: χ² {area_chi2:.1}");
    }
}
