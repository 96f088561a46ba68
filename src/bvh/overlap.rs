//! Which triangles may touch a box: the BVH as a spatial index for geometric checks on the CPU
//! (rays are traced by `traverse`).

use glam::Vec3;

use super::Bvh;
use crate::layout::GpuTriangle;

fn boxes_overlap(min: [f32; 3], max: [f32; 3], lo: Vec3, hi: Vec3) -> bool {
    (0..3).all(|k| min[k] <= hi[k] && max[k] >= lo[k])
}

impl Bvh {
    /// Calls `f` with every triangle in a leaf whose box overlaps `[lo, hi]`: a superset of the
    /// triangles that intersect it.
    pub fn for_each_near(&self, lo: Vec3, hi: Vec3, mut f: impl FnMut(&GpuTriangle)) {
        let mut stack = vec![0usize];
        while let Some(i) = stack.pop() {
            let n = &self.nodes[i];
            if !boxes_overlap(n.min, n.max, lo, hi) {
                continue;
            }
            if n.prim_count > 0 {
                let first = n.first_index as usize;
                self.triangles[first..first + n.prim_count as usize].iter().for_each(&mut f);
            } else {
                stack.extend([n.first_index as usize, n.first_index as usize + 1]);
            }
        }
    }
}
