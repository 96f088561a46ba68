//! The 4-wide BVH the traversals walk: the binary tree collapsed (each node adopts its largest
//! inner grandchildren until it has four children), child boxes quantised to a byte per corner and
//! axis. A node is 64 bytes for four children where the binary tree spends 32 bytes per child, and a
//! ray pops a node about half as often (issue 12; `shadowguide bench-trace`).

use anyhow::{bail, Result};
use glam::Vec3;
use rayon::prelude::*;

use super::binary::BinaryNode;
use crate::layout::{GpuWideNode, WIDE_COUNT_BITS, WIDE_EMPTY, WIDE_STACK_SIZE, WIDE_WIDTH};

const WIDTH: usize = WIDE_WIDTH as usize;
/// Node and triangle indices share a child reference with the leaf's count.
const MAX_INDEX: u32 = u32::MAX >> WIDE_COUNT_BITS;
const MAX_LEAF: u32 = (1 << WIDE_COUNT_BITS) - 1;

/// The step 2^(e − 127) of biased exponent e (1 ≤ e ≤ 254: a normal float).
pub fn step(e: u32) -> f32 {
    f32::from_bits(e << 23)
}

/// Corner `q` steps from `origin`: q · step is exact (q < 256), so this rounds once, as the GLSL
/// (even fused into an fma) does.
fn corner(origin: f32, q: u32, e: u32) -> f32 {
    origin + q as f32 * step(e)
}

impl GpuWideNode {
    fn exponent(&self, axis: usize) -> u32 {
        (self.exponents >> (8 * axis)) & 255
    }

    /// Child `i`'s decoded (conservative) box.
    pub fn child_box(&self, i: usize) -> (Vec3, Vec3) {
        let byte = |word: usize| (self.quantized[word] >> (8 * i)) & 255;
        let axis = |k: usize, word: usize| corner(self.origin[k], byte(word), self.exponent(k));
        (Vec3::new(axis(0, 0), axis(1, 2), axis(2, 4)), Vec3::new(axis(0, 1), axis(1, 3), axis(2, 5)))
    }
}

/// The smallest biased exponent whose 255 steps from `lo` reach `hi`.
fn axis_exponent(lo: f32, hi: f32) -> u32 {
    let extent = hi - lo;
    let mut e = if extent > 0.0 { ((extent / 255.0).log2().ceil() as i32 + 127).clamp(1, 254) as u32 } else { 1 };
    while e < 254 && corner(lo, 255, e) < hi {
        e += 1;
    }
    e
}

/// Steps from `origin` to the largest grid corner at or below `v`, and to the smallest at or above.
fn quantize(origin: f32, e: u32, v_lo: f32, v_hi: f32) -> (u32, u32) {
    let s = step(e);
    let mut lo = (((v_lo - origin) / s).floor().max(0.0) as u32).min(255);
    while lo > 0 && corner(origin, lo, e) > v_lo {
        lo -= 1;
    }
    let mut hi = (((v_hi - origin) / s).ceil().max(0.0) as u32).min(255);
    while hi < 255 && corner(origin, hi, e) < v_hi {
        hi += 1;
    }
    (lo, hi)
}

/// The wide tree over `binary` (same triangle order), and the deepest stack its traversal needs.
pub fn collapse(binary: &[BinaryNode]) -> Result<(Vec<GpuWideNode>, usize)> {
    let mut topology = Vec::with_capacity(binary.len() / 2 + 1);
    let need = build(binary, 0, &mut topology)?;
    if need > WIDE_STACK_SIZE as usize {
        bail!("the BVH's traversal needs a stack of {need} nodes, more than the {WIDE_STACK_SIZE} it has");
    }
    // The boxes of each node depend on its own children only: quantised on all cores.
    let wide =
        topology.par_iter().map(|(kids, len, children)| quantized_node(binary, &kids[..*len], *children)).collect();
    Ok((wide, need))
}

/// A wide node before its boxes: which binary nodes are its children, how many, and their references.
type Topology = ([usize; WIDTH], usize, [u32; 4]);

/// The binary nodes that become one wide node's children: `root`'s two children, the inner child
/// of largest surface area replaced by its own two until there are four (a leaf root: itself).
fn adopted_children(binary: &[BinaryNode], root: usize) -> ([usize; WIDTH], usize) {
    let r = &binary[root];
    let mut kids = [root; WIDTH];
    if r.is_leaf() {
        return (kids, 1);
    }
    (kids[0], kids[1]) = (r.first_index as usize, r.first_index as usize + 1);
    let mut len = 2;
    while len < WIDTH {
        let inner = kids[..len]
            .iter()
            .enumerate()
            .filter(|(_, &k)| !binary[k].is_leaf())
            .max_by(|(_, &a), (_, &b)| binary[a].surface_area().total_cmp(&binary[b].surface_area()));
        let Some((slot, &k)) = inner else { break };
        // Its first child takes its slot, its second goes last: the order does not matter (the
        // traversal sorts children by distance).
        let first = binary[k].first_index as usize;
        (kids[slot], kids[len]) = (first, first + 1);
        len += 1;
    }
    (kids, len)
}

/// Appends the wide node for binary subtree `root` (its descendants after it); returns the stack
/// depth its traversal needs: every child but the nearest waits on the stack while that is walked.
fn build(binary: &[BinaryNode], root: usize, wide: &mut Vec<Topology>) -> Result<usize> {
    let (kids, len) = adopted_children(binary, root);
    let me = wide.len();
    if me as u32 > MAX_INDEX {
        bail!("{me} wide BVH nodes are more than a child reference can index");
    }
    wide.push((kids, len, [WIDE_EMPTY; 4]));
    let mut children = [WIDE_EMPTY; 4];
    let mut deepest = 0;
    for (slot, &k) in kids[..len].iter().enumerate() {
        let n = &binary[k];
        children[slot] = if n.is_leaf() {
            if n.prim_count > MAX_LEAF || n.first_index > MAX_INDEX {
                bail!("a BVH leaf of {} triangles from {} does not fit a child reference", n.prim_count, n.first_index);
            }
            n.first_index << WIDE_COUNT_BITS | n.prim_count
        } else {
            let index = wide.len() as u32;
            deepest = deepest.max(build(binary, k, wide)?);
            index << WIDE_COUNT_BITS
        };
    }
    wide[me].2 = children;
    Ok(len - 1 + deepest)
}

fn quantized_node(binary: &[BinaryNode], kids: &[usize], children: [u32; 4]) -> GpuWideNode {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for &k in kids {
        let (a, b) = binary[k].bounds();
        (lo, hi) = (lo.min(a), hi.max(b));
    }
    let e: [u32; 3] = std::array::from_fn(|axis| axis_exponent(lo[axis], hi[axis]));
    let mut quantized = [0u32; 6];
    for (slot, &k) in kids.iter().enumerate() {
        let (a, b) = binary[k].bounds();
        for axis in 0..3 {
            let (qlo, qhi) = quantize(lo[axis], e[axis], a[axis], b[axis]);
            quantized[2 * axis] |= qlo << (8 * slot);
            quantized[2 * axis + 1] |= qhi << (8 * slot);
        }
    }
    GpuWideNode { origin: lo.to_array(), exponents: e[0] | e[1] << 8 | e[2] << 16, quantized, children, pad: [0; 2] }
}
