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
    let mut unused = WalkWork::default();
    if tree.prefetches() {
        walk::<true, false>(tree, ray, any_hit, &mut unused)
    } else {
        walk::<false, false>(tree, ray, any_hit, &mut unused)
    }
}

/// The work of walks: inner nodes whose four boxes were tested, and triangles tested (a leaf's
/// count, as the GPU tests them one by one). The GPU visits what the twin visits, so these say
/// what a change to the tree or the walk does to either, free of the machine's timing noise
/// (`bench-trace`'s per-ray columns).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WalkWork {
    pub nodes: u64,
    pub triangles: u64,
}

impl std::ops::Add for WalkWork {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self { nodes: self.nodes + o.nodes, triangles: self.triangles + o.triangles }
    }
}

/// `trace`, and the work it took.
pub fn trace_counted(tree: &TwinTree, ray: &GpuRay, any_hit: bool) -> (GpuHit, WalkWork) {
    let mut work = WalkWork::default();
    let hit = walk::<false, true>(tree, ray, any_hit, &mut work);
    (hit, work)
}

/// The work of tracing every ray, summed (on all cores).
pub fn work_batch(tree: &TwinTree, rays: &[GpuRay], any_hit: bool) -> WalkWork {
    rays.par_iter().map(|r| trace_counted(tree, r, any_hit).1).reduce(WalkWork::default, |a, b| a + b)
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
/// cache misses overlap the walk instead of stalling it when it is visited; with `COUNT`, the
/// walk's work added to `work`.
#[inline(always)]
fn walk<const PREFETCH: bool, const COUNT: bool>(
    tree: &TwinTree,
    ray: &GpuRay,
    any_hit: bool,
    work: &mut WalkWork,
) -> GpuHit {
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
            if COUNT {
                work.triangles += count as u64;
            }
            for block in &tree.leaves[index..index + (count as usize).div_ceil(LANES)] {
                if lanes.hit_block(block, ray.tmin, &mut hit, any_hit) && any_hit {
                    return hit;
                }
            }
        } else {
            let node = &tree.nodes[index];
            if COUNT {
                work.nodes += 1;
            }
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

    /// 4,000 overlapping triangles in a 10-unit box.
    fn soup(rng: &mut Rng) -> Bvh {
        let corners: Vec<[Vec3; 3]> = (0..4000)
            .map(|_| {
                let c = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 10.0;
                let mut corner = || c + Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5;
                [corner(), corner(), corner()]
            })
            .collect();
        Bvh::build(&corners).unwrap()
    }

    /// From around the soup in any direction: about half of them hit.
    fn random_ray(rng: &mut Rng) -> GpuRay {
        let origin = Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 12.0 - 1.0;
        let dir = (Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) - 0.5).normalize();
        GpuRay { origin: origin.to_array(), tmin: 0.0, dir: dir.to_array(), tmax: f32::INFINITY }
    }

    fn bits(h: &GpuHit) -> (u32, u32, u32, u32) {
        (h.tri, h.t.to_bits(), h.u.to_bits(), h.v.to_bits())
    }

    /// The prefetching walk is the plain one with hints: the same hit, bit for bit, for every ray
    /// and both queries, over a soup of 4,000 overlapping triangles.
    #[test]
    fn prefetching_walk_hits_what_the_plain_walk_hits() {
        let mut rng = Rng::seed(1, 2, 3);
        let bvh = soup(&mut rng);
        let tree = bvh.twin();
        let (mut hits, mut any) = (0, 0);
        for _ in 0..20_000 {
            let ray = random_ray(&mut rng);
            for any_hit in [false, true] {
                let mut work = WalkWork::default();
                let plain = walk::<false, false>(tree, &ray, any_hit, &mut work);
                let hinted = walk::<true, false>(tree, &ray, any_hit, &mut work);
                assert_eq!(bits(&plain), bits(&hinted), "{ray:?} any_hit {any_hit}");
                hits += (plain.tri != MISS && !any_hit) as u32;
                any += (plain.tri != MISS && any_hit) as u32;
            }
        }
        // About half the rays hit: the walks are compared on real hits, not only on misses.
        assert!(hits > 5_000 && any == hits, "{hits} closest hits, {any} any hits");
    }

    /// The counted walk is the walk (the same hit, bit for bit), it tests the root's boxes at least,
    /// and a shadow ray's walk, the closest hit's walk up to its first hit, never does more.
    #[test]
    fn counted_walks_hit_what_walks_hit_and_any_hit_does_no_more() {
        let mut rng = Rng::seed(4, 5, 6);
        let bvh = soup(&mut rng);
        let tree = bvh.twin();
        let (mut total, mut fewer) = (WalkWork::default(), 0);
        let rays: Vec<GpuRay> = (0..5000).map(|_| random_ray(&mut rng)).collect();
        for ray in &rays {
            let (closest, closest_work) = trace_counted(tree, ray, false);
            let (any, any_work) = trace_counted(tree, ray, true);
            assert_eq!(bits(&closest), bits(&trace(tree, ray, false)), "{ray:?}");
            assert_eq!(bits(&any), bits(&trace(tree, ray, true)), "{ray:?}");
            assert!(closest_work.nodes >= 1 && any_work.nodes >= 1, "{ray:?}");
            assert!(
                any_work.nodes <= closest_work.nodes && any_work.triangles <= closest_work.triangles,
                "{ray:?}: {any_work:?} for any hit, {closest_work:?} for the closest"
            );
            fewer += (any_work.nodes < closest_work.nodes) as u32;
            total = total + closest_work;
        }
        assert_eq!(work_batch(tree, &rays, false), total);
        // Shadow rays stop early often enough for the comparison to mean something.
        assert!(fewer > 500 && total.triangles > 0, "{fewer} shorter walks, {total:?}");
    }
}
