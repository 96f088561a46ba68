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
    /// Whether the walk asks for children's cache lines ahead (`traverse::walk`).
    prefetches: bool,
}

/// From this size on a tree is walked with prefetches. Measured in one process over the same
/// rays (medians of nine rounds each, December 24): the 1M-triangle terrain's 104 MiB gained 5–10%
/// on every kind of ray; the street's 2.1 MiB lost 3–5%, the maze's 0.6 MiB and the Cornell box's,
/// which sit in the caches, 2–10% (the prefetches' own instructions). Between those sizes nothing was
/// measured: the bound is a guess at where a tree stops fitting a last-level cache.
const PREFETCH_FROM_BYTES: usize = 16 << 20;

/// Triangles per block.
pub(super) const LANES: usize = 4;

impl TwinTree {
    /// The twin's form of `wide` over `tris` (in leaf order). On one thread: as fast as on both
    /// here (70 ms for 1M triangles, mostly the new pages' faults), and a rayon worker that makes
    /// it on first use (`Bvh::twin`) could otherwise, waiting inside a parallel loop, steal a
    /// tracing job that waits on this very build.
    pub fn new(wide: &[GpuWideNode], tris: &[GpuTriangle]) -> Self {
        let mut leaves = Vec::new();
        let nodes = wide.iter().map(|node| decoded_node(node, tris, &mut leaves)).collect();
        let mut tree = Self { nodes, leaves, prefetches: false };
        tree.prefetches = tree.bytes() >= PREFETCH_FROM_BYTES;
        tree
    }

    /// Whether the walk asks for cache lines ahead: only past the caches, where it pays.
    pub(super) fn prefetches(&self) -> bool {
        self.prefetches
    }

    /// Bytes of the twin's nodes and leaf blocks.
    pub fn bytes(&self) -> usize {
        std::mem::size_of_val(self.nodes.as_slice()) + std::mem::size_of_val(self.leaves.as_slice())
    }
}

/// The decoded `node`; its leaves' triangles appended to `leaves` as blocks, which its references
/// then index.
fn decoded_node(node: &GpuWideNode, tris: &[GpuTriangle], leaves: &mut Vec<TriangleLanes>) -> DecodedNode {
    let mut planes = [Vec4::ZERO; 6];
    let mut children = node.children;
    for (i, &child) in node.children.iter().enumerate() {
        let (lo, hi) = if child == WIDE_EMPTY { (Vec3::INFINITY, Vec3::NEG_INFINITY) } else { node.child_box(i) };
        for axis in 0..3 {
            planes[2 * axis][i] = lo[axis];
            planes[2 * axis + 1][i] = hi[axis];
        }
        let count = child & COUNT_MASK;
        if child != WIDE_EMPTY && count > 0 {
            // Block indices fit a reference: there are no more blocks than triangles.
            children[i] = (leaves.len() as u32) << WIDE_COUNT_BITS | count;
            let first = (child >> WIDE_COUNT_BITS) as usize;
            leaves.extend(tris[first..first + count as usize].chunks(LANES).map(triangle_lanes));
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
