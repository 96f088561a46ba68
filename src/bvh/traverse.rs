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

/// Closest hit in (tmin, tmax), or the first hit found when `any_hit`.
pub fn trace(nodes: &[GpuBvhNode], tris: &[GpuTriangle], ray: &GpuRay, any_hit: bool) -> GpuHit {
    let mut hit = GpuHit { t: ray.tmax, tri: MISS, u: 0.0, v: 0.0 };
    let org = v3(ray.origin);
    let d = ray.dir;
    let inv = Vec3::new(safe_rcp(d[0]), safe_rcp(d[1]), safe_rcp(d[2]));
    if hit_box(org, inv, &nodes[0], ray.tmin, hit.t) == f32::INFINITY {
        return hit;
    }
    let mut stack = [0u32; super::STACK_SIZE];
    let mut top = 0usize;
    let mut index = 0u32;
    loop {
        let node = &nodes[index as usize];
        if node.prim_count > 0 {
            let first = node.first_index as usize;
            for tri in &tris[first..first + node.prim_count as usize] {
                if hit_triangle(tri, ray, &mut hit) && any_hit {
                    return hit;
                }
            }
            if top == 0 {
                break;
            }
            top -= 1;
            index = stack[top];
            continue;
        }
        let c0 = node.first_index;
        let c1 = c0 + 1;
        let t0 = hit_box(org, inv, &nodes[c0 as usize], ray.tmin, hit.t);
        let t1 = hit_box(org, inv, &nodes[c1 as usize], ray.tmin, hit.t);
        let (h0, h1) = (t0 != f32::INFINITY, t1 != f32::INFINITY);
        if h0 && h1 {
            let first_near = t0 <= t1;
            index = if first_near { c0 } else { c1 };
            stack[top] = if first_near { c1 } else { c0 };
            top += 1;
        } else if h0 {
            index = c0;
        } else if h1 {
            index = c1;
        } else {
            if top == 0 {
                break;
            }
            top -= 1;
            index = stack[top];
        }
    }
    hit
}

/// Traces every ray on all cores.
pub fn trace_batch(nodes: &[GpuBvhNode], tris: &[GpuTriangle], rays: &[GpuRay], any_hit: bool) -> Vec<GpuHit> {
    rays.par_iter().map(|r| trace(nodes, tris, r, any_hit)).collect()
}
