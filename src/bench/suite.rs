//! The fixed benchmark suite of `bench`: which scenes, samplers and sample counts, and the render
//! settings they share. Data, so that a new row is one line here.

use crate::guide::GuideSettings;
use crate::lights::SamplerKind;
use crate::render::{PixelFilter, PtSettings};

/// One scene of the suite: a built-in scene's name, rendered with every sampler at every spp.
pub struct SuiteScene {
    pub name: &'static str,
    pub samplers: &'static [SamplerKind],
    pub spps: &'static [u32],
}

const SAMPLERS: &[SamplerKind] =
    &[SamplerKind::Uniform, SamplerKind::Power, SamplerKind::Hierarchy, SamplerKind::Cdf, SamplerKind::CdfHierarchy];

/// Many lights, almost all hidden (maze), and many lights of very different power (street).
pub const SUITE: &[SuiteScene] = &[
    SuiteScene { name: "maze", samplers: SAMPLERS, spps: &[16, 64] },
    SuiteScene { name: "street", samplers: SAMPLERS, spps: &[16, 64] },
];

/// The sampler the reference images are rendered with.
pub const REFERENCE_SAMPLER: SamplerKind = SamplerKind::Hierarchy;

/// Direct light, one shadow ray per vertex, a box filter, the glTF materials: the settings every
/// row shares (`compare` sets the sampler and spp per row).
pub fn base_settings(width: u32, height: u32) -> PtSettings {
    PtSettings {
        width,
        height,
        spp: 1,
        seed: 1,
        max_depth: 1,
        shadow_rays: 1,
        sampler: SamplerKind::Hierarchy,
        pixel_filter: PixelFilter::Box,
        pattern: Default::default(),
        solid_angle_lights: false,
        roulette: Default::default(),
        lambert_only: false,
        guide: GuideSettings::default(),
        psf: None,
    }
}
