//! The CPU twin of glsl/bvh/traverse.glsl: the same wide tree (in the form `twin_layout` gives it:
//! boxes as float lanes, leaves as blocks of four triangles), the same sorting network and stack
//! discipline, so that hits agree with the GPU's triangle for triangle except at near-ties. A
//! child's entry distance is (corner − origin) / d here and q · (step / d) + (node origin −
//! origin) / d on the GPU: the same box, rounded differently, so an entry may differ in its last
//! bits (which only reorders children at equal distance).

use std::mem::MaybeUninit;

use glam::{Vec3, Vec4};
use rayon::prelude::*;

use super::intersect::safe_inverse;
use super::twin_layout::{DecodedNode, TriangleLanes, TwinTree, LANES};
use crate::layout::{GpuHit, GpuRay, MISS, WIDE_COUNT_BITS, WIDE_STACK_SIZE};
use crate::prefetch::prefetch;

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

/// What a ray brings to every box and triangle test: its origin, direction and inverse direction in
/// all four lanes, and for each axis which plane it meets first (by the sign of its direction, as
/// the GLSL's octant).
struct RayLanes {
    org: [Vec4; 3],
    dir: [Vec4; 3],
    inv: [Vec4; 3],
    near: [usize; 3],
}

impl RayLanes {
    fn new(org: Vec3, dir: Vec3, inv: Vec3) -> Self {
        // Spelled out: `[0, 1, 2].map(..)` stayed a call per ray (2.5% of a bench-trace run).
        let near = |axis: usize| 2 * axis + (inv[axis] < 0.0) as usize;
        Self {
            org: [Vec4::splat(org.x), Vec4::splat(org.y), Vec4::splat(org.z)],
            dir: [Vec4::splat(dir.x), Vec4::splat(dir.y), Vec4::splat(dir.z)],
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

    /// `hit_triangle` on the block's four lanes at once, operation for operation (so bit for bit),
    /// then the lane it would have kept testing them in order: the nearest hit closer than
    /// `hit.t`, the first lane among equals; with `any_hit` the first lane that hits. True when
    /// `hit` was replaced.
    fn hit_block(&self, block: &TriangleLanes, tmin: f32, hit: &mut GpuHit, any_hit: bool) -> bool {
        let p = cross(self.dir, block.e2);
        let det = dot(block.e1, p);
        let inv_det = Vec4::ONE / det;
        let s = [self.org[0] - block.v0[0], self.org[1] - block.v0[1], self.org[2] - block.v0[2]];
        let u = dot(s, p) * inv_det;
        let q = cross(s, block.e1);
        let v = dot(self.dir, q) * inv_det;
        let t = dot(block.e2, q) * inv_det;
        let inside = u.cmpge(Vec4::ZERO) & u.cmple(Vec4::ONE) & !(v.cmplt(Vec4::ZERO) | (u + v).cmpgt(Vec4::ONE));
        let ahead = t.cmpgt(Vec4::splat(tmin)) & t.cmplt(Vec4::splat(hit.t));
        let mut mask = (det.cmpne(Vec4::ZERO) & inside & ahead).bitmask();
        if mask == 0 {
            return false;
        }
        let (t, u, v) = (t.to_array(), u.to_array(), v.to_array());
        let mut best = mask.trailing_zeros() as usize;
        if !any_hit {
            while mask != 0 {
                let lane = mask.trailing_zeros() as usize;
                if t[lane] < t[best] {
                    best = lane;
                }
                mask &= mask - 1;
            }
        }
        *hit = GpuHit { t: t[best], tri: block.ids[best], u: u[best], v: v[best] };
        true
    }
}

/// `a × b` lane by lane, as glam's `Vec3::cross` computes it.
fn cross(a: [Vec4; 3], b: [Vec4; 3]) -> [Vec4; 3] {
    [a[1] * b[2] - b[1] * a[2], a[2] * b[0] - b[2] * a[0], a[0] * b[1] - b[0] * a[1]]
}

/// `a · b` lane by lane, as glam's `Vec3::dot` sums it.
fn dot(a: [Vec4; 3], b: [Vec4; 3]) -> Vec4 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Closest hit in (tmin, tmax), or the first hit found when `any_hit`. Children are visited
/// nearest first; pending ones behind the closest hit found since are dropped unvisited.
pub fn trace(tree: &TwinTree, ray: &GpuRay, any_hit: bool) -> GpuHit {
    if tree.prefetches() {
        walk::<true>(tree, ray, any_hit)
    } else {
        walk::<false>(tree, ray, any_hit)
    }
}

/// Asks for the cache lines of `child`'s node, or of its leaf's first block.
#[inline(always)]
fn prefetch_child(tree: &TwinTree, child: u32) {
    let (index, count) = ((child >> WIDE_COUNT_BITS) as usize, child & COUNT_MASK);
    if count > 0 {
        prefetch(&tree.leaves[index]);
    } else {
        prefetch(&tree.nodes[index]);
    }
}

/// `trace`; with `PREFETCH`, every child a node's test keeps is asked for as it is found (the
/// nearest before the others are pushed, the others before they wait on the stack), so that its
/// cache misses overlap the walk instead of stalling it when it is visited.
#[inline(always)]
fn walk<const PREFETCH: bool>(tree: &TwinTree, ray: &GpuRay, any_hit: bool) -> GpuHit {
    let mut hit = GpuHit { t: ray.tmax, tri: MISS, u: 0.0, v: 0.0 };
    let lanes = RayLanes::new(Vec3::from_array(ray.origin), Vec3::from_array(ray.dir), safe_inverse(ray.dir));
    // Left uninitialised: zeroing its 768 bytes cost every ray a memset (entries below `top` are
    // always written before they are read).
    let mut stack = [const { MaybeUninit::<(u32, f32)>::uninit() }; WIDE_STACK_SIZE as usize];
    let mut top = 0usize;
    let mut child = 0u32; // the root: inner node 0
    loop {
        let (index, count) = ((child >> WIDE_COUNT_BITS) as usize, child & COUNT_MASK);
        if count > 0 {
            for block in &tree.leaves[index..index + (count as usize).div_ceil(LANES)] {
                if lanes.hit_block(block, ray.tmin, &mut hit, any_hit) && any_hit {
                    return hit;
                }
            }
        } else {
            let node = &tree.nodes[index];
            let mut t = lanes.entries(node, ray.tmin, hit.t);
            let mut r = node.children;
            sort_nearest_first(&mut t, &mut r);
            if t[0] != f32::INFINITY {
                child = r[0];
                if PREFETCH {
                    prefetch_child(tree, child);
                }
                for k in (1..4).rev() {
                    if t[k] != f32::INFINITY {
                        if PREFETCH {
                            prefetch_child(tree, r[k]);
                        }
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
pub fn trace_batch(tree: &TwinTree, rays: &[GpuRay], any_hit: bool) -> Vec<GpuHit> {
    rays.par_iter().map(|r| trace(tree, r, any_hit)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::Bvh;
    use crate::rng::Rng;

    /// The prefetching walk is the plain one with hints: the same hit, bit for bit, for every ray
    /// and both queries, over a soup of 4,000 overlapping triangles.
    #[test]
    fn prefetching_walk_hits_what_the_plain_walk_hits() {
        let mut rng = Rng::seed(1, 2, 3);
        let mut unit = || rng.next_f32();
        let corners: Vec<[Vec3; 3]> = (0..4000)
            .map(|_| {
                let c = Vec3::new(unit(), unit(), unit()) * 10.0;
                let mut corner = || c + Vec3::new(unit(), unit(), unit()) - 0.5;
                [corner(), corner(), corner()]
            })
            .collect();
        let bvh = Bvh::build(&corners).unwrap();
        let tree = bvh.twin();
        let (mut hits, mut any) = (0, 0);
        for _ in 0..20_000 {
            let origin = Vec3::new(unit(), unit(), unit()) * 12.0 - 1.0;
            let dir = (Vec3::new(unit(), unit(), unit()) - 0.5).normalize();
            let ray = GpuRay { origin: origin.to_array(), tmin: 0.0, dir: dir.to_array(), tmax: f32::INFINITY };
            for any_hit in [false, true] {
                let (plain, hinted) = (walk::<false>(tree, &ray, any_hit), walk::<true>(tree, &ray, any_hit));
                assert_eq!(
                    (plain.tri, plain.t.to_bits(), plain.u.to_bits(), plain.v.to_bits()),
                    (hinted.tri, hinted.t.to_bits(), hinted.u.to_bits(), hinted.v.to_bits()),
                    "{ray:?} any_hit {any_hit}"
                );
                hits += (plain.tri != MISS && !any_hit) as u32;
                any += (plain.tri != MISS && any_hit) as u32;
            }
        }
        // About half the rays hit: the walks are compared on real hits, not only on misses.
        assert!(hits > 5_000 && any == hits, "{hits} closest hits, {any} any hits");
    }
}
