//! The hash grid of src/guide against its GLSL twin (guide_probe.comp): descriptors, slots and
//! keys bit for bit, the lock-free insert under concurrency, and learning (counts and weights).

mod common;

use std::collections::{HashMap, HashSet};

use glam::Vec3;
use shadowguide::guide::{self, Descriptor, GridParams, GridVertex};
use shadowguide::rng::Rng;
use shadowguide::vk::{groups_for, Buffer, Context, Pipeline, ShaderLibrary};

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct Query {
    p: [f32; 3],
    u0: f32,
    n: [f32; 3],
    u1: f32,
    wo: [f32; 3],
    /// BSDF layer | pixel half << 8.
    layer_half: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct ProbePush {
    camera: [f32; 3],
    scale: f32,
    lod_factor2: f32,
    flags: u32,
    count: u32,
    mode: u32,
    keys: [u32; 2],
    table_size: u32,
    max_probe: u32,
}

struct Probe {
    ctx: Context,
    pipeline: Pipeline,
}

impl Probe {
    fn new(ctx: &Context) -> Self {
        Self::variant(ctx, "guide_probe")
    }

    /// `guide_probe` or one of its `// variant`s (`guide_probe.atomic_float`, …).
    fn variant(ctx: &Context, name: &str) -> Self {
        let shaders = ShaderLibrary::embedded().unwrap();
        let push = std::mem::size_of::<ProbePush>() as u32;
        let pipeline = Pipeline::new(ctx, name, shaders.get(name).unwrap(), 4, push).unwrap();
        Self { ctx: ctx.clone(), pipeline }
    }

    /// Runs the probe over `queries`; returns (outs, hashes, give-ups).
    fn run(&self, queries: &[Query], push: ProbePush) -> (Vec<[u32; 4]>, Vec<[u32; 2]>, u32) {
        let n = queries.len();
        let q = Buffer::from_slice(&self.ctx, "queries", queries).unwrap();
        let outs = Buffer::zeroed(&self.ctx, "outs", n as u64 * 16).unwrap();
        let hashes = Buffer::zeroed(&self.ctx, "hashes", n as u64 * 8).unwrap();
        let counters = Buffer::zeroed(&self.ctx, "counters", 16).unwrap();
        let set = self.pipeline.bind(&[&q, &outs, &hashes, &counters]).unwrap();
        let push = ProbePush { count: n as u32, ..push };
        self.ctx.submit(|rec| rec.dispatch(&self.pipeline, &set, &push, groups_for(n as u32, 64))).unwrap();
        (
            outs.read(&self.ctx, n).unwrap(),
            hashes.read(&self.ctx, n).unwrap(),
            counters.read::<u32>(&self.ctx, 1).unwrap()[0],
        )
    }
}

fn random_queries(count: usize, seed: u32) -> Vec<Query> {
    (0..count)
        .map(|i| {
            let mut rng = Rng::seed(i as u32, seed, 77);
            let mut r = || rng.next_f32();
            // Positions over several orders of magnitude of distance from the camera.
            let scale = 10f32.powf(5.0 * r() - 1.0);
            let p = (Vec3::new(r(), r(), r()) - 0.5) * scale;
            let n = (Vec3::new(r(), r(), r()) - 0.5).normalize_or(Vec3::Y);
            let wo = (Vec3::new(r(), r(), r()) - 0.5).normalize_or(Vec3::Z);
            let layer_half = (r() < 0.5) as u32 | ((r() < 0.5) as u32) << 8;
            Query { p: p.to_array(), u0: r(), n: n.to_array(), u1: r(), wo: wo.to_array(), layer_half }
        })
        .collect()
}

#[test]
fn descriptors_slots_and_keys_match_bit_for_bit() {
    let ctx = common::gpu();
    let probe = Probe::new(&ctx);
    let queries = random_queries(1 << 20, 1);
    let base = GridParams::new(Vec3::new(0.3, 0.2, 5.0), 0.01, 0.8, 720, 8.0);
    let mut levels = HashSet::new();
    let parts = [
        (false, false, false, false),
        (true, false, false, false),
        (false, true, false, false),
        (true, true, false, false),
        (true, false, true, false),
        (false, false, false, true),
        (true, true, true, true),
    ];
    for (jitter, use_normal, use_direction, use_layer) in parts {
        let params = GridParams { jitter, use_normal, use_direction, use_layer, ..base };
        let push = ProbePush {
            camera: params.camera.to_array(),
            scale: params.scale,
            lod_factor2: params.lod_factor2,
            flags: jitter as u32 | (use_normal as u32) << 1 | (use_direction as u32) << 2 | (use_layer as u32) << 3,
            ..Default::default()
        };
        let (outs, hashes, _) = probe.run(&queries, push);
        let mut mismatches = 0;
        for (i, q) in queries.iter().enumerate() {
            let v = GridVertex {
                p: Vec3::from_array(q.p),
                n: Vec3::from_array(q.n),
                wo: Vec3::from_array(q.wo),
                layer: q.layer_half & 0xff,
            };
            let d = Descriptor { half: q.layer_half >> 8, ..guide::descriptor(&params, &v, [q.u0, q.u1]) };
            levels.insert(d.level);
            let packed = d.level as u32 | d.normal << 8 | d.direction << 16 | d.layer << 24 | d.half << 28;
            let cpu = [d.cell[0] as u32, d.cell[1] as u32, d.cell[2] as u32, packed];
            let cpu_hashes = [guide::hash(&d), guide::hash2(&d)];
            if outs[i] != cpu || hashes[i] != cpu_hashes {
                if mismatches < 5 {
                    eprintln!("query {i} {q:?}: GPU {:?} {:?} CPU {cpu:?} {cpu_hashes:?}", outs[i], hashes[i]);
                }
                mismatches += 1;
            }
            assert_ne!(hashes[i][1], 0, "a key of 0 would read as an empty slot");
        }
        assert_eq!(
            mismatches,
            0,
            "jitter {jitter}, normals {use_normal}, directions {use_direction}, layers {use_layer}: {mismatches} of {} differ",
            queries.len()
        );
    }
    assert!(levels.len() >= 8, "the test covers too few levels of detail: {levels:?}");
    common::assert_validation_clean(&ctx);
}

#[test]
fn learned_b_constants_agree() {
    use shadowguide::guide::cdf::{B_CANDIDATES, B_MIN_SAMPLES, B_STATS};
    let ctx = common::gpu();
    let probe = Probe::new(&ctx);
    let queries = vec![Query::default(); B_CANDIDATES.len()];
    let (outs, _, _) = probe.run(&queries, ProbePush { mode: 2, ..Default::default() });
    for (o, &b) in outs.iter().zip(&B_CANDIDATES) {
        assert_eq!([f32::from_bits(o[0]), o[1] as f32, f32::from_bits(o[2])], [b, B_STATS as f32, B_MIN_SAMPLES]);
    }
}

#[test]
fn descriptor_parts_separate_cells_only_when_asked_for() {
    let base = GridParams::new(Vec3::ZERO, 0.01, 0.8, 720, 8.0);
    let a = GridVertex { p: Vec3::new(0.3, -0.2, 4.0), n: Vec3::Z, wo: Vec3::new(0.8, 0.0, 0.6), layer: 0 };
    let b = GridVertex { wo: Vec3::new(-0.8, 0.0, 0.6), layer: 1, ..a };
    let key = |params: &GridParams, v: &GridVertex| guide::hash2(&guide::descriptor(params, v, [0.5, 0.5]));
    assert_eq!(key(&base, &a), key(&base, &b), "without the parts, direction and layer must not matter");
    let with_direction = GridParams { use_direction: true, ..base };
    assert_ne!(key(&with_direction, &a), key(&with_direction, &b));
    assert_eq!(key(&with_direction, &a), key(&with_direction, &GridVertex { layer: 1, ..a }));
    let with_layer = GridParams { use_layer: true, ..base };
    assert_ne!(key(&with_layer, &a), key(&with_layer, &GridVertex { layer: 1, ..a }));
    let d = guide::descriptor(&base, &a, [0.5, 0.5]);
    assert_ne!(guide::hash2(&d), guide::hash2(&Descriptor { half: 1, ..d }), "the halves must be different cells");
}

/// Insert queries: `Query.p.x` carries the hash bits and `.y` the key bits.
fn insert_queries(pairs: &[(u32, u32)]) -> Vec<Query> {
    pairs.iter().map(|&(h, k)| Query { p: [f32::from_bits(h), f32::from_bits(k), 0.0], ..Default::default() }).collect()
}

fn table_push(keys: &Buffer, size: u32, max_probe: u32) -> ProbePush {
    ProbePush {
        mode: 1,
        keys: shadowguide::layout::split_address(keys.address()),
        table_size: size,
        max_probe,
        ..Default::default()
    }
}

#[test]
fn concurrent_inserts_find_every_key_exactly_once() {
    let ctx = common::gpu();
    let probe = Probe::new(&ctx);
    // 60k distinct keys, each inserted by four invocations in shuffled order, into 2^17 slots;
    // at 46% load, probe sequences run into each other often.
    let distinct = 60_000u32;
    let size = 1 << 17;
    let mut pairs = Vec::new();
    for copy in 0..4u32 {
        for k in 0..distinct {
            let key = shadowguide::rng::pcg_hash(k) | 1;
            let hash = shadowguide::rng::pcg_hash(key);
            pairs.push((hash, key, shadowguide::rng::pcg_hash(k ^ (copy << 20))));
        }
    }
    pairs.sort_by_key(|p| p.2);
    let pairs: Vec<(u32, u32)> = pairs.iter().map(|p| (p.0, p.1)).collect();
    let keys = Buffer::zeroed(&ctx, "table", size as u64 * 4).unwrap();
    let (outs, _, give_ups) = probe.run(&insert_queries(&pairs), table_push(&keys, size, 64));
    assert_eq!(give_ups, 0);
    let table: Vec<u32> = keys.read(&ctx, size as usize).unwrap();
    let mut slot_of: HashMap<u32, u32> = HashMap::new();
    for (i, &(_, key)) in pairs.iter().enumerate() {
        let slot = outs[i][0];
        assert_eq!(table[slot as usize], key, "key {key:#x} reported at slot {slot}, which holds another key");
        let first = *slot_of.entry(key).or_insert(slot);
        assert_eq!(first, slot, "key {key:#x} was given two slots");
    }
    assert_eq!(slot_of.len(), distinct as usize);
    let stored: Vec<u32> = table.iter().copied().filter(|&k| k != 0).collect();
    let unique: HashSet<u32> = stored.iter().copied().collect();
    assert_eq!(stored.len(), distinct as usize, "the table holds {} keys, not {distinct}", stored.len());
    assert_eq!(unique.len(), stored.len(), "a key is stored twice");

    // The CPU twin places the keys it is given in the same single-threaded order identically to
    // itself and passes the same checks.
    let cpu_table: Vec<std::sync::atomic::AtomicU32> = (0..size).map(|_| 0.into()).collect();
    for &(h, k) in &pairs {
        let s = guide::table::insert(&cpu_table, h, k, 64).expect("no give-up");
        assert_eq!(cpu_table[s as usize].load(std::sync::atomic::Ordering::Relaxed), k);
    }
    let snapshot: Vec<u32> = cpu_table.iter().map(|a| a.load(std::sync::atomic::Ordering::Relaxed)).collect();
    for &(h, k) in &pairs {
        let s = guide::table::find(&snapshot, h, k, 64).expect("every key is found");
        assert_eq!(snapshot[s as usize], k);
    }
    common::assert_validation_clean(&ctx);
}

#[test]
fn a_full_table_gives_up_cleanly_and_counts() {
    let ctx = common::gpu();
    let probe = Probe::new(&ctx);
    let size = 1024u32;
    let pairs: Vec<(u32, u32)> = (0..3000u32).map(|k| (shadowguide::rng::pcg_hash(k), k + 1)).collect();
    let keys = Buffer::zeroed(&ctx, "small table", size as u64 * 4).unwrap();
    let (outs, _, give_ups) = probe.run(&insert_queries(&pairs), table_push(&keys, size, size));
    let placed: Vec<u32> = outs.iter().map(|o| o[0]).filter(|&s| s != shadowguide::layout::MISS).collect();
    assert_eq!(placed.len() as u32, size, "a full table holds exactly its size");
    assert_eq!(give_ups, 3000 - size, "every key that found no slot is counted");
    assert_eq!(placed.iter().collect::<HashSet<_>>().len(), placed.len(), "two keys share a slot");
    let table: Vec<u32> = keys.read(&ctx, size as usize).unwrap();
    assert!(table.iter().all(|&k| k != 0));
    // The CPU twin gives up the same way.
    let cpu_table: Vec<std::sync::atomic::AtomicU32> = (0..size).map(|_| 0.into()).collect();
    let cpu_give_ups = pairs.iter().filter(|&&(h, k)| guide::table::insert(&cpu_table, h, k, size).is_none()).count();
    assert_eq!(cpu_give_ups as u32, 3000 - size);
    common::assert_validation_clean(&ctx);
}

/// Light samples for `guide_learn` (mode 3): per cell, one visible sample of each of 20 lights
/// (so that the second batch's order cannot matter), then 600 of random lights with weights 0, 1
/// or 2 (integers: every sum is exact in any order), some of 4 lights only ever occluded.
fn learning_batches(cells: u32) -> (Vec<Query>, Vec<Query>) {
    let mut rng = Rng::seed(5, 6, 7);
    let sample = |cell: u32, light: u32, weight: f32| Query {
        p: [f32::from_bits(cell), f32::from_bits(light), weight],
        ..Default::default()
    };
    let mut first = Vec::new();
    let mut second = Vec::new();
    for cell in 0..cells {
        for l in 0..20 {
            first.push(sample(cell, cell * 1000 + l, 1.0));
        }
        for _ in 0..600 {
            let l = (rng.next_f32() * 24.0) as u32;
            let (light, weight) = if l < 20 {
                (cell * 1000 + l, (rng.next_f32() * 3.0) as u32 as f32)
            } else {
                (cell * 1000 + 100 + l, 0.0)
            };
            second.push(sample(cell, light, weight));
        }
    }
    (first, second)
}

/// What `guide_learn` left in the cells' entries: per cell, sorted (light, weight, count).
type LearnedCells = Vec<Vec<(u32, f32, u32)>>;

/// Runs both batches through the probe `variant` on `cells` cells of `k` entries; returns the
/// learned entries and the guide counters.
fn learn_on_gpu(ctx: &Context, variant: &str, cells: u32, k: u32, batches: &[&[Query]]) -> (LearnedCells, Vec<u32>) {
    use shadowguide::layout::{split_address, GpuGuideRefs, MISS};
    let probe = Probe::variant(ctx, variant);
    let entries = (cells * k) as u64;
    let lights = Buffer::filled(ctx, "cell lights", entries * 4, MISS).unwrap();
    let weights = Buffer::zeroed(ctx, "cell weights", entries * 4).unwrap();
    let counts = Buffer::zeroed(ctx, "cell counts", entries * 4).unwrap();
    let counters = Buffer::zeroed(ctx, "counters", 16).unwrap();
    let dropped = Buffer::zeroed(ctx, "dropped", cells as u64 * 4).unwrap();
    let refs = GpuGuideRefs {
        cell_lights: split_address(lights.address()),
        cell_weights: split_address(weights.address()),
        cell_counts: split_address(counts.address()),
        counters: split_address(counters.address()),
        cell_dropped: split_address(dropped.address()),
        table_size: cells,
        k,
        ..Default::default()
    };
    let refs_buffer = Buffer::from_slice(ctx, "guide refs", &[refs]).unwrap();
    let push = ProbePush { mode: 3, keys: split_address(refs_buffer.address()), ..Default::default() };
    for batch in batches {
        probe.run(batch, push);
    }
    let (gl, gw, gc): (Vec<u32>, Vec<f32>, Vec<u32>) = (
        lights.read(ctx, entries as usize).unwrap(),
        weights.read(ctx, entries as usize).unwrap(),
        counts.read(ctx, entries as usize).unwrap(),
    );
    let learned = (0..cells)
        .map(|cell| {
            let r = (cell * k) as usize..((cell + 1) * k) as usize;
            let mut e: Vec<(u32, f32, u32)> = r.filter(|&e| gl[e] != MISS).map(|e| (gl[e], gw[e], gc[e])).collect();
            e.sort_by_key(|x| x.0);
            e
        })
        .collect();
    (learned, counters.read(ctx, 4).unwrap())
}

/// The CPU twin's entries after the same samples.
fn learn_on_cpu(cells: u32, k: u32, batches: &[&[Query]]) -> LearnedCells {
    let params = GridParams::new(Vec3::ZERO, 0.1, 0.8, 100, 16.0);
    let grid = guide::HashGrid::new(params, cells, k, 0.2, 8);
    for q in batches.iter().flat_map(|b| b.iter()) {
        grid.learn(q.p[0].to_bits(), q.p[1].to_bits(), q.p[2]);
    }
    (0..cells)
        .map(|cell| {
            let mut e = grid.entries(cell);
            e.sort_by_key(|x| x.0);
            e
        })
        .collect()
}

/// `guide_learn` on the GPU, many invocations at once, against `HashGrid::learn`: the same entries,
/// counts and (integer, hence exact) weight sums, with the compare-and-swap loop and, where the
/// device has them, float atomics. Lights only ever seen occluded must not enter.
#[test]
fn gpu_learning_counts_and_sums_like_the_cpu_twin() {
    use shadowguide::layout::{GUIDE_FLOAT_GIVE_UPS, GUIDE_FULL_DROPS};
    let ctx = common::gpu();
    let (cells, k) = (8u32, 32u32);
    let (first, second) = learning_batches(cells);
    let batches: [&[Query]; 2] = [&first, &second];
    let cpu = learn_on_cpu(cells, k, &batches);
    let mut variants = vec!["guide_probe"];
    if ctx.info().float_atomic_add {
        variants.push("guide_probe.atomic_float");
    }
    for variant in variants {
        let (gpu, counters) = learn_on_gpu(&ctx, variant, cells, k, &batches);
        for cell in 0..cells as usize {
            assert_eq!(cpu[cell].len(), 20, "cell {cell}: only seen lights take entries");
            assert_eq!(gpu[cell], cpu[cell], "{variant}, cell {cell}");
            let samples: u32 = cpu[cell].iter().map(|e| e.2).sum();
            assert!(samples > 500, "cell {cell}: the occluded samples of its lights are counted too");
        }
        assert_eq!(counters[GUIDE_FULL_DROPS], 0, "{variant}");
        assert_eq!(counters[GUIDE_FLOAT_GIVE_UPS], 0, "{variant}: float additions were lost");
    }
    common::assert_validation_clean(&ctx);
}

/// The compare-and-swap loop's give-ups are counted, never silent: with one attempt (the probe's
/// `one_attempt` variant) contention loses additions, and the weight each cell lacks against the
/// twin is exactly what the counted give-ups can explain (every lost weight is 1 or 2); counts,
/// integer atomics, stay exact.
#[test]
fn lost_float_additions_are_counted() {
    use shadowguide::layout::GUIDE_FLOAT_GIVE_UPS;
    let ctx = common::gpu();
    let (cells, k) = (8u32, 32u32);
    let (first, second) = learning_batches(cells);
    let batches: [&[Query]; 2] = [&first, &second];
    let cpu = learn_on_cpu(cells, k, &batches);
    let (gpu, counters) = learn_on_gpu(&ctx, "guide_probe.one_attempt", cells, k, &batches);
    let give_ups = counters[GUIDE_FLOAT_GIVE_UPS] as f64;
    let mut lacking = 0.0f64;
    for cell in 0..cells as usize {
        assert_eq!(gpu[cell].len(), cpu[cell].len(), "cell {cell}");
        for (g, c) in gpu[cell].iter().zip(&cpu[cell]) {
            assert_eq!((g.0, g.2), (c.0, c.2), "cell {cell}: lights and counts are exact");
            assert!(g.1 <= c.1, "cell {cell}: the GPU has more weight than it was given");
            lacking += (c.1 - g.1) as f64;
        }
    }
    eprintln!("one attempt per float addition: {give_ups} give-ups, weight {lacking} lost");
    assert!(give_ups > 0.0, "no contention: the test cannot see a give-up");
    assert!(give_ups <= lacking && lacking <= 2.0 * give_ups, "{lacking} weight lost for {give_ups} give-ups");
    common::assert_validation_clean(&ctx);
}
