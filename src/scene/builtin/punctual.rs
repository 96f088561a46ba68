//! punctual: point and spot lights only.

use glam::Vec3;

use super::parts::*;
use crate::scene::gltf_writer::*;

/// (name, position, colour, intensity) of the point lights: a ring at varied heights.
const POINT_LIGHTS: &[(&str, [f32; 3], [f32; 3], f32)] = &[
    ("point warm", [4.5, 1.0, 0.0], [1.0, 0.75, 0.5], 6.0),
    ("point red", [3.2, 2.2, 3.2], [1.0, 0.2, 0.15], 4.0),
    ("point white", [0.0, 3.0, 4.5], [1.0, 1.0, 1.0], 10.0),
    ("point green", [-3.2, 1.5, 3.2], [0.3, 1.0, 0.35], 3.0),
    ("point cyan", [-4.5, 0.6, 0.0], [0.3, 0.9, 1.0], 2.0),
    ("point blue", [-3.2, 2.6, -3.2], [0.25, 0.35, 1.0], 8.0),
    ("point amber", [0.0, 1.2, -4.5], [1.0, 0.6, 0.1], 5.0),
    ("point violet", [3.2, 3.2, -3.2], [0.7, 0.3, 1.0], 12.0),
];

/// (name, position, target, colour, intensity, inner, outer cone half-angle): ceiling spots
/// aimed at the floor and wall spots aimed across the room; every other one with inner = 0,
/// the smoothest falloff, the rest with sharper edges.
type SpotSpec = (&'static str, [f32; 3], [f32; 3], [f32; 3], f32, f32, f32);
const SPOT_LIGHTS: &[SpotSpec] = &[
    ("spot floor nw", [-4.0, 3.9, -4.0], [-4.5, 0.0, -3.0], [1.0, 0.9, 0.8], 30.0, 0.0, 0.35),
    ("spot floor n", [0.0, 3.9, -4.0], [0.5, 0.0, -4.5], [1.0, 0.5, 0.2], 20.0, 0.4, 0.5),
    ("spot floor ne", [4.0, 3.9, -4.0], [4.5, 0.0, -4.8], [0.4, 1.0, 0.5], 25.0, 0.0, 0.6),
    ("spot floor sw", [-4.0, 3.9, 4.0], [-3.0, 0.0, 4.5], [0.5, 0.6, 1.0], 40.0, 0.2, 0.25),
    ("spot floor centre", [0.0, 3.9, 0.0], [0.2, 0.0, 0.3], [1.0, 1.0, 1.0], 15.0, 0.0, 0.8),
    ("spot floor se", [4.0, 3.9, 4.0], [3.5, 0.0, 3.0], [1.0, 0.3, 0.8], 25.0, 0.3, 0.45),
    ("spot west wall", [-5.9, 2.5, 0.0], [6.0, 1.5, 1.0], [1.0, 0.8, 0.3], 60.0, 0.2, 0.25),
    ("spot east wall", [5.9, 2.5, -2.0], [-6.0, 1.0, -2.5], [0.3, 0.8, 1.0], 50.0, 0.0, 0.3),
    ("spot back wall", [0.0, 3.0, 5.9], [0.0, 2.0, -6.0], [1.0, 1.0, 0.9], 80.0, 0.15, 0.2),
    ("spot grazing", [2.0, 1.0, -5.9], [1.0, 0.0, 0.0], [0.9, 0.2, 0.2], 20.0, 0.0, 0.6),
];

/// A closed 12 × 4 × 12 m hall with four pillars and three crates, lit only by
/// KHR_lights_punctual lights: 8 points and 10 spots. Nothing emits. Tests the units of point and
/// spot intensity, the spot cone falloff (smooth with inner = 0, sharper otherwise) and delta
/// lights in the samplers.
pub(super) fn punctual() -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let plaster = b.add_material(&MaterialDesc::diffuse("plaster", [0.75, 0.73, 0.7]));
    let tiles = b.add_material(&MaterialDesc::diffuse("floor", [0.5, 0.5, 0.52]));
    let stone = b.add_material(&MaterialDesc::diffuse("stone", [0.6, 0.55, 0.5]));
    let wood = b.add_material(&MaterialDesc::diffuse("crate", [0.55, 0.4, 0.25]));

    let v = Vec3::new;
    let [east, west, ceiling, floor, south, north] =
        MeshData::room(v(-6.0, 0.0, -6.0), v(6.0, 4.0, 6.0)).map(MeshData::without_uvs);
    let mut walls = MeshData::default();
    for face in [&east, &west, &ceiling, &south, &north] {
        walls.append(face);
    }
    let mut pillars = MeshData::default();
    for (x, z) in [(-3.0, -3.0), (3.0, -3.0), (-3.0, 3.0), (3.0, 3.0)] {
        pillars.append(&MeshData::cuboid(v(x - 0.3, 0.0, z - 0.3), v(x + 0.3, 4.0, z + 0.3)).without_uvs());
    }
    let mut crates = MeshData::default();
    for (lo, hi) in [
        (v(-1.5, 0.0, -1.0), v(-0.5, 1.0, 0.0)),
        (v(1.0, 0.0, 1.2), v(2.2, 0.6, 2.0)),
        (v(-4.8, 0.0, -0.8), v(-4.0, 1.6, 0.6)),
    ] {
        crates.append(&MeshData::cuboid(lo, hi).without_uvs());
    }
    let part = |data, material| PrimitiveDesc { data, material: Some(material), topology: Topology::Triangles };
    let hall =
        b.add_mesh("hall", &[part(&walls, plaster), part(&floor, tiles), part(&pillars, stone), part(&crates, wood)]);
    add_mesh_node(&mut b, "hall", hall);

    for &(name, position, color, intensity) in POINT_LIGHTS {
        let light = b.add_light(&LightDesc { name: name.into(), kind: LightKind::Point, color, intensity });
        b.add_node(&NodeDesc { light: Some(light), translation: position.into(), ..NodeDesc::new(name) });
    }
    for &(name, position, target, color, intensity, inner_cone, outer_cone) in SPOT_LIGHTS {
        let light = b.add_light(&LightDesc {
            name: name.into(),
            kind: LightKind::Spot { inner_cone, outer_cone },
            color,
            intensity,
        });
        b.add_node(&NodeDesc {
            light: Some(light),
            translation: position.into(),
            rotation: look_rotation(Vec3::from(target) - Vec3::from(position)),
            ..NodeDesc::new(name)
        });
    }
    add_look_at_camera(&mut b, "main", v(0.0, 1.7, 5.5), v(0.0, 1.2, -3.0), 1.0);
    b
}
