//! cornell: the Cornell box, embedded in the binary as the default scene.

use glam::{Quat, Vec3};

use crate::scene::gltf_writer::*;

// ±17° about y as literal quaternions (sin, cos of 8.5°): libm's f32 sin/cos may differ
// by an ulp between platforms, and the committed file must match the generator everywhere.
const ROT_PLUS_17_Y: Quat = Quat::from_xyzw(0.0, 0.147_809_41, 0.0, 0.989_015_9);
const ROT_MINUS_17_Y: Quat = Quat::from_xyzw(0.0, -0.147_809_41, 0.0, 0.989_015_9);

/// A Cornell-like box: y up, room [0,1]^3 open towards +z where the camera stands, walls
/// facing inward, two white boxes and one downward-facing ceiling area light.
pub(super) fn cornell() -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let white = b.add_material(&MaterialDesc::diffuse("white", [0.725, 0.71, 0.68]));
    let red = b.add_material(&MaterialDesc::diffuse("red", [0.63, 0.065, 0.05]));
    let green = b.add_material(&MaterialDesc::diffuse("green", [0.14, 0.45, 0.091]));
    let light = b.add_material(&MaterialDesc::emitter("light", [1.0, 0.85, 0.6], 17.0));

    let v = Vec3::new;
    // Nothing here is textured: leave texture coordinates out.
    let quad = |corners| MeshData::quad(corners).without_uvs();
    // Corners counter-clockwise as seen from inside the room.
    let mut white_walls = quad([v(0., 0., 0.), v(0., 0., 1.), v(1., 0., 1.), v(1., 0., 0.)]); // floor
    white_walls.append(&quad([v(0., 1., 0.), v(1., 1., 0.), v(1., 1., 1.), v(0., 1., 1.)])); // ceiling
    white_walls.append(&quad([v(0., 0., 0.), v(1., 0., 0.), v(1., 1., 0.), v(0., 1., 0.)])); // back
    let red_wall = quad([v(0., 0., 0.), v(0., 1., 0.), v(0., 1., 1.), v(0., 0., 1.)]);
    let green_wall = quad([v(1., 0., 0.), v(1., 0., 1.), v(1., 1., 1.), v(1., 1., 0.)]);
    let room = b.add_mesh(
        "room",
        &[
            PrimitiveDesc { data: &white_walls, material: Some(white), topology: Topology::Triangles },
            PrimitiveDesc { data: &red_wall, material: Some(red), topology: Topology::Triangles },
            PrimitiveDesc { data: &green_wall, material: Some(green), topology: Topology::Triangles },
        ],
    );

    // 0.25 × 0.25 just below the ceiling, facing down (counter-clockwise seen from below).
    let (lo, hi, y) = (0.375, 0.625, 0.998);
    let light_quad = quad([v(lo, y, lo), v(hi, y, lo), v(hi, y, hi), v(lo, y, hi)]);
    let light_mesh = b.add_simple_mesh("ceiling light", &light_quad, Some(light));

    // One unit cube, instanced twice with scale, rotation about y and translation.
    let cube =
        b.add_simple_mesh("box", &MeshData::cuboid(Vec3::splat(-0.5), Vec3::splat(0.5)).without_uvs(), Some(white));

    b.add_node(&NodeDesc { mesh: Some(room), ..NodeDesc::new("room") });
    b.add_node(&NodeDesc { mesh: Some(light_mesh), ..NodeDesc::new("ceiling light") });
    b.add_node(&NodeDesc {
        mesh: Some(cube),
        translation: v(0.68, 0.15, 0.66),
        rotation: ROT_MINUS_17_Y,
        scale: Vec3::splat(0.3),
        ..NodeDesc::new("short box")
    });
    b.add_node(&NodeDesc {
        mesh: Some(cube),
        translation: v(0.33, 0.3, 0.36),
        rotation: ROT_PLUS_17_Y,
        scale: v(0.3, 0.6, 0.3),
        ..NodeDesc::new("tall box")
    });
    let camera = b.add_camera("main", 0.69, Some(1.0));
    b.add_node(&NodeDesc { camera: Some(camera), translation: v(0.5, 0.5, 2.1), ..NodeDesc::new("camera") });
    b
}
