//! The hash grid of src/guide against its GLSL twin (guide_probe.comp): descriptors, slots and
//! keys bit for bit, the lock-free insert under concurrency, and learning (counts and weights).

mod common;

use std::collections::{HashMap, HashSet};

use glam::Vec3;
use shadowguide::guide::{self, Descriptor, GridParams, GridVertex};
use shadowguide::layout::{GUIDE_DIRECTION, GUIDE_JITTER, GUIDE_LAYER, GUIDE_NORMAL};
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

/// `MODE_*` of guide_probe.comp: which kernel it runs.
mod mode {
    pub const DESCRIPTOR: u32 = 0;
    pub const INSERT: u32 = 1;
    pub const LEARN: u32 = 3;
    pub const LEARN_B: u32 = 4;
    pub const LOOKUP: u32 = 5;
    pub const GUIDED: u32 = 6;
    pub const LEARN_WEIGHT: u32 = 7;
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
        let push = std::mem::size_of::<ProbePush>() as u32;
        Self { ctx: ctx.clone(), pipeline: common::probe_pipeline(ctx, name, 4, push) }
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
            // Layer words 0..3: the BSDF layer and the narrow lobe's bit (finer cells).
            let layer_half = ((4.0 * r()) as u32).min(3) | ((r() < 0.5) as u32) << 8;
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
            flags: [
                (jitter, GUIDE_JITTER),
                (use_normal, GUIDE_NORMAL),
                (use_direction, GUIDE_DIRECTION),
                (use_layer, GUIDE_LAYER),
            ]
            .iter()
            .filter(|(on, _)| *on)
            .fold(0, |flags, (_, bit)| flags | bit),
            mode: mode::DESCRIPTOR,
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
            let (by_half, key_by_half) = guide::hashes_by_half(&d)[d.half as usize];
            assert_eq!([by_half, key_by_half], cpu_hashes, "hashes_by_half must be hash and hash2 of each half");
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
fn descriptors_differing_only_in_level_or_parts_hash_apart() {
    // The level, the buckets and the layer share one hashed word: a packing that let two of them
    // overlap would give equal slot and key to different cells.
    let mut seen = HashSet::new();
    for level in 0..=guide::descriptor::MAX_LEVEL {
        for normal in 0..=guide::descriptor::NO_BUCKET {
            for direction in 0..=guide::descriptor::NO_BUCKET {
                for layer in 0..2 {
                    let d = Descriptor { cell: [3, -7, 11], level, normal, direction, layer, half: 0 };
                    assert!(seen.insert((guide::hash(&d), guide::hash2(&d))), "{d:?} hashes as another descriptor");
                }
            }
        }
    }
}

/// A narrow glossy lobe's vertex takes cells `NARROW_LOBE_LEVELS` levels finer (never below level
/// 0) with the incident direction's bucket, whether or not the layer is part of the descriptor,
/// and only the layer bit enters it.
#[test]
fn a_narrow_lobes_cells_are_finer_by_their_levels() {
    let params = GridParams::new(Vec3::ZERO, 1e-3, 0.8, 720, 64.0);
    let mut shifted = 0;
    for i in 0..2000 {
        let p = Vec3::new(0.1, -0.2, 1.0) * 10f32.powf(i as f32 / 400.0 - 1.0);
        let v = GridVertex { p, n: Vec3::Z, wo: Vec3::Z, layer: 1 };
        let narrow = GridVertex { layer: 1 | guide::NARROW_LOBE, ..v };
        let (wide, fine) = (guide::descriptor(&params, &v, [0.5; 2]), guide::descriptor(&params, &narrow, [0.5; 2]));
        assert_eq!(fine.level, (wide.level - guide::NARROW_LOBE_LEVELS).max(0), "{p}");
        assert_eq!(guide::vertex_level(&params, p, narrow.layer), fine.level);
        shifted += (fine.level < wide.level) as u32;
        let with_layer = GridParams { use_layer: true, ..params };
        assert_eq!(guide::descriptor(&with_layer, &narrow, [0.5; 2]).layer, 1, "only the layer bit is a part");
        assert_eq!((wide.direction, fine.direction), (guide::descriptor::NO_BUCKET, 4), "+z: bucket 4");
    }
    assert!(shifted > 1000, "too few vertices far enough for finer cells: {shifted}");
    // Which BSDFs: glossy-dominated (the metal) with a lobe below NARROW_LOBE_ALPHA, only if asked.
    let metal = |roughness| shadowguide::bsdf::Bsdf::new(Vec3::splat(0.9), 1.0, roughness, false);
    assert_eq!(guide::vertex_layer(&metal(0.3), true, 0), 1 | guide::NARROW_LOBE);
    assert_eq!(guide::vertex_layer(&metal(0.3), true, 1), 1, "past the camera's vertex the cells stay");
    assert_eq!(guide::vertex_layer(&metal(0.3), false, 0), 1);
    assert_eq!(guide::vertex_layer(&metal(0.6), true, 0), 1);
    let plaster = shadowguide::bsdf::Bsdf::new(Vec3::splat(0.8), 0.0, 0.1, false);
    assert_eq!(guide::vertex_layer(&plaster, true, 0), 0, "a diffuse-dominated BSDF keeps its cells");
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

/// What the LEARN, LEARN_B, LOOKUP and GUIDED modes of guide_probe.comp read through `ProbePush::keys` (`GuideProbeRefs` there).
#[repr(C)]
#[derive(Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct GuideProbeRefs {
    guide: shadowguide::layout::GpuGuideRefs,
    fallback: shadowguide::layout::GpuSamplerRefs,
    camera: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<GuideProbeRefs>() == 208, "std430 layout of GuideProbeRefs");

/// Insert queries: `Query.p.x` carries the hash bits and `.y` the key bits.
fn insert_queries(pairs: &[(u32, u32)]) -> Vec<Query> {
    pairs.iter().map(|&(h, k)| Query { p: [f32::from_bits(h), f32::from_bits(k), 0.0], ..Default::default() }).collect()
}

fn table_push(keys: &Buffer, size: u32, max_probe: u32) -> ProbePush {
    ProbePush {
        mode: mode::INSERT,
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

/// Linear probing wraps at the table's end and starts at hash % size whatever the size: a table the
/// twin filled (90% full, so probe sequences run long and past the end), read back by the GPU's
/// claim, gives every key the twin's slot — at a power of two, where both twins mask, and at 1000,
/// where they divide.
#[test]
fn a_table_of_any_size_probes_the_same_slots_on_gpu_and_cpu() {
    let ctx = common::gpu();
    let probe = Probe::new(&ctx);
    for size in [1024u32, 1000] {
        let pairs: Vec<(u32, u32)> = (0..size * 9 / 10)
            .map(|k| (shadowguide::rng::pcg_hash(k ^ 0x5bd1), shadowguide::rng::pcg_hash(k) | 1))
            .collect();
        let cpu_table: Vec<std::sync::atomic::AtomicU32> = (0..size).map(|_| 0.into()).collect();
        let cpu_slots: Vec<u32> = pairs
            .iter()
            .map(|&(h, k)| guide::table::insert(&cpu_table, h, k, size).expect("room for every key"))
            .collect();
        let snapshot: Vec<u32> = cpu_table.iter().map(|a| a.load(std::sync::atomic::Ordering::Relaxed)).collect();
        let wrapped = pairs.iter().zip(&cpu_slots).filter(|&(&(h, _), &s)| s < h % size).count();
        assert!(wrapped > 0, "size {size}: no probe ran past the table's end");
        let keys = Buffer::from_slice(&ctx, "filled table", &snapshot).unwrap();
        let (outs, _, give_ups) = probe.run(&insert_queries(&pairs), table_push(&keys, size, size));
        assert_eq!(give_ups, 0);
        for (i, (&(h, k), &s)) in pairs.iter().zip(&cpu_slots).enumerate() {
            assert_eq!(outs[i][0], s, "size {size}, key {k:#x} (hash {h:#x}): GPU slot against the twin's");
            assert_eq!(guide::table::find(&snapshot, h, k, size), Some(s), "size {size}: the twin's find");
        }
        let table: Vec<u32> = keys.read(&ctx, size as usize).unwrap();
        assert_eq!(table, snapshot, "size {size}: the GPU claimed where every key was present");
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

/// Light samples for `guide_learn` (`mode::LEARN`): per cell, one visible sample of each of 20 lights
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
    // No build has sorted any entries yet: learning probes them all.
    let sorted = Buffer::zeroed(ctx, "sorted entries", cells as u64 * 4).unwrap();
    let refs = GpuGuideRefs {
        cell_sorted: split_address(sorted.address()),
        cell_lights: split_address(lights.address()),
        cell_weights: split_address(weights.address()),
        cell_counts: split_address(counts.address()),
        counters: split_address(counters.address()),
        cell_dropped: split_address(dropped.address()),
        table_size: cells,
        k,
        ..Default::default()
    };
    let refs_buffer =
        Buffer::from_slice(ctx, "guide refs", &[GuideProbeRefs { guide: refs, ..Default::default() }]).unwrap();
    let push = ProbePush { mode: mode::LEARN, keys: split_address(refs_buffer.address()), ..Default::default() };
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

/// The CPU twin's entries after the same samples, and its full cells' drops.
fn learn_on_cpu(cells: u32, k: u32, batches: &[&[Query]]) -> (LearnedCells, u64) {
    let params = GridParams::new(Vec3::ZERO, 0.1, 0.8, 100, 16.0);
    let grid = guide::HashGrid::new(&common::plain_grid_settings(cells, k, 0.2, 8), params);
    for q in batches.iter().flat_map(|b| b.iter()) {
        grid.learn(q.p[0].to_bits(), q.p[1].to_bits(), q.p[2]);
    }
    let learned = (0..cells)
        .map(|cell| {
            let mut e = grid.entries(cell);
            e.sort_by_key(|x| x.0);
            e
        })
        .collect();
    (learned, grid.full_drops())
}

/// `guide_learn` on the GPU, many invocations at once, against `HashGrid::learn`: the same entries,
/// counts and (integer, hence exact) weight sums, with the compare-and-swap loop and, where the
/// device has them, float atomics. Lights only ever seen occluded must not enter.
#[test]
fn gpu_learning_counts_and_sums_like_the_cpu_twin() {
    use shadowguide::layout::{GUIDE_FLOAT_GIVE_UPS, GUIDE_FULL_DROPS};
    let ctx = common::gpu();
    let cells = 8u32;
    let (first, second) = learning_batches(cells);
    let batches: [&[Query]; 2] = [&first, &second];
    let mut variants = vec!["guide_probe"];
    if ctx.info().float_atomic_add {
        variants.push("guide_probe.atomic_float");
    }
    // k = 32 searches a cell four entries per load (guide_first_quad_with), k = 30 one by one.
    for k in [32u32, 30] {
        let (cpu, _) = learn_on_cpu(cells, k, &batches);
        for &variant in &variants {
            let (gpu, counters) = learn_on_gpu(&ctx, variant, cells, k, &batches);
            for cell in 0..cells as usize {
                assert_eq!(cpu[cell].len(), 20, "cell {cell}: only seen lights take entries");
                assert_eq!(gpu[cell], cpu[cell], "{variant}, k {k}, cell {cell}");
                let samples: u32 = cpu[cell].iter().map(|e| e.2).sum();
                assert!(samples > 500, "cell {cell}: the occluded samples of its lights are counted too");
            }
            assert_eq!(counters[GUIDE_FULL_DROPS], 0, "{variant}");
            assert_eq!(counters[GUIDE_FLOAT_GIVE_UPS], 0, "{variant}: float additions were lost");
        }
    }
    common::assert_validation_clean(&ctx);
}

/// Once learning has claimed every entry of a cell, it looks for no light there until a build
/// sorts them in, on the GPU as on the twin: per cell of 16 entries, 16 lights fill it with one
/// visible sample each; the 400 samples after (of those lights, seen or occluded, and of 8 new
/// ones) add to no entry, and each visible one counts as a full cell's drop. Fails on either
/// backend where learning probed a full cell (its lights' counts would grow).
#[test]
fn a_cell_whose_entries_are_all_claimed_looks_for_no_light_until_its_build() {
    use shadowguide::layout::GUIDE_FULL_DROPS;
    let ctx = common::gpu();
    let (cells, k) = (4u32, 16u32);
    let mut rng = Rng::seed(8, 9, 10);
    let sample = |cell: u32, light: u32, weight: f32| Query {
        p: [f32::from_bits(cell), f32::from_bits(light), weight],
        ..Default::default()
    };
    let fill: Vec<Query> = (0..cells).flat_map(|c| (0..k).map(move |l| sample(c, c * 1000 + l, 1.0))).collect();
    let after: Vec<Query> = (0..cells * 400)
        .map(|i| {
            let light = i % cells * 1000 + (rng.next_f32() * (k + 8) as f32) as u32;
            sample(i % cells, light, (rng.next_f32() * 2.0) as u32 as f32)
        })
        .collect();
    let visible_after = after.iter().filter(|q| q.p[2] > 0.0).count() as u32;
    let batches: [&[Query]; 2] = [&fill, &after];
    let (cpu, cpu_drops) = learn_on_cpu(cells, k, &batches);
    let (gpu, counters) = learn_on_gpu(&ctx, "guide_probe", cells, k, &batches);
    for cell in 0..cells {
        let filled: Vec<(u32, f32, u32)> = (0..k).map(|l| (cell * 1000 + l, 1.0, 1)).collect();
        assert_eq!(cpu[cell as usize], filled, "twin, cell {cell}");
        assert_eq!(gpu[cell as usize], filled, "GPU, cell {cell}");
    }
    assert_eq!(counters[GUIDE_FULL_DROPS], visible_after);
    assert_eq!(cpu_drops, visible_after as u64);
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
    let (cpu, _) = learn_on_cpu(cells, k, &batches);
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

/// What a light sample teaches its cell, `guide_learn_weight` against `guide::learn_weight`, with
/// the BSDF (`GUIDE_BSDF`) and without: the same to rounding, and through the BSDF exactly
/// when asked (f scales it by its luminance-weighted colour).
#[test]
fn the_learning_weight_is_the_cpu_twins_with_and_without_the_bsdf() {
    use shadowguide::layout::GUIDE_BSDF;
    let ctx = common::gpu();
    let probe = Probe::new(&ctx);
    let mut rng = Rng::seed(31, 32, 33);
    let mut r = || rng.next_f32();
    let samples: Vec<(Vec3, Vec3, f32, f32)> = (0..4096)
        .map(|_| (Vec3::new(r(), r(), r()) * 4.0, Vec3::new(r(), r(), r()) * 50.0, r(), 0.01 + r() * 3.0))
        .collect();
    let queries: Vec<Query> = samples
        .iter()
        .map(|&(f, li, cos, pdf)| Query { p: f.to_array(), n: li.to_array(), u0: cos, u1: pdf, ..Default::default() })
        .collect();
    for bsdf in [false, true] {
        let flags = if bsdf { GUIDE_BSDF } else { 0 };
        let (outs, _, _) = probe.run(&queries, ProbePush { mode: mode::LEARN_WEIGHT, flags, ..Default::default() });
        for (o, &(f, li, cos, pdf)) in outs.iter().zip(&samples) {
            let (gpu, cpu) = (f32::from_bits(o[0]), guide::learn_weight(f, li, cos, pdf, bsdf));
            assert!((gpu - cpu).abs() <= 1e-6 * cpu.abs(), "bsdf {bsdf}: GPU {gpu} vs CPU {cpu}");
            let without = guide::learn_weight(f, li, cos, pdf, false);
            let through_f = cos * shadowguide::bsdf::luminance(f * li) / pdf;
            assert_eq!(cpu, if bsdf { through_f } else { without });
        }
    }
}

/// One guided iteration on the GPU against the CPU twin, kernel by kernel: the split lookup
/// (`guide_lookup`, `grid_insert`, `grid_find`), learning into full cells (`guide_learn`), the b
/// statistics (`guide_learn_b`), the passes between iterations (`guide_prior`, `guide_build`: q,
/// the cumulative CDF, the b choice, eviction keeping entries packed), and sampling
/// (`guided_sample`, `guided_pmf`) against `Mixture` for the same u. Cells are matched by their
/// keys (two threads may claim colliding slots in either order); integer weights keep every sum
/// exact, so entries, counts and q compare exactly or to 1e-6.
/// A CPU twin's grid and the GPU's guide buffers, both set up as `settings` say over `gpu_scene`
/// seen from the tests' camera, and the probe's references to the GPU's (with the cdf-hierarchy
/// fallback).
fn guide_rig(
    ctx: &Context,
    gpu_scene: &shadowguide::render::GpuScene,
    settings: &shadowguide::guide::GuideSettings,
) -> (guide::HashGrid, shadowguide::render::GuideBuffers, Buffer) {
    let camera = shadowguide::scene::Camera::look_at("c", Vec3::new(5.0, 6.0, 25.0), Vec3::splat(5.0), 0.8);
    let params = settings.grid_params(camera.position(), camera.yfov, (200, 200), gpu_scene.diagonal());
    let grid = guide::HashGrid::new(settings, params);
    let buffers = shadowguide::render::GuideBuffers::new(ctx, settings, &params, settings.gpu_flags()).unwrap();
    let probe_refs = GuideProbeRefs {
        guide: buffers.refs,
        fallback: gpu_scene.sampler_refs(shadowguide::lights::SamplerKind::CdfHierarchy),
        camera: camera.position().extend(1.0).to_array(),
    };
    let refs_buffer = Buffer::from_slice(ctx, "guide probe refs", &[probe_refs]).unwrap();
    (grid, buffers, refs_buffer)
}

/// Every entry of the cells here has seen one sample before the build (a cell whose entries are
/// all claimed looks for no light until its build): with `confident_samples` 1 every cell is
/// confident, so those whose statistics favour a small b learn one below --guide-b.
#[test]
fn a_guided_iteration_on_the_gpu_equals_the_cpu_twin_kernel_by_kernel() {
    guided_iteration_kernels_agree(false, 1);
}

/// As above with q following the entries' root mean squared contribution (`--guide-q-rms`), and
/// no cell confident: none learns a b below --guide-b.
#[test]
fn a_guided_iteration_with_rms_q_on_the_gpu_equals_the_cpu_twin_kernel_by_kernel() {
    guided_iteration_kernels_agree(true, 2);
}

fn guided_iteration_kernels_agree(q_rms: bool, confident_samples: u32) {
    use shadowguide::guide::GuideSettings;
    use shadowguide::layout::{split_address, GUIDE_FULL_DROPS, MISS};
    use shadowguide::lights::{LightSampler, SamplerKind, ShadingPoint};
    use shadowguide::render::{GpuScene, PathTracer};
    use std::collections::BTreeMap;

    let ctx = common::gpu();
    let probe = Probe::new(&ctx);
    let scene = common::many_lights(300, 10, 2.0, 4);
    let gpu_scene = GpuScene::upload(&ctx, &scene).unwrap();
    let lights = gpu_scene.light_count;
    let fallback = gpu_scene.light_set.sampler(SamplerKind::Hierarchy);
    let settings = GuideSettings {
        table_size: 1 << 12,
        k: 8,
        jitter: true,
        split: true,
        learn_b: true,
        pixels_per_cell: Some(4.0),
        q_rms,
        confident_samples,
        ..GuideSettings::default()
    };
    let (mut grid, buffers, refs_buffer) = guide_rig(&ctx, &gpu_scene, &settings);
    let push = |mode| ProbePush { mode, keys: split_address(refs_buffer.address()), ..Default::default() };

    // Vertices around 150 points, so that cells see many of them, in both halves.
    let mut rng = Rng::seed(21, 22, 23);
    let centres: Vec<Vec3> =
        (0..150).map(|_| Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 10.0).collect();
    let mut normals = Rng::seed(24, 25, 26);
    let normals: Vec<Vec3> = (0..centres.len())
        .map(|_| (Vec3::new(normals.next_f32(), normals.next_f32(), normals.next_f32()) - 0.5).normalize_or(Vec3::Y))
        .collect();
    let vertices: Vec<Query> = (0..6000)
        .map(|i| {
            let p =
                centres[i % centres.len()] + (Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5) * 0.05;
            // One surface per centre: the normal is part of the descriptor, and the cells are to
            // be shared by many vertices.
            let n = normals[i % centres.len()];
            let half = (rng.next_f32() < 0.5) as u32;
            Query {
                p: p.to_array(),
                u0: rng.next_f32(),
                n: n.to_array(),
                u1: rng.next_f32(),
                wo: n.to_array(),
                layer_half: half << 8,
            }
        })
        .collect();
    let vertex = |q: &Query| GridVertex {
        p: Vec3::from_array(q.p),
        n: Vec3::from_array(q.n),
        wo: Vec3::from_array(q.wo),
        layer: 0,
    };
    let lookup_cpu = |grid: &guide::HashGrid| -> Vec<guide::CellRef> {
        vertices.iter().map(|q| grid.lookup(&vertex(q), [q.u0, q.u1], q.layer_half >> 8)).collect()
    };

    // The lookup: the learning cell of every vertex holds the same key on both sides.
    let cpu_cells = lookup_cpu(&grid);
    let (gpu_cells, _, _) = probe.run(&vertices, push(mode::LOOKUP));
    let gpu_keys: Vec<u32> = buffers.keys.read(&ctx, settings.table_size as usize).unwrap();
    let mut key_of = Vec::new();
    for (i, (c, g)) in cpu_cells.iter().zip(&gpu_cells).enumerate() {
        let slot = c.learn.expect("no give-ups in a table this empty");
        assert_ne!(g[0], MISS, "vertex {i}: the GPU gave up");
        assert_eq!(gpu_keys[g[0] as usize], grid.key(slot), "vertex {i}: GPU and CPU cells hold different keys");
        assert_eq!((c.sample, g[1]), (None, MISS), "vertex {i}: nothing is built yet");
        key_of.push(grid.key(slot));
    }
    let cells: BTreeMap<u32, (u32, u32)> =
        cpu_cells.iter().zip(&gpu_cells).zip(&key_of).map(|((c, g), &key)| (key, (c.learn.unwrap(), g[0]))).collect();
    eprintln!("{} vertices in {} cells", vertices.len(), cells.len());
    assert!(cells.len() > 200 && cells.len() < 2000, "{} cells: the test wants shared, not lonely ones", cells.len());

    // Learning: every cell sees 12 lights but holds 8. One visible sample of each of the first 8
    // fills it (in one batch, so the order of the next cannot matter); then samples of all 12,
    // some occluded (weight 0), the last 4 dropped as the cell is full.
    let lights_of =
        |key: u32| -> Vec<u32> { (0..12).map(|j| (key.wrapping_mul(31).wrapping_add(j * 97)) % lights).collect() };
    let sample = |slot: u32, light: u32, w: f32| Query {
        p: [f32::from_bits(slot), f32::from_bits(light), w],
        ..Default::default()
    };
    let (mut first_cpu, mut first_gpu) = (Vec::new(), Vec::new());
    for (&key, &(cs, gs)) in &cells {
        let mut seen = std::collections::HashSet::new();
        for &l in lights_of(key).iter().filter(|&&l| seen.insert(l)).take(8) {
            first_cpu.push(sample(cs, l, 1.0));
            first_gpu.push(sample(gs, l, 1.0));
        }
    }
    let (mut second_cpu, mut second_gpu, mut b_cpu, mut b_gpu) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for &key in &key_of {
        let (cs, gs) = cells[&key];
        for _ in 0..6 {
            let l = lights_of(key)[(rng.next_f32() * 12.0) as usize];
            let w = (rng.next_f32() * 4.0) as u32 as f32;
            second_cpu.push(sample(cs, l, w));
            second_gpu.push(sample(gs, l, w));
            // b statistics: Φ and the shares of the fallback and of q in the pmf it was drawn with,
            // more of them than learning samples, so that a cell's own outweigh its half's prior.
            // Three in four cells' statistics favour a small b (q well above the fallback's share).
            for _ in 0..4 {
                let (r1, r2, r3) = (rng.next_f32(), rng.next_f32(), rng.next_f32());
                let (phi, fb, q) = if key % 4 != 0 {
                    (0.5 + r3, 0.05 + 0.1 * r1, 0.5 + 0.5 * r2)
                } else {
                    (w * (0.5 + r3), 0.05 + r1, r2)
                };
                let stat = |slot: u32| Query { p: [f32::from_bits(slot), phi, fb], u0: q, ..Default::default() };
                b_cpu.push(stat(cs));
                b_gpu.push(stat(gs));
            }
        }
    }
    for q in first_cpu.iter().chain(&second_cpu) {
        grid.learn(q.p[0].to_bits(), q.p[1].to_bits(), q.p[2]);
    }
    for q in &b_cpu {
        grid.learn_b_stats(q.p[0].to_bits(), q.p[1], q.p[2], q.u0);
    }
    probe.run(&first_gpu, push(mode::LEARN));
    probe.run(&second_gpu, push(mode::LEARN));
    probe.run(&b_gpu, push(mode::LEARN_B));
    let counters: Vec<u32> = buffers.counters.read(&ctx, 4).unwrap();
    assert_eq!(counters[GUIDE_FULL_DROPS] as u64, grid.full_drops(), "full-cell drops");
    assert!(grid.full_drops() > 100, "the cells must overflow for the test to see eviction");

    // Between iterations.
    grid.build();
    let tracer = PathTracer::new(&ctx, &ShaderLibrary::embedded().unwrap()).unwrap();
    tracer.build_guide(&buffers).unwrap();
    let entries = (settings.table_size * settings.k) as usize;
    let (k, read_u32, read_f32) = (
        settings.k as usize,
        |b: &Buffer, n: usize| -> Vec<u32> { b.read(&ctx, n).unwrap() },
        |b: &Buffer, n: usize| -> Vec<f32> { b.read(&ctx, n).unwrap() },
    );
    let (g_lights, g_weights, g_counts) = (
        read_u32(&buffers.cell_lights, entries),
        read_f32(&buffers.cell_weights, entries),
        read_u32(&buffers.cell_counts, entries),
    );
    let (g_cdf_lights, g_cdf_values) = (read_u32(&buffers.cdf_lights, entries), read_f32(&buffers.cdf_values, entries));
    let g_b = read_f32(&buffers.cdf_b, settings.table_size as usize);
    let mut b_differ = 0;
    for (&key, &(cs, gs)) in &cells {
        let gs = gs as usize;
        // The built CDF: the same q for every light.
        let cpu_q: BTreeMap<u32, f32> = {
            let c = grid.cell(cs);
            c.lights().map(|l| (l, c.q(l))).collect()
        };
        let gpu_q: BTreeMap<u32, f32> = (0..k)
            .take_while(|&j| g_cdf_lights[gs * k + j] != MISS)
            .map(|j| {
                let below = if j == 0 { 0.0 } else { g_cdf_values[gs * k + j - 1] };
                (g_cdf_lights[gs * k + j], g_cdf_values[gs * k + j] - below)
            })
            .collect();
        assert_eq!(cpu_q.keys().collect::<Vec<_>>(), gpu_q.keys().collect::<Vec<_>>(), "cell {key:#x}: CDF lights");
        for (l, q) in &cpu_q {
            assert!((q - gpu_q[l]).abs() <= 1e-6 * q.max(1e-3), "cell {key:#x} light {l}: q {q} vs {}", gpu_q[l]);
        }
        let last = g_cdf_values[gs * k + gpu_q.len().max(1) - 1];
        assert!(gpu_q.is_empty() || last == 1.0, "cell {key:#x}: the CDF ends at {last}");
        // The b choice (from learned statistics and each half's prior).
        let cpu_b = grid.mixture(Some(cs), fallback).b;
        if cpu_b != g_b[gs] {
            b_differ += 1;
        }
        // Eviction: a full cell frees its weakest entry and stays packed.
        let mean = |w: f32, c: u32| if c > 0 { w / c as f32 } else { 0.0 };
        let cpu_entries: BTreeMap<u32, (f32, u32)> = grid.entries(cs).iter().map(|&(l, w, c)| (l, (w, c))).collect();
        let used = (0..k).take_while(|&j| g_lights[gs * k + j] != MISS).count();
        assert!((used..k).all(|j| g_lights[gs * k + j] == MISS), "cell {key:#x}: GPU entries not packed");
        let gpu_entries: BTreeMap<u32, (f32, u32)> =
            (0..used).map(|j| (g_lights[gs * k + j], (g_weights[gs * k + j], g_counts[gs * k + j]))).collect();
        assert_eq!(cpu_entries.len(), k - 1, "cell {key:#x}: the CPU evicted no entry");
        assert_eq!(gpu_entries.len(), k - 1, "cell {key:#x}: the GPU evicted no entry");
        // Where means tie, either twin may evict either light: the evicted ones must tie.
        let only_cpu: Vec<_> = cpu_entries.iter().filter(|(l, _)| !gpu_entries.contains_key(l)).collect();
        let only_gpu: Vec<_> = gpu_entries.iter().filter(|(l, _)| !cpu_entries.contains_key(l)).collect();
        assert_eq!(only_cpu.len(), only_gpu.len());
        for ((_, &(wc, cc)), (_, &(wg, cg))) in only_cpu.iter().zip(&only_gpu) {
            assert_eq!(mean(wc, cc), mean(wg, cg), "cell {key:#x}: the twins evicted lights of different means");
        }
        for (l, e) in &cpu_entries {
            if let Some(g) = gpu_entries.get(l) {
                assert_eq!(e, g, "cell {key:#x} light {l}: weight and count");
            }
        }
    }
    let mut chosen: BTreeMap<u32, usize> = BTreeMap::new();
    for &(_, gs) in cells.values() {
        *chosen.entry(g_b[gs as usize].to_bits()).or_default() += 1;
    }
    eprintln!(
        "b differs in {b_differ} of {} cells; the GPU's b: {:?}",
        cells.len(),
        chosen.iter().map(|(b, n)| (f32::from_bits(*b), *n)).collect::<Vec<_>>()
    );
    assert!(chosen.len() > 1, "every cell kept one b: the test cannot see the b choice");
    // Cells whose statistics favour a small b: below --guide-b where they are confident, at it where not.
    let below = chosen.keys().filter(|&&b| f32::from_bits(b) < settings.b).count();
    let counted: Vec<u32> = buffers.counters.read(&ctx, shadowguide::layout::GUIDE_COUNTERS as usize).unwrap();
    let confident = counted[shadowguide::layout::GUIDE_CONFIDENT_CELLS];
    assert_eq!(confident, grid.confident_cells(), "confident cells, GPU vs CPU");
    assert_eq!(confident > 0, confident_samples <= 1, "{confident} confident cells");
    if confident_samples <= 1 {
        assert!(below > 0, "confident cells that favour a small b kept --guide-b");
    } else {
        assert_eq!(below, 0, "a cell that is not confident learned a b below --guide-b");
        assert!(
            chosen.contains_key(&settings.b.to_bits()),
            "no cell favoured a small b: the test cannot see the floor"
        );
    }
    assert!(b_differ * 100 <= cells.len(), "b differs in {b_differ} of {} cells", cells.len());

    // The split lookup after the build: each half samples the other's cell, where it exists.
    let cpu_cells = lookup_cpu(&grid);
    let (gpu_cells, _, _) = probe.run(&vertices, push(mode::LOOKUP));
    let cdf_keys: Vec<u32> = buffers.cdf_keys.read(&ctx, settings.table_size as usize).unwrap();
    let mut sampled = 0;
    for (i, (c, g)) in cpu_cells.iter().zip(&gpu_cells).enumerate() {
        match (c.sample, g[1]) {
            (None, MISS) => {}
            (Some(cs), gs) if gs != MISS => {
                assert_eq!(cdf_keys[gs as usize], grid.key(cs), "vertex {i}: sampling cells hold different keys");
                sampled += 1;
            }
            other => panic!("vertex {i}: sampling cells {other:?}"),
        }
    }
    assert!(sampled > vertices.len() / 2, "only {sampled} vertices found the other half's cell");

    // Sampling: guided_sample and guided_pmf against Mixture over the GPU's own snapshot.
    let check_sampling = |g_cdf_lights: &[u32], g_cdf_values: &[f32], g_b: &[f32], rng: &mut Rng| {
        // Every free entry is (MISS, Q = 1), from the buffer's fill or a build: guided_sample's
        // search of Q over all k entries relies on it to stop among the used ones.
        for (e, (&l, &v)) in g_cdf_lights.iter().zip(g_cdf_values).enumerate() {
            assert!(l != MISS || v == 1.0, "free entry {e} holds Q = {v}");
        }
        let queries: Vec<Query> = vertices
            .iter()
            .zip(&gpu_cells)
            .map(|(v, g)| Query {
                u0: rng.next_f32(),
                wo: [f32::from_bits((rng.next_f32() * lights as f32) as u32), 0.0, 0.0],
                layer_half: g[1],
                ..*v
            })
            .collect();
        let (outs, hashes, _) = probe.run(&queries, push(mode::GUIDED));
        for (i, q) in queries.iter().enumerate() {
            let cell = (q.layer_half != MISS).then_some(q.layer_half as usize);
            let snapshot = cell.map(|c| {
                shadowguide::guide::CellCdf::new(&g_cdf_lights[c * k..(c + 1) * k], &g_cdf_values[c * k..(c + 1) * k])
            });
            let mixture = guide::Mixture { cell: snapshot, fallback, b: cell.map_or(settings.b, |c| g_b[c]) };
            let ctx_point = ShadingPoint { p: Vec3::from_array(q.p), n: Vec3::from_array(q.n) };
            let choice = mixture.choose(&ctx_point, q.u0).expect("a light can always be drawn here");
            let (fb, qv) = choice.parts.unwrap_or((choice.pmf, 0.0));
            let gpu = (outs[i][0], f32::from_bits(outs[i][1]), f32::from_bits(outs[i][2]), f32::from_bits(outs[i][3]));
            assert_eq!(gpu.0, choice.light, "query {i}: GPU and CPU drew different lights for u = {}", q.u0);
            for (what, a, b) in [("pmf", gpu.1, choice.pmf), ("fallback pmf", gpu.2, fb), ("q", gpu.3, qv)] {
                assert!((a - b).abs() <= 1e-6 * b.abs().max(1e-6), "query {i}: {what} GPU {a} CPU {b}");
            }
            let light = q.wo[0].to_bits();
            let (pmf, fb) = (f32::from_bits(hashes[i][0]), f32::from_bits(hashes[i][1]));
            let (cpu_pmf, cpu_fb) = (mixture.pmf(&ctx_point, light), fallback.pmf(&ctx_point, light));
            assert!(
                (pmf - cpu_pmf).abs() <= 1e-6 * cpu_pmf.max(1e-6),
                "query {i}: pmf of light {light}: GPU {pmf} CPU {cpu_pmf}"
            );
            assert!((fb - cpu_fb).abs() <= 1e-6 * cpu_fb.max(1e-6), "query {i}: fallback pmf GPU {fb} CPU {cpu_fb}");
        }
    };
    check_sampling(&g_cdf_lights, &g_cdf_values, &g_b, &mut rng);

    // A second build: every cell now holds the k − 1 entries its eviction left, so its CDF is one
    // entry shorter than the last build's, whose last entry must not linger (builds write only
    // the used entries and free what the last build left behind them).
    grid.build();
    tracer.build_guide(&buffers).unwrap();
    let (g_cdf_lights, g_cdf_values) = (read_u32(&buffers.cdf_lights, entries), read_f32(&buffers.cdf_values, entries));
    for (&key, &(cs, gs)) in &cells {
        let gs = gs as usize;
        let cpu: Vec<u32> = grid.cell(cs).lights().collect();
        let gpu: Vec<u32> = (0..k).map(|j| g_cdf_lights[gs * k + j]).take_while(|&l| l != MISS).collect();
        assert_eq!(cpu.len(), k - 1, "cell {key:#x}: the CPU's rebuilt CDF");
        assert_eq!(cpu, gpu, "cell {key:#x}: the rebuilt CDFs' lights");
        assert!((k - 1..k).all(|j| g_cdf_lights[gs * k + j] == MISS && g_cdf_values[gs * k + j] == 1.0));
    }
    // Sampling again, now from cells with a free entry behind their used ones, which the first
    // build's full cells did not have.
    let g_b = read_f32(&buffers.cdf_b, settings.table_size as usize);
    check_sampling(&g_cdf_lights, &g_cdf_values, &g_b, &mut rng);

    // Learning after a build: the GPU searches the entries the build sorted by bisection and probes
    // only those behind them. Per cell, an occluded sample of its 12 lights (counted where held,
    // nothing where not), a visible one of a held light, and one of a light it does not hold,
    // which takes the free entry the eviction left (one per cell: the twins then cannot differ in
    // which light wins it). Weights are small integers, so their sums are exact in any order.
    let mut third_cpu = Vec::new();
    let mut third_gpu = Vec::new();
    for (&key, &(cs, gs)) in &cells {
        let held: std::collections::HashSet<u32> = grid.entries(cs).iter().map(|e| e.0).collect();
        let all = lights_of(key);
        let new = *all.iter().find(|l| !held.contains(l)).expect("the eviction left a light out");
        let old = *all.iter().find(|l| held.contains(l)).expect("the cell holds lights");
        // (No occluded sample of the new light: whether it counts depends on which runs first.)
        let occluded = all.iter().filter(|&&l| l != new).map(|&l| (l, 0.0));
        for (l, w) in occluded.chain([(old, 1.0), (new, 2.0)]) {
            third_cpu.push(sample(cs, l, w));
            third_gpu.push(sample(gs, l, w));
        }
    }
    for q in &third_cpu {
        grid.learn(q.p[0].to_bits(), q.p[1].to_bits(), q.p[2]);
    }
    probe.run(&third_gpu, push(mode::LEARN));
    let (g_lights, g_weights, g_counts) = (
        read_u32(&buffers.cell_lights, entries),
        read_f32(&buffers.cell_weights, entries),
        read_u32(&buffers.cell_counts, entries),
    );
    for (&key, &(cs, gs)) in &cells {
        let gs = gs as usize;
        let cpu: BTreeMap<u32, (f32, u32)> = grid.entries(cs).iter().map(|&(l, w, c)| (l, (w, c))).collect();
        let gpu: BTreeMap<u32, (f32, u32)> = (0..k)
            .filter(|&j| g_lights[gs * k + j] != MISS)
            .map(|j| (g_lights[gs * k + j], (g_weights[gs * k + j], g_counts[gs * k + j])))
            .collect();
        assert_eq!(cpu.len(), k, "cell {key:#x}: the new light did not enter the CPU's cell");
        assert_eq!(cpu, gpu, "cell {key:#x}: entries after learning on a built cell");
    }
    common::assert_validation_clean(&ctx);
}

/// The lights a cell learns between builds land where linear probing puts them, holes between
/// them; the build packs them behind the sorted ones on the GPU as on the CPU twin: 20 lights in
/// cells of 32, then the same packed entries in ascending light order and the same built CDFs.
#[test]
fn a_build_packs_the_probed_entries_into_the_cpu_twins_cells() {
    use shadowguide::guide::GuideSettings;
    use shadowguide::layout::{split_address, MISS};
    use shadowguide::render::{GpuScene, PathTracer};

    let ctx = common::gpu();
    let probe = Probe::new(&ctx);
    let scene = common::many_lights(300, 10, 2.0, 4);
    let gpu_scene = GpuScene::upload(&ctx, &scene).unwrap();
    let lights = gpu_scene.light_count;
    let settings = GuideSettings {
        table_size: 1 << 10,
        k: 32,
        split: false,
        learn_b: false,
        pixels_per_cell: Some(4.0),
        ..GuideSettings::default()
    };
    let (mut grid, buffers, refs_buffer) = guide_rig(&ctx, &gpu_scene, &settings);
    let push = |mode| ProbePush { mode, keys: split_address(refs_buffer.address()), ..Default::default() };

    // One vertex per cell, far apart.
    let vertices: Vec<Query> = (0..40)
        .map(|i| Query { p: [i as f32 * 3.0, 1.0, 2.0], n: [0.0, 1.0, 0.0], wo: [0.0, 1.0, 0.0], ..Default::default() })
        .collect();
    let cpu_cells: Vec<u32> = vertices
        .iter()
        .map(|q| {
            let v = GridVertex { p: Vec3::from_array(q.p), n: Vec3::Y, wo: Vec3::Y, layer: 0 };
            grid.lookup(&v, [0.5, 0.5], 0).learn.unwrap()
        })
        .collect();
    let (gpu_cells, _, _) = probe.run(&vertices, push(mode::LOOKUP));
    assert_eq!(cpu_cells.iter().collect::<HashSet<_>>().len(), vertices.len(), "a cell per vertex");
    let sample = |slot: u32, light: u32, w: f32| Query {
        p: [f32::from_bits(slot), f32::from_bits(light), w],
        ..Default::default()
    };
    let (mut cpu_samples, mut gpu_samples) = (Vec::new(), Vec::new());
    for (i, (&cs, g)) in cpu_cells.iter().zip(&gpu_cells).enumerate() {
        // 20 distinct lights seen (small integer weights: exact sums in any order), 5 only occluded.
        for j in 0..25u32 {
            let light = (i as u32 * 131 + j * 7) % lights;
            let w = if j < 20 { (j % 3 + 1) as f32 } else { 0.0 };
            cpu_samples.push(sample(cs, light, w));
            gpu_samples.push(sample(g[0], light, w));
        }
    }
    for q in &cpu_samples {
        grid.learn(q.p[0].to_bits(), q.p[1].to_bits(), q.p[2]);
    }
    probe.run(&gpu_samples, push(mode::LEARN));
    let k = settings.k as usize;
    let entries = settings.table_size as usize * k;
    let scattered: Vec<u32> = buffers.cell_lights.read(&ctx, entries).unwrap();
    let holes = gpu_cells
        .iter()
        .filter(|g| {
            let cell = &scattered[g[0] as usize * k..(g[0] as usize + 1) * k];
            cell.iter().position(|&l| l == MISS).is_some_and(|free| cell[free..].iter().any(|&l| l != MISS))
        })
        .count();
    assert!(holes > gpu_cells.len() / 2, "only {holes} cells have free entries between used ones");

    grid.build();
    let tracer = PathTracer::new(&ctx, &ShaderLibrary::embedded().unwrap()).unwrap();
    tracer.build_guide(&buffers).unwrap();
    let (g_lights, g_cdf): (Vec<u32>, Vec<u32>) =
        (buffers.cell_lights.read(&ctx, entries).unwrap(), buffers.cdf_lights.read(&ctx, entries).unwrap());
    for (i, (&cs, g)) in cpu_cells.iter().zip(&gpu_cells).enumerate() {
        let gs = g[0] as usize;
        let held: Vec<u32> = g_lights[gs * k..(gs + 1) * k].to_vec();
        let cpu: Vec<u32> = grid.entries(cs).iter().map(|e| e.0).collect();
        assert_eq!(cpu.len(), 20, "vertex {i}: the CPU's cell");
        assert_eq!(held[..20], cpu[..], "vertex {i}: the GPU's entries, packed and in light order");
        assert!(held[20..].iter().all(|&l| l == MISS), "vertex {i}: entries left behind the packed ones");
        let gpu_cdf: Vec<u32> = g_cdf[gs * k..(gs + 1) * k].iter().copied().take_while(|&l| l != MISS).collect();
        assert_eq!(gpu_cdf, grid.cell(cs).lights().collect::<Vec<_>>(), "vertex {i}: the built CDFs' lights");
    }
    common::assert_validation_clean(&ctx);
}
