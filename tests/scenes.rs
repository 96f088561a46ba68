//! The built-in evaluation scenes under `scenes/` keep their promises: lights of the stated
//! kinds and counts, the stated spread of power, the maze's occlusion, samplers, cameras, size.
//! (`tests/gltf.rs` checks that each file is exactly what the generator writes.)

use std::path::PathBuf;

use glam::Vec3;
use serde_json::Value;
use shadowguide::bvh::Bvh;
use shadowguide::layout::{GpuHit, GpuRay, MISS};
use shadowguide::render::gpu_scene::triangle_corners;
use shadowguide::render::SceneArrays;
use shadowguide::scene::builtin::{self, MAZE_ROOMS, MAZE_ROOM_SIZE};
use shadowguide::scene::{load_gltf, PunctualKind, Scene, Wrap};

fn scene_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("scenes/{name}.gltf"))
}

/// Loads a committed scene, which must load without warnings and have a camera "main".
fn load(name: &str) -> Scene {
    let scene = load_gltf(&scene_path(name)).unwrap();
    assert!(scene.warnings.is_empty(), "{name}: {:?}", scene.warnings);
    scene.camera(Some("main")).unwrap_or_else(|e| panic!("{name}: {e}"));
    scene
}

fn luminance(rgb: Vec3) -> f32 {
    rgb.dot(Vec3::new(0.2126, 0.7152, 0.0722))
}

fn area(scene: &Scene, t: u32) -> f32 {
    let [a, b, c] = scene.triangle_positions(t as usize);
    0.5 * (b - a).cross(c - a).length()
}

fn geometric_normal(scene: &Scene, t: u32) -> Vec3 {
    let [a, b, c] = scene.triangle_positions(t as usize);
    (b - a).cross(c - a).normalize()
}

fn centroid(scene: &Scene, t: u32) -> Vec3 {
    let [a, b, c] = scene.triangle_positions(t as usize);
    (a + b + c) / 3.0
}

fn emission(scene: &Scene, t: u32) -> Vec3 {
    scene.materials[scene.triangles[t as usize].material as usize].emission
}

/// Closest hit from `origin` along `dir` (normalized here).
fn closest_hit(bvh: &Bvh, origin: Vec3, dir: Vec3) -> GpuHit {
    let ray = GpuRay { origin: origin.to_array(), tmin: 0.0, dir: dir.normalize().to_array(), tmax: f32::INFINITY };
    bvh.trace(&ray, false)
}

/// Whether anything blocks the segment from `from` to `to`; the segment stops short by 1e-3 of
/// its length so the light at `to` does not block itself.
fn occluded(bvh: &Bvh, from: Vec3, to: Vec3) -> bool {
    let d = to - from;
    let length = d.length();
    let ray = GpuRay { origin: from.to_array(), tmin: 0.0, dir: (d / length).to_array(), tmax: length * (1.0 - 1e-3) };
    bvh.trace(&ray, true).tri != MISS
}

// ---------------------------------------------------------------------------------------

#[test]
fn committed_scenes_are_under_10_mb_and_have_a_main_camera() {
    for name in builtin::NAMES {
        let bytes = std::fs::metadata(scene_path(name)).unwrap().len();
        assert!(bytes < 10_000_000, "{name}.gltf is {bytes} bytes");
        load(name);
    }
}

/// Their emitters hang in front of walls and ceilings, never in their planes (see
/// `emitters_in_the_plane_of_a_surface_are_reported`).
#[test]
fn no_builtin_emitter_lies_on_another_surface() {
    for name in builtin::NAMES {
        let arrays = SceneArrays::build(&load(name)).unwrap();
        assert_eq!(arrays.emitters_on_surfaces(), Vec::<u32>::new(), "{name}");
    }
}

#[test]
fn maze_has_over_a_thousand_ceiling_lights_spanning_two_decades() {
    let scene = load("maze");
    let emissive = scene.emissive_triangles();
    assert!((1000..=1600).contains(&emissive.len()), "{} emissive triangles", emissive.len());
    for &t in &emissive {
        let material = &scene.materials[scene.triangles[t as usize].material as usize];
        assert!(!material.double_sided, "{}", material.name);
        let n = geometric_normal(&scene, t);
        assert!(n.abs_diff_eq(Vec3::NEG_Y, 1e-5), "light {t} faces {n}");
        let y = centroid(&scene, t).y;
        assert!(y > 0.99 && y < 1.0, "light {t} at height {y}");
    }
    let lum: Vec<f32> = emissive.iter().map(|&t| luminance(emission(&scene, t))).collect();
    let (lo, hi) = lum.iter().fold((f32::INFINITY, 0f32), |(lo, hi), &l| (lo.min(l), hi.max(l)));
    assert!(lo > 0.0 && hi / lo >= 50.0, "luminance {lo}..{hi}");
}

#[test]
fn maze_main_camera_looks_through_a_doorway() {
    let scene = load("maze");
    let bvh = Bvh::build(&triangle_corners(&scene)).unwrap();
    let camera = scene.camera(Some("main")).unwrap();
    let eye = camera.position();
    let forward = -camera.camera_to_world.z_axis.truncate();
    let room = (eye / MAZE_ROOM_SIZE).floor();
    // The view axis leaves the camera's room: the first thing it hits is past the room's walls.
    let hit = closest_hit(&bvh, eye, forward);
    assert_ne!(hit.tri, MISS);
    let seen = eye + forward.normalize() * hit.t;
    let seen_room = (seen / MAZE_ROOM_SIZE).floor();
    assert!(
        (seen_room.x, seen_room.z) != (room.x, room.z),
        "the view axis from {eye} ends at {seen}, in the camera's own room"
    );
}

/// Panics unless the segment `from` → `to` crosses every wall line of the maze where a doorway
/// can be: below the door height (0.8) and away from the rooms' corners (doorways keep 0.45
/// from them). A visible light elsewhere means light leaks through a seam.
fn assert_through_doorways(from: Vec3, to: Vec3) {
    let d = to - from;
    for (axis, other) in [(0, 2), (2, 0)] {
        let (a, b) = (from[axis] / MAZE_ROOM_SIZE, to[axis] / MAZE_ROOM_SIZE);
        let (first, last) = (a.min(b).ceil() as i32, a.max(b).floor() as i32);
        for line in first..=last {
            let t = (line as f32 * MAZE_ROOM_SIZE - from[axis]) / d[axis];
            let p = from + d * t;
            let along = p[other] / MAZE_ROOM_SIZE;
            let to_corner = (along - along.round()).abs() * MAZE_ROOM_SIZE;
            assert!(p.y < 0.8 && to_corner > 0.3, "{from} sees {to} across a wall at {p}: light leaks");
        }
    }
}

/// The talk's case: from any room, nearly every light is behind walls.
#[test]
fn maze_lights_are_mostly_occluded_from_every_room() {
    let scene = load("maze");
    let bvh = Bvh::build(&triangle_corners(&scene)).unwrap();
    let lights: Vec<Vec3> = scene.emissive_triangles().iter().map(|&t| centroid(&scene, t)).collect();
    // 25 probes on the floor, in 25 different rooms spread over the maze, off-centre.
    let mut fractions = Vec::new();
    for j in (0..MAZE_ROOMS).step_by(2) {
        for i in (0..MAZE_ROOMS).step_by(2) {
            let offset = Vec3::new(0.3 * (i % 3) as f32 - 0.3, 0.0, 0.25 - 0.25 * (j % 3) as f32);
            let probe = Vec3::new((i as f32 + 0.5) * MAZE_ROOM_SIZE, 0.01, (j as f32 + 0.5) * MAZE_ROOM_SIZE) + offset;
            let visible: Vec<Vec3> = lights.iter().copied().filter(|&l| !occluded(&bvh, probe, l)).collect();
            for &light in &visible {
                assert_through_doorways(probe, light);
            }
            let visible = visible.len();
            assert!(visible > 0, "the probe at {probe} sees no light");
            fractions.push(1.0 - visible as f64 / lights.len() as f64);
        }
    }
    assert!(fractions.len() >= 20);
    let mean = fractions.iter().sum::<f64>() / fractions.len() as f64;
    let worst = fractions.iter().cloned().fold(1.0, f64::min);
    eprintln!(
        "maze: {} lights, {} probes, occluded on average {:.2}%, at least {:.2}%",
        lights.len(),
        fractions.len(),
        100.0 * mean,
        100.0 * worst
    );
    assert!(mean >= 0.9, "only {:.1}% of lights occluded on average", 100.0 * mean);
}

#[test]
fn street_has_ten_thousand_lights_spanning_three_decades_of_power() {
    let scene = load("street");
    let emissive = scene.emissive_triangles();
    assert!(emissive.len() >= 10_000, "{} emissive triangles", emissive.len());
    let mut power: Vec<f32> = emissive.iter().map(|&t| luminance(emission(&scene, t)) * area(&scene, t)).collect();
    assert!(power.iter().all(|&p| p > 0.0));
    power.sort_by(f32::total_cmp);
    let at = |q: f64| power[((power.len() - 1) as f64 * q).round() as usize];
    let (p5, p95) = (at(0.05), at(0.95));
    eprintln!(
        "street: {} emissive triangles, power min {} p5 {p5} p95 {p95} max {}",
        power.len(),
        power[0],
        power[power.len() - 1]
    );
    assert!(p95 / p5 >= 1000.0, "p5 {p5}, p95 {p95}: under three decades");
    // Street level: the camera stands on the ground at eye height.
    let eye = scene.camera(Some("main")).unwrap().position();
    assert!(eye.y > 1.0 && eye.y < 2.0, "camera at {eye}");
}

#[test]
fn punctual_has_only_point_and_spot_lights_aimed_into_the_hall() {
    let scene = load("punctual");
    assert!(scene.emissive_triangles().is_empty());
    let points = scene.punctual_lights.iter().filter(|l| l.kind == PunctualKind::Point).count();
    assert!(points >= 8, "{points} point lights");
    let spots: Vec<_> = scene
        .punctual_lights
        .iter()
        .filter_map(|l| match l.kind {
            PunctualKind::Spot { inner_cone, outer_cone } => Some((l, inner_cone, outer_cone)),
            PunctualKind::Point => None,
        })
        .collect();
    assert!(spots.len() >= 8, "{} spot lights", spots.len());
    assert!(spots.iter().any(|&(_, inner, _)| inner == 0.0));
    assert!(spots.iter().any(|&(_, inner, _)| inner > 0.0));

    let bvh = Bvh::build(&triangle_corners(&scene)).unwrap();
    let (lo, hi) = scene.bounds().unwrap();
    let colours: Vec<Vec3> = scene.punctual_lights.iter().map(|l| l.intensity / l.intensity.max_element()).collect();
    assert!(colours.iter().any(|c| !c.abs_diff_eq(colours[0], 0.05)), "all lights have one colour");
    for light in &scene.punctual_lights {
        assert!(light.position.cmpgt(lo).all() && light.position.cmplt(hi).all(), "{} outside the hall", light.name);
        assert!(light.intensity.min_element() > 0.0, "{}", light.name);
    }
    for (light, inner, outer) in spots {
        assert!(inner < outer && outer <= std::f32::consts::FRAC_PI_2, "{}", light.name);
        // The cone's axis lands on the floor or a wall, not on a pillar's top or into space.
        let hit = closest_hit(&bvh, light.position, light.direction);
        assert_ne!(hit.tri, MISS, "{} points at nothing", light.name);
        assert!(hit.t > 1.0, "{} points at something {} m away", light.name, hit.t);
    }

    let doc: Value = serde_json::from_str(&std::fs::read_to_string(scene_path("punctual")).unwrap()).unwrap();
    let used = doc["extensionsUsed"].as_array().unwrap();
    assert!(used.contains(&Value::from("KHR_lights_punctual")));
}

#[test]
fn textured_samples_repeat_and_clamped_nearest_textures_and_emits_through_a_texture() {
    let scene = load("textured");
    assert!(scene.textures.len() >= 2);
    for texture in &scene.textures {
        assert!(texture.srgb, "colour textures are sRGB");
    }
    // Texture → the vertices of the triangles whose material samples it as base colour.
    let base_colour_uvs = |texture: u32| -> Vec<glam::Vec2> {
        scene
            .triangles
            .iter()
            .filter(|t| scene.materials[t.material as usize].base_color_texture == Some(texture))
            .flat_map(|t| t.indices.map(|i| scene.vertices[i as usize].uv))
            .collect()
    };
    let repeat = (0..scene.textures.len() as u32)
        .find(|&t| {
            let s = scene.textures[t as usize].sampler;
            !s.nearest && s.wrap_s == Wrap::Repeat && s.wrap_t == Wrap::Repeat
        })
        .expect("a linear, repeating texture");
    let uvs = base_colour_uvs(repeat);
    assert!(uvs.iter().any(|uv| uv.max_element() > 1.5), "the repeating texture is tiled (uv scale > 1)");
    let clamped = (0..scene.textures.len() as u32)
        .find(|&t| {
            let s = scene.textures[t as usize].sampler;
            s.nearest && s.wrap_s == Wrap::ClampToEdge && s.wrap_t == Wrap::ClampToEdge
        })
        .expect("a nearest, clamped texture");
    let uvs = base_colour_uvs(clamped);
    assert!(
        uvs.iter().any(|uv| uv.min_element() < 0.0) && uvs.iter().any(|uv| uv.max_element() > 1.0),
        "the clamped texture's coordinates reach past its edges"
    );

    let emissive = scene.emissive_triangles();
    assert!(!emissive.is_empty(), "an area light");
    assert!(emissive.iter().any(|&t| {
        let m = &scene.materials[scene.triangles[t as usize].material as usize];
        m.emissive_texture.is_some()
    }));
}
