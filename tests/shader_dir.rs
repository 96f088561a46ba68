//! `--shader-dir`: GLSL compiled at start-up with shaderc replaces the embedded SPIR-V.

mod common;

use std::path::{Path, PathBuf};

use glam::Vec3;
use shadowguide::lights::SamplerKind;
use shadowguide::render::{GpuScene, PathTracer, PixelFilter, PtImage, PtSettings};
use shadowguide::scene::{Camera, PunctualKind, PunctualLight};
use shadowguide::vk::{Context, ShaderLibrary};

/// A copy of `glsl/` without the test probes, which a shader directory need not carry.
fn copy_glsl(to: &Path) {
    copy_tree(&Path::new(env!("CARGO_MANIFEST_DIR")).join("glsl"), to);
}

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap();
        if p.is_dir() && name != shadowguide::vk::PROBE_FOLDER {
            copy_tree(&p, &to.join(name));
        } else if p.is_file() {
            std::fs::copy(&p, to.join(name)).unwrap();
        }
    }
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shadowguide-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn render_with(ctx: &Context, shaders: &ShaderLibrary) -> PtImage {
    let mut scene = common::box_city(6);
    scene.punctual_lights.push(PunctualLight {
        name: "sun-ish".into(),
        position: Vec3::new(0.5, 2.0, 0.5),
        direction: -Vec3::Y,
        intensity: Vec3::splat(3.0),
        kind: PunctualKind::Point,
    });
    let (lo, hi) = scene.bounds().unwrap();
    let camera = Camera::framing(lo, hi);
    let gpu = GpuScene::upload(ctx, &scene).unwrap();
    let settings = PtSettings {
        width: 48,
        height: 32,
        spp: 2,
        seed: 5,
        max_depth: 3,
        shadow_rays: 1,
        sampler: SamplerKind::Hierarchy,
        pixel_filter: PixelFilter::Box,
        pattern: Default::default(),
        solid_angle_lights: false,
        roulette: Default::default(),
        lambert_only: false,
        guide: Default::default(),
        psf: None,
    };
    let tracer = PathTracer::new(ctx, shaders).unwrap();
    tracer.render(&gpu, &camera, &settings, false, |_, _| {}).unwrap().0
}

#[test]
fn an_edited_shader_changes_the_result() {
    let ctx = common::gpu();
    let dir = temp_dir("shaders");
    copy_glsl(&dir);
    let unedited = ShaderLibrary::compile_dir(&dir).unwrap();
    let pass = dir.join("render/pt_accumulate.comp");
    let source = std::fs::read_to_string(&pass).unwrap();
    let anchor = "vec3 l = path.radiance;";
    assert!(source.contains(anchor), "pt_accumulate.comp changed: update this test's anchor");
    std::fs::write(&pass, source.replace(anchor, "vec3 l = 2.0 * path.radiance;")).unwrap();
    let edited = ShaderLibrary::compile_dir(&dir).unwrap();

    let base = render_with(&ctx, &ShaderLibrary::embedded().unwrap());
    let same = render_with(&ctx, &unedited);
    let doubled = render_with(&ctx, &edited);
    assert!(base.mean.iter().any(|p| p[0] > 0.0), "the test scene rendered black");
    assert!(base.mean == same.mean, "shaderc's build of the same GLSL renders differently");
    for (b, d) in base.mean.iter().zip(&doubled.mean) {
        for c in 0..3 {
            assert_eq!(d[c], 2.0 * b[c]);
        }
    }
    common::assert_validation_clean(&ctx);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_broken_shader_names_file_and_line() {
    let dir = temp_dir("broken");
    copy_glsl(&dir);
    let trace = dir.join("render/trace.comp");
    let mut lines: Vec<String> = std::fs::read_to_string(&trace).unwrap().lines().map(String::from).collect();
    let at = lines.iter().position(|l| l.contains("void main()")).unwrap();
    lines.insert(at + 1, "    this is not glsl;".into());
    std::fs::write(&trace, lines.join("\n")).unwrap();
    let err = ShaderLibrary::compile_dir(&dir).err().expect("a broken shader must not compile");
    let text = format!("{err:#}");
    assert!(text.contains("trace.comp") && text.contains(&format!(":{}:", at + 2)), "{text}");

    let missing = ShaderLibrary::compile_dir(&dir.join("nope")).err().expect("a missing dir is an error");
    assert!(format!("{missing:#}").contains("cannot read"), "{missing:#}");

    // A directory without a pass is refused, naming it (and the variants it lacks).
    let incomplete = temp_dir("incomplete");
    copy_glsl(&incomplete);
    std::fs::remove_file(incomplete.join("render/pt_shadow.comp")).unwrap();
    let err = format!("{:#}", ShaderLibrary::compile_dir(&incomplete).err().expect("a pass is missing"));
    assert!(err.contains("render/pt_shadow.comp") && err.contains("variant atomic_float"), "{err}");
    let _ = std::fs::remove_dir_all(&incomplete);
    let _ = std::fs::remove_dir_all(&dir);
}
