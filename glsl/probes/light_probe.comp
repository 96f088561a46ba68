// Evaluates the light samplers on a batch of queries, for the tests against their Rust twins:
// mode 0 samples one light per query, mode 1 writes pmf(query, light) for every light.
#version 460
#extension GL_GOOGLE_include_directive : require

#include "common.glsl"
#include "lights/samplers.glsl"

struct Query {
    vec3 p;
    float u;
    vec3 n;
    uint _pad;
};

layout(std430, binding = 0) readonly buffer Queries { Query queries[]; };
layout(std430, binding = 1) writeonly buffer Samples { uvec2 samples[]; };  // (light, pmf bits)
layout(std430, binding = 2) writeonly buffer Pmfs { float pmfs[]; };

layout(push_constant) uniform Push {
    SamplerRefs light_sampler;
    uint query_count;
    uint mode;
    uvec2 _pad;
} pc;

void main() {
    uint i = flat_invocation();
    if (pc.mode == 0u) {
        if (i >= pc.query_count) return;
        Query q = queries[i];
        LightChoice c = light_sample(pc.light_sampler, q.p, q.n, q.u);
        samples[i] = uvec2(c.light, floatBitsToUint(c.pmf));
    } else {
        uint lights = pc.light_sampler.light_count;
        if (i >= pc.query_count * lights) return;
        Query q = queries[i / lights];
        pmfs[i] = light_pmf(pc.light_sampler, q.p, q.n, i % lights);
    }
}
