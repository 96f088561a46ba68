//! Shared by the integration tests: a Vulkan context with validation on whenever the layer is
//! installed, and procedurally built scenes.
#![allow(dead_code)]

pub mod furnace;

use glam::{Vec2, Vec3};
use shadowguide::rng::Rng;
use shadowguide::scene::{Material, Scene, Triangle, Vertex};
use shadowguide::vk::{validation_layer_installed, Context, ContextOptions, Pipeline, ShaderLibrary};

/// One GPU test of a test binary at a time: with two lavapipe devices working at once on parallel
/// test threads, about one run in ten of tests/path_tracer.rs aborted on a corrupted heap
/// (`malloc(): unaligned fastbin chunk detected` inside lavapipe). The calling test's thread holds
/// the lock until it ends (libtest gives each test its own thread; a thread that already holds it
/// keeps it), so CPU-only tests still run beside a GPU one.
static GPU_TESTS: std::sync::Mutex<()> = std::sync::Mutex::new(());

thread_local! {
    static GPU_TEST_GUARD: std::cell::RefCell<Option<std::sync::MutexGuard<'static, ()>>> =
        const { std::cell::RefCell::new(None) };
}

/// Takes `GPU_TESTS` for the calling test (`gpu()` does; a test that makes its own contexts calls
/// this first).
pub fn hold_the_gpu() {
    GPU_TEST_GUARD.with(|guard| {
        let mut guard = guard.borrow_mut();
        if guard.is_none() {
            // A test that failed while holding it poisons it; the next one may still run.
            *guard = Some(GPU_TESTS.lock().unwrap_or_else(|e| e.into_inner()));
        }
    });
}

/// A context on the default device, validating when VK_LAYER_KHRONOS_validation is installed.
/// In CI (`CI=true`) the layer must be installed: `.ci/run` installs it.
pub fn gpu() -> Context {
    hold_the_gpu();
    let installed = validation_layer_installed();
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        assert!(installed, "CI must run the Vulkan tests under VK_LAYER_KHRONOS_validation");
    }
    let ctx = Context::new(&ContextOptions { validate: installed, device: std::env::var("SHADOWGUIDE_DEVICE").ok() })
        .expect("creating the Vulkan context");
    assert_eq!(ctx.validating(), installed);
    ctx
}

/// The compute pipeline of the embedded shader `name` (a probe), with `bindings` storage buffers
/// and `push` bytes of push constants.
pub fn probe_pipeline(ctx: &Context, name: &str, bindings: u32, push: u32) -> Pipeline {
    let shaders = ShaderLibrary::embedded().unwrap();
    Pipeline::new(ctx, name, shaders.get(name).unwrap(), bindings, push).unwrap()
}

/// Fails the test on any validation warning or error seen on `ctx`.
pub fn assert_validation_clean(ctx: &Context) {
    let problems = ctx.validation().problems();
    assert_eq!(problems, 0, "validation messages: {:#?}", ctx.validation().messages());
}

pub fn push_triangle(scene: &mut Scene, p: [Vec3; 3], material: u32) {
    let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or(Vec3::Z);
    let base = scene.vertices.len() as u32;
    for q in p {
        scene.vertices.push(Vertex { position: q, normal: n, uv: Vec2::ZERO });
    }
    scene.triangles.push(Triangle { indices: [base, base + 1, base + 2], material });
}

/// `count` random triangles of varied size and orientation in a unit cube.
pub fn triangle_soup(count: usize, seed: u32) -> Scene {
    let mut scene = Scene { materials: vec![Material::default()], ..Default::default() };
    let mut rng = Rng::seed(seed, 99, 5);
    let mut r = || rng.next_f32();
    for _ in 0..count {
        let c = Vec3::new(r(), r(), r());
        let size = 0.002 + 0.05 * r() * r();
        let mut corner = || c + (Vec3::new(r(), r(), r()) - 0.5) * size;
        let p = [corner(), corner(), corner()];
        push_triangle(&mut scene, p, 0);
    }
    scene
}

/// A height field of `n × n` quads (2n² triangles) with sharing vertices: many adjacent triangles
/// and shared edges, the near-tie case.
pub fn terrain(n: u32) -> Scene {
    let mut scene = Scene { materials: vec![Material::default()], ..Default::default() };
    let h = |x: f32, z: f32| 0.15 * (7.0 * x).sin() * (5.0 * z).cos() + 0.05 * (23.0 * x + 11.0 * z).sin();
    for j in 0..=n {
        for i in 0..=n {
            let (x, z) = (i as f32 / n as f32, j as f32 / n as f32);
            scene.vertices.push(Vertex { position: Vec3::new(x, h(x, z), z), normal: Vec3::Y, uv: Vec2::new(x, z) });
        }
    }
    let id = |i: u32, j: u32| j * (n + 1) + i;
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            scene.triangles.push(Triangle { indices: [a, d, c], material: 0 });
            scene.triangles.push(Triangle { indices: [a, c, b], material: 0 });
        }
    }
    scene
}

/// Axis-aligned boxes on a grid, closed, with faces exactly axis-aligned: zero ray-direction
/// components and flat slabs.
pub fn box_city(n: u32) -> Scene {
    let mut scene = Scene { materials: vec![Material::default()], ..Default::default() };
    let mut rng = Rng::seed(n, 3, 3);
    for j in 0..n {
        for i in 0..n {
            let lo = Vec3::new(i as f32, 0.0, j as f32) / n as f32;
            let hi = lo + Vec3::new(0.7, 3.0 * rng.next_f32() + 0.1, 0.7) / n as f32;
            add_box(&mut scene, lo, hi, 0);
        }
    }
    scene
}

pub fn add_box(scene: &mut Scene, lo: Vec3, hi: Vec3, material: u32) {
    let c = |x: bool, y: bool, z: bool| {
        Vec3::new(if x { hi.x } else { lo.x }, if y { hi.y } else { lo.y }, if z { hi.z } else { lo.z })
    };
    let faces = [
        [c(false, false, false), c(false, true, false), c(true, true, false), c(true, false, false)],
        [c(false, false, true), c(true, false, true), c(true, true, true), c(false, true, true)],
        [c(false, false, false), c(false, false, true), c(false, true, true), c(false, true, false)],
        [c(true, false, false), c(true, true, false), c(true, true, true), c(true, false, true)],
        [c(false, false, false), c(true, false, false), c(true, false, true), c(false, false, true)],
        [c(false, true, false), c(false, true, true), c(true, true, true), c(true, true, false)],
    ];
    for f in faces {
        push_triangle(scene, [f[0], f[1], f[2]], material);
        push_triangle(scene, [f[0], f[2], f[3]], material);
    }
}

/// `triangles` emissive triangles scattered through a 10³ box with random orientations, sides and
/// powers spanning `decades`, plus `punctual` point and as many spot lights.
pub fn many_lights(triangles: usize, punctual: usize, decades: f32, seed: u32) -> Scene {
    use shadowguide::scene::{PunctualKind, PunctualLight};
    let mut scene = Scene::default();
    let mut rng = Rng::seed(seed, 17, 4);
    let mut r = || rng.next_f32();
    for i in 0..triangles {
        let c = Vec3::new(r(), r(), r()) * 10.0;
        let size = 0.05 + 0.4 * r();
        let mut corner = || c + (Vec3::new(r(), r(), r()) - 0.5) * size;
        let p = [corner(), corner(), corner()];
        let power = 10f32.powf(decades * r() - 1.0);
        let colour = Vec3::new(0.5 + r(), 0.5 + r(), 0.5 + r());
        scene.materials.push(Material {
            name: format!("emitter {i}"),
            base_color: [0.0, 0.0, 0.0, 1.0],
            emission: colour * power,
            double_sided: r() < 0.5,
            ..Material::default()
        });
        push_triangle(&mut scene, p, i as u32);
    }
    for i in 0..2 * punctual {
        let position = Vec3::new(r(), r(), r()) * 10.0;
        let direction = (Vec3::new(r(), r(), r()) - 0.5).normalize_or(Vec3::NEG_Y);
        let intensity = Vec3::splat(10f32.powf(0.75 * decades * r()));
        let kind = if i % 2 == 0 {
            PunctualKind::Point
        } else {
            let outer = 0.2 + 1.0 * r();
            PunctualKind::Spot { inner_cone: outer * r(), outer_cone: outer }
        };
        scene.punctual_lights.push(PunctualLight {
            name: format!("punctual {i}"),
            position,
            direction,
            intensity,
            kind,
        });
    }
    scene
}

/// A Lambertian square `[-h, h]²` at y = 0 facing up, albedo `albedo`.
pub fn floor(half: f32, albedo: f32) -> Scene {
    let mut scene = Scene {
        materials: vec![Material { base_color: [albedo, albedo, albedo, 1.0], ..Material::default() }],
        ..Default::default()
    };
    add_quad(
        &mut scene,
        [
            Vec3::new(-half, 0.0, -half),
            Vec3::new(-half, 0.0, half),
            Vec3::new(half, 0.0, half),
            Vec3::new(half, 0.0, -half),
        ],
        0,
    );
    scene
}

/// A quad from corners in counter-clockwise order seen from its front.
pub fn add_quad(scene: &mut Scene, c: [Vec3; 4], material: u32) {
    push_triangle(scene, [c[0], c[1], c[2]], material);
    push_triangle(scene, [c[0], c[2], c[3]], material);
}

/// Adds an emissive material and returns its index.
pub fn add_emitter(scene: &mut Scene, radiance: Vec3, double_sided: bool) -> u32 {
    scene.materials.push(Material {
        name: "emitter".into(),
        base_color: [0.0, 0.0, 0.0, 1.0],
        emission: radiance,
        double_sided,
        ..Material::default()
    });
    scene.materials.len() as u32 - 1
}

/// The image's mean (all channels) and that mean's standard error.
pub fn image_mean(img: &shadowguide::render::PtImage) -> (f64, f64) {
    let n = img.mean.len() as f64;
    let mean = img.mean.iter().map(|p| (p[0] + p[1] + p[2]) as f64).sum::<f64>() / n;
    let var: f64 = img.variance_of_mean.iter().map(|v| (v[0] + v[1] + v[2]) as f64).sum();
    (mean, var.sqrt() / n)
}

/// Means agree within 1% and within four standard errors, and are precise enough for 1% to bite.
pub fn assert_same_mean(what: &str, a: (f64, f64), b: (f64, f64)) {
    let diff = (a.0 - b.0).abs();
    let sigma = (a.1 * a.1 + b.1 * b.1).sqrt();
    eprintln!("{what}: {:.5} vs {:.5} (±{:.5}), relative difference {:.3}%", a.0, b.0, sigma, 100.0 * diff / b.0);
    assert!(sigma < 0.004 * b.0, "{what}: means too noisy to test 1% (σ = {sigma})");
    assert!(diff < 0.01 * b.0 && diff < 4.0 * sigma, "{what}: means {} and {} differ", a.0, b.0);
}

/// z-scores of a − b over blocks of 8 × 8 pixels (per-pixel variance estimates are unreliable for
/// heavy-tailed samplers at moderate spp; block sums are not): (mean z², largest |z|).
pub fn block_z_scores(a: &shadowguide::render::PtImage, b: &shadowguide::render::PtImage) -> (f64, f64) {
    const B: u32 = 8;
    let (mut sum, mut worst, mut n) = (0.0, 0f64, 0);
    for by in 0..a.height / B {
        for bx in 0..a.width / B {
            for c in 0..3 {
                let (mut d, mut var) = (0.0f64, 0.0f64);
                for y in by * B..(by + 1) * B {
                    for x in bx * B..(bx + 1) * B {
                        let i = (y * a.width + x) as usize;
                        d += (a.mean[i][c] - b.mean[i][c]) as f64;
                        var += (a.variance_of_mean[i][c] + b.variance_of_mean[i][c]) as f64;
                    }
                }
                if var > 0.0 {
                    let z2 = d * d / var;
                    sum += z2;
                    worst = worst.max(z2.sqrt());
                    n += 1;
                }
            }
        }
    }
    (sum / n as f64, worst)
}

/// A table of `table_size` cells of `k` entries, fallback `b`, probing bound `max_probe`, one set
/// of cells (no split halves) and a fixed b: the plain grid the kernel tests build by hand.
/// A grid without the split halves, learned b or root-mean-square q: q follows each light's mean.
pub fn plain_grid_settings(table_size: u32, k: u32, b: f32, max_probe: u32) -> shadowguide::guide::GuideSettings {
    shadowguide::guide::GuideSettings {
        table_size,
        k,
        b,
        max_probe,
        split: false,
        learn_b: false,
        q_rms: false,
        ..Default::default()
    }
}
