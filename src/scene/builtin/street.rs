//! street: an open city block grid with many lights of very different power.

use glam::Vec3;

use super::parts::*;
use crate::scene::gltf_writer::*;

/// City blocks across (x) and along (z) the streets, a block's side and a street's width, in
/// metres.
const STREET_BLOCKS_X: usize = 4;
const STREET_BLOCKS_Z: usize = 6;
const STREET_BLOCK: f32 = 40.0;
const STREET_WIDTH: f32 = 16.0;
const STREET_PITCH: f32 = STREET_BLOCK + STREET_WIDTH;
const STREET_CURB: f32 = 0.15;
const STREET_STOREY: f32 = 3.2;

/// Lit windows: four kinds of light behind the glass, at strengths spanning more than four
/// decades (a TV in a dark room to a shop window), so that power alone is a poor guide to which
/// light matters.
const WINDOW_COLOURS: &[(&str, [f32; 3])] = &[
    ("incandescent", [1.0, 0.7, 0.4]),
    ("neutral", [1.0, 0.92, 0.8]),
    ("fluorescent", [0.85, 0.95, 1.0]),
    ("tv", [0.35, 0.5, 1.0]),
];
const WINDOW_STRENGTHS: &[f32] = &[0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0];
const LAMP_COLOURS: &[(&str, [f32; 3])] = &[("sodium", [1.0, 0.62, 0.25]), ("led", [0.9, 0.95, 1.0])];
const LAMP_STRENGTHS: &[f32] = &[400.0];
const SIGN_COLOURS: &[(&str, [f32; 3])] = &[
    ("red", [1.0, 0.1, 0.15]),
    ("green", [0.2, 1.0, 0.3]),
    ("blue", [0.2, 0.4, 1.0]),
    ("magenta", [1.0, 0.2, 0.9]),
    ("yellow", [1.0, 0.85, 0.1]),
];
const SIGN_STRENGTHS: &[f32] = &[30.0];

/// The outward normals of a box's four walls.
const FACADES: [Vec3; 4] = [Vec3::X, Vec3::NEG_X, Vec3::Z, Vec3::NEG_Z];

/// The corner of block (bx, bz) with the smallest coordinates, on the ground.
fn block_origin(bx: usize, bz: usize) -> Vec3 {
    Vec3::new(STREET_WIDTH + bx as f32 * STREET_PITCH, 0.0, STREET_WIDTH + bz as f32 * STREET_PITCH)
}

/// Four buildings per block, one per quarter, each set back 1–3 m from its quarter's edges,
/// 3–10 storeys high with an occasional tower of up to 25: boxes `(min, max)`.
fn street_buildings(c: &mut Choices) -> Vec<(Vec3, Vec3)> {
    let quarter = 0.5 * STREET_BLOCK;
    let mut buildings = Vec::new();
    for bz in 0..STREET_BLOCKS_Z {
        for bx in 0..STREET_BLOCKS_X {
            for q in 0..4 {
                let o =
                    block_origin(bx, bz) + Vec3::new((q % 2) as f32 * quarter, STREET_CURB, (q / 2) as f32 * quarter);
                let lo = o + Vec3::new(c.range(1.0, 3.0), 0.0, c.range(1.0, 3.0));
                let mut storeys = 3 + c.below(8);
                if c.chance(0.15) {
                    storeys += 6 + c.below(10);
                }
                let height = storeys as f32 * STREET_STOREY + 0.8; // + a parapet
                let hi = o + Vec3::new(quarter - c.range(1.0, 3.0), height, quarter - c.range(1.0, 3.0));
                buildings.push((lo, hi));
            }
        }
    }
    buildings
}

/// The face of box `(lo, hi)` with outward normal `n`: its centre and its width along the face.
fn facade(lo: Vec3, hi: Vec3, n: Vec3) -> (Vec3, f32) {
    let half = 0.5 * (hi - lo);
    let centre = 0.5 * (lo + hi) + n * half;
    let width = 2.0 * half.dot(Vec3::Y.cross(n).abs());
    (Vec3::new(centre.x, lo.y, centre.z), width)
}

/// A grid of window slots on every facade, one per storey and ~3 m of width; 40% of the slots
/// are lit (60% of the wider, taller shop windows on the ground floor). Lit windows are quads
/// 5 cm in front of the wall.
fn street_windows(buildings: &[(Vec3, Vec3)], c: &mut Choices) -> EmitterPalette {
    let mut windows = EmitterPalette::new("window", WINDOW_COLOURS, WINDOW_STRENGTHS);
    for &(lo, hi) in buildings {
        let storeys = ((hi.y - lo.y) / STREET_STOREY) as usize;
        for n in FACADES {
            let (base, width) = facade(lo, hi, n);
            let tangent = Vec3::Y.cross(n);
            let columns = (((width - 2.0) / 3.0) as usize).max(1);
            let spacing = width / columns as f32;
            for storey in 0..storeys {
                let shop = storey == 0;
                let (w, h, sill, p) =
                    if shop { ((spacing - 0.6).min(2.8), 2.2, 0.4, 0.6) } else { (1.4, 1.6, 0.9, 0.4) };
                for col in 0..columns {
                    if !c.chance(p) {
                        continue;
                    }
                    let along = (col as f32 + 0.5) * spacing - 0.5 * width;
                    let y = storey as f32 * STREET_STOREY + sill + 0.5 * h;
                    let centre = base + tangent * along + Vec3::new(0.0, y, 0.0) + n * 0.05;
                    windows.add_random(c, &facade_rect(centre, n, w, h));
                }
            }
        }
    }
    windows
}

/// Street lamps 1 m outside each block's edge, three per side: a pole, an arm's worth out over
/// the street a housing, and under it a bright down-facing 0.6 m square.
fn street_lamps(c: &mut Choices) -> (MeshData, EmitterPalette) {
    let mut poles = MeshData::default();
    let mut heads = EmitterPalette::new("street lamp", LAMP_COLOURS, LAMP_STRENGTHS);
    let height = 6.0;
    for bz in 0..STREET_BLOCKS_Z {
        for bx in 0..STREET_BLOCKS_X {
            let centre = block_origin(bx, bz) + Vec3::new(0.5, 0.0, 0.5) * STREET_BLOCK;
            for n in FACADES {
                let tangent = Vec3::Y.cross(n);
                for k in [-1.0, 0.0, 1.0] {
                    let foot = centre + n * (0.5 * STREET_BLOCK + 1.0) + tangent * (10.0 * k);
                    let pole = Vec3::new(0.08, 0.0, 0.08);
                    poles.append(&MeshData::cuboid(foot - pole, foot + pole + Vec3::Y * height).without_uvs());
                    let head = foot + n * 1.0 + Vec3::Y * height;
                    let housing = Vec3::new(0.35, 0.0, 0.35);
                    poles.append(&MeshData::cuboid(head - housing, head + housing + Vec3::Y * 0.15).without_uvs());
                    let light = down_facing_square(head - Vec3::Y * 0.01, 0.3);
                    heads.add_random(c, &light);
                }
            }
        }
    }
    (poles, heads)
}

/// Ten large, bright signs over shop fronts, on distinct facades.
fn street_signs(buildings: &[(Vec3, Vec3)], c: &mut Choices) -> EmitterPalette {
    let mut signs = EmitterPalette::new("sign", SIGN_COLOURS, SIGN_STRENGTHS);
    let mut used = Vec::new();
    while used.len() < 10 {
        let (b, f) = (c.below(buildings.len()), c.below(4));
        if used.contains(&(b, f)) {
            continue;
        }
        used.push((b, f));
        let (lo, hi) = buildings[b];
        let n = FACADES[f];
        let (base, _) = facade(lo, hi, n);
        // Above the shop windows, 15 cm out: in front of any first-floor window.
        let centre = base + Vec3::new(0.0, STREET_STOREY + 0.3, 0.0) + n * 0.15;
        signs.add_random(c, &facade_rect(centre, n, 6.0, 1.6));
    }
    signs
}

/// A small city: 4 × 6 blocks of four buildings each between 16 m streets, lit windows, street
/// lamps and signs, ~5,800 quads that are one light each. Open (much is visible from the street)
/// and with light powers spanning four decades: the case where power-proportional sampling
/// should already do well and a guide must not do worse.
pub(super) fn street() -> GltfBuilder {
    let mut c = Choices::new(0x7374_7265_6574); // "street"
    let buildings = street_buildings(&mut c);
    let windows = street_windows(&buildings, &mut c);
    let (poles, lamps) = street_lamps(&mut c);
    let signs = street_signs(&buildings, &mut c);

    let mut b = GltfBuilder::new();
    let asphalt = b.add_material(&MaterialDesc::diffuse("asphalt", [0.08, 0.08, 0.09]));
    let pavement = b.add_material(&MaterialDesc::diffuse("pavement", [0.35, 0.34, 0.32]));
    let metal = b.add_material(&MaterialDesc::diffuse("lamp post", [0.2, 0.2, 0.2]));
    let facade_colours = [
        ("brick", [0.45, 0.22, 0.15]),
        ("concrete", [0.5, 0.5, 0.48]),
        ("sandstone", [0.62, 0.52, 0.38]),
        ("slate", [0.25, 0.27, 0.3]),
    ];
    let mut facade_meshes = vec![MeshData::default(); facade_colours.len()];
    for &(lo, hi) in &buildings {
        facade_meshes[c.below(facade_colours.len())].append(&MeshData::cuboid(lo, hi).without_uvs());
    }
    let mut kerbs = MeshData::default();
    for bz in 0..STREET_BLOCKS_Z {
        for bx in 0..STREET_BLOCKS_X {
            let o = block_origin(bx, bz);
            let top = Vec3::new(STREET_BLOCK, STREET_CURB, STREET_BLOCK);
            kerbs.append(&MeshData::cuboid(o, o + top).without_uvs());
        }
    }
    let (x_end, z_end) =
        (STREET_WIDTH + STREET_BLOCKS_X as f32 * STREET_PITCH, STREET_WIDTH + STREET_BLOCKS_Z as f32 * STREET_PITCH);
    let v = Vec3::new;
    let ground = MeshData::quad([
        v(-50.0, 0.0, -50.0),
        v(-50.0, 0.0, z_end + 50.0),
        v(x_end + 50.0, 0.0, z_end + 50.0),
        v(x_end + 50.0, 0.0, -50.0),
    ])
    .without_uvs();

    let facade_materials: Vec<usize> =
        facade_colours.iter().map(|&(name, rgb)| b.add_material(&MaterialDesc::diffuse(name, rgb))).collect();
    let part = |data, material| PrimitiveDesc { data, material: Some(material), topology: Topology::Triangles };
    let mut city = vec![part(&ground, asphalt), part(&kerbs, pavement), part(&poles, metal)];
    for (data, &material) in facade_meshes.iter().zip(&facade_materials) {
        if !data.positions.is_empty() {
            city.push(part(data, material));
        }
    }
    let city_mesh = b.add_mesh("city", &city);
    add_mesh_node(&mut b, "city", city_mesh);
    for (name, palette) in [("windows", windows), ("street lamps", lamps), ("signs", signs)] {
        let mesh = palette.add_to(&mut b);
        add_mesh_node(&mut b, name, mesh);
    }

    // "main": eye height in the middle of the third street along z, near its end, looking down
    // it (slightly up, towards the lit facades).
    let x = 2.0 * STREET_PITCH + 0.5 * STREET_WIDTH;
    let eye = v(x, 1.7, z_end - 4.0);
    add_look_at_camera(&mut b, "main", eye, v(x + 3.0, 8.0, 0.0), 0.9);
    b
}
