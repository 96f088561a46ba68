//! Path space filtering: the CPU twin against itself (a filter of cells far below a pixel changes
//! nothing; real cells cut the error and keep the flux and the texture), and the GPU against the
//! twin pixel by pixel at the same seed.

mod common;

use shadowguide::eval::Metrics;
use shadowguide::lights::SamplerKind;
use shadowguide::psf::PsfSettings;
use shadowguide::render::{render_cpu, GpuScene, PathTracer, PixelFilter, PtImage, PtSettings, PtStats, SceneArrays};
use shadowguide::scene::{self, builtin, Camera, Scene};
use shadowguide::vk::ShaderLibrary;

fn builtin_scene(name: &str) -> (Scene, Camera) {
    let scene = scene::load_gltf_slice(builtin::generate(name).unwrap().as_bytes(), None).unwrap();
    let camera = scene.camera(None).unwrap();
    (scene, camera)
}

fn settings(width: u32, height: u32, spp: u32, max_depth: u32, psf: Option<PsfSettings>) -> PtSettings {
    PtSettings {
        width,
        height,
        spp,
        seed: 3,
        max_depth,
        shadow_rays: 1,
        sampler: SamplerKind::Hierarchy,
        pixel_filter: PixelFilter::Box,
        pattern: Default::default(),
        solid_angle_lights: false,
        roulette: Default::default(),
        lambert_only: false,
        guide: Default::default(),
        psf,
    }
}

fn cpu(arrays: &SceneArrays, camera: &Camera, s: &PtSettings) -> (PtImage, PtStats) {
    render_cpu(arrays, camera, s, |_, _| {}).unwrap()
}

fn metrics(img: &PtImage, reference: &PtImage) -> Metrics {
    Metrics::of(&img.mean, &reference.mean).unwrap()
}

/// Cells far below a pixel hold one path each: every path gets its own radiance back through
/// the records and the cells (pre + weight · (L − pre) / weight), so nothing may change but the
/// last bits — while all paths did go through the filter.
#[test]
fn cells_far_below_a_pixel_change_no_pixel() {
    let (scene, camera) = builtin_scene("cornell");
    let arrays = SceneArrays::build(&scene).unwrap();
    let tiny = PsfSettings { cell_pixels: 1e-3, finest_cell: 1e-9, ..PsfSettings::default() };
    let (plain, _) = cpu(&arrays, &camera, &settings(48, 48, 2, 4, None));
    let (filtered, stats) = cpu(&arrays, &camera, &settings(48, 48, 2, 4, Some(tiny)));
    let stats = stats.psf.expect("a filtered render reports its filter");
    assert!(stats.filtered_share > 0.9, "{stats}");
    assert!(stats.cells as f64 > 0.99 * stats.filtered_share * 48.0 * 48.0, "paths shared cells: {stats}");
    for (i, (a, b)) in plain.mean.iter().zip(&filtered.mean).enumerate() {
        for c in 0..3 {
            assert!((a[c] - b[c]).abs() <= 1e-4 * a[c].abs().max(1e-2), "pixel {i}: {a:?} unfiltered, {b:?} filtered");
        }
    }
}

/// The talk's comparison on a multi-bounce scene: the filter cuts the error far below the
/// unfiltered image's at equal samples, and the same paths carry the same light in all (within
/// 1%: a cell's vertices share their light, and it moves only between pixels of unequal albedo).
#[test]
fn the_filter_cuts_the_error_and_keeps_the_flux() {
    let (scene, camera) = builtin_scene("cornell");
    let arrays = SceneArrays::build(&scene).unwrap();
    let (reference, _) = cpu(&arrays, &camera, &PtSettings { seed: 99, ..settings(128, 128, 256, 5, None) });
    let (plain, _) = cpu(&arrays, &camera, &settings(128, 128, 8, 5, None));
    let (filtered, stats) = cpu(&arrays, &camera, &settings(128, 128, 8, 5, Some(PsfSettings::default())));
    let (p, f) = (metrics(&plain, &reference), metrics(&filtered, &reference));
    let moved = Metrics::of(&filtered.mean, &plain.mean).unwrap().flux_bias;
    eprintln!(
        "relMSE {:.4e} → {:.4e}; flux against the reference {:+.3}% → {:+.3}%, against the same paths unfiltered {:+.3}%; {}",
        p.rel_mse,
        f.rel_mse,
        100.0 * p.flux_bias,
        100.0 * f.flux_bias,
        100.0 * moved,
        stats.psf.unwrap()
    );
    assert!(f.rel_mse < 0.5 * p.rel_mse, "filtered relMSE {:.4e}, unfiltered {:.4e}", f.rel_mse, p.rel_mse);
    assert!(moved.abs() < 0.01, "the filter changed the flux of the same paths by {:+.2}%", 100.0 * moved);
}

/// The cells average irradiance, not radiance: each pixel multiplies its cell's mean back by its
/// own albedo, so a texture finer than the cells stays sharp. Averaging radiance instead would
/// blur it past the unfiltered image's error at these samples.
#[test]
fn textures_finer_than_the_cells_stay_sharp() {
    let (scene, camera) = builtin_scene("textured");
    let arrays = SceneArrays::build(&scene).unwrap();
    let (reference, _) = cpu(&arrays, &camera, &PtSettings { seed: 99, ..settings(96, 72, 512, 3, None) });
    let (plain, _) = cpu(&arrays, &camera, &settings(96, 72, 32, 3, None));
    let (filtered, _) = cpu(&arrays, &camera, &settings(96, 72, 32, 3, Some(PsfSettings::default())));
    let (p, f) = (metrics(&plain, &reference), metrics(&filtered, &reference));
    eprintln!("textured scene, 32 spp: relMSE {:.4e} unfiltered, {:.4e} filtered", p.rel_mse, f.rel_mse);
    assert!(f.rel_mse < 0.8 * p.rel_mse, "filtered relMSE {:.4e}, unfiltered {:.4e}", f.rel_mse, p.rel_mse);
}

/// At direct light every filter vertex is a camera ray's hit (throughput 1), and a cell hands its
/// vertices exactly the light they gathered, in shares of their albedo: the filtered image's total
/// is the unfiltered one's to float precision, however the textured scene's albedos vary in a cell.
#[test]
fn cells_of_camera_hits_hand_out_exactly_the_light_they_gathered() {
    let (scene, camera) = builtin_scene("textured");
    let arrays = SceneArrays::build(&scene).unwrap();
    let big = PsfSettings { cell_pixels: 16.0, ..PsfSettings::default() };
    let (plain, _) = cpu(&arrays, &camera, &settings(96, 72, 4, 1, None));
    let (filtered, stats) = cpu(&arrays, &camera, &settings(96, 72, 4, 1, Some(big)));
    let moved = Metrics::of(&filtered.mean, &plain.mean).unwrap();
    eprintln!("flux moved {:+.2e}, relMSE between them {:.3e}; {}", moved.flux_bias, moved.rel_mse, stats.psf.unwrap());
    assert!(moved.rel_mse > 1e-4, "the filter changed nothing: the test would prove nothing");
    assert!(moved.flux_bias.abs() < 1e-5, "the cells created or lost {:+.2e} of the light", moved.flux_bias);
}

/// Share of pixels that differ beyond float precision, and the block z-scores.
fn agreement(a: &PtImage, b: &PtImage) -> (f64, f64, f64) {
    let diverged = a
        .mean
        .iter()
        .zip(&b.mean)
        .filter(|(x, y)| {
            let scale = x.iter().chain(y.iter()).fold(1e-3f32, |m, &v| m.max(v.abs()));
            (0..3).any(|c| (x[c] - y[c]).abs() > 1e-4 * scale)
        })
        .count();
    let (z2, worst) = common::block_z_scores(a, b);
    (diverged as f64 / a.mean.len() as f64, z2, worst)
}

/// GPU and CPU draw the same numbers, so their filter vertices, cells and means are the same but
/// for the order of the float additions (atomics on the GPU, path order on the CPU): with the
/// hierarchy, pixel by pixel to float precision. A guided sampler learns through float atomics
/// too, so its pmfs differ in the last bits and its paths with them: there the filtered images
/// agree within their error bars, and the filter vertices still to the path.
#[test]
fn the_gpu_filters_as_its_cpu_twin_pixel_by_pixel() {
    let ctx = common::gpu();
    let shaders = ShaderLibrary::embedded().unwrap();
    let tracer = PathTracer::new(&ctx, &shaders).unwrap();
    // The glossy hall's floor is no filter vertex: its paths filter at their second vertex or
    // later, in the shade passes that keep the filter (the others leave it out after the first).
    for name in ["cornell", "textured", "glossy"] {
        let (scene, camera) = builtin_scene(name);
        let arrays = SceneArrays::build(&scene).unwrap();
        let gpu_scene = GpuScene::upload(&ctx, &scene).unwrap();
        for sampler in [SamplerKind::Hierarchy, SamplerKind::CdfHierarchy] {
            let s = PtSettings { sampler, ..settings(64, 48, 4, 4, Some(PsfSettings::default())) };
            let (gpu, gpu_stats) = tracer.render(&gpu_scene, &camera, &s, false, |_, _| {}).unwrap();
            let (twin, twin_stats) = cpu(&arrays, &camera, &s);
            let (g, t) = (gpu_stats.psf.unwrap(), twin_stats.psf.unwrap());
            let (share, z2, worst) = agreement(&gpu, &twin);
            eprintln!(
                "{name}, {}: {:.2}% of the pixels differ; blocks: mean z² {z2:.3}, largest |z| {worst:.2}; GPU {g}; twin {t}",
                sampler.name(),
                100.0 * share
            );
            assert_eq!(g.cells, t.cells, "{name}: GPU and CPU claimed different cells");
            assert_eq!(g.filtered_share, t.filtered_share, "{name}: GPU and CPU filtered different paths");
            assert_eq!((g.give_ups, g.float_give_ups), (0, 0), "{name}: {g}");
            assert!(common::image_mean(&twin).0 > 0.01, "{name}: the image is black");
            if sampler == SamplerKind::Hierarchy {
                assert!(share < 0.01, "{name}: {:.2}% of the pixels differ between GPU and CPU", 100.0 * share);
            }
            assert!(z2 < 2.0 && worst < 5.0, "{name}: GPU and CPU images differ beyond their error bars");
        }
    }
    common::assert_validation_clean(&ctx);
}

/// Settings that cannot filter are refused before any work, naming the option.
#[test]
fn bad_filter_settings_are_refused_by_name() {
    for (bad, option) in [
        (PsfSettings { cell_pixels: 0.0, ..PsfSettings::default() }, "--psf-cell-pixels"),
        (PsfSettings { cell_pixels: f32::NAN, ..PsfSettings::default() }, "--psf-cell-pixels"),
        (PsfSettings { min_roughness: 1.5, ..PsfSettings::default() }, "--psf-min-roughness"),
    ] {
        let err = settings(8, 8, 1, 2, Some(bad)).check().expect_err("refused").to_string();
        assert!(err.contains(option), "{err}");
    }
    assert!(settings(8, 8, 1, 2, Some(PsfSettings::default())).check().is_ok());
}

/// The filter's passes read its vertices through binding 19 or, past the storage-binding limit,
/// through their address (`.address` variants, the glossy hall's later vertices included): the
/// same images but for the order of the cells' float additions.
#[test]
fn bound_and_address_filter_passes_render_the_same_images() {
    let ctx = common::gpu();
    let shaders = ShaderLibrary::embedded().unwrap();
    for name in ["cornell", "glossy"] {
        let (scene, camera) = builtin_scene(name);
        let gpu_scene = GpuScene::upload(&ctx, &scene).unwrap();
        let s = settings(48, 32, 2, 4, Some(PsfSettings::default()));
        let bound = PathTracer::new(&ctx, &shaders).unwrap().render(&gpu_scene, &camera, &s, false, |_, _| {});
        let addressed = PathTracer::new(&ctx, &shaders).unwrap().through_addresses().render(
            &gpu_scene,
            &camera,
            &s,
            false,
            |_, _| {},
        );
        let ((bound, bound_stats), (addressed, addressed_stats)) = (bound.unwrap(), addressed.unwrap());
        assert_eq!(bound_stats.psf, addressed_stats.psf, "{name}: the two filtered different paths");
        assert!(bound_stats.psf.unwrap().filtered_share > 0.5, "{name}: {}", bound_stats.psf.unwrap());
        let (share, _, _) = agreement(&bound, &addressed);
        assert!(share == 0.0, "{name}: {:.2}% of the pixels differ beyond 1e-4", 100.0 * share);
    }
    common::assert_validation_clean(&ctx);
}

/// 64 shadow rays a vertex over 256×256 pixels (335 MB of shadow rays, past lavapipe's 128 MiB
/// storage bindings) with the filter on: the pool takes its turns, each pooling its own paths in
/// the cells, the validation layer stays quiet (it reported the shadow rays' binding when a
/// filtered render took every pixel at once), and the image is the CPU twin's within its error
/// bars (the twin pools a sample's paths: only cells cut by a turn's edge see fewer).
#[test]
fn a_filtered_render_past_one_binding_takes_turns_and_agrees_with_the_twin() {
    let ctx = common::gpu();
    let shaders = ShaderLibrary::embedded().unwrap();
    let (scene, camera) = builtin_scene("textured");
    let arrays = SceneArrays::build(&scene).unwrap();
    let gpu_scene = GpuScene::upload(&ctx, &scene).unwrap();
    let s = PtSettings { shadow_rays: 64, ..settings(256, 256, 2, 2, Some(PsfSettings::default())) };
    let (gpu, gpu_stats) =
        PathTracer::new(&ctx, &shaders).unwrap().render(&gpu_scene, &camera, &s, false, |_, _| {}).unwrap();
    let (twin, twin_stats) = cpu(&arrays, &camera, &s);
    let (g, t) = (gpu_stats.psf.unwrap(), twin_stats.psf.unwrap());
    let (_, z2, worst) = agreement(&gpu, &twin);
    eprintln!("filtered in turns: blocks mean z² {z2:.3}, largest |z| {worst:.2}; GPU (last turn) {g}; twin {t}");
    // The last turn is the image's bottom rows, the floor's: its paths filter as the image's do.
    assert!(g.filtered_share > 0.25 && t.filtered_share > 0.25, "GPU {g}; twin {t}");
    assert!(g.paths < t.paths && t.paths == 256 * 256, "the GPU took no turns: GPU {g}; twin {t}");
    assert_eq!((g.give_ups, g.float_give_ups), (0, 0), "{g}");
    assert!(common::image_mean(&twin).0 > 0.01, "the image is black");
    assert!(z2 < 2.0 && worst < 5.0, "GPU in turns and CPU images differ beyond their error bars");
    common::assert_validation_clean(&ctx);
}
