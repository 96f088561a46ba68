//! The binary BVH as obvhs builds it: what the wide BVH is collapsed from, the spatial index of
//! CPU-side geometric queries (`overlap`), and a plain reference traversal that the wide one is
//! tested against.

use bytemuck::{Pod, Zeroable};
use glam::Vec3;

use super::intersect::{hit_box, hit_triangle, safe_inverse};
use crate::layout::{GpuHit, GpuRay, GpuTriangle, MISS};

/// Inner nodes (`prim_count == 0`) have their children at `first_index` and `first_index + 1`;
/// leaves hold triangles `first_index .. + prim_count` of the BVH-ordered triangle array.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct BinaryNode {
    pub min: [f32; 3],
    pub prim_count: u32,
    pub max: [f32; 3],
    pub first_index: u32,
}

impl BinaryNode {
    pub fn is_leaf(&self) -> bool {
        self.prim_count > 0
    }

    pub fn bounds(&self) -> (Vec3, Vec3) {
        (Vec3::from_array(self.min), Vec3::from_array(self.max))
    }

    pub fn surface_area(&self) -> f32 {
        let d = (Vec3::from_array(self.max) - Vec3::from_array(self.min)).max(Vec3::ZERO);
        2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
    }
}

/// Closest hit in (tmin, tmax), or the first hit found when `any_hit`, by a depth-first walk of
/// the binary tree (nearer child first).
pub fn trace_binary(nodes: &[BinaryNode], tris: &[GpuTriangle], ray: &GpuRay, any_hit: bool) -> GpuHit {
    let mut hit = GpuHit { t: ray.tmax, tri: MISS, u: 0.0, v: 0.0 };
    let org = Vec3::from_array(ray.origin);
    let inv = safe_inverse(ray.dir);
    let test = |n: &BinaryNode, tmax: f32| {
        let (lo, hi) = n.bounds();
        hit_box(org, inv, lo, hi, ray.tmin, tmax)
    };
    let mut stack = vec![(0usize, test(&nodes[0], hit.t))];
    while let Some((i, t)) = stack.pop() {
        if t == f32::INFINITY || t >= hit.t {
            continue;
        }
        let node = &nodes[i];
        if node.is_leaf() {
            let first = node.first_index as usize;
            for tri in &tris[first..first + node.prim_count as usize] {
                if hit_triangle(tri, ray, &mut hit) && any_hit {
                    return hit;
                }
            }
            continue;
        }
        let (c0, c1) = (node.first_index as usize, node.first_index as usize + 1);
        let (t0, t1) = (test(&nodes[c0], hit.t), test(&nodes[c1], hit.t));
        if t0 <= t1 {
            stack.extend([(c1, t1), (c0, t0)]);
        } else {
            stack.extend([(c0, t0), (c1, t1)]);
        }
    }
    hit
}
