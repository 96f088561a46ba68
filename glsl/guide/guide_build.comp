// Between iterations: turns every cell's learned weights into normalized q and the cumulative Q
// (the sampling snapshot), copies the keys, and frees the weakest entry of a full cell so that
// new lights can enter (it keeps b · p_fb through the fallback). Twin: src/guide/cdf.rs.
#version 460
#extension GL_GOOGLE_include_directive : require

#include "render/pt_common.glsl"
#include "guide/guide.glsl"

layout(buffer_reference, std430, buffer_reference_align = 4) buffer GuideFloatsRW { float f[]; };

// Packs the cell's used entries at `base` and puts them in ascending light order: the first
// `sorted` are the last build's, in order; the lights learned since, scattered behind them by
// guide_learn's probes, move down behind them, then into place by insertion (a pass over the
// sorted ones, which stay). Returns how many are used. Twin: HashGrid::sort_entries.
uint sort_entries(GuideUints lights, GuideFloatsRW weights, GuideUints counts, uint base, uint k, uint sorted) {
    uint used = sorted;
    for (uint j = sorted; j < k; ++j) {
        uint l = lights.u[base + j];
        if (l == MISS) continue;
        if (j != used) {
            lights.u[base + used] = l;
            weights.f[base + used] = weights.f[base + j];
            counts.u[base + used] = counts.u[base + j];
            lights.u[base + j] = MISS;
            weights.f[base + j] = 0.0;
            counts.u[base + j] = 0u;
        }
        used += 1u;
    }
    for (uint j = 1u; j < used; ++j) {
        uint l = lights.u[base + j];
        if (lights.u[base + j - 1u] < l) continue;
        float w = weights.f[base + j];
        uint c = counts.u[base + j];
        uint i = j;
        while (i > 0u && lights.u[base + i - 1u] > l) {
            lights.u[base + i] = lights.u[base + i - 1u];
            weights.f[base + i] = weights.f[base + i - 1u];
            counts.u[base + i] = counts.u[base + i - 1u];
            i -= 1u;
        }
        lights.u[base + i] = l;
        weights.f[base + i] = w;
        counts.u[base + i] = c;
    }
    return used;
}

void main() {
    GuideRefs gr = g.guide;
    GuideUints claimed = GuideUints(gr.claimed);
    uint listed = flat_invocation();
    if (listed >= claimed.u[3]) return;
    // Stepped aside: nothing was learned, the snapshot stays as it is.
    if (GuideUints(gr.counters).u[GUIDE_STEPPED_ASIDE] != 0u) return;
    uint s = claimed.u[4u + listed];
    GuideUints keys = GuideUints(gr.keys);
    GuideUints cdf_keys = GuideUints(gr.cdf_keys);
    GuideUints lights = GuideUints(gr.cell_lights);
    GuideFloatsRW weights = GuideFloatsRW(gr.cell_weights);
    GuideUints counts = GuideUints(gr.cell_counts);
    GuideUints out_lights = GuideUints(gr.cdf_lights);
    GuideFloatsRW out_cum = GuideFloatsRW(gr.cdf_values);
    uint base = s * gr.k;
    // Only claimed cells (an unclaimed slot has never had entries: its built CDF, key 0 and no
    // lights, is still the one it started as).
    cdf_keys.u[s] = keys.u[s];
    // Past the packing (which reads the entries behind the sorted ones), only the used entries: a
    // cell of 128 that holds 20 lights costs 20 steps, not 128.
    uint used = sort_entries(lights, weights, counts, base, gr.k, GuideUints(gr.cell_sorted).u[s] & GUIDE_SORTED_MASK);
    float total = 0.0;       // Σ of the entries' values: q_j = value_j / total
    float seen = 0.0;        // Σ of their weights: against the dropped weight
    float weakest_mean = 0.0;
    uint weakest = MISS;
    uint sampled = 0u;       // Σ of the entries' counts, each capped: the cell's confidence
    for (uint j = 0u; j < used; ++j) {
        float w = weights.f[base + j];
        uint c = counts.u[base + j];
        sampled += min(c, GUIDE_CONFIDENT_COUNT_CAP);
        float m = guide_entry_value(gr, w, c);
        if (w > 0.0) seen += w;
        if (m > 0.0) total += m;
        if (weakest == MISS || m < weakest_mean) {
            weakest = j;
            weakest_mean = m;
        }
    }
    uint n = 0u;
    if (total > 0.0 && !isinf(total)) {
        // In entry order, which sort_entries made the lights' (guide_q's binary search).
        float acc = 0.0;
        for (uint j = 0u; j < used; ++j) {
            float m = guide_entry_value(gr, weights.f[base + j], counts.u[base + j]);
            if (!(m > 0.0)) continue;
            acc += m / total;
            out_lights.u[base + n] = lights.u[base + j];
            out_cum.f[base + n] = acc;
            n += 1u;
        }
        out_cum.f[base + n - 1u] = 1.0;
    }
    // Free the rest up to where the last build's entries ended: a free entry is (MISS, Q = 1), so
    // the light searches stop at the first one and guided_sample's search of Q over all k entries
    // at the last used one (the arrays start all free, PathTracer's GuideBuffers::new).
    for (uint j = n; j < gr.k && out_lights.u[base + j] != MISS; ++j) {
        out_lights.u[base + j] = MISS;
        out_cum.f[base + j] = 1.0;
    }
    // The share of the visible weight the entries hold sets how much the cell trusts them.
    float dropped = GuideFloatsRW(gr.cell_dropped).f[s];
    float held = seen > 0.0 ? seen / (seen + max(dropped, 0.0)) : 0.0;
    float b = max(gr.b, 1.0 - held);
    // A cell that has seen enough samples takes the candidate b ≥ --guide-b with the least second
    // moment, b = 1's weighed by GUIDE_B_STRATIFIED_EDGE (twin: guide::cdf::best_b); the candidate
    // b ≥ b_confident where its entries have seen confident_samples samples each on average
    // (guide::cdf::is_confident).
    // Its statistics start from its half's over all cells (guide_prior.comp), scaled to
    // GUIDE_B_PRIOR_SAMPLES samples.
    GuideFloatsRW stats = GuideFloatsRW(gr.b_stats);
    GuideFloatsRW prior = GuideFloatsRW(gr.b_prior);
    uint sb = s * GUIDE_B_STATS;
    uint pb = GuideUints(gr.cell_half).u[s] * GUIDE_B_STATS;
    float prior_count = prior.f[pb + GUIDE_B_CANDIDATE_COUNT];
    float scale = prior_count > 0.0 ? GUIDE_B_PRIOR_SAMPLES / prior_count : 0.0;
    float count = stats.f[sb + GUIDE_B_CANDIDATE_COUNT] + prior_count * scale;
    bool chose_fallback = false;  // b = 1 chosen by the statistics (guide_stepped_aside)
    if ((gr.flags & GUIDE_LEARN_B) != 0u && count >= GUIDE_B_MIN_SAMPLES) {
        bool confident = used > 0u && sampled >= gr.confident_samples * used;
        float floor_b = confident ? gr.b_confident : gr.b;
        if (confident) atomicAdd(GuideUints(gr.counters).u[GUIDE_CONFIDENT_CELLS], 1u);
        uint best = MISS;
        float best_moment = 0.0;
        for (uint j = 0u; j < GUIDE_B_CANDIDATE_COUNT; ++j) {
            if (GUIDE_B_CANDIDATES[j] < floor_b) continue;
            float moment = stats.f[sb + j] + prior.f[pb + j] * scale;
            if (GUIDE_B_CANDIDATES[j] == 1.0) moment *= GUIDE_B_STRATIFIED_EDGE;  // keeps the pattern's strata
            if (best == MISS || moment < best_moment) {
                best = j;
                best_moment = moment;
            }
        }
        if (best != MISS && !isinf(best_moment)) {
            b = GUIDE_B_CANDIDATES[best];
            chose_fallback = b == 1.0;
        }
    }
    GuideFloatsRW(gr.cdf_b).f[s] = b;
    if (!chose_fallback) atomicAdd(GuideUints(gr.counters).u[GUIDE_MIXING_CELLS], 1u);
    // Evict the weakest entry of a full cell by moving the ones after it down: the entries stay
    // packed and in light order, and learning has a free entry to probe.
    if (used == gr.k) {
        uint last = base + gr.k - 1u;
        for (uint j = base + weakest; j < last; ++j) {
            lights.u[j] = lights.u[j + 1u];
            weights.f[j] = weights.f[j + 1u];
            counts.u[j] = counts.u[j + 1u];
        }
        lights.u[last] = MISS;
        weights.f[last] = 0.0;
        counts.u[last] = 0u;
        used -= 1u;
    }
    // What learning may search by bisection until the next build (guide_learn), none claimed since.
    GuideUints(gr.cell_sorted).u[s] = used;
}
