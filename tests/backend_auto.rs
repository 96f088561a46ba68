//! `--backend auto`: the CPU twin where no device is open or the sampler runs only there, a
//! hardware GPU without asking, and on a CPU device (lavapipe) whichever measured faster.

mod common;

use shadowguide::compare::auto_backend;
use shadowguide::lights::SamplerKind;
use shadowguide::render::{Backend, Engine, SceneArrays};
use shadowguide::scene;
use shadowguide::vk::ShaderLibrary;

#[test]
fn auto_picks_the_backend_that_measured_faster_and_says_why() {
    let scene = scene::default_scene().unwrap();
    let camera = scene.camera(None).unwrap();
    let base = shadowguide::render::PtSettings { max_depth: 3, ..shadowguide::bench::suite::base_settings(48, 32) };

    let cpu = Engine::cpu(SceneArrays::build(&scene).unwrap());
    let choice = auto_backend(&cpu, &camera, &base).unwrap();
    assert_eq!(choice.backend, Backend::Cpu);
    assert!(choice.rates.is_none() && choice.reason.contains("no Vulkan device"), "{choice:?}");

    let ctx = common::gpu();
    let gpu = Engine::gpu(&ctx, &ShaderLibrary::embedded().unwrap(), SceneArrays::build(&scene).unwrap()).unwrap();
    // The oracle runs on the twin alone: there whatever the device, and the device refuses it.
    let oracle = shadowguide::render::PtSettings { sampler: SamplerKind::Oracle, ..base };
    assert_eq!(
        auto_backend(&gpu, &camera, &oracle).unwrap().backend,
        Backend::Cpu,
        "the oracle runs on the CPU twin only"
    );
    let refused = gpu.render_on(Backend::Gpu, &camera, &oracle, false, |_, _| {}).expect_err("oracle on the GPU");
    assert!(refused.to_string().contains("--sampler oracle"), "{refused}");
    let choice = auto_backend(&gpu, &camera, &base).unwrap();
    if !ctx.info().is_cpu() {
        assert_eq!(choice.backend, Backend::Gpu, "a hardware GPU is taken without a probe: {choice:?}");
        return;
    }
    let (gpu_rate, cpu_rate) = choice.rates.expect("a CPU device is measured against the twin");
    assert!(gpu_rate > 0.0 && cpu_rate > 0.0 && gpu_rate.is_finite() && cpu_rate.is_finite(), "{choice:?}");
    let faster = if gpu_rate >= cpu_rate { Backend::Gpu } else { Backend::Cpu };
    assert_eq!(choice.backend, faster, "{choice:?}");
    assert!(
        choice.reason.contains(&format!("{cpu_rate:.2}")) && choice.reason.contains(&format!("{gpu_rate:.2}")),
        "{}",
        choice.reason
    );
    common::assert_validation_clean(&ctx);
}

/// A render whose pixels' sums would not fit one storage binding of the device (8.4M pixels on
/// lavapipe) goes to the CPU twin under `auto`, saying why, and `--backend gpu` refuses it with
/// the reason instead of binding past the limit.
#[test]
fn auto_leaves_a_render_too_large_for_the_device_to_the_twin() {
    let scene = scene::default_scene().unwrap();
    let camera = scene.camera(None).unwrap();
    let ctx = common::gpu();
    let limit = ctx.info().max_storage_buffer_range as u64;
    let width = 4096u32;
    let height = (limit / 16 / width as u64 + 1) as u32;
    if width as u64 * height as u64 > 1 << 25 {
        eprintln!("{}'s bindings hold the sums of every image size a render allows", ctx.info().name);
        return;
    }
    let base = shadowguide::render::PtSettings { width, height, ..shadowguide::bench::suite::base_settings(48, 32) };
    let gpu = Engine::gpu(&ctx, &ShaderLibrary::embedded().unwrap(), SceneArrays::build(&scene).unwrap()).unwrap();
    let choice = auto_backend(&gpu, &camera, &base).unwrap();
    assert_eq!(choice.backend, Backend::Cpu, "{choice:?}");
    assert!(choice.rates.is_none() && choice.reason.contains("MiB of sums"), "{choice:?}");
    let refused = gpu.render_on(Backend::Gpu, &camera, &base, false, |_, _| {}).expect_err("refused");
    assert!(refused.to_string().contains("MiB of sums"), "{refused}");
    common::assert_validation_clean(&ctx);
}
