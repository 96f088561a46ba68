// Surface data at a hit and the light-sampling geometry shared by the passes.
#ifndef SHADING_GLSL
#define SHADING_GLSL

#include "layout.glsl"

struct Surface {
    vec3 position;
    vec3 geometric_normal;  // CCW front face, unit
    vec3 shading_normal;    // interpolated, unit
    vec2 uv;
    uint material;
};

Surface surface_at(SceneRefs scene, Hit hit) {
    TriIndices tri = SCENE_INDICES(scene, hit.tri);
    Vertex a = SCENE_VERTEX(scene, tri.idx.x);
    Vertex b = SCENE_VERTEX(scene, tri.idx.y);
    Vertex c = SCENE_VERTEX(scene, tri.idx.z);
    float w = 1.0 - hit.u - hit.v;
    Surface s;
    s.position = w * a.position + hit.u * b.position + hit.v * c.position;
    s.geometric_normal = normalize(cross(b.position - a.position, c.position - a.position));
    vec3 n = w * a.normal + hit.u * b.normal + hit.v * c.normal;
    s.shading_normal = dot(n, n) > 0.0 ? normalize(n) : s.geometric_normal;
    s.uv = w * vec2(a.u, a.v) + hit.u * vec2(b.u, b.v) + hit.v * vec2(c.u, c.v);
    s.material = tri.material;
    return s;
}

// The probability that a path whose throughput's largest channel is m goes on: √m as Cycles, or m
// as pbrt-v4 with PT_ROULETTE_LINEAR (twin: Roulette::survival in src/render/roulette.rs).
float roulette_survival(uint flags, float m) {
    return (flags & PT_ROULETTE_LINEAR) != 0u ? m : sqrt(m);
}

// Whether roulette may cut a path at vertex `depth` (0: the camera ray's hit; twin:
// Roulette::plays_at).
bool roulette_plays(uint flags, uint depth) {
    return depth + 1u >= (flags >> PT_ROULETTE_START_SHIFT);
}

// Offset along the normal on the side of `toward`, scaled to the coordinates' magnitude so that
// far-away geometry does not self-intersect.
vec3 offset_origin(vec3 p, vec3 n, vec3 toward) {
    float scale = 1e-4 * max(1.0, max(abs(p.x), max(abs(p.y), abs(p.z))));
    return p + (dot(n, toward) >= 0.0 ? n : -n) * scale;
}

#endif
