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

// The rays as two texels each (origin, tmin; dir, tmax): lavapipe fetches a texel with one vector
// load per lane, where a storage buffer's words are loaded one at a time, each bounds-checked.
layout(binding = 0) uniform usamplerBuffer ray_texels;
layout(std430, binding = 1) writeonly buffer Hits { Hit hits[]; };

layout(push_constant) uniform Push {
    SceneRefs scene;
    uint ray_count;
    uint any_hit;
    uint first_ray;  // hits[first_ray] is the hit of the view's first ray
    uint _pad;
} pc;

Ray ray_at(uint i) {
    vec4 a = uintBitsToFloat(texelFetch(ray_texels, int(2u * i)));
    vec4 b = uintBitsToFloat(texelFetch(ray_texels, int(2u * i + 1u)));
    return Ray(a.xyz, a.w, b.xyz, b.w);
}

void main() {
    uint i = flat_invocation();
    if (i >= pc.ray_count) return;
    hits[pc.first_ray + i] = trace_ray(pc.scene, ray_at(i), pc.any_hit != 0u);
}
