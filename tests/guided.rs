//! The talk's method: the mixture pmf, learning that concentrates on visible lights, and
//! unbiasedness on the many-light scenes, on the CPU twin and against the GPU.

mod common;

use glam::Vec3;
use shadowguide::guide::{build_cell, CellCdf, GridVertex, GuideSettings, Mixture};
use shadowguide::layout::{GpuRay, LIGHT_TRIANGLE, MISS};
use shadowguide::lights::{LightSampler, SamplerKind, ShadingPoint};
use shadowguide::render::rays::primary_rays;
use shadowguide::render::{
    grid_for, render_cpu, render_cpu_with_grid, GpuScene, GuideStats, PathTracer, PixelFilter, PtImage, PtSettings,
    SceneArrays,
};
use shadowguide::rng::Rng;
use shadowguide::scene::{self, Camera, Scene};
use shadowguide::vk::{Context, ShaderLibrary};

fn settings(width: u32, height: u32, spp: u32, sampler: SamplerKind) -> PtSettings {
    PtSettings {
        width,
        height,
        spp,
        seed: 11,
        max_depth: 1,
        shadow_rays: 1,
        sampler,
        pixel_filter: PixelFilter::Center,
        pattern: Default::default(),
        solid_angle_lights: false,
        roulette: Default::default(),
        lambert_only: false,
        guide: Default::default(),
        psf: None,
    }
}

fn builtin(name: &str) -> (Scene, Camera) {
    let scene = scene::load_gltf_slice(scene::builtin::generate(name).unwrap().as_bytes(), None).unwrap();
    let camera = scene.camera(None).unwrap();
    (scene, camera)
}

/// A built-in scene uploaded to the test device, with the path tracer that renders it.
fn on_gpu(name: &str) -> (Context, GpuScene, PathTracer, Camera) {
    let (scene, camera) = builtin(name);
    let ctx = common::gpu();
    let gpu_scene = GpuScene::upload(&ctx, &scene).unwrap();
    let tracer = PathTracer::new(&ctx, &ShaderLibrary::embedded().unwrap()).unwrap();
    (ctx, gpu_scene, tracer, camera)
}

#[test]
fn the_mixture_pmf_sums_to_one_keeps_its_floor_and_matches_its_samples() {
    let scene = common::many_lights(1000, 40, 4.0, 1);
    let arrays = SceneArrays::build(&scene).unwrap();
    let n = arrays.light_count();
    let mut rng = Rng::seed(3, 3, 3);
    for fallback_kind in [SamplerKind::Uniform, SamplerKind::Hierarchy] {
        let fallback = arrays.light_set.sampler(fallback_kind);
        for trial in 0..200 {
            // A cell that learned 1..16 random lights with random weights.
            let k = 16;
            let used = 1 + (rng.next_f32() * 15.0) as usize;
            let lights: Vec<u32> =
                (0..k).map(|j| if j < used { (rng.next_f32() * n as f32) as u32 } else { MISS }).collect();
            let weights: Vec<f32> = (0..k).map(|_| rng.next_f32() * 10.0).collect();
            let (mut cl, mut cq) = (vec![MISS; k], vec![0.0; k]);
            // Repeated light ids are allowed by build but not by learning: dedupe first.
            let mut seen = std::collections::HashSet::new();
            let lights: Vec<u32> = lights.iter().map(|&l| if l != MISS && seen.insert(l) { l } else { MISS }).collect();
            assert!(build_cell(&lights, &weights, &mut cl, &mut cq));
            let b = 0.1 + 0.8 * rng.next_f32();
            let mixture = Mixture { cell: Some(CellCdf::new(&cl, &cq)), fallback, b };
            let p = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 12.0 - 1.0;
            let nrm = (Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5).normalize();
            let ctx = ShadingPoint { p, n: nrm };
            let fb_sum: f64 = (0..n).map(|l| fallback.pmf(&ctx, l) as f64).sum();
            if fb_sum < 0.5 {
                continue; // no light can contribute here: nothing to sample
            }
            let mut sum = 0.0f64;
            for l in 0..n {
                let pmf = mixture.pmf(&ctx, l);
                let floor = b * fallback.pmf(&ctx, l);
                assert!(pmf >= floor * (1.0 - 1e-6), "{fallback_kind:?} trial {trial}: light {l} below b·p_fb");
                if fallback_kind == SamplerKind::Uniform {
                    assert!(pmf > 0.0);
                }
                sum += pmf as f64;
            }
            assert!((sum - 1.0).abs() < 1e-4, "{fallback_kind:?} trial {trial}: pmf sums to {sum}");
            if trial == 0 {
                // Chi-square of 2^21 draws against the pmf, merging bins expected below 20.
                let draws = 1 << 21;
                let mut counts = vec![0u64; n as usize];
                for _ in 0..draws {
                    let (l, pmf) = mixture.sample(&ctx, rng.next_f32()).unwrap();
                    assert!((pmf - mixture.pmf(&ctx, l)).abs() <= 1e-6);
                    counts[l as usize] += 1;
                }
                let (mut chi2, mut df, mut rest_o, mut rest_e) = (0.0, 0usize, 0.0, 0.0);
                for (l, &count) in counts.iter().enumerate() {
                    let e = mixture.pmf(&ctx, l as u32) as f64 * draws as f64;
                    if e < 20.0 {
                        rest_o += count as f64;
                        rest_e += e;
                    } else {
                        chi2 += (count as f64 - e).powi(2) / e;
                        df += 1;
                    }
                }
                if rest_e > 0.0 {
                    chi2 += (rest_o - rest_e).powi(2) / rest_e;
                }
                let critical = df as f64 + 6.0 * (2.0 * df as f64).sqrt();
                assert!(chi2 < critical, "{fallback_kind:?}: chi² {chi2:.0} with {df} bins");
            }
        }
    }
}

/// The light a cell's CDF picks and its q, as the twin reads them off the entry found, and as the
/// GPU finds them by searching Q over all k entries, the free ones at Q = 1 (guided_sample): the
/// same entry, the same q bit for bit as `CellCdf::q`'s own search.
#[test]
fn a_pick_over_all_entries_stops_among_the_used_ones_with_the_lights_q() {
    let mut rng = Rng::seed(5, 6, 7);
    let k = 16;
    for trial in 0..500 {
        let used = 1 + (rng.next_f32() * k as f32) as usize;
        let mut lights: Vec<u32> = (0..used).map(|_| (rng.next_f32() * 300.0) as u32).collect();
        lights.sort();
        lights.dedup();
        lights.resize(k, MISS);
        // Some weights zero: such entries are left out of the CDF.
        let weights: Vec<f32> = (0..k).map(|_| (rng.next_f32() * 4.0).floor() * rng.next_f32()).collect();
        let (mut cl, mut cq) = (vec![MISS; k], vec![0.0; k]);
        if !build_cell(&lights, &weights, &mut cl, &mut cq) {
            continue;
        }
        let n = cl.iter().take_while(|&&l| l != MISS).count();
        assert!(cl[n..].iter().zip(&cq[n..]).all(|(&l, &q)| l == MISS && q == 1.0), "trial {trial}: free entries");
        let cell = CellCdf::new(&cl, &cq);
        for _ in 0..64 {
            let u = rng.next_f32();
            let (light, q) = cell.pick_with_q(u);
            assert_eq!(light, cell.pick(u));
            assert_eq!(q.to_bits(), cell.q(light).to_bits(), "trial {trial}: q of light {light}");
            let (mut lo, mut hi) = (0, k - 1);
            while lo < hi {
                let mid = (lo + hi) / 2;
                if u < cq[mid] {
                    hi = mid;
                } else {
                    lo = mid + 1;
                }
            }
            assert!(lo < n, "trial {trial}: the search over all {k} entries ended at free entry {lo} (u = {u})");
            assert_eq!(cl[lo], light, "trial {trial}: u = {u}");
        }
    }
}

/// Lights (triangle ones) whose centroid `p` cannot see.
fn occluded_lights(arrays: &SceneArrays, p: Vec3, n: Vec3) -> Vec<bool> {
    let origin = p + n * 1e-3;
    arrays
        .light_set
        .lights
        .iter()
        .map(|l| {
            if l.kind & 0xff != LIGHT_TRIANGLE {
                return false;
            }
            let a = Vec3::new(l.a[0], l.a[1], l.a[2]);
            let c = a + (Vec3::new(l.b[0], l.b[1], l.b[2]) + Vec3::new(l.c[0], l.c[1], l.c[2])) / 3.0;
            let d = c - origin;
            let ray = GpuRay {
                origin: origin.to_array(),
                tmin: 0.0,
                dir: d.normalize().to_array(),
                tmax: d.length() * 0.999,
            };
            arrays.bvh.trace(&ray, true).tri != MISS
        })
        .collect()
}

#[test]
fn learning_moves_pmf_mass_off_occluded_lights() {
    let (scene, camera) = builtin("maze");
    let arrays = SceneArrays::build(&scene).unwrap();
    // Small cells (few samples each per iteration) so that learning takes several iterations.
    let mut s = settings(80, 50, 1, SamplerKind::CdfHierarchy);
    s.guide.pixels_per_cell = Some(4.0);
    // What the CDFs learn, not how much each cell trusts them: every cell keeps b.
    s.guide.learn_b = false;
    let mut grid = grid_for(&arrays, &camera, &s);
    let hierarchy = arrays.light_set.sampler(SamplerKind::Hierarchy);
    // Shading points: the camera's primary hits on a coarse pixel grid.
    let rays = primary_rays(&camera, 20, 12);
    let points: Vec<(Vec3, Vec3, Vec<bool>)> = rays
        .iter()
        .filter_map(|r| {
            let h = arrays.bvh.trace(r, false);
            (h.tri != MISS).then(|| {
                let [a, b, c] = scene.triangle_positions(h.tri as usize);
                let mut n = (b - a).cross(c - a).normalize();
                if n.dot(Vec3::from_array(r.dir)) > 0.0 {
                    n = -n;
                }
                let p = Vec3::from_array(r.origin) + Vec3::from_array(r.dir) * h.t;
                (p, n, occluded_lights(&arrays, p, n))
            })
        })
        .collect();
    assert!(points.len() > 100);
    let occluded_mass = |grid: &shadowguide::guide::HashGrid, guided: bool| -> f64 {
        let mut total = 0.0;
        for (p, n, occluded) in &points {
            let ctx = ShadingPoint { p: *p, n: *n };
            let cell = grid.lookup(&GridVertex::new(*p, *n), [0.5, 0.5], 0).sample.filter(|_| guided);
            let m = grid.mixture(cell, hierarchy);
            total +=
                occluded.iter().enumerate().filter(|(_, &o)| o).map(|(l, _)| m.pmf(&ctx, l as u32) as f64).sum::<f64>();
        }
        total / points.len() as f64
    };
    let before = occluded_mass(&grid, false);
    render_cpu_with_grid(&arrays, &camera, &PtSettings { spp: 1, ..s }, Some(&mut grid), |_, _| {}).unwrap();
    let early = occluded_mass(&grid, true);
    render_cpu_with_grid(&arrays, &camera, &PtSettings { spp: 15, seed: 12, ..s }, Some(&mut grid), |_, _| {}).unwrap();
    let late = occluded_mass(&grid, true);
    eprintln!(
        "pmf mass on occluded lights: hierarchy {before:.3}, guided after 1 spp {early:.3}, after 16 spp {late:.3}"
    );
    assert!(before > 0.3, "the maze should hide most of the hierarchy's mass: {before}");
    assert!(late < early && early < before, "learning does not shrink the occluded mass: {before} {early} {late}");
    // b = 0.5 of the mass stays with the fallback; the learned half should be nearly all visible.
    assert!(late < 0.6 * before, "after 16 spp the occluded mass is still {late} (hierarchy: {before})");
}

/// Photons alone (one iteration of them into an empty grid, no camera path traced) teach the cells
/// the camera sees lights those cells see: the pmf mass the learned mixtures leave on lights
/// hidden from the camera's primary hits is well below the hierarchy's, and most such points
/// find a learned cell. (A photon learned into the wrong cell, or as the wrong light, puts mass
/// on hidden lights; one whose learning went nowhere leaves the cells unlearned.)
#[test]
fn photons_alone_teach_the_cells_the_lights_they_see() {
    let (scene, camera) = builtin("maze");
    let arrays = SceneArrays::build(&scene).unwrap();
    let mut s = settings(80, 50, 1, SamplerKind::CdfHierarchy);
    s.guide.learn_b = false;
    s.guide.photons = 1 << 18;
    let grid = {
        let mut grid = grid_for(&arrays, &camera, &s);
        shadowguide::render::learn_photons(&arrays, &s, &grid, 0);
        grid.build();
        grid
    };
    let hierarchy = arrays.light_set.sampler(SamplerKind::Hierarchy);
    let rays = primary_rays(&camera, 20, 12);
    let (mut learned, mut points, mut hidden_mass, mut hierarchy_mass) = (0, 0, 0.0f64, 0.0f64);
    for r in &rays {
        let h = arrays.bvh.trace(r, false);
        if h.tri == MISS {
            continue;
        }
        let [a, b, c] = scene.triangle_positions(h.tri as usize);
        let mut n = (b - a).cross(c - a).normalize();
        if n.dot(Vec3::from_array(r.dir)) > 0.0 {
            n = -n;
        }
        let p = Vec3::from_array(r.origin) + Vec3::from_array(r.dir) * h.t;
        let hidden = occluded_lights(&arrays, p, n);
        let ctx = ShadingPoint { p, n };
        let cell = grid.lookup(&GridVertex::new(p, n), [0.5, 0.5], 0).sample;
        points += 1;
        learned += cell.is_some() as usize;
        let m = grid.mixture(cell, hierarchy);
        let mass = |pmf: &dyn Fn(u32) -> f32| {
            hidden.iter().enumerate().filter(|(_, &o)| o).map(|(l, _)| pmf(l as u32) as f64).sum::<f64>()
        };
        hidden_mass += mass(&|l| m.pmf(&ctx, l));
        hierarchy_mass += mass(&|l| hierarchy.pmf(&ctx, l));
    }
    let (hidden_mass, hierarchy_mass) = (hidden_mass / points as f64, hierarchy_mass / points as f64);
    eprintln!("{learned} of {points} points in learned cells; pmf mass on hidden lights {hidden_mass:.3} (hierarchy {hierarchy_mass:.3})");
    assert!(points > 100 && learned * 4 > points * 3, "photons left most cells unlearned: {learned} of {points}");
    assert!(hierarchy_mass > 0.3, "the maze should hide most of the hierarchy's mass: {hierarchy_mass}");
    // b = 0.2 of the mass stays with the fallback; the cells' own share should be nearly all visible.
    assert!(
        hidden_mass < 0.5 * hierarchy_mass,
        "photons taught hidden lights: {hidden_mass} (hierarchy {hierarchy_mass})"
    );
}

/// cdf and cdf-hierarchy converge to hierarchy's image (mean within 1%, 8×8 blocks within their
/// error bars) on the CPU twin; spp are chosen per scene so the means are precise to ~0.3%.
fn unbiased_on(name: &str, width: u32, height: u32, spp: u32) {
    unbiased_on_with(name, width, height, spp, true, 1, 0)
}

/// As [`unbiased_on`], with the pixels split into halves (low-discrepancy numbers) or not
/// (independent numbers), the cells also learning from `photons` photons per iteration.
/// `seeds` independent renders (each learning from scratch) of `spp / seeds` samples, averaged:
/// guided estimates are heavy-tailed at low spp (a light a cell has not learned costs 1 / (b·p_fb)
/// when it is found), so one render's mean strays further than its own variance estimate says.
fn unbiased_on_with(name: &str, width: u32, height: u32, spp: u32, split: bool, seeds: u32, photons: u32) {
    let (scene, camera) = builtin(name);
    let arrays = SceneArrays::build(&scene).unwrap();
    let render = |sampler| {
        let renders: Vec<_> = (0..seeds)
            .map(|seed| {
                let mut s = PtSettings { seed: 11 + seed, ..settings(width, height, spp / seeds, sampler) };
                s.guide.split = split;
                s.guide.photons = photons;
                render_cpu(&arrays, &camera, &s, |_, _| {}).unwrap().0
            })
            .collect();
        average(&renders)
    };
    let reference = render(SamplerKind::Hierarchy);
    let m_ref = common::image_mean(&reference);
    for sampler in [SamplerKind::Cdf, SamplerKind::CdfHierarchy] {
        let img = render(sampler);
        common::assert_same_mean(&format!("{name}: {sampler:?} vs hierarchy"), common::image_mean(&img), m_ref);
        let (z2, worst) = common::block_z_scores(&img, &reference);
        eprintln!("{name} {sampler:?} vs hierarchy over 8×8 blocks: mean z² {z2:.3}, largest |z| {worst:.2}");
        // cdf's uniform fallback is heavy-tailed in the maze (a visible light a cell has not learned
        // is found with probability b/n): per-pixel variance estimates run low, so z² runs high.
        assert!(z2 < 2.5 && worst < 5.0, "{name}: {sampler:?} and hierarchy converge to different images");
    }
}

/// The mean of independent renders, with the variance of that mean.
fn average(renders: &[shadowguide::render::PtImage]) -> shadowguide::render::PtImage {
    let n = renders.len() as f32;
    let mut out = renders[0].clone();
    for (i, (m, v)) in out.mean.iter_mut().zip(out.variance_of_mean.iter_mut()).enumerate() {
        for c in 0..3 {
            m[c] = renders.iter().map(|r| r.mean[i][c]).sum::<f32>() / n;
            v[c] = renders.iter().map(|r| r.variance_of_mean[i][c]).sum::<f32>() / (n * n);
        }
    }
    out.spp = renders.iter().map(|r| r.spp).sum();
    out
}

#[test]
fn guided_samplers_are_unbiased_on_the_maze() {
    unbiased_on("maze", 48, 32, 512);
}

#[test]
fn guided_samplers_are_unbiased_on_the_street() {
    unbiased_on("street", 48, 32, 256);
}

#[test]
fn guided_samplers_without_the_split_are_unbiased_on_the_street() {
    // Independent numbers: noisier than the split's, so eight runs of 64 spp.
    unbiased_on_with("street", 48, 32, 512, false, 8, 0);
}

#[test]
fn guided_samplers_learning_from_photons_too_are_unbiased_on_the_maze() {
    unbiased_on_with("maze", 48, 32, 512, true, 1, 1 << 14);
}

/// Maze settings with small cells and every candidate b allowed: many cells, each choosing its own b.
fn many_cells(spp: u32) -> PtSettings {
    let mut s = settings(40, 24, spp, SamplerKind::CdfHierarchy);
    s.guide.pixels_per_cell = Some(12.0);
    s.guide.b = 0.05;
    s
}

/// Two guided renders (`what`: which two) that learn and converge alike: the same descriptors (cell
/// counts within 10%), about the same b on average (within a quarter: each cell's b is one of a
/// few candidates chosen by noisy moments, and the mean of ~150 moves by up to 2× between seeds,
/// so callers compare b at one seed), images within their error bars.
fn assert_guided_alike(what: &str, x: (&PtImage, &GuideStats), y: (&PtImage, &GuideStats)) {
    let ((xi, xs), (yi, ys)) = (x, y);
    eprintln!("{what}:\n{xs:?}\n{ys:?}");
    assert!(xs.cells > 0 && (xs.cells as f64 - ys.cells as f64).abs() < 0.1 * ys.cells as f64, "{what}");
    assert!((xs.mean_b - ys.mean_b).abs() < 0.25 * ys.mean_b, "{what}: mean b {} vs {}", xs.mean_b, ys.mean_b);
    assert_same_image(what, xi, yi);
}

/// Two renders (`what`: which two) that converge to the same image: the same mean within its error
/// bars, and 8×8 blocks whose differences are within theirs.
fn assert_same_image(what: &str, x: &PtImage, y: &PtImage) {
    common::assert_same_mean(what, common::image_mean(x), common::image_mean(y));
    let (z2, worst) = common::block_z_scores(x, y);
    eprintln!("{what} over 8×8 blocks: mean z² {z2:.3}, largest |z| {worst:.2}");
    assert!(z2 < 2.0 && worst < 5.0, "{what}: mean z² {z2:.3}, largest |z| {worst:.2}");
}

/// The twins guide alike: at one seed the same cells and about the same b (a cell's b is a
/// choice among a few candidates by noisy moments: the mean b of these ~150 cells ranges over
/// 0.08–0.19 across seeds 0–15, so b is compared at one seed), and the images at independent
/// seeds agree within their error bars.
#[test]
fn gpu_and_cpu_guided_renders_agree() {
    let (ctx, gpu_scene, tracer, camera) = on_gpu("maze");
    // With the jitter (off by default), so that both sides render with it too.
    let mut s = many_cells(128);
    s.guide.jitter = true;
    let (gpu, stats) = tracer.render(&gpu_scene, &camera, &s, false, |_, _| {}).unwrap();
    let (cpu, cpu_stats) = render_cpu(&gpu_scene, &camera, &s, |_, _| {}).unwrap();
    let (g, c) = (stats.guide.unwrap(), cpu_stats.guide.unwrap());
    assert!(g.give_ups == 0, "{g:?}");
    // Both learn b: cells choose b above the floor of 0.05 (where b is not learned, cells take
    // 1 − the share of visible weight they hold, 0.26 on average here, which the comparison of
    // the two sides' means at one seed would tell apart).
    assert!(g.mean_b > 0.06 && c.mean_b > 0.06, "GPU {g:?} vs CPU {c:?}");
    assert_guided_alike("maze cdf-hierarchy, GPU vs CPU at seed 11", (&gpu, &g), (&cpu, &c));
    // And the images at independent seeds (two renders at one seed share their numbers).
    let (cpu, _) = render_cpu(&gpu_scene, &camera, &PtSettings { seed: 5, ..s }, |_, _| {}).unwrap();
    let what = "maze cdf-hierarchy, GPU at seed 11 vs CPU at seed 5";
    assert_same_image(what, &gpu, &cpu);
    common::assert_validation_clean(&ctx);
}

/// The twins' photons (`--guide-photons`) are the same photons: on an image of a few pixels, where
/// nearly every cell is one that photons claimed, both claim the same cells (their counts within
/// 1%: a photon's hit may differ only at a near-tie, its direction by the last bits of a sine);
/// and on the maze of `gpu_and_cpu_guided_renders_agree`, with photons on top, the two guide alike
/// and converge to the same image.
#[test]
fn gpu_and_cpu_photons_agree() {
    let (ctx, gpu_scene, tracer, camera) = on_gpu("maze");
    let mut few_pixels = settings(8, 5, 2, SamplerKind::CdfHierarchy);
    few_pixels.guide.photons = 1 << 15;
    let (_, gpu) = tracer.render(&gpu_scene, &camera, &few_pixels, false, |_, _| {}).unwrap();
    let (_, cpu) = render_cpu(&gpu_scene, &camera, &few_pixels, |_, _| {}).unwrap();
    let (camera_only, _) =
        render_cpu(&gpu_scene, &camera, &PtSettings { guide: GuideSettings::default(), ..few_pixels }, |_, _| {})
            .map(|(_, s)| (s.guide.unwrap().cells, ()))
            .unwrap();
    let (g, c) = (gpu.guide.unwrap(), cpu.guide.unwrap());
    eprintln!("photons' cells: GPU {g:?}\nCPU {c:?}\nwithout photons {camera_only} cells");
    assert!(c.cells > 10 * camera_only, "photons claimed few cells: {} against {camera_only}", c.cells);
    assert!(
        (g.cells as f64 - c.cells as f64).abs() <= 0.01 * c.cells as f64,
        "GPU {} vs CPU {} cells",
        g.cells,
        c.cells
    );
    // The pass that reads the scene and the guide through their addresses traces the same photons.
    let addresses = PathTracer::new(&ctx, &ShaderLibrary::embedded().unwrap()).unwrap().through_addresses();
    let (_, via_address) = addresses.render(&gpu_scene, &camera, &few_pixels, false, |_, _| {}).unwrap();
    let a = via_address.guide.unwrap();
    assert!(
        (a.cells as f64 - c.cells as f64).abs() <= 0.01 * c.cells as f64,
        "address passes {} vs CPU {} cells",
        a.cells,
        c.cells
    );

    let mut s = many_cells(128);
    s.guide.photons = 1 << 12;
    let (gpu, stats) = tracer.render(&gpu_scene, &camera, &s, false, |_, _| {}).unwrap();
    let (cpu, cpu_stats) = render_cpu(&gpu_scene, &camera, &s, |_, _| {}).unwrap();
    let (g, c) = (stats.guide.unwrap(), cpu_stats.guide.unwrap());
    assert_guided_alike("maze cdf-hierarchy with photons, GPU vs CPU at seed 11", (&gpu, &g), (&cpu, &c));
    let (cpu, _) = render_cpu(&gpu_scene, &camera, &PtSettings { seed: 5, ..s }, |_, _| {}).unwrap();
    let what = "maze cdf-hierarchy with photons, GPU at seed 11 vs CPU at seed 5";
    assert_same_image(what, &gpu, &cpu);
    common::assert_validation_clean(&ctx);
}

/// The path tracer's passes read the guide through bindings (its snapshot as texels, its learning
/// arrays as storage); their address variants, which guide tables past a binding's limit take,
/// through device addresses. At the same seed both learn and sample alike (learning adds floats in
/// scheduling order, so not bit for bit). The same seed, because a cell's b is a choice among a
/// few candidates by noisy moments: on this small maze the mean b of ~115 cells ranges over
/// 0.06–0.18 across seeds.
#[test]
fn bound_and_address_passes_guide_alike() {
    let (ctx, gpu_scene, tracer, camera) = on_gpu("maze");
    let s = many_cells(64);
    let (bound, b) = tracer.render(&gpu_scene, &camera, &s, false, |_, _| {}).unwrap();
    let addresses = PathTracer::new(&ctx, &ShaderLibrary::embedded().unwrap()).unwrap().through_addresses();
    let (via_address, a) = addresses.render(&gpu_scene, &camera, &s, false, |_, _| {}).unwrap();
    let (b, a) = (b.guide.unwrap(), a.guide.unwrap());
    assert_guided_alike("maze cdf-hierarchy, bound vs address passes", (&bound, &b), (&via_address, &a));
    // And the images at independent seeds (two renders at one seed share their numbers).
    let (via_address, _) =
        addresses.render(&gpu_scene, &camera, &PtSettings { seed: 9, ..s }, false, |_, _| {}).unwrap();
    let what = "maze cdf-hierarchy, bound passes at seed 11 vs address passes at seed 9";
    assert_same_image(what, &bound, &via_address);
    common::assert_validation_clean(&ctx);
}

#[test]
fn the_oracle_is_unbiased_and_rejected_on_the_gpu() {
    let (scene, camera) = builtin("maze");
    let arrays = SceneArrays::build(&scene).unwrap();
    let s = settings(24, 16, 16, SamplerKind::Oracle);
    let oracle = render_cpu(&arrays, &camera, &s, |_, _| {}).unwrap().0;
    let reference =
        render_cpu(&arrays, &camera, &PtSettings { sampler: SamplerKind::Hierarchy, spp: 256, ..s }, |_, _| {})
            .unwrap()
            .0;
    let (mo, mr) = (common::image_mean(&oracle), common::image_mean(&reference));
    eprintln!("oracle {mo:?} vs hierarchy {mr:?}");
    assert!((mo.0 - mr.0).abs() < 4.0 * (mo.1 * mo.1 + mr.1 * mr.1).sqrt(), "oracle {mo:?} vs hierarchy {mr:?}");
    let (z2, worst) = common::block_z_scores(&oracle, &reference);
    assert!(z2 < 2.0 && worst < 5.0, "oracle and hierarchy disagree (mean z² {z2}, worst {worst})");
    // Per sample, the oracle is far less noisy than the hierarchy.
    let var = |img: &shadowguide::render::PtImage, spp: f32| -> f32 {
        img.variance_of_mean.iter().map(|v| v[0] + v[1] + v[2]).sum::<f32>() * spp
    };
    assert!(var(&oracle, 16.0) < 0.5 * var(&reference, 256.0), "the oracle should cut the per-sample variance");

    let ctx = common::gpu();
    let gpu_scene = GpuScene::upload(&ctx, &scene).unwrap();
    let tracer = PathTracer::new(&ctx, &ShaderLibrary::embedded().unwrap()).unwrap();
    let err = tracer.render(&gpu_scene, &camera, &s, false, |_, _| {}).expect_err("oracle on the GPU must be refused");
    assert!(format!("{err:#}").contains("--backend cpu"), "{err:#}");
}

#[test]
fn a_crowded_cell_trusts_its_partial_cdf_less() {
    use shadowguide::guide::{GridParams, HashGrid};
    let scene = common::many_lights(50, 0, 1.0, 2);
    let arrays = SceneArrays::build(&scene).unwrap();
    let fallback = arrays.light_set.sampler(SamplerKind::Uniform);
    let params = GridParams::new(Vec3::ZERO, 0.1, 0.8, 100, 16.0);
    let mut grid = HashGrid::new(&common::plain_grid_settings(64, 2, 0.25, 8), params);
    let (p, n) = (Vec3::new(1.0, 2.0, 3.0), Vec3::Y);
    let slot = grid.lookup(&GridVertex::new(p, n), [0.5, 0.5], 0).learn.unwrap();
    // Two lights fit; a third and a fourth, as heavy as both together, are dropped.
    grid.learn(slot, 1, 1.0);
    grid.learn(slot, 2, 1.0);
    grid.learn(slot, 3, 1.0);
    grid.learn(slot, 4, 1.0);
    grid.build();
    let sample = grid.lookup(&GridVertex::new(p, n), [0.5, 0.5], 0).sample;
    assert_eq!(sample, Some(slot));
    let m = grid.mixture(sample, fallback);
    assert!((m.b - 0.5).abs() < 1e-6, "the cell holds half of what it saw: b = {}", m.b);
    let ctx = ShadingPoint { p, n };
    let sum: f32 = (0..arrays.light_count()).map(|l| m.pmf(&ctx, l)).sum();
    assert!((sum - 1.0).abs() < 1e-5);
    assert_eq!(grid.full_drops(), 2);
    // An uncrowded cell keeps the configured b.
    let other = grid.lookup(&GridVertex::new(Vec3::new(-5.0, 0.0, 0.0), n), [0.5, 0.5], 0).learn.unwrap();
    grid.learn(other, 7, 1.0);
    grid.build();
    let m = grid.mixture(grid.lookup(&GridVertex::new(Vec3::new(-5.0, 0.0, 0.0), n), [0.5, 0.5], 0).sample, fallback);
    assert!((m.b - 0.25).abs() < 1e-6);
}

#[test]
fn a_cell_follows_each_lights_mean_contribution_occluded_samples_included() {
    use shadowguide::guide::{GridParams, HashGrid};
    let params = GridParams::new(Vec3::ZERO, 0.1, 0.8, 100, 16.0);
    let mut grid = HashGrid::new(&common::plain_grid_settings(64, 4, 0.25, 8), params);
    let (p, n) = (Vec3::new(1.0, 2.0, 3.0), Vec3::Y);
    let slot = grid.lookup(&GridVertex::new(p, n), [0.5, 0.5], 0).learn.unwrap();
    // Light 1: ten samples, all seen with contribution 1. Light 2: ten samples, half occluded, the
    // seen ones with contribution 1, drawn ten times as often as light 3 (one sample, seen at 1):
    // a sum would give 2 five times light 3's weight; the means give it half.
    for i in 0..10 {
        grid.learn(slot, 1, 1.0);
        grid.learn(slot, 2, if i % 2 == 0 { 1.0 } else { 0.0 });
    }
    grid.learn(slot, 3, 1.0);
    // Light 4 was only ever occluded: it never takes an entry.
    grid.learn(slot, 4, 0.0);
    grid.build();
    let cell = grid.cell(slot);
    let q = |l: u32| cell.q(l);
    let (q1, q2, q3) = (q(1), q(2), q(3));
    assert!((q1 - 0.4).abs() < 1e-6 && (q2 - 0.2).abs() < 1e-6 && (q3 - 0.4).abs() < 1e-6, "{q1} {q2} {q3}");
    assert_eq!((q(4), cell.len()), (0.0, 3));
}

#[test]
fn with_rms_q_a_cell_follows_each_lights_root_mean_squared_contribution() {
    use shadowguide::guide::{GridParams, GuideSettings, HashGrid, LearnBatch};
    let params = GridParams::new(Vec3::ZERO, 0.1, 0.8, 100, 16.0);
    let settings = GuideSettings { q_rms: true, ..common::plain_grid_settings(64, 4, 0.25, 8) };
    let mut grid = HashGrid::new(&settings, params);
    let (p, n) = (Vec3::new(1.0, 2.0, 3.0), Vec3::Y);
    let slot = grid.lookup(&GridVertex::new(p, n), [0.5, 0.5], 0).learn.unwrap();
    // Equal means, 1: light 1 always seen at 1, light 2 seen at 2 half the time, light 3 seen at 4
    // a quarter of the time; their root mean squares are 1, √2 and 2. Half of light 3's samples
    // go through a worker's batch, which must square them too.
    let mut batch = LearnBatch::default();
    for i in 0..8 {
        grid.learn(slot, 1, 1.0);
        grid.learn(slot, 2, if i % 2 == 0 { 2.0 } else { 0.0 });
        if i < 4 {
            grid.learn(slot, 3, if i == 0 { 4.0 } else { 0.0 });
        } else {
            batch.learn(&grid, slot, 3, if i == 4 { 4.0 } else { 0.0 });
        }
    }
    batch.flush(&grid);
    grid.build();
    let cell = grid.cell(slot);
    let total = 1.0 + 2f32.sqrt() + 2.0;
    for (light, rms) in [(1, 1.0), (2, 2f32.sqrt()), (3, 2.0)] {
        let q = cell.q(light);
        assert!((q - rms / total).abs() < 1e-6, "light {light}: q {q}, want {}", rms / total);
    }
}

#[test]
fn a_built_cell_lists_its_lights_in_ascending_order_for_q_by_binary_search() {
    use shadowguide::guide::{GridParams, HashGrid};
    let params = GridParams::new(Vec3::ZERO, 0.1, 0.8, 100, 16.0);
    let mut grid = HashGrid::new(&common::plain_grid_settings(64, 8, 0.25, 8), params);
    let slot = grid.lookup(&GridVertex::new(Vec3::ONE, Vec3::Y), [0.5, 0.5], 0).learn.unwrap();
    // Learned in this order, one only ever occluded (it takes no entry).
    for (light, weight) in [(90, 4.0), (30, 1.0), (70, 0.0), (10, 2.0), (50, 1.0)] {
        grid.learn(slot, light, weight);
    }
    grid.build();
    let cell = grid.cell(slot);
    assert_eq!(cell.lights().collect::<Vec<_>>(), vec![10, 30, 50, 90]);
    for (light, q) in [(10, 0.25), (30, 0.125), (50, 0.125), (90, 0.5), (70, 0.0), (0, 0.0), (60, 0.0), (99, 0.0)] {
        assert!((cell.q(light) - q).abs() < 1e-6, "light {light}: q {} instead of {q}", cell.q(light));
    }
    // Sampling still splits [0, 1) by q, now in light order.
    assert_eq!([0.1, 0.3, 0.4, 0.6].map(|u| cell.pick(u)), [10, 30, 50, 90]);
}

#[test]
fn eviction_keeps_a_full_cells_entries_packed_and_unique() {
    use shadowguide::guide::{GridParams, HashGrid};
    let params = GridParams::new(Vec3::ZERO, 0.1, 0.8, 100, 16.0);
    let mut grid = HashGrid::new(&common::plain_grid_settings(64, 4, 0.25, 8), params);
    let slot = grid.lookup(&GridVertex::new(Vec3::ONE, Vec3::Y), [0.5, 0.5], 0).learn.unwrap();
    // Lights 1..4 with means 4, 1, 3, 2: the build evicts light 2 (the second entry).
    for (light, mean) in [(1, 4.0), (2, 1.0), (3, 3.0), (4, 2.0)] {
        grid.learn(slot, light, mean);
    }
    grid.build();
    let lights = |g: &HashGrid| g.entries(slot).iter().map(|e| e.0).collect::<Vec<_>>();
    assert_eq!(lights(&grid), vec![1, 3, 4], "the entries after the evicted one move down");
    // Light 4 sits before the free entry now: learning finds it instead of adding it twice, and
    // an occluded sample of an absent light neither enters nor counts as dropped.
    grid.learn(slot, 4, 2.0);
    grid.learn(slot, 9, 0.0);
    assert_eq!(grid.entries(slot).iter().find(|e| e.0 == 4).map(|e| e.2), Some(2));
    assert_eq!((lights(&grid), grid.full_drops()), (vec![1, 3, 4], 0));
    grid.learn(slot, 2, 1.0);
    assert_eq!(lights(&grid), vec![1, 3, 4, 2], "a new light is appended");
    grid.build();
    assert_eq!(lights(&grid), vec![1, 3, 4], "sorted, then the weakest (light 2 again) evicted");
}

#[test]
fn split_halves_sample_what_the_other_half_learned() {
    use shadowguide::guide::{GridParams, HashGrid};
    let params = GridParams::new(Vec3::ZERO, 0.1, 0.8, 100, 16.0);
    let mut grid = HashGrid::new(&common::plain_grid_settings(64, 4, 0.25, 8), params);
    grid.split = true;
    let v = GridVertex::new(Vec3::new(1.0, 2.0, 3.0), Vec3::Y);
    let (a, b) = (grid.lookup(&v, [0.5, 0.5], 0), grid.lookup(&v, [0.5, 0.5], 1));
    assert_ne!(a.learn, b.learn, "the halves must learn into different cells");
    grid.learn(a.learn.unwrap(), 3, 1.0);
    grid.build();
    // Half 1 samples from what half 0 learned; half 0 has nothing learned by half 1 yet.
    assert_eq!(grid.lookup(&v, [0.5, 0.5], 1).sample, a.learn);
    assert_eq!(grid.lookup(&v, [0.5, 0.5], 0).sample, None);
    assert_eq!(shadowguide::guide::pixel_half(0, 10) ^ shadowguide::guide::pixel_half(1, 10), 1);
    assert_eq!(shadowguide::guide::pixel_half(0, 10) ^ shadowguide::guide::pixel_half(10, 10), 1, "a checkerboard");
}

#[test]
fn warm_up_samples_are_kept_or_discarded_as_asked() {
    let (ctx, gpu_scene, tracer, camera) = on_gpu("textured");
    for discard in [false, true] {
        let mut s = settings(16, 12, 5, SamplerKind::CdfHierarchy);
        s.guide.warmup = Some(2);
        s.guide.discard_warmup = discard;
        let expected = if discard { 3 } else { 5 };
        assert_eq!(s.kept_samples(), expected);
        let gpu = tracer.render(&gpu_scene, &camera, &s, false, |_, _| {}).unwrap().0;
        let cpu = render_cpu(&gpu_scene, &camera, &s, |_, _| {}).unwrap().0;
        assert_eq!((gpu.spp, cpu.spp), (expected, expected), "discard {discard}");
        assert!(gpu.mean.iter().any(|p| p[0] > 0.0) && cpu.mean.iter().any(|p| p[0] > 0.0));
    }
    // The warm-up traces its own number of shadow rays, but no more per vertex than there are
    // lights: the textured scene has two, so 2 warm-up iterations at 4 (capped to 2) and 3 at 1 per vertex
    // trace (4 + 3) / (2 + 3) = 1.4 times the rays of 5 iterations at 1.
    let mut s = settings(16, 12, 5, SamplerKind::CdfHierarchy);
    s.guide.warmup = Some(2);
    assert_eq!(gpu_scene.light_count(), 2);
    let four_rays = PtSettings { guide: GuideSettings { warmup_shadow_rays: 4, ..s.guide }, ..s };
    assert_eq!(four_rays.for_scene(2).guide.warmup_shadow_rays, 2);
    assert_eq!(four_rays.for_scene(1000).guide.warmup_shadow_rays, 4);
    assert_eq!(PtSettings { shadow_rays: 3, ..four_rays }.for_scene(1).guide.warmup_shadow_rays, 3);
    let rays = |s: &PtSettings| {
        let gpu = tracer.render(&gpu_scene, &camera, s, false, |_, _| {}).unwrap().0.shadow_rays;
        let cpu = render_cpu(&gpu_scene, &camera, s, |_, _| {}).unwrap().0.shadow_rays;
        (gpu, cpu)
    };
    let one = rays(&PtSettings { guide: GuideSettings { warmup_shadow_rays: 1, ..s.guide }, ..s });
    let four = rays(&PtSettings { guide: GuideSettings { warmup_shadow_rays: 4, ..s.guide }, ..s });
    eprintln!("shadow rays (GPU, CPU): {one:?} with 1 in the warm-up, {four:?} with 4");
    for ratio in [four.0 / one.0, four.1 / one.1] {
        assert!((ratio - 1.4).abs() < 0.1, "warm-up shadow rays: ratio {ratio}");
    }
    // The warm-up never traces fewer rays than the rest of the render.
    let n = s.guide.warmup_shadow_rays + 2;
    let many = PtSettings { shadow_rays: n, ..s };
    assert_eq!((many.shadow_rays_at(0), many.shadow_rays_at(4), many.max_shadow_rays()), (n, n, n));
    let w = s.guide.warmup_shadow_rays;
    assert_eq!((s.shadow_rays_at(1), s.shadow_rays_at(2), s.max_shadow_rays()), (w, 1, w));
    common::assert_validation_clean(&ctx);
}

#[test]
fn cells_hold_one_entry_more_than_the_scene_has_lights_and_render_the_same_bits() {
    let (scene, camera) = builtin("textured");
    let arrays = SceneArrays::build(&scene).unwrap();
    assert_eq!(arrays.light_count(), 2);
    // b fixed at --guide-b: with two lights that every point sees, the textured scene's cells learn
    // b = 1 (B_STRATIFIED_EDGE) and would never sample their entries.
    let base = settings(24, 24, 4, SamplerKind::CdfHierarchy);
    let s = PtSettings { max_depth: 3, guide: GuideSettings { learn_b: false, ..base.guide }, ..base };
    assert_eq!(s.guide.k, 128);
    let k_for = |lights: u32| s.for_scene(lights).guide.k;
    assert_eq!((k_for(2), k_for(100), k_for(127), k_for(1000)), (3, 101, 128, 128));
    assert_eq!(grid_for(&arrays, &camera, &s).k, 3);
    // One worker: two add their cells' weights in either order, and floats round by order.
    let one_thread = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let render_with_k = |k: u32| {
        let g = GuideSettings { k, ..s.guide };
        let params = g.grid_params(camera.position(), camera.yfov, (s.width, s.height), arrays.diagonal());
        let mut grid = shadowguide::guide::HashGrid::new(&g, params);
        one_thread.install(|| render_cpu_with_grid(&arrays, &camera, &s, Some(&mut grid), |_, _| {}).unwrap().0.mean)
    };
    let (all, capped) = (render_with_k(128), render_with_k(3));
    assert!(all.iter().any(|p| p[0] > 0.0));
    assert!(all == capped, "the entries past the light count changed the image");
    // With k = 2 a cell that has seen both lights is full, and every build evicts one of them.
    assert!(render_with_k(2) != all, "k = 2 should evict");
    // The GPU's cells of three entries (not a multiple of the four its scans read at once), at
    // the same seed: the mean b of a hundred-odd cells moves with the seed (on the Cornell box,
    // when its light was two triangles, 0.11–0.19 over seeds 3–9) more than between the twins.
    let (ctx, gpu_scene, tracer, camera) = on_gpu("textured");
    let base = many_cells(64);
    let s = PtSettings { max_depth: 3, seed: 5, guide: GuideSettings { learn_b: false, ..base.guide }, ..base };
    let (gpu, g) = tracer.render(&gpu_scene, &camera, &s, false, |_, _| {}).unwrap();
    let (cpu, c) = render_cpu(&gpu_scene, &camera, &s, |_, _| {}).unwrap();
    assert_guided_alike(
        "textured cdf-hierarchy, k 3, GPU vs CPU",
        (&gpu, &g.guide.unwrap()),
        (&cpu, &c.guide.unwrap()),
    );
    // And the images at independent seeds, as before the comparison of b moved to one seed (two
    // renders at one seed share their numbers, so their agreement proves less).
    let other_seed = PtSettings { seed: 3, ..s };
    let (gpu, _) = tracer.render(&gpu_scene, &camera, &other_seed, false, |_, _| {}).unwrap();
    let what = "textured cdf-hierarchy, k 3, GPU at seed 3 vs CPU at seed 5";
    assert_same_image(what, &gpu, &cpu);
    common::assert_validation_clean(&ctx);
}

/// A grid of `table_size` cells of `k` entries (b 0.1, unsplit) that learns each cell's b.
fn b_learning_grid(table_size: u32, k: u32) -> shadowguide::guide::HashGrid {
    let params = shadowguide::guide::GridParams::new(Vec3::ZERO, 0.1, 0.8, 100, 16.0);
    let mut grid = shadowguide::guide::HashGrid::new(&common::plain_grid_settings(table_size, k, 0.1, 8), params);
    grid.learn_b = true;
    grid
}

#[test]
fn a_cell_learns_a_large_b_where_its_cdf_misses_and_a_small_one_where_it_fits() {
    use shadowguide::guide::cdf::{best_b, B_CANDIDATES, B_MIN_SAMPLES, B_STATS};
    use shadowguide::guide::HashGrid;
    let new_grid = || b_learning_grid(64, 4);
    let cell = |grid: &HashGrid, x: f32| {
        let slot = grid.lookup(&GridVertex::new(Vec3::new(x, 2.0, 3.0), Vec3::Y), [0.5, 0.5], 0).learn.unwrap();
        // A learned CDF, so that the b the cell gets shows through the mixture.
        grid.learn(slot, 1, 1.0);
        slot
    };
    // Drawn with b = 0.3: a light the fallback rarely picks (fb 0.01) but q holds — or one that
    // q does not hold at all.
    let (fb, q) = (0.01, 0.5);
    let pmf = 0.3 * fb + 0.7 * q;
    let fit =
        |grid: &HashGrid, slot: u32, n: usize| (0..n).for_each(|_| grid.learn_b_stats(slot, 1.0, fb / pmf, q / pmf));
    let miss =
        |grid: &HashGrid, slot: u32, n: usize| (0..n).for_each(|_| grid.learn_b_stats(slot, 1.0, 1.0 / 0.3, 0.0));
    let b_of = |grid: &HashGrid, slot: u32| grid.mixture(Some(slot), grid_fallback()).b;

    let mut grid = new_grid();
    let (fits, misses) = (cell(&grid, 1.0), cell(&grid, -5.0));
    fit(&grid, fits, 4096);
    miss(&grid, misses, 4096);
    grid.build();
    assert_eq!(b_of(&grid, fits), 0.1, "the CDF fits: the smallest b allowed (--guide-b 0.1)");
    assert!(b_of(&grid, misses) >= 0.85, "the CDF misses every visible light: b = {}", b_of(&grid, misses));

    // A confident cell (its lights have seen confident_samples samples each on average) trusts
    // its statistics below --guide-b, down to --guide-b-confident; one sample fewer, it does not.
    assert!(grid.b_confident < grid.b, "the test needs a confident floor below --guide-b");
    for (extra, expected) in [(0, grid.b_confident), (1, grid.b)] {
        let mut grid = new_grid();
        let slot = cell(&grid, 1.0);
        (1 + extra..grid.confident_samples).for_each(|_| grid.learn(slot, 1, 1.0));
        fit(&grid, slot, 4096);
        grid.build();
        assert_eq!(b_of(&grid, slot), expected, "{} samples of its one light", grid.confident_samples - extra);
    }

    // A cell with one sample follows its half's prior, not that sample.
    let mut grid = new_grid();
    let (misses, new) = (cell(&grid, -5.0), cell(&grid, 9.0));
    miss(&grid, misses, 4096);
    fit(&grid, new, 1);
    grid.build();
    // (Alone, one sample is too few: it would keep --guide-b.)
    assert!(b_of(&grid, new) >= 0.85, "a new cell in an image whose CDFs miss: b = {}", b_of(&grid, new));

    // The floor and the sample count, on the statistics directly.
    let mut stats = [0f32; B_STATS];
    stats[..B_CANDIDATES.len()].copy_from_slice(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]);
    stats[B_CANDIDATES.len()] = B_MIN_SAMPLES;
    assert_eq!(best_b(&stats, 0.0), Some(B_CANDIDATES[0]));
    assert_eq!(best_b(&stats, 0.25), Some(0.3));
    // b = 1 keeps the pattern's strata: a mixture must estimate below B_STRATIFIED_EDGE of its
    // second moment to be chosen.
    let edge = shadowguide::guide::cdf::B_STRATIFIED_EDGE;
    stats[..B_CANDIDATES.len()].copy_from_slice(&[10.0; 8]);
    stats[B_CANDIDATES.len() - 1] = 10.0 / edge * 0.99;
    assert_eq!(best_b(&stats, 0.0), Some(1.0));
    stats[B_CANDIDATES.len() - 1] = 10.0 / edge * 1.01;
    assert_eq!(best_b(&stats, 0.0), Some(B_CANDIDATES[0]));
    stats[B_CANDIDATES.len()] = B_MIN_SAMPLES - 1.0;
    assert_eq!(best_b(&stats, 0.0), None);
}

/// A fallback for mixtures whose pmf the test does not evaluate.
fn grid_fallback() -> &'static dyn shadowguide::lights::LightSampler {
    use std::sync::OnceLock;
    static ARRAYS: OnceLock<SceneArrays> = OnceLock::new();
    ARRAYS
        .get_or_init(|| SceneArrays::build(&common::many_lights(4, 0, 1.0, 3)).unwrap())
        .light_set
        .sampler(SamplerKind::Uniform)
}

#[test]
fn direction_and_layer_parts_split_cells_alike_on_gpu_and_cpu() {
    let (ctx, gpu_scene, tracer, camera) = on_gpu("textured");
    let mut s = settings(40, 24, 4, SamplerKind::CdfHierarchy);
    s.max_depth = 3;
    s.guide.pixels_per_cell = Some(8.0);
    let cells = |s: &PtSettings| {
        let g = tracer.render(&gpu_scene, &camera, s, false, |_, _| {}).unwrap().1.guide.unwrap().cells;
        let c = render_cpu(&gpu_scene, &camera, s, |_, _| {}).unwrap().1.guide.unwrap().cells;
        (g, c)
    };
    let plain = cells(&s);
    s.guide.direction = true;
    s.guide.layer = true;
    let parted = cells(&s);
    eprintln!("cells (GPU, CPU): plain {plain:?}, with direction and layer {parted:?}");
    // The same descriptors and jitter on both sides: the counts differ only where a hit point's
    // last bits put it in another cell.
    for (g, c) in [plain, parted] {
        assert!((g as f64 - c as f64).abs() < 0.05 * c as f64, "GPU {g} vs CPU {c} cells");
    }
    // Bounce directions from everywhere: the direction part splits most cells several ways.
    assert!(parted.1 as f64 > 1.5 * plain.1 as f64, "{parted:?} vs {plain:?}");
    common::assert_validation_clean(&ctx);
}

/// On the glossy hall (a steel floor of roughness 0.08) the floor's camera vertices take cells a
/// quarter of the edge, split by direction: more cells, alike on both twins (`guide_vertex_layer`,
/// `vertex_layer`).
#[test]
fn narrow_glossy_lobes_take_finer_cells_alike_on_gpu_and_cpu() {
    let (ctx, gpu_scene, tracer, camera) = on_gpu("glossy");
    let cells = |fine_glossy: bool, max_depth: u32| {
        let s = settings(40, 24, 4, SamplerKind::CdfHierarchy);
        let s = PtSettings { max_depth, guide: GuideSettings { fine_glossy, ..s.guide }, ..s };
        let g = tracer.render(&gpu_scene, &camera, &s, false, |_, _| {}).unwrap().1.guide.unwrap().cells;
        let c = render_cpu(&gpu_scene, &camera, &s, |_, _| {}).unwrap().1.guide.unwrap().cells;
        (g, c)
    };
    // Past direct light too: the later vertices keep their cells on both twins.
    let (same, fine, fine_deep) = (cells(false, 1), cells(true, 1), cells(true, 3));
    eprintln!("cells (GPU, CPU): one size {same:?}, finer on narrow lobes {fine:?}, at depth 3 {fine_deep:?}");
    for (g, c) in [same, fine, fine_deep] {
        assert!((g as f64 - c as f64).abs() < 0.05 * c as f64, "GPU {g} vs CPU {c} cells");
    }
    assert!(fine.1 as f64 > 1.5 * same.1 as f64, "{fine:?} vs {same:?}");
    common::assert_validation_clean(&ctx);
}

/// Two grids of `k` entries per cell and the same 300 claimed cells: one to learn sample by
/// sample, one through a `LearnBatch`.
fn twin_learning_grids(k: u32) -> (shadowguide::guide::HashGrid, shadowguide::guide::HashGrid, Vec<u32>) {
    let (direct, batched) = (b_learning_grid(1024, k), b_learning_grid(1024, k));
    let slots = (0..300)
        .map(|i| {
            let v = GridVertex::new(Vec3::new(i as f32 * 0.37, 2.0, 3.0), Vec3::Y);
            let (a, b) = (direct.lookup(&v, [0.5, 0.5], 0), batched.lookup(&v, [0.5, 0.5], 0));
            assert_eq!(a, b, "the same lookups claim the same slots");
            a.learn.unwrap()
        })
        .collect();
    (direct, batched, slots)
}

/// `samples` random samples of lights below `lights` in random cells of `slots`, learned by
/// `direct` one at a time and by `batched` through a batch. Each (cell, light)'s first sample
/// is visible (a batch also counts occluded samples that come before the first visible one,
/// which sample-by-sample learning drops).
fn learn_alike(
    (direct, batched): (&shadowguide::guide::HashGrid, &shadowguide::guide::HashGrid),
    slots: &[u32],
    lights: u32,
    samples: u32,
    seed: u32,
) {
    let mut rng = Rng::seed(5, 6, seed);
    let mut seen = std::collections::HashSet::new();
    let mut batch = shadowguide::guide::LearnBatch::default();
    for _ in 0..samples {
        let slot = slots[(rng.next_f32() * slots.len() as f32) as usize];
        let light = (rng.next_f32() * lights as f32) as u32;
        let visible = seen.insert((slot, light)) || rng.next_f32() < 0.6;
        let weight = if visible { 0.1 + 4.0 * rng.next_f32() } else { 0.0 };
        let (phi, fb, q) = (weight, rng.next_f32() + 0.1, rng.next_f32());
        direct.learn(slot, light, weight);
        direct.learn_b_stats(slot, phi, fb, q);
        batch.learn(batched, slot, light, weight);
        batch.learn_b_stats(batched, slot, phi, fb, q);
    }
    batch.flush(batched);
    assert!(batch.is_empty());
}

/// Both grids hold the same lights with the same counts and (to rounding) weights in every cell.
fn assert_same_entries(direct: &shadowguide::guide::HashGrid, batched: &shadowguide::guide::HashGrid, slots: &[u32]) {
    for &slot in slots {
        let sorted = |g: &shadowguide::guide::HashGrid| {
            let mut e = g.entries(slot);
            e.sort_by_key(|&(light, _, _)| light);
            e
        };
        let (a, b) = (sorted(direct), sorted(batched));
        assert_eq!(a.len(), b.len(), "cell {slot}: the same lights");
        for ((la, wa, ca), (lb, wb, cb)) in a.into_iter().zip(b) {
            assert_eq!((la, ca), (lb, cb), "cell {slot}: light and sample count");
            assert!((wa - wb).abs() <= 1e-5 * wa.abs().max(1.0), "cell {slot}, light {la}: weight {wa} vs {wb}");
        }
    }
}

/// After a build, both grids' cells chose the same b.
fn assert_same_b(direct: &shadowguide::guide::HashGrid, batched: &shadowguide::guide::HashGrid, slots: &[u32]) {
    for &slot in slots {
        let b = |g: &shadowguide::guide::HashGrid| g.mixture(Some(slot), grid_fallback()).b;
        assert_eq!(b(direct), b(batched), "cell {slot}: the b its statistics choose");
    }
}

#[test]
fn learning_through_a_batch_equals_learning_sample_by_sample() {
    // 300 cells × up to 48 lights: more (cell, light) pairs than a batch holds, so it flushes
    // itself on the way; three rounds, with builds that pack and sort between (no cell fills: 48
    // lights in 64 entries).
    let (mut direct, mut batched, slots) = twin_learning_grids(64);
    for round in 0..3 {
        learn_alike((&direct, &batched), &slots, 48, 60_000, 7 + round);
        assert_same_entries(&direct, &batched, &slots);
        direct.build();
        batched.build();
        assert_same_b(&direct, &batched, &slots);
    }
    assert_eq!(direct.full_drops(), 0);
}

/// A batch learns a cell's lights together, each found by bisecting what the last build sorted or
/// by probing what the cell learned since, new ones claimed in the order they came, and what a
/// full cell cannot hold added once; cells that fill (16 entries, 40 lights) hold the same lights
/// as with sample-by-sample learning and choose the same b. Once a cell's entries are all claimed,
/// learning looks for none of the lights learned since; the batch adds a light's samples together
/// where the light first came, so there it counts at least as many samples of each light and
/// drops at most as many visible ones (elsewhere the same counts and weights).
#[test]
fn learning_a_cells_lights_together_is_learning_them_one_by_one_where_cells_fill() {
    let k = 16;
    let (mut direct, mut batched, slots) = twin_learning_grids(k);
    learn_alike((&direct, &batched), &slots, 40, 30_000, 11);
    let mut full_cells = 0;
    for &slot in &slots {
        let sorted = |g: &shadowguide::guide::HashGrid| {
            let mut e = g.entries(slot);
            e.sort_by_key(|&(light, _, _)| light);
            e
        };
        let (a, b) = (sorted(&direct), sorted(&batched));
        let lights = |e: &[(u32, f32, u32)]| e.iter().map(|x| x.0).collect::<Vec<_>>();
        assert_eq!(lights(&a), lights(&b), "cell {slot}: the same lights");
        if a.len() < k as usize {
            assert_same_entries(&direct, &batched, &[slot]);
            continue;
        }
        full_cells += 1;
        for ((light, _, ca), (_, _, cb)) in a.iter().zip(&b) {
            assert!(cb >= ca, "cell {slot}, light {light}: {cb} samples batched, {ca} one by one");
        }
    }
    assert!(full_cells > 100, "only {full_cells} cells filled");
    let drops = (direct.full_drops(), batched.full_drops());
    assert!(drops.1 > 0 && drops.1 <= drops.0, "visible samples full cells dropped: {drops:?}");
    direct.build();
    batched.build();
    assert_same_b(&direct, &batched, &slots);
}

/// Two workers' batches learning the same lights into the same cells at the same time (each
/// flushing every few samples, so that their claims of new entries race): each cell still holds
/// every light once, and every (visible) sample is counted in its light's entry.
#[test]
fn batches_learning_the_same_cells_at_once_keep_each_light_once() {
    // Twice the entries the lights need: every light finds a free one within its probes whatever
    // the order, and no cell fills (a full cell looks for none of the lights learned since).
    use shadowguide::layout::GUIDE_ENTRY_PROBES;
    let (grid, _, slots) = twin_learning_grids(2 * GUIDE_ENTRY_PROBES);
    let mut cells: Vec<u32> = slots.clone();
    cells.sort_unstable();
    cells.dedup();
    let start = std::sync::Barrier::new(2);
    std::thread::scope(|scope| {
        for _ in 0..2 {
            let (grid, cells, start) = (&grid, &cells, &start);
            scope.spawn(move || {
                let mut batch = shadowguide::guide::LearnBatch::default();
                start.wait();
                for &slot in cells {
                    for light in 0..GUIDE_ENTRY_PROBES {
                        batch.learn(grid, slot, light, 1.0);
                        if light % 4 == 3 {
                            batch.flush(grid);
                        }
                    }
                }
            });
        }
    });
    for &slot in &cells {
        let entries = grid.entries(slot);
        let lights: std::collections::HashSet<u32> = entries.iter().map(|e| e.0).collect();
        assert_eq!(lights.len(), entries.len(), "cell {slot}: a light held twice");
        assert_eq!(entries.iter().map(|e| e.2).sum::<u32>(), 2 * GUIDE_ENTRY_PROBES, "cell {slot}: samples counted");
    }
}

/// With one light (the Cornell box's quad) every pmf picks it with probability 1: a guided render
/// skips the guide and renders its fallback's image bit for bit, on both backends, and a grid
/// handed to the twin stays empty. With `--guide-no-split` (independent numbers) the guide runs.
#[test]
fn with_one_light_a_guided_render_is_its_fallbacks_without_the_guide() {
    let (ctx, gpu_scene, tracer, camera) = on_gpu("cornell");
    assert_eq!(gpu_scene.light_count(), 1);
    let base = PtSettings { max_depth: 3, ..settings(24, 24, 4, SamplerKind::Hierarchy) };
    for (guided, fallback) in
        [(SamplerKind::CdfHierarchy, SamplerKind::Hierarchy), (SamplerKind::Cdf, SamplerKind::Uniform)]
    {
        let s = PtSettings { sampler: guided, ..base };
        assert!(s.guide_has_nothing_to_learn(1) && !s.guide_has_nothing_to_learn(2));
        let plain = PtSettings { sampler: fallback, ..base };
        let (gpu, gpu_stats) = tracer.render(&gpu_scene, &camera, &s, false, |_, _| {}).unwrap();
        let (cpu, cpu_stats) = render_cpu(&gpu_scene, &camera, &s, |_, _| {}).unwrap();
        assert!(gpu_stats.guide.is_none() && cpu_stats.guide.is_none(), "{guided:?}: the guide ran");
        let gpu_plain = tracer.render(&gpu_scene, &camera, &plain, false, |_, _| {}).unwrap().0;
        let cpu_plain = render_cpu(&gpu_scene, &camera, &plain, |_, _| {}).unwrap().0;
        assert!(common::image_mean(&cpu).0 > 0.01, "black image");
        assert!(gpu.mean == gpu_plain.mean && cpu.mean == cpu_plain.mean, "{guided:?} is not {fallback:?} bit for bit");
        let mut grid = grid_for(&gpu_scene, &camera, &s);
        render_cpu_with_grid(&gpu_scene, &camera, &s, Some(&mut grid), |_, _| {}).unwrap();
        assert_eq!(grid.cells(), 0, "{guided:?}: the grid learned");
    }
    let unsplit =
        PtSettings { sampler: SamplerKind::CdfHierarchy, guide: GuideSettings { split: false, ..base.guide }, ..base };
    assert!(!unsplit.guide_has_nothing_to_learn(1));
    assert!(render_cpu(&gpu_scene, &camera, &unsplit, |_, _| {}).unwrap().1.guide.is_some());
    common::assert_validation_clean(&ctx);
}

/// Where every cell learns b = 1 (the textured scene: two lights every point sees) the mixture
/// samples exactly what the fallback does, so once a build finds no cell mixing, the fallback
/// renders the remaining samples alone: the twin's image is the same bit for bit (one worker:
/// learning's float additions round by order), both twins step aside after the same sample, and
/// the GPU's image agrees with its own that never steps aside. Where cells mix (the maze) the
/// guide stays.
#[test]
fn a_guide_whose_cells_all_choose_the_fallback_steps_aside_with_the_same_samples() {
    let (ctx, gpu_scene, tracer, camera) = on_gpu("textured");
    let s = PtSettings { max_depth: 3, ..settings(32, 20, 16, SamplerKind::CdfHierarchy) };
    let stays = PtSettings { guide: GuideSettings { step_aside: false, ..s.guide }, ..s };
    let one_thread = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let twin = |s: &PtSettings| one_thread.install(|| render_cpu(&gpu_scene, &camera, s, |_, _| {}).unwrap());
    let ((aside, aside_stats), (kept, kept_stats)) = (twin(&s), twin(&stays));
    let stepped = aside_stats.guide.unwrap().stepped_aside_at;
    // The warm-up's build has no b statistics yet; the next one can step aside.
    assert!(stepped.is_some_and(|at| (2..s.spp).contains(&at)), "stepped aside at {stepped:?}");
    assert_eq!(kept_stats.guide.unwrap().stepped_aside_at, None);
    assert!(aside.mean.iter().any(|p| p[0] > 0.0), "black image");
    assert!(aside.mean == kept.mean, "stepping aside changed the samples");
    // The GPU decides on the device (guide_build counts the mixing cells, guide_prior makes it final).
    let (gpu_aside, gpu_stats) = tracer.render(&gpu_scene, &camera, &s, false, |_, _| {}).unwrap();
    let (gpu_kept, gpu_kept_stats) = tracer.render(&gpu_scene, &camera, &stays, false, |_, _| {}).unwrap();
    assert_eq!(gpu_stats.guide.unwrap().stepped_aside_at, stepped, "GPU and twin step aside at different samples");
    assert_eq!(gpu_kept_stats.guide.unwrap().stepped_aside_at, None);
    // (Nearly the same samples: the images differ only where learning's float additions rounded
    // in another order before the guide stepped aside, far less than their noise.)
    let what = "textured, GPU stepping aside vs not";
    let (mean_aside, mean_kept) = (common::image_mean(&gpu_aside).0, common::image_mean(&gpu_kept).0);
    assert!((mean_aside - mean_kept).abs() < 1e-3 * mean_kept, "{what}: {mean_aside} vs {mean_kept}");
    let (z2, worst) = common::block_z_scores(&gpu_aside, &gpu_kept);
    assert!(z2 < 2.0 && worst < 5.0, "{what}: mean z² {z2:.3}, largest |z| {worst:.2}");
    // Aside, the shade passes look up no cells: with a table too small for the view, the lookups
    // that give up are those of the samples before it only.
    // (Cells of 64 pixels, as the default is on images 96 pixels and more on each side: at this image's
    // 13, the view's many cells fight over the 8 slots, and some of the few that get one mix.)
    let tiny = GuideSettings { table_size: 8, max_probe: 1, pixels_per_cell: Some(64.0), ..s.guide };
    let give_ups = |step_aside: bool, gpu: bool| {
        let s = PtSettings { guide: GuideSettings { step_aside, ..tiny }, ..s };
        let stats = if gpu {
            tracer.render(&gpu_scene, &camera, &s, false, |_, _| {}).unwrap().1
        } else {
            render_cpu(&gpu_scene, &camera, &s, |_, _| {}).unwrap().1
        };
        let g = stats.guide.unwrap();
        (g.give_ups as f64, g.stepped_aside_at)
    };
    for gpu in [false, true] {
        let ((aside, at), (kept, _)) = (give_ups(true, gpu), give_ups(false, gpu));
        let share = at.expect("a tiny table's cells step aside too") as f64 / s.spp as f64;
        eprintln!("GPU {gpu}: lookups gave up {aside} stepping aside after {at:?}, {kept} staying");
        assert!(kept > 0.0 && aside < 1.5 * share * kept, "GPU {gpu}: {aside} vs {kept} give-ups, aside at {at:?}");
    }
    // On the maze cells keep mixing: the guide never steps aside, on either twin.
    let (ctx_maze, maze, maze_tracer, maze_camera) = on_gpu("maze");
    let m = settings(32, 20, 8, SamplerKind::CdfHierarchy);
    let (_, cpu_maze) = render_cpu(&maze, &maze_camera, &m, |_, _| {}).unwrap();
    let (_, gpu_maze) = maze_tracer.render(&maze, &maze_camera, &m, false, |_, _| {}).unwrap();
    assert_eq!(cpu_maze.guide.unwrap().stepped_aside_at, None);
    assert_eq!(gpu_maze.guide.unwrap().stepped_aside_at, None);
    common::assert_validation_clean(&ctx);
    common::assert_validation_clean(&ctx_maze);
}
