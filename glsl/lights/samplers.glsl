// The light samplers behind one interface: light_sample(ctx, u) and light_pmf(ctx, light).
// Rust twins: src/lights/{uniform,power,hierarchy,bounds}.rs; keep the arithmetic in step.
#ifndef LIGHT_SAMPLERS_GLSL
#define LIGHT_SAMPLERS_GLSL

#include "layout.glsl"
#include "render/features.glsl"

const float ONE_MINUS_EPSILON = 0.99999994;

float safe_sqrt(float x) { return sqrt(max(x, 0.0)); }

float cos_sub_clamped(float sin_a, float cos_a, float sin_b, float cos_b) {
    return cos_a > cos_b ? 1.0 : cos_a * cos_b + sin_a * sin_b;
}

float sin_sub_clamped(float sin_a, float cos_a, float sin_b, float cos_b) {
    return cos_a > cos_b ? 0.0 : sin_a * cos_b - cos_a * sin_b;
}

vec3 normalize_or_zero(vec3 v) {
    float l2 = dot(v, v);
    return l2 > 0.0 ? v * inversesqrt(l2) : vec3(0.0);
}

// Conty & Kulla's importance of a light cluster at p with normal n (zero: no cosine bound).
float light_node_importance(LightNode node, vec3 p, vec3 n) {
    if (node.phi <= 0.0) return 0.0;
    vec3 pc = (node.bmin + node.bmax) * 0.5;
    float radius = length(node.bmax - node.bmin) * 0.5;
    vec3 dp = p - pc;
    float dist2 = dot(dp, dp);
    float d2 = max(dist2, radius);
    vec3 wi = normalize_or_zero(dp);
    float cos_theta_w = dot(node.w, wi);
    if ((node.flags & LIGHT_NODE_TWO_SIDED) != 0u) cos_theta_w = abs(cos_theta_w);
    float sin_theta_w = safe_sqrt(1.0 - cos_theta_w * cos_theta_w);
    float cos_theta_b = dist2 < radius * radius ? -1.0 : safe_sqrt(1.0 - radius * radius / dist2);
    float sin_theta_b = safe_sqrt(1.0 - cos_theta_b * cos_theta_b);
    float sin_theta_o = safe_sqrt(1.0 - node.cos_theta_o * node.cos_theta_o);
    float cos_theta_x = cos_sub_clamped(sin_theta_w, cos_theta_w, sin_theta_o, node.cos_theta_o);
    float sin_theta_x = sin_sub_clamped(sin_theta_w, cos_theta_w, sin_theta_o, node.cos_theta_o);
    float cos_theta_p = cos_sub_clamped(sin_theta_x, cos_theta_x, sin_theta_b, cos_theta_b);
    if (cos_theta_p <= node.cos_theta_e) return 0.0;
    float importance = node.phi * cos_theta_p / d2;
    if (n != vec3(0.0)) {
        float cos_theta_i = abs(dot(wi, n));
        float sin_theta_i = safe_sqrt(1.0 - cos_theta_i * cos_theta_i);
        importance *= cos_sub_clamped(sin_theta_i, cos_theta_i, sin_theta_b, cos_theta_b);
    }
    return max(importance, 0.0);
}

// The sampler's kind: fixed by the pipeline where it specialises FEATURE_SAMPLER (the other kinds'
// code folds away), else read from the refs.
uint sampler_kind(SamplerRefs s) {
    return FEATURE_SAMPLER == 0xffffffffu ? s.kind : FEATURE_SAMPLER;
}

struct LightChoice {
    uint light;  // MISS when no light can contribute
    float pmf;
};

// Probability of descending into the first child; an even split where the parent was important
// but neither child is (see src/lights/hierarchy.rs).
float first_child_probability(SamplerRefs s, uint c0, uint c1, vec3 p, vec3 n) {
    float i0 = light_node_importance(SAMPLER_NODE(s, c0), p, n);
    float i1 = light_node_importance(SAMPLER_NODE(s, c1), p, n);
    return i0 + i1 > 0.0 ? i0 / (i0 + i1) : 0.5;
}

// One root-to-leaf walk: toward the leaf of `trail` where `follow` (the pmf of its light), else
// down the children u picks (a sample). One loop for both, so that an 8-lane vector of lavapipe in
// which some lanes sample and some evaluate a pmf walks the tree once, not twice.
LightChoice hierarchy_walk(SamplerRefs s, vec3 p, vec3 n, float u, bool follow, uvec2 trail) {
    if (light_node_importance(SAMPLER_NODE(s, 0u), p, n) == 0.0) return LightChoice(MISS, 0.0);
    uint index = 0u;
    float pmf = 1.0;
    for (uint depth = 0u; depth <= LIGHT_TREE_MAX_DEPTH; ++depth) {
        LightNode node = SAMPLER_NODE(s, index);
        if ((node.flags & LIGHT_NODE_LEAF) != 0u) return LightChoice(node.child_or_light, pmf);
        uint c0 = index + 1u;
        uint c1 = node.child_or_light;
        float p0 = first_child_probability(s, c0, c1, p, n);
        bool second = follow ? ((depth < 32u ? (trail.x >> depth) : (trail.y >> (depth - 32u))) & 1u) == 1u : !(u < p0);
        if (second) {
            index = c1;
            u = min((u - p0) / (1.0 - p0), ONE_MINUS_EPSILON);
            pmf *= 1.0 - p0;
        } else {
            index = c0;
            u = min(u / p0, ONE_MINUS_EPSILON);
            pmf *= p0;
        }
    }
    return LightChoice(MISS, 0.0);
}

LightChoice hierarchy_sample(SamplerRefs s, vec3 p, vec3 n, float u) {
    return hierarchy_walk(s, p, n, u, false, NO_TRAIL);
}

float hierarchy_pmf(SamplerRefs s, vec3 p, vec3 n, uint light) {
    uvec2 trail = SAMPLER_TRAIL(s, light);
    return trail == NO_TRAIL ? 0.0 : hierarchy_walk(s, p, n, 0.0, true, trail).pmf;
}

LightChoice light_sample(SamplerRefs s, vec3 p, vec3 n, float u) {
    uint count = s.light_count;
    if (count == 0u) return LightChoice(MISS, 0.0);
    if (sampler_kind(s) == SAMPLER_HIERARCHY) return hierarchy_sample(s, p, n, u);
    float scaled = u * float(count);
    uint i = min(uint(scaled), count - 1u);
    if (sampler_kind(s) == SAMPLER_POWER) {
        AliasEntry e = SAMPLER_ALIAS(s, i);
        uint light = (scaled - float(i)) < e.prob ? i : e.alias;
        return LightChoice(light, SAMPLER_ALIAS(s, light).pmf);
    }
    return LightChoice(i, 1.0 / float(count));
}

float light_pmf(SamplerRefs s, vec3 p, vec3 n, uint light) {
    if (light >= s.light_count) return 0.0;
    if (sampler_kind(s) == SAMPLER_HIERARCHY) return hierarchy_pmf(s, p, n, light);
    if (sampler_kind(s) == SAMPLER_POWER) return SAMPLER_ALIAS(s, light).pmf;
    return 1.0 / float(s.light_count);
}

// light_pmf of `light` where `evaluate`, else light_sample with u: what a mixture needs of its
// fallback, in one call so that the hierarchy is walked once for lanes of either kind.
LightChoice light_sample_or_pmf(SamplerRefs s, vec3 p, vec3 n, float u, bool evaluate, uint light) {
    if (s.light_count == 0u) return LightChoice(evaluate ? light : MISS, 0.0);
    if (sampler_kind(s) != SAMPLER_HIERARCHY) {
        return evaluate ? LightChoice(light, light_pmf(s, p, n, light)) : light_sample(s, p, n, u);
    }
    uvec2 trail = evaluate && light < s.light_count ? SAMPLER_TRAIL(s, light) : NO_TRAIL;
    if (evaluate && trail == NO_TRAIL) return LightChoice(light, 0.0);
    LightChoice c = hierarchy_walk(s, p, n, u, evaluate, trail);
    return evaluate ? LightChoice(light, c.pmf) : c;
}

#endif
