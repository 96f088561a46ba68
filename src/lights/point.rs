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

/// The point `u` picks on `light`, seen from `p` — on a triangle uniform in the solid angle it
/// subtends where that is well conditioned (`spherical_triangle`) if `solid_angle`, else uniform
/// by area; None when it
/// cannot light `p` (behind a one-sided emitter, or at `p` itself). A triangle's radiance comes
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
            None => {
                let su = u.x.sqrt();
                Vec2::new(su * (1.0 - u.y), su * u.y)
            }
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
