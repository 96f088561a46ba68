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
