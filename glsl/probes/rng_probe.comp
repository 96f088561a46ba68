// For the test against src/rng.rs: the numbers a path draws, per query (pixel, sample, seed,
// pattern): RNG_ROUNDS rounds of the side and per-pixel numbers at the round's dimension
// (path_rng_side, path_rng_pixel), then one domain of each kind (path_rng_next, _2d, _3d,
// _light_sample) and a systematic step from its light number, as float bits. Eight rounds draw
// 72 Kronecker dimensions, past the 64 constants.
#version 460
#extension GL_GOOGLE_include_directive : require

#include "common.glsl"

const uint RNG_ROUNDS = 8u;
const uint RNG_WORDS = 12u * RNG_ROUNDS;

struct RngQuery {
    uint pixel;
    uint sample_index;
    uint seed;
    uint pattern;
    uint x;           // ZSobol: the pixel's position
    uint y;
    uvec2 zsobol;     // ZSobol: log2 spp, digits
};

layout(std430, binding = 0) readonly buffer Queries { RngQuery queries[]; };
layout(std430, binding = 1) writeonly buffer Out { uint outs[]; };

layout(push_constant) uniform Push { uint count; } pc;

void main() {
    uint i = flat_invocation();
    if (i >= pc.count) return;
    RngQuery q = queries[i];
    PathRng rng = PathRng(q.pixel, q.sample_index, q.seed, 0u, q.pattern,
                          path_rng_morton_index(q.x, q.y, q.sample_index, q.zsobol), q.zsobol);
    uint w = i * RNG_WORDS;
    for (uint k = 0u; k < RNG_ROUNDS; ++k) {
        outs[w++] = floatBitsToUint(path_rng_side(rng, k));
        outs[w++] = floatBitsToUint(path_rng_pixel(rng, k));
        outs[w++] = floatBitsToUint(path_rng_next(rng));
        vec2 a = path_rng_2d(rng);
        outs[w++] = floatBitsToUint(a.x);
        outs[w++] = floatBitsToUint(a.y);
        vec3 b = path_rng_3d(rng);
        outs[w++] = floatBitsToUint(b.x);
        outs[w++] = floatBitsToUint(b.y);
        outs[w++] = floatBitsToUint(b.z);
        vec3 c = path_rng_light_sample(rng);
        outs[w++] = floatBitsToUint(c.x);
        outs[w++] = floatBitsToUint(c.y);
        outs[w++] = floatBitsToUint(c.z);
        outs[w++] = floatBitsToUint(systematic_light_number(c.x, k, RNG_ROUNDS + q.pixel % 57u));
    }
}
