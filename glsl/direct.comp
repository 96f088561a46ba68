// Direct lighting with one shadow ray per sample: camera ray, closest hit, emission, one light
// chosen uniformly, a point on it, an any-hit shadow ray, Lambert. Accumulates into `radiance`.
#version 460
#extension GL_GOOGLE_include_directive : require

#include "common.glsl"
#include "bvh.glsl"
#include "shading.glsl"

layout(std430, binding = 0) readonly buffer CameraBuf { Camera camera; };
layout(std430, binding = 1) buffer Radiance { vec4 radiance[]; };

layout(push_constant) uniform Push {
    SceneRefs scene;
    uint width;
    uint height;
    uint light_count;
    uint sample_index;
    uint seed;
    uint samples;
    uvec2 _pad;
} pc;

bool emits_toward(uint flags, vec3 n, vec3 w) {
    return (flags & MATERIAL_DOUBLE_SIDED) != 0u || dot(n, w) > 0.0;
}

// Radiance toward `wo` from lights, one light sample.
vec3 sample_direct(Surface s, vec3 albedo, inout Rng rng) {
    if (pc.light_count == 0u) return vec3(0.0);
    uint li = min(uint(rng_next(rng) * float(pc.light_count)), pc.light_count - 1u);
    float p_light = 1.0 / float(pc.light_count);
    Light light = LightArray(pc.scene.lights).l[li];
    uint kind = light.kind & 0xffu;
    vec3 target;
    vec3 le;
    float geometry;  // cos at the light / (distance² · pdf), without the cos at the surface
    if (kind == LIGHT_TRIANGLE) {
        float su = sqrt(rng_next(rng));
        float u2 = rng_next(rng);
        vec2 b = vec2(su * (1.0 - u2), su * u2);
        target = light.a.xyz + b.x * light.b.xyz + b.y * light.c.xyz;
        vec3 nl = normalize(cross(light.b.xyz, light.c.xyz));
        vec3 d = target - s.position;
        float dist2 = dot(d, d);
        vec3 w = d * inversesqrt(dist2);
        float cos_l = dot(nl, -w);
        if ((light.kind & LIGHT_TWO_SIDED) != 0u) cos_l = abs(cos_l);
        if (cos_l <= 0.0) return vec3(0.0);
        geometry = cos_l * light.a.w / dist2;  // pdf = 1/area
        le = light.emission;
    } else {
        target = light.a.xyz;
        vec3 d = target - s.position;
        float dist2 = dot(d, d);
        geometry = 1.0 / dist2;
        le = light.emission;
        if (kind == LIGHT_SPOT) {
            float cos_d = dot(light.b.xyz, -normalize(d));
            float cos_outer = light.b.w;
            float cos_inner = light.c.x;
            float ramp = clamp((cos_d - cos_outer) / max(cos_inner - cos_outer, 1e-4), 0.0, 1.0);
            le *= ramp * ramp;
        }
    }
    vec3 d = target - s.position;
    float dist = length(d);
    vec3 w = d / dist;
    float cos_s = dot(s.shading_normal, w);
    if (cos_s <= 0.0 || dot(s.geometric_normal, w) * dot(s.geometric_normal, s.shading_normal) <= 0.0) return vec3(0.0);
    vec3 origin = offset_origin(s.position, s.geometric_normal, w);
    vec3 to_target = target - origin;
    float reach = length(to_target);
    Ray shadow = Ray(origin, 0.0, to_target / reach, reach * (1.0 - 1e-4));
    if (trace_ray(pc.scene, shadow, true).tri != MISS) return vec3(0.0);
    return albedo / PI * le * cos_s * geometry / p_light;
}

void main() {
    uint pixel = flat_invocation();
    if (pixel >= pc.width * pc.height) return;
    uint px = pixel % pc.width;
    uint py = pixel / pc.width;
    vec3 sum = vec3(0.0);
    for (uint k = 0u; k < pc.samples; ++k) {
        Rng rng = rng_seed(pixel, pc.sample_index + k, pc.seed);
        vec2 film = (vec2(px, py) + vec2(rng_next(rng), rng_next(rng))) / vec2(pc.width, pc.height);
        vec2 ndc = vec2(2.0 * film.x - 1.0, 1.0 - 2.0 * film.y);
        vec3 dir = normalize(camera.forward.xyz + ndc.x * camera.right.xyz + ndc.y * camera.up.xyz);
        Ray ray = Ray(camera.origin.xyz, 0.0, dir, 1.0 / 0.0);
        Hit hit = trace_ray(pc.scene, ray, false);
        if (hit.tri == MISS) continue;
        Surface s = surface_at(pc.scene, hit);
        Material m = MaterialArray(pc.scene.materials).m[s.material];
        vec3 wo = -dir;
        if (emits_toward(m.flags, s.geometric_normal, wo)) sum += m.emission;
        // Shade the side the camera sees.
        if (dot(s.geometric_normal, wo) < 0.0) {
            s.geometric_normal = -s.geometric_normal;
            s.shading_normal = -s.shading_normal;
        }
        sum += sample_direct(s, m.base_color.rgb, rng);
    }
    radiance[pixel] += vec4(sum, float(pc.samples));
}
