//! The light list: every emissive triangle is an area light, plus the punctual lights. Plain data,
//! uploaded as `GpuLight`s.

use glam::Vec3;

use crate::layout::{GpuLight, LIGHT_PARALLELOGRAM, LIGHT_POINT, LIGHT_SPOT, LIGHT_TRIANGLE, LIGHT_TWO_SIDED};
use crate::scene::{PunctualKind, Scene};

/// All lights of a scene: area lights first (in triangle order), then punctual lights. Two
/// consecutive emissive triangles that make a parallelogram of one untextured material are one
/// light: points drawn over the whole quad keep the sample pattern's stratification, where the
/// choice between two triangles would split it.
pub fn gpu_lights(scene: &Scene) -> Vec<GpuLight> {
    let mut lights = Vec::new();
    let emissive = scene.emissive_triangles();
    let mut i = 0;
    while i < emissive.len() {
        let t = emissive[i];
        let tri = scene.triangles[t as usize];
        let material = &scene.materials[tri.material as usize];
        let sides = if material.double_sided { LIGHT_TWO_SIDED } else { 0 };
        let quad = emissive.get(i + 1).and_then(|&next| {
            let other = scene.triangles[next as usize];
            let mergeable = other.material == tri.material && material.emissive_texture.is_none();
            mergeable
                .then(|| parallelogram(scene.triangle_positions(t as usize), scene.triangle_positions(next as usize)))
                .flatten()
                .map(|corners| (next, corners))
        });
        let (corner, e1, e2, kind, second, area) = match quad {
            Some((next, [a, e1, e2])) => {
                i += 2;
                (a, e1, e2, LIGHT_PARALLELOGRAM, next, e1.cross(e2).length())
            }
            None => {
                i += 1;
                let [a, b, c] = scene.triangle_positions(t as usize);
                let (e1, e2) = (b - a, c - a);
                (a, e1, e2, 0, 0, 0.5 * e1.cross(e2).length())
            }
        };
        if area <= 0.0 || !area.is_finite() {
            continue; // a degenerate emitter cannot be sampled and emits nothing
        }
        lights.push(GpuLight {
            a: [corner.x, corner.y, corner.z, area],
            b: [e1.x, e1.y, e1.z, f32::from_bits(t)],
            c: [e2.x, e2.y, e2.z, f32::from_bits(second)],
            emission: material.emission.to_array(),
            kind: LIGHT_TRIANGLE | kind | sides,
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

/// Two triangles that share an edge and make a parallelogram, as a corner and the two edges from it
/// (their cross product along the first triangle's normal), or None.
fn parallelogram(first: [Vec3; 3], second: [Vec3; 3]) -> Option<[Vec3; 3]> {
    let shared: Vec<Vec3> = first.iter().copied().filter(|p| second.contains(p)).collect();
    let [s1, s2] = shared[..] else { return None };
    let r1 = *first.iter().find(|p| !shared.contains(p))?;
    let r2 = *second.iter().find(|p| !shared.contains(p))?;
    let scale = (s1 - s2).length();
    if (r1 + r2 - s1 - s2).length() > 1e-5 * scale {
        return None;
    }
    let normal = (first[1] - first[0]).cross(first[2] - first[0]);
    let other_normal = (second[1] - second[0]).cross(second[2] - second[0]);
    if normal.dot(other_normal) <= 0.0 {
        return None;
    }
    let (e1, e2) = if (s1 - r1).cross(s2 - r1).dot(normal) > 0.0 { (s1 - r1, s2 - r1) } else { (s2 - r1, s1 - r1) };
    Some([r1, e1, e2])
}

#[cfg(test)]
mod tests {
    use glam::Vec2;

    use super::*;
    use crate::render::gpu_scene::triangle_lights;
    use crate::scene::{Material, Triangle, Vertex};

    /// A scene of the given triangles, each of material `materials[i]` (0: an emitter, 1: another
    /// emitter of the same light, 2: a textured emitter).
    fn scene_of(triangles: &[[Vec3; 3]], materials: &[u32]) -> Scene {
        let emitter = |name: &str| Material { name: name.into(), emission: Vec3::ONE, ..Material::default() };
        let mut scene = Scene {
            materials: vec![emitter("a"), emitter("b"), Material { emissive_texture: Some(0), ..emitter("t") }],
            ..Scene::default()
        };
        for (p, &material) in triangles.iter().zip(materials) {
            let base = scene.vertices.len() as u32;
            let vertex = |position| Vertex { position, normal: Vec3::Z, uv: Vec2::ZERO };
            scene.vertices.extend(p.iter().map(|&q| vertex(q)));
            scene.triangles.push(Triangle { indices: [base, base + 1, base + 2], material });
        }
        scene
    }

    fn corners_of(l: &GpuLight) -> [Vec3; 4] {
        let (a, b, c) = (Vec3::from_slice(&l.a[..3]), Vec3::from_slice(&l.b[..3]), Vec3::from_slice(&l.c[..3]));
        [a, a + b, a + b + c, a + c]
    }

    /// A quad split along either diagonal, in either triangle's vertex order, is one light: its
    /// corners are the quad's, its area the whole, its normal the triangles', and both triangles
    /// map to it.
    #[test]
    fn the_two_triangles_of_a_quad_are_one_parallelogram_light() {
        let [p, q, r, s] = [Vec3::ZERO, Vec3::new(2.0, 0.0, 0.0), Vec3::new(2.5, 1.0, 0.0), Vec3::new(0.5, 1.0, 0.0)];
        let splits = [
            [[p, q, r], [p, r, s]],
            [[q, r, s], [q, s, p]],
            [[r, s, p], [r, p, q]],
            [[p, q, s], [q, r, s]],
            [[s, p, r], [q, r, p]],
        ];
        for split in splits {
            let scene = scene_of(&split, &[0, 0]);
            let lights = gpu_lights(&scene);
            assert_eq!(lights.len(), 1, "{split:?}");
            let l = lights[0];
            assert_ne!(l.kind & LIGHT_PARALLELOGRAM, 0);
            assert!((l.a[3] - 2.0).abs() < 1e-6, "area {}", l.a[3]);
            let corners = corners_of(&l);
            for c in [p, q, r, s] {
                assert!(corners.iter().any(|k| k.distance(c) < 1e-6), "{c} is not a corner of {corners:?}");
            }
            let normal = Vec3::from_slice(&l.b[..3]).cross(Vec3::from_slice(&l.c[..3]));
            assert!(normal.z > 0.0, "the light faces {normal}, its triangles +z");
            assert_eq!(triangle_lights(2, &lights), vec![0, 0]);
        }
    }

    /// What is not one quad of one untextured material stays two triangle lights: a kite, a
    /// folded quad, triangles of two materials, a textured emitter (its texture needs each
    /// triangle's own coordinates), and one triangle turned against the other.
    #[test]
    fn triangles_that_make_no_parallelogram_stay_triangles() {
        let [p, q, r, s] = [Vec3::ZERO, Vec3::new(2.0, 0.0, 0.0), Vec3::new(2.5, 1.0, 0.0), Vec3::new(0.5, 1.0, 0.0)];
        let kite = Vec3::new(0.4, 1.2, 0.0);
        let folded = Vec3::new(0.5, 1.0, 0.3);
        type Case = (&'static str, [[Vec3; 3]; 2], [u32; 2]);
        let cases: [Case; 5] = [
            ("kite", [[p, q, r], [p, r, kite]], [0, 0]),
            ("folded", [[p, q, r], [p, r, folded]], [0, 0]),
            ("two materials", [[p, q, r], [p, r, s]], [0, 1]),
            ("textured", [[p, q, r], [p, r, s]], [2, 2]),
            ("turned", [[p, q, r], [p, s, r]], [0, 0]),
        ];
        for (what, split, materials) in cases {
            let lights = gpu_lights(&scene_of(&split, &materials));
            assert_eq!(lights.len(), 2, "{what}");
            assert!(lights.iter().all(|l| l.kind & LIGHT_PARALLELOGRAM == 0), "{what}");
            assert_eq!(triangle_lights(2, &lights), vec![0, 1], "{what}");
        }
    }
}
