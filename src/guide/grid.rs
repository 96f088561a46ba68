//! The whole hash grid of partial CDFs on the CPU: the twin of what the GPU passes keep in the
//! `GuideRefs` buffers (lookup in `pt_shade`, learning in `pt_shadow`, `guide_build` between
//! iterations), used by the CPU renderer and by the tests that look inside it.

use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

use bytemuck::Zeroable;
use rayon::prelude::*;

use super::cdf::{
    b_moment, best_b, build_cell, entry_value, is_confident, CdfEntry, CellCdf, Mixture, B_CANDIDATES, B_MIN_SAMPLES,
    B_PRIOR_SAMPLES, B_STATS,
};
use super::descriptor::{descriptor, hashes_by_half, GridParams, GridVertex};
use super::settings::GuideSettings;
use super::table;
use crate::layout::{GUIDE_ENTRY_PROBES, MISS};
use crate::lights::LightSampler;
use crate::prefetch::{prefetch, prefetch_slice};
use crate::rng::pcg_hash;

/// The cell of one vertex: where it learns, and where it samples from (None: fallback only).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CellRef {
    pub learn: Option<u32>,
    pub sample: Option<u32>,
}

pub struct HashGrid {
    pub params: GridParams,
    pub k: usize,
    pub b: f32,
    /// The least b a confident cell may learn, and how many samples per entry make it confident
    /// (`GuideSettings::b_confident`, `confident_samples`).
    pub b_confident: f32,
    pub confident_samples: u32,
    pub max_probe: u32,
    /// Two interleaved halves of the pixels (see [`pixel_half`]) learn separate cells, and each
    /// samples from the other's: the CDF a path samples with is then learned from other pixels'
    /// samples only, so the paths may keep their low-discrepancy numbers. (Those samples were
    /// drawn with this half's cells: a second-order coupling, measured below 0.2% on the street.)
    pub split: bool,
    /// Each cell picks its b among `B_CANDIDATES` by the second moments its samples estimate.
    pub learn_b: bool,
    /// Entries sum squared contributions and q follows their root mean (`--guide-q-rms`).
    pub q_rms: bool,
    /// Per slot, what a lookup claims and checks together (one cache line, not two).
    learning: Vec<LearnSlot>,
    cell_lights: EntryLights,
    /// f32 bits, added to by compare-and-swap as on the GPU.
    cell_weights: Vec<AtomicU32>,
    /// Per entry: the samples that drew its light from the cell, visible or not.
    cell_counts: Vec<AtomicU32>,
    /// Per slot, the snapshot a lookup samples from.
    snapshot: Vec<SnapshotSlot>,
    /// The built CDFs of the cells in use, one after another in slot order (`SnapshotSlot::offset`):
    /// a lookup's CDF lies among a few MiB, not anywhere in k entries for every slot of the table
    /// (64 MiB at 2^16 slots of 128), whose reads missed the cache and the TLB both. (The GPU's
    /// snapshot keeps k entries a slot: its build is an invocation per slot, with no prefix sum.)
    cdf: Vec<CdfEntry>,
    /// Per cell: weight of visible samples that found the cell full (f32 bits).
    cell_dropped: Vec<AtomicU32>,
    /// Per cell, `B_STATS` f32 sums (see `learn_b_stats`).
    b_stats: Vec<AtomicU32>,
    give_ups: AtomicU64,
    full_drops: AtomicU64,
    /// Cells the last build left sampling their CDF: b < 1, or a b its statistics did not choose
    /// (`GUIDE_MIXING_CELLS`). None before the first build.
    mixing_cells: Option<u32>,
    /// Cells the last build let learn b below `b` (`GUIDE_CONFIDENT_CELLS`).
    confident_cells: u32,
}

/// What a slot's build found: whether the cell samples its CDF, and whether it was confident
/// enough to learn a b below `--guide-b` (both counted over the build, as guide_build.comp does).
#[derive(Clone, Copy, Default)]
struct Built {
    mixing: u32,
    confident: u32,
}

impl std::ops::Add for Built {
    type Output = Built;
    fn add(self, other: Built) -> Built {
        Built { mixing: self.mixing + other.mixing, confident: self.confident + other.confident }
    }
}

/// A light's samples from one cell, summed (see `LearnBatch`): `samples` of them, `visible` of
/// those visible, their weights' sum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Summed {
    pub light: u32,
    pub weight: f32,
    pub samples: u32,
    pub visible: u32,
}

/// What a full cell could not take in: visible weight and samples.
#[derive(Default)]
struct Dropped {
    weight: f32,
    visible: u32,
}

/// A slot of the learning table: its verification key (0 = free), the half of the pixels that
/// learns it (0 when not split), and how many of its entries the last build left in light order
/// (learning bisects those: the GPU's `cell_sorted`), and how many entries behind those learning
/// claimed since (the high half of the GPU's word).
#[derive(Default, Zeroable)]
struct LearnSlot {
    key: AtomicU32,
    half: AtomicU32,
    sorted: AtomicU32,
    claimed_since_build: AtomicU32,
}

/// Slots one build task takes at least: most are unclaimed (a key's load), too little work
/// to hand to a core one by one.
const BUILD_SLOTS_PER_TASK: usize = 256;

/// A build task's arrays for one cell at a time, reused from cell to cell.
#[derive(Default)]
struct BuildScratch {
    lights: Vec<u32>,
    weights: Vec<f32>,
    means: Vec<f32>,
    built_lights: Vec<u32>,
    built_q: Vec<f32>,
}

/// A slot of the sampling snapshot: the key it had at the last build, where its CDF's entries
/// start in `HashGrid::cdf` and how many there are (none: the vertex samples the fallback
/// alone), and its fallback probability b, max(b, share of the visible weight it does not hold)
/// or the learned one.
#[derive(Clone, Copy)]
struct SnapshotSlot {
    key: u32,
    offset: u32,
    len: u32,
    b: f32,
}

impl SnapshotSlot {
    fn entries(&self) -> std::ops::Range<usize> {
        self.offset as usize..(self.offset + self.len) as usize
    }
}

/// `n` zeroed atomics. A guide of 2^16 cells of 128 entries is 8M entries per array, and writing
/// every array took a render 66 ms (nearly a third of the wall time of a 4-spp 256² render with
/// 100k lights); zeroed pages from the allocator cost nothing until a cell in use touches them.
fn atomics(n: usize) -> Vec<AtomicU32> {
    bytemuck::zeroed_vec(n)
}

/// Each entry's light, stored as light + 1: a free entry (MISS) is then a zero word, so the array
/// starts as zeroed pages, and stored words still ascend with their lights (a build sorts them,
/// learning bisects them).
struct EntryLights(Vec<AtomicU32>);

impl EntryLights {
    fn new(n: usize) -> Self {
        Self(atomics(n))
    }

    fn get(&self, e: usize) -> u32 {
        self.0[e].load(Ordering::Relaxed).wrapping_sub(1)
    }

    fn set(&self, e: usize, light: u32) {
        self.0[e].store(light.wrapping_add(1), Ordering::Relaxed);
    }

    /// Entry `e` of a build's sorted entries `range` that holds `light`.
    fn find_sorted(&self, range: std::ops::Range<usize>, light: u32) -> Option<usize> {
        let start = range.start;
        let key = light.wrapping_add(1);
        self.0[range].binary_search_by_key(&key, |l| l.load(Ordering::Relaxed)).ok().map(|j| start + j)
    }

    /// Takes free entry `e` for `light`; the light it holds instead when another learner was first.
    fn claim(&self, e: usize, light: u32) -> Result<(), u32> {
        let stored = light.wrapping_add(1);
        self.0[e]
            .compare_exchange(0, stored, Ordering::AcqRel, Ordering::Acquire)
            .map(|_| ())
            .map_err(|l| l.wrapping_sub(1))
    }

    /// Entry `e`'s light as learning reads it, ordered after the claim of the learner that wrote it.
    fn acquire(&self, e: usize) -> u32 {
        self.0[e].load(Ordering::Acquire).wrapping_sub(1)
    }
}

impl HashGrid {
    /// An empty table sized and behaving as `settings` say, over the grid geometry `params`.
    pub fn new(settings: &GuideSettings, params: GridParams) -> Self {
        let GuideSettings {
            table_size, k, b, b_confident, confident_samples, max_probe, split, learn_b, q_rms, ..
        } = *settings;
        let (slots, entries) = (table_size as usize, table_size as usize * k as usize);
        Self {
            params,
            k: k as usize,
            b,
            b_confident,
            confident_samples,
            max_probe,
            split,
            learn_b,
            q_rms,
            learning: bytemuck::zeroed_vec(slots),
            cell_lights: EntryLights::new(entries),
            cell_weights: atomics(entries),
            cell_counts: atomics(entries),
            snapshot: vec![SnapshotSlot { key: 0, offset: 0, len: 0, b }; slots],
            cdf: Vec::new(),
            cell_dropped: atomics(slots),
            b_stats: atomics(slots * B_STATS),
            give_ups: AtomicU64::new(0),
            full_drops: AtomicU64::new(0),
            mixing_cells: None,
            confident_cells: 0,
        }
    }

    /// Finds (claiming it if new) the learning cell of vertex `v` of a path from a pixel of
    /// `half`, jittered by `u`, and the cell it samples from if the snapshot has learned it.
    pub fn lookup(&self, v: &GridVertex, u: [f32; 2], half: u32) -> CellRef {
        let d = descriptor(&self.params, v, u);
        let own = if self.split { half } else { 0 };
        let hashes = hashes_by_half(&d);
        let (_, key) = hashes[own as usize];
        let len = self.learning.len() as u32;
        let learn = self.claim(hashes[own as usize], own);
        let sample = if self.split {
            let (other_hash, other_key) = hashes[1 - own as usize];
            table::find_by(len, |s| self.snapshot[s].key, other_hash, other_key, self.max_probe)
        } else {
            learn.filter(|&s| self.snapshot[s as usize].key == key)
        };
        let sample = sample.filter(|&s| self.snapshot[s as usize].len > 0);
        // The cell's CDF is read next, by a binary search whose loads would wait one after the
        // other: its cache lines asked for at once (all of them: on the street, whose crowded
        // cells' searches read 7 of 16 lines, asking for the first four only kept none of the gain).
        if let Some(s) = sample {
            prefetch_slice(&self.cdf[self.snapshot[s as usize].entries()]);
        }
        CellRef { learn, sample }
    }

    /// The learning cell (claimed if new) of vertex `v`, jittered by `u`, for the pixels of
    /// `half`: where a sample that did not come from a camera path learns (`guide::photons`).
    pub fn learning_cell(&self, v: &GridVertex, u: [f32; 2], half: u32) -> Option<u32> {
        let own = if self.split { half } else { 0 };
        self.claim(hashes_by_half(&descriptor(&self.params, v, u))[own as usize], own)
    }

    /// Finds or claims the learning slot of (slot hash, key) for half `own`; counts a give-up.
    fn claim(&self, (slot_hash, key): (u32, u32), own: u32) -> Option<u32> {
        let len = self.learning.len() as u32;
        let learn = table::insert_by(len, |s| &self.learning[s].key, slot_hash, key, self.max_probe);
        match learn {
            None => {
                self.give_ups.fetch_add(1, Ordering::Relaxed);
            }
            // Written once: stores on every lookup would bounce the line between cores.
            Some(s) if self.learning[s as usize].half.load(Ordering::Relaxed) != own => {
                self.learning[s as usize].half.store(own, Ordering::Relaxed)
            }
            Some(_) => {}
        }
        learn
    }

    /// The learning entries of a cell in use, as (light, summed weight, sample count): in ascending
    /// light order after a build; the weights squared when q follows the root mean square.
    pub fn entries(&self, slot: u32) -> Vec<(u32, f32, u32)> {
        let base = slot as usize * self.k;
        (base..base + self.k)
            .filter(|&e| self.cell_lights.get(e) != MISS)
            .map(|e| {
                let light = self.cell_lights.get(e);
                let weight = f32::from_bits(self.cell_weights[e].load(Ordering::Relaxed));
                (light, weight, self.cell_counts[e].load(Ordering::Relaxed))
            })
            .collect()
    }

    /// The verification key of the learning table's slot `slot` (0: free).
    pub fn key(&self, slot: u32) -> u32 {
        self.learning[slot as usize].key.load(Ordering::Relaxed)
    }

    /// The built (sampling) CDF of a cell.
    pub fn cell(&self, slot: u32) -> CellCdf<'_> {
        CellCdf::packed(&self.cdf[self.snapshot[slot as usize].entries()])
    }

    /// The light-selection pmf at a vertex whose sampling cell is `sample`.
    pub fn mixture<'a>(&'a self, sample: Option<u32>, fallback: &'a dyn LightSampler) -> Mixture<'a> {
        let b = sample.map_or(self.b, |s| self.snapshot[s as usize].b);
        Mixture { cell: sample.map(|s| self.cell(s)), fallback, b }
    }

    /// One sample of `light` from cell `slot`: counts it in the light's entry and adds `weight` (its
    /// contribution given the light, 0 when occluded), inserting the light if it was seen and an
    /// entry is free where it probes (see `learn_cell`).
    pub fn learn(&self, slot: u32, light: u32, weight: f32) {
        let weight = self.learned_weight(weight);
        self.learn_summed(slot, light, weight, 1, (weight > 0.0) as u32);
    }

    /// What an entry sums of a sample's contribution `weight`: itself, or its square when q
    /// follows the root second moment.
    pub fn learned_weight(&self, weight: f32) -> f32 {
        if self.q_rms {
            weight * weight
        } else {
            weight
        }
    }

    /// `samples` samples of `light` from cell `slot` at once (see `LearnBatch`), `visible` of
    /// them visible, with summed `weight`: as that many calls of [`HashGrid::learn`], but a light
    /// not in the cell is brought in with all of its samples when any was visible.
    pub fn learn_summed(&self, slot: u32, light: u32, weight: f32, samples: u32, visible: u32) {
        self.learn_cell(slot, [Summed { light, weight, samples, visible }]);
    }

    /// [`HashGrid::learn_summed`] of several lights of cell `slot`, what the full cell cannot hold
    /// added once. Most samples are of lights the last build sorted in: a binary search of those
    /// finds them, and missing proves them absent there. The lights learned since sit behind them
    /// where linear probing from a hash of the light puts them (`entry_since_build`), as the GPU's
    /// guide_learn places them.
    pub(crate) fn learn_cell(&self, slot: u32, lights: impl IntoIterator<Item = Summed>) {
        let base = slot as usize * self.k;
        let sorted = self.learning[slot as usize].sorted.load(Ordering::Relaxed) as usize;
        let mut dropped = Dropped::default();
        for s in lights {
            // A light not in the cell: only a visible sample brings it in.
            let entry = match self.cell_lights.find_sorted(base..base + sorted, s.light) {
                Some(e) => Some(e - base),
                None => self.entry_since_build(slot as usize, sorted, s.light, s.weight > 0.0),
            };
            match entry {
                Some(j) => {
                    self.cell_counts[base + j].fetch_add(s.samples, Ordering::Relaxed);
                    if s.weight > 0.0 {
                        add_f32(&self.cell_weights[base + j], s.weight);
                    }
                }
                // A full cell (or full where the light probes): what it cannot hold of the
                // visible weight it saw raises its b.
                None if s.weight > 0.0 => {
                    dropped.weight += s.weight;
                    dropped.visible += s.visible;
                }
                None => {}
            }
        }
        if dropped.visible > 0 {
            self.full_drops.fetch_add(dropped.visible as u64, Ordering::Relaxed);
            add_f32(&self.cell_dropped[slot as usize], dropped.weight);
        }
    }

    /// Hints that `learn_cell` of `slot` will run soon: its learning slot, which says how many of
    /// its entries the last build sorted (`prefetch_sorted_entries` reads it). A flush learns cell
    /// after cell, each one's lines elsewhere in the table: asked for a cell or two ahead, their
    /// misses overlap.
    pub(crate) fn prefetch_learning_slot(&self, slot: u32) {
        prefetch(&self.learning[slot as usize]);
    }

    /// Hints that `learn_cell` of `slot` will run soon: the entries the last build sorted, which
    /// its binary searches and additions read (best once `prefetch_learning_slot` has brought the
    /// slot in).
    pub(crate) fn prefetch_sorted_entries(&self, slot: u32) {
        let s = slot as usize;
        let sorted = self.learning[s].sorted.load(Ordering::Relaxed) as usize;
        let r = s * self.k..s * self.k + sorted;
        prefetch_slice(&self.cell_lights.0[r.clone()]);
        prefetch_slice(&self.cell_counts[r.clone()]);
        prefetch_slice(&self.cell_weights[r]);
    }

    /// Hints that `add_b_stats` of `slot` will run soon.
    pub(crate) fn prefetch_b_stats(&self, slot: u32) {
        let s = slot as usize;
        prefetch_slice(&self.b_stats[s * B_STATS..(s + 1) * B_STATS]);
    }

    /// `light`'s entry among those cell `slot` learned since its last build, which fill the
    /// entries from `sorted` on by linear probing from the light's hash, at most
    /// `GUIDE_ENTRY_PROBES` probes (a light scanned all of them when they were appended in
    /// order). A free entry ends the search: taken for the light when `claim` (another learner may
    /// take it first, for this light or another), else the light is not there. Once all of them
    /// are claimed none is looked for until the build sorts them in (as guide_learn: with 100k
    /// lights in view, most samples would probe all 64 to find their light absent).
    fn entry_since_build(&self, slot: usize, sorted: usize, light: u32, claim: bool) -> Option<usize> {
        let (base, claimed) = (slot * self.k, &self.learning[slot].claimed_since_build);
        // At least 1: a build leaves a full cell one free entry.
        let region = self.k - sorted;
        if claimed.load(Ordering::Relaxed) as usize >= region {
            return None;
        }
        let mut j = sorted + pcg_hash(light) as usize % region;
        for _ in 0..region.min(GUIDE_ENTRY_PROBES as usize) {
            match self.cell_lights.acquire(base + j) {
                l if l == light => return Some(j),
                MISS if !claim => return None,
                MISS => match self.cell_lights.claim(base + j, light) {
                    Ok(()) => {
                        claimed.fetch_add(1, Ordering::Relaxed);
                        return Some(j);
                    }
                    Err(l) if l == light => return Some(j),
                    Err(_) => {}
                },
                _ => {}
            }
            j = if j + 1 == self.k { sorted } else { j + 1 };
        }
        None
    }

    /// Adds one light sample of the learning cell `slot` to its b statistics: `phi` its learning
    /// weight (0 when occluded), `fb` and `q` the sampled light's fallback pmf and q divided by
    /// the pmf it was drawn with.
    pub fn learn_b_stats(&self, slot: u32, phi: f32, fb: f32, q: f32) {
        let mut sums = [0.0; B_STATS];
        if phi > 0.0 {
            for (sum, &b) in sums.iter_mut().zip(&B_CANDIDATES) {
                *sum = b_moment(phi, fb, q, b);
            }
        }
        sums[B_CANDIDATES.len()] = 1.0;
        self.add_b_stats(slot, &sums);
    }

    /// Adds summed b statistics (as `learn_b_stats` adds one sample's) to cell `slot`.
    pub fn add_b_stats(&self, slot: u32, sums: &[f32; B_STATS]) {
        let stats = &self.b_stats[slot as usize * B_STATS..(slot as usize + 1) * B_STATS];
        // Adding 0 changes nothing and would cost a locked instruction.
        for (sum, &v) in stats.iter().zip(sums).filter(|(_, &v)| v != 0.0) {
            add_f32(sum, v);
        }
    }

    /// Between iterations (as `guide_build.comp`): snapshot keys, normalize and prefix-sum every
    /// cell, and free the weakest entry of each full cell. The slots build on all cores: each
    /// one's entries, statistics and snapshot are its own (the street's 64-spp render spent 0.4 s
    /// of its 5 s here on one core while the other waited).
    pub fn build(&mut self) {
        let prior = self.b_prior();
        let (mut snapshot, mut cdf) = (std::mem::take(&mut self.snapshot), std::mem::take(&mut self.cdf));
        let this = &*self;
        // First every cell's used entries packed and sorted: their count is its CDF's size.
        let used: Vec<u32> = (0..snapshot.len())
            .into_par_iter()
            .with_min_len(BUILD_SLOTS_PER_TASK)
            .map(|s| if this.learning[s].key.load(Ordering::Relaxed) != 0 { this.sort_entries(s) as u32 } else { 0 })
            .collect();
        let mut offset = 0;
        for (slot, &u) in snapshot.iter_mut().zip(&used) {
            slot.offset = offset;
            offset += u;
        }
        cdf.clear();
        cdf.resize(offset as usize, CdfEntry::default());
        // Each task's slots build into their own stretch of the CDFs.
        let mut rest = &mut cdf[..];
        let stretches: Vec<&mut [CdfEntry]> = used
            .chunks(BUILD_SLOTS_PER_TASK)
            .map(|task| {
                let (stretch, after) = std::mem::take(&mut rest).split_at_mut(task.iter().sum::<u32>() as usize);
                rest = after;
                stretch
            })
            .collect();
        let tasks =
            snapshot.par_chunks_mut(BUILD_SLOTS_PER_TASK).zip(used.par_chunks(BUILD_SLOTS_PER_TASK)).zip(stretches);
        let built = tasks
            .enumerate()
            .map_init(BuildScratch::default, |scratch, (task, ((slots, used), mut stretch))| {
                let mut built = Built::default();
                for (i, (slot, &u)) in slots.iter_mut().zip(used).enumerate() {
                    let (entries, after) = std::mem::take(&mut stretch).split_at_mut(u as usize);
                    stretch = after;
                    built = built + this.build_slot(task * BUILD_SLOTS_PER_TASK + i, slot, entries, &prior, scratch);
                }
                built
            })
            .reduce(Built::default, |a, b| a + b);
        (self.snapshot, self.cdf) = (snapshot, cdf);
        self.mixing_cells = Some(built.mixing);
        self.confident_cells = built.confident;
    }

    /// Each half's b statistics over all its cells, scaled to `B_PRIOR_SAMPLES`: the prior of a
    /// cell with few samples. (Only when learning b: guide_prior.comp runs only then. A slot
    /// never claimed has learned nothing: skipping it adds no zeros.)
    fn b_prior(&self) -> [[f32; B_STATS]; 2] {
        let mut prior = [[0f32; B_STATS]; 2];
        let claimed = |s: &usize| self.learning[*s].key.load(Ordering::Relaxed) != 0;
        for s in (0..self.learning.len()).filter(|_| self.learn_b).filter(claimed) {
            let half = self.learning[s].half.load(Ordering::Relaxed) as usize;
            for (p, v) in prior[half].iter_mut().zip(self.b_stats_of(s)) {
                *p += v;
            }
        }
        for p in prior.iter_mut() {
            let count = p[B_STATS - 1];
            if count > 0.0 {
                let scale = B_PRIOR_SAMPLES / count;
                p.iter_mut().for_each(|v| *v *= scale);
            }
        }
        prior
    }

    fn b_stats_of(&self, s: usize) -> [f32; B_STATS] {
        std::array::from_fn(|j| f32::from_bits(self.b_stats[s * B_STATS + j].load(Ordering::Relaxed)))
    }

    /// `build` of slot `s`, whose snapshot is `slot`, whose entries `sort_entries` packed (as many
    /// as `entries`, which its CDF is built into). Whether the cell samples its CDF (its b is not
    /// a chosen 1), and whether it was confident.
    fn build_slot(
        &self,
        s: usize,
        slot: &mut SnapshotSlot,
        entries: &mut [CdfEntry],
        prior: &[[f32; B_STATS]; 2],
        scratch: &mut BuildScratch,
    ) -> Built {
        let k = self.k;
        slot.key = self.learning[s].key.load(Ordering::Relaxed);
        // An unclaimed slot has never had entries: its built CDF is still the empty one.
        if slot.key == 0 {
            slot.len = 0;
            return Built::default();
        }
        // Only the used entries: a cell of 128 that holds 20 lights costs 20 beyond the pass that
        // packs them.
        let used = entries.len();
        let r = s * k..s * k + used;
        let BuildScratch { lights, weights, means, built_lights, built_q } = scratch;
        lights.clear();
        lights.extend(r.clone().map(|e| self.cell_lights.get(e)));
        weights.clear();
        weights.extend(self.cell_weights[r.clone()].iter().map(|a| f32::from_bits(a.load(Ordering::Relaxed))));
        means.clear();
        means.extend(
            weights
                .iter()
                .zip(&self.cell_counts[r.clone()])
                .map(|(&w, c)| entry_value(w, c.load(Ordering::Relaxed), self.q_rms)),
        );
        built_lights.clear();
        built_lights.resize(used, MISS);
        built_q.clear();
        built_q.resize(used, 0.0);
        build_cell(lights, means, built_lights, built_q);
        for (e, (&light, &cumulative)) in entries.iter_mut().zip(built_lights.iter().zip(built_q.iter())) {
            *e = CdfEntry { light, cumulative };
        }
        slot.len = built_lights.iter().take_while(|&&l| l != MISS).count() as u32;
        // The share of the visible weight the entries hold sets how much the cell trusts them.
        let total: f32 =
            lights.iter().zip(weights.iter()).filter(|(&l, &w)| l != MISS && w > 0.0).map(|(_, &w)| w).sum();
        let dropped = f32::from_bits(self.cell_dropped[s].load(Ordering::Relaxed)).max(0.0);
        let held = if total > 0.0 { total / (total + dropped) } else { 0.0 };
        let half = self.learning[s].half.load(Ordering::Relaxed) as usize;
        let mut stats = self.b_stats_of(s);
        stats.iter_mut().zip(&prior[half]).for_each(|(c, p)| *c += p);
        let counts = self.cell_counts[r.clone()].iter().map(|c| c.load(Ordering::Relaxed));
        let confident = is_confident(counts, self.confident_samples);
        let learned_b = best_b(&stats, if confident { self.b_confident } else { self.b }).filter(|_| self.learn_b);
        slot.b = learned_b.unwrap_or(self.b.max(1.0 - held));
        if used == k {
            // Evict the first of the smallest means (as guide_build) by moving the entries
            // after it down by one: the entries stay packed and in light order.
            let weakest = (0..k).fold(0, |w, j| if means[j] < means[w] { j } else { w });
            for j in s * k + weakest..s * k + k - 1 {
                for array in [&self.cell_lights.0, &self.cell_weights, &self.cell_counts] {
                    array[j].store(array[j + 1].load(Ordering::Relaxed), Ordering::Relaxed);
                }
            }
            let last = s * k + k - 1;
            self.cell_lights.set(last, MISS);
            self.cell_weights[last].store(0, Ordering::Relaxed);
            self.cell_counts[last].store(0, Ordering::Relaxed);
        }
        // What learning may search by bisection until the next build (learn_cell), and none
        // claimed behind it since.
        self.learning[s].sorted.store(used.min(k - 1) as u32, Ordering::Relaxed);
        self.learning[s].claimed_since_build.store(0, Ordering::Relaxed);
        // Counted where the choice was made (as guide_build.comp: learning b, enough samples).
        let chose = self.learn_b && stats[B_STATS - 1] >= B_MIN_SAMPLES;
        Built { mixing: (learned_b != Some(1.0)) as u32, confident: (chose && confident) as u32 }
    }

    /// Whether the next sample renders with the fallback alone (`guide_stepped_aside` in
    /// guide.glsl): cells learn their b, the settings let the guide step aside, and the last build
    /// found every cell choosing b = 1 by its statistics. Where every cell has b = 1 the mixture
    /// samples exactly what the fallback does, so only the guide's cost goes.
    pub fn steps_aside(&self, settings: &GuideSettings) -> bool {
        self.learn_b && settings.step_aside && self.mixing_cells == Some(0)
    }

    /// Packs cell `s`'s used entries and puts them in ascending light order, as guide_build does:
    /// the last build's sorted ones stay first; the lights learned since, scattered behind them by
    /// learning's probes, move down behind them, then into place by insertion (a pass over the
    /// sorted ones). The built CDF then lists its lights in order. Returns how many entries are
    /// used.
    fn sort_entries(&self, s: usize) -> usize {
        let r = s * self.k..(s + 1) * self.k;
        let (lights, weights, counts) =
            (&self.cell_lights.0[r.clone()], &self.cell_weights[r.clone()], &self.cell_counts[r]);
        // Stored words: 0 is a free entry, and they ascend as their lights do.
        let sorted = self.learning[s].sorted.load(Ordering::Relaxed) as usize;
        // Every entry behind the sorted ones that is not free was claimed since the last build,
        // and counted: the scan stops at the last of them instead of reading the free ones after
        // it (a cell of 20 lights in 128 entries had read seven cache lines of zeros).
        let mut unseen = self.learning[s].claimed_since_build.load(Ordering::Relaxed);
        let mut used = sorted;
        for j in sorted..self.k {
            if unseen == 0 {
                break;
            }
            if lights[j].load(Ordering::Relaxed) == 0 {
                continue;
            }
            unseen -= 1;
            if j != used {
                for array in [lights, weights, counts] {
                    array[used].store(array[j].swap(0, Ordering::Relaxed), Ordering::Relaxed);
                }
            }
            used += 1;
        }
        for j in 1..used {
            let l = lights[j].load(Ordering::Relaxed);
            if lights[j - 1].load(Ordering::Relaxed) < l {
                continue;
            }
            let (w, c) = (weights[j].load(Ordering::Relaxed), counts[j].load(Ordering::Relaxed));
            let mut i = j;
            while i > 0 && lights[i - 1].load(Ordering::Relaxed) > l {
                for array in [lights, weights, counts] {
                    array[i].store(array[i - 1].load(Ordering::Relaxed), Ordering::Relaxed);
                }
                i -= 1;
            }
            lights[i].store(l, Ordering::Relaxed);
            weights[i].store(w, Ordering::Relaxed);
            counts[i].store(c, Ordering::Relaxed);
        }
        used
    }

    pub fn give_ups(&self) -> u64 {
        self.give_ups.load(Ordering::Relaxed)
    }

    pub fn full_drops(&self) -> u64 {
        self.full_drops.load(Ordering::Relaxed)
    }

    /// Cells the last build let learn b below `--guide-b` (`GuideSettings::confident_samples`).
    pub fn confident_cells(&self) -> u32 {
        self.confident_cells
    }

    /// The fallback probability averaged over the cells in use.
    pub fn mean_b(&self) -> f64 {
        let (sum, n) = self
            .learning
            .iter()
            .zip(&self.snapshot)
            .filter(|(slot, _)| slot.key.load(Ordering::Relaxed) != 0)
            .fold((0.0, 0u64), |(s, n), (_, snap)| (s + snap.b as f64, n + 1));
        if n > 0 {
            sum / n as f64
        } else {
            0.0
        }
    }

    /// Cells in use.
    pub fn cells(&self) -> u64 {
        self.learning.iter().filter(|slot| slot.key.load(Ordering::Relaxed) != 0).count() as u64
    }

    pub fn table_size(&self) -> usize {
        self.learning.len()
    }
}

/// Which half of the pixels pixel `index` of an image `width` wide is in: a checkerboard, so that
/// both halves are in every cell. Twin: `pixel_half` in guide.glsl.
pub fn pixel_half(index: u32, width: u32) -> u32 {
    (index % width + index / width) & 1
}

/// Adds to an f32 kept as bits, by compare-and-swap as the GPU does (`atomic_add_float` in atomic_float.glsl).
fn add_f32(a: &AtomicU32, v: f32) {
    let _ = a.fetch_update(Ordering::AcqRel, Ordering::Acquire, |bits| Some((f32::from_bits(bits) + v).to_bits()));
}
