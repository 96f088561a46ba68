//! `bench-trace`: rays per second of the GPU traversal and of its CPU twin, and of Intel Embree
//! when built with `--features embree`, over the same rays in one run.

use std::fmt::Write as _;
use std::time::Instant;

use anyhow::Result;

use crate::bvh::{Bvh, WalkWork};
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
    /// The walks' work over all rays (untimed: the same in every run).
    work: WalkWork,
    embree: Option<EmbreeRow>,
}

/// Embree's figures in a row: its median time, the share of rays whose hit (triangle, or whether
/// any) equals the twin's, and the GPU's and the twin's rates over Embree's as medians over the
/// rounds (each round times all three one after another, so a drift of the machine's speed
/// moves them together).
struct EmbreeRow {
    ms: f64,
    same: f64,
    gpu_ratio: f64,
    cpu_ratio: f64,
}

/// The same rays through Embree, when this build has it.
#[cfg(feature = "embree")]
struct Baseline(super::embree::EmbreeScene);

#[cfg(feature = "embree")]
impl Baseline {
    fn build(scene: &Scene) -> Result<Option<Self>> {
        Ok(Some(Self(super::embree::EmbreeScene::build(&triangle_corners(scene))?)))
    }

    fn describe(&self) -> String {
        format!("Embree 3 (not robust, {} threads) built in {:.0} ms", rayon::current_num_threads(), self.0.build_ms)
    }

    fn once(&self, rays: &[GpuRay], any: bool, twin: &[GpuHit]) -> (f64, f64) {
        let (ms, hits) = self.0.time(rays, any, 1);
        let same = hits
            .iter()
            .zip(twin)
            .filter(|(e, c)| if any { (e.tri == MISS) == (c.tri == MISS) } else { e.tri == c.tri });
        (ms, same.count() as f64 / rays.len().max(1) as f64)
    }
}

#[cfg(not(feature = "embree"))]
struct Baseline;

#[cfg(not(feature = "embree"))]
impl Baseline {
    fn build(_scene: &Scene) -> Result<Option<Self>> {
        Ok(None)
    }

    fn describe(&self) -> String {
        String::new()
    }

    fn once(&self, _rays: &[GpuRay], _any: bool, _twin: &[GpuHit]) -> (f64, f64) {
        (0.0, 0.0)
    }
}

/// The twin's wall time in ms for one pass over `rays`, and its hits.
fn cpu_once(bvh: &Bvh, rays: &[GpuRay], any: bool) -> (f64, Vec<GpuHit>) {
    let start = Instant::now();
    let hits = bvh.trace_batch(rays, any);
    (start.elapsed().as_secs_f64() * 1e3, hits)
}

/// Runs the benchmark and returns its report (a markdown table).
pub fn bench_trace(gpu: &GpuOptions, scene: &Scene, camera: &Camera, width: u32, repeat: u32) -> Result<String> {
    let bvh = Bvh::build(&triangle_corners(scene))?;
    let build_ms = bvh.build_time.as_secs_f64() * 1e3;
    let (nodes, depth) = (bvh.wide.len(), bvh.depth);
    let bvh_mib = (bvh.node_bytes() + bvh.triangle_bytes()) as f64 / 1048576.0;
    let baseline = Baseline::build(scene)?;
    let tracer = GpuTracer::open(gpu)?;
    let gpu_scene = tracer.upload(scene, bvh)?;

    let primary = primary_rays(camera, width, width);
    let primary_hits = tracer.trace(&gpu_scene, &primary, false)?;
    let bounce = bounce_rays(scene, &primary, &primary_hits, 7);
    let bvh = &gpu_scene.bvh;
    let start = Instant::now();
    let twin_mib = bvh.twin().bytes() as f64 / 1048576.0;
    let twin_ms = start.elapsed().as_secs_f64() * 1e3;
    let mut rows = Vec::new();
    for (label, rays) in [("primary", &primary), ("diffuse bounce", &bounce)] {
        if rays.is_empty() {
            continue;
        }
        for (query, any) in [("closest", false), ("any", true)] {
            let mut gpu = tracer.timed(&gpu_scene, rays, any)?;
            let (mut gpu_ms, mut cpu_ms, mut embree_ms, mut gpu_ratio, mut cpu_ratio) =
                (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
            let (mut hits, mut same) = (Vec::new(), 0.0);
            for _ in 0..repeat.max(1) {
                let g = gpu.once()?;
                let c;
                (c, hits) = cpu_once(bvh, rays, any);
                gpu_ms.push(g);
                cpu_ms.push(c);
                if let Some(b) = &baseline {
                    let e;
                    (e, same) = b.once(rays, any, &hits);
                    embree_ms.push(e);
                    gpu_ratio.push(e / g);
                    cpu_ratio.push(e / c);
                }
            }
            let hit_fraction = hits.iter().filter(|h| h.tri != MISS).count() as f64 / hits.len() as f64;
            let embree = baseline.as_ref().map(|_| EmbreeRow {
                ms: median(embree_ms),
                same,
                gpu_ratio: median(gpu_ratio),
                cpu_ratio: median(cpu_ratio),
            });
            let (gpu_ms, cpu_ms) = (median(gpu_ms), median(cpu_ms));
            let work = bvh.work_batch(rays, any);
            rows.push(Row { rays: label, query, count: rays.len(), gpu_ms, cpu_ms, hit_fraction, work, embree });
        }
    }

    let mut out = String::new();
    writeln!(out, "scene: {} triangles; device: {}", scene.triangles.len(), tracer.device_name())?;
    writeln!(
        out,
        "BVH: built in {build_ms:.0} ms, {nodes} 4-wide nodes (binary depth {depth}), {bvh_mib:.1} MiB (nodes + triangles; \
         the CPU twin's decoded copy {twin_mib:.1} MiB, made in {twin_ms:.0} ms); CPU twin on {} threads",
        rayon::current_num_threads()
    )?;
    match &baseline {
        Some(b) => writeln!(out, "baseline: {}", b.describe())?,
        None => writeln!(
            out,
            "baseline: none in this build (cargo build --release --features embree; Debian: libembree-dev)"
        )?,
    }
    writeln!(out)?;
    let mut header =
        String::from("| rays | query | count | hit % | nodes / ray | triangles / ray | GPU Mrays/s | CPU Mrays/s | GPU ms | CPU ms |");
    let mut rule = String::from("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    if baseline.is_some() {
        header.push_str(" Embree Mrays/s | GPU / Embree | CPU / Embree | same hit as CPU % |");
        rule.push_str("---:|---:|---:|---:|");
    }
    writeln!(out, "{header}\n{rule}")?;
    for r in &rows {
        let rate = |ms: f64| r.count as f64 / (ms * 1e-3) / 1e6;
        let per_ray = |n: u64| n as f64 / r.count.max(1) as f64;
        write!(
            out,
            "| {} | {} | {} | {:.1} | {:.2} | {:.2} | {:.2} | {:.2} | {:.1} | {:.1} |",
            r.rays,
            r.query,
            r.count,
            100.0 * r.hit_fraction,
            per_ray(r.work.nodes),
            per_ray(r.work.triangles),
            rate(r.gpu_ms),
            rate(r.cpu_ms),
            r.gpu_ms,
            r.cpu_ms
        )?;
        if let Some(e) = &r.embree {
            write!(out, " {:.2} | {:.3} | {:.3} | {:.2} |", rate(e.ms), e.gpu_ratio, e.cpu_ratio, 100.0 * e.same)?;
        }
        writeln!(out)?;
    }
    writeln!(
        out,
        "\nGPU time from timestamp queries, CPU and Embree time wall clock, medians of {repeat} rounds (each \
         round times the three in turn); a ratio is rays/s over Embree's, the median of its rounds' ratios. \
         Nodes and triangles per ray: the boxes' and triangles' tests of the twin's walks, which the GPU's \
         visit node for node (untimed, so free of the machine's noise)."
    )?;
    tracer.check_validation()?;
    Ok(out)
}
