//! The white furnace: a closed room with a box standing in it, every surface the same Lambert
//! albedo ρ and the same one-sided emission Le, split into many emitting patches. Whatever a path
//! meets, every vertex sees Le plus ρ times the same again, so a pixel's expected value is exactly
//! Le · Σ_{i=0..D} ρ^i at pbrt's max depth D, for any unbiased light sampler. The box hides part of
//! the room from every point, so shadow rays, occluded lights and the guide's visibility learning
//! all take part; its walls meet the floor in corners, where ray offsets are tested.

use glam::Vec3;
use shadowguide::scene::{Camera, Material, Scene};

/// Albedo per channel: different, so that a channel mix-up shows.
pub const RHO: [f32; 3] = [0.6, 0.45, 0.3];
/// Emitted radiance per channel.
pub const LE: [f32; 3] = [0.6, 1.0, 1.4];

/// The room is `[0, 4] × [0, 3] × [0, 4]`; the box stands on its floor.
const ROOM: Vec3 = Vec3::new(4.0, 3.0, 4.0);
const BOX_LO: Vec3 = Vec3::new(1.3, 0.0, 1.4);
const BOX_HI: Vec3 = Vec3::new(2.5, 1.6, 2.6);

/// The expected value of every pixel at max depth `depth`: Le · Σ_{i=0..D} ρ^i.
pub fn expected(depth: u32) -> [f64; 3] {
    std::array::from_fn(|c| LE[c] as f64 * (0..=depth).map(|i| (RHO[c] as f64).powi(i as i32)).sum::<f64>())
}

/// Adds the parallelogram `origin + s·e1 + t·e2` (s, t ∈ [0, 1]) split into `nu × nv` quads of two
/// triangles each, facing `e1 × e2`.
fn add_patches(scene: &mut Scene, origin: Vec3, e1: Vec3, e2: Vec3, nu: u32, nv: u32) {
    let at = |i: u32, j: u32| origin + e1 * (i as f32 / nu as f32) + e2 * (j as f32 / nv as f32);
    for j in 0..nv {
        for i in 0..nu {
            super::add_quad(scene, [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)], 0);
        }
    }
}

/// The furnace scene and a camera inside it that sees the box, the walls and a corner behind it.
/// `patches` quads along each edge of a wall (two triangles each).
pub fn scene(patches: u32) -> (Scene, Camera) {
    let mut scene = Scene {
        materials: vec![Material {
            name: "furnace".into(),
            base_color: [RHO[0], RHO[1], RHO[2], 1.0],
            emission: Vec3::from_array(LE),
            double_sided: false,
            ..Material::default()
        }],
        ..Default::default()
    };
    let (x, y, z) = (Vec3::X * ROOM.x, Vec3::Y * ROOM.y, Vec3::Z * ROOM.z);
    let n = patches;
    // The room's six walls, facing in.
    add_patches(&mut scene, Vec3::ZERO, z, x, n, n); // floor, +y
    add_patches(&mut scene, y, x, z, n, n); // ceiling, −y
    add_patches(&mut scene, Vec3::ZERO, x, y, n, n); // z = 0, +z
    add_patches(&mut scene, z, y, x, n, n); // z = 4, −z
    add_patches(&mut scene, Vec3::ZERO, y, z, n, n); // x = 0, +x
    add_patches(&mut scene, x, z, y, n, n); // x = 4, −x
                                            // The box's four sides and top, facing out; no bottom: it stands on the floor.
    let d = BOX_HI - BOX_LO;
    let (bx, by, bz) = (Vec3::X * d.x, Vec3::Y * d.y, Vec3::Z * d.z);
    let m = (n / 2).max(2);
    add_patches(&mut scene, BOX_LO, by, bx, m, m); // z = lo, −z
    add_patches(&mut scene, BOX_LO + bz, bx, by, m, m); // z = hi, +z
    add_patches(&mut scene, BOX_LO, bz, by, m, m); // x = lo, −x
    add_patches(&mut scene, BOX_LO + bx, by, bz, m, m); // x = hi, +x
    add_patches(&mut scene, BOX_LO + by, bz, bx, m, m); // top, +y
    let camera = Camera::look_at("furnace", Vec3::new(3.7, 2.4, 3.8), Vec3::new(1.2, 0.6, 1.0), 1.3);
    (scene, camera)
}
