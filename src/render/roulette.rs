//! Russian roulette: which paths go on past a bounce, and with what weight (twin:
//! `roulette_survival` in glsl/render/shading.glsl). From the second bounce on, a path whose
//! throughput's largest channel β is below 1 survives with probability `survival(β)` and is
//! reweighted by its inverse.

use crate::layout::PT_ROULETTE_LINEAR;

/// How likely a path with a dim throughput is to go on (`--roulette`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Roulette {
    /// √β, as Cycles (`path_state_continuation_probability`): gentler on dim paths, so fewer of
    /// the paths a bounce would still light are cut. Measured on the CPU twin against `linear`,
    /// relMSE (seeds 1–3, 16 spp): Cornell 1.17× lower at depth 3 and 1.25× at depth 5 (1.31× at
    /// 64 spp), the maze at depth 4 1.27–1.47×, textured 1.15×, punctual 1.2–2.2× (one seed of
    /// nine met a firefly), for 4–15% more time (README).
    #[default]
    Sqrt,
    /// β, as pbrt-v4: a survivor's throughput is raised to 1.
    Linear,
}

impl Roulette {
    /// The probability that a path whose throughput's largest channel is `max_throughput` goes
    /// on (1 or more: no roulette).
    pub fn survival(self, max_throughput: f32) -> f32 {
        match self {
            Roulette::Sqrt => max_throughput.sqrt(),
            Roulette::Linear => max_throughput,
        }
    }

    /// The rule's flag bits for the GPU.
    pub fn gpu_flags(self) -> u32 {
        match self {
            Roulette::Sqrt => 0,
            Roulette::Linear => PT_ROULETTE_LINEAR,
        }
    }
}
