//! The CPU twin of glsl/bvh/traverse.glsl: the same wide tree (its boxes decoded once to floats),
//! the same sorting network and stack discipline, so that hits agree with the GPU's triangle for
//! triangle except at near-ties. A child's entry distance is (corner − origin) / d here and
//! q · (step / d) + (node origin − origin) / d on the GPU: the same box, rounded differently, so an
//! entry may differ in its last bits (which only reorders children at equal distance).

use std::mem::MaybeUninit;

use glam::{Vec3, Vec4};
use rayon::prelude::*;

use super::intersect::{hit_triangle, safe_inverse};
use crate::layout::{GpuHit, GpuRay, GpuTriangle, GpuWideNode, MISS, WIDE_COUNT_BITS, WIDE_EMPTY, WIDE_STACK_SIZE};

const COUNT_MASK: u32 = (1 << WIDE_COUNT_BITS) - 1;

/// Sorts the four (entry distance, child) pairs nearest first: the GLSL's network, swap for swap.
fn sort_nearest_first(t: &mut [f32; 4], r: &mut [u32; 4]) {
    for (a, b) in [(0, 1), (2, 3), (0, 2), (1, 3), (1, 2)] {
        if t[b] < t[a] {
            t.swap(a, b);
            r.swap(a, b);
        }
    }
}

/// The twin's copy of a wide node: the same tree and child order, each child box decoded once to
/// the float corners `GpuWideNode::child_box` gives (exactly), one SIMD lane per child. The GPU
/// widens the bytes at every visit, where its memory is what costs; on the CPU the widening and the
/// per-node scale were half the box test's instructions (`perf annotate`), while 128 bytes a node
/// stay in cache for any scene of ours. An empty child's box runs from +inf to −inf: every ray
/// misses it, so no lane checks its reference.
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug)]
pub struct DecodedNode {
    /// lo x, hi x, lo y, hi y, lo z, hi z: plane 2·axis + side, child i in lane i.
    planes: [Vec4; 6],
    children: [u32; 4],
}

impl DecodedNode {
    fn new(node: &GpuWideNode) -> Self {
        let mut planes = [Vec4::ZERO; 6];
        for (i, &child) in node.children.iter().enumerate() {
            let (lo, hi) = if child == WIDE_EMPTY { (Vec3::INFINITY, Vec3::NEG_INFINITY) } else { node.child_box(i) };
            for axis in 0..3 {
                planes[2 * axis][i] = lo[axis];
                planes[2 * axis + 1][i] = hi[axis];
            }
        }
        Self { planes, children: node.children }
    }
}

/// The twin's nodes of `wide`, index for index.
pub fn decode(wide: &[GpuWideNode]) -> Vec<DecodedNode> {
    wide.par_iter().map(DecodedNode::new).collect()
}

/// What a ray brings to every box test: its origin and inverse direction in all four lanes, and for
/// each axis which plane it meets first (by the sign of its direction, as the GLSL's octant).
struct RayLanes {
    org: [Vec4; 3],
    inv: [Vec4; 3],
    near: [usize; 3],
}

impl RayLanes {
    fn new(org: Vec3, inv: Vec3) -> Self {
        // Spelled out: `[0, 1, 2].map(..)` stayed a call per ray (2.5% of a bench-trace run).
        let near = |axis: usize| 2 * axis + (inv[axis] < 0.0) as usize;
        Self {
            org: [Vec4::splat(org.x), Vec4::splat(org.y), Vec4::splat(org.z)],
            inv: [Vec4::splat(inv.x), Vec4::splat(inv.y), Vec4::splat(inv.z)],
            near: [near(0), near(1), near(2)],
        }
    }

    /// Entry distances of the node's four children at once (+inf: missed or empty).
    fn entries(&self, node: &DecodedNode, tmin: f32, tmax: f32) -> [f32; 4] {
        let t = |plane: usize, axis: usize| (node.planes[plane] - self.org[axis]) * self.inv[axis];
        let (nx, ny, nz) = (t(self.near[0], 0), t(self.near[1], 1), t(self.near[2], 2));
        let (fx, fy, fz) = (t(self.near[0] ^ 1, 0), t(self.near[1] ^ 1, 1), t(self.near[2] ^ 1, 2));
        let tnear = nx.max(ny).max(nz.max(Vec4::splat(tmin)));
        let tfar = fx.min(fy).min(fz.min(Vec4::splat(tmax)));
        Vec4::select(tnear.cmple(tfar), tnear, Vec4::INFINITY).to_array()
    }
}

/// Closest hit in (tmin, tmax), or the first hit found when `any_hit`. Children are visited
/// nearest first; pending ones behind the closest hit found since are dropped unvisited.
pub fn trace(nodes: &[DecodedNode], tris: &[GpuTriangle], ray: &GpuRay, any_hit: bool) -> GpuHit {
    let mut hit = GpuHit { t: ray.tmax, tri: MISS, u: 0.0, v: 0.0 };
    let lanes = RayLanes::new(Vec3::from_array(ray.origin), safe_inverse(ray.dir));
    // Left uninitialised: zeroing its 768 bytes cost every ray a memset (entries below `top` are
    // always written before they are read).
    let mut stack = [const { MaybeUninit::<(u32, f32)>::uninit() }; WIDE_STACK_SIZE as usize];
    let mut top = 0usize;
    let mut child = 0u32; // the root: inner node 0
    loop {
        let (index, count) = ((child >> WIDE_COUNT_BITS) as usize, child & COUNT_MASK);
        if count > 0 {
            for tri in &tris[index..index + count as usize] {
                if hit_triangle(tri, ray, &mut hit) && any_hit {
                    return hit;
                }
            }
        } else {
            let node = &nodes[index];
            let mut t = lanes.entries(node, ray.tmin, hit.t);
            let mut r = node.children;
            sort_nearest_first(&mut t, &mut r);
            if t[0] != f32::INFINITY {
                child = r[0];
                for k in (1..4).rev() {
                    if t[k] != f32::INFINITY {
                        stack[top] = MaybeUninit::new((r[k], t[k]));
                        top += 1;
                    }
                }
                continue;
            }
        }
        // SAFETY: every entry below `top` was written by the push above.
        let pending = |i: usize| unsafe { stack[i].assume_init() };
        while top > 0 && pending(top - 1).1 >= hit.t {
            top -= 1;
        }
        if top == 0 {
            break;
        }
        top -= 1;
        child = pending(top).0;
    }
    hit
}

/// Traces every ray on all cores.
pub fn trace_batch(nodes: &[DecodedNode], tris: &[GpuTriangle], rays: &[GpuRay], any_hit: bool) -> Vec<GpuHit> {
    rays.par_iter().map(|r| trace(nodes, tris, r, any_hit)).collect()
}
