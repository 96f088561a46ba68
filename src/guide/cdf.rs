//! The partial CDF of one cell (slide 6): k light references with probabilities q_i, mixed with a
//! fallback sampler that keeps every light's probability at least b · p_fb(i):
//!
//!   p_i = (1 − b) q_i + b p_fb(i)  for i in the cell,   b p_fb(i)  otherwise.
//!
//! Twin of the GLSL in `glsl/guide/guide.glsl`.

use std::borrow::Cow;

use crate::layout::MISS;
use crate::lights::{LightChoice, LightSampler, ShadingPoint, ONE_MINUS_EPSILON};

/// One entry of a built cell: its light beside the cumulative Q_j up to it (a sample reads both:
/// apart, they were two cache misses into two arrays of 16 MiB).
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Zeroable)]
pub struct CdfEntry {
    pub light: u32,
    pub cumulative: f32,
}

impl Default for CdfEntry {
    fn default() -> Self {
        Self { light: MISS, cumulative: 0.0 }
    }
}

/// A built cell's used entries in ascending light order, Q non-decreasing, the last 1: a light's
/// q is a binary search away, not a scan of the cell (a crowded cell's scan was a fifth of
/// lavapipe's guided shade pass).
#[derive(Clone, Debug)]
pub struct CellCdf<'a> {
    entries: Cow<'a, [CdfEntry]>,
}

impl CellCdf<'static> {
    /// A cell as `build_cell` writes it: the used entries first, then MISS (those are cut off).
    pub fn new(lights: &[u32], cumulative: &[f32]) -> Self {
        let entries: Vec<CdfEntry> = lights
            .iter()
            .zip(cumulative)
            .take_while(|(&l, _)| l != MISS)
            .map(|(&light, &cumulative)| CdfEntry { light, cumulative })
            .collect();
        assert!(entries.windows(2).all(|w| w[0].light < w[1].light), "a built cell's lights ascend");
        Self { entries: Cow::Owned(entries) }
    }
}

impl<'a> CellCdf<'a> {
    /// The used entries of a built cell, as the grid keeps them.
    pub fn packed(entries: &'a [CdfEntry]) -> Self {
        Self { entries: Cow::Borrowed(entries) }
    }
}

impl CellCdf<'_> {
    /// No entries: the cell has learned nothing (sampling is the fallback alone).
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The lights of the used entries, in entry order.
    pub fn lights(&self) -> impl Iterator<Item = u32> + '_ {
        self.entries.iter().map(|e| e.light)
    }

    /// Number of used entries.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// q of `light` in this cell, 0 when absent (a binary search: the lights ascend, each once).
    pub fn q(&self, light: u32) -> f32 {
        let e = &self.entries;
        match e.binary_search_by_key(&light, |x| x.light) {
            Ok(j) => e[j].cumulative - if j == 0 { 0.0 } else { e[j - 1].cumulative },
            Err(_) => 0.0,
        }
    }

    /// The light of the entry whose interval [Q_{j-1}, Q_j) holds u (binary search).
    pub fn pick(&self, u: f32) -> u32 {
        self.pick_with_q(u).0
    }

    /// [`CellCdf::pick`] with the picked light's q, read off the entry found (what `q` would find
    /// again by a second search). The GPU searches all k entries, its free ones at Q = 1: it
    /// stops where this search over the used ones does (guided_sample).
    pub fn pick_with_q(&self, u: f32) -> (u32, f32) {
        let e = &self.entries;
        let (mut lo, mut hi) = (0usize, e.len() - 1);
        while lo < hi {
            let mid = (lo + hi) / 2;
            if u < e[mid].cumulative {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        (e[lo].light, e[lo].cumulative - if lo == 0 { 0.0 } else { e[lo - 1].cumulative })
    }
}

/// What a light sample teaches its cell if its shadow ray gets through: cos · L / p(x), the
/// light's contribution given that it was drawn (`pdf` the point's solid-angle pdf), or with
/// `bsdf` (`--guide-bsdf`, the default) f · cos · L / p(x). Twin: `guide_learn_weight`.
pub fn learn_weight(f: glam::Vec3, li: glam::Vec3, cos: f32, pdf: f32, bsdf: bool) -> f32 {
    let seen = if bsdf { f * li } else { li };
    cos * crate::bsdf::luminance(seen) / pdf
}

/// An entry's mean weight, weight / count: what its q follows (through `entry_value`). The mean rather
/// than the sum Σ c / (p(x)·P(light)): a sum's rare terms with a small P(light) make it noisy
/// (measured on the maze: 5% more error at 16 spp). Twin: `guide_entry_mean`.
pub fn entry_mean(weight: f32, count: u32) -> f32 {
    if count > 0 && weight > 0.0 {
        weight / count as f32
    } else {
        0.0
    }
}

/// What an entry's q is proportional to: its mean contribution, or with `rms` (whose entries sum
/// squared contributions, `--guide-q-rms`) the root of their mean — the selection probabilities
/// that minimise a one-sample estimator's variance are proportional to each light's root second
/// moment (Rath et al. 2020 make the same argument for directions). Twin: `guide_entry_value`.
pub fn entry_value(weight: f32, count: u32, rms: bool) -> f32 {
    let m = entry_mean(weight, count);
    if rms {
        m.sqrt()
    } else {
        m
    }
}

/// Builds cell `lights`/`weights` into (lights, cumulative) with q_i = w_i / Σw (Σ in entry
/// order): used entries first, in ascending light order (learning inserts each light once), Q
/// summed in that order; the free entries after them (MISS, Q = 1), as guide_build leaves them.
/// Returns false when the cell has no weight.
pub fn build_cell(lights: &[u32], weights: &[f32], out_lights: &mut [u32], out_cumulative: &mut [f32]) -> bool {
    let total: f32 = lights.iter().zip(weights).filter(|(&l, _)| l != MISS).map(|(_, &w)| w.max(0.0)).sum();
    out_lights.fill(MISS);
    out_cumulative.fill(1.0);
    // Written so that NaN totals and weights count as empty.
    if total.is_nan() || total <= 0.0 || !total.is_finite() {
        return false;
    }
    // q by insertion into light order, as guide_build.comp does it, then the running sum.
    let mut n = 0;
    for (&l, &w) in lights.iter().zip(weights) {
        if l == MISS || w.is_nan() || w <= 0.0 {
            continue;
        }
        let mut i = n;
        while i > 0 && out_lights[i - 1] > l {
            out_lights[i] = out_lights[i - 1];
            out_cumulative[i] = out_cumulative[i - 1];
            i -= 1;
        }
        out_lights[i] = l;
        out_cumulative[i] = w / total;
        n += 1;
    }
    let mut acc = 0.0f32;
    for c in &mut out_cumulative[..n] {
        acc += *c;
        *c = acc;
    }
    out_cumulative[n - 1] = 1.0;
    true
}

/// The mixture of a cell's partial CDF with a fallback sampler.
#[derive(Clone)]
pub struct Mixture<'a> {
    pub cell: Option<CellCdf<'a>>,
    pub fallback: &'a dyn LightSampler,
    /// Fallback probability b ∈ (0, 1].
    pub b: f32,
}

impl Mixture<'_> {
    fn learned(&self) -> Option<&CellCdf<'_>> {
        self.cell.as_ref().filter(|c| !c.is_empty())
    }

    fn choose_mixed(&self, ctx: &ShadingPoint, u: f32) -> Option<LightChoice> {
        let Some(cell) = self.learned() else {
            return self.fallback.sample(ctx, u).map(|(light, pmf)| LightChoice { light, pmf, parts: None });
        };
        let (light, fb, q) = if u < 1.0 - self.b {
            let (light, q) = cell.pick_with_q((u / (1.0 - self.b)).min(ONE_MINUS_EPSILON));
            (light, self.fallback.pmf(ctx, light), q)
        } else {
            // The fallback's sample carries its pmf: no second traversal of the hierarchy.
            let (light, fb) = self.fallback.sample(ctx, ((u - (1.0 - self.b)) / self.b).min(ONE_MINUS_EPSILON))?;
            (light, fb, cell.q(light))
        };
        Some(LightChoice { light, pmf: (1.0 - self.b) * q + self.b * fb, parts: Some((fb, q)) })
    }
}

impl LightSampler for Mixture<'_> {
    fn sample(&self, ctx: &ShadingPoint, u: f32) -> Option<(u32, f32)> {
        self.choose_mixed(ctx, u).map(|c| (c.light, c.pmf))
    }

    fn pmf(&self, ctx: &ShadingPoint, light: u32) -> f32 {
        let fb = self.fallback.pmf(ctx, light);
        match self.learned() {
            Some(cell) => (1.0 - self.b) * cell.q(light) + self.b * fb,
            None => fb,
        }
    }

    fn light_count(&self) -> u32 {
        self.fallback.light_count()
    }

    fn choose(&self, ctx: &ShadingPoint, u: f32) -> Option<LightChoice> {
        self.choose_mixed(ctx, u)
    }

    /// A cell that has learned nothing samples the fallback alone: all of its samples at once.
    fn choose_many(&self, ctx: &ShadingPoint, us: &[f32], out: &mut [Option<LightChoice>]) {
        if self.learned().is_some() {
            for (o, &u) in out.iter_mut().zip(us) {
                *o = self.choose_mixed(ctx, u);
            }
            return;
        }
        self.fallback.choose_many(ctx, us, out);
    }
}

/// The fallback probabilities a cell chooses among when it learns its b (twin: `GUIDE_B_CANDIDATES`
/// in layout.glsl, compared by tests/guide.rs).
pub const B_CANDIDATES: [f32; 8] = [0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.85, 1.0];

/// Per cell: one second-moment sum per candidate, then the number of samples.
pub const B_STATS: usize = B_CANDIDATES.len() + 1;

/// What a cell's statistics start from: its half's statistics over all cells, scaled to this
/// many samples, so a cell with few samples leans on what the whole image learned.
pub const B_PRIOR_SAMPLES: f32 = 256.0;

/// Fewer samples than this (its half's prior included) and a cell keeps the configured b.
pub const B_MIN_SAMPLES: f32 = 32.0;

/// Each entry's sample count counts toward a cell's confidence up to this many (so that the sum
/// over 256 entries fits 32 bits on the GPU; twin: `GUIDE_CONFIDENT_COUNT_CAP`).
pub const CONFIDENT_COUNT_CAP: u32 = 1 << 23;

/// Whether a cell whose used entries have sample counts `counts` is confident: its entries have
/// seen at least `per_entry` samples each on average (each count capped at
/// `CONFIDENT_COUNT_CAP`), so that its b statistics are trusted below `--guide-b`. An empty cell
/// is not. Twin: guide_build.comp.
pub fn is_confident(counts: impl ExactSizeIterator<Item = u32>, per_entry: u32) -> bool {
    let used = counts.len() as u32;
    let seen: u32 = counts.map(|c| c.min(CONFIDENT_COUNT_CAP)).sum();
    used > 0 && seen >= per_entry * used
}

/// b = 1, the fallback alone, keeps the sample pattern's stratification of the light choice across
/// a pixel's samples, which a mixture breaks (the fallback's draws no longer land where its pmf
/// puts the integrand's mass) and which second moments estimated as for independent samples do
/// not see: its estimate is weighed at this factor, so a mixture must look 20% better to be chosen.
/// Measured on the CPU twin, relMSE means over seeds 0–1 against 1.0: the terrain's direct light
/// 1.86× lower at 16 spp and 2.24× at 64 (64 lights every point sees; there the hierarchy with
/// Sobol' numbers has a ninth of its error with independent ones), textured 1.02–1.04×, the maze,
/// street, glossy hall and punctual scene within 2%; 0.6 costs the punctual scene 3.5%.
pub const B_STRATIFIED_EDGE: f32 = 0.8;

/// What one light sample adds to the second-moment sum of candidate b′, given the sampled light's
/// fallback pmf and q as shares `fb`, `q` of the pmf it was drawn with and its learning weight
/// Φ = c / p: with c the sample's (visible) contribution, E_p[c² / (p_b′ · p)] = E_{p_b′}[(c / p_b′)²]
/// is the second moment one would have had with b′ (MIS one-sample reweighting).
pub fn b_moment(phi: f32, fb: f32, q: f32, b: f32) -> f32 {
    let share = b * fb + (1.0 - b) * q;
    if share > 0.0 {
        phi * phi / share
    } else {
        f32::INFINITY
    }
}

/// The candidate b of at least `floor` with the smallest estimated second moment (b = 1's
/// weighed by `B_STRATIFIED_EDGE`), or None with
/// too few samples. The floor (`--guide-b`) guards against rare bright samples a cell has not seen
/// yet: below it, an estimate from a few hundred samples picks too small a b too often.
pub fn best_b(stats: &[f32], floor: f32) -> Option<f32> {
    let (sums, count) = stats.split_at(B_CANDIDATES.len());
    if count[0].is_nan() || count[0] < B_MIN_SAMPLES {
        return None;
    }
    let moment = |j: usize| if B_CANDIDATES[j] == 1.0 { sums[j] * B_STRATIFIED_EDGE } else { sums[j] };
    let best = (0..B_CANDIDATES.len())
        .filter(|&j| B_CANDIDATES[j] >= floor)
        .min_by(|&a, &b| moment(a).total_cmp(&moment(b)))?;
    sums[best].is_finite().then_some(B_CANDIDATES[best])
}
