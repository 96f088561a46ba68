// For the test against src/rng.rs: the numbers a path draws, per query (pixel, sample, seed,
// independent?): RNG_DIMS dimensions of path_rng_next, and before every eighth one the side and
// per-pixel numbers at that dimension (path_rng_side, path_rng_pixel), as float bits.
#version 460
#extension GL_GOOGLE_include_directive : require

#include "common.glsl"

const uint RNG_DIMS = 72u;                       // past the 64 Kronecker dimensions
const uint RNG_WORDS = RNG_DIMS + 2u * (RNG_DIMS / 8u);

struct RngQuery {
    uint pixel;
    uint sample_index;
    uint seed;
    uint independent;
};

layout(std430, binding = 0) readonly buffer Queries { RngQuery queries[]; };
layout(std430, binding = 1) writeonly buffer Out { uint outs[]; };

layout(push_constant) uniform Push { uint count; } pc;

void main() {
    uint i = flat_invocation();
    if (i >= pc.count) return;
    RngQuery q = queries[i];
    PathRng rng = PathRng(q.pixel, q.sample_index, q.seed, 0u, q.independent != 0u);
    uint w = i * RNG_WORDS;
    for (uint d = 0u; d < RNG_DIMS; ++d) {
        if (d % 8u == 0u) {
            outs[w++] = floatBitsToUint(path_rng_side(rng, d / 8u));
            outs[w++] = floatBitsToUint(path_rng_pixel(rng, d / 8u));
        }
        outs[w++] = floatBitsToUint(path_rng_next(rng));
    }
}
