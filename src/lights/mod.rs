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
pub mod spherical;
pub mod spherical_rectangle;
mod uniform;

pub use bounds::{importance, importance4, light_power, Cluster, Cluster4, DirectionCone, LightBounds, SpotRamp};
pub use hierarchy::HierarchySampler;
pub use list::gpu_lights;
pub use oracle::{OracleSampler, ORACLE_FLOOR, ORACLE_POINTS};
pub use point::{area_light_point, sample_light_point, triangle_point_pdf, uniform_triangle, LightPoint};
pub use power::PowerSampler;
pub use sampler::{LightChoice, LightSampler, ShadingPoint, ONE_MINUS_EPSILON};
pub use uniform::UniformSampler;

use crate::layout::{GpuLight, SAMPLER_HIERARCHY, SAMPLER_POWER, SAMPLER_UNIFORM};

/// Which light sampler NEE uses (`--sampler`; the command line explains each).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SamplerKind {
    /// 1/n for every light (`UniformSampler`).
    Uniform,
    /// By emitted power, through an alias table (`PowerSampler`).
    Power,
    /// Down the light BVH by importance (`HierarchySampler`).
    Hierarchy,
    /// A guided cell's partial CDF mixed with `Uniform` (`guide::Mixture`).
    Cdf,
    /// A guided cell's partial CDF mixed with `Hierarchy`.
    CdfHierarchy,
    /// Every light's visible contribution at the vertex (`OracleSampler`); CPU only.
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

    /// Whether a systematic set of numbers (first + k/K) stratifies its light choices: every
    /// sampler but the alias table maps [0, 1) onto the lights in consecutive spans of their pmf;
    /// the alias table's coin is a number's fraction within its bucket, which a step of k/K over
    /// a multiple of K buckets leaves the same for all K (the terrain's 64 lights at K = 4: twice
    /// the error). Twin: pt_shade's `systematic_choices`.
    pub fn stratifies_systematic_numbers(self) -> bool {
        self.fallback() != SamplerKind::Power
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
