// Path space filtering (src/psf/mod.rs is the twin): a path's filter vertex — the first one
// diffuse enough — leaves its radiance so far, its throughput × albedo and its cell's hashes
// (pt_shade); psf_gather adds every path's light beyond the vertex over that weight to the cell;
// pt_accumulate gives each pixel its radiance so far plus the weight times its cell's mean. The
// cells are the guide's level-of-detail grid (guide/hash_grid.glsl) with the filter's own
// geometry and table.
#ifndef PSF_GLSL
#define PSF_GLSL

#include "layout.glsl"
#include "bsdf.glsl"
#include "guide/hash_grid.glsl"

layout(buffer_reference, std430, buffer_reference_align = 16) buffer PsfVertices { PsfVertex v[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer PsfSums { vec4 s[]; };
layout(buffer_reference, std430, buffer_reference_align = 4) buffer PsfUints { uint u[]; };

bool psf_enabled(PsfRefs r) { return (r.flags & PSF_ENABLED) != 0u; }

GridParams psf_grid(PsfRefs r, vec3 camera) {
    return GridParams(camera, r.scale, r.lod_factor2, (r.flags & PSF_JITTER) != 0u, (r.flags & PSF_NORMAL) != 0u,
                      (r.flags & PSF_DIRECTION) != 0u, false);
}

// Rough enough, and not black (a black emitter's cell mates would receive its specular light over
// its albedo). Twin: psf::filters_at.
bool psf_filters_at(Bsdf b, float min_alpha) {
    return (b.lambert || b.alpha >= min_alpha) && max(b.base_color.x, max(b.base_color.y, b.base_color.z)) >= PSF_MIN_ALBEDO;
}

vec3 psf_albedo(Bsdf b) { return max(b.base_color, vec3(PSF_MIN_ALBEDO)); }

bool psf_finite(vec3 v) { return !any(isinf(v)) && !any(isnan(v)); }

// The record of a filter vertex at p (normal n, toward wo), jittered by u, with radiance `pre` so
// far and throughput `beta`; key 0 (unfiltered) unless the weight is positive and finite. Twin: psf::vertex.
PsfVertex psf_vertex(GridParams grid, vec3 p, vec3 n, vec3 wo, vec2 u, vec3 pre, vec3 beta, vec3 albedo) {
    precise vec3 weight = beta * albedo;
    bool usable = min(weight.x, min(weight.y, weight.z)) > 0.0 && psf_finite(weight) && psf_finite(pre);
    GridDescriptor d = grid_descriptor(grid, p, n, wo, 0u, u);
    return PsfVertex(pre, grid_hash(d), weight, usable ? grid_hash2(d) : 0u);
}

// What a path of final radiance `radiance` adds to its filter vertex's cell. Twin: psf::irradiance.
vec3 psf_irradiance(PsfVertex v, vec3 radiance) {
    precise vec3 e = (radiance - v.pre) / v.weight;
    return e;
}

// A path's radiance after filtering: its cell's mean in place of its own light beyond the filter
// vertex, or `radiance` where it has no filter vertex or its cell no slot. Twin: PsfTable::resolve.
vec3 psf_resolve(PsfRefs r, PsfVertex v, vec3 radiance) {
    if (v.key == 0u) return radiance;
    uint slot = grid_find(r.keys, r.table_size, v.hash, v.key, r.max_probe);
    if (slot == MISS) return radiance;
    vec4 s = PsfSums(r.sums).s[slot];
    precise vec3 mean = s.xyz / s.w;
    precise vec3 l = v.pre + v.weight * mean;
    return l;
}

#endif
