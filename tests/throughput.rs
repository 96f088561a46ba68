//! The scenes `bench-throughput` sweeps must compare like with like: the lights sweep changes the
//! number of emitters and nothing else that a path's cost or the image depends on.

mod common;

use shadowguide::bench::throughput::{light_grid, point_light_grid, sweep_table, Throughput};
use shadowguide::render::{render_cpu, Backend, PixelFilter, PtSettings, SceneArrays};
use shadowguide::scene::Scene;

fn floor_brightness(scene: &Scene) -> (f64, f64) {
    let s = PtSettings {
        width: 24,
        height: 24,
        spp: 64,
        max_depth: 1,
        pixel_filter: PixelFilter::Box,
        pattern: Default::default(),
        solid_angle_lights: false,
        roulette: Default::default(),
        ..shadowguide::bench::suite::base_settings(24, 24)
    };
    let arrays = SceneArrays::build(scene).unwrap();
    let camera = scene.camera(None).unwrap();
    common::image_mean(&render_cpu(&arrays, &camera, &s, |_, _| {}).unwrap().0)
}

#[test]
fn the_light_grid_has_the_lights_asked_for_and_the_same_brightness_at_every_count() {
    for n in [10, 100, 1000] {
        let scene = light_grid(n);
        assert_eq!(scene.emissive_triangles().len(), n as usize);
        assert_eq!(SceneArrays::build(&scene).unwrap().light_count(), n);
    }
    // The total power is fixed and the emitters cover the same area: the floor's irradiance
    // barely moves from 10 lights to 1000 (a few percent from where the grid's cells fall).
    let (few, few_err) = floor_brightness(&light_grid(10));
    let (many, many_err) = floor_brightness(&light_grid(1000));
    eprintln!("image mean: 10 lights {few:.4} ± {few_err:.4}, 1000 lights {many:.4} ± {many_err:.4}");
    assert!(few > 0.05, "the floor is dark: {few}");
    assert!((few / many - 1.0).abs() < 0.1, "10 lights give {few:.4}, 1000 give {many:.4}");
}

/// The point-light sweep changes the number of lights and nothing else: the floor's two triangles
/// at every count, and the same brightness (points shine sideways more than the emitters, whose
/// power is the same, so the floor is not as bright as theirs).
#[test]
fn the_point_light_grid_keeps_its_geometry_and_brightness_at_every_count() {
    for n in [10, 100, 1000] {
        let scene = point_light_grid(n);
        assert_eq!(scene.punctual_lights.len(), n as usize);
        assert_eq!(scene.triangles.len(), 2);
        assert_eq!(SceneArrays::build(&scene).unwrap().light_count(), n);
    }
    let means: Vec<f64> = [10, 100, 1000, 10_000].map(|n| floor_brightness(&point_light_grid(n)).0).to_vec();
    eprintln!("image mean at 10, 100, 1000, 10,000 points: {means:.4?}");
    assert!(means[0] > 0.01, "the floor is dark: {means:?}");
    for m in &means[1..] {
        assert!((m / means[0] - 1.0).abs() < 0.15, "the floor's brightness moves with the light count: {means:?}");
    }
}

#[test]
fn a_sweep_reports_each_cost_per_path_relative_to_the_first_row() {
    let run = |seconds: f64, paths: f64| Throughput {
        backend: Backend::Cpu,
        seconds,
        paths,
        shadow_rays: paths,
        pass_ms: Vec::new(),
    };
    // 100 ns per path, then 150: the second row reads 1.50 × the first.
    let table = sweep_table("paths", &[(1000, vec![run(1e-4, 1000.0)]), (4000, vec![run(6e-4, 4000.0)])]);
    let rows: Vec<&str> = table.lines().skip(2).collect();
    assert_eq!(rows.len(), 2);
    assert!(rows[0].ends_with("| 100 | 1.00 |"), "{}", rows[0]);
    assert!(rows[1].ends_with("| 150 | 1.50 |"), "{}", rows[1]);
}

/// Each render's time over the first sampler's on its backend is a median of the rounds' ratios:
/// here the machine slows over the rounds and the CPU's second render stalls in the first, yet
/// round by round it takes 1.10× the first render's time, which the medians' ratio (3.0 / 2.0)
/// would read as 1.50.
#[test]
fn rounds_give_each_time_over_the_first_samplers_on_its_backend_round_by_round() {
    use shadowguide::bench::throughput::ratios_to_first;
    let seconds = [vec![1.0, 2.0, 3.0], vec![4.0, 4.4, 4.0], vec![3.0, 2.2, 3.3], vec![8.0, 8.8, 10.0]];
    let backends = [Backend::Cpu, Backend::Gpu, Backend::Cpu, Backend::Gpu];
    let ratios: Vec<String> = ratios_to_first(&seconds, &backends).iter().map(|r| format!("{r:.2}")).collect();
    assert_eq!(ratios, ["1.00", "1.00", "1.10", "2.00"]);
}

#[test]
fn the_scene_table_gives_each_rows_time_over_the_first_samplers() {
    use shadowguide::bench::throughput::{scene_table, SceneRow};
    use shadowguide::lights::SamplerKind;
    let row = |sampler, seconds, relative| SceneRow {
        scene: "a".to_string(),
        triangles: 2,
        lights: 1,
        sampler,
        run: Throughput { backend: Backend::Cpu, seconds, paths: 1e6, shadow_rays: 1e6, pass_ms: Vec::new() },
        relative,
    };
    let rows = [row(SamplerKind::Hierarchy, 1.0, 1.0), row(SamplerKind::CdfHierarchy, 1.6, 1.25)];
    let ratios: Vec<String> =
        scene_table(&rows).lines().skip(2).map(|l| l.split('|').map(str::trim).nth(9).unwrap().to_string()).collect();
    assert_eq!(ratios, ["1.00", "1.25"]);
}

#[test]
fn the_cycles_table_gives_each_rate_over_cycles_on_its_scene() {
    use shadowguide::bench::throughput::{cycles_table, SceneRow};
    use shadowguide::lights::SamplerKind;
    let row = |scene: &str, backend, seconds| SceneRow {
        scene: scene.to_string(),
        triangles: 2,
        lights: 1,
        sampler: SamplerKind::Hierarchy,
        run: Throughput { backend, seconds, paths: 1e6, shadow_rays: 1e6, pass_ms: Vec::new() },
        relative: 1.0,
    };
    let rows = [
        row("a", Backend::Cpu, 1.0),
        row("a", Backend::Gpu, 4.0),
        row("b", Backend::Cpu, 2.0),
        row("c", Backend::Cpu, 1.0),
    ];
    // Cycles at 0.5 M paths/s on a, 2 on b; c has no Cycles figure and no row.
    let table = cycles_table(&rows, &[("a".to_string(), 0.5e6), ("b".to_string(), 2e6)]);
    let ratios: Vec<String> =
        table.lines().skip(2).map(|l| l.split('|').map(str::trim).nth(6).unwrap().to_string()).collect();
    assert_eq!(ratios, ["2.00", "0.50", "0.25"]);
}

#[test]
fn a_python_that_cannot_run_cycles_is_a_clear_error() {
    let gltf = std::env::temp_dir().join("shadowguide-no-cycles.gltf");
    let err =
        shadowguide::bench::cycles::render_seconds(std::path::Path::new("/nonexistent/python3"), &gltf, 8, 8, 1, 1, 1)
            .expect_err("there is no such Python");
    assert!(format!("{err:#}").contains("--cycles: could not run /nonexistent/python3"), "{err:#}");
}
