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
    let oracle = auto_backend(&gpu, &camera, &shadowguide::render::PtSettings { sampler: SamplerKind::Oracle, ..base });
    let choice = auto_backend(&gpu, &camera, &base).unwrap();
    if !ctx.info().is_cpu() {
        assert_eq!(choice.backend, Backend::Gpu, "a hardware GPU is taken without a probe: {choice:?}");
        return;
    }
    assert_eq!(oracle.unwrap().backend, Backend::Cpu, "the oracle runs on the CPU twin only");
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
