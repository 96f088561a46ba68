//! Path space filtering: the CPU twin against itself (a filter of cells far below a pixel changes
//! nothing; real cells cut the error and keep the flux and the texture), and the GPU against the
//! twin pixel by pixel at the same seed.

mod common;

use shadowguide::eval::Metrics;
use shadowguide::lights::SamplerKind;
use shadowguide::psf::PsfSettings;
use shadowguide::render::{render_cpu, PixelFilter, PtImage, PtSettings, PtStats, SceneArrays};
use shadowguide::scene::{self, builtin, Camera, Scene};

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
