// The level-of-detail hash grid (slides 9-11): descriptor, slot hash, verification key, and the
// lock-free linear-probing insert. Bit-exact twin of src/guide/{descriptor,table}.rs: every
// arithmetic step is `precise` (no fused multiply-add), and the level comes from the float
// exponent, not from log2.
#ifndef HASH_GRID_GLSL
#define HASH_GRID_GLSL

#include "common.glsl"
#include "bsdf.glsl"

const int GRID_MAX_LEVEL = 24;

struct GridParams {
    vec3 camera;
    float scale;        // edge of a level-0 cell
    float lod_factor2;  // (pixel angle · pixels per cell / scale)²
    bool jitter;
    bool use_normal;
    bool use_direction;
    bool use_layer;
};

const uint GRID_NO_BUCKET = 6u;
const uint GRID_NARROW_LOBE = 2u;       // layer word bit: a narrow glossy lobe (bsdf_grid_layer)
const int GRID_NARROW_LOBE_LEVELS = 2;  // its cells this many levels finer

struct GridDescriptor {
    ivec3 cell;
    int level;
    uint normal;     // 0..5 dominant axis and sign; GRID_NO_BUCKET: normals not used
    uint direction;  // the incident direction's bucket, likewise
    uint layer;      // BSDF layer id; 0 when layers are not used
    uint half_id;    // which half of the pixels learns the cell (split); 0 when not split
};

int grid_level(GridParams g, vec3 p) {
    precise vec3 d = p - g.camera;
    precise float v = (d.x * d.x + d.y * d.y + d.z * d.z) * g.lod_factor2;
    if (!(v >= 1.0)) return 0;
    int exponent = int((floatBitsToUint(v) >> 23) & 0xffu) - 127;
    return clamp(exponent >> 1, 0, GRID_MAX_LEVEL);
}

// The level of a vertex at p of layer word `layer`: a narrow glossy lobe's (GRID_NARROW_LOBE)
// GRID_NARROW_LOBE_LEVELS finer. Twin: descriptor::vertex_level.
int grid_vertex_level(GridParams g, vec3 p, uint layer) {
    int level = grid_level(g, p);
    return (layer & GRID_NARROW_LOBE) != 0u ? max(level - GRID_NARROW_LOBE_LEVELS, 0) : level;
}

float grid_cell_size(GridParams g, int level) {
    precise float s = g.scale * uintBitsToFloat(uint(level + 127) << 23);
    return s;
}

uint grid_direction_bucket(vec3 n) {
    vec3 a = abs(n);
    if (a.x >= a.y && a.x >= a.z) return n.x < 0.0 ? 1u : 0u;
    if (a.y >= a.z) return n.y < 0.0 ? 3u : 2u;
    return n.z < 0.0 ? 5u : 4u;
}

int grid_quantize(float v) {
    return int(clamp(floor(v), -1.0e9, 1.0e9));
}

// The descriptor of a vertex at p with normal n, toward wo, of BSDF layer `layer` (of half 0).
GridDescriptor grid_descriptor(GridParams g, vec3 p, vec3 n, vec3 wo, uint layer, vec2 u) {
    precise vec3 x = p;
    if (g.jitter) {
        float size = grid_cell_size(g, grid_vertex_level(g, p, layer));
        vec3 t;
        vec3 b;
        basis(n, t, b);
        precise float ju = (u.x - 0.5) * size;
        precise float jv = (u.y - 0.5) * size;
        x = vec3(p.x + (t.x * ju + b.x * jv), p.y + (t.y * ju + b.y * jv), p.z + (t.z * ju + b.z * jv));
    }
    int level = grid_vertex_level(g, x, layer);
    precise float inv = (1.0 / g.scale) * uintBitsToFloat(uint(127 - level) << 23);
    precise vec3 q = x * inv;
    GridDescriptor d;
    d.cell = ivec3(grid_quantize(q.x), grid_quantize(q.y), grid_quantize(q.z));
    d.level = level;
    d.normal = g.use_normal ? grid_direction_bucket(n) : GRID_NO_BUCKET;
    // A narrow lobe reflects other lights toward other directions: its cells take wo's bucket always.
    d.direction = (g.use_direction || (layer & GRID_NARROW_LOBE) != 0u) ? grid_direction_bucket(wo) : GRID_NO_BUCKET;
    d.layer = g.use_layer ? (layer & 1u) : 0u;
    d.half_id = 0u;
    return d;
}

// Every word but the last, the half: a lookup hashes the rest once for its own half and the other.
uint grid_hash_prefix(uint seed, GridDescriptor d) {
    uint h = seed;
    h = pcg_hash(h ^ uint(d.cell.x));
    h = pcg_hash(h ^ uint(d.cell.y));
    h = pcg_hash(h ^ uint(d.cell.z));
    // The level and the optional parts share a word, each in its own bits (packed_parts).
    h = pcg_hash(h ^ (uint(d.level) | d.normal << 8 | d.direction << 12 | d.layer << 16));
    return h;
}

const uint GRID_SLOT_SEED = 0x9e3779b9u;
const uint GRID_KEY_SEED = 0x85ebca6bu;

uint grid_finish_hash(uint prefix, uint half_id) { return pcg_hash(prefix ^ half_id); }

uint grid_finish_key(uint prefix, uint half_id) { return max(pcg_hash(prefix ^ half_id), 1u); }

uint grid_hash(GridDescriptor d) { return grid_finish_hash(grid_hash_prefix(GRID_SLOT_SEED, d), d.half_id); }

uint grid_hash2(GridDescriptor d) { return grid_finish_key(grid_hash_prefix(GRID_KEY_SEED, d), d.half_id); }

layout(buffer_reference, std430, buffer_reference_align = 4) buffer KeyArray { uint k[]; };

// hash % size, the first slot a probe looks at, by a mask where size is a power of two (the
// default table), as the twin does (table::probe_start: there the division was what a lookup
// waited on; here it measured within lavapipe's noise).
uint grid_probe_start(uint hash, uint size) {
    if ((size & (size - 1u)) == 0u) return hash & (size - 1u);
    return hash % size;
}

// The slot after s, wrapping at size: (start + i) % size without a division per probe.
uint grid_next_slot(uint s, uint size) { return s + 1u == size ? 0u : s + 1u; }

// The probes over a table of keys that KEY_AT_(KEYS_, slot) names: here through an address
// (KeyArray); the path tracer's passes name the guide's keys by storage bindings instead
// (guide.glsl: lavapipe loads an address out of a storage buffer in a loop over its lanes).
//
// NAME_(keys, size, hash, key, max_probe, claimed): claims or finds the slot of `key` by linear
// probing from hash % size; MISS past max_probe; `claimed`: this call claimed it (it was free).
// It reads first: most lookups find their cell claimed, and a read costs no atomic (a stale 0
// only sends it to the compare-and-swap; a claimed key never changes).
#define GRID_CLAIM(NAME_, KEYS_, KEY_AT_)                                                              \
    uint NAME_(KEYS_ keys, uint size, uint hash, uint key, uint max_probe, out bool claimed) {          \
        claimed = false;                                                                               \
        uint probes = min(max_probe, size);                                                            \
        for (uint i = 0u, s = grid_probe_start(hash, size); i < probes; ++i, s = grid_next_slot(s, size)) { \
            uint seen = KEY_AT_(keys, s);                                                              \
            if (seen == key) return s;                                                                 \
            if (seen != 0u) continue;                                                                  \
            uint prev = atomicCompSwap(KEY_AT_(keys, s), 0u, key);                                     \
            claimed = prev == 0u;                                                                      \
            if (prev == 0u || prev == key) return s;                                                   \
        }                                                                                              \
        return MISS;                                                                                   \
    }

// NAME_(keys, size, hash, key, max_probe): the slot of `key` in a table nobody writes (the
// sampling snapshot); MISS if absent.
#define GRID_FIND(NAME_, KEYS_, KEY_AT_)                                                               \
    uint NAME_(KEYS_ keys, uint size, uint hash, uint key, uint max_probe) {                           \
        uint probes = min(max_probe, size);                                                            \
        for (uint i = 0u, s = grid_probe_start(hash, size); i < probes; ++i, s = grid_next_slot(s, size)) { \
            uint k = KEY_AT_(keys, s);                                                                 \
            if (k == key) return s;                                                                    \
            if (k == 0u) return MISS;                                                                  \
        }                                                                                              \
        return MISS;                                                                                   \
    }

#define GRID_KEY_AT_ADDRESS(KEYS_, S_) KeyArray(KEYS_).k[S_]
GRID_CLAIM(grid_claim, uvec2, GRID_KEY_AT_ADDRESS)
GRID_FIND(grid_find, uvec2, GRID_KEY_AT_ADDRESS)

uint grid_insert(uvec2 keys_address, uint size, uint hash, uint key, uint max_probe) {
    bool claimed;
    return grid_claim(keys_address, size, hash, key, max_probe, claimed);
}

#endif
