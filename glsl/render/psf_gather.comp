// Path space filter, after a sample's last vertex: every path with a filter vertex claims the
// vertex's cell and adds its light beyond the vertex over the vertex's weight (and a count); a
// vertex whose cell finds no slot keeps its own radiance (PSF_GIVE_UPS). pt_accumulate resolves.
// Twin: PsfTable::gather in src/psf/mod.rs (sequential there).
// Float atomics where the device has them (see atomic_float.glsl):
// variant atomic_float: ATOMIC_FLOAT
#version 460
#extension GL_GOOGLE_include_directive : require

#include "render/pt_common.glsl"
#include "render/psf.glsl"
#include "atomic_float.glsl"

void main() {
    uint i = flat_invocation();
    if (i >= g.path_count) return;
    PsfVertex v = PsfVertices(g.psf.vertices).v[i];
    if (v.key == 0u) return;
    uint slot = grid_insert(g.psf.keys, g.psf.table_size, v.hash, v.key, g.psf.max_probe);
    if (slot == MISS) {
        atomicAdd(PsfUints(g.psf.counters).u[PSF_GIVE_UPS], 1u);
        return;
    }
    vec3 e = psf_irradiance(v, paths[i].radiance);
    bool added = atomic_add_float(g.psf.sums, 4u * slot, e.x);
    added = atomic_add_float(g.psf.sums, 4u * slot + 1u, e.y) && added;
    added = atomic_add_float(g.psf.sums, 4u * slot + 2u, e.z) && added;
    added = atomic_add_float(g.psf.sums, 4u * slot + 3u, 1.0) && added;
    if (!added) atomicAdd(PsfUints(g.psf.counters).u[PSF_FLOAT_GIVE_UPS], 1u);
}
