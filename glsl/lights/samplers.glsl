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
    if (FEATURE_PUNCTUAL && (node.flags & LIGHT_NODE_SPOT) != 0u) {
        // A spot's own falloff instead of the cone bound's (SpotRamp::falloff); folded away
        // where the scene has no punctual lights (llvmpipe runs both sides of a branch).
        float ramp = min(max((cos_theta_w - node.spot_cos_outer) * node.spot_inv_width, 0.0), 1.0);
        cos_theta_p = ramp * ramp;
        if (cos_theta_p <= 0.0) return 0.0;
    } else if (cos_theta_p <= node.cos_theta_e) {
        return 0.0;
    }
    float importance = node.phi * cos_theta_p / d2;
    if (n != vec3(0.0)) {
        // One-sided (pbrt-v4 takes |cos| for BSDFs that transmit): a light sample below n, the
        // geometric normal turned toward the viewer, contributes nothing (see bounds.rs).
        float cos_theta_i = -dot(wi, n);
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

// The probabilities of inner `node`'s children (0 past its count): each one's importance over
// their sum; an even split where the parent was important but none of its children is, and at
// the root all zero: no light can contribute (see src/lights/hierarchy.rs,
// split_probabilities). Each importance lands in its lane by selects: lavapipe turns a
// dynamically indexed vector into scalar scatters and gathers.
vec4 child_probabilities(SamplerRefs s, LightNode node, vec3 p, vec3 n, bool at_root) {
    uint count = (node.flags >> LIGHT_NODE_CHILDREN_SHIFT) & 7u;
    vec4 importance = vec4(0.0);
    // A loop to the count, not four calls: lavapipe runs both sides of a branch, but a loop only
    // while any lane is in it (a Cornell box's two lights are one node of two).
    for (uint j = 0u; j < count; ++j) {
        float i = light_node_importance(SAMPLER_NODE(s, node.child_or_light + j), p, n);
        importance = vec4(j == 0u ? i : importance.x, j == 1u ? i : importance.y, j == 2u ? i : importance.z,
                          j == 3u ? i : importance.w);
    }
    float sum = ((importance.x + importance.y) + importance.z) + importance.w;
    float even = at_root ? 0.0 : 1.0 / float(count);
    return sum > 0.0 ? importance / sum : vec4(even, even, count > 2u ? even : 0.0, count > 3u ? even : 0.0);
}

// prob[j], without indexing a vector at run time.
float probability_of(vec4 prob, uint j) {
    return j == 0u ? prob.x : j == 1u ? prob.y : j == 2u ? prob.z : prob.w;
}

// The child u picks with probabilities `prob` (intervals of [0, 1) in child order; 0 past the
// count), u rescaled to its interval; past the last interval (rounding), the last child with any
// probability at the top of its interval. Twin: pick_child, whose running sum `below` is b1–b3.
uint pick_child(vec4 prob, inout float u) {
    float b1 = 0.0 + prob.x;
    float b2 = b1 + prob.y;
    float b3 = b2 + prob.z;
    uint j;
    float below;
    if (prob.x > 0.0 && u < prob.x) {
        j = 0u;
        below = 0.0;
    } else if (prob.y > 0.0 && u < b1 + prob.y) {
        j = 1u;
        below = b1;
    } else if (prob.z > 0.0 && u < b2 + prob.z) {
        j = 2u;
        below = b2;
    } else if (prob.w > 0.0 && u < b3 + prob.w) {
        j = 3u;
        below = b3;
    } else {
        u = ONE_MINUS_EPSILON;
        return prob.w > 0.0 ? 3u : prob.z > 0.0 ? 2u : prob.y > 0.0 ? 1u : 0u;
    }
    u = min((u - below) / probability_of(prob, j), ONE_MINUS_EPSILON);
    return j;
}

// One root-to-leaf walk of the 4-wide tree: toward the leaf of `trail` where `follow` (the pmf of
// its light), else down the children u picks (a sample). One loop for both, so that an 8-lane
// vector of lavapipe in which some lanes sample and some evaluate a pmf walks the tree once, not
// twice. A walk whose pmf is 0 (none of the root's children important: no light can contribute)
// returns MISS; a root that is a leaf (one light) is taken where it is important.
LightChoice hierarchy_walk(SamplerRefs s, vec3 p, vec3 n, float u, bool follow, uvec2 trail) {
    uint index = 0u;
    float pmf = 1.0;
    for (uint depth = 0u; depth <= LIGHT_TREE_MAX_DEPTH; ++depth) {
        LightNode node = SAMPLER_NODE(s, index);
        if ((node.flags & LIGHT_NODE_LEAF) != 0u) {
            if (depth == 0u && light_node_importance(node, p, n) == 0.0) pmf = 0.0;
            return LightChoice(pmf > 0.0 ? node.child_or_light : MISS, pmf);
        }
        vec4 prob = child_probabilities(s, node, p, n, depth == 0u);
        uint picked = pick_child(prob, u);
        uint j = follow ? ((depth < 16u ? (trail.x >> (2u * depth)) : (trail.y >> (2u * depth - 32u))) & 3u) : picked;
        pmf *= probability_of(prob, j);
        index = node.child_or_light + j;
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

// The light the alias table picks with u (bound whatever the render's sampler: photons leave
// the lights by power, pt_photons.comp). Twin: PowerSampler::sample.
uint power_pick(SamplerRefs s, float u) {
    float scaled = u * float(s.light_count);
    uint i = min(uint(scaled), s.light_count - 1u);
    AliasEntry e = SAMPLER_ALIAS(s, i);
    return (scaled - float(i)) < e.prob ? i : e.alias;
}

LightChoice light_sample(SamplerRefs s, vec3 p, vec3 n, float u) {
    uint count = s.light_count;
    if (count == 0u) return LightChoice(MISS, 0.0);
    if (sampler_kind(s) == SAMPLER_HIERARCHY) return hierarchy_sample(s, p, n, u);
    if (sampler_kind(s) == SAMPLER_POWER) {
        uint light = power_pick(s, u);
        return LightChoice(light, SAMPLER_ALIAS(s, light).pmf);
    }
    uint i = min(uint(u * float(count)), count - 1u);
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
