//! Intersection tests written once for every CPU traversal: the ray–box slab test of the binary
//! reference walk, and Möller–Trumbore (its GLSL twin, operation for operation, is in
//! glsl/bvh/traverse.glsl; the wide walk's box test and its four-lane Möller–Trumbore, bit for bit
//! this one, are in `traverse`).

use glam::Vec3;

use crate::layout::{GpuHit, GpuRay, GpuTriangle};

/// 1/d, with zero components nudged to ±1e-20: an infinite 1/d would make 0·inf a NaN in the
/// slab test.
pub fn safe_rcp(d: f32) -> f32 {
    1.0 / if d.abs() > 1e-20 {
        d
    } else if d < 0.0 {
        -1e-20
    } else {
        1e-20
    }
}

pub fn safe_inverse(d: [f32; 3]) -> Vec3 {
    Vec3::new(safe_rcp(d[0]), safe_rcp(d[1]), safe_rcp(d[2]))
}

/// Entry distance of the slab test, or +inf when the box is missed within (tmin, tmax).
pub fn hit_box(org: Vec3, inv: Vec3, bmin: Vec3, bmax: Vec3, tmin: f32, tmax: f32) -> f32 {
    let t0 = (bmin - org) * inv;
    let t1 = (bmax - org) * inv;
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

/// Möller–Trumbore; replaces `hit` and returns true when the triangle is hit closer than `hit.t`.
pub fn hit_triangle(tri: &GpuTriangle, ray: &GpuRay, hit: &mut GpuHit) -> bool {
    let e1 = Vec3::new(tri.e1[0], tri.e1[1], tri.e1[2]);
    let e2 = Vec3::new(tri.e2[0], tri.e2[1], tri.e2[2]);
    let dir = Vec3::from_array(ray.dir);
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return false;
    }
    let inv_det = 1.0 / det;
    let s = Vec3::from_array(ray.origin) - Vec3::new(tri.v0[0], tri.v0[1], tri.v0[2]);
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
