// Path tracer, pass 4: the shadow rays of every path (any hit); unoccluded ones add their
// contribution. One invocation per path, so the K rays of a path never race on its radiance.
// Float atomics where the device has them (see atomic_float.glsl):
// variant atomic_float: ATOMIC_FLOAT
// Arrays beyond the device's texel buffer limit are read through addresses and storage bindings:
// variant address: SCENE_VIA_ADDRESS
// variant atomic_float_address: ATOMIC_FLOAT SCENE_VIA_ADDRESS
#version 460
#extension GL_GOOGLE_include_directive : require

#include "render/pt_common.glsl"
#include "bvh/traverse.glsl"
#include "guide/guide.glsl"

void main() {
    uint i = queued_path(shadow_queue(pc.depth));  // the paths the shade pass gave shadow rays
    if (i == MISS) return;
    vec3 add = vec3(0.0);
    uint traced = 0u;
    for (uint k = 0u; k < pc.shadow_rays; ++k) {
        ShadowRay s = SHADOW_IN(i * pc.shadow_stride + k);
        if (s.contribution == vec3(0.0)) continue;
        traced += 1u;
        bool visible = trace_ray(g.scene, s.ray, true).tri == MISS;
        float learn = (visible && s.learn_weight > 0.0 && !isinf(s.learn_weight)) ? s.learn_weight : 0.0;
        if (visible) add += s.contribution;
        if (!FEATURE_GUIDE || s.cell == MISS) continue;
        // Occluded samples count too: an entry keeps its light's mean contribution, visibility in.
        guide_learn(guide_refs(), s.cell, s.light, learn);
        // Φ = cos · L / (p(x) · P(light)) for the b statistics.
        if (s.fb_share >= 0.0) guide_learn_b(guide_refs(), s.cell, learn / s.pmf, s.fb_share, s.q_share);
    }
    if (add != vec3(0.0)) path_add_radiance(i, add);
    // One path per pixel per sample: no other invocation touches this pixel's counter now.
    if (traced > 0u) accum2[PATH_IN(i).pixel].w += float(traced);
}
