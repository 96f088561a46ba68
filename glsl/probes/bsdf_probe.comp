// For the tests against src/bsdf.rs: per query, a BSDF sample for (wo, u) with its pdf and value,
// and the value and pdf at a given pair (wo, wi) and at the swapped pair (reciprocity).
#version 460
#extension GL_GOOGLE_include_directive : require

#include "common.glsl"
#include "bsdf.glsl"

struct BsdfQuery {
    vec3 base_color;
    float metallic;
    vec3 wo;
    float roughness;
    vec3 u;
    uint lambert;
    vec3 wi;
    uint _pad;
};

struct BsdfResult {
    vec3 sampled;      // the sampled wi (0 when none)
    float sampled_pdf;
    vec3 sampled_f;
    uint ok;
    vec3 f;            // at (wo, wi)
    float pdf;
    vec3 f_swapped;    // at (wi, wo)
    float pdf_swapped;
};

layout(std430, binding = 0) readonly buffer Queries { BsdfQuery queries[]; };
layout(std430, binding = 1) writeonly buffer Results { BsdfResult results[]; };

layout(push_constant) uniform Push { uint count; } pc;

void main() {
    uint i = flat_invocation();
    if (i >= pc.count) return;
    BsdfQuery q = queries[i];
    Bsdf b = make_bsdf(q.base_color, q.metallic, q.roughness, q.lambert != 0u);
    BsdfResult r;
    vec3 wi;
    bool ok = bsdf_sample(b, q.wo, q.u, wi);
    r.ok = ok ? 1u : 0u;
    r.sampled = ok ? wi : vec3(0.0);
    r.sampled_pdf = ok ? bsdf_pdf(b, q.wo, wi) : 0.0;
    r.sampled_f = ok ? bsdf_eval(b, q.wo, wi) : vec3(0.0);
    // The fused form the path tracer uses; the swapped pair below goes through the separate ones.
    r.f = bsdf_eval_pdf(b, q.wo, q.wi, r.pdf);
    r.f_swapped = bsdf_eval(b, q.wi, q.wo);
    r.pdf_swapped = bsdf_pdf(b, q.wi, q.wo);
    results[i] = r;
}
