//! The light hierarchy: a 4-wide BVH over emitters with spatial bounds, normal cones and power
//! (Conty & Kulla 2018; pbrt-v4's BVHLightSampler builds it binary), traversed stochastically in
//! proportion to the children's importance. The binary tree pbrt-v4 builds is collapsed two levels
//! into one (each node's children are its binary grandchildren, or a binary child that is a leaf):
//! a walk takes half the steps, and each step weighs up to four clusters in one SIMD evaluation
//! where the binary walk weighed two. `pmf` of any light follows its stored root-to-leaf trail.
//! Where none of the root's children has any importance (a root that is a leaf: where it has
//! none), no light can contribute: `sample` returns None, `pmf` zero.

use glam::Vec3;

use super::bounds::{importance4, Cluster, Cluster4, LightBounds, SpotRamp};
use super::sampler::{LightChoice, LightSampler, ShadingPoint, ONE_MINUS_EPSILON};
use crate::layout::{
    GpuLightNode, LIGHT_NODE_CHILDREN_SHIFT, LIGHT_NODE_LEAF, LIGHT_NODE_SPOT, LIGHT_NODE_TWO_SIDED,
    LIGHT_TREE_MAX_DEPTH, NO_TRAIL,
};
use crate::prefetch::prefetch;

const BUCKETS: usize = 12;
/// Trails are 64 bits, two per level: no leaf lies deeper than this.
const MAX_DEPTH: usize = LIGHT_TREE_MAX_DEPTH as usize;
/// The binary build's bound: every level of the 4-wide tree is at most two of it.
const MAX_BINARY_DEPTH: usize = 2 * MAX_DEPTH;
/// Children of an inner node at most.
const WIDTH: usize = 4;

/// Levels that halving splits need to turn `lights` lights into leaves: ⌈log2 lights⌉.
fn halving_levels(lights: usize) -> usize {
    lights.next_power_of_two().trailing_zeros() as usize
}

pub struct HierarchySampler {
    pub nodes: Vec<GpuLightNode>,
    /// Per light: bits 2i and 2i + 1 are the child taken at depth i; `NO_TRAIL` for lights that
    /// are not in the tree (no power).
    pub trails: Vec<[u32; 2]>,
    count: u32,
    /// What the twin's walk reads: one step per inner node, the root's first (see `WalkStep`).
    steps: Vec<WalkStep>,
    /// The root's cluster in every lane (None: no light has power), for a root that is a leaf:
    /// an inner root's importance is its first step's (`WalkStep::root`).
    root: Option<Cluster4>,
    /// The light of a root that is a leaf (a tree of one light: no steps).
    root_light: Option<u32>,
}

/// An inner node as the twin's walk reads it: its children's clusters as the SIMD lanes that
/// `importance4` computes in, and where each child leads, on four consecutive cache lines. A step
/// reads nothing else (gathering the children's fields from four nodes into lanes at every step
/// cost more than the arithmetic).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct WalkStep {
    /// Lanes past `count` repeat the last child (its probability is zeroed).
    children: Cluster4,
    /// Per child: its own step (inner) or its light (leaf).
    next: [u32; WIDTH],
    /// Bit j: child j is a leaf.
    leaves: u32,
    /// 2–4.
    count: u32,
    /// The root's step: where none of its children is important, no light can contribute.
    root: bool,
}

/// Where a step's child leads.
enum Child {
    Step(usize),
    Light(u32),
}

impl WalkStep {
    /// The steps of the tree `nodes`, one per inner node in node order (the root's first).
    fn all(nodes: &[GpuLightNode]) -> Vec<WalkStep> {
        let inner = |n: &GpuLightNode| children_of(n) > 0;
        let mut step_of = vec![u32::MAX; nodes.len()];
        for (step, (i, _)) in nodes.iter().enumerate().filter(|(_, n)| inner(n)).enumerate() {
            step_of[i] = step as u32;
        }
        let step = |(i, n): (usize, &GpuLightNode)| {
            let (first, count) = (n.child_or_light as usize, children_of(n) as usize);
            let child = |j: usize| first + j.min(count - 1);
            let clusters: [Cluster; WIDTH] = std::array::from_fn(|j| Cluster::from(&node_bounds(&nodes[child(j)])));
            let leaf = |j: usize| !inner(&nodes[child(j)]);
            WalkStep {
                children: Cluster4::new(clusters.each_ref()),
                next: std::array::from_fn(|j| if leaf(j) { nodes[child(j)].child_or_light } else { step_of[child(j)] }),
                leaves: (0..WIDTH).filter(|&j| leaf(j)).fold(0, |bits, j| bits | 1 << j),
                count: count as u32,
                root: i == 0,
            }
        };
        nodes.iter().enumerate().filter(|(_, n)| inner(n)).map(step).collect()
    }

    fn child(&self, j: usize) -> Child {
        if self.leaves >> j & 1 != 0 {
            Child::Light(self.next[j])
        } else {
            Child::Step(self.next[j] as usize)
        }
    }

    /// The probabilities of the children (0 past the count): each one's importance over their
    /// sum, all four in one SIMD evaluation (`split_probabilities`).
    #[inline(always)]
    fn probabilities(&self, ctx: &ShadingPoint) -> [f32; WIDTH] {
        let count = self.count as usize;
        let i = importance4(&self.children, ctx.p, ctx.n);
        let i = [i[0], i[1], if count > 2 { i[2] } else { 0.0 }, if count > 3 { i[3] } else { 0.0 }];
        split_probabilities(i, count, self.root)
    }
}

/// A node of the binary tree the build splits into, before it is collapsed.
struct BinaryNode {
    bounds: LightBounds,
    /// The light of a leaf, else None with the children in `children`.
    light: Option<u32>,
    children: [usize; 2],
}

fn node_bounds(n: &GpuLightNode) -> LightBounds {
    LightBounds {
        min: Vec3::from_array(n.min),
        max: Vec3::from_array(n.max),
        phi: n.phi,
        w: Vec3::from_array(n.w),
        cos_theta_o: n.cos_theta_o,
        cos_theta_e: n.cos_theta_e,
        two_sided: n.flags & LIGHT_NODE_TWO_SIDED != 0,
        spot: (n.flags & LIGHT_NODE_SPOT != 0)
            .then_some(SpotRamp { cos_outer: n.spot_cos_outer, inv_width: n.spot_inv_width }),
    }
}

/// The device node of bounds `b`: a leaf of light `child_or_light` (`children` 0), or an inner
/// node of `children` children from index `child_or_light`.
fn gpu_node(b: &LightBounds, child_or_light: u32, children: u32) -> GpuLightNode {
    let kind = if children == 0 { LIGHT_NODE_LEAF } else { children << LIGHT_NODE_CHILDREN_SHIFT };
    GpuLightNode {
        min: b.min.to_array(),
        phi: b.phi,
        max: b.max.to_array(),
        cos_theta_o: b.cos_theta_o,
        w: b.w.to_array(),
        cos_theta_e: b.cos_theta_e,
        child_or_light,
        flags: kind
            | if b.two_sided { LIGHT_NODE_TWO_SIDED } else { 0 }
            | if b.spot.is_some() { LIGHT_NODE_SPOT } else { 0 },
        spot_cos_outer: b.spot.map_or(0.0, |s| s.cos_outer),
        spot_inv_width: b.spot.map_or(0.0, |s| s.inv_width),
    }
}

/// The child count of a device node (0: a leaf).
fn children_of(n: &GpuLightNode) -> u32 {
    if n.flags & LIGHT_NODE_LEAF != 0 {
        0
    } else {
        n.flags >> LIGHT_NODE_CHILDREN_SHIFT & 7
    }
}

/// pbrt-v4's split cost: power × solid-angle measure of the cone × surface area, with a penalty for
/// thin boxes split across their short side.
fn split_cost(b: &LightBounds, extent: Vec3, dim: usize) -> f32 {
    use std::f32::consts::PI;
    let theta_o = b.cos_theta_o.clamp(-1.0, 1.0).acos();
    let theta_e = b.cos_theta_e.clamp(-1.0, 1.0).acos();
    let theta_w = (theta_o + theta_e).min(PI);
    let sin_theta_o = (1.0 - b.cos_theta_o * b.cos_theta_o).max(0.0).sqrt();
    let m_omega = 2.0 * PI * (1.0 - b.cos_theta_o)
        + PI / 2.0
            * (2.0 * theta_w * sin_theta_o - (theta_o - 2.0 * theta_w).cos() - 2.0 * theta_o * sin_theta_o
                + b.cos_theta_o);
    let kr = extent.max_element() / extent[dim].max(1e-30);
    let d = b.max - b.min;
    let area = 2.0 * (d.x * d.y + d.y * d.z + d.z * d.x);
    b.phi * m_omega * kr * area.max(1e-12)
}

/// Halves `lights` along the widest axis of their centroids.
fn median_split(lights: &mut [(u32, LightBounds)]) -> usize {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for (_, b) in lights.iter() {
        lo = lo.min(b.centroid());
        hi = hi.max(b.centroid());
    }
    let dim = (hi - lo).max_position();
    let mid = lights.len() / 2;
    lights.select_nth_unstable_by(mid, |a, b| a.1.centroid()[dim].total_cmp(&b.1.centroid()[dim]));
    mid
}

fn union_all<'a>(it: impl Iterator<Item = &'a (u32, LightBounds)>) -> Option<LightBounds> {
    it.map(|(_, b)| *b).reduce(|a, b| LightBounds::union(&a, &b))
}

/// Splits `lights` into a binary tree in `tree` (children before their parent), as pbrt-v4's
/// BVHLightSampler does; returns the root's index.
fn build_binary(tree: &mut Vec<BinaryNode>, lights: &mut [(u32, LightBounds)], depth: usize) -> usize {
    if lights.len() == 1 {
        let (light, bounds) = lights[0];
        tree.push(BinaryNode { bounds, light: Some(light), children: [0; 2] });
        return tree.len() - 1;
    }
    // The cost-driven split may peel off a single light; it is taken only while even that
    // leaves the bigger child room to finish by halving within MAX_BINARY_DEPTH (halving always
    // can: the root needs ⌈log2 n⌉ ≤ 32 levels).
    let split = if depth + 1 + halving_levels(lights.len() - 1) <= MAX_BINARY_DEPTH {
        choose_split(lights)
    } else {
        median_split(lights)
    };
    debug_assert!(depth + halving_levels(lights.len()) <= MAX_BINARY_DEPTH);
    let (left, right) = lights.split_at_mut(split);
    let c0 = build_binary(tree, left, depth + 1);
    let c1 = build_binary(tree, right, depth + 1);
    let bounds = LightBounds::union(&tree[c0].bounds, &tree[c1].bounds);
    tree.push(BinaryNode { bounds, light: None, children: [c0, c1] });
    tree.len() - 1
}

/// The children of inner binary node `b` in the 4-wide tree: each binary child's own two
/// children, or the child itself where it is a leaf. Returns them and their count (2–4).
fn wide_children(tree: &[BinaryNode], b: usize) -> ([usize; WIDTH], usize) {
    let (mut out, mut count) = ([0; WIDTH], 0);
    for c in tree[b].children {
        if tree[c].light.is_some() {
            out[count] = c;
            count += 1;
        } else {
            out[count..count + 2].copy_from_slice(&tree[c].children);
            count += 2;
        }
    }
    (out, count)
}

/// Partitions `lights` and returns the size of the first half (≥ 1, < len).
fn choose_split(lights: &mut [(u32, LightBounds)]) -> usize {
    let all = union_all(lights.iter()).unwrap();
    let (mut cmin, mut cmax) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for (_, b) in lights.iter() {
        cmin = cmin.min(b.centroid());
        cmax = cmax.max(b.centroid());
    }
    let extent = all.max - all.min;
    let mut best: Option<(f32, usize, usize)> = None; // cost, dim, bucket boundary
    for dim in 0..3 {
        if cmax[dim] == cmin[dim] {
            continue;
        }
        let bucket_of = |b: &LightBounds| {
            let t = (b.centroid()[dim] - cmin[dim]) / (cmax[dim] - cmin[dim]);
            ((t * BUCKETS as f32) as usize).min(BUCKETS - 1)
        };
        let mut buckets: [Option<LightBounds>; BUCKETS] = [None; BUCKETS];
        for (_, b) in lights.iter() {
            let k = bucket_of(b);
            buckets[k] = Some(buckets[k].map_or(*b, |x| LightBounds::union(&x, b)));
        }
        for boundary in 1..BUCKETS {
            let below = buckets[..boundary].iter().flatten().copied().reduce(|a, b| LightBounds::union(&a, &b));
            let above = buckets[boundary..].iter().flatten().copied().reduce(|a, b| LightBounds::union(&a, &b));
            let (Some(below), Some(above)) = (below, above) else {
                continue;
            };
            let cost = split_cost(&below, extent, dim) + split_cost(&above, extent, dim);
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, dim, boundary));
            }
        }
    }
    match best {
        Some((_, dim, boundary)) => {
            let t = |b: &LightBounds| {
                let t = (b.centroid()[dim] - cmin[dim]) / (cmax[dim] - cmin[dim]);
                ((t * BUCKETS as f32) as usize).min(BUCKETS - 1) < boundary
            };
            let mut i = 0;
            for j in 0..lights.len() {
                if t(&lights[j].1) {
                    lights.swap(i, j);
                    i += 1;
                }
            }
            i.clamp(1, lights.len() - 1)
        }
        // All centroids coincide: any split is as good.
        None => median_split(lights),
    }
}

impl HierarchySampler {
    /// Builds over `bounds[i]` of light i; lights without power are left out (pmf 0).
    pub fn new(bounds: &[LightBounds]) -> Self {
        let mut lights: Vec<(u32, LightBounds)> = bounds
            .iter()
            .enumerate()
            .filter(|(_, b)| b.phi > 0.0 && b.phi.is_finite())
            .map(|(i, b)| (i as u32, *b))
            .collect();
        let mut s = Self {
            nodes: Vec::new(),
            trails: vec![NO_TRAIL; bounds.len()],
            count: bounds.len() as u32,
            steps: Vec::new(),
            root: None,
            root_light: None,
        };
        if !lights.is_empty() {
            let mut tree = Vec::with_capacity(2 * lights.len());
            let root = build_binary(&mut tree, &mut lights, 0);
            s.nodes.push(GpuLightNode::default());
            s.collapse(&tree, root, 0, 0, 0);
        }
        s.steps = WalkStep::all(&s.nodes);
        if let Some(root) = s.nodes.first() {
            s.root = Some(Cluster4::new([&Cluster::from(&node_bounds(root)); 4]));
            s.root_light = (children_of(root) == 0).then_some(root.child_or_light);
        }
        s
    }

    /// Writes binary node `b` as the 4-wide node at `index` (already allotted), its children
    /// side by side after every node written so far, and their subtrees depth first.
    fn collapse(&mut self, tree: &[BinaryNode], b: usize, index: usize, trail: u64, depth: usize) {
        let bounds = &tree[b].bounds;
        if let Some(light) = tree[b].light {
            self.nodes[index] = gpu_node(bounds, light, 0);
            self.trails[light as usize] = [trail as u32, (trail >> 32) as u32];
            return;
        }
        let (children, count) = wide_children(tree, b);
        let first = self.nodes.len();
        self.nodes[index] = gpu_node(bounds, first as u32, count as u32);
        self.nodes.resize(first + count, GpuLightNode::default());
        for (j, &c) in children[..count].iter().enumerate() {
            self.collapse(tree, c, first + j, trail | (j as u64) << (2 * depth), depth + 1);
        }
    }

    /// The depth of `light`'s leaf (0: the root), None when it is not in the tree.
    pub fn depth_of(&self, light: u32) -> Option<usize> {
        let t = *self.trails.get(light as usize)?;
        if t == NO_TRAIL {
            return None;
        }
        if self.root_light.is_some() {
            return Some(0);
        }
        let trail = t[0] as u64 | (t[1] as u64) << 32;
        let mut step = 0usize;
        for depth in 0..MAX_DEPTH {
            match self.steps[step].child(child_on_trail(trail, depth)) {
                Child::Light(_) => return Some(depth + 1),
                Child::Step(next) => step = next,
            }
        }
        None
    }

    /// The depth of the deepest leaf.
    pub fn depth(&self) -> usize {
        (0..self.count).filter_map(|l| self.depth_of(l)).max().unwrap_or(0)
    }

    /// A tree of one light (a root that is a leaf, no steps): that light where it is important.
    fn root_light_at(&self, ctx: &ShadingPoint) -> Option<u32> {
        let important = |r: &Cluster4| importance4(r, ctx.p, ctx.n)[0] > 0.0;
        self.root_light.filter(|_| self.root.as_ref().is_some_and(important))
    }
}

/// The child at `depth` of a trail: two bits a level.
fn child_on_trail(trail: u64, depth: usize) -> usize {
    (trail >> (2 * depth) & 3) as usize
}

/// Children's shares of their parent from their importances `i` (0 past `count`). Where the
/// parent was important but none of its children is (the bounds of a parent are looser), all
/// are equally useless: splitting evenly keeps the pmf summing to one without favouring any.
/// At the root none important means that no light can contribute: all zero, so that the walk's
/// pmf is 0, which a sample reports as no light. (This is the test a walk starts with, for the
/// price of its first step: the root's own importance had cost one step more per walk.)
fn split_probabilities(i: [f32; WIDTH], count: usize, at_root: bool) -> [f32; WIDTH] {
    let sum = ((i[0] + i[1]) + i[2]) + i[3];
    if sum > 0.0 {
        i.map(|x| x / sum)
    } else if at_root {
        [0.0; WIDTH]
    } else {
        let even = 1.0 / count as f32;
        std::array::from_fn(|j| if j < count { even } else { 0.0 })
    }
}

/// The child `u` picks among `count` with probabilities `p` (each an interval of [0, 1) in child
/// order), and `u` rescaled to that interval. Rounding may leave u past the last interval: then
/// the last child with any probability, at the top of its interval.
fn pick_child(p: &[f32; WIDTH], count: usize, u: f32) -> (usize, f32) {
    let (mut below, mut last) = (0.0f32, 0usize);
    for (j, &pj) in p[..count].iter().enumerate() {
        if pj > 0.0 {
            if u < below + pj {
                return (j, ((u - below) / pj).min(ONE_MINUS_EPSILON));
            }
            last = j;
        }
        below += pj;
    }
    (last, ONE_MINUS_EPSILON)
}

/// `pick_child` without a branch on the numbers: the same child and rescaled number, bit for bit
/// (the intervals' ends are the same running sums). A walk alone is better off with the branches,
/// whose prediction starts the next step's loads early; walks in lockstep overlap instead, and a
/// misprediction would flush the work of the others in flight.
fn pick_child_branchless(p: &[f32; WIDTH], count: usize, u: f32) -> (usize, f32) {
    let mut ends = [0f32; WIDTH];
    let mut below = [0f32; WIDTH];
    let (mut taken, mut positive) = (0u32, 0u32);
    for j in 0..WIDTH {
        ends[j] = below[j] + p[j];
        if j + 1 < WIDTH {
            below[j + 1] = ends[j];
        }
        let counts = (j < count && p[j] > 0.0) as u32;
        positive |= counts << j;
        taken |= (counts & (u < ends[j]) as u32) << j;
    }
    if taken != 0 {
        let j = taken.trailing_zeros() as usize;
        (j, ((u - below[j]) / p[j]).min(ONE_MINUS_EPSILON))
    } else {
        // The last child with any probability (the first where none has any).
        ((u32::BITS - 1 - (positive | 1).leading_zeros()) as usize, ONE_MINUS_EPSILON)
    }
}

/// Walks in lockstep at most: as many as a group of the twin's paths.
const LOCKSTEP: usize = 16;

/// From this many lights a vertex's samples (`sample_many`) walk in lockstep, each its own walk,
/// instead of sharing the steps their walks have in common: 16 samples at a point, ns per sample
/// (an in-process harness over the lights sweep's point lights, paired steps), shared / lockstep
/// 100 lights 147 / 159, 200 176 / 174, 400 217 / 194, 1k 259 / 222, 10k 374 / 272, 100k 499 /
/// 357 — below the top levels, sixteen walks seldom share a step, and the queue's bookkeeping
/// costs more than it saves.
const LOCKSTEP_MANY_FROM_LIGHTS: u32 = 256;

impl HierarchySampler {
    /// `sample` at each shading point with its number (at most `LOCKSTEP`), the walks in lockstep:
    /// a step of every walk, its next step's memory asked for, before any walk's next. One walk
    /// alone waits at each step for its loads (a tree of 100k lights is 8 MB) and for the pick's
    /// branch, mispredicted about half the time; in lockstep the loads of the walks overlap, and
    /// the pick does not branch. Two walks' steps go side by side, so that their arithmetic
    /// chains interleave (an out-of-order core does not reach far enough ahead to find the next
    /// walk's on its own): 7–9% faster than one step at a time, at 100 to 100k lights.
    fn sample_each(&self, ctxs: &[ShadingPoint], us: &[f32], out: &mut [Option<(u32, f32)>]) {
        debug_assert!(ctxs.len() <= LOCKSTEP && us.len() == ctxs.len() && out.len() == ctxs.len());
        let (mut step, mut u, mut pmf) = ([0usize; LOCKSTEP], [0f32; LOCKSTEP], [1f32; LOCKSTEP]);
        let mut walking = 0u32;
        for (i, ((ctx, &ui), o)) in ctxs.iter().zip(us).zip(out.iter_mut()).enumerate() {
            if self.root.is_none() {
                *o = None;
            } else if self.root_light.is_some() {
                *o = self.root_light_at(ctx).map(|light| (light, 1.0));
            } else {
                (walking, u[i]) = (walking | 1 << i, ui);
            }
        }
        while walking != 0 {
            let mut turn = walking;
            while turn != 0 {
                let i = turn.trailing_zeros() as usize;
                turn &= turn - 1;
                // Two walks' steps side by side: their arithmetic chains interleave.
                let paired = turn != 0;
                let i2 = if paired { turn.trailing_zeros() as usize } else { i };
                turn &= turn.wrapping_sub(1);
                let (s, s2) = (&self.steps[step[i]], &self.steps[step[i2]]);
                let (p, p2) = (s.probabilities(&ctxs[i]), s2.probabilities(&ctxs[i2]));
                for (k, (i, s, p)) in [(i, s, p), (i2, s2, p2)].into_iter().enumerate() {
                    if k == 1 && !paired {
                        break;
                    }
                    let j;
                    (j, u[i]) = pick_child_branchless(&p, s.count as usize, u[i]);
                    pmf[i] *= p[j];
                    match s.child(j) {
                        Child::Light(light) => {
                            out[i] = (pmf[i] > 0.0).then_some((light, pmf[i]));
                            walking &= !(1 << i);
                        }
                        Child::Step(next) => {
                            prefetch(&self.steps[next]);
                            step[i] = next;
                        }
                    }
                }
            }
        }
    }
}

impl LightSampler for HierarchySampler {
    fn sample(&self, ctx: &ShadingPoint, mut u: f32) -> Option<(u32, f32)> {
        // No light with power: nothing to sample.
        self.root.as_ref()?;
        if self.root_light.is_some() {
            return self.root_light_at(ctx).map(|light| (light, 1.0));
        }
        let (mut step, mut pmf) = (0usize, 1.0f32);
        for _depth in 0..MAX_DEPTH {
            let s = &self.steps[step];
            let p = s.probabilities(ctx);
            let (j, rescaled) = pick_child(&p, s.count as usize, u);
            u = rescaled;
            pmf *= p[j];
            match s.child(j) {
                Child::Light(light) => return (pmf > 0.0).then_some((light, pmf)),
                Child::Step(next) => step = next,
            }
        }
        unreachable!("the builder keeps every leaf within MAX_DEPTH")
    }

    /// From `LOCKSTEP_MANY_FROM_LIGHTS` lights, each sample's own walk, in lockstep
    /// (`sample_each`). Below, the walks of all samples at once: a step's child probabilities are
    /// evaluated once for every sample that reaches it (the warm-up's 16 samples at a vertex share
    /// the top levels), each
    /// sample's number and pmf updated as its own walk would. Level by level (the steps waiting
    /// form a queue), each step's memory asked for when it is queued: a tree of 100k lights is
    /// megabytes, and one step after another, each waiting for its cache lines, was most of the
    /// warm-up's time there.
    fn sample_many(&self, ctx: &ShadingPoint, us: &[f32], out: &mut [Option<(u32, f32)>]) {
        const MOST: usize = 64;
        let n = us.len().min(out.len());
        if self.count >= LOCKSTEP_MANY_FROM_LIGHTS {
            let ctxs = [*ctx; LOCKSTEP];
            for (us, out) in us[..n].chunks(LOCKSTEP).zip(out[..n].chunks_mut(LOCKSTEP)) {
                self.sample_each(&ctxs[..us.len()], us, out);
            }
            return;
        }
        if n > MOST || self.root_light.is_some() || self.root.is_none() {
            for (o, &u) in out.iter_mut().zip(us) {
                *o = self.sample(ctx, u);
            }
            return;
        }
        let (mut u, mut pmf) = ([0f32; MOST], [1f32; MOST]);
        u[..n].copy_from_slice(&us[..n]);
        // Sample indices, grouped by the step they wait at (a queued step owns a range of them).
        let mut order: [u8; MOST] = std::array::from_fn(|i| i as u8);
        let mut picked = [0u8; MOST];
        // Queued (step, range of `order`): each holds at least one sample, so at most n wait.
        let mut queue = [(0usize, 0usize, 0usize); MOST];
        queue[0] = (0, 0, n);
        let (mut head, mut tail) = (0usize, 1usize);
        while head < tail {
            let (step, start, end) = queue[head % MOST];
            head += 1;
            let st = &self.steps[step];
            let count = st.count as usize;
            let p = st.probabilities(ctx);
            // Each sample's child, rescaled as `sample` does; then the range grouped by child.
            let mut per_child = [0usize; WIDTH];
            for &s in &order[start..end] {
                let s = s as usize;
                let (j, rescaled) = pick_child(&p, count, u[s]);
                (u[s], picked[s]) = (rescaled, j as u8);
                pmf[s] *= p[j];
                per_child[j] += 1;
            }
            let mut grouped = [0u8; MOST];
            let mut at = [0usize; WIDTH];
            for j in 1..count {
                at[j] = at[j - 1] + per_child[j - 1];
            }
            for &s in &order[start..end] {
                let j = picked[s as usize] as usize;
                grouped[at[j]] = s;
                at[j] += 1;
            }
            order[start..end].copy_from_slice(&grouped[..end - start]);
            let mut from = start;
            for (j, &taken) in per_child.iter().enumerate().take(count) {
                let to = from + taken;
                if taken > 0 {
                    match st.child(j) {
                        Child::Light(light) => {
                            for &s in &order[from..to] {
                                out[s as usize] = (pmf[s as usize] > 0.0).then_some((light, pmf[s as usize]));
                            }
                        }
                        Child::Step(next) => {
                            prefetch(&self.steps[next]);
                            queue[tail % MOST] = (next, from, to);
                            tail += 1;
                        }
                    }
                }
                from = to;
            }
        }
    }

    fn pmf(&self, ctx: &ShadingPoint, light: u32) -> f32 {
        let Some(&t) = self.trails.get(light as usize) else {
            return 0.0;
        };
        if t == NO_TRAIL || self.root.is_none() {
            return 0.0;
        }
        if self.root_light.is_some() {
            return if self.root_light_at(ctx).is_some() { 1.0 } else { 0.0 };
        }
        let trail = t[0] as u64 | (t[1] as u64) << 32;
        let (mut step, mut pmf) = (0usize, 1.0f32);
        for depth in 0..MAX_DEPTH {
            let s = &self.steps[step];
            let j = child_on_trail(trail, depth);
            pmf *= s.probabilities(ctx)[j];
            match s.child(j) {
                Child::Light(_) => return pmf,
                Child::Step(next) => step = next,
            }
        }
        unreachable!("the builder keeps every leaf within MAX_DEPTH")
    }

    fn light_count(&self) -> u32 {
        self.count
    }

    fn choose_each(&self, ctxs: &[ShadingPoint], us: &[f32], out: &mut [Option<LightChoice>]) {
        let mut picks = [None; LOCKSTEP];
        let chunks = ctxs.chunks(LOCKSTEP).zip(us.chunks(LOCKSTEP)).zip(out.chunks_mut(LOCKSTEP));
        for ((ctxs, us), out) in chunks {
            self.sample_each(ctxs, us, &mut picks[..ctxs.len()]);
            for (o, p) in out.iter_mut().zip(&picks) {
                *o = p.map(|(light, pmf)| LightChoice { light, pmf, parts: None });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// The branchless pick is the branching one, bit for bit: random probabilities with zeros
    /// among them, numbers at and past the intervals' ends, all four child counts.
    #[test]
    fn the_branchless_pick_is_the_branching_one() {
        let mut rng = Rng::seed(3, 1, 4);
        for round in 0..200_000 {
            let count = 2 + round % 3;
            let mut i: [f32; WIDTH] = std::array::from_fn(|j| {
                let x = rng.next_f32();
                if j >= count || x < 0.25 {
                    0.0
                } else {
                    x
                }
            });
            if round % 97 == 0 {
                i = [0.0; WIDTH];
            }
            let p = split_probabilities(i, count, false);
            let ends: Vec<f32> = p
                .iter()
                .scan(0.0f32, |below, &pj| {
                    *below += pj;
                    Some(*below)
                })
                .collect();
            let u = match round % 4 {
                0 => ends[round / 4 % count],
                1 => ONE_MINUS_EPSILON,
                _ => rng.next_f32(),
            };
            let (a, b) = (pick_child(&p, count, u), pick_child_branchless(&p, count, u));
            assert_eq!((a.0, a.1.to_bits()), (b.0, b.1.to_bits()), "p {p:?}, count {count}, u {u}");
        }
    }
}
