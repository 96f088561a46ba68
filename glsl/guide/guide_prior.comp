// Between iterations, before guide_build: each half's b statistics summed over all its cells,
// the prior that every cell's own statistics start from (a cell with few samples leans on what
// its half of the image learned). One workgroup, no atomics: deterministic. Twin: HashGrid::build.
#version 460
#extension GL_GOOGLE_include_directive : require

#include "render/pt_common.glsl"
#include "guide/guide.glsl"

layout(buffer_reference, std430, buffer_reference_align = 4) buffer PriorOut { float f[]; };

const uint SUMS = 2u * GUIDE_B_STATS;
shared float partial[64][SUMS];

void main() {
    uint t = gl_LocalInvocationIndex;
    GuideRefs gr = g.guide;
    GuideFloats stats = GuideFloats(gr.b_stats);
    GuideUints keys = GuideUints(gr.keys);
    GuideUints halves = GuideUints(gr.cell_half);
    // The sample just rendered used the fallback alone if the last build left no cell mixing
    // (guide_stepped_aside): then the guide stays aside, and no build runs again. Otherwise the
    // count starts anew for this build.
    GuideUints counters = GuideUints(gr.counters);
    uint stepped = counters.u[GUIDE_STEPPED_ASIDE];
    bool aside = stepped != 0u || guide_steps_aside(gr, pc.sample_index, counters.u[GUIDE_MIXING_CELLS]);
    barrier();
    if (t == 0u) {
        if (aside && stepped == 0u) counters.u[GUIDE_STEPPED_ASIDE] = pc.sample_index;
        if (!aside) {
            counters.u[GUIDE_MIXING_CELLS] = 0u;
            counters.u[GUIDE_CONFIDENT_CELLS] = 0u;
        }
    }
    if (aside) return;
    for (uint j = 0u; j < SUMS; ++j) partial[t][j] = 0.0;
    for (uint s = t; s < gr.table_size; s += 64u) {
        if (keys.u[s] == 0u) continue;
        uint base = halves.u[s] * GUIDE_B_STATS;
        for (uint j = 0u; j < GUIDE_B_STATS; ++j) partial[t][base + j] += stats.f[s * GUIDE_B_STATS + j];
    }
    barrier();
    for (uint stride = 32u; stride > 0u; stride >>= 1) {
        if (t < stride) {
            for (uint j = 0u; j < SUMS; ++j) partial[t][j] += partial[t + stride][j];
        }
        barrier();
    }
    if (t < SUMS) PriorOut(gr.b_prior).f[t] = partial[0][t];
}
