//! The BVH: built on the CPU with `obvhs` (PLOC + reinsertion + leaf collapse; ~0.8 s for 1M
//! triangles here), collapsed into the 4-wide quantised tree the GPU traverses (`wide`), and
//! traversed by a Rust twin over the same tree, node for node, decoded for a CPU (`twin_layout`).

mod binary;
mod intersect;
mod overlap;
mod traverse;
mod twin_layout;
mod wide;

use std::sync::OnceLock;
use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use glam::Vec3A;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::triangle::Triangle as ObvhsTriangle;
use obvhs::BvhBuildParams;
use rayon::prelude::*;

use crate::layout::{GpuHit, GpuRay, GpuTriangle, GpuWideNode};

pub use binary::{trace_binary, BinaryNode};
pub use intersect::{hit_box, hit_triangle, safe_inverse};
pub use traverse::{trace, trace_batch, trace_counted, WalkWork};
pub use twin_layout::TwinTree;
pub use wide::collapse;

/// The deepest binary tree accepted (its reference walk and the wide tree's stack bound follow).
pub const MAX_DEPTH: usize = 64;

/// Nodes that obvhs's reinsertion pass may move, summed over its batches: each costs 5–10 µs here,
/// so this bounds what reinsertion adds to a build at about a third of a second.
const REINSERTION_BUDGET: f64 = 40_000.0;

/// obvhs's medium PLOC build, with as much reinsertion as the budget affords: every node of a scene
/// up to 40k triangles (the maze's diffuse-bounce rays 1.5× faster on the CPU twin and 1.8× on
/// lavapipe than at medium's 5%, the street's 1.3× and 1.3×), falling to medium's 5% at 800k
/// triangles, so that a 1M-triangle build stays under a second. Pre-splitting (obvhs's slow
/// presets) did not pay here.
fn build_params(triangles: usize) -> BvhBuildParams {
    let medium = BvhBuildParams::medium_build();
    let ratio = (REINSERTION_BUDGET / triangles as f64).clamp(medium.reinsertion_batch_ratio as f64, 1.0);
    // Leaves of at most 3 triangles: lanes that share a SIMD register wait for the longest leaf
    // among them (measured: 8 → 3 is 1.1–1.3× the rays/s on lavapipe and on the CPU twin; 2 and 4
    // did not beat 3 with full reinsertion).
    BvhBuildParams { max_prims_per_leaf: 3, reinsertion_batch_ratio: ratio as f32, ..medium }
}

/// A BVH: the binary tree, and the wide tree the GPU and the CPU twin trace.
pub struct Bvh {
    /// The binary tree (CPU only: geometric queries, the reference traversal, the collapse).
    pub nodes: Vec<BinaryNode>,
    /// The 4-wide tree, root first: what the GPU walks.
    pub wide: Vec<GpuWideNode>,
    /// The same tree as the CPU twin walks it: made on first use (`twin`).
    twin: OnceLock<TwinTree>,
    /// Triangles in leaf order, each carrying its original id.
    pub triangles: Vec<GpuTriangle>,
    pub build_time: Duration,
    /// Of the binary tree.
    pub depth: usize,
    /// Pending children the wide traversal may hold at once.
    pub stack_need: usize,
}

impl Bvh {
    /// Builds over triangles given as corner positions, in their original order.
    pub fn build(corners: &[[glam::Vec3; 3]]) -> Result<Self> {
        if corners.is_empty() {
            bail!("cannot build a BVH over zero triangles");
        }
        if corners.len() >= (1 << 31) {
            bail!("{} triangles is more than a BVH here can index", corners.len());
        }
        let start = Instant::now();
        let tris: Vec<ObvhsTriangle> = corners
            .iter()
            .map(|c| ObvhsTriangle { v0: Vec3A::from(c[0]), v1: Vec3A::from(c[1]), v2: Vec3A::from(c[2]) })
            .collect();
        let mut core = Duration::ZERO;
        let bvh2 = build_bvh2_from_tris(&tris, build_params(tris.len()), &mut core);
        let nodes: Vec<BinaryNode> = bvh2
            .nodes
            .iter()
            .map(|n| BinaryNode {
                min: n.min.to_array(),
                prim_count: n.prim_count,
                max: n.max.to_array(),
                first_index: n.first_index,
            })
            .collect();
        let triangles: Vec<GpuTriangle> =
            bvh2.primitive_indices.par_iter().map(|&id| leaf_triangle(id, corners[id as usize])).collect();
        let depth = tree_depth(&nodes);
        if depth > MAX_DEPTH {
            bail!("BVH depth {depth} exceeds the deepest the traversal takes ({MAX_DEPTH})");
        }
        let (wide, stack_need) = collapse(&nodes)?;
        Ok(Self { nodes, wide, twin: OnceLock::new(), triangles, build_time: start.elapsed(), depth, stack_need })
    }

    /// The tree as the CPU twin walks it (boxes decoded, leaves in SIMD lanes), made on the first
    /// call: a render on the GPU never needs it, and for 1M triangles it is 0.1 s and 100 MiB.
    pub fn twin(&self) -> &TwinTree {
        self.twin.get_or_init(|| TwinTree::new(&self.wide, &self.triangles))
    }

    /// Closest hit of `ray` in (tmin, tmax), or the first hit found when `any_hit`.
    pub fn trace(&self, ray: &GpuRay, any_hit: bool) -> GpuHit {
        trace(self.twin(), ray, any_hit)
    }

    /// Traces every ray on all cores.
    pub fn trace_batch(&self, rays: &[GpuRay], any_hit: bool) -> Vec<GpuHit> {
        trace_batch(self.twin(), rays, any_hit)
    }

    /// The work of tracing every ray (the twin's walk, which the GPU's visits node for node).
    pub fn work_batch(&self, rays: &[GpuRay], any_hit: bool) -> WalkWork {
        traverse::work_batch(self.twin(), rays, any_hit)
    }

    /// Bytes of the wide nodes (what the GPU reads).
    pub fn node_bytes(&self) -> usize {
        std::mem::size_of_val(self.wide.as_slice())
    }

    pub fn triangle_bytes(&self) -> usize {
        std::mem::size_of_val(self.triangles.as_slice())
    }
}

/// Triangle `id` as the traversals read it: a corner and the two edges from it.
fn leaf_triangle(id: u32, [a, b, c]: [glam::Vec3; 3]) -> GpuTriangle {
    let (e1, e2) = (b - a, c - a);
    GpuTriangle { v0: [a.x, a.y, a.z, f32::from_bits(id)], e1: [e1.x, e1.y, e1.z, 0.0], e2: [e2.x, e2.y, e2.z, 0.0] }
}

/// Longest root-to-leaf path in nodes (a lone root leaf has depth 1).
fn tree_depth(nodes: &[BinaryNode]) -> usize {
    let mut deepest = 0;
    let mut stack = vec![(0usize, 1usize)];
    while let Some((i, d)) = stack.pop() {
        deepest = deepest.max(d);
        let n = &nodes[i];
        if n.prim_count == 0 {
            stack.push((n.first_index as usize, d + 1));
            stack.push((n.first_index as usize + 1, d + 1));
        }
    }
    deepest
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::MISS;
    use crate::rng::pcg_hash;
    use glam::Vec3;

    #[test]
    fn reinsertion_covers_small_scenes_and_stays_within_budget_on_large_ones() {
        let medium = BvhBuildParams::medium_build().reinsertion_batch_ratio;
        assert_eq!(build_params(6_000).reinsertion_batch_ratio, 1.0);
        assert_eq!(build_params(3_000_000).reinsertion_batch_ratio, medium);
        let mid = build_params(200_000).reinsertion_batch_ratio;
        assert!((mid * 200_000.0 - REINSERTION_BUDGET as f32).abs() < 1.0, "{mid}");
    }

    /// Our builder makes leaves of at most 3 triangles; the twin's leaf blocks hold 4 and a leaf may
    /// span several. Leaves of 1, 4, 5 and 9 triangles (one block, one full, two, three) hit what
    /// `hit_triangle` finds over the same triangles in order, bit for bit.
    #[test]
    fn leaf_blocks_of_every_fill_hit_as_the_scalar_test() {
        let mut n = 0u32;
        let mut unit = || {
            n += 1;
            pcg_hash(n) as f32 / u32::MAX as f32
        };
        let mut point = || Vec3::new(unit(), unit(), unit());
        let sizes = [1u32, 4, 5, 9];
        let triangles: Vec<GpuTriangle> =
            (0..sizes.iter().sum::<u32>()).map(|id| leaf_triangle(id, [point(), point(), point()])).collect();
        let corners = |t: &GpuTriangle| {
            let a = Vec3::new(t.v0[0], t.v0[1], t.v0[2]);
            [a, a + Vec3::new(t.e1[0], t.e1[1], t.e1[2]), a + Vec3::new(t.e2[0], t.e2[1], t.e2[2])]
        };
        let node = |first: u32, count: u32, children: u32| {
            let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
            for t in &triangles[first as usize..(first + count) as usize] {
                for c in corners(t) {
                    (lo, hi) = (lo.min(c), hi.max(c));
                }
            }
            let (prim_count, first_index) = if children > 0 { (0, children) } else { (count, first) };
            BinaryNode { min: lo.to_array(), prim_count, max: hi.to_array(), first_index }
        };
        // root → (inner → leaves 1, 4), (inner → leaves 5, 9)
        let all = triangles.len() as u32;
        let nodes = vec![
            node(0, all, 1),
            node(0, 5, 3),
            node(5, 14, 5),
            node(0, 1, 0),
            node(1, 4, 0),
            node(5, 5, 0),
            node(10, 9, 0),
        ];
        let (wide, _) = collapse(&nodes).unwrap();
        let twin = TwinTree::new(&wide, &triangles);
        assert_eq!(twin.leaves.len(), 1 + 1 + 2 + 3);
        let mut hits = 0;
        for _ in 0..4000 {
            let origin = point() * 3.0 - Vec3::ONE;
            let dir = (point() - origin).normalize();
            let ray = GpuRay { origin: origin.to_array(), tmin: 0.0, dir: dir.to_array(), tmax: f32::INFINITY };
            let mut scalar = GpuHit { t: ray.tmax, tri: MISS, u: 0.0, v: 0.0 };
            for t in &triangles {
                hit_triangle(t, &ray, &mut scalar);
            }
            let closest = trace(&twin, &ray, false);
            let bits = |h: &GpuHit| (h.tri, h.t.to_bits(), h.u.to_bits(), h.v.to_bits());
            assert_eq!(bits(&closest), bits(&scalar), "{ray:?}");
            assert_eq!(trace(&twin, &ray, true).tri == MISS, scalar.tri == MISS, "{ray:?}");
            hits += (scalar.tri != MISS) as usize;
        }
        assert!(hits > 1000, "only {hits} of the rays hit");
    }
}
