//! The Rust twin of `glsl/bsdf.glsl`: Lambert, and glTF metallic-roughness (GGX, height-
//! correlated Smith, visible-normal sampling; Lambert diffuse under a dielectric Fresnel), in a
//! local frame with the normal on +z.

use glam::Vec3;
use std::f32::consts::PI;

#[derive(Clone, Copy, Debug)]
pub struct Bsdf {
    pub base_color: Vec3,
    pub metallic: f32,
    /// GGX alpha: glTF roughness squared, clamped away from a mirror.
    pub alpha: f32,
    pub lambert: bool,
}

impl Bsdf {
    pub fn new(base_color: Vec3, metallic: f32, roughness: f32, lambert_only: bool) -> Self {
        let r = roughness.clamp(0.0, 1.0);
        Self { base_color, metallic: metallic.clamp(0.0, 1.0), alpha: (r * r).max(2e-3), lambert: lambert_only }
    }

    /// Probability of sampling the specular lobe.
    pub fn specular_probability(&self) -> f32 {
        let f0 = Vec3::splat(0.04).lerp(self.base_color, self.metallic);
        let spec = luminance(f0);
        let diff = luminance(self.base_color) * (1.0 - self.metallic);
        if diff <= 0.0 {
            return 1.0;
        }
        (spec / (spec + diff)).clamp(0.1, 0.9)
    }

    /// The BSDF layer id of the guide's descriptor (`--guide-layer`): 1 where the glossy lobe
    /// dominates the sampling weight, else 0. Twin: `bsdf_layer` in bsdf.glsl.
    pub fn layer(&self) -> u32 {
        (!self.lambert && self.specular_probability() >= 0.5) as u32
    }

    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Vec3 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Vec3::ZERO;
        }
        if self.lambert {
            return self.base_color / PI;
        }
        let h = (wo + wi).normalize();
        let voh = wo.dot(h);
        let dg = ggx_d(h, self.alpha) * smith_g2(wo, wi, self.alpha) / (4.0 * wo.z * wi.z);
        let f_dielectric = schlick(Vec3::splat(0.04), voh);
        let f_metal = schlick(self.base_color, voh);
        let dielectric = dielectric_diffuse(wo.z, wi.z) * self.base_color / PI + f_dielectric * dg;
        let metal = f_metal * dg;
        dielectric.lerp(metal, self.metallic)
    }

    /// `eval` and `pdf` at once, the half vector, D and Λ(wo) shared (a path needs both at every
    /// light sample and every BSDF sample): the same operations, so the same bits, as the two.
    pub fn eval_pdf(&self, wo: Vec3, wi: Vec3) -> (Vec3, f32) {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return (Vec3::ZERO, 0.0);
        }
        let diffuse = wi.z / PI;
        if self.lambert {
            return (self.base_color / PI, diffuse);
        }
        let h = (wo + wi).normalize();
        let voh = wo.dot(h);
        let d = ggx_d(h, self.alpha);
        let lambda_o = smith_lambda(wo, self.alpha);
        let g2 = 1.0 / (1.0 + lambda_o + smith_lambda(wi, self.alpha));
        let dg = d * g2 / (4.0 * wo.z * wi.z);
        let f_dielectric = schlick(Vec3::splat(0.04), voh);
        let f_metal = schlick(self.base_color, voh);
        let dielectric = dielectric_diffuse(wo.z, wi.z) * self.base_color / PI + f_dielectric * dg;
        let f = dielectric.lerp(f_metal * dg, self.metallic);
        let spec = d * (1.0 / (1.0 + lambda_o)) / (4.0 * wo.z);
        let ps = self.specular_probability();
        (f, ps * spec + (1.0 - ps) * diffuse)
    }

    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        let diffuse = wi.z / PI;
        if self.lambert {
            return diffuse;
        }
        let h = (wo + wi).normalize();
        let spec = ggx_d(h, self.alpha) * smith_g1(wo, self.alpha) / (4.0 * wo.z);
        let ps = self.specular_probability();
        ps * spec + (1.0 - ps) * diffuse
    }

    /// A direction wi, or None; `u[2]` picks the lobe.
    pub fn sample(&self, wo: Vec3, u: [f32; 3]) -> Option<Vec3> {
        if wo.z <= 0.0 {
            return None;
        }
        let wi = if self.lambert || u[2] >= self.specular_probability() {
            cosine_hemisphere(u[0], u[1])
        } else {
            let h = sample_vndf(wo, self.alpha, u[0], u[1]);
            2.0 * wo.dot(h) * h - wo
        };
        (wi.z > 0.0).then_some(wi)
    }
}

/// The dielectric's diffuse weight: what the specular layer lets through on the way in and on the
/// way out, (1 − F(n·wo))(1 − F(n·wi)), normalized by the cosine-weighted mean of 1 − F so that the
/// diffuse albedo is exactly (1 − F(n·wo))·base. Reciprocal, and with the specular lobe's albedo
/// (at most F(n·wo)) never above 1. (glTF's reference mix, (1 − F(v·h)) per direction, reflects
/// up to 1.49 of the incident energy at grazing incidence: tests/bsdf.rs.) Twin: bsdf.glsl.
fn dielectric_diffuse(cos_o: f32, cos_i: f32) -> f32 {
    // ∫ (1 − F(μ)) 2μ dμ over [0, 1] for Schlick's F with F0 = 0.04: 1 − F0 − (1 − F0)/21.
    const MEAN_TRANSMISSION: f32 = 0.96 - 0.96 / 21.0;
    let through = |c: f32| 1.0 - schlick(Vec3::splat(0.04), c).x;
    through(cos_o) * through(cos_i) / MEAN_TRANSMISSION
}

pub fn luminance(c: Vec3) -> f32 {
    c.dot(Vec3::new(0.2126, 0.7152, 0.0722))
}

/// GGX's D. The denominator's 1 − h.z²(1 − α²) is written as (h.x² + h.y²) + h.z²α²: at low
/// roughness the subtraction would cancel near the peak (α = 0.0025: a few per cent of D per ulp
/// of h.z), which also made the GPU and CPU twins disagree there.
fn ggx_d(h: Vec3, a: f32) -> f32 {
    let a2 = a * a;
    let t = (h.x * h.x + h.y * h.y) + h.z * h.z * a2;
    a2 / (PI * t * t)
}

fn smith_lambda(w: Vec3, a: f32) -> f32 {
    let z2 = w.z * w.z;
    let tan2 = (1.0 - z2).max(0.0) / z2.max(1e-12);
    0.5 * ((1.0 + a * a * tan2).sqrt() - 1.0)
}

fn smith_g1(w: Vec3, a: f32) -> f32 {
    1.0 / (1.0 + smith_lambda(w, a))
}

fn smith_g2(wo: Vec3, wi: Vec3, a: f32) -> f32 {
    1.0 / (1.0 + smith_lambda(wo, a) + smith_lambda(wi, a))
}

fn schlick(f0: Vec3, cos_theta: f32) -> Vec3 {
    let m = 1.0 - cos_theta.clamp(0.0, 1.0);
    let m2 = m * m;
    f0 + (Vec3::ONE - f0) * (m2 * m2 * m)
}

/// A cosine-distributed direction about +z: a point of the unit disk by Shirley and Chiu's
/// concentric map, lifted to the hemisphere (Malley's method; pbrt-v4's `SampleCosineHemisphere`).
/// The concentric map keeps neighbouring numbers neighbouring points and strata nearly square,
/// where the polar map's strata are thin wedges, so the pattern's stratification carries over.
pub fn cosine_hemisphere(u1: f32, u2: f32) -> Vec3 {
    let d = concentric_disk(u1, u2);
    Vec3::new(d.x, d.y, (1.0 - d.x * d.x - d.y * d.y).max(0.0).sqrt())
}

/// Shirley and Chiu's concentric map of the unit square onto the unit disk.
pub fn concentric_disk(u1: f32, u2: f32) -> glam::Vec2 {
    let (x, y) = (2.0 * u1 - 1.0, 2.0 * u2 - 1.0);
    if x == 0.0 && y == 0.0 {
        return glam::Vec2::ZERO;
    }
    let (r, theta) = if x.abs() > y.abs() {
        (x, std::f32::consts::FRAC_PI_4 * (y / x))
    } else {
        (y, std::f32::consts::FRAC_PI_2 - std::f32::consts::FRAC_PI_4 * (x / y))
    };
    glam::Vec2::new(r * theta.cos(), r * theta.sin())
}

/// Heitz 2018, "Sampling the GGX Distribution of Visible Normals".
fn sample_vndf(wo: Vec3, a: f32, u1: f32, u2: f32) -> Vec3 {
    let vh = Vec3::new(a * wo.x, a * wo.y, wo.z).normalize();
    let lensq = vh.x * vh.x + vh.y * vh.y;
    let t1 = if lensq > 0.0 { Vec3::new(-vh.y, vh.x, 0.0) / lensq.sqrt() } else { Vec3::X };
    let t2 = vh.cross(t1);
    let r = u1.sqrt();
    let phi = 2.0 * PI * u2;
    let p1 = r * phi.cos();
    let mut p2 = r * phi.sin();
    let s = 0.5 * (1.0 + vh.z);
    p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * p2;
    let nh = p1 * t1 + p2 * t2 + (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt() * vh;
    Vec3::new(a * nh.x, a * nh.y, nh.z.max(1e-6)).normalize()
}

/// An orthonormal basis around unit n (Duff et al. 2017), as `basis()` in bsdf.glsl.
pub fn basis(n: Vec3) -> (Vec3, Vec3) {
    let s = if n.z >= 0.0 { 1.0 } else { -1.0 };
    let a = -1.0 / (s + n.z);
    let c = n.x * n.y * a;
    (Vec3::new(1.0 + s * n.x * n.x * a, s * c, -s * n.x), Vec3::new(c, s + n.y * n.y * a, -n.y))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The polar map the concentric one replaced, for the tests to show what it would fail.
    fn polar_disk(u1: f32, u2: f32) -> glam::Vec2 {
        let (r, phi) = (u1.sqrt(), 2.0 * PI * u2);
        glam::Vec2::new(r * phi.cos(), r * phi.sin())
    }

    /// The largest distance a step of 1/512 of the square moves a point of the disk, in steps.
    fn stretch(map: impl Fn(f32, f32) -> glam::Vec2) -> f32 {
        const N: usize = 512;
        let h = 1.0 / N as f32;
        let mut most = 0.0f32;
        for i in 0..N - 1 {
            for j in 0..N - 1 {
                let (x, y) = ((i as f32 + 0.5) * h, (j as f32 + 0.5) * h);
                let p = map(x, y);
                most = most.max((map(x + h, y) - p).length() / h).max((map(x, y + h) - p).length() / h);
            }
        }
        most
    }

    /// The concentric map keeps areas (a grid of the square fills 8 rings × 16 sectors of equal
    /// area evenly) and stretches no step by more than √(2² + (π/2)²) (the polar map's stretch
    /// grows without bound toward the centre): what lets the square's strata stay strata.
    #[test]
    fn the_concentric_map_keeps_areas_and_neighbours() {
        const N: usize = 1024;
        let mut counts = [0usize; 128];
        for i in 0..N {
            for j in 0..N {
                let d = concentric_disk((i as f32 + 0.5) / N as f32, (j as f32 + 0.5) / N as f32);
                let r2 = d.length_squared();
                assert!(r2 <= 1.0 + 1e-6, "{d} lies off the disk");
                let ring = ((r2 * 8.0) as usize).min(7);
                let sector = (((d.y.atan2(d.x) / (2.0 * PI) + 1.0) % 1.0 * 16.0) as usize).min(15);
                counts[ring * 16 + sector] += 1;
            }
        }
        let expected = (N * N / 128) as f32;
        for (cell, &c) in counts.iter().enumerate() {
            assert!(
                (c as f32 - expected).abs() <= 0.02 * expected,
                "ring/sector {cell}: {c} points, {expected} expected"
            );
        }
        let (concentric, polar) = (stretch(concentric_disk), stretch(polar_disk));
        eprintln!("largest stretch: concentric {concentric:.3}, polar {polar:.3}");
        // Radially 2 (the square's side 1 spans the radius 1 twice), along the edge π/2.
        let bound = (4.0 + 0.25 * PI * PI).sqrt();
        assert!(concentric <= bound + 0.01, "concentric map stretched a step {concentric}×");
        assert!(polar > 2.0 * concentric, "the polar map should stretch more near the centre: {polar}");
    }

    /// Directions from the concentric map are unit vectors of the upper hemisphere whose height is
    /// the disk point's √(1 − r²): Malley's method, so the density stays cos θ / π.
    #[test]
    fn cosine_directions_are_the_disk_lifted() {
        for i in 0..64 {
            for j in 0..64 {
                let (u1, u2) = ((i as f32 + 0.5) / 64.0, (j as f32 + 0.5) / 64.0);
                let (w, d) = (cosine_hemisphere(u1, u2), concentric_disk(u1, u2));
                assert!((w.length() - 1.0).abs() < 1e-5 && w.z >= 0.0, "{w}");
                assert!((w.truncate() - d).length() < 1e-7, "{w} is not above {d}");
            }
        }
    }
}
