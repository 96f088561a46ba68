//! Russian roulette: which paths go on past a bounce, and with what weight (twin:
//! `roulette_survival` and `roulette_plays` in glsl/render/shading.glsl). From the vertex `start`
//! on, a path whose throughput's largest channel β is below 1 survives with probability
//! `survival(β)` and is reweighted by its inverse.

use crate::layout::{PT_ROULETTE_LINEAR, PT_ROULETTE_START_SHIFT};

/// How likely a path with a dim throughput is to go on (`--roulette`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Survival {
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

/// Russian roulette: its survival rule and the first vertex whose continuation it may cut.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Roulette {
    pub survival: Survival,
    /// The first vertex after which roulette may end the path (1 is the camera ray's hit): 2
    /// (pbrt-v4's rule) lets every path reach its second vertex whatever its throughput, 3 (the
    /// default) its third.
    pub start: u32,
}

impl Default for Roulette {
    fn default() -> Self {
        Roulette { survival: Survival::default(), start: Self::DEFAULT_START }
    }
}

impl Roulette {
    /// Measured on the CPU twin against 2, relMSE over seeds 0–3 at 16 and 64 spp, `hierarchy`
    /// and `cdf-hierarchy`: 1.08–1.68× lower at equal samples on every built-in scene past direct
    /// light (Cornell box depth 3 1.14–1.18×, depth 5 1.17–1.20×; maze depth 4 1.16–1.23×;
    /// punctual depth 3 1.08–1.68×; street depth 3 1.19–1.36×; textured depth 3 1.10–1.13×), for
    /// 1–32% more time; (relMSE × time) of start 2 over start 3's 0.93–1.55×, median 1.05×.
    /// Starting at 4 gains less than it costs on the maze and the textured scene.
    pub const DEFAULT_START: u32 = 3;
    /// `start` must fit the flag bits above `PT_ROULETTE_START_SHIFT`.
    pub const MAX_START: u32 = 64;

    /// The probability that a path whose throughput's largest channel is `max_throughput` goes
    /// on (1 or more: no roulette).
    pub fn survival(self, max_throughput: f32) -> f32 {
        match self.survival {
            Survival::Sqrt => max_throughput.sqrt(),
            Survival::Linear => max_throughput,
        }
    }

    /// Whether roulette may cut the path at vertex `depth` (0 is the camera ray's hit).
    pub fn plays_at(self, depth: u32) -> bool {
        depth + 1 >= self.start
    }

    /// The rule's flag bits for the GPU.
    pub fn gpu_flags(self) -> u32 {
        let linear = match self.survival {
            Survival::Sqrt => 0,
            Survival::Linear => PT_ROULETTE_LINEAR,
        };
        linear | self.start << PT_ROULETTE_START_SHIFT
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_start_is_the_first_vertex_roulette_plays_at() {
        let r = |start| Roulette { start, ..Roulette::default() };
        assert!(!r(2).plays_at(0) && r(2).plays_at(1) && r(2).plays_at(5));
        assert!(r(1).plays_at(0));
        assert!(!r(4).plays_at(2) && r(4).plays_at(3));
    }

    #[test]
    fn the_start_survives_the_trip_through_the_flag_bits() {
        for start in [1, 2, 3, Roulette::MAX_START] {
            for survival in [Survival::Sqrt, Survival::Linear] {
                let flags = Roulette { survival, start }.gpu_flags();
                assert_eq!(flags >> PT_ROULETTE_START_SHIFT, start);
                assert_eq!(flags & PT_ROULETTE_LINEAR != 0, survival == Survival::Linear);
            }
        }
    }
}
