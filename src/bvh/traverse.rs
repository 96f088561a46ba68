//! The CPU twin of glsl/bvh/traverse.glsl: the same wide nodes, the same box-entry formula, the
//! same sorting network and stack discipline, so that hits agree with the GPU's triangle for
//! triangle except at near-ties.

use std::mem::MaybeUninit;

use glam::{Vec3, Vec4};
use rayon::prelude::*;

use super::intersect::{hit_triangle, safe_inverse};
use super::wide::step;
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

/// The four bytes of `word` as floats, byte i in lane i: widened in SSE2 registers (part of every
/// x86-64), where four scalar conversions and inserts cost the traversal more than its box test.
#[cfg(target_arch = "x86_64")]
fn byte_lanes(word: u32) -> Vec4 {
    use std::arch::x86_64::{
        _mm_cvtepi32_ps, _mm_cvtsi32_si128, _mm_setzero_si128, _mm_unpacklo_epi16, _mm_unpacklo_epi8,
    };
    // SAFETY: SSE2 is in x86-64's baseline; these touch registers only.
    unsafe {
        let zero = _mm_setzero_si128();
        let bytes = _mm_cvtsi32_si128(word as i32);
        Vec4::from(_mm_cvtepi32_ps(_mm_unpacklo_epi16(_mm_unpacklo_epi8(bytes, zero), zero)))
    }
}

#[cfg(not(target_arch = "x86_64"))]
fn byte_lanes(word: u32) -> Vec4 {
    Vec4::new((word & 255) as f32, (word >> 8 & 255) as f32, (word >> 16 & 255) as f32, (word >> 24) as f32)
}

/// Entry distances of the node's four children at once (one SIMD lane each; +inf: missed or
/// empty): a corner q steps from the origin is at q · (step / d) + (origin − o) / d, the near
/// corner of each axis chosen by the ray's octant, as in glsl/bvh/traverse.glsl. The GLSL may fuse
/// each multiply-add; here they round twice, so an entry may differ in its last bit.
fn child_entries(node: &GpuWideNode, org: Vec3, inv: Vec3, tmin: f32, tmax: f32) -> [f32; 4] {
    let q = &node.quantized;
    let slab = |axis: usize| {
        let scale = Vec4::splat(step((node.exponents >> (8 * axis)) & 255) * inv[axis]);
        let offset = Vec4::splat((node.origin[axis] - org[axis]) * inv[axis]);
        let (lo, hi) = (q[2 * axis], q[2 * axis + 1]);
        let (near, far) = if inv[axis] < 0.0 { (hi, lo) } else { (lo, hi) };
        (byte_lanes(near) * scale + offset, byte_lanes(far) * scale + offset)
    };
    let (nx, fx) = slab(0);
    let (ny, fy) = slab(1);
    let (nz, fz) = slab(2);
    let tnear = nx.max(ny).max(nz.max(Vec4::splat(tmin)));
    let tfar = fx.min(fy).min(fz.min(Vec4::splat(tmax)));
    let entries = Vec4::select(tnear.cmple(tfar), tnear, Vec4::INFINITY).to_array();
    std::array::from_fn(|i| if node.children[i] == WIDE_EMPTY { f32::INFINITY } else { entries[i] })
}

/// Closest hit in (tmin, tmax), or the first hit found when `any_hit`. Children are visited
/// nearest first; pending ones behind the closest hit found since are dropped unvisited.
pub fn trace(nodes: &[GpuWideNode], tris: &[GpuTriangle], ray: &GpuRay, any_hit: bool) -> GpuHit {
    let mut hit = GpuHit { t: ray.tmax, tri: MISS, u: 0.0, v: 0.0 };
    let org = Vec3::from_array(ray.origin);
    let inv = safe_inverse(ray.dir);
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
            let mut t = child_entries(node, org, inv, ray.tmin, hit.t);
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
pub fn trace_batch(nodes: &[GpuWideNode], tris: &[GpuTriangle], rays: &[GpuRay], any_hit: bool) -> Vec<GpuHit> {
    rays.par_iter().map(|r| trace(nodes, tris, r, any_hit)).collect()
}
