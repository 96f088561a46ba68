// Path tracer, a guided render's photons (--guide-photons), once per learning iteration before its
// build: each leaves a light chosen by power, travels to its first hit, and the learning cells
// there (both halves') learn its light with the weight the NEE sample of the hit point toward the
// photon's origin would have learned — a visible one. One invocation per photon. Rust twin:
// Tracer::learn_photon in src/render/cpu.rs, the emission src/guide/photons.rs.
// Float atomics where the device has them (see atomic_float.glsl):
// variant atomic_float: ATOMIC_FLOAT
// Arrays beyond the device's texel buffer limit are read through addresses and storage bindings:
// variant address: SCENE_VIA_ADDRESS
// variant atomic_float_address: ATOMIC_FLOAT SCENE_VIA_ADDRESS
#version 460
#extension GL_GOOGLE_include_directive : require

#include "render/pt_common.glsl"
#include "render/shading.glsl"
#include "bsdf.glsl"
#include "texture.glsl"
#include "lights/samplers.glsl"
#include "lights/point.glsl"
#include "bvh/traverse.glsl"
#include "guide/guide.glsl"

// The numbers of a photon (photon_number's k): the light, five for the emission
// (guide::photons::EMISSION_NUMBERS: the point's two, the direction's two, a two-sided light's
// side), then the cells' jitter.
const uint PHOTON_LIGHT_NUMBER = 0u;
const uint PHOTON_JITTER_NUMBER = 6u;

float photon_u(uint index, uint k) { return photon_number(pc.seed, pc.sample_index, index, k); }

// A uniform direction on the unit sphere (twin: photons::uniform_sphere).
vec3 uniform_sphere(float u1, float u2) {
    float z = 1.0 - 2.0 * u1;
    float r = sqrt(max(1.0 - z * z, 0.0));
    float phi = 2.0 * PI * u2;
    return vec3(r * cos(phi), r * sin(phi), z);
}

void main() {
    uint index = flat_invocation();  // pc.path_count photons from 0
    if (index >= pc.path_count) return;
    GuideRefs gr = guide_refs();
    if (!FEATURE_GUIDE || (pc.guide_flags & GUIDE_LEARN) == 0u || guide_stepped_aside(gr, pc.sample_index)) return;
    SamplerRefs lights = sampler_refs();
    if (lights.light_count == 0u) return;
    uint light_index = power_pick(lights, photon_u(index, PHOTON_LIGHT_NUMBER));
    Light light = SCENE_LIGHT(g.scene, light_index);

    // Where it leaves and which way (twin: guide::photons::emit).
    bool area = (light.kind & 0xffu) == LIGHT_TRIANGLE;
    vec2 b = vec2(0.0);
    vec3 origin;
    vec3 dir;
    if (area) {
        vec2 u = vec2(photon_u(index, 1u), photon_u(index, 2u));
        b = (light.kind & LIGHT_PARALLELOGRAM) != 0u ? u : uniform_triangle(u);
        vec3 side = normalize(cross(light.b.xyz, light.c.xyz));
        if ((light.kind & LIGHT_TWO_SIDED) != 0u && photon_u(index, 5u) < 0.5) side = -side;
        vec3 t;
        vec3 s;
        basis(side, t, s);
        vec3 local = cosine_hemisphere(vec2(photon_u(index, 3u), photon_u(index, 4u)));
        dir = normalize(local.x * t + local.y * s + local.z * side);
        origin = offset_origin(light.a.xyz + b.x * light.b.xyz + b.y * light.c.xyz, side, dir);
    } else {
        if (!FEATURE_PUNCTUAL) return;
        dir = uniform_sphere(photon_u(index, 3u), photon_u(index, 4u));
        origin = light.a.xyz;
    }
    Hit hit = trace_ray(g.scene, Ray(origin, 0.0, dir, 1.0 / 0.0), false);
    if (hit.tri == MISS) return;

    // The hit, shaded on the side the photon arrived from, and the light's point seen from there.
    Surface sf = surface_at(g.scene, hit);
    vec3 p = sf.position;
    vec3 ng = sf.geometric_normal;
    vec3 ns = sf.shading_normal;
    if (dot(ng, dir) > 0.0) {
        ng = -ng;
        ns = -ns;
    }
    LightPoint lp;
    bool seen = area ? area_light_point(g.scene, light, p, b, (pc.flags & PT_SOLID_ANGLE) != 0u, lp)
                     : sample_light_point(g.scene, light, p, vec2(0.0), false, lp);
    if (!seen) return;
    // Seen from the camera where it is on the lit side, else head-on: a camera vertex's wo.
    vec3 camera = camera_origin();
    vec3 to_camera = camera - p;
    float camera_distance = length(to_camera);
    to_camera = camera_distance > 0.0 ? to_camera / camera_distance : vec3(0.0);
    vec3 wo = dot(ng, to_camera) > 0.0 ? to_camera : ng;
    Material m = SCENE_MATERIAL(g.scene, sf.material);
    vec3 base = m.base_color.rgb;
    if (m.base_color_texture != MISS) base *= sample_texture(g.scene, m.base_color_texture, sf.uv).rgb;
    bool lambert_only = (pc.flags & PT_LAMBERT_ONLY) != 0u || !FEATURE_GLTF_MATERIALS;
    Bsdf bsdf = make_bsdf(base, lambert_only ? 0.0 : m.metallic, m.roughness, lambert_only);
    vec3 tx;
    vec3 ty;
    basis(ns, tx, ty);
    vec3 wo_local = vec3(dot(wo, tx), dot(wo, ty), dot(wo, ns));
    vec3 wi_local = vec3(dot(lp.wi, tx), dot(lp.wi, ty), dot(lp.wi, ns));
    float bsdf_pdf;
    vec3 f = bsdf_eval_pdf(bsdf, wo_local, wi_local, bsdf_pdf);
    if (dot(ng, lp.wi) <= 0.0 || f == vec3(0.0) || lp.li == vec3(0.0)) return;
    float weight = guide_learn_weight(pc.guide_flags, f, lp.li, wi_local.z, lp.pdf);
    if (!(weight > 0.0) || isinf(weight)) return;

    // The cells a camera vertex here would learn into: a later vertex's, and the camera's own where
    // a narrow lobe gives it finer ones; both halves'.
    vec2 jitter = vec2(photon_u(index, PHOTON_JITTER_NUMBER), photon_u(index, PHOTON_JITTER_NUMBER + 1u));
    uint deeper = guide_vertex_layer(gr, bsdf, 1u);
    uint first = guide_vertex_layer(gr, bsdf, 0u);
    uint halves = (gr.flags & GUIDE_SPLIT) != 0u ? 2u : 1u;
    for (uint l = 0u; l < (first == deeper ? 1u : 2u); ++l) {
        for (uint h = 0u; h < halves; ++h) {
            uint cell = guide_learning_cell(gr, camera, p, ng, wo, l == 0u ? deeper : first, h, jitter);
            if (cell != MISS) guide_learn(gr, cell, light_index, weight);
        }
    }
}
