// The talk's light sampling (slide 6): per hash-grid cell, a partial CDF over the lights that
// reached it, mixed with the fallback sampler (uniform or hierarchy) with probability b:
//   p_i = (1 - b) q_i + b p_fb(i) for i in the cell, b p_fb(i) otherwise.
// Learning (slide 7): every shadow ray counts a sample of its light in the cell and, when
// unoccluded, adds cos · L / p(x), or its square with GUIDE_Q_RMS; q_i follows each entry's
// mean, or its root. Twin of src/guide/cdf.rs, src/guide/grid.rs and src/render/cpu.rs.
#ifndef GUIDE_GLSL
#define GUIDE_GLSL

#include "atomic_float.glsl"
#include "bsdf.glsl"
#include "layout.glsl"
#include "guide/hash_grid.glsl"
#include "lights/samplers.glsl"
#include "render/features.glsl"

layout(buffer_reference, std430, buffer_reference_align = 4) buffer GuideUints { uint u[]; };
layout(buffer_reference, std430, buffer_reference_align = 4) readonly buffer GuideFloats { float f[]; };

// The sampling snapshot's lights, cumulative values and b per cell: texels where the pass defines
// GUIDE_BINDING (the path tracer's shade pass: its lookups' binary searches are most of the
// guide's loads, and bench-loads has a load through an address at a third of a texel's rate), else
// through their addresses (the guide's own passes, and arrays past the texel limit).
#ifdef GUIDE_BINDING
layout(binding = GUIDE_BINDING) uniform usamplerBuffer guide_cdf_light_texels;
layout(binding = GUIDE_BINDING + 1) uniform usamplerBuffer guide_cdf_value_texels;
layout(binding = GUIDE_BINDING + 2) uniform usamplerBuffer guide_cdf_b_texels;
#define GUIDE_CDF_LIGHT(GR_, I_) texelFetch(guide_cdf_light_texels, int(I_)).x
#define GUIDE_CDF_VALUE(GR_, I_) uintBitsToFloat(texelFetch(guide_cdf_value_texels, int(I_)).x)
#define GUIDE_CDF_B(GR_, I_) uintBitsToFloat(texelFetch(guide_cdf_b_texels, int(I_)).x)
// And the learning arrays every shadow ray searches, counts in and adds to, as storage bindings
// (bench-loads: 3.5× the loads of an address).
layout(std430, binding = GUIDE_BINDING + 3) buffer GuideCellLights { uint guide_cell_lights[]; };
layout(std430, binding = GUIDE_BINDING + 4) buffer GuideCellCounts { uint guide_cell_counts[]; };
#define GUIDE_CELL_LIGHT(GR_, I_) guide_cell_lights[I_]
#define GUIDE_CELL_COUNT(GR_, I_) guide_cell_counts[I_]
// The entries' weights and the cells' b statistics, which they add to (atomic_float.glsl).
#ifdef ATOMIC_FLOAT
layout(std430, binding = GUIDE_BINDING + 5) buffer GuideCellWeights { float guide_cell_weights[]; };
layout(std430, binding = GUIDE_BINDING + 6) buffer GuideBStats { float guide_b_stats[]; };
#else
layout(std430, binding = GUIDE_BINDING + 5) buffer GuideCellWeights { uint guide_cell_weights[]; };
layout(std430, binding = GUIDE_BINDING + 6) buffer GuideBStats { uint guide_b_stats[]; };
#endif
ATOMIC_ADD_FLOAT_AT(guide_add_weight_at, guide_cell_weights)
ATOMIC_ADD_FLOAT_AT(guide_add_b_stat_at, guide_b_stats)
#define GUIDE_ADD_WEIGHT(GR_, I_, V_) guide_count_loss(GR_, guide_add_weight_at(I_, V_))
#define GUIDE_ADD_B_STAT(GR_, I_, V_) guide_count_loss(GR_, guide_add_b_stat_at(I_, V_))
// The rest the lookup and learning touch at every vertex and shadow ray — the table's keys, the
// snapshot's, the counters, each cell's half, sorted count and dropped weight, the list of claimed
// cells — as storage bindings too: through its address, each of them cost every invocation a
// loop over the lanes that loads the address out of the globals first (a maze render's guided
// shade pass spent 2.8% of its samples in six such loops, the shadow pass 1% in two). Only the
// path tracer's passes read them so: the guide's own passes bind the same table whichever variant
// of those renders, and an address variant's leaves these bindings on a placeholder.
layout(std430, binding = GUIDE_BINDING + 7) buffer GuideKeys { uint guide_keys[]; };
layout(std430, binding = GUIDE_BINDING + 8) readonly buffer GuideCdfKeys { uint guide_cdf_keys[]; };
layout(std430, binding = GUIDE_BINDING + 9) buffer GuideCounters { uint guide_counters[]; };
layout(std430, binding = GUIDE_BINDING + 10) buffer GuideCellHalf { uint guide_cell_half[]; };
layout(std430, binding = GUIDE_BINDING + 11) buffer GuideClaimed { uint guide_claimed[]; };
layout(std430, binding = GUIDE_BINDING + 12) buffer GuideCellSorted { uint guide_cell_sorted[]; };
#ifdef ATOMIC_FLOAT
layout(std430, binding = GUIDE_BINDING + 13) buffer GuideCellDropped { float guide_cell_dropped[]; };
#else
layout(std430, binding = GUIDE_BINDING + 13) buffer GuideCellDropped { uint guide_cell_dropped[]; };
#endif
ATOMIC_ADD_FLOAT_AT(guide_add_dropped_at, guide_cell_dropped)
#define GUIDE_ADD_DROPPED(GR_, I_, V_) guide_count_loss(GR_, guide_add_dropped_at(I_, V_))
#define GUIDE_KEY_AT(KEYS_, S_) guide_keys[S_]
#define GUIDE_CDF_KEY_AT(KEYS_, S_) guide_cdf_keys[S_]
#define GUIDE_COUNTER(GR_, I_) guide_counters[I_]
#define GUIDE_CELL_HALF(GR_, I_) guide_cell_half[I_]
#define GUIDE_CLAIMED(GR_, I_) guide_claimed[I_]
#define GUIDE_CELL_SORTED(GR_, I_) guide_cell_sorted[I_]
#else
#define GUIDE_ADD_WEIGHT(GR_, I_, V_) guide_count_loss(GR_, atomic_add_float((GR_).cell_weights, I_, V_))
#define GUIDE_ADD_B_STAT(GR_, I_, V_) guide_count_loss(GR_, atomic_add_float((GR_).b_stats, I_, V_))
#define GUIDE_ADD_DROPPED(GR_, I_, V_) guide_count_loss(GR_, atomic_add_float((GR_).cell_dropped, I_, V_))
#define GUIDE_KEY_AT(KEYS_, S_) KeyArray(KEYS_).k[S_]
#define GUIDE_CDF_KEY_AT(KEYS_, S_) KeyArray(KEYS_).k[S_]
#define GUIDE_COUNTER(GR_, I_) GuideUints((GR_).counters).u[I_]
#define GUIDE_CELL_HALF(GR_, I_) GuideUints((GR_).cell_half).u[I_]
#define GUIDE_CLAIMED(GR_, I_) GuideUints((GR_).claimed).u[I_]
#define GUIDE_CELL_SORTED(GR_, I_) GuideUints((GR_).cell_sorted).u[I_]
#define GUIDE_CELL_LIGHT(GR_, I_) GuideUints((GR_).cell_lights).u[I_]
#define GUIDE_CELL_COUNT(GR_, I_) GuideUints((GR_).cell_counts).u[I_]
#define GUIDE_CDF_LIGHT(GR_, I_) GuideUints((GR_).cdf_lights).u[I_]
#define GUIDE_CDF_VALUE(GR_, I_) GuideFloats((GR_).cdf_values).f[I_]
#define GUIDE_CDF_B(GR_, I_) GuideFloats((GR_).cdf_b).f[I_]
#endif

// The entry of `light` among a cell's first k entries (from `base`), which are in ascending light
// order (free ones, MISS, last), by binary search; MISS if none of them holds it. guide_build
// leaves a cell's entries so (the snapshot's all k; the learning entries' first cell_sorted, the
// lights learned since following them). One body for the learning entries and the snapshot's,
// each read its own way (LOAD_).
#define GUIDE_SORTED_FIND(NAME_, ENTRIES_, LOAD_)                          \
    uint NAME_(ENTRIES_ entries, uint base, uint k, uint light) {         \
        uint lo = 0u;                                                      \
        uint hi = k;                                                       \
        while (lo < hi) {                                                  \
            uint mid = (lo + hi) / 2u;                                     \
            if (LOAD_(entries, base + mid) < light) lo = mid + 1u;         \
            else hi = mid;                                                 \
        }                                                                  \
        return lo < k && LOAD_(entries, base + lo) == light ? lo : MISS;   \
    }
GUIDE_SORTED_FIND(guide_learned_find, GuideRefs, GUIDE_CELL_LIGHT)
GUIDE_SORTED_FIND(guide_snapshot_find, GuideRefs, GUIDE_CDF_LIGHT)
// The hash grid's probes over the learning table's keys and the snapshot's (hash_grid.glsl).
GRID_CLAIM(guide_claim, uvec2, GUIDE_KEY_AT)
GRID_FIND(guide_find, uvec2, GUIDE_CDF_KEY_AT)

bool guide_enabled(GuideRefs gr) { return (gr.flags & GUIDE_ENABLED) != 0u; }

// Whether sample `sample_index` renders with the fallback alone, learning nothing: the last build
// (after the previous sample) found every cell choosing b = 1 by its statistics, where the mixture
// would sample exactly what the fallback does. guide_prior makes it final. Twin: render_cpu.
// `mixing_cells`: counters[GUIDE_MIXING_CELLS], which the caller reads its own way (the guide's
// own passes through the address: they bind the path tracer's table whichever variant of the
// passes renders, and an address variant's leaves the guide's storage bindings unbound).
bool guide_steps_aside(GuideRefs gr, uint sample_index, uint mixing_cells) {
    const uint needed = GUIDE_STEP_ASIDE | GUIDE_LEARN_B;
    return (gr.flags & needed) == needed && sample_index >= 1u && mixing_cells == 0u;
}

// guide_steps_aside in the path tracer's passes.
bool guide_stepped_aside(GuideRefs gr, uint sample_index) {
    return guide_steps_aside(gr, sample_index, GUIDE_COUNTER(gr, GUIDE_MIXING_CELLS));
}

// The layer word of path vertex `depth` (0: the camera's) on BSDF b: its layer (bsdf_layer), and
// at the camera's vertex GRID_NARROW_LOBE where that is glossy with a lobe narrower than
// GUIDE_NARROW_LOBE_ALPHA (finer cells), unless GUIDE_FINE_GLOSSY is off. Twin:
// descriptor::vertex_layer (which says why the first vertex only).
uint guide_vertex_layer(GuideRefs gr, Bsdf b, uint depth) {
    uint layer = bsdf_layer(b);
    bool narrow = (gr.flags & GUIDE_FINE_GLOSSY) != 0u && depth == 0u && layer == 1u && b.alpha < GUIDE_NARROW_LOBE_ALPHA;
    return layer | (narrow ? GRID_NARROW_LOBE : 0u);
}

GridParams guide_grid(GuideRefs gr, vec3 camera) {
    return GridParams(camera, gr.scale, gr.lod_factor2, (gr.flags & GUIDE_JITTER) != 0u, (gr.flags & GUIDE_NORMAL) != 0u,
                      (gr.flags & GUIDE_DIRECTION) != 0u, (gr.flags & GUIDE_LAYER) != 0u);
}

// Appends a cell just claimed to gr.claimed, so that guide_build runs over claimed cells only (a
// free slot among claimed ones costs lavapipe what a claimed one does: it runs eight as one), and
// grows the dispatch over them (rows of the least maxComputeWorkGroupCount.x, MAX_GROUPS_X).
void guide_list_claimed(GuideRefs gr, uint slot) {
    uint n = atomicAdd(GUIDE_CLAIMED(gr, 3u), 1u);
    GUIDE_CLAIMED(gr, 4u + n) = slot;
    if (n % WORKGROUP_SIZE == 0u) {
        uvec2 groups = folded_groups(n / WORKGROUP_SIZE + 1u, 65535u);
        atomicMax(GUIDE_CLAIMED(gr, 0u), groups.x);
        atomicMax(GUIDE_CLAIMED(gr, 1u), groups.y);
    }
}

// Which half of the pixels a pixel is in: a checkerboard, so both halves are in every cell.
uint pixel_half(uint index, uint width) {
    return (index % width + index / width) & 1u;
}

// The learning slot of the descriptor whose hash prefixes these are, for the pixels of `half_id`
// (its own half's cell where split): claimed if new and then listed for the build, a give-up
// counted. Twin: HashGrid::claim.
uint guide_claim_cell(GuideRefs gr, uint slot_prefix, uint key_prefix, uint half_id) {
    bool split = (gr.flags & GUIDE_SPLIT) != 0u;
    uint own = split ? half_id : 0u;
    bool claimed;
    uint slot = guide_claim(gr.keys, gr.table_size, grid_finish_hash(slot_prefix, own), grid_finish_key(key_prefix, own),
                            gr.max_probe, claimed);
    if (claimed) guide_list_claimed(gr, slot);
    if (slot == MISS) atomicAdd(GUIDE_COUNTER(gr, GUIDE_GIVE_UPS), 1u);
    else if (split) GUIDE_CELL_HALF(gr, slot) = half_id;  // every writer writes the same
    return slot;
}

// The learning cell of a vertex at p for the pixels of `half_id`, jittered by u (claimed if new):
// where a sample that no camera path drew learns (pt_photons.comp). Twin: HashGrid::learning_cell.
uint guide_learning_cell(GuideRefs gr, vec3 camera, vec3 p, vec3 n, vec3 wo, uint layer, uint half_id, vec2 u) {
    GridDescriptor d = grid_descriptor(guide_grid(gr, camera), p, n, wo, layer, u);
    return guide_claim_cell(gr, grid_hash_prefix(GRID_SLOT_SEED, d), grid_hash_prefix(GRID_KEY_SEED, d), half_id);
}

// The cell of a vertex of a path from a pixel of `half_id`: claimed in the learning table;
// returns the slot (MISS on give-up) and, in `sample_cell`, the cell it samples from if the
// sampling snapshot has learned it, else MISS. Split: each half of the pixels learns its own
// cells and samples from the other half's (twin: HashGrid::lookup).
uint guide_lookup(GuideRefs gr, vec3 camera, vec3 p, vec3 n, vec3 wo, uint layer, uint half_id, vec2 u,
                  out uint sample_cell) {
    GridDescriptor d = grid_descriptor(guide_grid(gr, camera), p, n, wo, layer, u);
    bool split = (gr.flags & GUIDE_SPLIT) != 0u;
    uint slot_prefix = grid_hash_prefix(GRID_SLOT_SEED, d);
    uint key_prefix = grid_hash_prefix(GRID_KEY_SEED, d);
    uint key = grid_finish_key(key_prefix, split ? half_id : 0u);
    uint slot = guide_claim_cell(gr, slot_prefix, key_prefix, half_id);
    if (split) {
        uint other = 1u - half_id;
        sample_cell = guide_find(gr.cdf_keys, gr.table_size, grid_finish_hash(slot_prefix, other),
                                grid_finish_key(key_prefix, other), gr.max_probe);
    } else {
        sample_cell = (slot != MISS && GUIDE_CDF_KEY_AT(gr.cdf_keys, slot) == key) ? slot : MISS;
    }
    if (sample_cell != MISS && GUIDE_CDF_LIGHT(gr, sample_cell * gr.k) == MISS) sample_cell = MISS;
    return slot;
}

// q of `light` in a built cell, 0 when absent: guide_build writes its lights in ascending order
// (each once), the free entries (MISS, the largest uint) after them, so the light's entry is a
// binary search away. Twin: CellCdf::q.
float guide_q(GuideRefs gr, uint cell, uint light) {
    if (light == MISS) return 0.0;
    uint base = cell * gr.k;
    uint j = guide_snapshot_find(gr, base, gr.k, light);
    if (j == MISS) return 0.0;
    return GUIDE_CDF_VALUE(gr, base + j) - (j == 0u ? 0.0 : GUIDE_CDF_VALUE(gr, base + j - 1u));
}

// The cell's own fallback probability: b, or more where its k entries hold only part of the
// visible weight it has seen (a crowded cell trusts its partial CDF less).
float guide_cell_b(GuideRefs gr, uint cell) {
    return GUIDE_CDF_B(gr, cell);
}

// The mixture pmf of `light`, with its parts: the fallback's pmf and the cell's q (0 without one).
float guided_pmf_parts(GuideRefs gr, SamplerRefs fallback, uint cell, vec3 p, vec3 n, uint light, out float fb,
                       out float q) {
    fb = light_pmf(fallback, p, n, light);
    q = 0.0;
    if (!FEATURE_GUIDE || cell == MISS) return fb;
    float b = guide_cell_b(gr, cell);
    q = guide_q(gr, cell, light);
    return (1.0 - b) * q + b * fb;
}

float guided_pmf(GuideRefs gr, SamplerRefs fallback, uint cell, vec3 p, vec3 n, uint light) {
    float fb;
    float q;
    return guided_pmf_parts(gr, fallback, cell, p, n, light, fb, q);
}

// A light from the mixture, and its pmf's parts (as guided_pmf_parts) for the cell's b statistics.
LightChoice guided_sample(GuideRefs gr, SamplerRefs fallback, uint cell, vec3 p, vec3 n, float u, out float fb,
                          out float q) {
    q = 0.0;
    bool learned = FEATURE_GUIDE && cell != MISS;
    float b = learned ? guide_cell_b(gr, cell) : 1.0;
    bool from_cdf = learned && u < 1.0 - b;
    uint light = MISS;
    if (from_cdf) {
        // Binary search of the cumulative Q over all k entries: guide_build leaves the free ones
        // after the used ones at Q = 1, which the last used one already reaches, so the search
        // stops among the used ones without first counting them (a second binary search).
        u = min(u / (1.0 - b), ONE_MINUS_EPSILON);
        uint base = cell * gr.k;
        uint lo = 0u;
        uint hi = gr.k - 1u;
        while (lo < hi) {
            uint mid = (lo + hi) / 2u;
            if (u < GUIDE_CDF_VALUE(gr, base + mid)) hi = mid; else lo = mid + 1u;
        }
        light = GUIDE_CDF_LIGHT(gr, base + lo);
        // The entry found is the light's: its q without guide_q's search for it.
        q = GUIDE_CDF_VALUE(gr, base + lo) - (lo == 0u ? 0.0 : GUIDE_CDF_VALUE(gr, base + lo - 1u));
    } else if (learned) {
        u = min((u - (1.0 - b)) / b, ONE_MINUS_EPSILON);
    }
    // The fallback's pmf of the cell's light, or its own sample, which carries its pmf: one
    // hierarchy walk either way.
    LightChoice c = light_sample_or_pmf(fallback, p, n, u, from_cdf, light);
    fb = c.pmf;
    if (!from_cdf) {
        if (!learned || c.light == MISS) return c;
        light = c.light;
    }
    if (!from_cdf) q = guide_q(gr, cell, light);
    return LightChoice(light, (1.0 - b) * q + b * fb);
}

// Counts in GUIDE_FLOAT_GIVE_UPS a float addition of the guide's lost to contention (`added`
// false: atomic_float.glsl's compare-and-swap loop gave up).
void guide_count_loss(GuideRefs gr, bool added) {
    if (!added) atomicAdd(GUIDE_COUNTER(gr, GUIDE_FLOAT_GIVE_UPS), 1u);
}

// What a light sample teaches its cell if its shadow ray gets through: cos · L / p(x), the light's
// contribution given that it was drawn, or with GUIDE_BSDF f · cos · L / p(x) (on a glossy surface
// the lights in its reflection lobe). Twin: guide::learn_weight.
float guide_learn_weight(uint flags, vec3 f, vec3 li, float cos_i, float pdf) {
    vec3 seen = (flags & GUIDE_BSDF) != 0u ? f * li : li;
    return cos_i * luminance(seen) / pdf;
}

// An entry's mean weight: what its q follows, through guide_entry_value (twin: guide::cdf::entry_mean).
float guide_entry_mean(float weight, uint count) {
    return count > 0u && weight > 0.0 ? weight / float(count) : 0.0;
}

// What an entry's q is proportional to: its mean contribution, or with GUIDE_Q_RMS (whose entries
// sum squared contributions) the root of their mean (twin: guide::cdf::entry_value).
float guide_entry_value(GuideRefs gr, float weight, uint count) {
    float m = guide_entry_mean(weight, count);
    return (gr.flags & GUIDE_Q_RMS) != 0u ? sqrt(m) : m;
}

// One sample of `light` from `cell`: counts it in the light's entry and adds `weight` (its
// contribution given the light, 0 when occluded), inserting the light if it was seen and a slot is
// free (with GUIDE_Q_RMS the entry sums the weight's square); guide_entry_value of its sum and
// count is what the cell's q follows. The entries the last build sorted come first; behind them,
// the lights learned since sit where linear probing from a hash of the light puts them (at most
// GUIDE_ENTRY_PROBES probes; guide_build packs them again), so that a crowded cell does not scan
// all of them for every sample: appended in order, a warm-up with 100k lights spent most of its
// shadow pass scanning 128 entries per ray. Twin: HashGrid::learn.
void guide_learn(GuideRefs gr, uint cell, uint light, float weight) {
    if ((gr.flags & GUIDE_Q_RMS) != 0u) weight *= weight;
    uint base = cell * gr.k;
    // Most samples are of lights the last build sorted in: a binary search of those finds them,
    // and missing proves them absent there, so only the entries learned since are probed (an
    // occluded sample of a light the cell does not hold, most of a crowded cell's, reads no more).
    uint learned = GUIDE_CELL_SORTED(gr, cell);
    uint sorted_count = learned & GUIDE_SORTED_MASK;
    uint sorted = guide_learned_find(gr, base, sorted_count, light);
    if (sorted != MISS) {
        atomicAdd(GUIDE_CELL_COUNT(gr, base + sorted), 1u);
        if (weight > 0.0) GUIDE_ADD_WEIGHT(gr, base + sorted, weight);
        return;
    }
    uint region = gr.k - sorted_count;  // at least 1: a build leaves a full cell one free entry
    // Once every entry behind the sorted ones is claimed, a light not sorted in is not looked for
    // (until the build sorts them in): a probe could find no free entry, and with 100k lights in
    // view most samples are of lights such a cell does not hold, each probing all 64 — and
    // lavapipe runs a loop for as long as any of its eight lanes is in it.
    uint probes = learned / GUIDE_CLAIM_UNIT >= region ? 0u : min(region, GUIDE_ENTRY_PROBES);
    uint j = sorted_count + pcg_hash(light) % region;
    for (uint p = 0u; p < probes; ++p, j = j + 1u == gr.k ? sorted_count : j + 1u) {
        uint seen = GUIDE_CELL_LIGHT(gr, base + j);
        if (seen == light) {
            atomicAdd(GUIDE_CELL_COUNT(gr, base + j), 1u);
            if (weight > 0.0) GUIDE_ADD_WEIGHT(gr, base + j, weight);
            return;
        }
        if (seen != MISS) continue;
        // The light is not in the cell: only a visible sample brings it in.
        if (!(weight > 0.0)) return;
        uint prev = atomicCompSwap(GUIDE_CELL_LIGHT(gr, base + j), MISS, light);
        if (prev == MISS) atomicAdd(GUIDE_CELL_SORTED(gr, cell), GUIDE_CLAIM_UNIT);
        if (prev == MISS || prev == light) {
            atomicAdd(GUIDE_CELL_COUNT(gr, base + j), 1u);
            GUIDE_ADD_WEIGHT(gr, base + j, weight);
            return;
        }
    }
    // A full cell (or full where the light probes): what it cannot hold of the visible weight it saw
    // raises its b.
    if (!(weight > 0.0)) return;
    atomicAdd(GUIDE_COUNTER(gr, GUIDE_FULL_DROPS), 1u);
    GUIDE_ADD_DROPPED(gr, cell, weight);
}

// One light sample of `cell` into its b statistics: for each candidate b', Φ² / (b'·fb + (1−b')·q)
// (fb, q: shares of the pmf it was drawn with) estimates the second moment b' would have had.
// Twin: HashGrid::learn_b_stats and guide::cdf::b_moment.
void guide_learn_b(GuideRefs gr, uint cell, float phi, float fb_share, float q_share) {
    uint base = cell * GUIDE_B_STATS;
    if (phi > 0.0) {
        for (uint j = 0u; j < GUIDE_B_CANDIDATE_COUNT; ++j) {
            float b = GUIDE_B_CANDIDATES[j];
            float share = b * fb_share + (1.0 - b) * q_share;
            GUIDE_ADD_B_STAT(gr, base + j, share > 0.0 ? phi * phi / share : uintBitsToFloat(0x7f800000u));
        }
    }
    GUIDE_ADD_B_STAT(gr, base + GUIDE_B_CANDIDATE_COUNT, 1.0);
}

#endif
