// What every path-tracer pass binds: globals, the path states, hits, shadow rays, accumulators.
#ifndef PT_COMMON_GLSL
#define PT_COMMON_GLSL

// The BVH's nodes and triangles at bindings 6 and 7 (see bvh/traverse.glsl), the scene's surface
// and light arrays at 8–12 and the light sampler's tables at 13–15 (see layout.glsl), unless the
// pass is built to read them through their addresses: scenes with an array beyond the binding range.
#ifndef SCENE_VIA_ADDRESS
#define BVH_BINDING 6
#define SCENE_BINDING 8
#define SAMPLER_BINDING 13
#endif

#include "common.glsl"
#include "layout.glsl"

layout(std430, binding = 0) readonly buffer Globals { PtGlobals g; };
layout(std430, binding = 1) buffer Paths { PathState paths[]; };
layout(std430, binding = 2) buffer Hits { Hit hits[]; };
layout(std430, binding = 3) buffer Shadows { ShadowRay shadows[]; };
layout(std430, binding = 4) buffer Accum { vec4 accum[]; };    // Σ L per pixel, w: samples
layout(std430, binding = 5) buffer Accum2 { vec4 accum2[]; };  // Σ L² per pixel, w: shadow rays

layout(push_constant) uniform Push {
    uint depth;
    uint sample_index;
    uint shadow_rays;  // this iteration's shadow rays per vertex (more while the guide warms up)
    uint stratified_rays;  // how many of them draw from the sequence; the rest from side hashes
} pc;

#endif
