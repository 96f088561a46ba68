//! The light-sampler interface shared by every sampler (its GLSL twin:
//! `glsl/lights/samplers.glsl`).

use glam::Vec3;

/// Where a light is chosen for: the shading point and its normal (zero: no cosine bound).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadingPoint {
    pub p: Vec3,
    pub n: Vec3,
}

/// Largest f32 below one: rescaled random numbers must stay in [0, 1).
pub const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

pub trait LightSampler: Sync {
    /// Picks a light with `u` ∈ [0, 1): its index and the probability of picking it, or None when
    /// no light can contribute at `ctx`.
    fn sample(&self, ctx: &ShadingPoint, u: f32) -> Option<(u32, f32)>;
    /// The probability that `sample` picks `light` at `ctx`.
    fn pmf(&self, ctx: &ShadingPoint, light: u32) -> f32;
    /// Number of lights it chooses among.
    fn light_count(&self) -> u32;
    /// As `sample`, with the pmf's parts where the sampler mixes a learned CDF with a fallback.
    fn choose(&self, ctx: &ShadingPoint, u: f32) -> Option<LightChoice> {
        self.sample(ctx, u).map(|(light, pmf)| LightChoice { light, pmf, parts: None })
    }
    /// `sample` for every number of `us` at one shading point, into `out` (as long): the same
    /// results, bit for bit; a sampler may share work between them.
    fn sample_many(&self, ctx: &ShadingPoint, us: &[f32], out: &mut [Option<(u32, f32)>]) {
        for (o, &u) in out.iter_mut().zip(us) {
            *o = self.sample(ctx, u);
        }
    }
    /// `choose` at each shading point of `ctxs` with its number of `us`, into `out` (all as long):
    /// the same results, bit for bit; a sampler may walk them together.
    fn choose_each(&self, ctxs: &[ShadingPoint], us: &[f32], out: &mut [Option<LightChoice>]) {
        for ((o, ctx), &u) in out.iter_mut().zip(ctxs).zip(us) {
            *o = self.choose(ctx, u);
        }
    }
    /// `choose` for every number of `us` (at most 64), as `sample_many` is to `sample`; a sampler
    /// that overrides `choose` overrides this too.
    fn choose_many(&self, ctx: &ShadingPoint, us: &[f32], out: &mut [Option<LightChoice>]) {
        let mut picks = [None; 64];
        let n = us.len().min(64);
        self.sample_many(ctx, &us[..n], &mut picks[..n]);
        for (o, p) in out.iter_mut().zip(&picks[..n]) {
            *o = p.map(|(light, pmf)| LightChoice { light, pmf, parts: None });
        }
    }
}

/// A light drawn by a sampler, with its pmf.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightChoice {
    pub light: u32,
    pub pmf: f32,
    /// The light's (p_fb, q) when a guided cell has learned something: what the cell's b
    /// statistics weigh each candidate b by. None for the classic samplers.
    pub parts: Option<(f32, f32)>,
}
