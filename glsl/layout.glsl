// Buffer layouts shared with Rust (src/layout.rs). tests/layout.rs proves the two agree.
#ifndef LAYOUT_GLSL
#define LAYOUT_GLSL

#extension GL_EXT_buffer_reference : require
#extension GL_EXT_buffer_reference_uvec2 : require

// A 4-wide BVH node (GpuWideNode in src/layout.rs), stored as four RGBA32UI texels.
struct BvhWideNode {
    vec3 origin;
    uint exponents;     // biased exponent of each axis' step: x | y << 8 | z << 16
    uint quantized[6];  // child i's lo x, hi x, lo y, hi y, lo z, hi z in steps, a byte at 8·i
    uint children[4];   // WIDE_EMPTY, inner index << WIDE_COUNT_BITS, or first << .. | count
    uint pad[2];
};

const uint WIDE_WIDTH = 4u;
const uint WIDE_EMPTY = 0xffffffffu;
const uint WIDE_COUNT_BITS = 4u;
const uint WIDE_STACK_SIZE = 96u;

BvhWideNode wide_node(uvec4 a, uvec4 b, uvec4 c, uvec4 d) {
    uint quantized[6] = uint[6](b.x, b.y, b.z, b.w, c.x, c.y);
    uint children[4] = uint[4](c.z, c.w, d.x, d.y);
    return BvhWideNode(uintBitsToFloat(a.xyz), a.w, quantized, children, uint[2](d.z, d.w));
}

struct BvhTriangle {
    vec4 v0;  // w: original triangle id (bits)
    vec4 e1;
    vec4 e2;
};

struct Ray {
    vec3 origin;
    float tmin;
    vec3 dir;
    float tmax;
};

struct Hit {
    float t;
    uint tri;
    float u;
    float v;
};

const uint MISS = 0xffffffffu;

struct Vertex {
    vec3 position;
    float u;
    vec3 normal;
    float v;
};

struct TriIndices {
    uvec3 idx;
    uint material;
};

const uint MATERIAL_DOUBLE_SIDED = 1u;

struct Material {
    vec4 base_color;
    vec3 emission;
    uint flags;
    float metallic;
    float roughness;
    uint base_color_texture;  // MISS: none
    uint emissive_texture;    // MISS: none
};

// Texture flags: filtering, wrap modes (TEXTURE_WRAP_* in bits 1-2 for s, 3-4 for t), encoding.
const uint TEXTURE_NEAREST = 1u;
const uint TEXTURE_WRAP_REPEAT = 0u;
const uint TEXTURE_WRAP_MIRRORED = 1u;
const uint TEXTURE_WRAP_CLAMP = 2u;
const uint TEXTURE_WRAP_S_SHIFT = 1u;  // two bits of wrap mode each
const uint TEXTURE_WRAP_T_SHIFT = 3u;
const uint TEXTURE_SRGB = 32u;

struct Texture {
    uint offset;  // first texel in the texel array
    uint width;
    uint height;
    uint flags;
};

const uint LIGHT_TRIANGLE = 0u;
const uint LIGHT_POINT = 1u;
const uint LIGHT_SPOT = 2u;
const uint LIGHT_TWO_SIDED = 0x100u;
const uint LIGHT_PARALLELOGRAM = 0x200u;  // two triangles of one quad: a corner, two edges; twin in layout.rs

struct Light {
    vec4 a;
    vec4 b;
    vec4 c;
    vec3 emission;
    uint kind;
};

struct AliasEntry {
    float prob;
    uint alias;
    float pmf;
    uint _pad;
};

const uint LIGHT_NODE_LEAF = 1u;
const uint LIGHT_NODE_TWO_SIDED = 2u;
const uint LIGHT_NODE_SPOT = 4u;  // a spot's leaf: its importance follows the spot's ramp (spot_*)
const uint LIGHT_NODE_CHILDREN_SHIFT = 8u;  // an inner node's child count (2–4), three bits
const uvec2 NO_TRAIL = uvec2(0xffffffffu);
const uint LIGHT_TREE_MAX_DEPTH = 32u;  // the deepest leaf (two trail bits per level); twin in layout.rs

struct LightNode {
    vec3 bmin;
    float phi;
    vec3 bmax;
    float cos_theta_o;
    vec3 w;
    float cos_theta_e;
    uint child_or_light;
    uint flags;
    float spot_cos_outer;  // with LIGHT_NODE_SPOT (twin: lights::bounds::SpotRamp)
    float spot_inv_width;
};

const uint SAMPLER_UNIFORM = 0u;
const uint SAMPLER_POWER = 1u;
const uint SAMPLER_HIERARCHY = 2u;

// Which light sampler, and its arrays by device address.
struct SamplerRefs {
    uvec2 alias;
    uvec2 nodes;
    uvec2 trails;
    uint kind;
    uint light_count;
};

struct SceneRefs {
    uvec2 nodes;
    uvec2 triangles;
    uvec2 vertices;
    uvec2 indices;
    uvec2 materials;
    uvec2 lights;
    uvec2 textures;
    uvec2 texels;      // RGBA8, one uint per texel
    uvec2 tri_lights;  // per triangle: its light index, or MISS
};

struct Camera {
    vec4 origin;
    vec4 right;
    vec4 up;
    vec4 forward;
};

// The wide BVH's nodes as the texels the traversal fetches (wide_node() assembles them).
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer TexelArray { uvec4 t[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer TriangleArray { BvhTriangle t[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer VertexArray { Vertex v[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer IndexArray { TriIndices i[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer MaterialArray { Material m[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer LightArray { Light l[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer TextureArray { Texture t[]; };
layout(buffer_reference, std430, buffer_reference_align = 4) readonly buffer UintArray { uint u[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer AliasArray { AliasEntry e[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer LightNodeArray { LightNode n[]; };
layout(buffer_reference, std430, buffer_reference_align = 8) readonly buffer TrailArray { uvec2 t[]; };

// The structs above from the RGBA32UI texels that hold them, 16 bytes each in std430 order: for
// passes that read the arrays as texel buffers. tests/layout.rs checks each against Rust's layout.
Vertex vertex_from(uvec4 a, uvec4 b) {
    return Vertex(uintBitsToFloat(a.xyz), uintBitsToFloat(a.w), uintBitsToFloat(b.xyz), uintBitsToFloat(b.w));
}

TriIndices tri_indices_from(uvec4 a) { return TriIndices(a.xyz, a.w); }

Material material_from(uvec4 a, uvec4 b, uvec4 c) {
    return Material(uintBitsToFloat(a), uintBitsToFloat(b.xyz), b.w, uintBitsToFloat(c.x), uintBitsToFloat(c.y), c.z, c.w);
}

Light light_from(uvec4 a, uvec4 b, uvec4 c, uvec4 d) {
    return Light(uintBitsToFloat(a), uintBitsToFloat(b), uintBitsToFloat(c), uintBitsToFloat(d.xyz), d.w);
}

AliasEntry alias_entry_from(uvec4 a) { return AliasEntry(uintBitsToFloat(a.x), a.y, uintBitsToFloat(a.z), a.w); }

LightNode light_node_from(uvec4 a, uvec4 b, uvec4 c, uvec4 d) {
    return LightNode(uintBitsToFloat(a.xyz), uintBitsToFloat(a.w), uintBitsToFloat(b.xyz), uintBitsToFloat(b.w),
                     uintBitsToFloat(c.xyz), uintBitsToFloat(c.w), d.x, d.y, uintBitsToFloat(d.z), uintBitsToFloat(d.w));
}

// The scene's surface and light arrays, read as texel buffers where a pass defines SCENE_BINDING
// (a 16-byte texel costs lavapipe what one word of a storage buffer does: `shadowguide bench-loads`)
// and through the addresses in SceneRefs otherwise.
#ifdef SCENE_BINDING
layout(binding = SCENE_BINDING) uniform usamplerBuffer scene_vertex_texels;      // 2 per vertex
layout(binding = SCENE_BINDING + 1) uniform usamplerBuffer scene_index_texels;   // 1 per triangle
layout(binding = SCENE_BINDING + 2) uniform usamplerBuffer scene_material_texels;  // 3 per material
layout(binding = SCENE_BINDING + 3) uniform usamplerBuffer scene_light_texels;   // 4 per light
layout(binding = SCENE_BINDING + 4) uniform usamplerBuffer scene_tri_light_texels;  // R32UI
#define TEXEL_(T_, I_) texelFetch(T_, int(I_))
#define SCENE_VERTEX(SCENE_, INDEX_) \
    vertex_from(TEXEL_(scene_vertex_texels, 2u * (INDEX_)), TEXEL_(scene_vertex_texels, 2u * (INDEX_) + 1u))
#define SCENE_INDICES(SCENE_, INDEX_) tri_indices_from(TEXEL_(scene_index_texels, INDEX_))
#define SCENE_MATERIAL(SCENE_, INDEX_) \
    material_from(TEXEL_(scene_material_texels, 3u * (INDEX_)), TEXEL_(scene_material_texels, 3u * (INDEX_) + 1u), \
                  TEXEL_(scene_material_texels, 3u * (INDEX_) + 2u))
#define SCENE_LIGHT(SCENE_, INDEX_) \
    light_from(TEXEL_(scene_light_texels, 4u * (INDEX_)), TEXEL_(scene_light_texels, 4u * (INDEX_) + 1u), \
               TEXEL_(scene_light_texels, 4u * (INDEX_) + 2u), TEXEL_(scene_light_texels, 4u * (INDEX_) + 3u))
#define SCENE_TRI_LIGHT(SCENE_, INDEX_) TEXEL_(scene_tri_light_texels, INDEX_).x
#else
#define SCENE_VERTEX(SCENE_, INDEX_) VertexArray((SCENE_).vertices).v[INDEX_]
#define SCENE_INDICES(SCENE_, INDEX_) IndexArray((SCENE_).indices).i[INDEX_]
#define SCENE_MATERIAL(SCENE_, INDEX_) MaterialArray((SCENE_).materials).m[INDEX_]
#define SCENE_LIGHT(SCENE_, INDEX_) LightArray((SCENE_).lights).l[INDEX_]
#define SCENE_TRI_LIGHT(SCENE_, INDEX_) UintArray((SCENE_).tri_lights).u[INDEX_]
#endif

// The light sampler's tables, likewise: texels where a pass defines SAMPLER_BINDING (then every
// SamplerRefs it reads must be the one whose tables are bound), else through SamplerRefs.
#ifdef SAMPLER_BINDING
layout(binding = SAMPLER_BINDING) uniform usamplerBuffer sampler_alias_texels;      // 1 per entry
layout(binding = SAMPLER_BINDING + 1) uniform usamplerBuffer sampler_node_texels;   // 4 per node
layout(binding = SAMPLER_BINDING + 2) uniform usamplerBuffer sampler_trail_texels;  // RG32UI
#define SAMPLER_ALIAS(SAMPLER_, INDEX_) alias_entry_from(texelFetch(sampler_alias_texels, int(INDEX_)))
#define SAMPLER_NODE(SAMPLER_, INDEX_) \
    light_node_from(texelFetch(sampler_node_texels, int(4u * (INDEX_))), texelFetch(sampler_node_texels, int(4u * (INDEX_) + 1u)), \
                    texelFetch(sampler_node_texels, int(4u * (INDEX_) + 2u)), texelFetch(sampler_node_texels, int(4u * (INDEX_) + 3u)))
#define SAMPLER_TRAIL(SAMPLER_, INDEX_) texelFetch(sampler_trail_texels, int(INDEX_)).xy
#else
#define SAMPLER_ALIAS(SAMPLER_, INDEX_) AliasArray((SAMPLER_).alias).e[INDEX_]
#define SAMPLER_NODE(SAMPLER_, INDEX_) LightNodeArray((SAMPLER_).nodes).n[INDEX_]
#define SAMPLER_TRAIL(SAMPLER_, INDEX_) TrailArray((SAMPLER_).trails).t[INDEX_]
#endif

// ---- Path tracer (the pt_*.comp passes) ----

const uint PATH_ALIVE = 1u;
const uint PATH_FILTERED = 2u;  // past its path-space-filter vertex (stored or not)

struct PathState {
    Ray ray;
    vec3 throughput;
    uint pixel;
    vec3 prev_p;          // previous vertex, where NEE chose a light: MIS at emitter hits
    float prev_bsdf_pdf;  // solid-angle pdf of the BSDF sample that left prev_p
    vec3 prev_n;
    uint flags;
    vec3 radiance;        // this sample's estimate so far
    uint rng;             // the next dimension of the path's sample stream
    uint prev_cell;       // guide cell whose pmf NEE used at prev_p (MISS: the fallback alone)
    uint _pad0;
    uvec2 _pad1;
};

struct ShadowRay {
    Ray ray;
    vec3 contribution;  // added to the path's radiance when unoccluded; zero: no ray
    uint light;
    uint cell;           // guide cell that learns from this ray (MISS: none)
    float learn_weight;  // cos · L / p(x): the light's contribution given it was drawn, if unoccluded
    float pmf;           // P(light): the pmf it was drawn with
    float fb_share;      // the light's fallback pmf / its pmf, for the b statistics; < 0: none
    float q_share;       // its q / its pmf
    uint _pad0;
    uint _pad1;
    uint _pad2;
};

// The path tracer's own arrays from their texels (as vertex_from): a path state is seven, a hit
// one, a shadow ray five.
Ray ray_from(uvec4 a, uvec4 b) {
    return Ray(uintBitsToFloat(a.xyz), uintBitsToFloat(a.w), uintBitsToFloat(b.xyz), uintBitsToFloat(b.w));
}

Hit hit_from(uvec4 a) { return Hit(uintBitsToFloat(a.x), a.y, uintBitsToFloat(a.z), uintBitsToFloat(a.w)); }

PathState path_state_from(uvec4 a, uvec4 b, uvec4 c, uvec4 d, uvec4 e, uvec4 f, uvec4 g) {
    return PathState(ray_from(a, b), uintBitsToFloat(c.xyz), c.w, uintBitsToFloat(d.xyz), uintBitsToFloat(d.w),
                     uintBitsToFloat(e.xyz), e.w, uintBitsToFloat(f.xyz), f.w, g.x, g.y, g.zw);
}

ShadowRay shadow_ray_from(uvec4 a, uvec4 b, uvec4 c, uvec4 d, uvec4 e) {
    return ShadowRay(ray_from(a, b), uintBitsToFloat(c.xyz), c.w, d.x, uintBitsToFloat(d.y), uintBitsToFloat(d.z),
                     uintBitsToFloat(d.w), uintBitsToFloat(e.x), e.y, e.z, e.w);
}

const uint GUIDE_ENABLED = 1u;
const uint GUIDE_JITTER = 2u;
const uint GUIDE_NORMAL = 4u;
const uint GUIDE_LEARN = 8u;
const uint GUIDE_DIRECTION = 16u;  // incident direction in the descriptor
const uint GUIDE_LAYER = 32u;      // BSDF layer id in the descriptor
const uint GUIDE_SPLIT = 64u;      // checkerboard halves learn for each other
const uint GUIDE_LEARN_B = 128u;   // each cell chooses its b among GUIDE_B_CANDIDATES
const uint GUIDE_Q_RMS = 256u;     // q ∝ √(mean squared contribution), not the mean
const uint GUIDE_BSDF = 512u;      // cells learn f · cos · L / p(x), the BSDF included
const uint GUIDE_STEP_ASIDE = 1024u;  // once every cell chooses b = 1, the fallback renders alone
const uint GUIDE_FINE_GLOSSY = 2048u;  // finer cells where a glossy lobe is narrow (guide_vertex_layer)
const uint GUIDE_B_CANDIDATE_COUNT = 8u;
const float GUIDE_B_CANDIDATES[8] = float[8](0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.85, 1.0);
const uint GUIDE_B_STATS = GUIDE_B_CANDIDATE_COUNT + 1u;  // a second-moment sum per candidate, a count
const float GUIDE_B_MIN_SAMPLES = 32.0;
const float GUIDE_B_PRIOR_SAMPLES = 256.0;  // a cell's statistics start from its half's, scaled to this
const float GUIDE_B_STRATIFIED_EDGE = 0.8;  // b = 1's second moment counts at this (guide::cdf)
const uint GUIDE_CONFIDENT_COUNT_CAP = 8388608u;  // an entry's count toward its cell's confidence, at most
const float GUIDE_NARROW_LOBE_ALPHA = 0.25;  // a glossy lobe is narrow below this GGX alpha

// Guide counters (in GuideRefs.counters).
const uint GUIDE_GIVE_UPS = 0u;    // lookups that ran past the probe bound
const uint GUIDE_FULL_DROPS = 1u;  // visible samples of a light not in a full cell
const uint GUIDE_FLOAT_GIVE_UPS = 2u;  // float additions lost to contention (CAS loop only)
const uint GUIDE_MIXING_CELLS = 3u;    // cells the last build left sampling their CDF (b < 1, or b not learned)
const uint GUIDE_STEPPED_ASIDE = 4u;   // the first sample the fallback rendered alone (0: none)
const uint GUIDE_CONFIDENT_CELLS = 5u;  // cells the last build let learn b below --guide-b
const uint GUIDE_ENTRY_PROBES = 64u;   // probes of the entries learned since a build (guide_learn)
const uint GUIDE_SORTED_MASK = 0xffffu;  // cell_sorted's low half: the entries a build left in order
const uint GUIDE_CLAIM_UNIT = 0x10000u;  // its high half counts the entries claimed since, in these

// The hash grid of partial CDFs: learning writes keys / cell_*, sampling reads the snapshot
// cdf_keys / cdf_* built from them before the iteration (double buffering).
struct GuideRefs {
    uvec2 keys;
    uvec2 cdf_keys;
    uvec2 cell_lights;
    uvec2 cell_weights;
    uvec2 cdf_lights;
    uvec2 cdf_values;
    uvec2 counters;
    uvec2 cell_dropped;  // per cell: weight of visible samples that found the cell full
    uvec2 cdf_b;         // per cell: its fallback probability, max(b, share of weight not held)
    uvec2 b_stats;       // per cell: GUIDE_B_STATS sums from which it learns its b
    uvec2 cell_half;     // per cell: the half of the pixels that learns it (0 when not split)
    uvec2 b_prior;       // 2 × GUIDE_B_STATS: each half's b statistics summed over its cells
    uvec2 cell_counts;   // per entry: how many samples drew its light from the cell, seen or not
    uvec2 claimed;       // the dispatch over the claimed cells (x, y, z), their count, then their slots
    uvec2 cell_sorted;   // per cell: how many of its first entries the last build left in light order,
                         // and in the high half how many behind them learning claimed since
    uint table_size;
    uint k;
    uint max_probe;
    uint flags;
    float scale;
    float lod_factor2;
    float b;
    float b_confident;        // the least b a confident cell may learn
    uint confident_samples;   // a cell is confident from this many samples per entry on average
    uint _pad0;
};

const uint FILTER_BOX = 0u;
const uint FILTER_CENTER = 1u;
const uint FILTER_TENT = 2u;

const uint PT_LAMBERT_ONLY = 1u;
const uint PT_INDEPENDENT_SAMPLES = 2u;  // see PathRng in common.glsl
const uint PT_SOBOL = 4u;                // Owen-scrambled Sobol' (RNG_SOBOL)
const uint PT_SOLID_ANGLE = 8u;          // large-looking triangle lights by solid angle
const uint PT_ROULETTE_LINEAR = 16u;     // roulette survival β, not √β (render/roulette.rs)
const uint PT_ZSOBOL = 32u;              // pbrt-v4's ZSobol (RNG_ZSOBOL; PtGlobals.zsobol)
const uint PT_ROULETTE_START_SHIFT = 8u;  // flags >> this: the first vertex roulette plays at

// Path space filtering (src/psf): what a path leaves at its filter vertex, and the filter's arrays.
const uint PSF_ENABLED = 1u;
const uint PSF_JITTER = 2u;
const uint PSF_NORMAL = 4u;
const uint PSF_DIRECTION = 8u;
const uint PSF_GIVE_UPS = 0u;        // filter vertices whose cell found no slot (left unfiltered)
const uint PSF_FLOAT_GIVE_UPS = 1u;  // float additions lost to contention (no float atomics)
const uint PSF_JITTER_SIDE = 512u;   // path_rng_side numbers of the jitter: past the warm-up's
const float PSF_MIN_ALBEDO = 0.02;   // the least albedo per channel a filter vertex weighs by

struct PsfVertex {
    vec3 pre;     // the path's radiance before the vertex reflects (its emission included)
    uint hash;    // slot hash of the vertex's cell
    vec3 beta;    // throughput to the vertex
    uint key;     // verification key; 0: no filter vertex (the path's radiance is kept)
    vec3 albedo;  // the pixel gets pre + β · albedo · the cell's Σ reflected / Σ albedo
    uint _pad;
};

struct PsfRefs {
    uvec2 vertices;  // per path: PsfVertex
    uvec2 keys;      // per slot: verification key (0 = free)
    uvec2 sums;      // per slot: vec4(Σ reflected light, vertices), vec4(Σ albedo, 0)
    uvec2 counters;  // PSF_GIVE_UPS, PSF_FLOAT_GIVE_UPS
    uint table_size;
    uint max_probe;
    uint flags;      // PSF_*; 0: no filter
    float scale;
    float lod_factor2;
    float min_alpha;  // GGX alpha at and above which a vertex is diffuse enough to filter at
    uvec2 _pad;
};

// The path tracer's push constants (PtPush in src/layout.rs, which says what each member is): the
// members of pt_common.glsl's push block and of the struct the layout probe checks against Rust.
// The globals the passes read most are here again (PtPush::of copies them): lavapipe loads a
// storage buffer's word, even one every lane reads, in a loop over its eight lanes, a push
// constant at once. The camera's origin as three words: a vec3 would be aligned to 16 bytes.
#define PT_PUSH_MEMBERS                                                                       \
    uint depth;                                                                               \
    uint sample_index;                                                                        \
    uint shadow_rays;                                                                         \
    uint stratified_rays;                                                                     \
    uint first_pixel;                                                                         \
    uint path_count;                                                                          \
    uint max_depth;                                                                           \
    uint shadow_stride;                                                                       \
    uint flags;                                                                               \
    uint width;                                                                               \
    uint height;                                                                              \
    uint seed;                                                                                \
    uvec2 zsobol;                                                                             \
    uint light_count;                                                                         \
    uint guide_table_size;                                                                    \
    uint guide_k;                                                                             \
    uint guide_max_probe;                                                                     \
    uint guide_flags;                                                                         \
    float guide_scale;                                                                        \
    float guide_lod_factor2;                                                                  \
    float guide_b;                                                                            \
    float camera_origin_x;                                                                    \
    float camera_origin_y;                                                                    \
    float camera_origin_z;                                                                    \
    uint _pad;

struct PtPushData { PT_PUSH_MEMBERS };

// The camera leads: its vec4s need 16-byte alignment, which the uvec2 refs after it do not.
// The path-tracer passes read width, height, max_depth, shadow_rays, seed, flags, zsobol, the
// camera's origin, the light count and the guide's scalars from their push constants
// (pt_common.glsl's Push and guide_refs(), filled by PtPush::of from these).
struct PtGlobals {
    Camera camera;
    SceneRefs scene;
    SamplerRefs light_sampler;
    uint width;
    uint height;
    uint max_depth;
    uint shadow_rays;  // the most shadow rays a vertex traces in this render: the shadow buffer's stride
    uint seed;
    uint pixel_filter;
    uint flags;
    uint fold_groups;  // the most workgroups in x of a dispatch the shade pass writes (pt_common.glsl)
    uvec2 zsobol;     // ZSobol's layout: log2 spp, base-4 digits (ZSobolLayout)
    GuideRefs guide;  // ends on a 16-byte boundary: std430 would round the struct up, Rust would not
    PsfRefs psf;      // likewise
};

#endif
