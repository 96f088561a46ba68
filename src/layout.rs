//! Buffer layouts shared with GLSL (`glsl/layout.glsl`): declared once per language, and
//! `tests/layout.rs` proves that a shader reads every field where Rust wrote it.

use bytemuck::{Pod, Zeroable};

/// A node of the 4-wide BVH the traversals walk, 64 bytes (four RGBA32UI texels): its children's
/// boxes quantised to bytes on a grid of power-of-two steps from `origin`, and where each child is.
/// Boxes are conservative: every decoded box (`origin + q · 2^(e − 127)`, `child_box`) contains its
/// child's exact box; the traversals reach its corners as distances along the ray directly.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuWideNode {
    pub origin: [f32; 3],
    /// Biased exponent e of each axis' step 2^(e − 127): x | y << 8 | z << 16.
    pub exponents: u32,
    /// Child i's box corners in steps, one byte each at bit 8·i: lo x, hi x, lo y, hi y, lo z, hi z.
    pub quantized: [u32; 6],
    /// Child i: `WIDE_EMPTY`, an inner node `index << WIDE_COUNT_BITS`, or a leaf
    /// `first << WIDE_COUNT_BITS | count` of `count` triangles from `first`.
    pub children: [u32; 4],
    pub pad: [u32; 2],
}

/// Children per wide node.
pub const WIDE_WIDTH: u32 = 4;
/// A child slot that holds nothing.
pub const WIDE_EMPTY: u32 = u32::MAX;
/// Low bits of a child reference that count a leaf's triangles (0: an inner node).
pub const WIDE_COUNT_BITS: u32 = 4;
/// Pending children the traversal stack holds (`WIDE_STACK_SIZE` in layout.glsl); the builder
/// checks that its tree never needs more.
pub const WIDE_STACK_SIZE: u32 = 96;

/// A triangle in BVH order, prepared for Möller–Trumbore: vertex 0 and the two edges from it.
/// `v0[3]` holds the original triangle id (as bits) so a hit reports it without an indirection.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuTriangle {
    pub v0: [f32; 4],
    pub e1: [f32; 4],
    pub e2: [f32; 4],
}

/// A ray: hits are searched for in `(tmin, tmax)`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuRay {
    pub origin: [f32; 3],
    pub tmin: f32,
    pub dir: [f32; 3],
    pub tmax: f32,
}

/// A closest hit: `tri` is the original triangle id, `MISS` when nothing was hit; `u, v` are the
/// barycentrics of vertices 1 and 2.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuHit {
    pub t: f32,
    pub tri: u32,
    pub u: f32,
    pub v: f32,
}

pub const MISS: u32 = u32::MAX;

/// A shading vertex in world space.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuVertex {
    pub position: [f32; 3],
    pub u: f32,
    pub normal: [f32; 3],
    pub v: f32,
}

/// Triangle vertex indices (original triangle order) and material.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuTriIndices {
    pub idx: [u32; 3],
    pub material: u32,
}

/// Material flag: the surface is double-sided (emits from both faces).
pub const MATERIAL_DOUBLE_SIDED: u32 = 1;

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuMaterial {
    pub base_color: [f32; 4],
    pub emission: [f32; 3],
    pub flags: u32,
    pub metallic: f32,
    pub roughness: f32,
    /// Index into the texture table, or `MISS`.
    pub base_color_texture: u32,
    pub emissive_texture: u32,
}

pub const TEXTURE_NEAREST: u32 = 1;
pub const TEXTURE_WRAP_REPEAT: u32 = 0;
pub const TEXTURE_WRAP_MIRRORED: u32 = 1;
pub const TEXTURE_WRAP_CLAMP: u32 = 2;
/// Shift of the s and t wrap modes in `GpuTexture::flags`.
pub const TEXTURE_WRAP_S_SHIFT: u32 = 1;
pub const TEXTURE_WRAP_T_SHIFT: u32 = 3;
pub const TEXTURE_SRGB: u32 = 32;

/// A texture: `width × height` RGBA8 texels from `offset` in the texel array.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuTexture {
    pub offset: u32,
    pub width: u32,
    pub height: u32,
    pub flags: u32,
}

pub const LIGHT_TRIANGLE: u32 = 0;
pub const LIGHT_POINT: u32 = 1;
pub const LIGHT_SPOT: u32 = 2;
/// OR-ed into `GpuLight::kind`: a triangle light that emits from both faces.
pub const LIGHT_TWO_SIDED: u32 = 0x100;

/// OR-ed into `GpuLight::kind` of a triangle light: two triangles of one emitting parallelogram, lit
/// as one light (`a` = a corner, `b`, `c` = its edges, w of `a`: the whole area; w of `c`: the
/// second triangle's id).
pub const LIGHT_PARALLELOGRAM: u32 = 0x200;

/// One light. Triangle: `a` = vertex 0 (w: area), `b`, `c` = edges (w of `b`: triangle id);
/// parallelogram (`LIGHT_PARALLELOGRAM`): the same for a corner, w of `c`: the second triangle's id.
/// Point/spot: `a` = position; spot: `b` = unit direction (w: cos outer), `c.x` = cos inner.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuLight {
    pub a: [f32; 4],
    pub b: [f32; 4],
    pub c: [f32; 4],
    /// Radiance (triangles) or radiant intensity (point, spot).
    pub emission: [f32; 3],
    pub kind: u32,
}

/// One entry of the power sampler's alias table: keep `i` with probability `prob`, else take
/// `alias`; `pmf` is light i's probability.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuAliasEntry {
    pub prob: f32,
    pub alias: u32,
    pub pmf: f32,
    pub _pad: u32,
}

pub const LIGHT_NODE_LEAF: u32 = 1;
pub const LIGHT_NODE_TWO_SIDED: u32 = 2;
/// A leaf whose light is a spot: its importance follows the spot's falloff (`spot_cos_outer`,
/// `spot_inv_width`; `lights::bounds::SpotRamp`).
pub const LIGHT_NODE_SPOT: u32 = 4;
/// An inner node's child count (2–4) sits in its flags from this bit on (three bits).
pub const LIGHT_NODE_CHILDREN_SHIFT: u32 = 8;
/// The trail of a light that is not in the hierarchy.
pub const NO_TRAIL: [u32; 2] = [u32::MAX, u32::MAX];
/// The deepest a light-hierarchy leaf may lie (the root is at depth 0): a trail holds two bits per
/// level (the child taken among up to four), 64 in all. The builder keeps to it and both walks
/// (`LIGHT_TREE_MAX_DEPTH` in layout.glsl, `HierarchySampler`) go this deep.
pub const LIGHT_TREE_MAX_DEPTH: u32 = 32;

/// A node of the 4-wide light hierarchy. Inner: its 2–4 children (count in the flags from
/// `LIGHT_NODE_CHILDREN_SHIFT`) lie side by side from `child_or_light`; leaf: `child_or_light` is
/// the light's index.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuLightNode {
    pub min: [f32; 3],
    pub phi: f32,
    pub max: [f32; 3],
    pub cos_theta_o: f32,
    pub w: [f32; 3],
    pub cos_theta_e: f32,
    pub child_or_light: u32,
    pub flags: u32,
    /// With `LIGHT_NODE_SPOT`: the ramp's outer cosine and inverse width (else 0).
    pub spot_cos_outer: f32,
    pub spot_inv_width: f32,
}

/// Device addresses of the scene arrays (`GL_EXT_buffer_reference`): no 128 MiB binding limit.
/// Stored as (lo, hi) u32 pairs so shaders need no 64-bit integers.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuSceneRefs {
    pub nodes: [u32; 2],
    pub triangles: [u32; 2],
    pub vertices: [u32; 2],
    pub indices: [u32; 2],
    pub materials: [u32; 2],
    pub lights: [u32; 2],
    pub textures: [u32; 2],
    pub texels: [u32; 2],
    /// Per triangle: its light index, or `MISS`.
    pub tri_lights: [u32; 2],
}

/// Which light sampler, and its arrays by device address (`SamplerRefs` in layout.glsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuSamplerRefs {
    pub alias: [u32; 2],
    pub nodes: [u32; 2],
    pub trails: [u32; 2],
    pub kind: u32,
    pub light_count: u32,
}

/// `GpuSamplerRefs::kind`: the classic sampler a GPU light choice walks.
pub const SAMPLER_UNIFORM: u32 = 0;
pub const SAMPLER_POWER: u32 = 1;
pub const SAMPLER_HIERARCHY: u32 = 2;

/// A light-sampler query for `light_probe.comp`: shading point, normal, random number.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuLightQuery {
    pub p: [f32; 3],
    pub u: f32,
    pub n: [f32; 3],
    pub _pad: u32,
}

/// Push constants of `light_probe.comp`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct LightProbePush {
    pub sampler: GpuSamplerRefs,
    pub query_count: u32,
    /// 0: sample once per query; 1: pmf of every light for every query.
    pub mode: u32,
    pub _pad: [u32; 2],
}

pub fn split_address(address: u64) -> [u32; 2] {
    [address as u32, (address >> 32) as u32]
}

pub const PATH_ALIVE: u32 = 1;
/// The path has passed its path-space-filter vertex (stored or not): later vertices do not store.
pub const PATH_FILTERED: u32 = 2;

/// One path of the wavefront path tracer (`PathState` in layout.glsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuPathState {
    pub ray: GpuRay,
    pub throughput: [f32; 3],
    pub pixel: u32,
    pub prev_p: [f32; 3],
    pub prev_bsdf_pdf: f32,
    pub prev_n: [f32; 3],
    pub flags: u32,
    pub radiance: [f32; 3],
    pub rng: u32,
    pub prev_cell: u32,
    pub _pad0: u32,
    pub _pad1: [u32; 2],
}

/// A shadow ray with the contribution it carries when unoccluded.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuShadowRay {
    pub ray: GpuRay,
    pub contribution: [f32; 3],
    pub light: u32,
    /// The guide cell that learns from this ray, or `MISS`.
    pub cell: u32,
    /// cos · L / p(x): the light's contribution given that it was drawn (learned if unoccluded).
    pub learn_weight: f32,
    /// The pmf the light was drawn with.
    pub pmf: f32,
    /// The sampled light's fallback pmf and q as shares of the pmf it was drawn with, for the
    /// cell's b statistics; `fb_share` < 0: no statistics (no learned sampling cell).
    pub fb_share: f32,
    pub q_share: f32,
    pub _pad: [u32; 3],
}

pub const GUIDE_ENABLED: u32 = 1;
pub const GUIDE_JITTER: u32 = 2;
pub const GUIDE_NORMAL: u32 = 4;
pub const GUIDE_LEARN: u32 = 8;
pub const GUIDE_DIRECTION: u32 = 16;
pub const GUIDE_LAYER: u32 = 32;
pub const GUIDE_SPLIT: u32 = 64;
pub const GUIDE_LEARN_B: u32 = 128;
pub const GUIDE_Q_RMS: u32 = 256;
pub const GUIDE_BSDF: u32 = 512;
/// Once a build finds every cell choosing b = 1 by its statistics, the fallback renders alone.
pub const GUIDE_STEP_ASIDE: u32 = 1024;
/// Finer cells where a glossy lobe is narrow (`guide::vertex_layer`).
pub const GUIDE_FINE_GLOSSY: u32 = 2048;
pub const GUIDE_GIVE_UPS: usize = 0;
pub const GUIDE_FULL_DROPS: usize = 1;
/// Float additions the compare-and-swap loop gave up on (devices without float atomics).
pub const GUIDE_FLOAT_GIVE_UPS: usize = 2;
/// Cells the last build left sampling their CDF: b < 1, or a b not chosen by statistics.
pub const GUIDE_MIXING_CELLS: usize = 3;
/// The first sample that the fallback rendered alone (0: the guide never stepped aside).
pub const GUIDE_STEPPED_ASIDE: usize = 4;
/// Cells the last build let learn b below `--guide-b` (confident ones, `guide::cdf::is_confident`).
pub const GUIDE_CONFIDENT_CELLS: usize = 5;
/// Words in the guide's counter buffer: the six counters above, padded to 32 bytes.
pub const GUIDE_COUNTERS: u64 = 8;
/// Probes of a cell's entries learned since its last build: a light that finds neither itself nor a
/// free entry within them is dropped as if the cell were full. 32 dropped lights from the street's
/// crowded cells that still had room (relMSE +1–2%); 64 drop what appending did (README).
pub const GUIDE_ENTRY_PROBES: u32 = 64;
/// `GpuGuideRefs::cell_sorted`'s low half: how many entries the last build left in light order.
pub const GUIDE_SORTED_MASK: u32 = 0xffff;
/// Its high half counts the entries learning claimed behind them since, in these.
pub const GUIDE_CLAIM_UNIT: u32 = 0x1_0000;

/// The hash grid of partial CDFs by device address (`GuideRefs` in layout.glsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuGuideRefs {
    pub keys: [u32; 2],
    pub cdf_keys: [u32; 2],
    pub cell_lights: [u32; 2],
    pub cell_weights: [u32; 2],
    pub cdf_lights: [u32; 2],
    pub cdf_values: [u32; 2],
    pub counters: [u32; 2],
    /// Per cell: weight of visible samples that found the cell full.
    pub cell_dropped: [u32; 2],
    /// Per cell: its fallback probability, max(b, share of the weight the cell does not hold).
    pub cdf_b: [u32; 2],
    /// Per cell: `B_STATS` f32 sums from which it learns its b.
    pub b_stats: [u32; 2],
    /// Per cell: the half of the pixels that learns it (0 when not split).
    pub cell_half: [u32; 2],
    /// 2 × `B_STATS` f32: each half's b statistics summed over its cells (`guide_prior.comp`).
    pub b_prior: [u32; 2],
    /// Per entry: how many samples drew its light from the cell, visible or not.
    pub cell_counts: [u32; 2],
    /// The claimed cells in claiming order, after the `VkDispatchIndirectCommand` over them and
    /// their count (guide_lookup appends, guide_build runs over them).
    pub claimed: [u32; 2],
    /// Per cell: how many of its first entries the last build left in light order (learning
    /// searches them by bisection and probes only those after) in the low half
    /// (`GUIDE_SORTED_MASK`), and how many of those after it has claimed since (in
    /// `GUIDE_CLAIM_UNIT`s): one word, so that learning reads both with one load.
    pub cell_sorted: [u32; 2],
    pub table_size: u32,
    pub k: u32,
    pub max_probe: u32,
    pub flags: u32,
    pub scale: f32,
    pub lod_factor2: f32,
    pub b: f32,
    /// The least b a confident cell may learn (`GuideSettings::b_confident`).
    pub b_confident: f32,
    /// Samples per entry on average that make a cell confident (`GuideSettings::confident_samples`).
    pub confident_samples: u32,
    pub _pad: u32,
}

/// Path space filtering (`PsfRefs` in layout.glsl): on, jittered descriptors, the normal's bucket
/// and the incident direction's bucket in the descriptor.
pub const PSF_ENABLED: u32 = 1;
pub const PSF_JITTER: u32 = 2;
pub const PSF_NORMAL: u32 = 4;
pub const PSF_DIRECTION: u32 = 8;
/// Filter vertices whose cell found no slot within the probing bound (left unfiltered).
pub const PSF_GIVE_UPS: usize = 0;
/// Float additions the compare-and-swap loop gave up on (devices without float atomics).
pub const PSF_FLOAT_GIVE_UPS: usize = 1;
/// The side numbers (`PathRng::side_f32`) that jitter a filter vertex's descriptor: past the
/// warm-up's (2 + 3k for k < 64), and new in every sample.
pub const PSF_JITTER_SIDE: u32 = 512;
/// Words in the filter's counter buffer, padded to 16 bytes.
pub const PSF_COUNTERS: u64 = 4;
/// The albedo a filter vertex weighs its cell's light by is at least this per channel, so that no
/// cell's albedo sums to 0.
pub const PSF_MIN_ALBEDO: f32 = 0.02;

/// What a path leaves at its path-space-filter vertex (`PsfVertex` in layout.glsl): its radiance
/// before the vertex reflects, its throughput and albedo there, and its cell's hashes.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuPsfVertex {
    /// The path's radiance so far: the emission it met up to and including the vertex.
    pub pre: [f32; 3],
    /// Slot hash of the vertex's cell (before `% table_size`).
    pub hash: u32,
    /// Throughput to the vertex.
    pub beta: [f32; 3],
    /// Verification key of the cell; 0: the path has no filter vertex (its radiance is kept).
    pub key: u32,
    /// The vertex's albedo (see `psf::albedo`): the pixel gets pre + β · albedo · the cell's
    /// Σ reflected / Σ albedo.
    pub albedo: [f32; 3],
    pub _pad: u32,
}

/// The path space filter's arrays by device address and its grid (`PsfRefs` in layout.glsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuPsfRefs {
    /// Per path: its `GpuPsfVertex`.
    pub vertices: [u32; 2],
    /// Per slot: verification key (0 = free).
    pub keys: [u32; 2],
    /// Per slot, eight f32: Σ reflected light (rgb) and the number of vertices, Σ albedo (rgb), 0.
    pub sums: [u32; 2],
    /// `PSF_GIVE_UPS`, `PSF_FLOAT_GIVE_UPS`.
    pub counters: [u32; 2],
    pub table_size: u32,
    pub max_probe: u32,
    /// `PSF_*` bits; 0: no filter.
    pub flags: u32,
    pub scale: f32,
    pub lod_factor2: f32,
    /// GGX alpha at and above which a vertex is diffuse enough to filter at.
    pub min_alpha: f32,
    pub _pad: [u32; 2],
}

pub const FILTER_BOX: u32 = 0;
pub const FILTER_CENTER: u32 = 1;
pub const FILTER_TENT: u32 = 2;
pub const PT_LAMBERT_ONLY: u32 = 1;
/// Independent numbers instead of the low-discrepancy sequence (guided samplers; see `PathRng`).
pub const PT_INDEPENDENT_SAMPLES: u32 = 2;
/// The paths draw Owen-scrambled Sobol' points (`SamplePattern::Sobol`; see PathRng).
pub const PT_SOBOL: u32 = 4;
/// Triangle lights that look large are sampled by solid angle (`--solid-angle-lights`).
pub const PT_SOLID_ANGLE: u32 = 8;
/// Russian roulette by the throughput, not its root (`Survival::Linear`).
pub const PT_ROULETTE_LINEAR: u32 = 16;
/// The flag bits from here up hold `Roulette::start`, the first vertex roulette plays at.
pub const PT_ROULETTE_START_SHIFT: u32 = 8;
/// pbrt-v4's ZSobol pattern (`SamplePattern::ZSobol`; `PtGlobals::zsobol` its layout).
pub const PT_ZSOBOL: u32 = 32;

/// What every path-tracer pass reads (binding 0). The passes take `width`, `height`,
/// `max_depth`, `shadow_rays`, `seed`, `flags`, `zsobol`, the camera's origin, the light count and
/// the guide's scalars from their push constants instead (`PtPush::of` copies them from here, the
/// one record the host builds): the fields stay so that a render's settings have one home and the
/// layout probe checks them (and the guide's own passes read its scalars here).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuPtGlobals {
    /// First: its vec4s need 16-byte alignment in std430, which the refs after it do not.
    pub camera: GpuCamera,
    pub scene: GpuSceneRefs,
    pub light_sampler: GpuSamplerRefs,
    pub width: u32,
    pub height: u32,
    pub max_depth: u32,
    /// The most shadow rays a vertex traces in this render: the shadow buffer's stride per path.
    pub shadow_rays: u32,
    pub seed: u32,
    pub pixel_filter: u32,
    pub flags: u32,
    /// The most workgroups in x of a dispatch the shade pass writes for the next vertex: rows of
    /// them fold into y past it (`MAX_GROUPS_X`, less in tests).
    pub fold_groups: u32,
    /// ZSobol's layout of the image (`ZSobolLayout::words`): log2 spp, base-4 digits.
    pub zsobol: [u32; 2],
    pub guide: GpuGuideRefs,
    pub psf: GpuPsfRefs,
}

// std430 rounds PtGlobals (it holds vec4s) up to 16 bytes; Rust must not need that rounding.
const _: () = assert!(std::mem::size_of::<GpuPtGlobals>().is_multiple_of(16));

/// Push constants of the path-tracer passes.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct PtPush {
    /// Vertex index: 0 at the camera ray's hit.
    pub depth: u32,
    /// Sample (iteration) index, for seeding.
    pub sample_index: u32,
    /// This iteration's shadow rays per vertex (more while the guide warms up).
    pub shadow_rays: u32,
    /// How many of them draw from the sequence; the rest from side hashes.
    pub stratified_rays: u32,
    /// The pixel of this pass's path 0: the render runs its pixels through the pool of paths
    /// in turn.
    pub first_pixel: u32,
    /// The paths of this turn (the pool's, or fewer in the last).
    pub path_count: u32,
    /// The globals the passes read most, again (`PtPush::of`): lavapipe loads a storage buffer's
    /// word, even one every lane reads, in a loop over its eight lanes, a push constant at once.
    pub max_depth: u32,
    /// `GpuPtGlobals::shadow_rays`: the shadow buffer's stride.
    pub shadow_stride: u32,
    pub flags: u32,
    pub width: u32,
    pub height: u32,
    pub seed: u32,
    pub zsobol: [u32; 2],
    /// `GpuSamplerRefs::light_count`.
    pub light_count: u32,
    /// The scalars of `GpuGuideRefs` (the guide's lookup, sampling and learning read them at
    /// every vertex and shadow ray).
    pub guide_table_size: u32,
    pub guide_k: u32,
    pub guide_max_probe: u32,
    pub guide_flags: u32,
    pub guide_scale: f32,
    pub guide_lod_factor2: f32,
    pub guide_b: f32,
    /// The camera's position (the guide's and the filter's level of detail), as three words:
    /// a vec3 would be aligned to 16 bytes.
    pub camera_origin: [f32; 3],
    pub _pad: u32,
}

impl PtPush {
    /// A pass's push constants with the globals' copies filled from `g` and the rest zero.
    pub fn of(g: &GpuPtGlobals) -> Self {
        let [x, y, z, _] = g.camera.origin;
        Self {
            max_depth: g.max_depth,
            shadow_stride: g.shadow_rays,
            flags: g.flags,
            width: g.width,
            height: g.height,
            seed: g.seed,
            zsobol: g.zsobol,
            light_count: g.light_sampler.light_count,
            guide_table_size: g.guide.table_size,
            guide_k: g.guide.k,
            guide_max_probe: g.guide.max_probe,
            guide_flags: g.guide.flags,
            guide_scale: g.guide.scale,
            guide_lod_factor2: g.guide.lod_factor2,
            guide_b: g.guide.b,
            camera_origin: [x, y, z],
            ..Zeroable::zeroed()
        }
    }
}

/// Push constants of `trace.comp`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct TracePush {
    pub scene: GpuSceneRefs,
    pub ray_count: u32,
    /// 0: closest hit, 1: any hit.
    pub any_hit: u32,
    /// The hit index of the first ray in the bound view: a batch past the device's texel limit
    /// is traced through several views.
    pub first_ray: u32,
    pub _pad: u32,
}

/// A pinhole camera: a primary ray through pixel coordinates (sx, sy) ∈ [-1,1]² has direction
/// `forward + sx·right + sy·up` (right and up are pre-scaled by the field of view and aspect).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct GpuCamera {
    pub origin: [f32; 4],
    pub right: [f32; 4],
    pub up: [f32; 4],
    pub forward: [f32; 4],
}
