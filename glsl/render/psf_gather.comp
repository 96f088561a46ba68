// Path space filter, after a sample's last vertex: every path with a filter vertex claims the
// vertex's cell and adds its light beyond the vertex per unit throughput, a count and its albedo; a
// vertex whose cell finds no slot keeps its own radiance (PSF_GIVE_UPS). pt_accumulate resolves.
// Twin: PsfTable::gather in src/psf/mod.rs (sequential there).
// Float atomics where the device has them (see atomic_float.glsl):
// variant atomic_float: ATOMIC_FLOAT
// Filter vertices past the storage-binding limit are read through their address:
// variant address: SCENE_VIA_ADDRESS
// variant atomic_float_address: ATOMIC_FLOAT SCENE_VIA_ADDRESS
#version 460
#extension GL_GOOGLE_include_directive : require

#include "render/pt_common.glsl"
#include "render/psf.glsl"
#include "atomic_float.glsl"

void main() {
    uint i = flat_invocation();
    if (i >= pc.path_count) return;
    PsfVertex v = PSF_VERTEX(g.psf, i);
    if (v.key == 0u) return;
    uint slot = grid_insert(g.psf.keys, g.psf.table_size, v.hash, v.key, g.psf.max_probe);
    if (slot == MISS) {
        atomicAdd(PsfUints(g.psf.counters).u[PSF_GIVE_UPS], 1u);
        return;
    }
    vec3 e = psf_reflected(v, PATH_IN(i).radiance);
    float words[7] = float[7](e.x, e.y, e.z, 1.0, v.albedo.x, v.albedo.y, v.albedo.z);
    bool added = true;
    for (uint k = 0u; k < 7u; ++k) added = atomic_add_float(g.psf.sums, 8u * slot + k, words[k]) && added;
    if (!added) atomicAdd(PsfUints(g.psf.counters).u[PSF_FLOAT_GIVE_UPS], 1u);
}
