//! Photons from the lights (the talk, slides 7 and 15: the set of lights a cell sees and their
//! probabilities "determined by either path tracing or light paths (photons)"): a photon leaves a
//! light chosen by power, travels to its first hit, and the cells there learn its light as the NEE
//! sample of the hit point toward the photon's origin would have taught them — a visible one
//! (`Tracer::learn_photon` in the CPU twin, `glsl/render/pt_photons.comp` on the GPU, the same
//! photons from the same numbers: `rng::photon_number`). What the photons say adds to what the
//! camera paths learn; the image stays unbiased whatever a cell learns (every light keeps its
//! fallback share).
//!
//! Measured on the built-in scenes (README, "Photons"): more error than the camera paths alone
//! everywhere, since a photon's sample comes from where a light reaches and a camera path's from
//! where the camera sees: mixing them pulls a cell's q toward lights its pixels do not see. So it
//! is off by default (`--guide-photons 0`).

use glam::{Vec2, Vec3};

use crate::bsdf::{basis, cosine_hemisphere};
use crate::layout::{GpuLight, LIGHT_PARALLELOGRAM, LIGHT_TRIANGLE, LIGHT_TWO_SIDED};
use crate::lights::uniform_triangle;

/// Where a photon leaves its light and which way it goes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Emission {
    pub origin: Vec3,
    /// Unit direction of travel.
    pub dir: Vec3,
    /// On an area light, the point's barycentric weights (what the light emits there) and the
    /// normal of the side it leaves from (the ray's offset); None for a point or spot light.
    pub area: Option<(Vec2, Vec3)>,
}

/// The numbers one emission takes: the point on the light (two), the direction (two), the side of
/// a two-sided light (one).
pub const EMISSION_NUMBERS: usize = 5;

/// Photon `u` leaving `light`: on an area light from a point uniform by area (the map NEE's
/// area sampling uses) in a cosine-distributed direction about the emitting side's normal (a
/// two-sided light's side by `u[4]`); from a point or spot light uniformly over the sphere (what
/// a spot does not send that way weighs 0 where it lands). The emission's pdf does not enter
/// what the hit learns: the cell averages NEE's weight of the light, not the photon's flux.
pub fn emit(light: &GpuLight, u: [f32; EMISSION_NUMBERS]) -> Emission {
    let v = |a: [f32; 4]| Vec3::new(a[0], a[1], a[2]);
    if light.kind & 0xff == LIGHT_TRIANGLE {
        let (v0, e1, e2) = (v(light.a), v(light.b), v(light.c));
        let b = if light.kind & LIGHT_PARALLELOGRAM != 0 {
            Vec2::new(u[0], u[1])
        } else {
            uniform_triangle(Vec2::new(u[0], u[1]))
        };
        let mut n = e1.cross(e2).normalize();
        if light.kind & LIGHT_TWO_SIDED != 0 && u[4] < 0.5 {
            n = -n;
        }
        let (t, s) = basis(n);
        let local = cosine_hemisphere(u[2], u[3]);
        let dir = (local.x * t + local.y * s + local.z * n).normalize();
        return Emission { origin: v0 + b.x * e1 + b.y * e2, dir, area: Some((b, n)) };
    }
    Emission { origin: v(light.a), dir: uniform_sphere(u[2], u[3]), area: None }
}

/// A uniform direction on the unit sphere.
fn uniform_sphere(u1: f32, u2: f32) -> Vec3 {
    let z = 1.0 - 2.0 * u1;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = 2.0 * std::f32::consts::PI * u2;
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::LIGHT_POINT;
    use crate::rng::Rng;

    fn triangle(kind: u32) -> GpuLight {
        GpuLight {
            kind,
            a: [0.0, 0.0, 1.0, 0.5],
            b: [1.0, 0.0, 0.0, 0.0],
            c: [0.0, 1.0, 0.0, 0.0],
            ..GpuLight::default()
        }
    }

    /// An area light's photons leave from its surface into the hemisphere of its emitting side,
    /// cosine-distributed (mean cosine 2/3), both sides of a two-sided one; a point light's
    /// cover the sphere evenly (mean direction 0).
    #[test]
    fn photons_leave_the_way_the_light_emits() {
        let mut rng = Rng::seed(1, 2, 3);
        let mut numbers = || std::array::from_fn(|_| rng.next_f32());
        let n = 20_000;
        for kind in [LIGHT_TRIANGLE, LIGHT_TRIANGLE | LIGHT_PARALLELOGRAM, LIGHT_TRIANGLE | LIGHT_TWO_SIDED] {
            let light = triangle(kind);
            let (mut cos_sum, mut below) = (0.0f64, 0);
            for _ in 0..n {
                let e = emit(&light, numbers());
                let (b, side) = e.area.expect("an area light's photon has its point");
                let inside = if kind & LIGHT_PARALLELOGRAM != 0 { b.max_element() <= 1.0 } else { b.x + b.y <= 1.0 };
                assert!(b.min_element() >= 0.0 && inside, "{b}");
                assert!((e.origin - Vec3::new(b.x, b.y, 1.0)).length() < 1e-5);
                assert!((e.dir.length() - 1.0).abs() < 1e-5);
                let cos = e.dir.dot(side);
                assert!(cos >= -1e-6, "a photon leaves through the side it is emitted from");
                cos_sum += cos as f64;
                below += (side.z < 0.0) as usize;
            }
            assert!((cos_sum / n as f64 - 2.0 / 3.0).abs() < 0.01, "mean cosine {}", cos_sum / n as f64);
            let back = below as f64 / n as f64;
            if kind & LIGHT_TWO_SIDED != 0 {
                assert!((back - 0.5).abs() < 0.02, "{back} of a two-sided light's photons leave from its back");
            } else {
                assert_eq!(below, 0, "a one-sided light emits from its front");
            }
        }
        let point = GpuLight { kind: LIGHT_POINT, a: [1.0, 2.0, 3.0, 0.0], ..GpuLight::default() };
        let mut mean = Vec3::ZERO;
        for _ in 0..n {
            let e = emit(&point, numbers());
            assert_eq!((e.origin, e.area), (Vec3::new(1.0, 2.0, 3.0), None));
            mean += e.dir;
        }
        assert!((mean / n as f32).length() < 0.02, "{}", mean / n as f32);
    }
}
