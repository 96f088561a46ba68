//! `bench-throughput`: paths per second of the whole renderer, lavapipe (or any Vulkan device)
//! beside the CPU twin, with the GPU's time per pass, on every built-in scene; and how the cost
//! per path moves with the paths per iteration and with the number of lights. What makes a
//! throughput regression visible: the numbers to compare before and after a change.

use std::fmt::Write as _;

use anyhow::Result;
use glam::{Vec2, Vec3};

use crate::eval::pass_summary;
use crate::lights::SamplerKind;
use crate::render::{Backend, Engine, PtSettings, PtStats};
use crate::scene::{Camera, Material, PunctualKind, PunctualLight, Scene, Triangle, Vertex};

/// One timed render.
pub struct Throughput {
    pub backend: Backend,
    pub seconds: f64,
    pub paths: f64,
    pub shadow_rays: f64,
    /// GPU milliseconds per sample (one iteration over every pixel) by pass; empty on the CPU.
    pub pass_ms: Vec<(String, f64)>,
}

impl Throughput {
    pub fn paths_per_second(&self) -> f64 {
        self.paths / self.seconds
    }

    pub fn ns_per_path(&self) -> f64 {
        1e9 * self.seconds / self.paths
    }

    fn pass(&self, names: &[&str]) -> Option<f64> {
        let ms: Vec<f64> =
            self.pass_ms.iter().filter(|(n, _)| names.contains(&n.as_str())).map(|(_, ms)| *ms).collect();
        (!ms.is_empty()).then(|| ms.iter().sum())
    }
}

/// Renders `settings` on `backend` (the GPU profiled, which adds a timestamp per pass and nothing
/// else) and times it: the median of `repeat` renders by wall time. An untimed one-sample render
/// first: llvmpipe compiles a shader for the bound state at its first dispatch (about a second
/// for the shade pass), a start-up cost that is not throughput.
pub fn measure(
    engine: &Engine,
    camera: &Camera,
    settings: &PtSettings,
    backend: Backend,
    repeat: u32,
) -> Result<Throughput> {
    let mut rounds = measure_in_rounds(engine, camera, &[(*settings, backend)], repeat)?;
    Ok(rounds.swap_remove(0).0)
}

/// `measure` of several renders (settings and backend) that take turns: after each one's
/// untimed sample, `repeat` rounds render each once in order. Each one's median render, and its
/// time over the first one's on the same backend as the median of the rounds' ratios (1 for
/// the first) — on a machine whose speed drifts, a ratio's two renders ran minutes apart when
/// each one's repetitions came in a block.
pub fn measure_in_rounds(
    engine: &Engine,
    camera: &Camera,
    renders: &[(PtSettings, Backend)],
    repeat: u32,
) -> Result<Vec<(Throughput, f64)>> {
    for (settings, backend) in renders {
        engine.render_on(*backend, camera, &PtSettings { spp: 1, ..*settings }, false, |_, _| {})?;
    }
    let mut runs: Vec<Vec<(f64, f64, PtStats)>> = renders.iter().map(|_| Vec::new()).collect();
    for _ in 0..repeat.max(1) {
        for (i, (settings, backend)) in renders.iter().enumerate() {
            let (image, stats) = engine.render_on(*backend, camera, settings, *backend == Backend::Gpu, |_, _| {})?;
            runs[i].push((stats.seconds, image.shadow_rays, stats));
        }
    }
    let seconds: Vec<Vec<f64>> = runs.iter().map(|r| r.iter().map(|run| run.0).collect()).collect();
    let backends: Vec<Backend> = renders.iter().map(|r| r.1).collect();
    Ok(renders
        .iter()
        .zip(runs)
        .zip(ratios_to_first(&seconds, &backends))
        .map(|(((settings, backend), mut runs), ratio)| {
            runs.sort_by(|a, b| a.0.total_cmp(&b.0));
            let (seconds, shadow_rays, stats) = runs.swap_remove(runs.len() / 2);
            let run = Throughput {
                backend: *backend,
                seconds,
                paths: settings.width as f64 * settings.height as f64 * settings.spp as f64,
                shadow_rays,
                pass_ms: per_sample_ms(&stats, settings.spp),
            };
            (run, ratio)
        })
        .collect())
}

/// For renders timed in rounds (`seconds[render][round]`) on `backends`: each one's time over the
/// first render's on its backend, round by round, and the median of those.
pub fn ratios_to_first(seconds: &[Vec<f64>], backends: &[Backend]) -> Vec<f64> {
    (0..seconds.len())
        .map(|i| {
            let first = backends.iter().position(|b| *b == backends[i]).unwrap_or(i);
            let mut ratios: Vec<f64> = seconds[i].iter().zip(&seconds[first]).map(|(t, f)| t / f).collect();
            ratios.sort_by(f64::total_cmp);
            ratios.get(ratios.len() / 2).copied().unwrap_or(f64::NAN)
        })
        .collect()
}

fn per_sample_ms(stats: &PtStats, spp: u32) -> Vec<(String, f64)> {
    pass_summary(&stats.passes).into_iter().map(|s| (s.name, s.total_ms / spp as f64)).collect()
}

/// One row of the scene table.
pub struct SceneRow {
    pub scene: String,
    pub triangles: usize,
    pub lights: u32,
    pub sampler: SamplerKind,
    pub run: Throughput,
    /// The render's time over the first sampler's on the same scene and backend
    /// (`measure_in_rounds`).
    pub relative: f64,
}

fn backend_name(b: Backend) -> &'static str {
    match b {
        Backend::Gpu => "gpu",
        Backend::Cpu => "cpu twin",
    }
}

fn ms_cell(v: Option<f64>) -> String {
    v.map_or_else(|| "–".to_string(), |ms| format!("{ms:.1}"))
}

/// Markdown: per scene, sampler and backend, paths/s, shadow rays/s, wall time and that over the
/// first row's of the same scene and backend, GPU ms per sample by pass.
pub fn scene_table(rows: &[SceneRow]) -> String {
    let mut out = String::from(
        "| scene | triangles | lights | sampler | backend | M paths/s | M shadow rays/s | s | × first | camera | extend | \
         shade | shadow | guide passes | GPU ms/spp |\n|---|---:|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in rows {
        let t = &r.run;
        let total: f64 = t.pass_ms.iter().map(|(_, ms)| ms).sum();
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {:.3} | {:.3} | {:.2} | {:.2} | {} | {} | {} | {} | {} | {} |",
            r.scene,
            r.triangles,
            r.lights,
            r.sampler.name(),
            backend_name(t.backend),
            t.paths_per_second() / 1e6,
            t.shadow_rays / t.seconds / 1e6,
            t.seconds,
            r.relative,
            ms_cell(t.pass(&["camera"])),
            ms_cell(t.pass(&["extend"])),
            ms_cell(t.pass(&["shade"])),
            ms_cell(t.pass(&["shadow"])),
            ms_cell(t.pass(&["guide prior", "guide build"])),
            ms_cell((!t.pass_ms.is_empty()).then_some(total)),
        );
    }
    out
}

/// Markdown: every row's paths/s beside Cycles' on its scene (`cycles`: scene, paths/s).
pub fn cycles_table(rows: &[SceneRow], cycles: &[(String, f64)]) -> String {
    let mut out = String::from(
        "| scene | Cycles M paths/s | sampler | backend | M paths/s | × Cycles |\n|---|---:|---|---|---:|---:|\n",
    );
    for r in rows {
        let Some((_, rate)) = cycles.iter().find(|(scene, _)| *scene == r.scene) else { continue };
        let ours = r.run.paths_per_second();
        let _ = writeln!(
            out,
            "| {} | {:.3} | {} | {} | {:.3} | {:.2} |",
            r.scene,
            rate / 1e6,
            r.sampler.name(),
            backend_name(r.run.backend),
            ours / 1e6,
            ours / rate
        );
    }
    out
}

/// Markdown of a sweep: the swept quantity, then per backend ns per path and that relative to the
/// sweep's first row (1.00 = the cost per path did not move).
pub fn sweep_table(what: &str, rows: &[(u64, Vec<Throughput>)]) -> String {
    let backends: Vec<Backend> = rows.first().map(|(_, r)| r.iter().map(|t| t.backend).collect()).unwrap_or_default();
    let mut out = format!("| {what} |");
    let mut rule = String::from("|---:|");
    for b in &backends {
        let name = backend_name(*b);
        let _ = write!(out, " {name} M paths/s | {name} ns/path | {name} × first |");
        rule.push_str("---:|---:|---:|");
    }
    out.push('\n');
    out.push_str(&rule);
    out.push('\n');
    for (x, runs) in rows {
        let _ = write!(out, "| {x} |");
        for (k, t) in runs.iter().enumerate() {
            let first = rows[0].1[k].ns_per_path();
            let _ = write!(
                out,
                " {:.3} | {:.0} | {:.2} |",
                t.paths_per_second() / 1e6,
                t.ns_per_path(),
                t.ns_per_path() / first
            );
        }
        out.push('\n');
    }
    out
}

/// `lights` equal emitters, small downward-facing triangles on a grid at y = 2 over a grey floor
/// at y = 0, total power fixed, no occluders: the cost of NEE as the light
/// count grows, with visibility and the image's brightness left alone. A camera looks down at it.
pub fn light_grid(lights: u32) -> Scene {
    let mut scene = grey_floor();
    let (side, cell) = grid_cells(lights);
    let size = 0.5 * cell;
    let emission = Vec3::splat(4.0 / (lights as f32 * 0.5 * size * size));
    let emitter =
        Material { name: "emitter".into(), base_color: [0.0, 0.0, 0.0, 1.0], emission, ..Material::default() };
    scene.materials.push(emitter);
    for i in 0..lights {
        let c = grid_point(i, side, cell);
        // Clockwise seen from below: the front face looks down.
        push_triangle(&mut scene, [c, c + Vec3::new(size, 0.0, 0.0), c + Vec3::new(0.0, 0.0, size)], 1);
    }
    scene
}

/// `lights` equal point lights on `light_grid`'s grid over the same floor, total power as
/// `light_grid`'s emitters': the scene's geometry is the floor's two triangles at every count, so
/// what the light count costs is next-event estimation's alone (in `light_grid` the emitters are
/// geometry too, and every ray crosses a BVH over them).
pub fn point_light_grid(lights: u32) -> Scene {
    let mut scene = grey_floor();
    let (side, cell) = grid_cells(lights);
    scene.punctual_lights = (0..lights)
        .map(|i| PunctualLight {
            name: format!("point {i}"),
            position: grid_point(i, side, cell),
            direction: Vec3::NEG_Y,
            // An emitter of radiance L and area A emits π L A, a point of intensity I 4π I.
            intensity: Vec3::splat(1.0 / lights as f32),
            kind: PunctualKind::Point,
        })
        .collect();
    scene
}

/// A 6 × 6 grey floor at y = 0 and a camera looking down at it.
fn grey_floor() -> Scene {
    let floor = Material { name: "floor".into(), base_color: [0.5, 0.5, 0.5, 1.0], ..Material::default() };
    let mut scene = Scene { materials: vec![floor], ..Scene::default() };
    let v = Vec3::new;
    push_triangle(&mut scene, [v(-3.0, 0.0, -3.0), v(-3.0, 0.0, 3.0), v(3.0, 0.0, 3.0)], 0);
    push_triangle(&mut scene, [v(-3.0, 0.0, -3.0), v(3.0, 0.0, 3.0), v(3.0, 0.0, -3.0)], 0);
    scene.cameras.push(Camera::look_at("above", v(0.0, 4.5, 5.0), v(0.0, 0.0, 0.0), 0.9));
    scene
}

/// Cells per side of a square grid of `lights` over the middle 4 × 4 of the floor, and a cell's side.
fn grid_cells(lights: u32) -> (u32, f32) {
    let side = (lights as f32).sqrt().ceil().max(1.0) as u32;
    (side, 4.0 / side as f32)
}

/// The centre of grid cell `i` at y = 2 (where `light_grid`'s emitter has its first corner).
fn grid_point(i: u32, side: u32, cell: f32) -> Vec3 {
    Vec3::new(-2.0 + cell * ((i % side) as f32 + 0.5), 2.0, -2.0 + cell * ((i / side) as f32 + 0.5))
}

fn push_triangle(scene: &mut Scene, p: [Vec3; 3], material: u32) {
    let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or(Vec3::Y);
    let base = scene.vertices.len() as u32;
    scene.vertices.extend(p.iter().map(|&position| Vertex { position, normal: n, uv: Vec2::ZERO }));
    scene.triangles.push(Triangle { indices: [base, base + 1, base + 2], material });
}

/// The light counts of the lights sweep.
pub const LIGHT_COUNTS: [u32; 5] = [10, 100, 1_000, 10_000, 100_000];

/// Image sizes of the paths sweep (paths per iteration: 64k to 4M).
pub const PATH_SIZES: [u32; 4] = [256, 512, 1024, 2048];
