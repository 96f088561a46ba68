//! Lights and light samplers. Every sampler is one interface, in Rust here and in GLSL
//! (`glsl/include/light_samplers.glsl`): `sample(ctx, u) -> (light, pmf)` and `pmf(ctx, light)`,
//! where `pmf` is what MIS needs when a BSDF-sampled ray hits an emitter.

mod bounds;
mod hierarchy;
mod list;
mod power;
mod sampler;
mod uniform;

pub use bounds::{importance, light_power, DirectionCone, LightBounds};
pub use hierarchy::HierarchySampler;
pub use list::gpu_lights;
pub use power::PowerSampler;
pub use sampler::{LightSampler, ShadingPoint, ONE_MINUS_EPSILON};
pub use uniform::UniformSampler;
