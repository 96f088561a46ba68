//! The light list: every emissive triangle is an area light, plus the punctual lights. Plain data,
//! uploaded as `GpuLight`s.

use crate::layout::{GpuLight, LIGHT_POINT, LIGHT_SPOT, LIGHT_TRIANGLE, LIGHT_TWO_SIDED};
use crate::scene::{PunctualKind, Scene};

/// All lights of a scene: area lights first (in triangle order), then punctual lights.
pub fn gpu_lights(scene: &Scene) -> Vec<GpuLight> {
    let mut lights = Vec::new();
    for t in scene.emissive_triangles() {
        let tri = scene.triangles[t as usize];
        let material = &scene.materials[tri.material as usize];
        let [a, b, c] = scene.triangle_positions(t as usize);
        let (e1, e2) = (b - a, c - a);
        let area = 0.5 * e1.cross(e2).length();
        if area <= 0.0 || !area.is_finite() {
            continue; // a degenerate emitter cannot be sampled and emits nothing
        }
        let sides = if material.double_sided { LIGHT_TWO_SIDED } else { 0 };
        lights.push(GpuLight {
            a: [a.x, a.y, a.z, area],
            b: [e1.x, e1.y, e1.z, f32::from_bits(t)],
            c: [e2.x, e2.y, e2.z, 0.0],
            emission: material.emission.to_array(),
            kind: LIGHT_TRIANGLE | sides,
        });
    }
    for p in &scene.punctual_lights {
        let pos = p.position;
        let light = match p.kind {
            PunctualKind::Point => GpuLight {
                a: [pos.x, pos.y, pos.z, 0.0],
                emission: p.intensity.to_array(),
                kind: LIGHT_POINT,
                ..Default::default()
            },
            PunctualKind::Spot { inner_cone, outer_cone } => {
                let d = p.direction;
                GpuLight {
                    a: [pos.x, pos.y, pos.z, 0.0],
                    b: [d.x, d.y, d.z, outer_cone.cos()],
                    c: [inner_cone.cos(), 0.0, 0.0, 0.0],
                    emission: p.intensity.to_array(),
                    kind: LIGHT_SPOT,
                }
            }
        };
        lights.push(light);
    }
    lights
}
