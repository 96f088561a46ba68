// Path tracer, pass 2: the closest hit of every live path's ray (the vertex's queue: pt_common.glsl).
// Arrays beyond the device's texel buffer limit are read through addresses and storage bindings:
// variant address: SCENE_VIA_ADDRESS
#version 460
#extension GL_GOOGLE_include_directive : require

#include "render/pt_common.glsl"
#include "bvh/traverse.glsl"

void main() {
    uint i = live_path();
    if (i == MISS) return;
    PathState path = PATH_IN(i);
    if ((path.flags & PATH_ALIVE) == 0u) return;
    hit_out(i, trace_ray(g.scene, path.ray, false));
}
