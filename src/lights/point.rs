//! A point on a light for next-event estimation, and what it sends toward the shading point (twin:
//! `glsl/lights/point.glsl`).

use glam::{Vec2, Vec3};

use super::spherical::{barycentrics_along, spherical_triangle};
use crate::layout::{GpuLight, LIGHT_SPOT, LIGHT_TRIANGLE, LIGHT_TWO_SIDED};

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

/// A triangle light's corners.
pub fn triangle_corners(light: &GpuLight) -> [Vec3; 3] {
    let v0 = v4(light.a);
    [v0, v0 + v4(light.b), v0 + v4(light.c)]
}

/// The solid-angle pdf with which `sample_light_point` picks the point of triangle `light` that
/// lies `dist2` away from `p` at cosine `cos_l` to the light's normal: what MIS needs when a BSDF
/// ray hits the light.
pub fn triangle_point_pdf(light: &GpuLight, p: Vec3, dist2: f32, cos_l: f32, solid_angle: bool) -> f32 {
    match solid_angle.then(|| spherical_triangle(triangle_corners(light), p)).flatten() {
        Some(t) => 1.0 / t.area,
        None => dist2 / (cos_l * light.a[3]),
    }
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

/// The point `u` picks on `light`, seen from `p` — on a triangle uniform in the solid angle it
/// subtends where that is well conditioned (`spherical_triangle`) if `solid_angle`, else uniform
/// by area (`uniform_triangle`); None when it cannot light `p` (behind a one-sided emitter, or at
/// `p` itself). A triangle's radiance comes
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
        let spherical = solid_angle.then(|| spherical_triangle(triangle_corners(light), p)).flatten();
        let b = match &spherical {
            Some(t) => barycentrics_along(v0, e1, e2, p, t.sample(u))?,
            None => uniform_triangle(u),
        };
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
        let pdf = match spherical {
            Some(t) => 1.0 / t.area,
            None => dist2 / (cos_l * light.a[3]),
        };
        return Some(LightPoint { wi, dist, li, pdf, delta: false });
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
