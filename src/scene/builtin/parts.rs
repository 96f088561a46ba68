//! What the evaluation scenes share: deterministic choices, cameras, emitter quads and palettes.

use glam::{Quat, Vec3};

use crate::scene::gltf_writer::*;

/// A deterministic stream of choices: splitmix64 from a fixed seed. Integer arithmetic only,
/// and floats made from 24 random bits (exact in f32), so every platform and every version of
/// every dependency draws the same scene — unlike `rand`, whose streams may change.
pub(super) struct Choices(u64);

impl Choices {
    pub(super) fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub(super) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (multiply-shift, no modulo bias worth the name for small n).
    pub(super) fn below(&mut self, n: usize) -> usize {
        (((self.next_u64() >> 32) * n as u64) >> 32) as usize
    }

    /// Uniform in [0, 1).
    pub(super) fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u32 << 24) as f32
    }

    /// Uniform in [lo, hi).
    pub(super) fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }

    pub(super) fn chance(&mut self, p: f32) -> bool {
        self.unit() < p
    }
}

/// The rotation that turns a node's -Z (where cameras look and spots point) towards `forward`,
/// keeping +Y up. Made of scalar products, square roots and divisions only, which IEEE rounds
/// exactly, so it is bit-identical everywhere (libm's sin/cos need not be). The quaternion is
/// not renormalized: `Quat`'s SIMD dot product may sum in a different order on another CPU, and
/// from orthonormal axes it is unit length to rounding already.
pub(super) fn look_rotation(forward: Vec3) -> Quat {
    let back = -forward.normalize();
    // Straight up or down, +Y cannot be "up"; any horizontal axis will do.
    let up_hint = if back.y.abs() > 0.999 { Vec3::Z } else { Vec3::Y };
    let right = up_hint.cross(back).normalize();
    let up = back.cross(right);
    Quat::from_rotation_axes(right, up, back)
}

/// A camera named `name` at `eye` looking at `target`.
pub(super) fn add_look_at_camera(b: &mut GltfBuilder, name: &str, eye: Vec3, target: Vec3, yfov: f32) {
    let camera = b.add_camera(name, yfov, None);
    b.add_node(&NodeDesc {
        camera: Some(camera),
        translation: eye,
        rotation: look_rotation(target - eye),
        ..NodeDesc::new(name)
    });
}

/// A node showing one mesh.
pub(super) fn add_mesh_node(b: &mut GltfBuilder, name: &str, mesh: usize) {
    b.add_node(&NodeDesc { mesh: Some(mesh), ..NodeDesc::new(name) });
}

/// A small square emitter of half-size `h` centred at `c`, facing down (a ceiling light).
pub(super) fn down_facing_square(c: Vec3, h: f32) -> MeshData {
    let v = |dx: f32, dz: f32| Vec3::new(c.x + dx, c.y, c.z + dz);
    // Counter-clockwise seen from below.
    MeshData::quad([v(-h, -h), v(h, -h), v(h, h), v(-h, h)]).without_uvs()
}

/// A rectangle on a vertical facade: centre `c`, outward normal `n` (horizontal), `w` wide and
/// `h` tall, counter-clockwise seen from outside.
pub(super) fn facade_rect(c: Vec3, n: Vec3, w: f32, h: f32) -> MeshData {
    // Tangent such that tangent × up = n: the quad's counter-clockwise normal.
    let t = Vec3::Y.cross(n) * (0.5 * w);
    let u = Vec3::new(0.0, 0.5 * h, 0.0);
    MeshData::quad([c - t - u, c + t - u, c + t + u, c - t + u]).without_uvs()
}

/// A set of emissive materials (every colour × every strength) and the quads that use each:
/// a thousand lights then need a few dozen materials and primitives, not a thousand.
pub(super) struct EmitterPalette {
    name: &'static str,
    colours: &'static [(&'static str, [f32; 3])],
    strengths: &'static [f32],
    groups: Vec<MeshData>,
}

impl EmitterPalette {
    pub(super) fn new(
        name: &'static str,
        colours: &'static [(&'static str, [f32; 3])],
        strengths: &'static [f32],
    ) -> Self {
        Self { name, colours, strengths, groups: vec![MeshData::default(); colours.len() * strengths.len()] }
    }

    pub(super) fn len(&self) -> usize {
        self.groups.len()
    }

    /// Adds `quad` with material `m` (an index below `len()`).
    pub(super) fn add(&mut self, m: usize, quad: &MeshData) {
        self.groups[m].append(quad);
    }

    /// Adds `quad` with a material drawn uniformly from the palette.
    pub(super) fn add_random(&mut self, c: &mut Choices, quad: &MeshData) {
        let m = c.below(self.len());
        self.add(m, quad);
    }

    /// One mesh with a primitive per material that got quads (unused ones are left out, so the
    /// file holds no unused objects).
    pub(super) fn add_to(self, b: &mut GltfBuilder) -> usize {
        let mut parts = Vec::new();
        for (m, data) in self.groups.iter().enumerate() {
            if data.positions.is_empty() {
                continue;
            }
            let (colour_name, rgb) = self.colours[m / self.strengths.len()];
            let strength = self.strengths[m % self.strengths.len()];
            let name = format!("{} {colour_name} {strength}", self.name);
            parts.push((b.add_material(&MaterialDesc::emitter(&name, rgb, strength)), data));
        }
        let primitives: Vec<PrimitiveDesc> = parts
            .iter()
            .map(|&(material, data)| PrimitiveDesc { data, material: Some(material), topology: Topology::Triangles })
            .collect();
        b.add_mesh(self.name, &primitives)
    }
}
