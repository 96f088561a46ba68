// What every path-tracer pass binds: globals, the path states, hits, shadow rays, accumulators.
#ifndef PT_COMMON_GLSL
#define PT_COMMON_GLSL

// The BVH's nodes and triangles at bindings 6 and 7 (see bvh/traverse.glsl), the scene's surface
// and light arrays at 8–12 and the light sampler's tables at 13–15 (see layout.glsl), and the path
// states, hits and shadow rays that earlier passes wrote (bindings 1–3) again at 16–18, all as
// texel buffers (bench-loads: a 16-byte texel costs what one storage word does), and the guide's
// sampling snapshot at 20–22 (see guide/guide.glsl) — unless the pass is built to read them
// through their addresses and bindings 1–3: an array beyond the device's texel buffer limit.
#ifndef SCENE_VIA_ADDRESS
#define BVH_BINDING 6
#define SCENE_BINDING 8
#define SAMPLER_BINDING 13
#define PT_TEXELS 16
#define PSF_VERTEX_BINDING 19
#define GUIDE_BINDING 20
#endif

#extension GL_KHR_shader_subgroup_ballot : require

#include "common.glsl"
#include "layout.glsl"

// The pattern the render's flags ask for (PT_INDEPENDENT_SAMPLES wins: see RNG_INDEPENDENT).
uint path_rng_pattern(uint flags) {
    return (flags & PT_INDEPENDENT_SAMPLES) != 0u ? RNG_INDEPENDENT
         : (flags & PT_ZSOBOL) != 0u             ? RNG_ZSOBOL
         : (flags & PT_SOBOL) != 0u              ? RNG_SOBOL
                                                 : RNG_KRONECKER;
}

layout(std430, binding = 0) readonly buffer Globals { PtGlobals g; };

// PtPush in src/layout.rs, which says what each member is (tests/layout.rs checks the two agree).
layout(push_constant) uniform Push { PT_PUSH_MEMBERS } pc;

// The globals' refs with the words the push constants carry again taken from there: what a
// pass reads of them otherwise is a storage-buffer word, which lavapipe loads in a loop over its
// lanes (twelve such loops, 2.8% of a guided maze render's samples, read the guide's scalars).
GuideRefs guide_refs() {
    GuideRefs gr = g.guide;
    gr.table_size = pc.guide_table_size;
    gr.k = pc.guide_k;
    gr.max_probe = pc.guide_max_probe;
    gr.flags = pc.guide_flags;
    gr.scale = pc.guide_scale;
    gr.lod_factor2 = pc.guide_lod_factor2;
    gr.b = pc.guide_b;
    return gr;
}

SamplerRefs sampler_refs() {
    SamplerRefs s = g.light_sampler;
    s.light_count = pc.light_count;
    return s;
}

vec3 camera_origin() { return vec3(pc.camera_origin_x, pc.camera_origin_y, pc.camera_origin_z); }

// The numbers of sample `sample_index` of the path at `pixel`, from dimension `dim` on, in the
// render's pattern (PathRng::new(..).pattern(..).zsobol(..) in src/render/cpu.rs).
PathRng path_rng_at(uint pixel, uint sample_index, uint dim) {
    return PathRng(pixel, sample_index, pc.seed, dim, path_rng_pattern(pc.flags),
                   path_rng_morton_index(pixel % pc.width, pixel / pc.width, sample_index, pc.zsobol), pc.zsobol);
}
layout(std430, binding = 1) buffer Paths { PathState paths[]; };
layout(std430, binding = 2) buffer Hits { Hit hits[]; };
layout(std430, binding = 3) buffer Shadows { ShadowRay shadows[]; };
// The same three arrays as 16-byte words, for whole-struct writes: lavapipe stores a storage
// buffer's word in a loop over its eight lanes (a bounds check and a trip through the stack each),
// and a uvec4 in one such loop instead of four (the shade pass 8–13% cheaper on four scenes, README).
layout(std430, binding = 1) buffer PathQuads { uvec4 path_quads[]; };
layout(std430, binding = 2) buffer HitQuads { uvec4 hit_quads[]; };
layout(std430, binding = 3) buffer ShadowQuads { uvec4 shadow_quads[]; };

uvec4 ray_origin_quad(Ray r) { return uvec4(floatBitsToUint(r.origin), floatBitsToUint(r.tmin)); }
uvec4 ray_dir_quad(Ray r) { return uvec4(floatBitsToUint(r.dir), floatBitsToUint(r.tmax)); }

// paths[i] = p in seven stores: path_state_from's texels.
void path_out(uint i, PathState p) {
    uint b = 7u * i;
    path_quads[b] = ray_origin_quad(p.ray);
    path_quads[b + 1u] = ray_dir_quad(p.ray);
    path_quads[b + 2u] = uvec4(floatBitsToUint(p.throughput), p.pixel);
    path_quads[b + 3u] = uvec4(floatBitsToUint(p.prev_p), floatBitsToUint(p.prev_bsdf_pdf));
    path_quads[b + 4u] = uvec4(floatBitsToUint(p.prev_n), p.flags);
    path_quads[b + 5u] = uvec4(floatBitsToUint(p.radiance), p.rng);
    path_quads[b + 6u] = uvec4(p.prev_cell, p._pad0, p._pad1);
}

// hits[i] = h in one store: hit_from's texel.
void hit_out(uint i, Hit h) {
    hit_quads[i] = uvec4(floatBitsToUint(h.t), h.tri, floatBitsToUint(h.u), floatBitsToUint(h.v));
}

// shadows[j] = s in five stores: shadow_ray_from's texels.
void shadow_out(uint j, ShadowRay s) {
    uint b = 5u * j;
    shadow_quads[b] = ray_origin_quad(s.ray);
    shadow_quads[b + 1u] = ray_dir_quad(s.ray);
    shadow_quads[b + 2u] = uvec4(floatBitsToUint(s.contribution), s.light);
    shadow_quads[b + 3u] = uvec4(s.cell, floatBitsToUint(s.learn_weight), floatBitsToUint(s.pmf), floatBitsToUint(s.fb_share));
    shadow_quads[b + 4u] = uvec4(floatBitsToUint(s.q_share), s._pad0, s._pad1, s._pad2);
}

// Shadow ray j is none: its contribution zero (its light's word, beside it, too).
void shadow_out_none(uint j) {
    shadow_quads[5u * j + 2u] = uvec4(0u);
}
layout(std430, binding = 4) buffer Accum { vec4 accum[]; };    // Σ L per pixel, w: samples
layout(std430, binding = 5) buffer Accum2 { vec4 accum2[]; };  // Σ L² per pixel, w: shadow rays

// What a pass reads of the arrays earlier passes wrote; it writes through bindings 1–3.
#ifdef PT_TEXELS
layout(binding = PT_TEXELS) uniform usamplerBuffer path_texels;        // 7 per path
layout(binding = PT_TEXELS + 1) uniform usamplerBuffer hit_texels;     // 1 per hit
layout(binding = PT_TEXELS + 2) uniform usamplerBuffer shadow_texels;  // 5 per shadow ray
uvec4 path_texel(uint i, uint k) { return texelFetch(path_texels, int(7u * i + k)); }
uvec4 shadow_texel(uint i, uint k) { return texelFetch(shadow_texels, int(5u * i + k)); }
#define PATH_IN(I_) path_state_from(path_texel(I_, 0u), path_texel(I_, 1u), path_texel(I_, 2u), path_texel(I_, 3u), \
                                    path_texel(I_, 4u), path_texel(I_, 5u), path_texel(I_, 6u))
#define HIT_IN(I_) hit_from(texelFetch(hit_texels, int(I_)))
#define SHADOW_IN(I_) shadow_ray_from(shadow_texel(I_, 0u), shadow_texel(I_, 1u), shadow_texel(I_, 2u), \
                                      shadow_texel(I_, 3u), shadow_texel(I_, 4u))
#else
#define PATH_IN(I_) paths[I_]
#define HIT_IN(I_) hits[I_]
#define SHADOW_IN(I_) shadows[I_]
#endif

// Path i's radiance += add, as one 16-byte read and write of its radiance's word (the rng beside
// it kept), not three of each.
void path_add_radiance(uint i, vec3 add) {
#ifdef PT_TEXELS
    uvec4 q = path_texel(i, 5u);
#else
    uvec4 q = path_quads[7u * i + 5u];
#endif
    path_quads[7u * i + 5u] = uvec4(floatBitsToUint(uintBitsToFloat(q.xyz) + add), q.w);
}

// The live paths of each vertex after the first, and the paths with shadow rays at each vertex,
// so the passes' workgroups run full of paths with work (a lane without any costs lavapipe as
// much as one with: it runs eight as one). The shade pass at vertex d queues the paths that go on
// to vertex d + 1, alternating between two queues as long as the pool, and those whose shadow
// rays it wrote, and counts each queue into its dispatch: x, y, z a VkDispatchIndirectCommand
// the passes run from (folded into rows of g.fold_groups, as groups_for folds), w the queued
// paths. Vertex d's paths are entry d of live_dispatch, its paths with shadow rays entry
// max_depth + 1 + d; the host resets all to (0, 1, 1, 0) before each sample. Vertex 0 runs every
// path.
layout(std430, binding = 34) buffer LiveEven { uint live_even[]; };
layout(std430, binding = 35) buffer LiveOdd { uint live_odd[]; };
layout(std430, binding = 36) buffer LiveDispatch { uvec4 live_dispatch[]; };
layout(std430, binding = 37) buffer LiveShadow { uint live_shadow[]; };


uint shadow_queue(uint depth) {
    return pc.max_depth + 1u + depth;
}

// The path this invocation works on from queue `entry`, or MISS past its paths.
uint queued_path(uint entry) {
    uint n = flat_invocation();
    if (n >= live_dispatch[entry].w) return MISS;
    if (entry > pc.max_depth) return live_shadow[n];
    return (entry & 1u) == 0u ? live_even[n] : live_odd[n];
}

// The path this invocation extends or shades at vertex pc.depth, or MISS.
uint live_path() {
    if (pc.depth == 0u) return flat_invocation() < pc.path_count ? flat_invocation() : MISS;
    return queued_path(pc.depth);
}

// Queues path `i` in queue `entry` (the same for every lane that calls it together); the
// invocation that opens a workgroup's worth of paths grows the dispatch to cover it. One atomic
// per subgroup, its lanes taking consecutive slots: lavapipe runs an atomic as a locked add per
// lane, all of them on this one counter.
void queue_path(uint entry, uint i) {
    uvec4 queuing = subgroupBallot(true);
    uint first = 0u;
    if (subgroupElect()) first = atomicAdd(live_dispatch[entry].w, subgroupBallotBitCount(queuing));
    uint slot = subgroupBroadcastFirst(first) + subgroupBallotExclusiveBitCount(queuing);
    if (entry > pc.max_depth) live_shadow[slot] = i;
    else if ((entry & 1u) == 0u) live_even[slot] = i;
    else live_odd[slot] = i;
    if (slot % WORKGROUP_SIZE == 0u) {
        uvec2 groups = folded_groups(slot / WORKGROUP_SIZE + 1u, g.fold_groups);
        atomicMax(live_dispatch[entry].x, groups.x);
        atomicMax(live_dispatch[entry].y, groups.y);
    }
}

#endif
