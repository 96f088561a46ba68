//! The arrays the CPU twin walks: the GPU's wide tree, node for node and child for child, in the
//! form a CPU tests fastest. The GPU widens its byte-quantised boxes at every visit and reads each
//! triangle by itself, because its memory is what costs; on the CPU the widening and the per-node
//! scale were half the box test's instructions (`perf annotate`), and a leaf's triangles tested one
//! by one branch on every edge test. So each node's child boxes are decoded once to the float
//! corners `GpuWideNode::child_box` gives (exactly), one SIMD lane per child, and each leaf's
//! triangles sit in SIMD lanes, four to a block (Embree's Triangle4 layout).

use glam::{Vec3, Vec4};

use crate::layout::{GpuTriangle, GpuWideNode, WIDE_COUNT_BITS, WIDE_EMPTY};

const COUNT_MASK: u32 = (1 << WIDE_COUNT_BITS) - 1;

/// A wide node with its child boxes as float lanes. An empty child's box runs from +inf to −inf:
/// every ray misses it, so no lane checks its reference.
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug)]
pub struct DecodedNode {
    /// lo x, hi x, lo y, hi y, lo z, hi z: plane 2·axis + side, child i in lane i.
    pub(super) planes: [Vec4; 6],
    /// As the wide node's, but a leaf's reference indexes `TwinTree::leaves` (its first block):
    /// `block << WIDE_COUNT_BITS | triangle count`.
    pub(super) children: [u32; 4],
}

/// Up to four triangles of a leaf, one per lane, as `GpuTriangle` holds them (corner and two
/// edges). Lanes past the leaf's last triangle are all zero: a zero determinant misses.
#[repr(C, align(16))]
#[derive(Clone, Copy, Debug)]
pub struct TriangleLanes {
    pub(super) v0: [Vec4; 3],
    pub(super) e1: [Vec4; 3],
    pub(super) e2: [Vec4; 3],
    /// Each lane's triangle id in the scene (what a hit reports).
    pub(super) ids: [u32; 4],
}

/// The twin's tree.
pub struct TwinTree {
    pub(super) nodes: Vec<DecodedNode>,
    pub(super) leaves: Vec<TriangleLanes>,
}

/// Triangles per block.
pub(super) const LANES: usize = 4;

impl TwinTree {
    /// The twin's form of `wide` over `tris` (in leaf order). On one thread: as fast as on both
    /// here (70 ms for 1M triangles, mostly the new pages' faults), and a rayon worker that makes
    /// it on first use (`Bvh::twin`) could otherwise, waiting inside a parallel loop, steal a
    /// tracing job that waits on this very build.
    pub fn new(wide: &[GpuWideNode], tris: &[GpuTriangle]) -> Self {
        // Each leaf's first block, in node and child order: the order the blocks are made in.
        let mut first_block = Vec::with_capacity(wide.len());
        let mut blocks = 0u32;
        for node in wide {
            let mut firsts = [0u32; 4];
            for (slot, &child) in node.children.iter().enumerate() {
                if child != WIDE_EMPTY && child & COUNT_MASK > 0 {
                    firsts[slot] = blocks;
                    blocks += (child & COUNT_MASK).div_ceil(LANES as u32);
                }
            }
            first_block.push(firsts);
        }
        let nodes = wide.iter().zip(&first_block).map(|(n, firsts)| decoded_node(n, firsts)).collect();
        let leaves = wide
            .iter()
            .flat_map(|n| n.children)
            .filter(|&c| c != WIDE_EMPTY && c & COUNT_MASK > 0)
            .flat_map(|c| {
                let (first, count) = ((c >> WIDE_COUNT_BITS) as usize, (c & COUNT_MASK) as usize);
                tris[first..first + count].chunks(LANES).map(triangle_lanes)
            })
            .collect();
        Self { nodes, leaves }
    }

    /// Bytes of the twin's nodes and leaf blocks.
    pub fn bytes(&self) -> usize {
        std::mem::size_of_val(self.nodes.as_slice()) + std::mem::size_of_val(self.leaves.as_slice())
    }
}

fn decoded_node(node: &GpuWideNode, first_block: &[u32; 4]) -> DecodedNode {
    let mut planes = [Vec4::ZERO; 6];
    let mut children = node.children;
    for (i, &child) in node.children.iter().enumerate() {
        let (lo, hi) = if child == WIDE_EMPTY { (Vec3::INFINITY, Vec3::NEG_INFINITY) } else { node.child_box(i) };
        for axis in 0..3 {
            planes[2 * axis][i] = lo[axis];
            planes[2 * axis + 1][i] = hi[axis];
        }
        if child != WIDE_EMPTY && child & COUNT_MASK > 0 {
            children[i] = first_block[i] << WIDE_COUNT_BITS | child & COUNT_MASK;
        }
    }
    DecodedNode { planes, children }
}

fn triangle_lanes(tris: &[GpuTriangle]) -> TriangleLanes {
    let mut lanes = TriangleLanes { v0: [Vec4::ZERO; 3], e1: [Vec4::ZERO; 3], e2: [Vec4::ZERO; 3], ids: [0; 4] };
    for (i, t) in tris.iter().enumerate() {
        for axis in 0..3 {
            lanes.v0[axis][i] = t.v0[axis];
            lanes.e1[axis][i] = t.e1[axis];
            lanes.e2[axis][i] = t.e2[axis];
        }
        lanes.ids[i] = t.v0[3].to_bits();
    }
    lanes
}
