//! The BVH: built on the CPU with `obvhs` (PLOC + reinsertion + leaf collapse; ~0.5 s for 1M
//! triangles here, and its 32-byte `small_bvh2_node` is exactly our std430 node), flattened into
//! the arrays the GPU traverses, and traversed by a Rust twin over the very same arrays.

mod overlap;
mod traverse;

use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use glam::Vec3A;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::triangle::Triangle as ObvhsTriangle;
use obvhs::BvhBuildParams;

use crate::layout::{GpuBvhNode, GpuTriangle};

pub use traverse::{trace, trace_batch};

/// The GLSL traversal stack holds this many nodes (`BVH_STACK_SIZE` in glsl/bvh/traverse.glsl).
pub const STACK_SIZE: usize = 64;

/// A BVH in its GPU layout.
pub struct Bvh {
    pub nodes: Vec<GpuBvhNode>,
    /// Triangles in leaf order, each carrying its original id.
    pub triangles: Vec<GpuTriangle>,
    pub build_time: Duration,
    pub depth: usize,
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
        let bvh2 = build_bvh2_from_tris(&tris, BvhBuildParams::medium_build(), &mut core);
        let nodes: Vec<GpuBvhNode> = bvh2
            .nodes
            .iter()
            .map(|n| GpuBvhNode {
                min: n.min.to_array(),
                prim_count: n.prim_count,
                max: n.max.to_array(),
                first_index: n.first_index,
            })
            .collect();
        let triangles: Vec<GpuTriangle> = bvh2
            .primitive_indices
            .iter()
            .map(|&id| {
                let [a, b, c] = corners[id as usize];
                let (e1, e2) = (b - a, c - a);
                GpuTriangle {
                    v0: [a.x, a.y, a.z, f32::from_bits(id)],
                    e1: [e1.x, e1.y, e1.z, 0.0],
                    e2: [e2.x, e2.y, e2.z, 0.0],
                }
            })
            .collect();
        let depth = tree_depth(&nodes);
        if depth > STACK_SIZE {
            bail!("BVH depth {depth} exceeds the traversal stack ({STACK_SIZE})");
        }
        Ok(Self { nodes, triangles, build_time: start.elapsed(), depth })
    }

    pub fn node_bytes(&self) -> usize {
        std::mem::size_of_val(self.nodes.as_slice())
    }

    pub fn triangle_bytes(&self) -> usize {
        std::mem::size_of_val(self.triangles.as_slice())
    }
}

/// Longest root-to-leaf path in nodes (a lone root leaf has depth 1).
fn tree_depth(nodes: &[GpuBvhNode]) -> usize {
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
