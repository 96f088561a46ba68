// Path tracer, pass 1: one camera path per pixel for this sample.
#version 460
#extension GL_GOOGLE_include_directive : require

#include "render/pt_common.glsl"

float tent(float u) {
    return u < 0.5 ? sqrt(2.0 * u) - 1.0 : 1.0 - sqrt(2.0 - 2.0 * u);
}

void main() {
    uint i = flat_invocation();
    if (i >= pc.path_count) return;
    uint pixel = pc.first_pixel + i;
    PathRng rng = path_rng_at(pixel, pc.sample_index, 0u);
    vec2 u = path_rng_2d(rng);
    vec2 offset = g.pixel_filter == FILTER_CENTER ? vec2(0.5)
                : g.pixel_filter == FILTER_TENT ? vec2(0.5) + vec2(tent(u.x), tent(u.y))
                : u;
    vec2 film = (vec2(pixel % pc.width, pixel / pc.width) + offset) / vec2(pc.width, pc.height);
    vec2 ndc = vec2(2.0 * film.x - 1.0, 1.0 - 2.0 * film.y);
    vec3 dir = normalize(g.camera.forward.xyz + ndc.x * g.camera.right.xyz + ndc.y * g.camera.up.xyz);
    PathState p;
    p.ray = Ray(g.camera.origin.xyz, 0.0, dir, 1.0 / 0.0);
    p.throughput = vec3(1.0);
    p.pixel = pixel;
    p.prev_p = vec3(0.0);
    p.prev_bsdf_pdf = 0.0;
    p.prev_n = vec3(0.0);
    p.flags = PATH_ALIVE;
    p.radiance = vec3(0.0);
    p.rng = rng.dim;
    p.prev_cell = MISS;
    p._pad0 = 0u;
    p._pad1 = uvec2(0u);
    path_out(i, p);
}
