// How fast lavapipe loads, per access path (`shadowguide bench-loads`; Rust twin of the checksum:
// src/render/load_probe.rs). Every invocation makes `pc.loads` dependent loads (each index is the
// last value read plus k, and the data are hashes, so the indices are random and nothing can be
// hoisted or batched) and writes their sum. The plain build reads a storage buffer binding at a
// per-lane index; the variants read through a buffer device address, at an index every lane
// shares (from the binding or through the address), from a private array indexed at run time or
// at indices known when compiling (which live in registers), or do the index arithmetic alone (the
// floor under every other row). The 16-byte rows read four words at once (a uvec4 of the storage
// buffer, or an RGBA32UI texel) and fold them, as do the rows that read the first 64 KiB as a
// uniform buffer or the first 16 KiB copied into workgroup shared memory (the copy is part of the
// timed dispatch). The storage_texel variants read the texels through storage texel buffers
// (imageLoad), which llvmpipe lowers through its image code instead of its sampler's.
// variant address: VIA_ADDRESS
// variant texel: TEXEL
// variant storage4: STORAGE4
// variant texel4: TEXEL4
// variant storage_texel: TEXEL STORAGE_TEXEL
// variant storage_texel4: TEXEL4 STORAGE_TEXEL
// variant uniform: UNIFORM_BUFFER
// variant shared: SHARED_MEMORY
// variant uniform_index: UNIFORM_INDEX
// variant uniform_address: UNIFORM_INDEX VIA_ADDRESS
// variant private_array: PRIVATE_ARRAY
// variant registers: REGISTERS
// variant arithmetic: ARITHMETIC_ONLY
#version 460
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_buffer_reference : require
#extension GL_EXT_buffer_reference_uvec2 : require

#include "common.glsl"

layout(local_size_x = 64) in;

#ifdef STORAGE4
layout(std430, binding = 0) readonly buffer Data { uvec4 data4[]; };
#else
layout(std430, binding = 0) readonly buffer Data { uint data[]; };
#endif
layout(std430, binding = 1) writeonly buffer Sums { uint sums[]; };
// The same words as texels: one per texel, and four.
#ifdef STORAGE_TEXEL
layout(binding = 2, r32ui) uniform readonly restrict uimageBuffer word_texels;
layout(binding = 3, rgba32ui) uniform readonly restrict uimageBuffer quad_texels;
#define FETCH_TEXEL(T_, I_) imageLoad(T_, int(I_))
#else
layout(binding = 2) uniform usamplerBuffer word_texels;
layout(binding = 3) uniform usamplerBuffer quad_texels;
#define FETCH_TEXEL(T_, I_) texelFetch(T_, int(I_))
#endif
const uint UNIFORM_QUADS = 4096u;  // 64 KiB, lavapipe's maxUniformBufferRange
layout(std140, binding = 4) uniform Quads { uvec4 uniform_quads[UNIFORM_QUADS]; };
const uint SHARED_QUADS = 1024u;   // 16 KiB
shared uvec4 shared_quads[SHARED_QUADS];

layout(buffer_reference, std430, buffer_reference_align = 4) readonly buffer Words { uint w[]; };

layout(push_constant) uniform Push {
    uvec2 data_address;
    uint mask;   // words in Data - 1 (a power of two)
    uint loads;  // per invocation
    uint count;  // invocations
} pc;

const uint PRIVATE_WORDS = 16u;

uint next_index(uint value, uint k) {
    return value + k;
}

uint fold(uvec4 q) {
    return q.x ^ q.y ^ q.z ^ q.w;
}

void main() {
    uint i = flat_invocation();
#ifdef SHARED_MEMORY
    // Every invocation helps fill the cache before any returns (the barrier needs them all).
    for (uint k = gl_LocalInvocationIndex; k < SHARED_QUADS; k += gl_WorkGroupSize.x) {
        shared_quads[k] = uvec4(data[4u * k], data[4u * k + 1u], data[4u * k + 2u], data[4u * k + 3u]);
    }
    barrier();
#endif
    if (i >= pc.count) return;
    uint value = i;
    uint sum = 0u;
#if defined(PRIVATE_ARRAY) || defined(REGISTERS)
    uint words[PRIVATE_WORDS];
    for (uint k = 0u; k < PRIVATE_WORDS; ++k) words[k] = data[(i + k) & pc.mask];
#endif
#if defined(STORAGE4) || defined(TEXEL4)
    uint quad_mask = pc.mask >> 2;
#endif
    for (uint k = 0u; k < pc.loads; ++k) {
#if defined(PRIVATE_ARRAY)
        value = words[next_index(value, k) & (PRIVATE_WORDS - 1u)];
#elif defined(REGISTERS)
        // The index is known when compiling (the loop over 16 is unrolled): no indexed access.
        uint base = next_index(value, k);
        for (uint j = 0u; j < PRIVATE_WORDS; ++j) value = (j == (base & (PRIVATE_WORDS - 1u))) ? words[j] : value;
#elif defined(UNIFORM_INDEX)
        // Every lane reads the same word: the index depends on k only.
#ifdef VIA_ADDRESS
        value = Words(pc.data_address).w[(k * 0x9e3779b9u) & pc.mask] ^ value;
#else
        value = data[(k * 0x9e3779b9u) & pc.mask] ^ value;
#endif
#elif defined(ARITHMETIC_ONLY)
        value = next_index(value, k) * 0x9e3779b9u;
#elif defined(TEXEL)
        value = FETCH_TEXEL(word_texels, next_index(value, k) & pc.mask).x;
#elif defined(STORAGE4)
        value = fold(data4[next_index(value, k) & quad_mask]);
#elif defined(TEXEL4)
        value = fold(FETCH_TEXEL(quad_texels, next_index(value, k) & quad_mask));
#elif defined(UNIFORM_BUFFER)
        value = fold(uniform_quads[next_index(value, k) & (UNIFORM_QUADS - 1u)]);
#elif defined(SHARED_MEMORY)
        value = fold(shared_quads[next_index(value, k) & (SHARED_QUADS - 1u)]);
#elif defined(VIA_ADDRESS)
        value = Words(pc.data_address).w[next_index(value, k) & pc.mask];
#else
        value = data[next_index(value, k) & pc.mask];
#endif
        sum += value;
    }
    sums[i] = sum;
}
