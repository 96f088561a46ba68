//! maze: many lights, almost all of them occluded from any one room.

use glam::Vec3;

use super::parts::*;
use crate::scene::gltf_writer::*;

/// Rooms per side of the maze, and the side of one room; tests place their probes with these.
pub const MAZE_ROOMS: usize = 10;
pub const MAZE_ROOM_SIZE: f32 = 2.0;
const MAZE_HEIGHT: f32 = 1.0;
const MAZE_WALL: f32 = 0.1;
const MAZE_DOOR_WIDTH: f32 = 0.5;
const MAZE_DOOR_HEIGHT: f32 = 0.8;

/// Ceiling-light colours and strengths: two decades of strength, so that a light's power says
/// little about whether it matters (visibility does).
const MAZE_LAMP_COLOURS: &[(&str, [f32; 3])] = &[
    ("warm", [1.0, 0.78, 0.54]),
    ("neutral", [1.0, 0.95, 0.88]),
    ("cool", [0.75, 0.85, 1.0]),
    ("red", [1.0, 0.3, 0.2]),
    ("green", [0.35, 1.0, 0.45]),
    ("blue", [0.3, 0.45, 1.0]),
];
const MAZE_LAMP_STRENGTHS: &[f32] = &[2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0];

/// The doorways of the maze, as the doorway's centre along its wall (None: solid wall).
/// `east[j * n + i]` is in the wall between rooms (i, j) and (i + 1, j) (at x = (i + 1)·size),
/// `north[j * n + i]` between (i, j) and (i, j + 1) (at z = (j + 1)·size).
struct MazeDoors {
    east: Vec<Option<f32>>,
    north: Vec<Option<f32>>,
}

/// A spanning tree over the n × n rooms by randomized depth-first search (the "recursive
/// backtracker"): every room is reachable, by exactly one path, so doorways rarely line up and
/// most rooms are out of sight of each other. Each doorway sits at a random place along its
/// wall, which breaks the remaining straight lines of sight.
fn maze_doors(n: usize, c: &mut Choices) -> MazeDoors {
    let mut doors = MazeDoors { east: vec![None; n * n], north: vec![None; n * n] };
    let margin = 0.5 * MAZE_WALL + 0.5 * MAZE_DOOR_WIDTH + 0.15;
    let mut visited = vec![false; n * n];
    visited[0] = true;
    let mut stack = vec![(0usize, 0usize)];
    while let Some(&(i, j)) = stack.last() {
        let mut next = Vec::with_capacity(4);
        if i + 1 < n && !visited[j * n + i + 1] {
            next.push((i + 1, j));
        }
        if i > 0 && !visited[j * n + i - 1] {
            next.push((i - 1, j));
        }
        if j + 1 < n && !visited[(j + 1) * n + i] {
            next.push((i, j + 1));
        }
        if j > 0 && !visited[(j - 1) * n + i] {
            next.push((i, j - 1));
        }
        if next.is_empty() {
            stack.pop();
            continue;
        }
        let (a, b) = next[c.below(next.len())];
        let along = c.range(margin, MAZE_ROOM_SIZE - margin);
        if a != i {
            doors.east[j * n + i.min(a)] = Some(along);
        } else {
            doors.north[j.min(b) * n + i] = Some(along);
        }
        visited[b * n + a] = true;
        stack.push((a, b));
    }
    doors
}

/// A wall on the grid line `line` (x = line when `along_z`, else z = line) from `from` to `to`
/// along it, as closed outward-facing boxes (no light leaks through seams); with a doorway
/// centred at `door`, three boxes: either side of it and the lintel above.
fn maze_wall(along_z: bool, line: f32, from: f32, to: f32, door: Option<f32>, out: &mut MeshData) {
    let h = 0.5 * MAZE_WALL;
    let mut piece = |a: f32, b: f32, y0: f32, y1: f32| {
        let (lo, hi) = if along_z {
            (Vec3::new(line - h, y0, a), Vec3::new(line + h, y1, b))
        } else {
            (Vec3::new(a, y0, line - h), Vec3::new(b, y1, line + h))
        };
        out.append(&MeshData::cuboid(lo, hi).without_uvs());
    };
    match door {
        None => piece(from, to, 0.0, MAZE_HEIGHT),
        Some(centre) => {
            let (l, r) = (centre - 0.5 * MAZE_DOOR_WIDTH, centre + 0.5 * MAZE_DOOR_WIDTH);
            piece(from, l, 0.0, MAZE_HEIGHT);
            piece(r, to, 0.0, MAZE_HEIGHT);
            piece(l, r, MAZE_DOOR_HEIGHT, MAZE_HEIGHT);
        }
    }
}

/// Every wall of the maze. Walls run the full length of their grid segment plus half a wall
/// thickness at each end, so walls meeting at a corner overlap instead of leaving a crack.
fn maze_walls(n: usize, doors: &MazeDoors) -> MeshData {
    let (s, h) = (MAZE_ROOM_SIZE, 0.5 * MAZE_WALL);
    let mut walls = MeshData::default();
    for k in 0..=n {
        let line = k as f32 * s;
        let inner = k > 0 && k < n;
        for m in 0..n {
            let from = m as f32 * s;
            let (lo, hi) = (from - h, from + s + h);
            // x = line, between rooms (k - 1, m) and (k, m).
            let door = if inner { doors.east[m * n + k - 1] } else { None };
            maze_wall(true, line, lo, hi, door.map(|d| from + d), &mut walls);
            // z = line, between rooms (m, k - 1) and (m, k).
            let door = if inner { doors.north[(k - 1) * n + m] } else { None };
            maze_wall(false, line, lo, hi, door.map(|d| from + d), &mut walls);
        }
    }
    walls
}

/// 4–8 small down-facing lights on each room's ceiling, in distinct cells of a 3 × 3 grid (so
/// they never overlap), of random size, colour and strength.
fn maze_lamps(n: usize, c: &mut Choices) -> EmitterPalette {
    let mut lamps = EmitterPalette::new("maze lamp", MAZE_LAMP_COLOURS, MAZE_LAMP_STRENGTHS);
    let margin = 0.25;
    let cell = (MAZE_ROOM_SIZE - 2.0 * margin) / 3.0;
    let y = MAZE_HEIGHT - 0.005;
    for j in 0..n {
        for i in 0..n {
            let mut cells: [usize; 9] = std::array::from_fn(|k| k);
            let count = 4 + c.below(5);
            for k in 0..count {
                let pick = k + c.below(9 - k);
                cells.swap(k, pick);
                let (cx, cz) = ((cells[k] % 3) as f32, (cells[k] / 3) as f32);
                let x = i as f32 * MAZE_ROOM_SIZE + margin + (cx + 0.5) * cell + c.range(-0.1, 0.1);
                let z = j as f32 * MAZE_ROOM_SIZE + margin + (cz + 0.5) * cell + c.range(-0.1, 0.1);
                let half = c.range(0.04, 0.1);
                lamps.add_random(c, &down_facing_square(Vec3::new(x, y, z), half));
            }
        }
    }
    lamps
}

/// A maze of `MAZE_ROOMS`² rooms (each `MAZE_ROOM_SIZE` square, ceiling height 1) joined by
/// doorways along a spanning tree, with ~600 small ceiling lights (quads: one light each): from
/// any one room nearly every light is hidden behind walls. The case guiding is for: a sampler
/// that ignores visibility wastes almost every shadow ray here.
pub(super) fn maze() -> GltfBuilder {
    let n = MAZE_ROOMS;
    let mut c = Choices::new(0x6d61_7a65); // "maze"
    let doors = maze_doors(n, &mut c);
    let lamps = maze_lamps(n, &mut c);

    let mut b = GltfBuilder::new();
    let plaster = b.add_material(&MaterialDesc::diffuse("plaster", [0.7, 0.68, 0.64]));
    let floor_material = b.add_material(&MaterialDesc::diffuse("floor", [0.4, 0.33, 0.27]));
    let ceiling_material = b.add_material(&MaterialDesc::diffuse("ceiling", [0.8, 0.8, 0.8]));

    let size = n as f32 * MAZE_ROOM_SIZE;
    let v = Vec3::new;
    let walls = maze_walls(n, &doors);
    // Counter-clockwise seen from above, and from below.
    let floor = MeshData::quad([v(0., 0., 0.), v(0., 0., size), v(size, 0., size), v(size, 0., 0.)]).without_uvs();
    let ceiling = MeshData::quad([
        v(0., MAZE_HEIGHT, 0.),
        v(size, MAZE_HEIGHT, 0.),
        v(size, MAZE_HEIGHT, size),
        v(0., MAZE_HEIGHT, size),
    ])
    .without_uvs();
    let part = |data, material| PrimitiveDesc { data, material: Some(material), topology: Topology::Triangles };
    let building =
        b.add_mesh("maze", &[part(&walls, plaster), part(&floor, floor_material), part(&ceiling, ceiling_material)]);
    add_mesh_node(&mut b, "maze", building);
    let lamp_mesh = lamps.add_to(&mut b);
    add_mesh_node(&mut b, "lamps", lamp_mesh);

    // "main": in the middle room, against the wall opposite one of its doorways, looking
    // through it, so the neighbouring room is in view.
    let m = n / 2;
    let s = MAZE_ROOM_SIZE;
    let centre = v((m as f32 + 0.5) * s, 0.0, (m as f32 + 0.5) * s);
    let (door, outward) = [
        (doors.east[m * n + m].map(|d| v((m + 1) as f32 * s, 0.0, m as f32 * s + d)), Vec3::X),
        (doors.north[m * n + m].map(|d| v(m as f32 * s + d, 0.0, (m + 1) as f32 * s)), Vec3::Z),
        (doors.east[m * n + m - 1].map(|d| v(m as f32 * s, 0.0, m as f32 * s + d)), -Vec3::X),
        (doors.north[(m - 1) * n + m].map(|d| v(m as f32 * s + d, 0.0, m as f32 * s)), -Vec3::Z),
    ]
    .into_iter()
    .find_map(|(door, outward)| door.map(|d| (d, outward)))
    .expect("a spanning tree reaches every room");
    let eye = centre - outward * (0.5 * s - 0.3) + v(0.0, 0.55, 0.0);
    add_look_at_camera(&mut b, "main", eye, door + v(0.0, 0.45, 0.0), 1.0);
    b
}
