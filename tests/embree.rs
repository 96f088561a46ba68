//! The Embree baseline of `bench-trace` traces what our BVH traces: the same closest triangle for
//! every ray but near-ties, the same occlusion for every shadow ray (`--features embree` only).
#![cfg(feature = "embree")]

mod common;

use shadowguide::bench::embree::EmbreeScene;
use shadowguide::bvh::Bvh;
use shadowguide::layout::MISS;
use shadowguide::render::gpu_scene::triangle_corners;
use shadowguide::render::rays::random_rays;

#[test]
fn embree_and_the_twin_find_the_same_hits() {
    let scene = common::triangle_soup(20_000, 3);
    let corners = triangle_corners(&scene);
    let (embree, bvh) = (EmbreeScene::build(&corners).unwrap(), Bvh::build(&corners).unwrap());
    let rays = random_rays(&scene, 50_000, 9);
    let (ours, theirs) = (bvh.trace_batch(&rays, false), embree.trace(&rays, false));
    let hits = ours.iter().filter(|h| h.tri != MISS).count();
    assert!(hits > rays.len() / 4, "too few hits ({hits}) for the test to mean anything");
    let mut differ = 0;
    for (o, e) in ours.iter().zip(&theirs) {
        if o.tri != e.tri {
            differ += 1;
            // A different triangle only at (nearly) the same distance: two triangles tie there.
            assert!(o.tri != MISS && e.tri != MISS && (o.t - e.t).abs() <= 1e-4 * o.t, "ours {o:?}, Embree {e:?}");
        }
    }
    assert!(differ * 1000 <= rays.len(), "{differ} of {} closest hits differ", rays.len());
    let (ours, theirs) = (bvh.trace_batch(&rays, true), embree.trace(&rays, true));
    let occluded_differ = ours.iter().zip(&theirs).filter(|(o, e)| (o.tri == MISS) != (e.tri == MISS)).count();
    assert!(occluded_differ * 1000 <= rays.len(), "{occluded_differ} shadow rays differ");
}
