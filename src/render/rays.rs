//! Ray batches for tests and benchmarks: coherent primary rays, incoherent diffuse bounces, and
//! random rays through a scene's bounds.

use glam::Vec3;

use super::camera::camera_to_gpu;
use crate::layout::{GpuHit, GpuRay, MISS};
use crate::rng::Rng;
use crate::scene::{Camera, Scene};

/// One ray through the centre of every pixel, row by row.
pub fn primary_rays(camera: &Camera, width: u32, height: u32) -> Vec<GpuRay> {
    let cam = camera_to_gpu(camera, width, height);
    let v = |a: [f32; 4]| Vec3::new(a[0], a[1], a[2]);
    let (o, r, u, f) = (v(cam.origin), v(cam.right), v(cam.up), v(cam.forward));
    (0..height)
        .flat_map(|y| (0..width).map(move |x| (x, y)))
        .map(|(x, y)| {
            let sx = 2.0 * (x as f32 + 0.5) / width as f32 - 1.0;
            let sy = 1.0 - 2.0 * (y as f32 + 0.5) / height as f32;
            let d = (f + sx * r + sy * u).normalize();
            GpuRay { origin: o.to_array(), tmin: 0.0, dir: d.to_array(), tmax: f32::INFINITY }
        })
        .collect()
}

/// Cosine-distributed bounces from the hit points of `rays` (misses are dropped): the incoherent
/// rays a path tracer traces after the first vertex.
pub fn bounce_rays(scene: &Scene, rays: &[GpuRay], hits: &[GpuHit], seed: u32) -> Vec<GpuRay> {
    rays.iter()
        .zip(hits)
        .enumerate()
        .filter(|(_, (_, h))| h.tri != MISS)
        .map(|(i, (r, h))| {
            let [a, b, c] = scene.triangle_positions(h.tri as usize);
            let mut n = (b - a).cross(c - a).normalize_or_zero();
            let dir = Vec3::from_array(r.dir);
            if n.dot(dir) > 0.0 {
                n = -n;
            }
            let p = Vec3::from_array(r.origin) + dir * h.t;
            let mut rng = Rng::seed(i as u32, 1, seed);
            let d = cosine_direction(n, rng.next_f32(), rng.next_f32());
            let scale = 1e-4 * p.abs().max_element().max(1.0);
            GpuRay { origin: (p + n * scale).to_array(), tmin: 0.0, dir: d.to_array(), tmax: f32::INFINITY }
        })
        .collect()
}

/// Rays between two uniform random points of the (slightly enlarged) bounds, with random `tmax`
/// for some, so that both closest- and any-hit queries see hits, misses and cut-offs.
pub fn random_rays(scene: &Scene, count: usize, seed: u32) -> Vec<GpuRay> {
    let (lo, hi) = scene.bounds().unwrap_or((Vec3::splat(-1.0), Vec3::splat(1.0)));
    let pad = (hi - lo) * 0.05;
    let (lo, hi) = (lo - pad, hi + pad);
    (0..count)
        .map(|i| {
            let mut rng = Rng::seed(i as u32, 2, seed);
            let mut point = || lo + (hi - lo) * Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
            let o = point();
            let t = point();
            let d = (t - o).normalize_or(Vec3::Z);
            let tmax = if i % 2 == 0 { f32::INFINITY } else { (t - o).length() };
            GpuRay { origin: o.to_array(), tmin: 0.0, dir: d.to_array(), tmax }
        })
        .collect()
}

fn cosine_direction(n: Vec3, u1: f32, u2: f32) -> Vec3 {
    let (t, b) = n.any_orthonormal_pair();
    let r = u1.sqrt();
    let phi = 2.0 * std::f32::consts::PI * u2;
    (t * (r * phi.cos()) + b * (r * phi.sin()) + n * (1.0 - u1).max(0.0).sqrt()).normalize()
}
