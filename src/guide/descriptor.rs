//! Where a path vertex's cell is (slides 9–11): level of detail from the distance to the camera,
//! a jitter in the tangent plane (stochastic interpolation), the quantized position at the jittered
//! point's level, optionally a quantized normal, and two hashes of that descriptor: the slot and
//! the verification key stored in its place.
//!
//! Bit-exact twin of `glsl/guide/hash_grid.glsl`: only IEEE additions, multiplications and one
//! square root-free path (the GLSL side marks them `precise` so nothing is fused), and the level is
//! read off the float exponent instead of calling `log2`.

use glam::Vec3;

use crate::rng::pcg_hash;

/// Parameters of the grid, shared by every lookup of a render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridParams {
    pub camera: Vec3,
    /// Edge of the finest cell (level 0), world units.
    pub scale: f32,
    /// (pixel angle × pixels per cell / scale)²: a vertex at distance d gets level
    /// ⌊log2(d · pixel angle · pixels per cell / scale)⌋ = ⌊log2(d² · lod_factor²)/2⌋, clamped ≥ 0.
    pub lod_factor2: f32,
    pub jitter: bool,
    pub use_normal: bool,
    /// The incident direction's bucket as part of the descriptor (`--guide-direction`).
    pub use_direction: bool,
    /// The BSDF layer id as part of the descriptor (`--guide-layer`).
    pub use_layer: bool,
}

impl GridParams {
    /// Cells of about `pixels_per_cell` pixels across wherever they are seen from the camera:
    /// finest `scale`, pixel angle from the vertical field of view and image height; no jitter
    /// and no descriptor parts (`GuideSettings::grid_params` sets them as asked).
    pub fn new(camera: Vec3, scale: f32, yfov: f32, height: u32, pixels_per_cell: f32) -> Self {
        let pixel_angle = 2.0 * (yfov * 0.5).tan() / height as f32;
        let k = pixel_angle * pixels_per_cell / scale;
        Self {
            camera,
            scale,
            lod_factor2: k * k,
            jitter: false,
            use_normal: false,
            use_direction: false,
            use_layer: false,
        }
    }
}

/// The most levels a grid has (cells up to 2^MAX_LEVEL × scale).
pub const MAX_LEVEL: i32 = 24;

/// A direction bucket that is not part of the descriptor.
pub const NO_BUCKET: u32 = 6;

/// `GridVertex::layer`'s bit for a narrow glossy lobe: the vertex's cells are `NARROW_LOBE_LEVELS`
/// levels finer and take the incident direction's bucket (`vertex_layer`). What such a surface
/// reflects of the lights moves with the point seen and the side it is seen from, so a cell sized
/// for diffuse light blurs it (the glossy hall's direct light, 16 / 64 spp: 1.6× / 1.8× less error
/// with cells a quarter of the edge, one level 1.3×, three 1.3×; with the direction too 1.77× /
/// 2.18×).
pub const NARROW_LOBE: u32 = 2;

/// How many levels finer a narrow-lobe vertex's cells are.
pub const NARROW_LOBE_LEVELS: i32 = 2;

/// A glossy-dominated BSDF's lobe is narrow below this GGX alpha (glTF roughness 0.5); twin:
/// `GUIDE_NARROW_LOBE_ALPHA`. (With the rough ones too the glossy hall gained less, 1.55×.)
pub const NARROW_LOBE_ALPHA: f32 = 0.25;

/// The layer word of path vertex `depth` (0: the camera's) on `bsdf` (`GridVertex::layer`): its
/// BSDF layer, and `NARROW_LOBE` at the camera's vertex where that is glossy with a narrow lobe
/// and `fine_glossy` (`--guide-*`) asks for finer cells there. Only there: a later vertex's
/// footprint has grown with the bounces before it, and there the finer cells cost more than they
/// gained (the glossy hall at depth 3, 160×100, seeds 0–2: 5% less error for 35% more twin time,
/// and 7× the cells at 256², depth 5; at the first vertex alone 3% for 10%). Twin:
/// `guide_vertex_layer` in guide.glsl.
pub fn vertex_layer(bsdf: &crate::bsdf::Bsdf, fine_glossy: bool, depth: u32) -> u32 {
    let layer = bsdf.layer();
    let narrow = fine_glossy && depth == 0 && layer == 1 && bsdf.alpha < NARROW_LOBE_ALPHA;
    layer | if narrow { NARROW_LOBE } else { 0 }
}

/// What a descriptor is made of at one path vertex.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridVertex {
    pub p: Vec3,
    /// Unit normal, on the side of `wo`.
    pub n: Vec3,
    /// Unit direction toward where the path came from.
    pub wo: Vec3,
    /// Bit 0 the BSDF layer id (0 diffuse-dominated, 1 glossy-dominated: `Bsdf::layer`), bit 1
    /// `NARROW_LOBE` (`Bsdf::grid_layer`).
    pub layer: u32,
}

impl GridVertex {
    /// A vertex seen head-on, of layer 0.
    pub fn new(p: Vec3, n: Vec3) -> Self {
        Self { p, n, wo: n, layer: 0 }
    }
}

/// A quantized descriptor: integer cell coordinates at a level, and the optional parts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Descriptor {
    pub cell: [i32; 3],
    pub level: i32,
    /// 0..6: the normal's dominant axis and sign; `NO_BUCKET` when normals are not used.
    pub normal: u32,
    /// 0..6: the incident direction's dominant axis and sign; `NO_BUCKET` when not used.
    pub direction: u32,
    /// The BSDF layer id; 0 when layers are not used.
    pub layer: u32,
    /// Which half of the pixels learns into the cell (see `HashGrid::split`); 0 when not split.
    pub half: u32,
}

fn dist2(a: Vec3, b: Vec3) -> f32 {
    let d = a - b;
    d.x * d.x + d.y * d.y + d.z * d.z
}

/// ⌊log2(d · k)⌋ clamped to 0..MAX_LEVEL, from d²·k² by its float exponent.
pub fn level_of_detail(params: &GridParams, p: Vec3) -> i32 {
    let v = dist2(p, params.camera) * params.lod_factor2;
    if v.is_nan() || v < 1.0 {
        return 0;
    }
    let exponent = ((v.to_bits() >> 23) & 0xff) as i32 - 127;
    (exponent >> 1).clamp(0, MAX_LEVEL)
}

/// The level of a vertex at `p` of layer word `layer`: a narrow glossy lobe's finer.
pub fn vertex_level(params: &GridParams, p: Vec3, layer: u32) -> i32 {
    let level = level_of_detail(params, p);
    if layer & NARROW_LOBE != 0 {
        (level - NARROW_LOBE_LEVELS).max(0)
    } else {
        level
    }
}

/// Cell edge at `level`: scale · 2^level, exactly.
pub fn cell_size(params: &GridParams, level: i32) -> f32 {
    params.scale * f32::from_bits(((level + 127) as u32) << 23)
}

/// An orthonormal basis around unit n (Duff et al. 2017), as `basis()` in bsdf.glsl.
fn tangents(n: Vec3) -> (Vec3, Vec3) {
    crate::bsdf::basis(n)
}

/// The dominant axis and sign of a direction: 0..6.
pub fn direction_bucket(n: Vec3) -> u32 {
    let a = n.abs();
    if a.x >= a.y && a.x >= a.z {
        (n.x < 0.0) as u32
    } else if a.y >= a.z {
        2 + (n.y < 0.0) as u32
    } else {
        4 + (n.z < 0.0) as u32
    }
}

/// ⌊v⌋ clamped to ±10^9 (NaN: 0), as an integer. Rounded by hand: `f32::floor` is a libm call
/// without SSE4.1; truncation corrected by one below zero gives the same integer, since every
/// float of magnitude 2^23 or more is one already.
fn quantize(v: f32) -> i32 {
    let v = v.clamp(-1.0e9, 1.0e9);
    let t = v as i32;
    t - ((t as f32) > v) as i32
}

/// The descriptor of vertex `v` (of half 0); `u` jitters it (ignored without jitter).
pub fn descriptor(params: &GridParams, v: &GridVertex, u: [f32; 2]) -> Descriptor {
    let (p, n) = (v.p, v.n);
    let mut x = p;
    if params.jitter {
        let size = cell_size(params, vertex_level(params, p, v.layer));
        let (t, b) = tangents(n);
        let (ju, jv) = ((u[0] - 0.5) * size, (u[1] - 0.5) * size);
        x = Vec3::new(p.x + (t.x * ju + b.x * jv), p.y + (t.y * ju + b.y * jv), p.z + (t.z * ju + b.z * jv));
    }
    let level = vertex_level(params, x, v.layer);
    // x / (scale · 2^level) as x · (1/scale) · 2^-level: the power of two is exact.
    let inv = (1.0 / params.scale) * f32::from_bits(((127 - level) as u32) << 23);
    Descriptor {
        cell: [quantize(x.x * inv), quantize(x.y * inv), quantize(x.z * inv)],
        level,
        normal: if params.use_normal { direction_bucket(n) } else { NO_BUCKET },
        // A narrow lobe reflects other lights toward other directions: its cells take wo's bucket.
        direction: if params.use_direction || v.layer & NARROW_LOBE != 0 { direction_bucket(v.wo) } else { NO_BUCKET },
        layer: if params.use_layer { v.layer & 1 } else { 0 },
        half: 0,
    }
}

fn hash_words(seed: u32, d: &Descriptor) -> u32 {
    pcg_hash(hash_prefix(seed, d) ^ d.half)
}

/// The hash of every word but the last, the half (which a lookup hashes twice: its own, the other).
fn hash_prefix(seed: u32, d: &Descriptor) -> u32 {
    let mut h = seed;
    for w in [d.cell[0] as u32, d.cell[1] as u32, d.cell[2] as u32, packed_parts(d)] {
        h = pcg_hash(h ^ w);
    }
    h
}

/// The level and the optional parts in one word, each in its own bits (level 0..=MAX_LEVEL, the
/// buckets 0..=6, the layer 0 or 1): one hash round instead of four, and no two descriptors share it.
fn packed_parts(d: &Descriptor) -> u32 {
    d.level as u32 | d.normal << 8 | d.direction << 12 | d.layer << 16
}

/// `hash` and `hash2` of `d` in half 0 and in half 1 (`d.half` ignored), the shared words hashed
/// once: what a split lookup needs of its own half and of the other.
pub fn hashes_by_half(d: &Descriptor) -> [(u32, u32); 2] {
    let (slot, key) = (hash_prefix(0x9e37_79b9, d), hash_prefix(0x85eb_ca6b, d));
    [0, 1].map(|half| (pcg_hash(slot ^ half), pcg_hash(key ^ half).max(1)))
}

/// The slot hash (before `% table_size`).
pub fn hash(d: &Descriptor) -> u32 {
    hash_words(0x9e37_79b9, d)
}

/// The verification key: an independent hash, never 0 (0 marks an empty slot).
pub fn hash2(d: &Descriptor) -> u32 {
    hash_words(0x85eb_ca6b, d).max(1)
}
