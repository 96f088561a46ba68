//! A rectangular light seen from a shading point as a spherical rectangle: its solid angle, and
//! points uniform in it by Ureña, Fajardo and King's area-preserving map ("An Area-Preserving
//! Parametrization for Spherical Rectangles", EGSR 2013). One continuous map of the unit square
//! onto the whole rectangle, so the square's stratification carries over — where the rectangle
//! as two spherical triangles splits the first number between the halves and loses it along the
//! diagonal. Twin: `glsl/lights/spherical_rectangle.glsl`, operation for operation, with the
//! portable `atan2_upper` and `sin_cos` of `spherical.rs`.

use std::f32::consts::TAU;

use glam::{Vec2, Vec3};

use super::spherical::{atan2_upper, sin_cos};

/// Edges this close to orthogonal (|cos| of their angle) make a rectangle.
pub const MAX_RECTANGLE_SKEW: f32 = 1e-4;
/// The solid angle, the sum of the four corner angles less 2π, is the argument of the product of
/// four complex numbers, correct to a few 10^-7 sr: below this solid angle that would bias the
/// estimate by more than 10^-4 of itself, and the light is sampled by area instead.
pub const MIN_RECTANGLE_AREA: f32 = 2e-3;

/// The rectangle in the frame of its first edge (x), its second (y) and its normal (z), with the
/// shading point at the origin and the rectangle below it (z0 < 0): what the map needs.
pub struct SphericalRectangle {
    x0: f32,
    x1: f32,
    y0: f32,
    y1: f32,
    z0: f32,
    /// The z components of the unit normals of the planes through the origin and the edges at y0
    /// and y1.
    b0: f32,
    b1: f32,
    /// cos and sin of k, 2π less the corner angles at (x0, y1) and (x0, y0): where the map's
    /// angle starts.
    start: Vec2,
    pub area: f32,
}

/// The complex product of a and b.
fn times(a: Vec2, b: Vec2) -> Vec2 {
    Vec2::new(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x)
}

/// atan2(y, x) in [0, 2π).
fn atan2_full(y: f32, x: f32) -> f32 {
    if y < 0.0 {
        TAU - atan2_upper(-y, x)
    } else {
        atan2_upper(y, x)
    }
}

/// The rectangle `v0 + s·e1 + t·e2` (e1 ⟂ e2) as seen from `p`; None where its solid angle is too
/// small or too large for the map to be exact in f32 (`MIN_RECTANGLE_AREA` ..
/// `super::spherical::MAX_SPHERICAL_AREA`).
pub fn spherical_rectangle(v0: Vec3, e1: Vec3, e2: Vec3, p: Vec3) -> Option<SphericalRectangle> {
    let x_len = e1.length();
    let x = e1 / x_len;
    let z = e1.cross(e2).normalize();
    let y = z.cross(x);
    let y_len = e2.dot(y);
    let d = v0 - p;
    let (x0, y0, h) = (d.dot(x), d.dot(y), d.dot(z).abs());
    let (x1, y1) = (x0 + x_len, y0 + y_len);
    // A point in the rectangle's plane sees it edge-on: no solid angle (the corner angles would be
    // 0 or π and sum to anything).
    if h.is_nan() || h <= 0.0 {
        return None;
    }
    // Angles and weights do not change with the scale: coordinates near 1 keep the products
    // below of any scene's units inside f32's range.
    let inv = 1.0 / x0.abs().max(x1.abs()).max(y0.abs()).max(y1.abs()).max(h);
    let (x0, x1, y0, y1, h) = (x0 * inv, x1 * inv, y0 * inv, y1 * inv, h * inv);
    let z0 = -h;
    // The corner angle between the planes through the origin and two adjacent edges is the
    // argument of (−n_a · n_b, |n_a × n_b|), both in closed form for the frame's axis-aligned
    // edges; angles add as the arguments of a product, so the solid angle (their sum less 2π,
    // in (0, 2π)) is one atan2, without the cancellation of 2π.
    let corner = |cx: f32, cy: f32, along: f32| Vec2::new(along, (cx * cx + cy * cy + z0 * z0).sqrt() * h);
    let first = times(corner(x1, y0, x1 * y0), corner(x1, y1, -x1 * y1)).normalize_or_zero();
    let last = times(corner(x0, y1, x0 * y1), corner(x0, y0, -x0 * y0)).normalize_or_zero();
    let sum = times(first, last);
    let area = atan2_full(sum.y, sum.x);
    if !(area > MIN_RECTANGLE_AREA && area < super::spherical::MAX_SPHERICAL_AREA) {
        return None;
    }
    let b0 = -y0 / (y0 * y0 + z0 * z0).sqrt();
    let b1 = y1 / (y1 * y1 + z0 * z0).sqrt();
    Some(SphericalRectangle { x0, x1, y0, y1, z0, b0, b1, start: Vec2::new(last.x, -last.y), area })
}

impl SphericalRectangle {
    /// The point `u` picks, as its weights along e1 and e2 (pdf 1 / `area` in solid angle):
    /// `u.x` fixes the sub-rectangle [x0, xu] of solid angle u.x · area, `u.y` the point along
    /// the arc at xu, uniform in the sine of its elevation.
    pub fn sample(&self, u: Vec2) -> Vec2 {
        let (x0, x1, y0, y1, z0) = (self.x0, self.x1, self.y0, self.y1, self.z0);
        let (sin_part, cos_part) = sin_cos(u.x * self.area);
        let au = times(self.start, Vec2::new(cos_part, sin_part));
        let (sin_au, cos_au) = (au.y, au.x);
        let fu = (cos_au * self.b0 - self.b1) / sin_au;
        let cu = (if fu < 0.0 { -1.0 } else { 1.0 }) / (fu * fu + self.b0 * self.b0).sqrt();
        let cu = cu.clamp(-0.999_999, 0.999_999);
        let xu = -(cu * z0) / (1.0 - cu * cu).sqrt();
        // NaN (a zero sine at a corner of the map) falls to the first edge.
        let xu = if xu > x0 { xu.min(x1) } else { x0 };
        let dd = (xu * xu + z0 * z0).sqrt();
        let h0 = y0 / (dd * dd + y0 * y0).sqrt();
        let h1 = y1 / (dd * dd + y1 * y1).sqrt();
        let hv = h0 + u.y * (h1 - h0);
        let hv2 = hv * hv;
        let yv = if hv2 < 1.0 - 1e-6 { hv * dd / (1.0 - hv2).sqrt() } else { y1 };
        let yv = if yv > y0 { yv.min(y1) } else { y0 };
        Vec2::new((xu - x0) / (x1 - x0), (yv - y0) / (y1 - y0)).clamp(Vec2::ZERO, Vec2::ONE)
    }
}

/// Whether the parallelogram with edges `e1`, `e2` is a rectangle to the map's needs.
pub fn is_rectangle(e1: Vec3, e2: Vec3) -> bool {
    e1.dot(e2).abs() <= MAX_RECTANGLE_SKEW * e1.length() * e2.length()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lights::spherical::spherical_triangle;
    use crate::rng::Rng;
    use glam::DVec3;

    /// Solid angle of the triangle a, b, c seen from the origin (Van Oosterom and Strackee, f64).
    fn triangle_solid_angle(a: DVec3, b: DVec3, c: DVec3) -> f64 {
        let (a, b, c) = (a.normalize(), b.normalize(), c.normalize());
        2.0 * a.dot(b.cross(c)).abs().atan2(1.0 + a.dot(b) + b.dot(c) + c.dot(a))
    }

    fn rectangle_solid_angle(v0: Vec3, e1: Vec3, e2: Vec3, p: Vec3) -> f64 {
        let [v0, e1, e2] = [v0 - p, e1, e2].map(|v| v.as_dvec3());
        triangle_solid_angle(v0, v0 + e1, v0 + e1 + e2) + triangle_solid_angle(v0, v0 + e1 + e2, v0 + e2)
    }

    /// Rectangles in every orientation and at every offset from the point, above it and below.
    fn random_rectangle(rng: &mut Rng) -> (Vec3, Vec3, Vec3) {
        let mut r = || rng.next_f32() * 2.0 - 1.0;
        let e1 = Vec3::new(r(), r(), r()) * 2.0;
        let e2 = Vec3::new(r(), r(), r()).cross(e1).normalize() * (0.3 + 1.5 * r().abs());
        (Vec3::new(r(), r(), r()) * 1.5, e1, e2)
    }

    /// The sum of the four corner angles less 2π is the solid angle of the rectangle's two
    /// triangles, to 10^-6 sr + 2·10^-5 of itself, over rectangles seen from every side and
    /// scale.
    #[test]
    fn the_solid_angle_is_that_of_the_two_triangles() {
        let mut rng = Rng::seed(11, 12, 13);
        let mut checked = 0;
        for i in 0..3000 {
            let scale = [1e-4, 1.0, 1e5][i % 3];
            let (v0, e1, e2) = random_rectangle(&mut rng);
            let (v0, e1, e2) = (v0 * scale, e1 * scale, e2 * scale);
            assert!(is_rectangle(e1, e2));
            let exact = rectangle_solid_angle(v0, e1, e2, Vec3::ZERO);
            match spherical_rectangle(v0, e1, e2, Vec3::ZERO) {
                Some(s) => {
                    checked += 1;
                    let error = (s.area as f64 - exact).abs();
                    assert!(error < 1e-6 + 2e-5 * exact, "{} vs {exact}", s.area);
                    assert!(error < 1e-4 * exact, "{} vs {exact}: off by more than MIN_RECTANGLE_AREA allows", s.area);
                }
                None => assert!(
                    !(exact > 1.01 * MIN_RECTANGLE_AREA as f64 && exact < 6.2),
                    "refused a rectangle of {exact} sr"
                ),
            }
        }
        assert!(checked > 2200, "only {checked} rectangles were well conditioned");
    }

    /// Pearson's χ² of sampled points over an 8 × 8 grid of the rectangle, each cell expected in
    /// proportion to its own solid angle (f64): the points are uniform in solid angle, for a large
    /// rectangle close by and a small one off to the side. Uniform points by area fail it.
    #[test]
    fn sampled_points_pass_chi_square_against_the_cells_solid_angles() {
        let n = 8usize;
        let v = Vec3::new;
        for (v0, e1, e2) in [
            (v(-1.0, -0.7, 0.4), v(2.0, 0.0, 0.0), v(0.0, 1.6, 0.0)),
            (v(0.5, 0.2, 1.1), v(0.4, 0.3, 0.0), v(-0.15, 0.2, 0.35)),
            (v(0.2, -1.0, -0.6), v(0.0, 2.5, 0.5), v(0.9, 0.0, 0.0)),
        ] {
            assert!(is_rectangle(e1, e2));
            let s = spherical_rectangle(v0, e1, e2, Vec3::ZERO).expect("well conditioned");
            let (c1, c2) = (e1 / n as f32, e2 / n as f32);
            let expected: Vec<f64> = (0..n * n)
                .map(|c| {
                    let corner = v0 + (c / n) as f32 * c1 + (c % n) as f32 * c2;
                    rectangle_solid_angle(corner, c1, c2, Vec3::ZERO)
                })
                .collect();
            let total: f64 = expected.iter().sum();
            assert!((total - s.area as f64).abs() < 1e-4, "cells {total} vs rectangle {}", s.area);
            let chi_square = |point: &dyn Fn(Vec2) -> Vec2| {
                let mut rng = Rng::seed(7, 8, 9);
                let count = 300_000;
                let mut observed = vec![0u32; n * n];
                for _ in 0..count {
                    let b = point(Vec2::new(rng.next_f32(), rng.next_f32()));
                    assert!(b.cmpge(Vec2::ZERO).all() && b.cmple(Vec2::ONE).all(), "{b}");
                    let (i, j) = (((b.x * n as f32) as usize).min(n - 1), ((b.y * n as f32) as usize).min(n - 1));
                    observed[i * n + j] += 1;
                }
                observed
                    .iter()
                    .zip(&expected)
                    .map(|(&o, e)| {
                        let e = e / total * count as f64;
                        (o as f64 - e).powi(2) / e
                    })
                    .sum::<f64>()
            };
            let dof = (n * n - 1) as f64;
            let bound = dof + 5.0 * (2.0 * dof).sqrt();
            let chi2 = chi_square(&|u| s.sample(u));
            eprintln!("solid angle {:.4}: χ² {chi2:.1} over {dof} degrees of freedom (bound {bound:.1})", s.area);
            assert!(chi2 < bound, "χ² {chi2:.1} over {dof} degrees of freedom");
            let by_area = chi_square(&|u| u);
            assert!(by_area > 10.0 * bound, "area sampling passes as solid-angle sampling: χ² {by_area:.1}");
        }
    }

    /// The map keeps the square's strata: the points of each of 4 × 4 strata of the square fill
    /// a region of the rectangle that holds exactly their share (1/16) of the solid angle — the
    /// u.x strata are bands between lines of constant weight along e1, so a point's weight along e1
    /// grows with u.x.
    #[test]
    fn the_map_is_monotone_in_both_numbers_and_keeps_strata_shares() {
        let v = Vec3::new;
        let (v0, e1, e2) = (v(-1.0, -0.7, 0.4), v(2.0, 0.0, 0.0), v(0.0, 1.6, 0.0));
        let s = spherical_rectangle(v0, e1, e2, Vec3::ZERO).unwrap();
        let steps = 64;
        let mut last_x = -1.0;
        for i in 0..=steps {
            let ux = i as f32 / steps as f32;
            let b = s.sample(Vec2::new(ux, 0.5));
            assert!(b.x >= last_x, "weight along e1 fell from {last_x} to {} at u.x {ux}", b.x);
            last_x = b.x;
            let mut last_y = -1.0;
            for j in 0..=steps {
                let b = s.sample(Vec2::new(ux, j as f32 / steps as f32));
                assert!(b.y >= last_y, "weight along e2 fell at u {ux}, {j}");
                last_y = b.y;
            }
        }
        // The band u.x < 1/4 ends where a quarter of the solid angle lies to its side.
        let quarter = s.sample(Vec2::new(0.25, 0.5)).x;
        let band = rectangle_solid_angle(v0, e1 * quarter, e2, Vec3::ZERO);
        assert!((band / s.area as f64 - 0.25).abs() < 1e-4, "the first band holds {}", band / s.area as f64);
    }

    /// The sampled point barely moves when the shading point moves by an ulp (the GPU and CPU twins
    /// differ by about that much), under a 2 × 1 rectangle light as the textured scene's.
    #[test]
    fn sampled_points_are_stable_under_an_ulp_of_the_shading_point() {
        let v = Vec3::new;
        let (v0, e1, e2) = (v(-1.0, 3.0, -1.0), v(2.0, 0.0, 0.0), v(0.0, 0.0, 1.0));
        let mut rng = Rng::seed(1, 2, 3);
        let (mut sampled, mut worst) = (0, 0f32);
        for _ in 0..20_000 {
            let p = v(rng.next_f32() * 6.0 - 3.0, rng.next_f32() * 1.5, rng.next_f32() * 3.0 - 2.0);
            let u = Vec2::new(rng.next_f32(), rng.next_f32());
            let point = |p: Vec3| {
                let b = spherical_rectangle(v0, e1, e2, p)?.sample(u);
                Some(v0 + b.x * e1 + b.y * e2)
            };
            if let (Some(x), Some(y)) = (point(p), point(p * (1.0 + 1.2e-7))) {
                sampled += 1;
                worst = worst.max((x - y).length() / (x - p).length());
            }
        }
        assert!(sampled > 10_000, "only {sampled} points sampled by solid angle");
        assert!(worst < 1e-4, "a point moved {worst:.2e} of its distance for an ulp of the shading point");
    }

    /// A point in the rectangle's plane, inside it or beside it, sees no solid angle; one just
    /// above its centre sees nearly a hemisphere, as the closed form 4 atan(a b / (h √(a² + b² +
    /// h²))) says, and one far away too little to sample by solid angle.
    #[test]
    fn edge_on_near_and_far_rectangles() {
        let v = Vec3::new;
        let (v0, e1, e2) = (v(-1.0, -1.0, 0.0), v(2.0, 0.0, 0.0), v(0.0, 2.0, 0.0));
        // (3, −1, 0) lies on the line of an edge, where two corners have no angle at all.
        for p in [v(0.0, 0.0, 0.0), v(3.0, 0.5, 0.0), v(-4.0, -4.0, 0.0), v(3.0, -1.0, 0.0)] {
            assert!(spherical_rectangle(v0, e1, e2, p).is_none(), "{p} lies in the plane");
        }
        let h = 0.05f32;
        let near = spherical_rectangle(v0, e1, e2, v(0.0, 0.0, h)).expect("a near rectangle");
        let exact = 4.0 * (1.0 / (h * (2.0 + h * h).sqrt())).atan();
        assert!((near.area - exact).abs() < 1e-5 && exact > 6.0, "{} vs {exact}", near.area);
        assert!(spherical_rectangle(v0, e1, e2, v(0.0, 0.0, 200.0)).is_none(), "too far to sample by solid angle");
    }

    /// A rectangle's solid angle is the spherical triangles' it replaces.
    #[test]
    fn the_two_halves_and_the_rectangle_agree_on_the_solid_angle() {
        let v = Vec3::new;
        let (v0, e1, e2, p) = (v(-1.0, 3.0, -1.0), v(2.0, 0.0, 0.0), v(0.0, 0.0, 1.0), v(0.3, 1.0, 0.2));
        let r = spherical_rectangle(v0, e1, e2, p).unwrap();
        let first = spherical_triangle([v0, v0 + e1, v0 + e2], p).unwrap().area;
        let second = spherical_triangle([v0 + e1 + e2, v0 + e2, v0 + e1], p).unwrap().area;
        assert!((r.area - first - second).abs() < 1e-5, "{} vs {}", r.area, first + second);
    }
}
