//! The white furnace (tests/common/furnace.rs) at max depth 1, 3 and 8, every light sampler, both
//! backends: every pixel's expected value is Le · Σ_{i=0..D} ρ^i, so any bias at any depth —
//! in NEE, MIS, Russian roulette, the guided cells at secondary vertices, ray offsets in corners —
//! shows as an image mean off the closed form or a block of pixels beyond its error bar.

mod common;

use common::furnace;
use shadowguide::lights::SamplerKind;
use shadowguide::render::{render_cpu, GpuScene, PathTracer, PixelFilter, PtImage, PtSettings, SceneArrays};
use shadowguide::vk::ShaderLibrary;

const SAMPLERS: [SamplerKind; 5] =
    [SamplerKind::Uniform, SamplerKind::Power, SamplerKind::Hierarchy, SamplerKind::Cdf, SamplerKind::CdfHierarchy];

/// Quads along each edge of a room wall: 6 walls × 8² quads × 2, plus the box: 808 emitters.
const PATCHES: u32 = 8;

fn settings(sampler: SamplerKind, max_depth: u32) -> PtSettings {
    PtSettings {
        width: 48,
        height: 48,
        // Longer paths are noisier (roulette): more samples keep σ of the mean below 0.1%.
        spp: match max_depth {
            1 => 64,
            2..=3 => 128,
            _ => 192,
        },
        seed: 3,
        max_depth,
        shadow_rays: 1,
        sampler,
        pixel_filter: PixelFilter::Box,
        pattern: Default::default(),
        solid_angle_lights: false,
        roulette: Default::default(),
        lambert_only: true,
        guide: Default::default(),
        psf: None,
    }
}

/// Per channel: the image mean's relative error and its standard error; the largest |z| of an
/// 8×8 block's mean against the closed form.
struct Check {
    relative: [f64; 3],
    sigma: [f64; 3],
    worst_block: f64,
}

fn check(image: &PtImage, expected: [f64; 3]) -> Check {
    const B: u32 = 8;
    let n = image.mean.len() as f64;
    let mut relative = [0.0; 3];
    let mut sigma = [0.0; 3];
    for c in 0..3 {
        let mean = image.mean.iter().map(|p| p[c] as f64).sum::<f64>() / n;
        let var: f64 = image.variance_of_mean.iter().map(|v| v[c] as f64).sum::<f64>() / (n * n);
        relative[c] = mean / expected[c] - 1.0;
        sigma[c] = var.sqrt() / expected[c];
    }
    let mut worst_block = 0f64;
    for by in 0..image.height / B {
        for bx in 0..image.width / B {
            for (c, &e) in expected.iter().enumerate() {
                let (mut sum, mut var) = (0.0f64, 0.0f64);
                for y in by * B..(by + 1) * B {
                    for x in bx * B..(bx + 1) * B {
                        let i = (y * image.width + x) as usize;
                        sum += image.mean[i][c] as f64 - e;
                        var += image.variance_of_mean[i][c] as f64;
                    }
                }
                worst_block = worst_block.max(sum.abs() / var.sqrt());
            }
        }
    }
    Check { relative, sigma, worst_block }
}

fn assert_furnace(who: &str, image: &PtImage, depth: u32) {
    let c = check(image, furnace::expected(depth));
    eprintln!(
        "{who}, depth {depth}: mean off by {:+.3}% / {:+.3}% / {:+.3}% (σ {:.3}% / {:.3}% / {:.3}%), worst 8×8 block {:.2}σ",
        100.0 * c.relative[0],
        100.0 * c.relative[1],
        100.0 * c.relative[2],
        100.0 * c.sigma[0],
        100.0 * c.sigma[1],
        100.0 * c.sigma[2],
        c.worst_block
    );
    for ch in 0..3 {
        assert!(
            c.sigma[ch] < 0.001,
            "{who}, depth {depth}: too noisy to test 0.3% at 3σ (σ {:.3}%)",
            100.0 * c.sigma[ch]
        );
        assert!(
            c.relative[ch].abs() < 0.003,
            "{who}, depth {depth}: channel {ch}'s mean is {:+.3}% off Le·Σρ^i",
            100.0 * c.relative[ch]
        );
    }
    assert!(c.worst_block < 4.0, "{who}, depth {depth}: an 8×8 block is {:.2}σ off Le·Σρ^i", c.worst_block);
}

fn furnace_cpu(depth: u32) {
    let (scene, camera) = furnace::scene(PATCHES);
    let arrays = SceneArrays::build(&scene).unwrap();
    for sampler in SAMPLERS {
        let (image, _) = render_cpu(&arrays, &camera, &settings(sampler, depth), |_, _| {}).unwrap();
        assert_furnace(&format!("CPU {}", sampler.name()), &image, depth);
    }
}

fn furnace_gpu(depth: u32) {
    let (scene, camera) = furnace::scene(PATCHES);
    let ctx = common::gpu();
    let gpu_scene = GpuScene::upload(&ctx, &scene).unwrap();
    let tracer = PathTracer::new(&ctx, &ShaderLibrary::embedded().unwrap()).unwrap();
    for sampler in SAMPLERS {
        let (image, _) = tracer.render(&gpu_scene, &camera, &settings(sampler, depth), false, |_, _| {}).unwrap();
        assert_furnace(&format!("GPU {}", sampler.name()), &image, depth);
    }
    common::assert_validation_clean(&ctx);
}

#[test]
fn furnace_cpu_depth_1() {
    furnace_cpu(1);
}

#[test]
fn furnace_cpu_depth_3() {
    furnace_cpu(3);
}

#[test]
fn furnace_cpu_depth_8() {
    furnace_cpu(8);
}

#[test]
fn furnace_gpu_depth_1() {
    furnace_gpu(1);
}

#[test]
fn furnace_gpu_depth_3() {
    furnace_gpu(3);
}

#[test]
fn furnace_gpu_depth_8() {
    furnace_gpu(8);
}
