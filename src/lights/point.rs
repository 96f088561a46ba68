//! A point on a light for next-event estimation, and what it sends toward the shading point (twin:
//! `glsl/lights/point.glsl`).

use glam::{Vec2, Vec3};

use super::spherical::{spherical_light, SphericalLight};
use crate::layout::{GpuLight, LIGHT_PARALLELOGRAM, LIGHT_SPOT, LIGHT_TRIANGLE, LIGHT_TWO_SIDED};

/// A point on a light seen from a shading point: direction, distance, incident radiance (or
/// intensity / d²) and the solid-angle pdf of the point given the light (1 for delta lights).
pub struct LightPoint {
    pub wi: Vec3,
    pub dist: f32,
    pub li: Vec3,
    pub pdf: f32,
    pub delta: bool,
}

fn v4(a: [f32; 4]) -> Vec3 {
    Vec3::new(a[0], a[1], a[2])
}

/// The solid-angle pdf with which `sample_light_point` picks the point of area light `light` that
/// lies `dist2` away from `p` at cosine `cos_l` to the light's normal: what MIS needs when a BSDF
/// ray hits the light.
pub fn triangle_point_pdf(light: &GpuLight, p: Vec3, dist2: f32, cos_l: f32, solid_angle: bool) -> f32 {
    match solid_angle.then(|| spherical_of(light, p)).flatten() {
        Some(s) => 1.0 / s.area,
        None => dist2 / (cos_l * light.a[3]),
    }
}

/// The area light as seen from `p`, where it is sampled by solid angle.
fn spherical_of(light: &GpuLight, p: Vec3) -> Option<SphericalLight> {
    let parallelogram = light.kind & LIGHT_PARALLELOGRAM != 0;
    spherical_light(v4(light.a), v4(light.b), v4(light.c), parallelogram, p)
}

/// A uniform point of a triangle as the weights of its second and third corners, by Heitz's
/// low-distortion map ("A Low-Distortion Map Between Triangle and Square", 2019; pbrt-v4's
/// `SampleUniformTriangle`): nearby points of the square stay nearby, so the square's
/// stratification carries over, where the square-root map squeezes a whole edge into a corner.
/// Only halvings and subtractions: exact, so the GLSL twin's points are these bit for bit.
pub fn uniform_triangle(u: Vec2) -> Vec2 {
    if u.x < u.y {
        let b0 = u.x * 0.5;
        Vec2::new(b0, u.y - b0)
    } else {
        let b1 = u.y * 0.5;
        Vec2::new(u.x - b1, b1)
    }
}

/// The point `u` picks on `light`, seen from `p` — on a triangle or parallelogram uniform in the
/// solid angle it subtends where that is well conditioned (`spherical_light`) if `solid_angle`,
/// else uniform by area (`uniform_triangle`; a parallelogram's weights are `u` itself); None when
/// it cannot light `p` (behind a one-sided emitter, or at `p` itself). A triangle's radiance comes
/// from `emission(triangle, barycentric)`: the scene's materials and textures know it.
pub fn sample_light_point(
    light: &GpuLight,
    p: Vec3,
    u: Vec2,
    solid_angle: bool,
    emission: impl FnOnce(u32, Vec2) -> Vec3,
) -> Option<LightPoint> {
    let kind = light.kind & 0xff;
    if kind == LIGHT_TRIANGLE {
        let (v0, e1, e2) = (v4(light.a), v4(light.b), v4(light.c));
        let spherical = solid_angle.then(|| spherical_of(light, p)).flatten();
        let b = match &spherical {
            Some(s) => s.sample(v0, e1, e2, p, u)?,
            None if light.kind & LIGHT_PARALLELOGRAM != 0 => u,
            None => uniform_triangle(u),
        };
        return area_point(light, p, b, spherical.map(|s| s.area), emission);
    }
    let d = v4(light.a) - p;
    let dist2 = d.length_squared();
    if dist2 <= 0.0 {
        return None;
    }
    let dist = dist2.sqrt();
    let wi = d / dist;
    let mut li = Vec3::from_array(light.emission) / dist2;
    if kind == LIGHT_SPOT {
        let cos_d = v4(light.b).dot(-wi);
        let ramp = ((cos_d - light.b[3]) / (light.c[0] - light.b[3]).max(1e-4)).clamp(0.0, 1.0);
        li *= ramp * ramp;
    }
    Some(LightPoint { wi, dist, li, pdf: 1.0, delta: true })
}

/// What NEE from `p` finds at the point of barycentric weights `b` on area light `light`, whether
/// `sample_light_point` drew it or a photon left from it (`guide::photons`): None where it cannot
/// light `p`. `solid_angle` as `sample_light_point`'s.
pub fn area_light_point(
    light: &GpuLight,
    p: Vec3,
    b: Vec2,
    solid_angle: bool,
    emission: impl FnOnce(u32, Vec2) -> Vec3,
) -> Option<LightPoint> {
    let spherical_area = solid_angle.then(|| spherical_of(light, p)).flatten().map(|s| s.area);
    area_point(light, p, b, spherical_area, emission)
}

/// `area_light_point`, the light's solid angle from `p` known where it is sampled by it.
fn area_point(
    light: &GpuLight,
    p: Vec3,
    b: Vec2,
    spherical_area: Option<f32>,
    emission: impl FnOnce(u32, Vec2) -> Vec3,
) -> Option<LightPoint> {
    let (v0, e1, e2) = (v4(light.a), v4(light.b), v4(light.c));
    let x = v0 + b.x * e1 + b.y * e2;
    let d = x - p;
    let dist2 = d.length_squared();
    if dist2 <= 0.0 {
        return None;
    }
    let dist = dist2.sqrt();
    let wi = d / dist;
    let nl = e1.cross(e2).normalize();
    let mut cos_l = nl.dot(-wi);
    if light.kind & LIGHT_TWO_SIDED != 0 {
        cos_l = cos_l.abs();
    }
    if cos_l <= 0.0 {
        return None;
    }
    let li = emission(light.b[3].to_bits(), b);
    let pdf = match spherical_area {
        Some(area) => 1.0 / area,
        None => dist2 / (cos_l * light.a[3]),
    };
    Some(LightPoint { wi, dist, li, pdf, delta: false })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The 16 congruent sub-triangles of the unit triangle (its sides halved twice) that a point
    /// of weights `b` lies in.
    fn sub_triangle(b: Vec2) -> usize {
        let (x, y) = (b.x * 4.0, b.y * 4.0);
        let (i, j) = (x.floor().min(3.0), y.floor().min(3.0));
        let upper = (x - i) + (y - j) >= 1.0;
        // Row j holds 2 (4 - j) - 1 triangles; rows below j hold 16 - (4 - j)².
        let before = 16 - (4 - j as usize).pow(2);
        before + 2 * i as usize + upper as usize
    }

    #[test]
    fn a_grid_of_the_square_covers_the_triangle_evenly() {
        const N: usize = 256;
        let mut counts = [0usize; 16];
        for i in 0..N {
            for j in 0..N {
                let u = Vec2::new((i as f32 + 0.5) / N as f32, (j as f32 + 0.5) / N as f32);
                let b = uniform_triangle(u);
                assert!(b.x >= 0.0 && b.y >= 0.0 && b.x + b.y <= 1.0, "{u} -> {b}");
                counts[sub_triangle(b)] += 1;
            }
        }
        let expected = (N * N / 16) as f32;
        for (t, &c) in counts.iter().enumerate() {
            assert!(
                (c as f32 - expected).abs() <= 0.02 * expected,
                "sub-triangle {t}: {c} points, {expected} expected"
            );
        }
    }

    /// NEE and the MIS weight of a BSDF ray that hits the light agree on the pdf of every point a
    /// triangle or parallelogram light draws, by area and by solid angle; a parallelogram's
    /// points fill it where a triangle's fill half of it.
    #[test]
    fn sampled_points_have_the_pdf_that_a_hit_reads() {
        let (v0, e1, e2) = (Vec3::new(-0.6, -0.5, 1.0), Vec3::new(1.2, 0.1, 0.0), Vec3::new(0.0, 1.0, 0.2));
        let normal = e1.cross(e2);
        let p = Vec3::ZERO;
        let mut rng = crate::rng::Rng::seed(7, 8, 9);
        for parallelogram in [false, true] {
            let area = if parallelogram { normal.length() } else { 0.5 * normal.length() };
            let kind = LIGHT_TRIANGLE | if parallelogram { LIGHT_PARALLELOGRAM } else { 0 };
            let light = GpuLight {
                a: [v0.x, v0.y, v0.z, area],
                b: [e1.x, e1.y, e1.z, f32::from_bits(0)],
                c: [e2.x, e2.y, e2.z, f32::from_bits(1)],
                emission: [1.0; 3],
                kind: kind | LIGHT_TWO_SIDED,
            };
            assert!(spherical_of(&light, p).is_some(), "the light should look large enough for solid angle");
            for solid_angle in [false, true] {
                let mut beyond_half = 0;
                for _ in 0..2000 {
                    let u = Vec2::new(rng.next_f32(), rng.next_f32());
                    let lp = sample_light_point(&light, p, u, solid_angle, |_, _| Vec3::ONE).unwrap();
                    let x = p + lp.wi * lp.dist;
                    let cos_l = normal.normalize().dot(-lp.wi).abs();
                    let pdf = triangle_point_pdf(&light, p, lp.dist * lp.dist, cos_l, solid_angle);
                    assert!(
                        (pdf - lp.pdf).abs() <= 1e-4 * lp.pdf,
                        "{parallelogram} {solid_angle}: {pdf} vs {}",
                        lp.pdf
                    );
                    let [s, t] = [(x - v0).dot(e1) / e1.length_squared(), (x - v0).dot(e2) / e2.length_squared()];
                    beyond_half += (s + t > 1.01) as usize;
                }
                let what = format!("parallelogram {parallelogram}, solid angle {solid_angle}");
                assert_eq!(
                    beyond_half > 500,
                    parallelogram,
                    "{what}: {beyond_half} of 2000 points beyond the first half"
                );
            }
        }
    }

    /// A point drawn by area is, seen from the same shading point, what `area_light_point` says of
    /// its weights (bit for bit), and by solid angle it has the pdf a BSDF hit reads: what a photon
    /// leaving from that point teaches the cell there is what NEE's sample of it would.
    #[test]
    fn a_known_point_of_a_light_is_what_sampling_it_found() {
        let (v0, e1, e2) = (Vec3::new(-0.6, -0.5, 1.0), Vec3::new(1.2, 0.1, 0.0), Vec3::new(0.0, 1.0, 0.2));
        let normal = e1.cross(e2);
        let mut rng = crate::rng::Rng::seed(4, 5, 6);
        for kind in [LIGHT_TRIANGLE, LIGHT_TRIANGLE | LIGHT_PARALLELOGRAM, LIGHT_TRIANGLE | LIGHT_TWO_SIDED] {
            let area = if kind & LIGHT_PARALLELOGRAM != 0 { normal.length() } else { 0.5 * normal.length() };
            let light = GpuLight {
                kind,
                a: [v0.x, v0.y, v0.z, area],
                b: [e1.x, e1.y, e1.z, f32::from_bits(3)],
                c: [e2.x, e2.y, e2.z, 0.0],
                ..GpuLight::default()
            };
            let emission = |t: u32, b: Vec2| Vec3::new(t as f32, b.x, b.y);
            for _ in 0..2000 {
                let p = Vec3::new(rng.next_f32() - 0.5, rng.next_f32() - 0.5, rng.next_f32() - 0.2) * 2.0;
                let u = Vec2::new(rng.next_f32(), rng.next_f32());
                let b = if kind & LIGHT_PARALLELOGRAM != 0 { u } else { uniform_triangle(u) };
                let drawn = sample_light_point(&light, p, u, false, emission);
                let known = area_light_point(&light, p, b, false, emission);
                assert_eq!(drawn.is_some(), known.is_some(), "{kind:x} at {p}");
                let (Some(d), Some(k)) = (drawn, known) else { continue };
                assert_eq!((d.wi, d.dist, d.li, d.pdf, d.delta), (k.wi, k.dist, k.li, k.pdf, k.delta));
                assert_eq!(k.li, Vec3::new(3.0, b.x, b.y), "the light's radiance at its point");
                if let Some(by_angle) = area_light_point(&light, p, b, true, emission) {
                    let cos_l = normal.normalize().dot(-k.wi).abs();
                    let pdf = triangle_point_pdf(&light, p, k.dist * k.dist, cos_l, true);
                    assert_eq!(by_angle.pdf, pdf, "{kind:x} at {p}");
                }
            }
        }
    }

    /// Neighbours of the square stay neighbours on the triangle (Heitz's map stretches no distance
    /// by more than a small factor), which the square-root map breaks along the edge it squeezes
    /// into a corner: what lets a stratified pattern stay stratified on the light.
    #[test]
    fn neighbouring_numbers_give_neighbouring_points() {
        const N: usize = 512;
        let h = 1.0 / N as f32;
        let mut stretch = 0.0f32;
        for i in 0..N - 1 {
            for j in 0..N - 1 {
                let u = Vec2::new((i as f32 + 0.5) * h, (j as f32 + 0.5) * h);
                let b = uniform_triangle(u);
                for d in [Vec2::new(h, 0.0), Vec2::new(0.0, h)] {
                    stretch = stretch.max((uniform_triangle(u + d) - b).length() / h);
                }
            }
        }
        assert!(stretch <= 1.5, "a step of the square moved a point by {stretch} steps");
    }
}
