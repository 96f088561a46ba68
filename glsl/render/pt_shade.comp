// Path tracer, pass 3: at every live path's hit — emission (MIS-weighted after a BSDF bounce),
// next-event estimation with K light samples (written as shadow rays), BSDF sampling for the
// continuation, Russian roulette. Rust twin: src/render/cpu.rs.
// Arrays beyond the device's texel buffer limit are read through addresses and storage bindings:
// variant address: SCENE_VIA_ADDRESS
// Textures, the glTF material model, the guide and the path space filter are compiled out where a
// render does not use them (render/features.glsl).
#version 460
#extension GL_GOOGLE_include_directive : require

#include "render/pt_common.glsl"
#include "render/shading.glsl"
#include "bsdf.glsl"
#include "texture.glsl"
#include "lights/samplers.glsl"
#include "lights/point.glsl"
#include "guide/guide.glsl"
#include "render/psf.glsl"

float power_heuristic(float a, float b) {
    float a2 = a * a;
    float b2 = b * b;
    return a2 + b2 > 0.0 ? a2 / (a2 + b2) : 0.0;
}

bool emits_toward(Material m, vec3 n, vec3 w) {
    return (m.flags & MATERIAL_DOUBLE_SIDED) != 0u || dot(n, w) > 0.0;
}

void main() {
    uint i = live_path();
    if (i == MISS) return;
    uint k_count = pc.shadow_rays;
    uint first_shadow = i * pc.shadow_stride;
    for (uint k = 0u; k < k_count; ++k) shadow_out_none(first_shadow + k);
    PathState path = PATH_IN(i);
    if ((path.flags & PATH_ALIVE) == 0u) return;
    Hit hit = HIT_IN(i);
    if (hit.tri == MISS) {  // no environment light: the path ends
        paths[i].flags = 0u;
        return;
    }
    PathRng rng = path_rng_at(path.pixel, pc.sample_index, path.rng);
    Surface s = surface_at(g.scene, hit);
    Material m = SCENE_MATERIAL(g.scene, s.material);
    vec3 wo = -path.ray.dir;

    // Emission: in full from the camera, MIS-weighted against NEE after a BSDF bounce.
    if (m.emission != vec3(0.0) && emits_toward(m, s.geometric_normal, wo)) {
        vec3 le = emitted(g.scene, m, s.uv);
        float weight = 1.0;
        uint light = SCENE_TRI_LIGHT(g.scene, hit.tri);
        if (pc.depth > 0u && light != MISS) {
            Light l = SCENE_LIGHT(g.scene, light);
            float cos_l = abs(dot(s.geometric_normal, wo));
            // The pmf NEE had at the previous vertex: same cell, same fallback; the distance from
            // the point NEE measures from (the ray started at an offset of it).
            vec3 from_prev = s.position - path.prev_p;
            float pdf_light = guided_pmf(guide_refs(), sampler_refs(), path.prev_cell, path.prev_p, path.prev_n, light)
                            * triangle_point_pdf(l, path.prev_p, dot(from_prev, from_prev), cos_l,
                                                 (pc.flags & PT_SOLID_ANGLE) != 0u);
            weight = power_heuristic(path.prev_bsdf_pdf, float(k_count) * pdf_light);
        }
        path.radiance += path.throughput * le * weight;
    }
    if (pc.depth >= pc.max_depth) {  // pbrt-v4's maxDepth: D = 1 is direct light only
        path.flags = 0u;
        path_out(i, path);
        return;
    }

    // Shade the side the ray arrived from.
    vec3 ng = s.geometric_normal;
    vec3 ns = s.shading_normal;
    if (dot(ng, wo) < 0.0) {
        ng = -ng;
        ns = -ns;
    }
    vec3 base = m.base_color.rgb;
    if (m.base_color_texture != MISS) base *= sample_texture(g.scene, m.base_color_texture, s.uv).rgb;
    bool lambert_only = (pc.flags & PT_LAMBERT_ONLY) != 0u || !FEATURE_GLTF_MATERIALS;
    Bsdf bsdf = make_bsdf(base, lambert_only ? 0.0 : m.metallic, m.roughness, lambert_only);
    vec3 tx;
    vec3 ty;
    basis(ns, tx, ty);
    vec3 wo_local = vec3(dot(wo, tx), dot(wo, ty), dot(wo, ns));

    // The vertex's cell: learning claims it; sampling uses it if the snapshot has learned it.
    uint learn_cell = MISS;
    uint sample_cell = MISS;
    if (FEATURE_GUIDE && guide_enabled(guide_refs()) && !guide_stepped_aside(guide_refs(), pc.sample_index)) {
        vec2 u_jitter = vec2(path_rng_pixel(rng, 0u), path_rng_pixel(rng, 1u));
        learn_cell = guide_lookup(guide_refs(), camera_origin(), s.position, ng, wo, guide_vertex_layer(guide_refs(), bsdf, pc.depth),
                                  pixel_half(path.pixel, pc.width), u_jitter, sample_cell);
        if ((pc.guide_flags & GUIDE_LEARN) == 0u) learn_cell = MISS;
    }

    // The first vertex diffuse enough is the path's filter vertex (render/psf.glsl).
    if (FEATURE_PSF && psf_enabled(g.psf) && (path.flags & PATH_FILTERED) == 0u && psf_filters_at(bsdf, g.psf.min_alpha)) {
        path.flags |= PATH_FILTERED;
        vec2 u = vec2(path_rng_side(rng, PSF_JITTER_SIDE), path_rng_side(rng, PSF_JITTER_SIDE + 1u));
        PSF_VERTEX(g.psf, i) = psf_vertex(psf_grid(g.psf, camera_origin()), s.position, ng, wo, u,
                                          path.radiance, path.throughput, psf_albedo(bsdf));
    }

    // Next-event estimation: K lights from the sampler, one shadow ray each.
    bool any_shadow = false;
    // The K light choices at a vertex are one systematic sample: past the first, a ray's light
    // number is a step from the first's, for every sampler but the alias table (its coin would
    // be the same for all K; SamplerKind::stratifies_systematic_numbers). The warm-up's extra
    // rays draw no dimensions, so every iteration keeps the same ones: their points take side
    // numbers, and their lights always a step (only the guided samplers warm up, and their
    // fallbacks are not the alias table).
    bool systematic_choices = sampler_refs().kind != SAMPLER_POWER;
    float first_u_light = 0.0;
    for (uint k = 0u; k < k_count; ++k) {
        bool stratified = k < pc.stratified_rays;
        uint side = 2u + 3u * k;
        vec3 u_sample = stratified ? path_rng_light_sample(rng)
                                   : vec3(0.0, path_rng_side(rng, side + 1u), path_rng_side(rng, side + 2u));
        if (k == 0u) first_u_light = u_sample.x;
        bool stepped = k > 0u && (systematic_choices || !stratified);
        float u_light = stepped ? systematic_light_number(first_u_light, k, k_count) : u_sample.x;
        vec2 u_point = u_sample.yz;
        float fb;
        float q;
        LightChoice choice = guided_sample(guide_refs(), sampler_refs(), sample_cell, s.position, ng, u_light, fb, q);
        if (choice.light == MISS || choice.pmf <= 0.0) continue;
        Light light = SCENE_LIGHT(g.scene, choice.light);
        LightPoint lp;
        if (!sample_light_point(g.scene, light, s.position, u_point, (pc.flags & PT_SOLID_ANGLE) != 0u, lp)) continue;
        if (dot(ng, lp.wi) <= 0.0) continue;
        vec3 wi_local = vec3(dot(lp.wi, tx), dot(lp.wi, ty), dot(lp.wi, ns));
        float bsdf_pdf_wi;
        vec3 f = bsdf_eval_pdf(bsdf, wo_local, wi_local, bsdf_pdf_wi);
        if (f == vec3(0.0) || lp.li == vec3(0.0)) continue;
        float pdf_light = choice.pmf * lp.pdf;
        float weight = lp.delta ? 1.0 : power_heuristic(float(k_count) * pdf_light, bsdf_pdf_wi);
        vec3 contribution = path.throughput * f * wi_local.z * lp.li * weight / (pdf_light * float(k_count));
        vec3 origin = offset_origin(s.position, ng, lp.wi);
        vec3 target = s.position + lp.wi * lp.dist;
        vec3 to_target = target - origin;
        float reach = length(to_target);
        // What the cell learns if the ray gets through (its entry keeps the mean over the samples
        // that drew the light).
        float learn = guide_learn_weight(pc.guide_flags, f, lp.li, wi_local.z, lp.pdf);
        // For the cell's b statistics: the light's fallback pmf and q, as shares of its pmf.
        float fb_share = -1.0;
        float q_share = 0.0;
        if (learn_cell != MISS && sample_cell != MISS && (pc.guide_flags & GUIDE_LEARN_B) != 0u) {
            fb_share = fb / choice.pmf;
            q_share = q / choice.pmf;
        }
        any_shadow = true;
        shadow_out(first_shadow + k, ShadowRay(Ray(origin, 0.0, to_target / reach, reach * (1.0 - 1e-4)),
                                               contribution, choice.light, learn_cell, learn, choice.pmf, fb_share,
                                               q_share, 0u, 0u, 0u));
    }

    // Continue by BSDF sampling.
    vec3 u_bsdf = path_rng_3d(rng);
    vec3 wi_local;
    bool alive = bsdf_sample(bsdf, wo_local, u_bsdf, wi_local);
    vec3 wi = wi_local.x * tx + wi_local.y * ty + wi_local.z * ns;
    float pdf = 0.0;
    vec3 f = alive ? bsdf_eval_pdf(bsdf, wo_local, wi_local, pdf) : vec3(0.0);
    alive = alive && pdf > 0.0 && dot(ng, wi) > 0.0 && f != vec3(0.0);
    if (alive) {
        path.throughput *= f * wi_local.z / pdf;
        float survival = roulette_survival(pc.flags, max(path.throughput.x, max(path.throughput.y, path.throughput.z)));
        if (survival < 1.0 && roulette_plays(pc.flags, pc.depth)) {
            float q = max(0.0, 1.0 - survival);
            if (path_rng_next(rng) < q) alive = false;
            else path.throughput /= 1.0 - q;
        }
    }
    path.flags = (alive ? PATH_ALIVE : 0u) | (path.flags & PATH_FILTERED);
    path.ray = Ray(offset_origin(s.position, ng, wi), 0.0, wi, 1.0 / 0.0);
    path.prev_p = s.position;
    path.prev_n = ng;
    path.prev_bsdf_pdf = pdf;
    path.prev_cell = sample_cell;
    path.rng = rng.dim;
    path_out(i, path);
    if (any_shadow) queue_path(shadow_queue(pc.depth), i);
    if (alive) queue_path(pc.depth + 1u, i);
}
