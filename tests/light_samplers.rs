//! The light samplers: pmfs sum to one, GPU (light_probe.comp) and CPU twins agree, and sampling
//! frequencies match the pmf (chi-square with the power to catch a 2% error).

mod common;

use glam::Vec3;
use shadowguide::layout::{GpuLightQuery, LightProbePush, MISS};
use shadowguide::lights::{LightBounds, LightChoice, SamplerKind, ShadingPoint};
use shadowguide::render::GpuScene;
use shadowguide::rng::Rng;
use shadowguide::vk::{groups_for, Buffer, Context, Pipeline};

const KINDS: [SamplerKind; 3] = [SamplerKind::Uniform, SamplerKind::Power, SamplerKind::Hierarchy];

fn queries(count: usize, seed: u32) -> Vec<GpuLightQuery> {
    let mut rng = Rng::seed(seed, 8, 8);
    (0..count)
        .map(|_| {
            let mut r = || rng.next_f32();
            let p = Vec3::new(r(), r(), r()) * 12.0 - 1.0;
            let n = (Vec3::new(r(), r(), r()) - 0.5).normalize_or(Vec3::Y);
            GpuLightQuery { p: p.to_array(), u: r(), n: n.to_array(), _pad: 0 }
        })
        .collect()
}

fn point(q: &GpuLightQuery) -> ShadingPoint {
    ShadingPoint { p: Vec3::from_array(q.p), n: Vec3::from_array(q.n) }
}

struct Probe {
    ctx: Context,
    pipeline: Pipeline,
}

impl Probe {
    fn new(ctx: &Context) -> Self {
        let push = std::mem::size_of::<LightProbePush>() as u32;
        Self { ctx: ctx.clone(), pipeline: common::probe_pipeline(ctx, "light_probe", 3, push) }
    }

    /// (samples, pmfs): one sample per query, and pmf of every light per query when `all_pmfs`.
    fn run(
        &self,
        scene: &GpuScene,
        kind: SamplerKind,
        qs: &[GpuLightQuery],
        all_pmfs: bool,
    ) -> (Vec<[u32; 2]>, Vec<f32>) {
        let lights = scene.light_count as usize;
        let qbuf = Buffer::from_slice(&self.ctx, "queries", qs).unwrap();
        let sbuf = Buffer::zeroed(&self.ctx, "samples", (qs.len() * 8) as u64).unwrap();
        let pmf_len = if all_pmfs { qs.len() * lights } else { 1 };
        let pbuf = Buffer::zeroed(&self.ctx, "pmfs", (pmf_len * 4) as u64).unwrap();
        let set = self.pipeline.bind(&[&qbuf, &sbuf, &pbuf]).unwrap();
        let sampler = scene.sampler_refs(kind);
        let push0 = LightProbePush { sampler, query_count: qs.len() as u32, mode: 0, _pad: [0; 2] };
        let push1 = LightProbePush { mode: 1, ..push0 };
        self.ctx
            .submit(|rec| {
                rec.dispatch(&self.pipeline, &set, &push0, groups_for(qs.len() as u32, 64));
                if all_pmfs {
                    rec.dispatch(&self.pipeline, &set, &push1, groups_for(pmf_len as u32, 64));
                }
            })
            .unwrap();
        let pmfs = if all_pmfs { pbuf.read(&self.ctx, pmf_len).unwrap() } else { Vec::new() };
        (sbuf.read(&self.ctx, qs.len()).unwrap(), pmfs)
    }
}

#[test]
fn pmfs_sum_to_one_and_gpu_matches_cpu() {
    let scene = common::many_lights(1000, 40, 4.0, 1);
    let ctx = common::gpu();
    let gpu_scene = GpuScene::upload(&ctx, &scene).unwrap();
    assert!(gpu_scene.light_count >= 1000);
    assert_twins_agree(&ctx, &gpu_scene, &queries(1000, 2));
    common::assert_validation_clean(&ctx);
}

/// For every classic sampler at every query: the CPU pmf sums to one, the GPU's pmf of every
/// light equals the CPU's, and both sample the same light with the pmf it has.
fn assert_twins_agree(ctx: &Context, gpu_scene: &GpuScene, qs: &[GpuLightQuery]) {
    let n = gpu_scene.light_count as usize;
    let probe = Probe::new(ctx);
    for kind in KINDS {
        let cpu = gpu_scene.light_set.sampler(kind);
        let (samples, gpu_pmfs) = probe.run(gpu_scene, kind, qs, true);
        let (mut worst, mut unreachable) = (0f32, 0);
        for (qi, q) in qs.iter().enumerate() {
            let ctx = point(q);
            let cpu_pmfs: Vec<f32> = (0..n as u32).map(|l| cpu.pmf(&ctx, l)).collect();
            let sum: f64 = cpu_pmfs.iter().map(|&p| p as f64).sum();
            for (l, (&c, &g)) in cpu_pmfs.iter().zip(&gpu_pmfs[qi * n..(qi + 1) * n]).enumerate() {
                assert!((c - g).abs() <= 1e-5, "{kind:?} query {qi} light {l}: CPU {c} GPU {g}");
                worst = worst.max((c - g).abs());
            }
            // The hierarchy samples nothing where no light's own bounds allow it to contribute
            // (outside the lights' region, facing away), and both twins say so.
            if kind == SamplerKind::Hierarchy && sum == 0.0 {
                let reach = |l: &_| LightBounds::of(l).importance(ctx.p, ctx.n);
                assert!(
                    gpu_scene.light_set.lights.iter().all(|l| reach(l) == 0.0),
                    "query {qi}: no pmf, a light in reach"
                );
                assert_eq!((samples[qi][0], cpu.sample(&ctx, q.u)), (MISS, None), "query {qi}");
                unreachable += 1;
                continue;
            }
            assert!((sum - 1.0).abs() < 1e-4, "{kind:?} query {qi}: pmf sums to {sum}");
            // The sample's reported pmf is the pmf of the light it returns.
            let (light, pmf) = (samples[qi][0], f32::from_bits(samples[qi][1]));
            assert_ne!(light, MISS, "{kind:?}: no light at query {qi}");
            assert!((pmf - cpu_pmfs[light as usize]).abs() <= 1e-5 + 1e-4 * pmf, "{kind:?}: sample pmf {pmf}");
            let (cpu_light, _) = cpu.sample(&ctx, q.u).unwrap();
            assert_eq!(cpu_light, light, "{kind:?} query {qi}: CPU and GPU chose different lights for u = {}", q.u);
        }
        eprintln!("{kind:?}: largest |GPU − CPU| pmf difference {worst:e}");
        // Most queries lie among the lights: the pmfs were compared, not skipped.
        assert!(unreachable * 20 < qs.len(), "{unreachable} of {} queries out of every light's reach", qs.len());
    }
}

/// A light hierarchy as deep as its trails allow: 65 small triangles on the x axis at x = 1.9^i with
/// power 2^i, so that every cost-driven split peels off the farthest, strongest light, the two
/// nearest lie at binary depth 64 and so, two binary levels to one, at depth 32 of the 4-wide
/// tree (LIGHT_TREE_MAX_DEPTH). Queries near them must sample them, on the GPU as on the CPU, and
/// every pmf still sums to one: a walk that stops a level short returns nothing.
#[test]
fn the_deepest_hierarchy_the_trails_allow_is_walked_to_its_leaves() {
    use shadowguide::layout::LIGHT_TREE_MAX_DEPTH;
    let mut scene = shadowguide::scene::Scene::default();
    for i in 0..=2 * LIGHT_TREE_MAX_DEPTH {
        let x = 1.9f32.powi(i as i32);
        let emitter = common::add_emitter(&mut scene, Vec3::splat(2f32.powi(i as i32)), false);
        // Facing −x, toward the queries near the origin.
        let c = |y: f32, z: f32| Vec3::new(x, y, z);
        common::push_triangle(&mut scene, [c(0.0, 0.0), c(0.0, 0.1), c(0.1, 0.0)], emitter);
    }
    let ctx = common::gpu();
    let gpu_scene = GpuScene::upload(&ctx, &scene).unwrap();
    let depth = gpu_scene.light_set.hierarchy.depth();
    assert_eq!(depth, LIGHT_TREE_MAX_DEPTH as usize, "the scene no longer builds the deepest hierarchy");
    let mut rng = Rng::seed(9, 9, 9);
    let qs: Vec<GpuLightQuery> = (0..2000)
        .map(|_| {
            let p = Vec3::new(-0.5 - rng.next_f32(), rng.next_f32() * 0.2, rng.next_f32() * 0.2);
            GpuLightQuery { p: p.to_array(), u: rng.next_f32(), n: [1.0, 0.0, 0.0], _pad: 0 }
        })
        .collect();
    assert_twins_agree(&ctx, &gpu_scene, &qs);
    // The deepest leaves are the nearest triangles, at a pmf of about 1% (32 branchings): the
    // GPU's samples must reach them.
    let (samples, _) = Probe::new(&ctx).run(&gpu_scene, SamplerKind::Hierarchy, &qs, false);
    let hierarchy = &gpu_scene.light_set.hierarchy;
    let hits = samples.iter().filter(|s| s[0] != MISS && hierarchy.depth_of(s[0]) == Some(depth)).count();
    assert!(hits >= 5, "only {hits} of {} samples reached the deepest leaves", qs.len());
    common::assert_validation_clean(&ctx);
}

/// Pearson's chi-square of `counts` against `pmf` × total, merging bins expected below 20.
fn chi_square(counts: &[u64], pmf: &[f64]) -> (f64, usize) {
    let total: u64 = counts.iter().sum();
    let (mut chi2, mut df) = (0.0, 0usize);
    let (mut rest_obs, mut rest_exp) = (0.0, 0.0);
    for (&c, &p) in counts.iter().zip(pmf) {
        let e = p * total as f64;
        if e < 20.0 {
            rest_obs += c as f64;
            rest_exp += e;
            continue;
        }
        chi2 += (c as f64 - e).powi(2) / e;
        df += 1;
    }
    if rest_exp > 0.0 {
        chi2 += (rest_obs - rest_exp).powi(2) / rest_exp;
        df += 1;
    }
    (chi2, df.saturating_sub(1))
}

/// A critical value well above chance: mean + 6 standard deviations of χ²(df).
fn critical(df: usize) -> f64 {
    df as f64 + 6.0 * (2.0 * df as f64).sqrt()
}

#[test]
fn sampling_frequencies_match_the_pmf() {
    let scene = common::many_lights(1000, 40, 4.0, 3);
    let ctx = common::gpu();
    let gpu_scene = GpuScene::upload(&ctx, &scene).unwrap();
    let n = gpu_scene.light_count as usize;
    let probe = Probe::new(&ctx);
    const DRAWS: usize = 1 << 22;
    let at = queries(1, 4)[0];
    let mut rng = Rng::seed(5, 5, 5);
    let qs: Vec<GpuLightQuery> = (0..DRAWS).map(|_| GpuLightQuery { u: rng.next_f32(), ..at }).collect();
    for kind in KINDS {
        let cpu = gpu_scene.light_set.sampler(kind);
        let pmf: Vec<f64> = (0..n as u32).map(|l| cpu.pmf(&point(&at), l) as f64).collect();
        let (samples, _) = probe.run(&gpu_scene, kind, &qs, false);
        let mut gpu_counts = vec![0u64; n];
        for s in &samples {
            gpu_counts[s[0] as usize] += 1;
        }
        let mut cpu_counts = vec![0u64; n];
        for q in &qs {
            cpu_counts[cpu.sample(&point(q), q.u).unwrap().0 as usize] += 1;
        }
        for (who, counts) in [("GPU", &gpu_counts), ("CPU", &cpu_counts)] {
            let (chi2, df) = chi_square(counts, &pmf);
            assert!(chi2 < critical(df), "{kind:?} {who}: chi² {chi2:.0} with {df} degrees of freedom");
            eprintln!("{kind:?} {who}: chi² {chi2:.0}, df {df}, critical {:.0}", critical(df));
        }
        // The same draws must reject a pmf that is 2% off on half of the probability mass.
        let mut acc = 0.0;
        let skewed: Vec<f64> = pmf
            .iter()
            .map(|&p| {
                acc += p;
                p * if acc < 0.5 { 1.02 } else { 0.98 }
            })
            .collect();
        let s: f64 = skewed.iter().sum();
        let skewed: Vec<f64> = skewed.iter().map(|p| p / s).collect();
        let (chi2, df) = chi_square(&gpu_counts, &skewed);
        if kind != SamplerKind::Uniform {
            assert!(chi2 > critical(df), "{kind:?}: a 2% error would go unnoticed (chi² {chi2:.0}, df {df})");
        }
    }
    common::assert_validation_clean(&ctx);
}

/// The twin weighs a node's children in one SIMD evaluation; each lane must be the scalar
/// importance's bits, on clusters of every kind: two-sided, narrow and wide cones, zero power,
/// flat and point-like boxes, spots' ramps, shading points inside the bounds and far away, with
/// and without a normal.
#[test]
fn importance_of_four_clusters_at_once_is_the_scalar_bit_for_bit() {
    use shadowguide::lights::{importance4, Cluster, Cluster4, LightBounds, SpotRamp};
    let mut rng = Rng::seed(41, 7, 3);
    let mut r = move || rng.next_f32();
    let bounds = |r: &mut dyn FnMut() -> f32| {
        let min = Vec3::new(r(), r(), r()) * 10.0 - 5.0;
        let extent = Vec3::new(r(), r(), r()) * if r() < 0.2 { 0.0 } else { 3.0 };
        LightBounds {
            min,
            max: min + extent,
            phi: if r() < 0.1 { 0.0 } else { 10f32.powf(4.0 * r() - 2.0) },
            w: (Vec3::new(r(), r(), r()) - 0.5).normalize_or(Vec3::Y),
            cos_theta_o: 2.0 * r() - 1.0,
            cos_theta_e: if r() < 0.5 { 0.0 } else { r() },
            two_sided: r() < 0.3,
            spot: (r() < 0.3).then(|| SpotRamp { cos_outer: 2.0 * r() - 1.0, inv_width: 1.0 / (1e-4 + r()) }),
        }
    };
    let (mut compared, mut nonzero) = (0, 0);
    for i in 0..200_000 {
        let b: [LightBounds; 4] = std::array::from_fn(|_| bounds(&mut r));
        let p = if i % 7 == 0 { b[0].min + (b[0].max - b[0].min) * 0.5 } else { Vec3::new(r(), r(), r()) * 16.0 - 8.0 };
        let n = if i % 5 == 0 { Vec3::ZERO } else { (Vec3::new(r(), r(), r()) - 0.5).normalize_or(Vec3::Z) };
        let c = b.each_ref().map(Cluster::from);
        let lanes = importance4(&Cluster4::new(c.each_ref()), p, n);
        for lane in 0..4 {
            let scalar = b[lane].importance(p, n);
            assert_eq!(
                lanes[lane].to_bits(),
                scalar.to_bits(),
                "lane {lane} of {:?} at {p} n {n}: {lanes:?} vs {scalar}",
                b[lane]
            );
            nonzero += (scalar > 0.0) as u32;
            compared += 1;
        }
    }
    assert!(
        nonzero > compared / 4 && nonzero < compared,
        "{nonzero} of {compared} non-zero: too few cases of one kind"
    );
}

/// A vertex's light samples drawn at once (the warm-up's 16, or up to 64 shadow rays) are the ones
/// drawn one by one, bit for bit: the hierarchy walks the nodes they share once, but every
/// sample's number and pmf take the steps its own walk takes. With zero-power lights and points
/// no light reaches too.
#[test]
fn light_samples_drawn_at_once_are_those_drawn_one_by_one() {
    use shadowguide::render::SceneArrays;
    // 1,000 lights walk in lockstep, 100 share their walks' steps (the hierarchy's two ways).
    for lights in [1000, 100] {
        let scene = common::many_lights(lights, 40, 4.0, 7);
        let arrays = SceneArrays::build(&scene).unwrap();
        let mut rng = Rng::seed(9, 9, 9);
        let mut walked = 0;
        for kind in KINDS {
            let sampler = arrays.light_set.sampler(kind);
            for q in queries(200, 11) {
                for count in [1usize, 2, 16, 64] {
                    let us: Vec<f32> = (0..count).map(|_| rng.next_f32()).collect();
                    let mut at_once = vec![None; count];
                    sampler.sample_many(&point(&q), &us, &mut at_once);
                    let one_by_one: Vec<Option<(u32, f32)>> =
                        us.iter().map(|&u| sampler.sample(&point(&q), u)).collect();
                    let bits = |v: &[Option<(u32, f32)>]| -> Vec<Option<(u32, u32)>> {
                        v.iter().map(|c| c.map(|(l, p)| (l, p.to_bits()))).collect()
                    };
                    assert_eq!(bits(&at_once), bits(&one_by_one), "{kind:?}, {count} samples at {:?}", q.p);
                    let mut chosen = vec![None; count];
                    sampler.choose_many(&point(&q), &us, &mut chosen);
                    let chosen: Vec<Option<(u32, f32)>> = chosen.iter().map(|c| c.map(|c| (c.light, c.pmf))).collect();
                    assert_eq!(bits(&chosen), bits(&one_by_one), "{kind:?}: choose_many");
                    walked += at_once.iter().flatten().count();
                }
            }
        }
        assert!(walked > 10_000, "{lights} lights: too few samples found a light: {walked}");
    }
}

/// Choices at many shading points at once (the hierarchy walks them in lockstep, 16 at a time)
/// are those made one point at a time, bit for bit: over 1,000 lights, 997 points (not a multiple
/// of the lockstep's width), a fifth of them where the normal faces away from every light.
#[test]
fn light_choices_at_many_points_at_once_are_those_made_one_by_one() {
    use shadowguide::render::SceneArrays;
    let scene = common::many_lights(1000, 40, 4.0, 7);
    let arrays = SceneArrays::build(&scene).unwrap();
    let qs = queries(997, 12);
    let ctxs: Vec<ShadingPoint> = qs
        .iter()
        .enumerate()
        .map(|(i, q)| {
            let c = point(q);
            if i % 5 == 0 {
                ShadingPoint { p: Vec3::new(c.p.x, 50.0, c.p.z), n: Vec3::Y }
            } else {
                c
            }
        })
        .collect();
    let us: Vec<f32> = qs.iter().map(|q| q.u).collect();
    let bits = |c: &Option<LightChoice>| c.map(|c| (c.light, c.pmf.to_bits()));
    for kind in KINDS {
        let sampler = arrays.light_set.sampler(kind);
        let mut at_once = vec![None; ctxs.len()];
        sampler.choose_each(&ctxs, &us, &mut at_once);
        let mut found = 0;
        for ((ctx, &u), got) in ctxs.iter().zip(&us).zip(&at_once) {
            let one = sampler.choose(ctx, u);
            assert_eq!(bits(got), bits(&one), "{kind:?} at {ctx:?}, u = {u}");
            found += one.is_some() as usize;
        }
        assert!(found > 600, "{kind:?}: too few points found a light: {found}");
    }
}

/// The hierarchy is 4-wide: over a grid of 1,024 equal lights every inner node has two to four
/// children side by side, most have four, every light's trail leads to its own leaf, and no leaf
/// lies deeper than a level past log4 of the count (the binary tree it collapses is twice as deep).
#[test]
fn the_light_hierarchy_is_four_wide_and_half_as_deep() {
    use shadowguide::layout::{LIGHT_NODE_CHILDREN_SHIFT, LIGHT_NODE_LEAF};
    use shadowguide::lights::{LightSampler, ONE_MINUS_EPSILON};
    use shadowguide::render::SceneArrays;
    let scene = shadowguide::bench::throughput::light_grid(1024);
    let arrays = SceneArrays::build(&scene).unwrap();
    let h = &arrays.light_set.hierarchy;
    let (mut inner, mut children, mut leaves) = (0usize, 0usize, 0usize);
    for n in &h.nodes {
        if n.flags & LIGHT_NODE_LEAF != 0 {
            leaves += 1;
            continue;
        }
        let count = (n.flags >> LIGHT_NODE_CHILDREN_SHIFT & 7) as usize;
        assert!((2..=4).contains(&count), "an inner node of {count} children");
        assert!(n.child_or_light as usize + count <= h.nodes.len(), "children past the node array");
        inner += 1;
        children += count;
    }
    assert_eq!(leaves, 1024, "one leaf per light");
    assert_eq!(children, h.nodes.len() - 1, "every node but the root is one node's child");
    assert!(children as f64 / inner as f64 > 3.5, "{children} children over {inner} inner nodes");
    for light in 0..1024u32 {
        let depth = h.depth_of(light).expect("every light is in the tree");
        assert!(depth <= 6, "light {light} at depth {depth}");
    }
    // Each trail ends at its own light's leaf: the pmf the walk follows is that light's.
    let ctx = ShadingPoint { p: Vec3::new(0.3, 0.0, -0.2), n: Vec3::Y };
    let total: f32 = (0..1024).map(|l| h.pmf(&ctx, l)).sum();
    assert!((total - 1.0).abs() < 1e-4, "pmfs sum to {total}");
    for u in [0.0, 0.1234, 0.5, 0.987, ONE_MINUS_EPSILON] {
        let (light, pmf) = h.sample(&ctx, u).expect("the floor sees every light");
        assert_eq!(pmf.to_bits(), h.pmf(&ctx, light).to_bits(), "u {u}: light {light}");
    }
}

/// Above lights that shine only downward none of the root's children is important: the hierarchy
/// samples nothing there and every light's pmf is zero, on the GPU as on the CPU, one walk at a
/// time, in lockstep and sharing a vertex's walks (100 lights: the shared queue; 300: lockstep);
/// below them, at the same points mirrored, it samples lights and its pmfs sum to one. (The
/// walk's first step makes this test; a mutation that splits the root evenly there fails it.)
#[test]
fn above_lights_that_shine_down_the_hierarchy_samples_nothing() {
    use shadowguide::lights::LightSampler;
    let ctx = common::gpu();
    for count in [100u32, 300] {
        let mut scene = shadowguide::scene::Scene::default();
        for i in 0..count {
            let emitter = common::add_emitter(&mut scene, Vec3::ONE, false);
            let c = Vec3::new((i % 20) as f32 * 0.2, 2.0, (i / 20) as f32 * 0.2);
            // Clockwise seen from below: the front face looks down.
            common::push_triangle(&mut scene, [c, c + Vec3::new(0.1, 0.0, 0.0), c + Vec3::new(0.0, 0.0, 0.1)], emitter);
        }
        let gpu_scene = GpuScene::upload(&ctx, &scene).unwrap();
        let h = &gpu_scene.light_set.hierarchy;
        let mut rng = Rng::seed(count, 5, 8);
        let mut qs = Vec::new();
        for _ in 0..64 {
            // Above every cluster's bounding sphere (inside one, a bound cannot rule out any direction).
            let (x, y, z) = (rng.next_f32() * 4.0, 10.0 + rng.next_f32() * 10.0, rng.next_f32() * 4.0);
            qs.push(GpuLightQuery { p: [x, y, z], u: rng.next_f32(), n: [0.0, 1.0, 0.0], _pad: 0 });
        }
        let below: Vec<GpuLightQuery> =
            qs.iter().map(|q| GpuLightQuery { p: [q.p[0], 4.0 - q.p[1], q.p[2]], ..*q }).collect();
        let (samples, gpu_pmfs) = Probe::new(&ctx).run(&gpu_scene, SamplerKind::Hierarchy, &qs, true);
        let us: Vec<f32> = (0..16).map(|i| (i as f32 + 0.5) / 16.0).collect();
        for (qi, q) in qs.iter().enumerate() {
            let at = point(q);
            assert_eq!(h.sample(&at, q.u), None, "{count} lights: a sample above them at {:?}", q.p);
            assert!((0..count).all(|l| h.pmf(&at, l) == 0.0), "{count} lights: a pmf above them");
            let mut many = vec![None; us.len()];
            h.sample_many(&at, &us, &mut many);
            assert!(many.iter().all(Option::is_none), "{count} lights: the warm-up's samples above them");
            assert_eq!(samples[qi][0], MISS, "{count} lights: the GPU sampled a light above them");
            assert!(gpu_pmfs[qi * count as usize..(qi + 1) * count as usize].iter().all(|&p| p == 0.0));
        }
        let above: Vec<ShadingPoint> = qs.iter().map(point).collect();
        let mut each = vec![None; above.len().min(16)];
        h.choose_each(&above[..each.len()], &us[..each.len()], &mut each);
        assert!(each.iter().all(Option::is_none), "{count} lights: walks in lockstep above them");
        for q in &below {
            let at = point(q);
            let sum: f32 = (0..count).map(|l| h.pmf(&at, l)).sum();
            assert!((sum - 1.0).abs() < 1e-4 && h.sample(&at, q.u).is_some(), "{count} lights below: {sum}");
        }
    }
    common::assert_validation_clean(&ctx);
}

/// A tree of one light (or of one with power beside powerless ones) is a leaf for a root: every
/// sample that can reach the light picks it with pmf 1, and none where it cannot contribute.
#[test]
fn a_hierarchy_of_one_light_picks_it_with_pmf_one_where_it_can_contribute() {
    use shadowguide::lights::{HierarchySampler, LightBounds, LightSampler, ShadingPoint};
    let light = LightBounds {
        min: Vec3::new(-1.0, 2.0, -1.0),
        max: Vec3::new(1.0, 2.0, 1.0),
        phi: 4.0,
        w: Vec3::NEG_Y,
        cos_theta_o: 1.0,
        cos_theta_e: 0.0,
        two_sided: false,
        spot: None,
    };
    let dark = LightBounds { phi: 0.0, ..light };
    for bounds in [vec![light], vec![dark, light, dark]] {
        let h = HierarchySampler::new(&bounds);
        let index = bounds.iter().position(|b| b.phi > 0.0).unwrap() as u32;
        assert_eq!((h.depth_of(index), h.depth()), (Some(0), 0));
        let below = ShadingPoint { p: Vec3::ZERO, n: Vec3::Y };
        let above = ShadingPoint { p: Vec3::new(0.0, 10.0, 0.0), n: Vec3::Y };
        let us = [0.0, 0.3, 0.999];
        let mut many = [None; 3];
        h.sample_many(&below, &us, &mut many);
        for (&u, m) in us.iter().zip(many) {
            assert_eq!(h.sample(&below, u), Some((index, 1.0)));
            assert_eq!(m, Some((index, 1.0)));
        }
        assert_eq!(h.pmf(&below, index), 1.0);
        assert_eq!((0..bounds.len() as u32).map(|l| h.pmf(&below, l)).sum::<f32>(), 1.0);
        // Behind the light's emitting side: nothing to sample.
        assert_eq!((h.sample(&above, 0.5), h.pmf(&above, index)), (None, 0.0));
        h.sample_many(&above, &us, &mut many);
        assert!(many.iter().all(Option::is_none));
        let mut each = [None; 3];
        h.choose_each(&[below, above, below], &us, &mut each);
        assert_eq!(each.map(|c| c.map(|c| (c.light, c.pmf))), [Some((index, 1.0)), None, Some((index, 1.0))]);
    }
}

/// K light numbers a systematic step apart (`--shadow-rays K`, the warm-up) choose a light of pmf
/// p ⌊Kp⌋ or ⌈Kp⌉ times at a point, for every sampler that `stratifies_systematic_numbers` says
/// they stratify: those map [0, 1) onto the lights in consecutive spans of their pmf. The alias
/// table does not (its coin is a number's fraction within its bucket), and the test shows that
/// the property fails there, which is why `power` keeps its K numbers its own.
#[test]
fn systematic_light_numbers_choose_each_light_in_proportion_where_they_are_used() {
    use shadowguide::render::SceneArrays;
    use shadowguide::rng::systematic_light_number;
    let scene = common::many_lights(1000, 40, 4.0, 3);
    let arrays = SceneArrays::build(&scene).unwrap();
    let mut rng = Rng::seed(12, 3, 4);
    for kind in KINDS {
        let sampler = arrays.light_set.sampler(kind);
        let mut out_of_proportion = 0;
        let mut checked = 0;
        for q in queries(20, 13) {
            let at = point(&q);
            let pmf: Vec<f32> = (0..arrays.light_count()).map(|l| sampler.pmf(&at, l)).collect();
            for k_count in [4u32, 16] {
                for _ in 0..50 {
                    let first = rng.next_f32();
                    let mut counts = vec![0u32; pmf.len()];
                    for k in 0..k_count {
                        if let Some((light, _)) = sampler.sample(&at, systematic_light_number(first, k, k_count)) {
                            counts[light as usize] += 1;
                        }
                    }
                    // Every light drawn, and every light whose share of the K is at least one.
                    for (&count, &p) in counts.iter().zip(&pmf) {
                        let expected = k_count as f32 * p;
                        if count > 0 || expected >= 1.0 {
                            checked += 1;
                            if (count as f32) < (expected - 1e-3).floor() || (count as f32) > (expected + 1e-3).ceil() {
                                out_of_proportion += 1;
                            }
                        }
                    }
                }
            }
        }
        eprintln!("{kind:?}: {out_of_proportion} of {checked} lights out of proportion");
        assert!(checked > 10_000, "{kind:?}: {checked} lights checked");
        if kind.stratifies_systematic_numbers() {
            assert_eq!(out_of_proportion, 0, "{kind:?}: lights chosen out of proportion");
        } else {
            assert!(out_of_proportion > 100, "{kind:?}: only {out_of_proportion} lights out of proportion");
        }
    }
}

/// A spot without a soft edge (inner cone = outer cone, as exporters write a spot of no blend)
/// lights its cone, so the hierarchy must choose it there, on both twins: its bounds had made its
/// importance zero everywhere, and the light was never sampled (a dark cone, a biased image). And
/// inside its cone a narrow spot weighs as a point light of its intensity would, not by its
/// little flux (which had made it 1/134 as likely).
#[test]
fn spots_are_chosen_inside_their_cones_as_point_lights_of_their_intensity() {
    use shadowguide::lights::LightSampler;
    use shadowguide::scene::{PunctualKind, PunctualLight};
    let ctx = common::gpu();
    let light = |x: f32, kind| PunctualLight {
        name: format!("light at {x}"),
        position: Vec3::new(x, 3.0, 0.0),
        direction: Vec3::NEG_Y,
        intensity: Vec3::splat(5.0),
        kind,
    };
    // On a floor facing up, below the first light, inside the spot's cone.
    let q = GpuLightQuery { p: [-1.0, 0.0, 0.0], u: 0.5, n: [0.0, 1.0, 0.0], _pad: 0 };
    let pmf_of_the_first = |first| {
        let mut scene = common::floor(5.0, 0.5);
        scene.punctual_lights = vec![light(-1.0, first), light(1.0, PunctualKind::Point)];
        let gpu_scene = GpuScene::upload(&ctx, &scene).unwrap();
        let h = &gpu_scene.light_set.hierarchy;
        let (_, gpu_pmfs) = Probe::new(&ctx).run(&gpu_scene, SamplerKind::Hierarchy, &[q], true);
        let at = point(&q);
        let cpu_pmfs = [h.pmf(&at, 0), h.pmf(&at, 1)];
        assert_eq!(gpu_pmfs, cpu_pmfs, "{first:?}");
        assert!((cpu_pmfs[0] + cpu_pmfs[1] - 1.0).abs() < 1e-6, "{first:?}: {cpu_pmfs:?}");
        cpu_pmfs[0]
    };
    let as_a_point = pmf_of_the_first(PunctualKind::Point);
    assert!(as_a_point > 0.5, "{as_a_point}");
    for spot in [
        PunctualKind::Spot { inner_cone: 0.3, outer_cone: 0.3 },
        PunctualKind::Spot { inner_cone: 0.0, outer_cone: 0.1 },
    ] {
        let pmf = pmf_of_the_first(spot);
        assert!((pmf - as_a_point).abs() < 1e-6, "{spot:?}: pmf {pmf} under it, {as_a_point} as a point light");
    }
    common::assert_validation_clean(&ctx);
}
