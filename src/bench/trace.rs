//! `bench-trace`: rays per second of the GPU traversal and of its CPU twin, in one run.

use std::fmt::Write as _;
use std::time::Instant;

use anyhow::Result;

use crate::bvh::{self, Bvh};
use crate::layout::{GpuHit, GpuRay, MISS};
use crate::render::rays::{bounce_rays, primary_rays};
use crate::render::{gpu_scene::triangle_corners, GpuOptions, GpuTracer};
use crate::scene::{Camera, Scene};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

struct Row {
    rays: &'static str,
    query: &'static str,
    count: usize,
    gpu_ms: f64,
    cpu_ms: f64,
    hit_fraction: f64,
}

fn cpu_ms(bvh: &Bvh, rays: &[GpuRay], any: bool, repeat: u32) -> (f64, Vec<GpuHit>) {
    let mut times = Vec::new();
    let mut hits = Vec::new();
    for _ in 0..repeat {
        let start = Instant::now();
        hits = bvh::trace_batch(&bvh.nodes, &bvh.triangles, rays, any);
        times.push(start.elapsed().as_secs_f64() * 1e3);
    }
    (median(times), hits)
}

/// Runs the benchmark and returns its report (a markdown table).
pub fn bench_trace(gpu: &GpuOptions, scene: &Scene, camera: &Camera, width: u32, repeat: u32) -> Result<String> {
    let bvh = Bvh::build(&triangle_corners(scene))?;
    let build_ms = bvh.build_time.as_secs_f64() * 1e3;
    let (nodes, depth) = (bvh.nodes.len(), bvh.depth);
    let bvh_mib = (bvh.node_bytes() + bvh.triangle_bytes()) as f64 / 1048576.0;
    let tracer = GpuTracer::open(gpu)?;
    let gpu_scene = tracer.upload(scene, bvh)?;

    let primary = primary_rays(camera, width, width);
    let primary_hits = tracer.trace(&gpu_scene, &primary, false)?;
    let bounce = bounce_rays(scene, &primary, &primary_hits, 7);
    let bvh = &gpu_scene.bvh;
    let mut rows = Vec::new();
    for (label, rays) in [("primary", &primary), ("diffuse bounce", &bounce)] {
        if rays.is_empty() {
            continue;
        }
        for (query, any) in [("closest", false), ("any", true)] {
            let gpu = tracer.time(&gpu_scene, rays, any, repeat)?;
            let (cpu, hits) = cpu_ms(bvh, rays, any, repeat);
            let hit_fraction = hits.iter().filter(|h| h.tri != MISS).count() as f64 / hits.len() as f64;
            rows.push(Row { rays: label, query, count: rays.len(), gpu_ms: gpu, cpu_ms: cpu, hit_fraction });
        }
    }

    let mut out = String::new();
    writeln!(out, "scene: {} triangles; device: {}", scene.triangles.len(), tracer.device_name())?;
    writeln!(
        out,
        "BVH: built in {build_ms:.0} ms, {nodes} nodes, depth {depth}, {bvh_mib:.1} MiB (nodes + triangles); \
         CPU twin on {} threads",
        rayon::current_num_threads()
    )?;
    writeln!(out)?;
    writeln!(out, "| rays | query | count | hit % | GPU Mrays/s | CPU Mrays/s | GPU ms | CPU ms |")?;
    writeln!(out, "|---|---|---:|---:|---:|---:|---:|---:|")?;
    for r in &rows {
        let rate = |ms: f64| r.count as f64 / (ms * 1e-3) / 1e6;
        writeln!(
            out,
            "| {} | {} | {} | {:.1} | {:.2} | {:.2} | {:.1} | {:.1} |",
            r.rays,
            r.query,
            r.count,
            100.0 * r.hit_fraction,
            rate(r.gpu_ms),
            rate(r.cpu_ms),
            r.gpu_ms,
            r.cpu_ms
        )?;
    }
    writeln!(
        out,
        "\nGPU time from timestamp queries (median of {repeat}); CPU time is wall clock (median of {repeat})."
    )?;
    tracer.check_validation()?;
    Ok(out)
}
