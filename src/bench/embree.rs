//! Intel Embree 3 tracing the very rays `bench-trace` gives the GPU and the CPU twin: the anchor
//! the traversal's speed is measured against, in the same run (`--features embree`).

use std::time::Instant;

use anyhow::{anyhow, Result};
use embree3::{BufferUsage, Device, Format, GeometryKind, IntersectContext, Ray, RayHit, Scene};
use glam::Vec3;
use rayon::prelude::*;

use crate::layout::{GpuHit, GpuRay, MISS};

/// Rays per rayon task: large enough that a task's overhead does not show.
const CHUNK: usize = 1024;

/// One triangle mesh in an Embree scene (default build quality, not robust: Embree's fast path).
pub struct EmbreeScene {
    scene: Scene<'static>,
    pub build_ms: f64,
}

impl EmbreeScene {
    /// Over triangles given as corners; a hit's primitive id is the triangle's index.
    pub fn build(corners: &[[Vec3; 3]]) -> Result<Self> {
        let start = Instant::now();
        let device = Device::new().map_err(|e| anyhow!("Embree device: {e:?}"))?;
        let mut scene = device.create_scene().map_err(|e| anyhow!("Embree scene: {e:?}"))?;
        let mut mesh = device.create_geometry(GeometryKind::TRIANGLE).map_err(|e| anyhow!("Embree geometry: {e:?}"))?;
        let n = corners.len();
        mesh.set_new_buffer::<[f32; 3]>(BufferUsage::VERTEX, 0, Format::FLOAT3, 12, 3 * n)
            .map_err(|e| anyhow!("Embree vertex buffer: {e:?}"))?
            .copy_from_slice(&corners.iter().flatten().map(|v| v.to_array()).collect::<Vec<_>>());
        let indices: Vec<[u32; 3]> = (0..n as u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
        mesh.set_new_buffer::<[u32; 3]>(BufferUsage::INDEX, 0, Format::UINT3, 12, n)
            .map_err(|e| anyhow!("Embree index buffer: {e:?}"))?
            .copy_from_slice(&indices);
        let mesh = mesh.commit();
        scene.attach_geometry(&mesh);
        scene.commit();
        Ok(Self { scene, build_ms: start.elapsed().as_secs_f64() * 1e3 })
    }

    /// Traces `rays` on all rayon threads, one `rtcIntersect1` / `rtcOccluded1` each; the hits
    /// in our layout (any-hit: the hit's id is 0 for occluded, as only whether it hit matters).
    pub fn trace(&self, rays: &[GpuRay], any_hit: bool) -> Vec<GpuHit> {
        let mut hits = vec![GpuHit { t: 0.0, tri: MISS, u: 0.0, v: 0.0 }; rays.len()];
        hits.par_chunks_mut(CHUNK).zip(rays.par_chunks(CHUNK)).for_each(|(hits, rays)| {
            let mut ctx = IntersectContext::incoherent();
            for (hit, r) in hits.iter_mut().zip(rays) {
                let ray = Ray::segment(r.origin, r.dir, r.tmin, r.tmax);
                if any_hit {
                    let mut ray = ray;
                    if self.scene.occluded(&mut ctx, &mut ray) {
                        *hit = GpuHit { t: 0.0, tri: 0, u: 0.0, v: 0.0 };
                    }
                } else {
                    let mut rh = RayHit::from(ray);
                    self.scene.intersect(&mut ctx, &mut rh);
                    if rh.hit.is_valid() {
                        *hit = GpuHit { t: rh.ray.tfar, tri: rh.hit.primID, u: rh.hit.u, v: rh.hit.v };
                    }
                }
            }
        });
        hits
    }

    /// The median wall time in ms of `repeat` traces of `rays`, and the hits.
    pub fn time(&self, rays: &[GpuRay], any_hit: bool, repeat: u32) -> (f64, Vec<GpuHit>) {
        let mut times = Vec::new();
        let mut hits = Vec::new();
        for _ in 0..repeat.max(1) {
            let start = Instant::now();
            hits = self.trace(rays, any_hit);
            times.push(start.elapsed().as_secs_f64() * 1e3);
        }
        times.sort_by(f64::total_cmp);
        (times[times.len() / 2], hits)
    }
}
