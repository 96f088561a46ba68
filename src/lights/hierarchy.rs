//! The light hierarchy: a BVH over emitters with spatial bounds, normal cones and power
//! (Conty & Kulla 2018; pbrt-v4's BVHLightSampler), traversed stochastically in proportion to the
//! children's importance. `pmf` of any light follows its stored root-to-leaf trail. Where the
//! root has no importance at all, no light can contribute: `sample` returns None, `pmf` zero.

use glam::Vec3;

use super::bounds::{importance4, Cluster, LightBounds};
use super::sampler::{LightSampler, ShadingPoint, ONE_MINUS_EPSILON};
use crate::layout::{GpuLightNode, LIGHT_NODE_LEAF, LIGHT_NODE_TWO_SIDED, LIGHT_TREE_MAX_DEPTH, NO_TRAIL};

const BUCKETS: usize = 12;
/// Trails are 64 bits, one per level: no leaf lies deeper than this.
const MAX_DEPTH: usize = LIGHT_TREE_MAX_DEPTH as usize;

/// Levels that halving splits need to turn `lights` lights into leaves: ⌈log2 lights⌉.
fn halving_levels(lights: usize) -> usize {
    lights.next_power_of_two().trailing_zeros() as usize
}

pub struct HierarchySampler {
    pub nodes: Vec<GpuLightNode>,
    /// Per light: bit i is the branch taken at depth i (0: first child); `NO_TRAIL` for lights
    /// that are not in the tree (no power).
    pub trails: Vec<[u32; 2]>,
    count: u32,
    /// Per node, what the twin's walk reads of it (see `WalkNode`).
    walk: Vec<WalkNode>,
}

/// A node as the twin's walk reads it: what its importance derives from its bounds alone, and
/// where it leads. One cache line each: a step weighs both children, and the child it takes
/// then tells the next step where to go without another line (the GPU layout's node, read
/// apart from the bounds, was a third miss per level with many lights).
#[derive(Clone, Copy, Debug)]
#[repr(align(64))]
struct WalkNode {
    cluster: Cluster,
    /// The second child (inner; the first is the next node) or the light (leaf).
    child_or_light: u32,
    leaf: bool,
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
    }
}

fn gpu_node(b: &LightBounds, child_or_light: u32, leaf: bool) -> GpuLightNode {
    GpuLightNode {
        min: b.min.to_array(),
        phi: b.phi,
        max: b.max.to_array(),
        cos_theta_o: b.cos_theta_o,
        w: b.w.to_array(),
        cos_theta_e: b.cos_theta_e,
        child_or_light,
        flags: if leaf { LIGHT_NODE_LEAF } else { 0 } | if b.two_sided { LIGHT_NODE_TWO_SIDED } else { 0 },
        _pad: [0; 2],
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
            walk: Vec::new(),
        };
        if !lights.is_empty() {
            s.build(&mut lights, 0, 0);
        }
        s.walk = s
            .nodes
            .iter()
            .map(|n| WalkNode {
                cluster: Cluster::from(&node_bounds(n)),
                child_or_light: n.child_or_light,
                leaf: n.flags & LIGHT_NODE_LEAF != 0,
            })
            .collect();
        s
    }

    fn build(&mut self, lights: &mut [(u32, LightBounds)], trail: u64, depth: usize) -> LightBounds {
        let index = self.nodes.len();
        if lights.len() == 1 {
            let (light, b) = lights[0];
            self.nodes.push(gpu_node(&b, light, true));
            self.trails[light as usize] = [trail as u32, (trail >> 32) as u32];
            return b;
        }
        // The cost-driven split may peel off a single light; it is taken only while even that
        // leaves the bigger child room to finish by halving within MAX_DEPTH (halving always
        // can: the root needs ⌈log2 n⌉ ≤ 32 levels).
        let split = if depth + 1 + halving_levels(lights.len() - 1) <= MAX_DEPTH {
            self.choose_split(lights)
        } else {
            median_split(lights)
        };
        debug_assert!(depth + halving_levels(lights.len()) <= MAX_DEPTH);
        self.nodes.push(GpuLightNode::default());
        let (left, right) = lights.split_at_mut(split);
        let lb = self.build(left, trail, depth + 1);
        let second = self.nodes.len() as u32;
        let rb = self.build(right, trail | (1u64 << depth), depth + 1);
        let b = LightBounds::union(&lb, &rb);
        self.nodes[index] = gpu_node(&b, second, false);
        b
    }

    /// Partitions `lights` and returns the size of the first half (≥ 1, < len).
    fn choose_split(&self, lights: &mut [(u32, LightBounds)]) -> usize {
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

    /// The depth of `light`'s leaf (0: the root), None when it is not in the tree.
    pub fn depth_of(&self, light: u32) -> Option<usize> {
        let t = *self.trails.get(light as usize)?;
        if t == NO_TRAIL {
            return None;
        }
        let trail = t[0] as u64 | (t[1] as u64) << 32;
        let mut node = 0usize;
        for depth in 0..=MAX_DEPTH {
            let n = &self.nodes[node];
            if n.flags & LIGHT_NODE_LEAF != 0 {
                return Some(depth);
            }
            node = if trail >> depth & 1 == 1 { n.child_or_light as usize } else { node + 1 };
        }
        None
    }

    /// The depth of the deepest leaf.
    pub fn depth(&self) -> usize {
        (0..self.count).filter_map(|l| self.depth_of(l)).max().unwrap_or(0)
    }

    /// The root's importance and, where the root is inner, its first child's probability: the
    /// three nodes in one SIMD evaluation (the walk's first step, and its check that any light
    /// can contribute).
    fn root(&self, ctx: &ShadingPoint) -> (f32, f32) {
        let w = &self.walk;
        if w[0].leaf {
            return (importance4([&w[0].cluster; 4], ctx.p, ctx.n)[0], 1.0);
        }
        let c1 = &w[w[0].child_or_light as usize].cluster;
        let [i, i0, i1, _] = importance4([&w[0].cluster, &w[1].cluster, c1, c1], ctx.p, ctx.n);
        (i, split_probability(i0, i1))
    }

    /// The probability of descending into the first child (see `split_probability`).
    fn first_child_probability(&self, c0: usize, c1: usize, ctx: &ShadingPoint) -> f32 {
        let (a, b) = (&self.walk[c0].cluster, &self.walk[c1].cluster);
        let [i0, i1, _, _] = importance4([a, b, b, b], ctx.p, ctx.n);
        split_probability(i0, i1)
    }

    /// The probability of `node`'s first child, the root's known from `root`.
    fn child_probability(&self, node: usize, c1: usize, root_p0: f32, ctx: &ShadingPoint) -> f32 {
        if node == 0 {
            root_p0
        } else {
            self.first_child_probability(node + 1, c1, ctx)
        }
    }
}

/// A child's share of its parent from the two children's importances. Where the parent was
/// important but neither child is (the bounds of a parent are looser), both halves are equally
/// useless: splitting evenly keeps the pmf summing to one without favouring either.
fn split_probability(i0: f32, i1: f32) -> f32 {
    if i0 + i1 > 0.0 {
        i0 / (i0 + i1)
    } else {
        0.5
    }
}

impl LightSampler for HierarchySampler {
    fn sample(&self, ctx: &ShadingPoint, mut u: f32) -> Option<(u32, f32)> {
        if self.walk.is_empty() {
            return None;
        }
        let (root_importance, root_p0) = self.root(ctx);
        if root_importance == 0.0 {
            return None;
        }
        let mut node = 0usize;
        let mut pmf = 1.0f32;
        for _depth in 0..=MAX_DEPTH {
            let n = &self.walk[node];
            if n.leaf {
                return Some((n.child_or_light, pmf));
            }
            let (c0, c1) = (node + 1, n.child_or_light as usize);
            let p0 = self.child_probability(node, c1, root_p0, ctx);
            if u < p0 {
                node = c0;
                u = (u / p0).min(ONE_MINUS_EPSILON);
                pmf *= p0;
            } else {
                node = c1;
                u = ((u - p0) / (1.0 - p0)).min(ONE_MINUS_EPSILON);
                pmf *= 1.0 - p0;
            }
        }
        unreachable!("the builder keeps every leaf within MAX_DEPTH")
    }

    /// The walks of all samples at once: a node's child probability is evaluated once for every
    /// sample that reaches it (the warm-up's 16 samples at a vertex share the top levels), each
    /// sample's number and pmf updated as its own walk would.
    fn sample_many(&self, ctx: &ShadingPoint, us: &[f32], out: &mut [Option<(u32, f32)>]) {
        const MOST: usize = 64;
        let n = us.len().min(out.len());
        if n > MOST || self.walk.is_empty() {
            for (o, &u) in out.iter_mut().zip(us) {
                *o = self.sample(ctx, u);
            }
            return;
        }
        let (root_importance, root_p0) = self.root(ctx);
        if root_importance == 0.0 {
            out[..n].fill(None);
            return;
        }
        let (mut u, mut pmf, mut order) = ([0f32; MOST], [1f32; MOST], [0usize; MOST]);
        u[..n].copy_from_slice(&us[..n]);
        order.iter_mut().enumerate().for_each(|(i, o)| *o = i);
        // Pending (node, range of `order`): depth first, so at most one sibling per level waits.
        let mut pending = [(0usize, 0usize, 0usize); 2 * MAX_DEPTH + 2];
        pending[0] = (0, 0, n);
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (node, start, end) = pending[top];
            let nd = &self.walk[node];
            if nd.leaf {
                for &s in &order[start..end] {
                    out[s] = Some((nd.child_or_light, pmf[s]));
                }
                continue;
            }
            let (c0, c1) = (node + 1, nd.child_or_light as usize);
            let p0 = self.child_probability(node, c1, root_p0, ctx);
            // Those that go to the first child to the front, each rescaled as `sample` does.
            let mut mid = start;
            for i in start..end {
                let s = order[i];
                if u[s] < p0 {
                    u[s] = (u[s] / p0).min(ONE_MINUS_EPSILON);
                    pmf[s] *= p0;
                    order.swap(i, mid);
                    mid += 1;
                } else {
                    u[s] = ((u[s] - p0) / (1.0 - p0)).min(ONE_MINUS_EPSILON);
                    pmf[s] *= 1.0 - p0;
                }
            }
            for (child, a, b) in [(c1, mid, end), (c0, start, mid)] {
                if b > a {
                    pending[top] = (child, a, b);
                    top += 1;
                }
            }
        }
    }

    fn pmf(&self, ctx: &ShadingPoint, light: u32) -> f32 {
        let Some(&t) = self.trails.get(light as usize) else {
            return 0.0;
        };
        if t == NO_TRAIL {
            return 0.0;
        }
        let (root_importance, root_p0) = self.root(ctx);
        if root_importance == 0.0 {
            return 0.0;
        }
        let mut trail = t[0] as u64 | (t[1] as u64) << 32;
        let mut node = 0usize;
        let mut pmf = 1.0f32;
        for _depth in 0..=MAX_DEPTH {
            let n = &self.walk[node];
            if n.leaf {
                return pmf;
            }
            let (c0, c1) = (node + 1, n.child_or_light as usize);
            let p0 = self.child_probability(node, c1, root_p0, ctx);
            let second = trail & 1 == 1;
            pmf *= if second { 1.0 - p0 } else { p0 };
            node = if second { c1 } else { c0 };
            trail >>= 1;
        }
        unreachable!("the builder keeps every leaf within MAX_DEPTH")
    }

    fn light_count(&self) -> u32 {
        self.count
    }
}
