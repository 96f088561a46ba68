// Path space filtering (src/psf/mod.rs is the twin): a path's filter vertex — the first one
// diffuse enough — leaves its radiance so far, its throughput, its albedo and its cell's hashes
// (pt_shade); psf_gather adds every path's light beyond the vertex per unit throughput, and its
// albedo, to the cell; pt_accumulate gives each pixel its radiance so far plus throughput × albedo
// × the cell's Σ reflected / Σ albedo. The cells are the guide's level-of-detail grid
// (guide/hash_grid.glsl) with the filter's own geometry and table.
#ifndef PSF_GLSL
#define PSF_GLSL

#include "layout.glsl"
#include "bsdf.glsl"
#include "guide/hash_grid.glsl"

layout(buffer_reference, std430, buffer_reference_align = 16) buffer PsfVertices { PsfVertex v[]; };
// The paths' filter vertices: through their binding where a pass has it (a store through an
// address cost lavapipe's shade pass 3 ms per dispatch of 65k paths), else through the address.
#ifdef PSF_VERTEX_BINDING
layout(std430, binding = PSF_VERTEX_BINDING) buffer PsfVertexBinding { PsfVertex psf_vertex_array[]; };
#define PSF_VERTEX(R_, I_) psf_vertex_array[I_]
#else
#define PSF_VERTEX(R_, I_) PsfVertices((R_).vertices).v[I_]
#endif
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer PsfSums { vec4 s[]; };
layout(buffer_reference, std430, buffer_reference_align = 4) buffer PsfUints { uint u[]; };

bool psf_enabled(PsfRefs r) { return (r.flags & PSF_ENABLED) != 0u; }

GridParams psf_grid(PsfRefs r, vec3 camera) {
    return GridParams(camera, r.scale, r.lod_factor2, (r.flags & PSF_JITTER) != 0u, (r.flags & PSF_NORMAL) != 0u,
                      (r.flags & PSF_DIRECTION) != 0u, false);
}

// Diffuse enough to filter at: rough enough. Twin: psf::filters_at.
bool psf_filters_at(Bsdf b, float min_alpha) { return b.lambert || b.alpha >= min_alpha; }

vec3 psf_albedo(Bsdf b) { return max(b.base_color, vec3(PSF_MIN_ALBEDO)); }

bool psf_finite(vec3 v) { return !any(isinf(v)) && !any(isnan(v)); }

// The record of a filter vertex at p (normal n, toward wo), jittered by u, with radiance `pre` so
// far, throughput `beta` and albedo; key 0 (unfiltered) unless the throughput is positive and
// finite. Twin: psf::vertex.
PsfVertex psf_vertex(GridParams grid, vec3 p, vec3 n, vec3 wo, vec2 u, vec3 pre, vec3 beta, vec3 albedo) {
    bool usable = min(beta.x, min(beta.y, beta.z)) > 0.0 && psf_finite(beta) && psf_finite(pre);
    GridDescriptor d = grid_descriptor(grid, p, n, wo, 0u, u);
    return PsfVertex(pre, grid_hash(d), beta, usable ? grid_hash2(d) : 0u, albedo, 0u);
}

// What a path of final radiance `radiance` adds to its filter vertex's cell: the light it reflects
// there per unit throughput. Twin: psf::reflected.
vec3 psf_reflected(PsfVertex v, vec3 radiance) {
    precise vec3 e = (radiance - v.pre) / v.beta;
    return e;
}

// A path's radiance after filtering: its cell's light in place of its own beyond the filter
// vertex, or `radiance` where it has no filter vertex or its cell no slot. Twin: PsfTable::resolve
// and psf::filtered.
vec3 psf_resolve(PsfRefs r, PsfVertex v, vec3 radiance) {
    if (v.key == 0u) return radiance;
    uint slot = grid_find(r.keys, r.table_size, v.hash, v.key, r.max_probe);
    if (slot == MISS) return radiance;
    PsfSums sums = PsfSums(r.sums);
    vec3 reflected = sums.s[2u * slot].xyz;
    vec3 albedo = sums.s[2u * slot + 1u].xyz;
    precise vec3 weight = v.beta * v.albedo;
    precise vec3 l = v.pre + weight * (reflected / albedo);
    return l;
}

#endif
