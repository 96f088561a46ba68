// For the tests against src/guide (tests/guide.rs, whose `Mode` numbers these): one guide kernel per
// mode over a batch. The LEARN, LEARN_B, LOOKUP and GUIDED modes find the table through pc.keys, the
// address of a GuideProbeRefs.
// Learning (MODE_LEARN) with float atomics, and with a CAS loop that gives up after one attempt (so
// that the give-up counter is tested):
// variant atomic_float: ATOMIC_FLOAT
// variant one_attempt: ATOMIC_FLOAT_ATTEMPTS=1u
#version 460
#extension GL_GOOGLE_include_directive : require

#include "common.glsl"
#include "layout.glsl"
#include "guide/hash_grid.glsl"
#include "guide/guide.glsl"

struct GuideQuery {
    vec3 p;
    float u0;
    vec3 n;
    float u1;
    vec3 wo;
    uint layer_half;  // layer | half << 8
};

layout(std430, binding = 0) readonly buffer Queries { GuideQuery queries[]; };
layout(std430, binding = 1) writeonly buffer Out { uvec4 outs[]; };  // cell.xyz bits, level | normal << 8 | direction << 16 | layer << 24 | half << 28; or slot
layout(std430, binding = 2) writeonly buffer Hashes { uvec2 hashes[]; };  // (hash, key)
layout(std430, binding = 3) buffer Counters { uint give_ups; };

layout(push_constant) uniform Push {
    vec3 camera;
    float scale;
    float lod_factor2;
    uint flags;  // GUIDE_JITTER, GUIDE_NORMAL, GUIDE_DIRECTION, GUIDE_LAYER; GUIDE_BSDF
    uint count;
    uint mode;
    uvec2 keys;  // MODE_INSERT: the table; the others: a GuideProbeRefs
    uint table_size;
    uint max_probe;
} pc;

// The table, the fallback sampler and the camera (twin: GuideProbeRefs in tests/guide.rs).
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer GuideProbeRefs {
    GuideRefs guide;
    SamplerRefs fallback;
    vec4 camera;
};

const uint MODE_DESCRIPTOR = 0u;  // descriptor, slot and key of each vertex
const uint MODE_INSERT = 1u;      // concurrent inserts of keys into a table
const uint MODE_LEARN = 3u;       // concurrent light samples learned into cells
const uint MODE_LEARN_B = 4u;     // samples into the cells' b statistics
const uint MODE_LOOKUP = 5u;      // the split lookup of each vertex
const uint MODE_GUIDED = 6u;      // guided light samples and pmfs
const uint MODE_LEARN_WEIGHT = 7u; // what a light sample teaches its cell

void main() {
    uint i = flat_invocation();
    if (i >= pc.count) return;
    GuideQuery q = queries[i];
    if (pc.mode == MODE_LEARN) {
        // One light sample per invocation: p = (cell bits, light bits, weight).
        GuideRefs gr = GuideProbeRefs(pc.keys).guide;
        guide_learn(gr, floatBitsToUint(q.p.x), floatBitsToUint(q.p.y), q.p.z);
        return;
    }
    if (pc.mode == MODE_LEARN_B) {
        // One sample into a cell's b statistics: p = (cell bits, Φ, fallback share), u0 = q share.
        GuideRefs gr = GuideProbeRefs(pc.keys).guide;
        guide_learn_b(gr, floatBitsToUint(q.p.x), q.p.y, q.p.z, q.u0);
        return;
    }
    if (pc.mode == MODE_LEARN_WEIGHT) {
        // f = p, L = n, cos = u0, pdf = u1, under pc.flags.
        outs[i] = uvec4(floatBitsToUint(guide_learn_weight(pc.flags, q.p, q.n, q.u0, q.u1)), 0u, 0u, 0u);
        return;
    }
    if (pc.mode == MODE_LOOKUP) {
        // The learning slot and the sampling cell of a vertex (layer | half << 8, jitter u0, u1).
        GuideProbeRefs r = GuideProbeRefs(pc.keys);
        uint sample_cell;
        uint slot = guide_lookup(r.guide, r.camera.xyz, q.p, q.n, q.wo, q.layer_half & 0xffu, q.layer_half >> 8,
                                 vec2(q.u0, q.u1), sample_cell);
        outs[i] = uvec4(slot, sample_cell, 0u, 0u);
        return;
    }
    if (pc.mode == MODE_GUIDED) {
        // A light from the cell `layer_half` (MISS: none) at p with normal n for u = u0, its pmf and
        // parts; and the pmf and parts of the light in wo.x's bits.
        GuideProbeRefs r = GuideProbeRefs(pc.keys);
        float fb;
        float qv;
        LightChoice c = guided_sample(r.guide, r.fallback, q.layer_half, q.p, q.n, q.u0, fb, qv);
        outs[i] = uvec4(c.light, floatBitsToUint(c.pmf), floatBitsToUint(fb), floatBitsToUint(qv));
        float pmf = guided_pmf_parts(r.guide, r.fallback, q.layer_half, q.p, q.n, floatBitsToUint(q.wo.x), fb, qv);
        hashes[i] = uvec2(floatBitsToUint(pmf), floatBitsToUint(fb));
        return;
    }
    if (pc.mode == MODE_INSERT) {
        // Keys from Hashes' input form: queries[i].p.x bits = hash, .y bits = key.
        uint hash = floatBitsToUint(queries[i].p.x);
        uint key = floatBitsToUint(queries[i].p.y);
        uint slot = grid_insert(pc.keys, pc.table_size, hash, key, pc.max_probe);
        if (slot == MISS) atomicAdd(give_ups, 1u);
        outs[i] = uvec4(slot, 0u, 0u, 0u);
        return;
    }
    GridParams g = GridParams(pc.camera, pc.scale, pc.lod_factor2, (pc.flags & GUIDE_JITTER) != 0u,
                              (pc.flags & GUIDE_NORMAL) != 0u, (pc.flags & GUIDE_DIRECTION) != 0u,
                              (pc.flags & GUIDE_LAYER) != 0u);
    GridDescriptor d = grid_descriptor(g, q.p, q.n, q.wo, q.layer_half & 0xffu, vec2(q.u0, q.u1));
    d.half_id = q.layer_half >> 8;
    outs[i] = uvec4(uvec3(d.cell), uint(d.level) | (d.normal << 8) | (d.direction << 16) | (d.layer << 24) | (d.half_id << 28));
    hashes[i] = uvec2(grid_hash(d), grid_hash2(d));
}
