// A point on a light for next-event estimation, and what it emits toward the shading point
// (Rust twin: src/lights/point.rs).
#ifndef LIGHT_POINT_GLSL
#define LIGHT_POINT_GLSL

#include "layout.glsl"
#include "texture.glsl"
#include "render/features.glsl"
#include "lights/spherical.glsl"

// What an emitting material sends out at texture coordinates `uv`.
vec3 emitted(SceneRefs scene, Material m, vec2 uv) {
    vec3 e = m.emission;
    if (m.emissive_texture != MISS) e *= sample_texture(scene, m.emissive_texture, uv).rgb;
    return e;
}

// A point on `light` seen from `p`: direction, distance, incident radiance (or intensity / d²)
// and the solid-angle pdf of the point given the light (1 for delta lights).
struct LightPoint {
    vec3 wi;
    float dist;
    vec3 li;
    float pdf;
    bool delta;
};

// The solid-angle pdf with which sample_light_point picks the point of triangle `light` that lies
// dist2 away from p at cosine cos_l to the light's normal (MIS of a BSDF ray that hits it).
float triangle_point_pdf(Light light, vec3 p, float dist2, float cos_l, bool solid_angle) {
    bool parallelogram = (light.kind & LIGHT_PARALLELOGRAM) != 0u;
    SphericalLight s;
    if (solid_angle && spherical_light(light.a.xyz, light.b.xyz, light.c.xyz, parallelogram, p, s)) return 1.0 / s.area;
    return dist2 / (cos_l * light.a.w);
}

// A uniform point of a triangle as the weights of its second and third corners: Heitz's
// low-distortion map, the Rust twin's uniform_triangle (exact arithmetic, the same bits).
vec2 uniform_triangle(vec2 u) {
    if (u.x < u.y) {
        float b0 = u.x * 0.5;
        return vec2(b0, u.y - b0);
    }
    float b1 = u.y * 0.5;
    return vec2(u.x - b1, b1);
}

// On a triangle or parallelogram, uniform in the solid angle it subtends where that pays
// (spherical_light) when solid_angle, else uniform by area (uniform_triangle; a parallelogram's
// weights are u itself).
// What NEE from p finds at the point of barycentric weights b on area light `light`, drawn with
// the solid-angle pdf 1 / spherical_area where that is above 0, else by area: false where it
// cannot light p (Rust twin: area_point).
bool area_point(SceneRefs scene, Light light, vec3 p, vec2 b, float spherical_area, out LightPoint lp) {
    vec3 x = light.a.xyz + b.x * light.b.xyz + b.y * light.c.xyz;
    vec3 d = x - p;
    float dist2 = dot(d, d);
    if (dist2 <= 0.0) return false;
    lp.dist = sqrt(dist2);
    lp.wi = d / lp.dist;
    vec3 nl = normalize(cross(light.b.xyz, light.c.xyz));
    float cos_l = dot(nl, -lp.wi);
    if ((light.kind & LIGHT_TWO_SIDED) != 0u) cos_l = abs(cos_l);
    if (cos_l <= 0.0) return false;
    lp.pdf = spherical_area > 0.0 ? 1.0 / spherical_area : dist2 / (cos_l * light.a.w);
    uint tri = floatBitsToUint(light.b.w);
    TriIndices t = SCENE_INDICES(scene, tri);
    Material m = SCENE_MATERIAL(scene, t.material);
    vec2 uv = vec2(0.0);
    if (m.emissive_texture != MISS) {
        Vertex v0 = SCENE_VERTEX(scene, t.idx.x);
        Vertex v1 = SCENE_VERTEX(scene, t.idx.y);
        Vertex v2 = SCENE_VERTEX(scene, t.idx.z);
        uv = (1.0 - b.x - b.y) * vec2(v0.u, v0.v) + b.x * vec2(v1.u, v1.v) + b.y * vec2(v2.u, v2.v);
    }
    lp.li = emitted(scene, m, uv);
    lp.delta = false;
    return true;
}

// area_point of a point a photon left from (pt_photons.comp), the light's solid angle from p
// found as sample_light_point finds it. Twin: area_light_point.
bool area_light_point(SceneRefs scene, Light light, vec3 p, vec2 b, bool solid_angle, out LightPoint lp) {
    bool parallelogram = (light.kind & LIGHT_PARALLELOGRAM) != 0u;
    SphericalLight s;
    bool spherical = solid_angle && spherical_light(light.a.xyz, light.b.xyz, light.c.xyz, parallelogram, p, s);
    return area_point(scene, light, p, b, spherical ? s.area : 0.0, lp);
}

bool sample_light_point(SceneRefs scene, Light light, vec3 p, vec2 u, bool solid_angle, out LightPoint lp) {
    uint kind = light.kind & 0xffu;
    if (kind == LIGHT_TRIANGLE) {
        vec3 v0 = light.a.xyz;
        bool parallelogram = (light.kind & LIGHT_PARALLELOGRAM) != 0u;
        SphericalLight s;
        bool spherical = solid_angle && spherical_light(v0, light.b.xyz, light.c.xyz, parallelogram, p, s);
        vec2 b;
        if (spherical) {
            if (!spherical_light_sample(s, parallelogram, v0, light.b.xyz, light.c.xyz, p, u, b)) return false;
        } else {
            b = parallelogram ? u : uniform_triangle(u);
        }
        return area_point(scene, light, p, b, spherical ? s.area : 0.0, lp);
    }
    if (!FEATURE_PUNCTUAL) return false;  // every light is a triangle: the rest is compiled out
    vec3 d = light.a.xyz - p;
    float dist2 = dot(d, d);
    if (dist2 <= 0.0) return false;
    lp.dist = sqrt(dist2);
    lp.wi = d / lp.dist;
    lp.li = light.emission / dist2;
    if (kind == LIGHT_SPOT) {
        float cos_d = dot(light.b.xyz, -lp.wi);
        float ramp = clamp((cos_d - light.b.w) / max(light.c.x - light.b.w, 1e-4), 0.0, 1.0);
        lp.li *= ramp * ramp;
    }
    lp.pdf = 1.0;
    lp.delta = true;
    return true;
}

#endif
