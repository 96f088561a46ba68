//! The CPU twin of glsl/bvh/traverse.glsl: the same tests in the same order over the same arrays,
//! so that hits agree with the GPU's triangle for triangle except at near-ties.

use glam::Vec3;
use rayon::prelude::*;

use crate::layout::{GpuBvhNode, GpuHit, GpuRay, GpuTriangle, MISS};

fn safe_rcp(d: f32) -> f32 {
    1.0 / if d.abs() > 1e-20 {
        d
    } else if d < 0.0 {
        -1e-20
    } else {
        1e-20
    }
}

fn v3(a: [f32; 3]) -> Vec3 {
    Vec3::from_array(a)
}

fn hit_box(org: Vec3, inv: Vec3, node: &GpuBvhNode, tmin: f32, tmax: f32) -> f32 {
    let t0 = (v3(node.min) - org) * inv;
    let t1 = (v3(node.max) - org) * inv;
    let lo = t0.min(t1);
    let hi = t0.max(t1);
    let tnear = lo.x.max(lo.y).max(lo.z.max(tmin));
    let tfar = hi.x.min(hi.y).min(hi.z.min(tmax));
    if tnear <= tfar {
        tnear
    } else {
        f32::INFINITY
    }
}

fn hit_triangle(tri: &GpuTriangle, ray: &GpuRay, hit: &mut GpuHit) -> bool {
    let e1 = Vec3::new(tri.e1[0], tri.e1[1], tri.e1[2]);
    let e2 = Vec3::new(tri.e2[0], tri.e2[1], tri.e2[2]);
    let dir = v3(ray.dir);
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return false;
    }
    let inv_det = 1.0 / det;
    let s = v3(ray.origin) - Vec3::new(tri.v0[0], tri.v0[1], tri.v0[2]);
    let u = s.dot(p) * inv_det;
    if !(0.0..=1.0).contains(&u) {
        return false;
    }
    let q = s.cross(e1);
    let v = dir.dot(q) * inv_det;
    if v < 0.0 || u + v > 1.0 {
        return false;
    }
    let t = e2.dot(q) * inv_det;
    if !(t > ray.tmin && t < hit.t) {
        return false;
    }
    *hit = GpuHit { t, tri: tri.v0[3].to_bits(), u, v };
    true
}

/// A node as its parent's box test loaded it: (prim_count, first_index).
fn node_ref(n: &GpuBvhNode) -> (u32, u32) {
    (n.prim_count, n.first_index)
}

/// Closest hit in (tmin, tmax), or the first hit found when `any_hit`; pending nodes behind the
/// closest hit are dropped unvisited, as on the GPU.
pub fn trace(nodes: &[GpuBvhNode], tris: &[GpuTriangle], ray: &GpuRay, any_hit: bool) -> GpuHit {
    let mut hit = GpuHit { t: ray.tmax, tri: MISS, u: 0.0, v: 0.0 };
    let org = v3(ray.origin);
    let d = ray.dir;
    let inv = Vec3::new(safe_rcp(d[0]), safe_rcp(d[1]), safe_rcp(d[2]));
    if hit_box(org, inv, &nodes[0], ray.tmin, hit.t) == f32::INFINITY {
        return hit;
    }
    let mut stack = [((0u32, 0u32), 0f32); super::STACK_SIZE];
    let mut top = 0usize;
    let mut node = node_ref(&nodes[0]);
    loop {
        let (prim_count, first) = node;
        if prim_count > 0 {
            let first = first as usize;
            for tri in &tris[first..first + prim_count as usize] {
                if hit_triangle(tri, ray, &mut hit) && any_hit {
                    return hit;
                }
            }
        } else {
            let (n0, n1) = (&nodes[first as usize], &nodes[first as usize + 1]);
            let t0 = hit_box(org, inv, n0, ray.tmin, hit.t);
            let t1 = hit_box(org, inv, n1, ray.tmin, hit.t);
            let (h0, h1) = (t0 != f32::INFINITY, t1 != f32::INFINITY);
            if h0 && h1 {
                let (near, far) = if t0 <= t1 { ((n0, t0), (n1, t1)) } else { ((n1, t1), (n0, t0)) };
                node = node_ref(near.0);
                stack[top] = (node_ref(far.0), far.1);
                top += 1;
                continue;
            }
            if h0 || h1 {
                node = node_ref(if h0 { n0 } else { n1 });
                continue;
            }
        }
        while top > 0 && stack[top - 1].1 >= hit.t {
            top -= 1;
        }
        if top == 0 {
            break;
        }
        top -= 1;
        node = stack[top].0;
    }
    hit
}

/// Traces every ray on all cores.
pub fn trace_batch(nodes: &[GpuBvhNode], tris: &[GpuTriangle], rays: &[GpuRay], any_hit: bool) -> Vec<GpuHit> {
    rays.par_iter().map(|r| trace(nodes, tris, r, any_hit)).collect()
}
