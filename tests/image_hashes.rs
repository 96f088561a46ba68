//! A behaviour lock for refactoring: every built-in scene rendered small at a fixed seed on both
//! backends, hashed bit for bit, against the hashes recorded in `tests/image_hashes.txt`. A change
//! that is meant to alter images rerecords them with `SHADOWGUIDE_UPDATE_HASHES=1` and says so in
//! its commit message; a refactoring must leave every line as it is.
//!
//! lavapipe's JIT compiles for the host CPU, so the GPU hashes are only comparable on the device and
//! CPU they were recorded on: the file names both, and elsewhere the GPU lines are reported, not checked.

mod common;

use shadowguide::lights::SamplerKind;
use shadowguide::render::{render_cpu, GpuScene, PathTracer, PixelFilter, PtImage, PtSettings, SceneArrays};
use shadowguide::scene::{self, builtin};
use shadowguide::vk::ShaderLibrary;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Samplers whose images are a pure function of the seed on both backends. The guided ones learn
/// through float atomics whose order the scheduler picks, so their bits vary from run to run.
const SAMPLERS: [SamplerKind; 3] = [SamplerKind::Uniform, SamplerKind::Power, SamplerKind::Hierarchy];

/// The oracle too (CPU only), where it is affordable: it traces a shadow ray to every light.
const ORACLE_MAX_LIGHTS: u32 = 100;

fn settings(sampler: SamplerKind) -> PtSettings {
    PtSettings {
        width: 24,
        height: 16,
        spp: 2,
        seed: 5,
        max_depth: 3,
        shadow_rays: 1,
        sampler,
        pixel_filter: PixelFilter::Tent,
        pattern: Default::default(),
        solid_angle_lights: false,
        roulette: Default::default(),
        lambert_only: false,
        guide: Default::default(),
        psf: None,
    }
}

/// FNV-1a over the mean and variance images' f32 bits: stable across Rust versions, unlike `DefaultHasher`.
fn hash(img: &PtImage) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for c in img.mean.iter().chain(&img.variance_of_mean).flatten() {
        for b in c.to_bits().to_le_bytes() {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    }
    format!("{h:016x}")
}

/// The CPU as /proc/cpuinfo names it (lavapipe's code generation depends on it).
fn cpu_model() -> String {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = info.lines().find_map(|l| l.strip_prefix("model name")).and_then(|l| l.split(':').nth(1));
    model.map_or_else(|| std::env::consts::ARCH.to_string(), |m| m.trim().to_string())
}

fn hashes_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/image_hashes.txt")
}

/// `device <name>` on the first line, then `scene backend sampler hash` lines.
fn read_recorded() -> (String, BTreeMap<String, String>) {
    let text = std::fs::read_to_string(hashes_path()).unwrap_or_default();
    let mut lines = text.lines();
    let device = lines.next().and_then(|l| l.strip_prefix("device ")).unwrap_or("").to_string();
    let map = lines.filter_map(|l| l.rsplit_once(' ')).map(|(key, hash)| (key.to_string(), hash.to_string())).collect();
    (device, map)
}

#[test]
fn every_builtin_scene_renders_the_recorded_bits_on_both_backends() {
    let ctx = common::gpu();
    let device = format!("{} on {}", ctx.info().name, cpu_model());
    let tracer = PathTracer::new(&ctx, &ShaderLibrary::embedded().unwrap()).unwrap();
    let mut now = BTreeMap::new();
    for name in builtin::NAMES {
        let scene = scene::load_gltf_slice(builtin::generate(name).unwrap().as_bytes(), None).unwrap();
        let camera = scene.camera(None).unwrap();
        let arrays = SceneArrays::build(&scene).unwrap();
        let gpu = GpuScene::upload(&ctx, &scene).unwrap();
        for sampler in SAMPLERS {
            let s = settings(sampler);
            let label = format!("{sampler:?}").to_lowercase();
            let cpu = render_cpu(&arrays, &camera, &s, |_, _| {}).unwrap().0;
            now.insert(format!("{name} cpu {label}"), hash(&cpu));
            let img = tracer.render(&gpu, &camera, &s, false, |_, _| {}).unwrap().0;
            now.insert(format!("{name} gpu {label}"), hash(&img));
        }
        if arrays.light_count() <= ORACLE_MAX_LIGHTS {
            let oracle = render_cpu(&arrays, &camera, &settings(SamplerKind::Oracle), |_, _| {}).unwrap().0;
            now.insert(format!("{name} cpu oracle"), hash(&oracle));
        }
    }
    common::assert_validation_clean(&ctx);

    if std::env::var_os("SHADOWGUIDE_UPDATE_HASHES").is_some() {
        let body: String = now.iter().map(|(k, h)| format!("{k} {h}\n")).collect();
        std::fs::write(hashes_path(), format!("device {device}\n{body}")).unwrap();
        return;
    }
    let (recorded_device, recorded) = read_recorded();
    assert!(!recorded.is_empty(), "no recorded hashes: run with SHADOWGUIDE_UPDATE_HASHES=1");
    let same_device = recorded_device == device;
    if !same_device {
        eprintln!("GPU hashes recorded on {recorded_device:?}, this is {device:?}: only the CPU's are checked");
    }
    let mut changed = Vec::new();
    for (key, h) in &now {
        let checked = same_device || key.contains(" cpu ");
        match recorded.get(key) {
            Some(r) if r == h => {}
            _ if !checked => {}
            Some(r) => changed.push(format!("{key}: recorded {r}, now {h}")),
            None => changed.push(format!("{key}: not recorded")),
        }
    }
    assert!(changed.is_empty(), "images changed (rerecord only for an intended change):\n{}", changed.join("\n"));
}
