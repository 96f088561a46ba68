//! Emitters lying on another surface. Camera and BSDF rays then hit the emitter or the surface as
//! rounding decides, while shadow rays, which end just short of the point they were sent to, always
//! reach the emitter: the two MIS strategies see different scenes and the image depends on the
//! light sampler's weights (issue 10's maze with its panels in the ceiling's plane: uniform
//! selection 0.044, the hierarchy 0.071, Mitsuba 0.055). Such scenes are warned about, not fixed
//! up: where the light should be is the modeller's choice.

use glam::Vec3;

use super::gpu_scene::SceneArrays;
use crate::layout::{GpuTriangle, MISS};

/// Planes closer than this fraction of the scene's diagonal count as the same.
const SAME_PLANE: f32 = 1e-5;
/// |cos| of the angle between the normals above which two triangles are parallel (about 1.1°).
const PARALLEL: f32 = 0.9998;

struct Plane {
    v0: Vec3,
    e1: Vec3,
    e2: Vec3,
    normal: Vec3,
}

impl Plane {
    fn new(v0: Vec3, e1: Vec3, e2: Vec3) -> Option<Self> {
        let normal = e1.cross(e2).try_normalize()?;
        Some(Self { v0, e1, e2, normal })
    }

    fn of(t: &GpuTriangle) -> Option<Self> {
        let v = |a: [f32; 4]| Vec3::new(a[0], a[1], a[2]);
        Self::new(v(t.v0), v(t.e1), v(t.e2))
    }

    /// Whether `p` is within `tolerance` of the plane and its projection inside the triangle.
    fn holds(&self, p: Vec3, tolerance: f32) -> bool {
        let d = p - self.v0;
        if self.normal.dot(d).abs() > tolerance {
            return false;
        }
        // Barycentric coordinates of the projection (least squares on the two edges).
        let (a, b, c) = (self.e1.dot(self.e1), self.e1.dot(self.e2), self.e2.dot(self.e2));
        let (x, y) = (self.e1.dot(d), self.e2.dot(d));
        let det = a * c - b * b;
        let (u, v) = ((c * x - b * y) / det, (a * y - b * x) / det);
        u >= 0.0 && v >= 0.0 && u + v <= 1.0
    }
}

impl SceneArrays {
    fn same_plane_tolerance(&self) -> f32 {
        SAME_PLANE * self.diagonal()
    }

    fn corners(&self, t: usize) -> [Vec3; 3] {
        self.indices[t].idx.map(|i| Vec3::from_array(self.vertices[i as usize].position))
    }

    /// The emitting triangles that lie on a non-emitting one: their centre or a point near a
    /// corner is within `SAME_PLANE` of the scene's diagonal of a parallel surface's plane and over it.
    pub fn emitters_on_surfaces(&self) -> Vec<u32> {
        let tolerance = self.same_plane_tolerance();
        let margin = Vec3::splat(tolerance);
        let mut found = Vec::new();
        for (t, &light) in self.tri_lights.iter().enumerate() {
            if light == MISS {
                continue;
            }
            let [a, b, c] = self.corners(t);
            let Some(emitter) = Plane::new(a, b - a, c - a) else { continue };
            let centre = (a + b + c) / 3.0;
            let probes =
                [centre, centre + 0.9 * (a - centre), centre + 0.9 * (b - centre), centre + 0.9 * (c - centre)];
            let (lo, hi) = (a.min(b).min(c) - margin, a.max(b).max(c) + margin);
            let mut on_surface = false;
            self.bvh.for_each_near(lo, hi, |other| {
                let id = other.v0[3].to_bits() as usize;
                if on_surface || self.tri_lights[id] != MISS {
                    return;
                }
                let Some(surface) = Plane::of(other) else { return };
                on_surface = surface.normal.dot(emitter.normal).abs() > PARALLEL
                    && probes.iter().any(|&p| surface.holds(p, tolerance));
            });
            if on_surface {
                found.push(t as u32);
            }
        }
        found
    }

    /// A warning naming the materials of emitters that lie on other surfaces, if there are any.
    pub fn emitters_on_surfaces_warning(&self, material_name: impl Fn(u32) -> String) -> Option<String> {
        let found = self.emitters_on_surfaces();
        if found.is_empty() {
            return None;
        }
        let mut materials: Vec<u32> = found.iter().map(|&t| self.indices[t as usize].material).collect();
        materials.sort_unstable();
        materials.dedup();
        let mut names: Vec<String> = materials.iter().take(4).map(|&m| format!("\"{}\"", material_name(m))).collect();
        if materials.len() > 4 {
            names.push(format!("and {} more", materials.len() - 4));
        }
        Some(format!(
            "{} emitting triangles (materials {}) lie in the plane of another surface (within {:.1e}, \
             {SAME_PLANE:.0e} of the scene's diagonal): camera and BSDF rays see them only where rounding \
             favours them, shadow rays always, so the image will depend on the light sampler. Move them \
             off the surface, in front of it",
            found.len(),
            names.join(", "),
            self.same_plane_tolerance()
        ))
    }
}
