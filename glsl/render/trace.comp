// Traces a batch of rays: closest hit or any hit. Used by the tests against the CPU twin and by
// bench-trace. The BVH at bindings 2 and 3, or through its addresses when it is too large to bind:
// variant address: BVH_VIA_ADDRESS
#version 460
#extension GL_GOOGLE_include_directive : require

#include "common.glsl"
#ifndef BVH_VIA_ADDRESS
#define BVH_BINDING 2
#endif
#include "bvh/traverse.glsl"

layout(std430, binding = 0) readonly buffer Rays { Ray rays[]; };
layout(std430, binding = 1) writeonly buffer Hits { Hit hits[]; };

layout(push_constant) uniform Push {
    SceneRefs scene;
    uint ray_count;
    uint any_hit;
    uvec2 _pad;
} pc;

void main() {
    uint i = flat_invocation();
    if (i >= pc.ray_count) return;
    hits[i] = trace_ray(pc.scene, rays[i], pc.any_hit != 0u);
}
