//! The GPU traversal (trace.comp) against its CPU twin (src/bvh/traverse.rs) over the same arrays.

mod common;

use glam::Vec3;
use shadowguide::bvh::{self, Bvh};
use shadowguide::layout::{GpuHit, GpuRay, MISS};
use shadowguide::render::gpu_scene::triangle_corners;
use shadowguide::render::rays::random_rays;
use shadowguide::render::{GpuScene, GpuTracer};
use shadowguide::scene::Scene;
use shadowguide::vk::ShaderLibrary;

const RAYS: usize = 1 << 20;

/// Smallest barycentric margin of `ray` against triangle `tri`: near zero when it grazes an edge.
fn edge_margin(scene: &Scene, tri: u32, ray: &GpuRay) -> f32 {
    let [a, b, c] = scene.triangle_positions(tri as usize);
    let (e1, e2) = (b - a, c - a);
    let d = Vec3::from_array(ray.dir);
    let p = d.cross(e2);
    let det = e1.dot(p);
    let s = Vec3::from_array(ray.origin) - a;
    let u = s.dot(p) / det;
    let v = d.dot(s.cross(e1)) / det;
    u.min(v).min(1.0 - u - v).abs()
}

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() <= 1e-5 * a.abs().max(b.abs()).max(1e-3)
}

struct Agreement {
    exact: usize,
    near_ties: usize,
}

/// Every ray: same triangle and t within 1e-5, or a near-tie (equal t on another triangle, or an
/// edge graze where one side misses). Panics with the first real disagreement.
fn compare(scene: &Scene, rays: &[GpuRay], gpu: &[GpuHit], cpu: &[GpuHit], any_hit: bool) -> Agreement {
    let mut result = Agreement { exact: 0, near_ties: 0 };
    for (i, ((g, c), r)) in gpu.iter().zip(cpu).zip(rays).enumerate() {
        let same = if any_hit { (g.tri == MISS) == (c.tri == MISS) } else { g.tri == c.tri };
        if same && (g.tri == MISS || any_hit || close(g.t, c.t)) {
            result.exact += 1;
            continue;
        }
        let tie = match (g.tri, c.tri) {
            (MISS, t) | (t, MISS) => {
                edge_margin(scene, t, r) < 1e-4
                    || (r.tmax.is_finite() && close(if g.tri == MISS { c.t } else { g.t }, r.tmax))
            }
            // Two triangles: equal distances, or the nearer one only grazed at its edge.
            _ => {
                let nearer = if g.t < c.t { g.tri } else { c.tri };
                !any_hit && (close(g.t, c.t) || edge_margin(scene, nearer, r) < 1e-4)
            }
        };
        assert!(tie, "ray {i} {r:?}: GPU {g:?} vs CPU {c:?}");
        result.near_ties += 1;
    }
    result
}

fn check_scene(name: &str, scene: &Scene, rays: usize) {
    let ctx = common::gpu();
    let shaders = ShaderLibrary::embedded().unwrap();
    let gpu_scene = GpuScene::upload(&ctx, scene).unwrap();
    let tracer = GpuTracer::new(&ctx, &shaders).unwrap();
    let rays = random_rays(scene, rays, 11);
    for any_hit in [false, true] {
        let gpu = tracer.trace(&gpu_scene, &rays, any_hit).unwrap();
        let cpu = gpu_scene.bvh.trace_batch(&rays, any_hit);
        let hits = cpu.iter().filter(|h| h.tri != MISS).count();
        assert!(
            hits > rays.len() / 20 && hits < rays.len(),
            "{name}: {hits} of {} rays hit: not a useful test",
            rays.len()
        );
        let a = compare(scene, &rays, &gpu, &cpu, any_hit);
        eprintln!("{name} any_hit={any_hit}: {} exact, {} near-ties, {hits} hits", a.exact, a.near_ties);
        assert!(a.near_ties * 1000 < rays.len(), "{name}: too many near-ties ({})", a.near_ties);
    }
    common::assert_validation_clean(&ctx);
}

#[test]
fn gpu_matches_cpu_on_triangle_soup() {
    check_scene("soup", &common::triangle_soup(20_000, 1), RAYS);
}

#[test]
fn gpu_matches_cpu_on_terrain_over_100k_triangles() {
    let scene = common::terrain(240);
    assert!(scene.triangles.len() > 100_000);
    check_scene("terrain", &scene, RAYS);
}

#[test]
fn gpu_matches_cpu_on_axis_aligned_boxes() {
    check_scene("boxes", &common::box_city(40), RAYS);
}

/// A batch past the device's texel limit is traced through several views of the rays, each
/// writing its hits from its first ray on: here in views of 64 rays (the last one partial), the
/// hits are those of one view, bit for bit.
#[test]
fn rays_traced_through_several_views_hit_what_one_view_hits() {
    let ctx = common::gpu();
    let shaders = ShaderLibrary::embedded().unwrap();
    let scene = common::triangle_soup(20_000, 4);
    let gpu_scene = GpuScene::upload(&ctx, &scene).unwrap();
    let whole = GpuTracer::new(&ctx, &shaders).unwrap();
    let parts = GpuTracer::new(&ctx, &shaders).unwrap().in_views_of(64);
    let rays = random_rays(&scene, 64 * 7 + 13, 5);
    for any_hit in [false, true] {
        let one = whole.trace(&gpu_scene, &rays, any_hit).unwrap();
        let several = parts.trace(&gpu_scene, &rays, any_hit).unwrap();
        assert!(one.iter().filter(|h| h.tri != MISS).count() > rays.len() / 20, "too few hits to tell");
        assert_eq!(one, several, "any_hit={any_hit}");
    }
    common::assert_validation_clean(&ctx);
}

/// The CPU twin itself against brute force over all triangles: the BVH finds the true closest hit.
#[test]
fn cpu_twin_matches_brute_force() {
    let scene = common::triangle_soup(3_000, 2);
    let bvh = Bvh::build(&triangle_corners(&scene)).unwrap();
    let rays = random_rays(&scene, 20_000, 3);
    for r in &rays {
        let hit = bvh.trace(r, false);
        let mut best = GpuHit { t: r.tmax, tri: MISS, u: 0.0, v: 0.0 };
        for t in &bvh.triangles {
            bvh::hit_triangle(t, r, &mut best);
        }
        assert!(hit.tri == best.tri || close(hit.t, best.t), "{r:?}: bvh {hit:?} brute {best:?}");
    }
}
