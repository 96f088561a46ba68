//! A point on a light for next-event estimation, and what it sends toward the shading point (twin:
//! `glsl/lights/point.glsl`).

use glam::{Vec2, Vec3};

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

/// The point `u` picks on `light` (uniform by area on a triangle), seen from `p`; None when it
/// cannot light `p` (behind a one-sided emitter, or at `p` itself). A triangle's radiance comes
/// from `emission(triangle, barycentric)`: the scene's materials and textures know it.
pub fn sample_light_point(
    light: &GpuLight,
    p: Vec3,
    u: Vec2,
    emission: impl FnOnce(u32, Vec2) -> Vec3,
) -> Option<LightPoint> {
    let kind = light.kind & 0xff;
    if kind == LIGHT_TRIANGLE {
        let su = u.x.sqrt();
        let b = Vec2::new(su * (1.0 - u.y), su * u.y);
        let x = v4(light.a) + b.x * v4(light.b) + b.y * v4(light.c);
        let d = x - p;
        let dist2 = d.length_squared();
        if dist2 <= 0.0 {
            return None;
        }
        let dist = dist2.sqrt();
        let wi = d / dist;
        let nl = v4(light.b).cross(v4(light.c)).normalize();
        let mut cos_l = nl.dot(-wi);
        if light.kind & LIGHT_TWO_SIDED != 0 {
            cos_l = cos_l.abs();
        }
        if cos_l <= 0.0 {
            return None;
        }
        let li = emission(light.b[3].to_bits(), b);
        return Some(LightPoint { wi, dist, li, pdf: dist2 / (cos_l * light.a[3]), delta: false });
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
