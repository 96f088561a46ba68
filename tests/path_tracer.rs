//! The path tracer on the GPU and its CPU twin: closed forms, unbiasedness across light samplers,
//! and GPU against CPU within error bars.

mod common;

use glam::Vec3;
use shadowguide::lights::SamplerKind;
use shadowguide::render::{render_cpu, GpuScene, PathTracer, PixelFilter, PtImage, PtSettings, SceneArrays};
use shadowguide::scene::{Camera, PunctualKind, PunctualLight, Scene};
use shadowguide::vk::{Context, ShaderLibrary};

fn settings(width: u32, height: u32, spp: u32, max_depth: u32) -> PtSettings {
    PtSettings {
        width,
        height,
        spp,
        seed: 7,
        max_depth,
        shadow_rays: 1,
        sampler: SamplerKind::Hierarchy,
        pixel_filter: PixelFilter::Box,
        pattern: Default::default(),
        solid_angle_lights: false,
        roulette: Default::default(),
        lambert_only: true,
        guide: Default::default(),
        psf: None,
    }
}

fn gpu_render(ctx: &Context, scene: &Scene, camera: &Camera, s: &PtSettings) -> PtImage {
    let gpu = GpuScene::upload(ctx, scene).unwrap();
    let tracer = PathTracer::new(ctx, &ShaderLibrary::embedded().unwrap()).unwrap();
    tracer.render(&gpu, camera, s, false, |_, _| {}).unwrap().0
}

fn cpu_render(scene: &Scene, camera: &Camera, s: &PtSettings) -> PtImage {
    render_cpu(&SceneArrays::build(scene).unwrap(), camera, s, |_, _| {}).unwrap().0
}

/// The point on the y = 0 plane seen through pixel (x, y)'s centre.
fn floor_point(camera: &Camera, s: &PtSettings, x: u32, y: u32) -> Vec3 {
    let rays = shadowguide::render::rays::primary_rays(camera, s.width, s.height);
    let r = rays[(y * s.width + x) as usize];
    let (o, d) = (Vec3::from_array(r.origin), Vec3::from_array(r.dir));
    o + d * (-o.y / d.y)
}

const PIXELS: [(u32, u32); 5] = [(16, 16), (3, 5), (28, 4), (6, 27), (25, 22)];

#[test]
fn lambertian_plane_under_a_point_light() {
    let mut scene = common::floor(10.0, 0.5);
    let light = Vec3::new(0.3, 1.5, -0.2);
    let intensity = 7.0;
    scene.punctual_lights.push(PunctualLight {
        name: "point".into(),
        position: light,
        direction: -Vec3::Y,
        intensity: Vec3::splat(intensity),
        kind: PunctualKind::Point,
    });
    let camera = Camera::look_at("above", Vec3::new(0.0, 3.0, 1.0), Vec3::ZERO, 0.9);
    let s = PtSettings { pixel_filter: PixelFilter::Center, ..settings(32, 32, 4, 1) };
    let ctx = common::gpu();
    for (who, image) in [("GPU", gpu_render(&ctx, &scene, &camera, &s)), ("CPU", cpu_render(&scene, &camera, &s))] {
        for (x, y) in PIXELS {
            let p = floor_point(&camera, &s, x, y);
            let d = light - p;
            let expected = 0.5 / std::f32::consts::PI * intensity * (d.y / d.length()) / d.length_squared();
            let got = image.mean[(y * s.width + x) as usize][1];
            assert!((got - expected).abs() <= 0.01 * expected, "{who} pixel ({x},{y}): {got} vs {expected}");
        }
    }
    common::assert_validation_clean(&ctx);
}

/// Configuration factor from a point to a parallel rectangle `a × b` with one corner straight
/// above it at height h (Howell's catalogue, B-3).
fn corner_factor(a: f32, b: f32, h: f32) -> f32 {
    let (x, y) = (a / h, b / h);
    let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * std::f32::consts::PI)
}

#[test]
fn lambertian_plane_under_a_small_area_light() {
    let mut scene = common::floor(10.0, 0.6);
    let le = 5.0;
    let emitter = common::add_emitter(&mut scene, Vec3::splat(le), false);
    let (c, half, h) = (Vec3::new(0.1, 1.0, 0.0), 0.1, 1.0);
    // Facing down: counter-clockwise seen from below.
    let q = |dx: f32, dz: f32| c + Vec3::new(dx, 0.0, dz);
    common::add_quad(&mut scene, [q(-half, -half), q(half, -half), q(half, half), q(-half, half)], emitter);
    let camera = Camera::look_at("above", Vec3::new(0.0, 3.0, 1.5), Vec3::ZERO, 0.7);
    let s = PtSettings { pixel_filter: PixelFilter::Center, shadow_rays: 4, ..settings(32, 32, 256, 1) };
    let ctx = common::gpu();
    for (who, image) in [("GPU", gpu_render(&ctx, &scene, &camera, &s)), ("CPU", cpu_render(&scene, &camera, &s))] {
        for (x, y) in PIXELS {
            let p = floor_point(&camera, &s, x, y);
            // The light as four rectangles with a corner above p (signed: p may lie outside it).
            let (x0, x1, z0, z1) = (c.x - half - p.x, c.x + half - p.x, c.z - half - p.z, c.z + half - p.z);
            let f = |u: f32, v: f32| u.signum() * v.signum() * corner_factor(u.abs(), v.abs(), h);
            let factor = f(x1, z1) - f(x0, z1) - f(x1, z0) + f(x0, z0);
            let expected = 0.6 * le * factor;
            let i = (y * s.width + x) as usize;
            let got = image.mean[i][0];
            let sigma = image.variance_of_mean[i][0].sqrt();
            assert!(
                (got - expected).abs() <= 0.01 * expected + 3.0 * sigma,
                "{who} pixel ({x},{y}): {got} ± {sigma} vs {expected}"
            );
            assert!(sigma < 0.005 * expected, "{who}: too noisy to test 1% ({sigma} of {expected})");
        }
    }
    common::assert_validation_clean(&ctx);
}

/// A floor with walls and boxes under many lights of varied power and orientation.
fn many_light_room() -> (Scene, Camera) {
    let mut scene = common::many_lights(300, 10, 1.5, 9);
    let floor_material = scene.materials.len() as u32;
    scene.materials.push(shadowguide::scene::Material { base_color: [0.6, 0.6, 0.6, 1.0], ..Default::default() });
    let v = Vec3::new;
    // The floor lies well below the lights (y ∈ [0, 10]) so that no light touches a surface.
    let y = -3.0;
    common::add_quad(
        &mut scene,
        [v(-1.0, y, -1.0), v(-1.0, y, 11.0), v(11.0, y, 11.0), v(11.0, y, -1.0)],
        floor_material,
    );
    for i in 0..4 {
        let lo = v(1.0 + 2.2 * i as f32, y, 3.0 + (i % 2) as f32 * 2.0);
        common::add_box(&mut scene, lo, lo + v(1.0, 1.5 + 0.5 * i as f32, 1.0), floor_material);
    }
    let camera = Camera::look_at("main", v(5.0, 4.0, 17.0), v(5.0, -2.0, 4.0), 0.9);
    (scene, camera)
}

#[test]
fn samplers_converge_to_the_same_image_on_gpu_and_cpu() {
    let (scene, camera) = many_light_room();
    let ctx = common::gpu();
    // Centre rays: tiny bright emitters seen directly would otherwise add pixel-coverage noise.
    let base = PtSettings { pixel_filter: PixelFilter::Center, ..settings(48, 32, 1024, 1) };
    let mut gpu_images = Vec::new();
    for kind in [SamplerKind::Uniform, SamplerKind::Power, SamplerKind::Hierarchy] {
        // Uniform selection is heavy-tailed here: it needs more samples for the same error bar.
        let spp = if kind == SamplerKind::Uniform { 4 * base.spp } else { base.spp };
        let s = PtSettings { sampler: kind, spp, ..base };
        let gpu = gpu_render(&ctx, &scene, &camera, &s);
        let cpu = cpu_render(&scene, &camera, &PtSettings { seed: 99, ..s });
        let (mg, mc) = (common::image_mean(&gpu), common::image_mean(&cpu));
        assert!(mg.0 > 0.0);
        common::assert_same_mean(&format!("{kind:?} GPU vs CPU"), mg, mc);
        let (z2, worst) = common::block_z_scores(&gpu, &cpu);
        eprintln!("{kind:?}: GPU vs CPU over 8×8 blocks: mean z² {z2:.3}, largest |z| {worst:.2}");
        assert!(z2 < 2.0 && worst < 5.0, "{kind:?}: GPU and CPU images differ beyond their error bars");
        gpu_images.push((kind, gpu, mg));
    }
    let (_, reference, m_ref) = gpu_images.last().unwrap();
    for (kind, img, m) in &gpu_images[..2] {
        common::assert_same_mean(&format!("{kind:?} vs hierarchy"), *m, *m_ref);
        let (z2, worst) = common::block_z_scores(img, reference);
        eprintln!("{kind:?} vs hierarchy over 8×8 blocks: mean z² {z2:.3}, largest |z| {worst:.2}");
        assert!(z2 < 2.0 && worst < 5.0, "{kind:?} and hierarchy converge to different images");
    }
    common::assert_validation_clean(&ctx);
}

/// ZSobol draws other numbers than Sobol' for the same estimator: on both backends it converges
/// to the image Sobol' gives, and the GPU does draw it (its image is neither the Sobol' nor the
/// Kronecker pattern's, as it would be if the flag or the layout did not reach the shaders).
#[test]
fn the_zsobol_pattern_converges_to_the_sobol_image_on_gpu_and_cpu() {
    use shadowguide::rng::SamplePattern;
    let (scene, camera) = many_light_room();
    let ctx = common::gpu();
    let base = PtSettings { pixel_filter: PixelFilter::Box, ..settings(48, 32, 256, 1) };
    let with = |pattern| PtSettings { pattern, ..base };
    let sobol = gpu_render(&ctx, &scene, &camera, &with(SamplePattern::Sobol));
    let kronecker = gpu_render(&ctx, &scene, &camera, &with(SamplePattern::Kronecker));
    let gpu = gpu_render(&ctx, &scene, &camera, &with(SamplePattern::ZSobol));
    let cpu = cpu_render(&scene, &camera, &PtSettings { seed: 99, ..with(SamplePattern::ZSobol) });
    for (what, a, b) in [("ZSobol GPU vs CPU", &gpu, &cpu), ("ZSobol vs Sobol' on the GPU", &gpu, &sobol)] {
        common::assert_same_mean(what, common::image_mean(a), common::image_mean(b));
        let (z2, worst) = common::block_z_scores(a, b);
        eprintln!("{what} over 8×8 blocks: mean z² {z2:.3}, largest |z| {worst:.2}");
        assert!(z2 < 2.0 && worst < 5.0, "{what}: the images differ beyond their error bars");
    }
    assert_ne!(gpu.mean, sobol.mean, "the GPU drew Sobol' points");
    assert_ne!(gpu.mean, kronecker.mean, "the GPU drew Kronecker points");
    common::assert_validation_clean(&ctx);
}

/// A scene whose only light has no power is refused by both renderers with a message that says
/// so (the light hierarchy would have no node for the GPU to read); so is a negative emission.
#[test]
fn scenes_without_power_or_with_negative_emission_are_refused() {
    let mut scene = common::floor(1.0, 0.5);
    scene.punctual_lights.push(PunctualLight {
        name: "off".into(),
        position: Vec3::Y,
        direction: -Vec3::Y,
        intensity: Vec3::ZERO,
        kind: PunctualKind::Point,
    });
    let camera = Camera::look_at("above", Vec3::new(0.0, 3.0, 1.0), Vec3::ZERO, 0.9);
    let s = settings(8, 8, 1, 1);
    let arrays = SceneArrays::build(&scene).unwrap();
    assert_eq!(arrays.light_count(), 1);
    let err = render_cpu(&arrays, &camera, &s, |_, _| {}).unwrap_err().to_string();
    assert!(err.contains("zero power"), "CPU: {err}");
    let ctx = common::gpu();
    let gpu = GpuScene::upload(&ctx, &scene).unwrap();
    let tracer = PathTracer::new(&ctx, &ShaderLibrary::embedded().unwrap()).unwrap();
    let err = tracer.render(&gpu, &camera, &s, false, |_, _| {}).unwrap_err().to_string();
    assert!(err.contains("zero power"), "GPU: {err}");
    common::assert_validation_clean(&ctx);

    let emitter = common::add_emitter(&mut scene, Vec3::new(1.0, -0.5, 1.0), false);
    scene.triangles[0].material = emitter;
    let err = SceneArrays::build(&scene).err().expect("a negative emission must be refused").to_string();
    assert!(err.contains("\"emitter\"") && err.contains("negative"), "{err}");
}

/// A 6 × 2.5 × 6 room whose ceiling carries a down-facing square light `offset` below it (negative:
/// above, hidden behind the ceiling), `tilt` radians about the x axis.
fn room_with_ceiling_light(offset: f32, tilt: f32) -> SceneArrays {
    let mut scene = common::floor(3.0, 0.5);
    let v = Vec3::new;
    common::add_quad(&mut scene, [v(-3.0, 2.5, -3.0), v(3.0, 2.5, -3.0), v(3.0, 2.5, 3.0), v(-3.0, 2.5, 3.0)], 0);
    let emitter = common::add_emitter(&mut scene, Vec3::splat(5.0), false);
    let corner = |x: f32, z: f32| v(x, 2.5 - offset + z * tilt.sin(), z * tilt.cos());
    common::add_quad(&mut scene, [corner(-0.3, -0.3), corner(0.3, -0.3), corner(0.3, 0.3), corner(-0.3, 0.3)], emitter);
    SceneArrays::build(&scene).unwrap()
}

/// Issue 10's maze disagreed with Mitsuba by 1.3× and our samplers with each other by 1.7× when its
/// panels lay in the ceiling's plane (camera and BSDF rays z-fight, shadow rays reach the panel):
/// such emitters are found and named, and an emitter a millimetre in front of its wall is not.
#[test]
fn emitters_in_the_plane_of_a_surface_are_reported() {
    // The tolerance is 1e-5 of the room's diagonal (9.1 m): 91 µm.
    for offset in [0.0, 5e-5, -5e-5] {
        let arrays = room_with_ceiling_light(offset, 0.0);
        assert_eq!(arrays.emitters_on_surfaces().len(), 2, "offset {offset}: both triangles lie on the ceiling");
        let warning = arrays.emitters_on_surfaces_warning(|_| "panel".into()).unwrap();
        assert!(warning.contains("2 emitting triangles") && warning.contains("\"panel\""), "{warning}");
    }
    for (offset, tilt, why) in [(1e-3, 0.0, "1 mm in front"), (-1e-3, 0.0, "1 mm behind"), (0.0, 0.1, "tilted 6°")] {
        let arrays = room_with_ceiling_light(offset, tilt);
        assert!(arrays.emitters_on_surfaces().is_empty(), "{why}: not on the ceiling");
        assert!(arrays.emitters_on_surfaces_warning(|_| "panel".into()).is_none());
    }
}

/// A floor and three boxes of glossy materials (GGX metal at roughness 0.05 and 0.3, a smooth
/// dielectric) under an area light and a spot light.
fn glossy_room() -> (Scene, Camera) {
    use shadowguide::scene::Material;
    let mut scene = common::floor(4.0, 0.5);
    let v = Vec3::new;
    for (i, (base, metallic, roughness)) in
        [([0.95, 0.7, 0.3], 1.0, 0.05), ([0.8, 0.8, 0.85], 1.0, 0.3), ([0.2, 0.4, 0.8], 0.0, 0.05)].iter().enumerate()
    {
        scene.materials.push(Material {
            name: format!("glossy {i}"),
            base_color: [base[0], base[1], base[2], 1.0],
            metallic: *metallic,
            roughness: *roughness,
            ..Material::default()
        });
        let m = scene.materials.len() as u32 - 1;
        let lo = v(-2.5 + 1.8 * i as f32, 0.0, -0.5 - 0.4 * i as f32);
        common::add_box(&mut scene, lo, lo + v(1.0, 0.8 + 0.4 * i as f32, 1.0), m);
    }
    let emitter = common::add_emitter(&mut scene, Vec3::splat(6.0), false);
    let q = |x: f32, z: f32| v(x, 3.0, z);
    common::add_quad(&mut scene, [q(-1.0, -1.0), q(1.0, -1.0), q(1.0, 0.0), q(-1.0, 0.0)], emitter);
    scene.punctual_lights.push(PunctualLight {
        name: "spot".into(),
        position: v(2.5, 2.5, 2.5),
        direction: v(-1.0, -1.0, -1.0).normalize(),
        intensity: Vec3::splat(20.0),
        kind: PunctualKind::Spot { inner_cone: 0.3, outer_cone: 0.6 },
    });
    let camera = Camera::look_at("glossy", v(0.5, 2.0, 5.0), v(0.0, 0.5, -0.5), 0.9);
    (scene, camera)
}

/// GPU and CPU at the same seed draw the same numbers, so their images agree pixel by pixel except
/// where a path's floating-point arithmetic legitimately diverges (a bounce decided by the last
/// bit); the rest must agree to float precision, and the whole within error bars.
fn assert_same_seed_images_agree(what: &str, scene: &Scene, camera: &Camera, s: &PtSettings) {
    let ctx = common::gpu();
    let gpu = gpu_render(&ctx, scene, camera, s);
    let cpu = cpu_render(scene, camera, s);
    let mut diverged = 0;
    for (g, c) in gpu.mean.iter().zip(&cpu.mean) {
        let scale = g.iter().chain(c).fold(1e-3f32, |m, &x| m.max(x.abs()));
        if (0..3).any(|k| (g[k] - c[k]).abs() > 1e-4 * scale) {
            diverged += 1;
        }
    }
    assert!(common::image_mean(&cpu).0 > 0.01, "{what}: the image is black");
    let share = diverged as f64 / gpu.mean.len() as f64;
    let (z2, worst) = common::block_z_scores(&gpu, &cpu);
    eprintln!(
        "{what}: {diverged} of {} pixels differ beyond 1e-4 ({:.2}%); blocks: mean z² {z2:.3}, largest |z| {worst:.2}",
        gpu.mean.len(),
        100.0 * share
    );
    assert!(share < 0.02, "{what}: {:.2}% of the pixels differ between GPU and CPU at the same seed", 100.0 * share);
    assert!(z2 < 2.0 && worst < 5.0, "{what}: GPU and CPU images differ beyond their error bars");
    common::assert_validation_clean(&ctx);
}

#[test]
fn gpu_and_cpu_agree_pixel_by_pixel_on_glossy_and_metal_surfaces() {
    let (scene, camera) = glossy_room();
    let s = PtSettings { lambert_only: false, ..settings(64, 48, 16, 4) };
    assert_same_seed_images_agree("glossy room", &scene, &camera, &s);
}

#[test]
fn gpu_and_cpu_agree_pixel_by_pixel_on_the_textured_scene() {
    use shadowguide::scene;
    let scene = scene::load_gltf_slice(scene::builtin::generate("textured").unwrap().as_bytes(), None).unwrap();
    let camera = scene.camera(None).unwrap();
    let s = PtSettings { lambert_only: false, ..settings(64, 48, 16, 3) };
    assert_same_seed_images_agree("textured", &scene, &camera, &s);
    let s = PtSettings { solid_angle_lights: true, ..s };
    assert_same_seed_images_agree("textured, solid-angle lights", &scene, &camera, &s);
}

/// The Cornell box's ceiling light is one parallelogram light (its two triangles): GPU and CPU
/// draw the same points on it, by area and by solid angle, pixel for pixel at the same seed.
#[test]
fn gpu_and_cpu_agree_pixel_by_pixel_on_a_parallelogram_light() {
    use shadowguide::layout::LIGHT_PARALLELOGRAM;
    use shadowguide::scene;
    let scene = scene::load_gltf_slice(scene::builtin::generate("cornell").unwrap().as_bytes(), None).unwrap();
    let lights = shadowguide::lights::gpu_lights(&scene);
    assert!(lights.len() == 1 && lights[0].kind & LIGHT_PARALLELOGRAM != 0, "the box's light should be one quad");
    let camera = scene.camera(None).unwrap();
    let s = settings(48, 48, 8, 3);
    assert_same_seed_images_agree("Cornell box", &scene, &camera, &s);
    let s = PtSettings { solid_angle_lights: true, ..s };
    assert_same_seed_images_agree("Cornell box, solid-angle lights", &scene, &camera, &s);
}

/// The GPU starts the roulette at the vertex the twin does, wherever that is: pixel for pixel at
/// the same seed, the Cornell box at depth 5 (a start read one vertex off cuts other paths).
#[test]
fn gpu_and_cpu_agree_pixel_by_pixel_wherever_the_roulette_starts() {
    use shadowguide::render::Roulette;
    use shadowguide::scene;
    let scene = scene::load_gltf_slice(scene::builtin::generate("cornell").unwrap().as_bytes(), None).unwrap();
    let camera = scene.camera(None).unwrap();
    for start in [1, 2, 4] {
        let s = PtSettings { roulette: Roulette { start, ..Roulette::default() }, ..settings(48, 48, 8, 5) };
        assert_same_seed_images_agree(&format!("Cornell box, roulette from vertex {start}"), &scene, &camera, &s);
    }
}

/// Renders the Cornell box with `a` and with `b` on both backends and checks that each backend's
/// two images converge alike (`what`: the two, for the messages); returns them by backend.
fn cornell_pair_converges(what: &str, a: &PtSettings, b: &PtSettings) -> Vec<(&'static str, PtImage, PtImage)> {
    use shadowguide::scene;
    let scene = scene::load_gltf_slice(scene::builtin::generate("cornell").unwrap().as_bytes(), None).unwrap();
    let camera = scene.camera(None).unwrap();
    let ctx = common::gpu();
    let pairs = vec![
        ("CPU", cpu_render(&scene, &camera, a), cpu_render(&scene, &camera, b)),
        ("GPU", gpu_render(&ctx, &scene, &camera, a), gpu_render(&ctx, &scene, &camera, b)),
    ];
    for (backend, a, b) in &pairs {
        let (ma, mb) = (common::image_mean(a), common::image_mean(b));
        assert!(ma.0 > 0.01, "{backend}: the image is black");
        common::assert_same_mean(&format!("{backend}: {what}"), ma, mb);
        let (z2, worst) = common::block_z_scores(a, b);
        eprintln!("{backend}: {what} over 8×8 blocks: mean z² {z2:.3}, largest |z| {worst:.2}");
        assert!(z2 < 2.0 && worst < 5.0, "{backend}: {what} converge to different images");
    }
    common::assert_validation_clean(&ctx);
    pairs
}

/// Sampling large-looking triangle lights by solid angle converges to the image that area sampling
/// converges to, on both backends (the Cornell box, whose quad light is large near the ceiling;
/// depth 3, so that BSDF rays that hit the light carry its MIS weight).
#[test]
fn solid_angle_and_area_sampling_converge_to_the_same_image() {
    let area = PtSettings { pixel_filter: PixelFilter::Center, ..settings(32, 32, 512, 3) };
    let solid = PtSettings { solid_angle_lights: true, seed: 17, ..area };
    cornell_pair_converges("area and solid-angle sampling", &area, &solid);
}

/// Cycles' roulette (survival √β) and pbrt-v4's (β) converge to the same image on both backends,
/// the Cornell box at depth 5 with roulette from the second vertex on, where most paths meet it;
/// Cycles' cuts fewer of them, so its image is the less noisy (the GPU's flag read the wrong way
/// round would show here).
#[test]
fn both_roulette_rules_converge_to_the_same_image_and_the_root_is_less_noisy() {
    use shadowguide::render::{Roulette, Survival};
    let root = PtSettings { roulette: Roulette { survival: Survival::Sqrt, start: 2 }, ..settings(32, 32, 256, 5) };
    let linear = PtSettings { roulette: Roulette { survival: Survival::Linear, start: 2 }, seed: 17, ..root };
    // Relative, as relMSE: the roulette's noise is in the pixels lit indirectly, the dim ones.
    let noise = |img: &PtImage| {
        let pixels = img.mean.iter().zip(&img.variance_of_mean);
        pixels.map(|(m, v)| (0..3).map(|c| v[c] as f64 / (m[c] as f64 * m[c] as f64 + 1e-2)).sum::<f64>()).sum::<f64>()
    };
    for (backend, a, b) in cornell_pair_converges("√β and β roulettes", &root, &linear) {
        let (na, nb) = (noise(&a), noise(&b));
        eprintln!("{backend}: relative noise with √β {na:.3e}, with β {nb:.3e}");
        assert!(na < 0.9 * nb, "{backend}: √β roulette noise {na:.3e}, β's {nb:.3e}");
    }
}

/// The passes that read the scene and the path state as texels and their address variants (for
/// arrays past the texel limit) decode the same bits: identical images, on the textured scene
/// with every material kind and on many lights through the hierarchy, one sample deep and three.
#[test]
fn texel_and_address_passes_render_the_same_bits() {
    use shadowguide::scene;
    let ctx = common::gpu();
    let shaders = ShaderLibrary::embedded().unwrap();
    let textured = scene::load_gltf_slice(scene::builtin::generate("textured").unwrap().as_bytes(), None).unwrap();
    let textured_camera = textured.camera(None).unwrap();
    let (room, room_camera) = many_light_room();
    for (what, scene, camera) in [("textured", &textured, &textured_camera), ("many lights", &room, &room_camera)] {
        let gpu = GpuScene::upload(&ctx, scene).unwrap();
        for (sampler, depth) in [(SamplerKind::Hierarchy, 3), (SamplerKind::Power, 1)] {
            let s = PtSettings { sampler, lambert_only: false, ..settings(32, 24, 2, depth) };
            let texels = PathTracer::new(&ctx, &shaders).unwrap().render(&gpu, camera, &s, false, |_, _| {});
            let addresses =
                PathTracer::new(&ctx, &shaders).unwrap().through_addresses().render(&gpu, camera, &s, false, |_, _| {});
            let (texels, addresses) = (texels.unwrap().0, addresses.unwrap().0);
            assert!(common::image_mean(&texels).0 > 0.0, "{what}: black image");
            assert!(
                texels.mean == addresses.mean && texels.variance_of_mean == addresses.variance_of_mean,
                "{what}, {sampler:?}, depth {depth}: texel and address passes render different images"
            );
        }
    }
    common::assert_validation_clean(&ctx);
}

/// Renders the furnace (40×32, 2 spp, depth 5: the closed room keeps every camera path alive past
/// its first vertex, and roulette thins them from the second on) with the default path tracer and
/// with each of `variants`, and asserts the same bits.
fn assert_furnace_renders_the_same_bits(variants: &[(&str, &dyn Fn(PathTracer) -> PathTracer)]) {
    let (scene, camera) = common::furnace::scene(2);
    let ctx = common::gpu();
    let shaders = ShaderLibrary::embedded().unwrap();
    let gpu = GpuScene::upload(&ctx, &scene).unwrap();
    let s = settings(40, 32, 2, 5);
    let render = |tracer: PathTracer| tracer.render(&gpu, &camera, &s, false, |_, _| {}).unwrap().0;
    let plain = render(PathTracer::new(&ctx, &shaders).unwrap());
    assert!(common::image_mean(&plain).0 > 0.0, "black image");
    for (what, variant) in variants {
        let image = render(variant(PathTracer::new(&ctx, &shaders).unwrap()));
        assert!(
            image.mean == plain.mean && image.variance_of_mean == plain.variance_of_mean,
            "{what}: a different image"
        );
    }
    common::assert_validation_clean(&ctx);
}

/// The later vertices' passes run over the paths the shade pass before queued, from a dispatch
/// it folds into a second row past `fold_groups` workgroups (pt_common.glsl; 4,194,240 paths at
/// the device's least limit). Folded into rows of one and of three workgroups the render is the
/// same bits: a path the queue lost, or a workgroup the fold left out, would leave its pixel
/// without its later bounces.
#[test]
fn folded_dispatches_of_the_live_paths_render_the_same_bits() {
    assert_furnace_renders_the_same_bits(&[
        ("dispatches folded at 1 workgroup", &|t: PathTracer| t.folding_dispatches_at(1)),
        ("dispatches folded at 3 workgroups", &|t: PathTracer| t.folding_dispatches_at(3)),
    ]);
}

/// The pixels run through a pool of paths in turns where the path arrays would not fit one
/// binding: in four turns of 320 paths, and in three of 448 (the last one short), the image is the
/// one a single turn renders, bit for bit — each path keeps its pixel's numbers and sums; so it is
/// with the passes that read through addresses, and with the queues' dispatches folded.
#[test]
fn a_render_in_turns_of_the_path_pool_is_the_same_bits() {
    assert_furnace_renders_the_same_bits(&[
        ("turns of 320 paths", &|t: PathTracer| t.with_path_pool(320)),
        ("turns of 448 paths", &|t: PathTracer| t.with_path_pool(448)),
        ("turns of 320 paths through addresses", &|t: PathTracer| t.through_addresses().with_path_pool(320)),
        ("turns of 448 paths folded at 1 workgroup", &|t: PathTracer| t.with_path_pool(448).folding_dispatches_at(1)),
    ]);
}

/// 64 shadow rays a vertex over 256×256 pixels would be 335 MB of shadow rays, past lavapipe's
/// 128 MiB storage bindings: the pool holds what fits, the validation layer stays quiet, and the
/// image is the CPU twin's pixel for pixel.
#[test]
fn shadow_rays_past_one_binding_render_in_turns_as_on_the_cpu() {
    use shadowguide::scene;
    let scene = scene::load_gltf_slice(scene::builtin::generate("textured").unwrap().as_bytes(), None).unwrap();
    let camera = scene.camera(None).unwrap();
    let s = PtSettings { lambert_only: false, shadow_rays: 64, ..settings(256, 256, 2, 1) };
    assert_same_seed_images_agree("64 shadow rays a vertex", &scene, &camera, &s);
}
