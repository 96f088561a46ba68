//! The 4-wide BVH (src/bvh/wide.rs): every decoded child box contains the triangles below it, the
//! boxes stay tight, and its traversal finds what the binary reference walk finds.

mod common;

use glam::Vec3;
use shadowguide::bvh::{trace_binary, Bvh};
use shadowguide::layout::{GpuWideNode, MISS, WIDE_COUNT_BITS, WIDE_EMPTY, WIDE_STACK_SIZE};
use shadowguide::render::gpu_scene::triangle_corners;
use shadowguide::render::rays::random_rays;
use shadowguide::scene::Scene;

/// The exact box of the triangles under child reference `child`, from their original corners.
fn exact_box(bvh: &Bvh, corners: &[[Vec3; 3]], child: u32) -> (Vec3, Vec3) {
    let (index, count) = ((child >> WIDE_COUNT_BITS) as usize, child & ((1 << WIDE_COUNT_BITS) - 1));
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    if count > 0 {
        for t in &bvh.triangles[index..index + count as usize] {
            for c in corners[t.v0[3].to_bits() as usize] {
                (lo, hi) = (lo.min(c), hi.max(c));
            }
        }
    } else {
        for &c in bvh.wide[index].children.iter().filter(|&&c| c != WIDE_EMPTY) {
            let (a, b) = exact_box(bvh, corners, c);
            (lo, hi) = (lo.min(a), hi.max(b));
        }
    }
    (lo, hi)
}

fn area(lo: Vec3, hi: Vec3) -> f64 {
    let d = (hi - lo).max(Vec3::ZERO).as_dvec3();
    2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
}

/// Checks every child of every node; returns (sum of decoded areas, sum of exact areas).
fn check_boxes(name: &str, scene: &Scene) -> (f64, f64) {
    let corners = triangle_corners(scene);
    let bvh = Bvh::build(&corners).unwrap();
    assert!(bvh.stack_need <= WIDE_STACK_SIZE as usize);
    let (mut decoded_area, mut exact_area) = (0.0, 0.0);
    let mut triangles_seen = 0;
    for (n, node) in bvh.wide.iter().enumerate() {
        let node: &GpuWideNode = node;
        for (i, &child) in node.children.iter().enumerate().filter(|(_, &c)| c != WIDE_EMPTY) {
            let (lo, hi) = node.child_box(i);
            let (a, b) = exact_box(&bvh, &corners, child);
            assert!(
                lo.cmple(a).all() && hi.cmpge(b).all(),
                "{name}: node {n} child {i}: decoded {lo}..{hi} misses {a}..{b}"
            );
            decoded_area += area(lo, hi);
            exact_area += area(a, b);
            if child & ((1 << WIDE_COUNT_BITS) - 1) > 0 {
                triangles_seen += (child & ((1 << WIDE_COUNT_BITS) - 1)) as usize;
            }
        }
    }
    assert_eq!(triangles_seen, scene.triangles.len(), "{name}: every triangle in exactly one leaf");
    (decoded_area, exact_area)
}

#[test]
fn decoded_child_boxes_contain_their_triangles_and_stay_tight() {
    for (name, scene) in
        [("soup", common::triangle_soup(20_000, 4)), ("terrain", common::terrain(120)), ("boxes", common::box_city(20))]
    {
        let (decoded, exact) = check_boxes(name, &scene);
        let looser = decoded / exact;
        eprintln!("{name}: decoded boxes' area {looser:.3}× the exact boxes'");
        assert!(looser < 1.25, "{name}: quantised boxes {looser:.2}× the exact area: the quantisation is too coarse");
    }
}

#[test]
fn a_scene_of_one_triangle_is_a_root_with_one_leaf() {
    let scene = common::triangle_soup(1, 5);
    let bvh = Bvh::build(&triangle_corners(&scene)).unwrap();
    assert_eq!(bvh.wide.len(), 1);
    assert_eq!(bvh.wide[0].children.iter().filter(|&&c| c != WIDE_EMPTY).count(), 1);
    let rays = random_rays(&scene, 4000, 6);
    let hits = rays.iter().filter(|r| bvh.trace(r, false).tri != MISS).count();
    assert!(hits > 0, "no ray hits the lone triangle");
}

/// Same hit as the binary tree's reference walk, or a tie: equal distance on another triangle.
#[test]
fn wide_traversal_finds_what_the_binary_walk_finds() {
    for (name, scene) in [("soup", common::triangle_soup(20_000, 7)), ("terrain", common::terrain(120))] {
        let bvh = Bvh::build(&triangle_corners(&scene)).unwrap();
        let rays = random_rays(&scene, 200_000, 8);
        for any_hit in [false, true] {
            let (mut same, mut ties) = (0, 0);
            for r in &rays {
                let (w, b) = (bvh.trace(r, any_hit), trace_binary(&bvh.nodes, &bvh.triangles, r, any_hit));
                if any_hit {
                    assert_eq!(w.tri == MISS, b.tri == MISS, "{name}: {r:?}: wide {w:?} binary {b:?}");
                    same += 1;
                } else if w.tri == b.tri {
                    same += 1;
                } else {
                    assert!((w.t - b.t).abs() <= 1e-5 * w.t.abs().max(1e-3), "{name}: {r:?}: wide {w:?} binary {b:?}");
                    ties += 1;
                }
            }
            eprintln!("{name} any_hit={any_hit}: {same} same, {ties} ties");
            assert!(ties * 1000 < rays.len(), "{name}: {ties} ties");
        }
    }
}

/// The CPU twin's copy of the tree is made by whichever trace comes first: here every worker of an
/// 8-thread pool asks for it at once, from inside a parallel loop, and all of them trace what a
/// batch traced with the copy made beforehand finds.
#[test]
fn the_twins_tree_made_on_first_use_from_every_worker_at_once_traces_as_one_made_before() {
    use rayon::prelude::*;
    let scene = common::terrain(200);
    let rays = random_rays(&scene, 100_000, 9);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(8).build().unwrap();
    let first_use = Bvh::build(&triangle_corners(&scene)).unwrap();
    let concurrent: Vec<u32> =
        pool.install(|| rays.par_iter().with_max_len(64).map(|r| first_use.trace(r, false).tri).collect());
    let made_before = Bvh::build(&triangle_corners(&scene)).unwrap();
    made_before.twin();
    let batch: Vec<u32> = made_before.trace_batch(&rays, false).iter().map(|h| h.tri).collect();
    assert!(concurrent.iter().any(|&t| t != MISS));
    assert_eq!(concurrent, batch);
}
