//! Lights and light samplers. Every sampler is one interface, in Rust here and in GLSL
//! (`glsl/lights/samplers.glsl`): `sample(ctx, u) -> (light, pmf)` and `pmf(ctx, light)`,
//! where `pmf` is what MIS needs when a BSDF-sampled ray hits an emitter.

mod bounds;
mod hierarchy;
mod list;
mod oracle;
mod point;
mod power;
mod sampler;
mod uniform;

pub use bounds::{importance, light_power, DirectionCone, LightBounds};
pub use hierarchy::HierarchySampler;
pub use list::gpu_lights;
pub use oracle::{OracleSampler, ORACLE_FLOOR, ORACLE_POINTS};
pub use point::{sample_light_point, LightPoint};
pub use power::PowerSampler;
pub use sampler::{LightChoice, LightSampler, ShadingPoint, ONE_MINUS_EPSILON};
pub use uniform::UniformSampler;

use crate::layout::{GpuLight, SAMPLER_HIERARCHY, SAMPLER_POWER, SAMPLER_UNIFORM};

/// Which light sampler NEE uses (`--sampler`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SamplerKind {
    /// Every light with probability 1/n.
    Uniform,
    /// In proportion to emitted power (alias table).
    Power,
    /// Light BVH with spatial and orientation bounds, traversed by importance (Conty & Kulla).
    Hierarchy,
    /// The talk's method: a learned partial CDF per hashed world-space cell over the lights that
    /// were seen unoccluded from it, mixed with uniform selection (probability b).
    Cdf,
    /// The partial CDF mixed with the light hierarchy (the talk's MIS of both); the default: it
    /// measured no worse than `hierarchy` at equal spp on every built-in scene, far better where
    /// lights are hidden.
    CdfHierarchy,
    /// The limit (CPU backend only, O(lights) per vertex): every light's contribution with shadow
    /// rays to four points of it, sampled in proportion (1% hierarchy floor keeps it unbiased).
    Oracle,
}

impl SamplerKind {
    /// Whether it learns partial CDFs in the hash grid.
    pub fn is_guided(self) -> bool {
        matches!(self, SamplerKind::Cdf | SamplerKind::CdfHierarchy)
    }

    /// The classic sampler behind it: itself, or a guided sampler's fallback.
    pub fn fallback(self) -> SamplerKind {
        match self {
            SamplerKind::Cdf => SamplerKind::Uniform,
            SamplerKind::CdfHierarchy | SamplerKind::Oracle => SamplerKind::Hierarchy,
            other => other,
        }
    }

    /// The `SAMPLER_*` constant of `layout.glsl` for the classic sampler behind it.
    pub fn gpu_id(self) -> u32 {
        match self.fallback() {
            SamplerKind::Power => SAMPLER_POWER,
            SamplerKind::Hierarchy => SAMPLER_HIERARCHY,
            _ => SAMPLER_UNIFORM,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            SamplerKind::Uniform => "uniform",
            SamplerKind::Power => "power",
            SamplerKind::Hierarchy => "hierarchy",
            SamplerKind::Cdf => "cdf",
            SamplerKind::CdfHierarchy => "cdf-hierarchy",
            SamplerKind::Oracle => "oracle",
        }
    }
}

/// The lights with every classic sampler built over them (cheap next to the BVH): the GPU gets
/// all their arrays, and a render picks one by kind.
pub struct LightSet {
    pub lights: Vec<GpuLight>,
    pub uniform: UniformSampler,
    pub power: PowerSampler,
    pub hierarchy: HierarchySampler,
}

impl LightSet {
    pub fn new(lights: Vec<GpuLight>) -> Self {
        let powers: Vec<f32> = lights.iter().map(light_power).collect();
        let bounds: Vec<LightBounds> = lights.iter().map(LightBounds::of).collect();
        Self {
            uniform: UniformSampler::new(lights.len() as u32),
            power: PowerSampler::new(&powers),
            hierarchy: HierarchySampler::new(&bounds),
            lights,
        }
    }

    /// The classic sampler `kind` (for a guided kind: its fallback).
    pub fn sampler(&self, kind: SamplerKind) -> &dyn LightSampler {
        match kind.fallback() {
            SamplerKind::Uniform => &self.uniform,
            SamplerKind::Power => &self.power,
            SamplerKind::Hierarchy => &self.hierarchy,
            _ => unreachable!("fallback() is a classic sampler"),
        }
    }
}
