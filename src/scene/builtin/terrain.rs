//! terrain: a large height field for trace benchmarks (generated on demand, not committed).

use glam::{Quat, Vec3};

use crate::scene::gltf_writer::*;

/// A rolling height field of `n × n` quads (2n² triangles; n = 708 gives 1M) under a grid of
/// small emissive tiles: a large scene for trace benchmarks.
pub(super) fn terrain(n: u32) -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let ground = b.add_material(&MaterialDesc::diffuse("ground", [0.5, 0.45, 0.4]));
    let lamp = b.add_material(&MaterialDesc::emitter("lamp", [1.0, 0.9, 0.7], 40.0));
    let height = |x: f32, z: f32| 0.08 * (9.0 * x).sin() * (7.0 * z).cos() + 0.02 * (31.0 * x + 17.0 * z).sin();
    let mut mesh = MeshData::default();
    for j in 0..=n {
        for i in 0..=n {
            let (x, z) = (i as f32 / n as f32, j as f32 / n as f32);
            mesh.positions.push([x, height(x, z), z]);
        }
    }
    let id = |i: u32, j: u32| j * (n + 1) + i;
    let mut indices = Vec::with_capacity(6 * (n * n) as usize);
    for j in 0..n {
        for i in 0..n {
            let (a, b1, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            indices.extend([a, d, c, a, c, b1]);
        }
    }
    mesh.indices = Some(indices);
    let ground_mesh = b.add_simple_mesh("ground", &mesh, Some(ground));
    b.add_node(&NodeDesc { mesh: Some(ground_mesh), ..NodeDesc::new("ground") });
    let mut tiles = MeshData::default();
    for k in 0..8 {
        for l in 0..8 {
            let (x, z) = (0.0625 + k as f32 / 8.0, 0.0625 + l as f32 / 8.0);
            let (s, y) = (0.01, 0.35);
            let v = Vec3::new;
            tiles.append(
                &MeshData::quad([v(x - s, y, z - s), v(x + s, y, z - s), v(x + s, y, z + s), v(x - s, y, z + s)])
                    .without_uvs(),
            );
        }
    }
    let tile_mesh = b.add_simple_mesh("lamps", &tiles, Some(lamp));
    b.add_node(&NodeDesc { mesh: Some(tile_mesh), ..NodeDesc::new("lamps") });
    let camera = b.add_camera("main", 0.8, None);
    b.add_node(&NodeDesc {
        camera: Some(camera),
        translation: Vec3::new(0.5, 0.6, 1.45),
        rotation: Quat::from_rotation_x(-0.45),
        ..NodeDesc::new("camera")
    });
    b
}
