//! The oracle (`--sampler oracle`, CPU only): at each vertex, every light's contribution with its
//! visibility, made into a pmf — the best a light-selection pmf can do, at O(lights) shadow rays.
//! The integrator measures the contributions (it has the BVH and the BSDF); this is the pmf.

use glam::Vec2;

use super::sampler::{LightSampler, ShadingPoint};

/// Where the oracle looks at an area light: a 2×2 stratification of the unit square that
/// `sample_light_point` maps onto the triangle, so a partly hidden light gets a partial share.
pub const ORACLE_POINTS: [Vec2; 4] =
    [Vec2::new(0.25, 0.25), Vec2::new(0.75, 0.25), Vec2::new(0.25, 0.75), Vec2::new(0.75, 0.75)];

/// Share of the oracle's pmf that follows the fallback: every light keeps a non-zero probability
/// wherever the fallback gives it one, so a light whose sample points are hidden but that is
/// partly visible is still sampled.
pub const ORACLE_FLOOR: f32 = 0.01;

/// The oracle's pmf at one vertex, and its CDF for sampling.
#[derive(Clone)]
pub struct OracleSampler {
    pmf: Vec<f32>,
    cdf: Vec<f32>,
}

impl OracleSampler {
    /// In proportion to `contributions` (one per light, visibility included), mixed with the
    /// fallback's pmf at `ctx` by `ORACLE_FLOOR`; the fallback alone where nothing contributes.
    pub fn new(contributions: &[f32], fallback: &dyn LightSampler, ctx: &ShadingPoint) -> Self {
        let total: f32 = contributions.iter().sum();
        let pmf: Vec<f32> = (0..contributions.len())
            .map(|i| {
                let fb = fallback.pmf(ctx, i as u32);
                if total > 0.0 {
                    (1.0 - ORACLE_FLOOR) * contributions[i] / total + ORACLE_FLOOR * fb
                } else {
                    fb
                }
            })
            .collect();
        let mut acc = 0.0;
        let cdf = pmf
            .iter()
            .map(|p| {
                acc += p;
                acc
            })
            .collect();
        Self { pmf, cdf }
    }
}

/// The vertex the oracle was built for is its context: `ctx` is not looked at.
impl LightSampler for OracleSampler {
    fn sample(&self, _ctx: &ShadingPoint, u: f32) -> Option<(u32, f32)> {
        let i = self.cdf.partition_point(|&c| c <= u).min(self.cdf.len() - 1);
        let i =
            (i..self.pmf.len()).find(|&j| self.pmf[j] > 0.0).or_else(|| (0..i).rev().find(|&j| self.pmf[j] > 0.0))?;
        Some((i as u32, self.pmf[i]))
    }

    fn pmf(&self, _ctx: &ShadingPoint, light: u32) -> f32 {
        self.pmf[light as usize]
    }

    fn light_count(&self) -> u32 {
        self.pmf.len() as u32
    }
}
