//! glossy: a hall of polished metal and lacquer lit by many small lights, where which light a
//! point sees depends on the direction it is seen from (the BSDF in the cells, issue 15).

use glam::Vec3;

use super::parts::*;
use crate::scene::gltf_writer::*;

const LAMP_COLOURS: &[(&str, [f32; 3])] = &[
    ("warm", [1.0, 0.78, 0.54]),
    ("neutral", [1.0, 0.95, 0.88]),
    ("cool", [0.7, 0.82, 1.0]),
    ("red", [1.0, 0.3, 0.2]),
];
const LAMP_STRENGTHS: &[f32] = &[20.0, 50.0, 100.0, 200.0];

/// Hall extent: x in ±HALF_X, z in ±HALF_Z, height HEIGHT (metres).
const HALF_X: f32 = 8.0;
const HALF_Z: f32 = 5.0;
const HEIGHT: f32 = 5.0;

/// A 16 × 5 × 10 m hall: a polished steel floor (roughness 0.08), a lacquered back wall
/// (dielectric, roughness 0.15), plaster elsewhere; 96 small ceiling panels between hanging
/// baffles that hide rows of them from most of the floor, two rows of 24 small lamps on the back
/// wall, and glossy boxes (plastic and brushed metal) on the floor. The camera looks down the hall
/// at the floor, where each pixel sees the lights mirrored in it, not the ones above it.
pub(super) fn glossy() -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let plaster = b.add_material(&MaterialDesc::diffuse("plaster", [0.7, 0.7, 0.68]));
    let steel = b.add_material(&MaterialDesc {
        metallic: 1.0,
        roughness: 0.08,
        ..MaterialDesc::diffuse("polished steel", [0.9, 0.9, 0.92])
    });
    let lacquer =
        b.add_material(&MaterialDesc { roughness: 0.15, ..MaterialDesc::diffuse("lacquer", [0.35, 0.05, 0.04]) });
    let plastic = b.add_material(&MaterialDesc { roughness: 0.2, ..MaterialDesc::diffuse("plastic", [0.1, 0.3, 0.6]) });
    let brushed = b.add_material(&MaterialDesc {
        metallic: 1.0,
        roughness: 0.3,
        ..MaterialDesc::diffuse("brushed gold", [0.95, 0.75, 0.4])
    });

    let v = Vec3::new;
    let [east, west, ceiling, floor, south, north] =
        MeshData::room(v(-HALF_X, 0.0, -HALF_Z), v(HALF_X, HEIGHT, HALF_Z)).map(MeshData::without_uvs);
    let mut walls = MeshData::default();
    for face in [&east, &west, &ceiling, &south] {
        walls.append(face);
    }
    // Baffles: 0.1 m thick, 1.2 m deep, across the hall every 2 m.
    let mut baffles = MeshData::default();
    for i in 0..7 {
        let x = -6.0 + 2.0 * i as f32;
        baffles
            .append(&MeshData::cuboid(v(x - 0.05, HEIGHT - 1.2, -HALF_Z), v(x + 0.05, HEIGHT, HALF_Z)).without_uvs());
    }
    let mut plastic_boxes = MeshData::default();
    let mut gold_boxes = MeshData::default();
    for (i, (lo, hi)) in [
        (v(-5.0, 0.0, -2.5), v(-4.0, 1.2, -1.5)),
        (v(-1.5, 0.0, -3.5), v(-0.3, 0.8, -2.3)),
        (v(1.0, 0.0, -1.0), v(2.0, 0.5, 0.0)),
        (v(3.5, 0.0, -3.0), v(4.7, 1.6, -1.8)),
        (v(-3.0, 0.0, 0.5), v(-2.2, 0.6, 1.3)),
    ]
    .into_iter()
    .enumerate()
    {
        let target = if i % 2 == 0 { &mut plastic_boxes } else { &mut gold_boxes };
        target.append(&MeshData::cuboid(lo, hi).without_uvs());
    }
    let part = |data, material| PrimitiveDesc { data, material: Some(material), topology: Topology::Triangles };
    let hall = b.add_mesh(
        "hall",
        &[
            part(&walls, plaster),
            part(&baffles, plaster),
            part(&floor, steel),
            part(&north, lacquer),
            part(&plastic_boxes, plastic),
            part(&gold_boxes, brushed),
        ],
    );
    add_mesh_node(&mut b, "hall", hall);

    let mut c = Choices::new(0x676c_6f73); // "glos"
    let mut lamps = EmitterPalette::new("lamp", LAMP_COLOURS, LAMP_STRENGTHS);
    // Ceiling panels: 16 across (two between each pair of baffles), 6 deep.
    for i in 0..16 {
        for j in 0..6 {
            let centre = v(-7.5 + i as f32, HEIGHT - 0.01, -4.0 + 1.6 * j as f32);
            lamps.add_random(&mut c, &down_facing_square(centre, 0.12));
        }
    }
    // Back-wall lamps, facing the camera, at two heights.
    for i in 0..24 {
        for y in [1.5, 3.2] {
            let centre = v(-7.5 + 15.0 * i as f32 / 23.0, y, -HALF_Z + 0.01);
            lamps.add_random(&mut c, &facade_rect(centre, Vec3::Z, 0.18, 0.18));
        }
    }
    let lamp_mesh = lamps.add_to(&mut b);
    add_mesh_node(&mut b, "lamps", lamp_mesh);
    add_look_at_camera(&mut b, "main", v(0.0, 2.4, 4.7), v(0.0, 0.0, -1.5), 0.9);
    b
}
