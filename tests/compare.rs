//! `compare` writes every promised file, one metrics row per sampler and spp, caches its
//! reference, and profiled runs leave one Chrome-trace event per pass per iteration.

mod common;

use shadowguide::compare::{compare, CompareSpec, Progress, ReferenceSpec};
use shadowguide::lights::SamplerKind;
use shadowguide::render::{Backend, Engine, PixelFilter, PtSettings, SceneArrays};
use shadowguide::scene;
use shadowguide::vk::ShaderLibrary;

fn base() -> PtSettings {
    PtSettings {
        width: 24,
        height: 16,
        spp: 1,
        seed: 3,
        max_depth: 2,
        shadow_rays: 1,
        sampler: SamplerKind::Hierarchy,
        pixel_filter: PixelFilter::Box,
        pattern: Default::default(),
        solid_angle_lights: false,
        roulette: Default::default(),
        lambert_only: false,
        guide: Default::default(),
        psf: None,
    }
}

fn out_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("shadowguide-compare-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn compare_writes_every_file_and_one_row_per_sampler_and_spp() {
    let scene = scene::default_scene().unwrap();
    let camera = scene.camera(None).unwrap();
    let engine = Engine::cpu(SceneArrays::build(&scene).unwrap());
    let out = out_dir("files");
    let samplers = vec![SamplerKind::Uniform, SamplerKind::Hierarchy, SamplerKind::CdfHierarchy];
    let spec = CompareSpec {
        scene_id: "cornell".into(),
        samplers: samplers.clone(),
        spps: vec![1, 2],
        equal_time: Some(0.01),
        reference: ReferenceSpec::Render { spp: 8, sampler: SamplerKind::Hierarchy },
        out: out.clone(),
        profile: false,
        backend: Backend::Cpu,
        base: base(),
    };
    let mut log = Vec::new();
    let mut renders = std::collections::HashSet::new();
    let result = compare(
        &engine,
        &camera,
        &spec,
        Progress {
            log: &mut |l| log.push(l.to_string()),
            render: &mut |label, _, _| {
                renders.insert(label.to_string());
            },
        },
    )
    .unwrap();
    assert!(
        renders.contains("reference") && renders.contains("hierarchy-2spp"),
        "progress of every render: {renders:?}"
    );
    for s in &samplers {
        for spp in [1, 2] {
            assert!(out.join(format!("{}-{spp}spp.exr", s.name())).is_file());
        }
        assert!(out.join(format!("{}-equal-time.exr", s.name())).is_file());
    }
    for f in ["metrics.json", "side-by-side.png", "convergence.png", "reference.exr", "reference.json"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    let rows = json["rows"].as_array().unwrap();
    assert_eq!(rows.len(), samplers.len() * 3, "2 spp + 1 equal-time row per sampler");
    for s in &samplers {
        for spp in [1u64, 2] {
            let n =
                rows.iter().filter(|r| r["sampler"] == s.name() && r["spp"] == spp && r["equal_time"] == false).count();
            assert_eq!(n, 1, "{} at {spp} spp", s.name());
        }
    }
    assert!(rows.iter().all(|r| r["rel_mse"].as_f64().unwrap() > 0.0));
    // Header row plus one row per render.
    assert!(result.table.lines().filter(|l| l.starts_with("| ")).count() > samplers.len() * 3);
    // More samples, less error: the 2-spp hierarchy render beats its 1-spp one on average.
    let err = |s: &str, spp: u64| {
        rows.iter().find(|r| r["sampler"] == s && r["spp"] == spp && r["equal_time"] == false).unwrap()["rel_mse"]
            .as_f64()
            .unwrap()
    };
    assert!(err("hierarchy", 2) < err("hierarchy", 1));

    // A second run reuses the reference.
    let mut log2 = Vec::new();
    let spec2 = CompareSpec { equal_time: None, ..spec };
    compare(&engine, &camera, &spec2, Progress { log: &mut |l| log2.push(l.to_string()), render: &mut |_, _, _| {} })
        .unwrap();
    assert!(log2.iter().any(|l| l.contains("cached")), "{log2:?}");
    let _ = std::fs::remove_dir_all(&out);
}

/// With a path space filter, every sampler is rendered both ways against one unfiltered reference:
/// a filtered row and file beside each plain one, with its flux, and less noise.
#[test]
fn compare_with_the_path_space_filter_adds_a_filtered_row_per_render() {
    let scene = scene::default_scene().unwrap();
    let camera = scene.camera(None).unwrap();
    let engine = Engine::cpu(SceneArrays::build(&scene).unwrap());
    let out = out_dir("psf");
    let base = PtSettings { width: 48, height: 48, max_depth: 4, psf: Some(Default::default()), ..base() };
    let spec = CompareSpec {
        scene_id: "cornell".into(),
        samplers: vec![SamplerKind::Hierarchy],
        spps: vec![4],
        equal_time: None,
        reference: ReferenceSpec::Render { spp: 64, sampler: SamplerKind::Hierarchy },
        out: out.clone(),
        profile: false,
        backend: Backend::Cpu,
        base,
    };
    let result = compare(&engine, &camera, &spec, Progress { log: &mut |_| {}, render: &mut |_, _, _| {} }).unwrap();
    assert!(out.join("hierarchy-4spp.exr").is_file() && out.join("hierarchy-psf-4spp.exr").is_file());
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    let rows = json["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2, "{rows:?}");
    let row = |filtered: bool| rows.iter().find(|r| r["path_space_filter"] == filtered).unwrap();
    let (plain, filtered) = (row(false), row(true));
    assert!(filtered["rel_mse"].as_f64().unwrap() < plain["rel_mse"].as_f64().unwrap(), "{rows:?}");
    assert!(filtered["flux_bias"].as_f64().unwrap().abs() < 0.05, "{rows:?}");
    assert!(json["path_space_filter"]["cell_pixels"].as_f64().is_some());
    assert!(result.table.contains("| hierarchy + psf | 4 |"), "{}", result.table);
    // The reference is the unfiltered one: the same cache key as without the filter.
    let unfiltered = CompareSpec { base: PtSettings { psf: None, ..spec.base }, ..spec.clone() };
    let mut log = Vec::new();
    compare(
        &engine,
        &camera,
        &unfiltered,
        Progress { log: &mut |l| log.push(l.to_string()), render: &mut |_, _, _| {} },
    )
    .unwrap();
    assert!(log.iter().any(|l| l.contains("cached")), "{log:?}");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn profiled_compare_writes_one_trace_event_per_pass_per_iteration() {
    // Two lights: on the box's one the guided sampler skips its guide passes.
    let scene = scene::load_gltf_slice(scene::builtin::generate("textured").unwrap().as_bytes(), None).unwrap();
    let camera = scene.camera(None).unwrap();
    let ctx = common::gpu();
    let engine = Engine::gpu(&ctx, &ShaderLibrary::embedded().unwrap(), SceneArrays::build(&scene).unwrap()).unwrap();
    let out = out_dir("trace");
    let spec = CompareSpec {
        scene_id: "textured".into(),
        samplers: vec![SamplerKind::Hierarchy, SamplerKind::CdfHierarchy],
        spps: vec![3],
        equal_time: None,
        reference: ReferenceSpec::Render { spp: 2, sampler: SamplerKind::Hierarchy },
        out: out.clone(),
        profile: true,
        backend: Backend::Gpu,
        base: base(),
    };
    compare(&engine, &camera, &spec, Progress { log: &mut |_| {}, render: &mut |_, _, _| {} }).unwrap();
    let max_depth = spec.base.max_depth as usize;
    for (sampler, guided) in [(SamplerKind::Hierarchy, false), (SamplerKind::CdfHierarchy, true)] {
        let text = std::fs::read_to_string(out.join(format!("{}-3spp-trace.json", sampler.name()))).unwrap();
        let trace: serde_json::Value = serde_json::from_str(&text).unwrap();
        let events: Vec<&serde_json::Value> =
            trace["traceEvents"].as_array().unwrap().iter().filter(|e| e["ph"] == "X").collect();
        // camera, (extend, shade) per vertex, shadow per vertex but the last, accumulate,
        // [guide prior, guide build]
        let per_iteration = 1 + 2 * (max_depth + 1) + max_depth + 1 + 2 * guided as usize;
        assert_eq!(events.len(), 3 * per_iteration, "{}", sampler.name());
        let count = |name: &str| events.iter().filter(|e| e["name"] == name).count();
        assert_eq!(count("camera"), 3);
        assert_eq!(count("extend"), 3 * (max_depth + 1));
        assert_eq!(count("guide build"), if guided { 3 } else { 0 });
        assert_eq!(count("guide prior"), if guided { 3 } else { 0 });
    }
    common::assert_validation_clean(&ctx);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn equal_time_pays_a_warm_up_once_and_the_rest_at_the_later_rate() {
    use shadowguide::compare::affordable_spp;
    // 16 spp in 2.5 s: a first iteration of 1 s, then 0.1 s each (marks after every iteration,
    // start-up of 0.05 s included in them but not in the render's time).
    let ended: Vec<(u32, f64)> = (1..=16).map(|n| (n, 0.05 + 1.0 + 0.1 * (n - 1) as f64)).collect();
    assert_eq!(affordable_spp(5.05, 2.5, 16, 1, &ended), 41, "1 s of warm-up, then 40 at 0.1 s");
    // Without a warm-up every sample costs the mean: 5.05 s at 2.5 s / 16.
    assert_eq!(affordable_spp(5.05, 2.5, 16, 0, &ended), 32);
    // Marks only every second sample (the GPU submits two at a time): the same estimate.
    let pairs: Vec<(u32, f64)> = ended.iter().copied().filter(|(n, _)| n % 2 == 0).collect();
    assert_eq!(affordable_spp(5.05, 2.5, 16, 1, &pairs), 41);
    // No later iteration to measure the rate by: the mean; never less than one sample.
    assert_eq!(affordable_spp(5.05, 2.5, 16, 16, &ended), 32);
    assert_eq!(affordable_spp(0.01, 2.5, 16, 1, &ended), 1);
    // A render the clock did not see: no rate to extrapolate, its own spp (not u32::MAX).
    assert_eq!(affordable_spp(5.0, 0.0, 16, 0, &[(16, 0.0)]), 16);
}

#[test]
fn a_rows_oracle_ratio_is_against_the_oracle_at_its_own_spp_or_its_equal_time_row() {
    use shadowguide::compare::{mape_over_oracle, over_oracle, Row};
    use shadowguide::eval::Metrics;
    // MAPE a tenth of relMSE plus one hundredth: its ratios are not relMSE's.
    let row = |sampler, spp, equal_time, rel_mse: f64| Row {
        sampler,
        spp,
        equal_time,
        filtered: false,
        metrics: Metrics { rel_mse, mape: 0.1 * rel_mse + 0.01, mse: 0.0, flux_bias: 0.0 },
        wall_s: 1.0,
        gpu_ms: None,
        paths_per_s: 0.0,
        shadow_rays_per_s: 0.0,
        guide: None,
        exr: "x.exr".into(),
    };
    let rows = vec![
        row(SamplerKind::Oracle, 16, false, 0.01),
        row(SamplerKind::Oracle, 64, false, 0.002),
        row(SamplerKind::Oracle, 1, true, 0.5),
        row(SamplerKind::CdfHierarchy, 16, false, 0.03),
        row(SamplerKind::CdfHierarchy, 64, false, 0.004),
        row(SamplerKind::CdfHierarchy, 40, true, 0.025),
        row(SamplerKind::Hierarchy, 32, false, 0.1),
    ];
    let ratio = |i: usize| over_oracle(&rows[i], &rows);
    assert!((ratio(3).unwrap() - 3.0).abs() < 1e-12);
    assert!((ratio(4).unwrap() - 2.0).abs() < 1e-12);
    assert!((ratio(5).unwrap() - 0.05).abs() < 1e-12, "equal time: against the oracle's equal-time row");
    assert_eq!(ratio(6), None, "no oracle render at 32 spp");
    assert!((ratio(0).unwrap() - 1.0).abs() < 1e-12);
    assert_eq!(over_oracle(&rows[3], &rows[3..]), None, "no oracle row at all");
    // By MAPE, against the same oracle rows: 0.013 / 0.011 at 16 spp, 0.0104 / 0.0102 at 64.
    let by_mape = |i: usize| mape_over_oracle(&rows[i], &rows);
    assert!((by_mape(3).unwrap() - 0.013 / 0.011).abs() < 1e-12);
    assert!((by_mape(4).unwrap() - 0.0104 / 0.0102).abs() < 1e-12);
    assert!((by_mape(5).unwrap() - 0.0125 / 0.06).abs() < 1e-12, "equal time: the oracle's equal-time row");
    assert_eq!(by_mape(6), None);
    assert_eq!(mape_over_oracle(&rows[3], &rows[3..]), None);
}
