//! The command line's value enums (what `--help` lists, with the explanations) and how each maps
//! onto the library's own types, which know nothing of clap.

use clap::ValueEnum;

use shadowguide::lights::SamplerKind;
use shadowguide::render::{Backend, PixelFilter, Survival};
use shadowguide::rng::SamplePattern;

/// Which light sampler NEE uses (`--sampler`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SamplerArg {
    /// Every light with probability 1/n.
    Uniform,
    /// In proportion to emitted power (alias table).
    Power,
    /// Light BVH with spatial and orientation bounds, traversed by importance (Conty & Kulla).
    Hierarchy,
    /// The talk's method: a learned partial CDF per hashed world-space cell over the lights that
    /// were seen unoccluded from it, mixed with uniform selection (probability b).
    Cdf,
    /// The partial CDF mixed with the light hierarchy (the talk's MIS of both); the default: at
    /// equal spp it measured no worse than `hierarchy` on every built-in scene (within 5% on the
    /// textured scene's two lights at direct light; README), far better where lights are hidden.
    CdfHierarchy,
    /// The limit (CPU backend only, O(lights) per vertex): every light's contribution with shadow
    /// rays to four points of it, sampled in proportion (1% hierarchy floor keeps it unbiased).
    Oracle,
}

impl From<SamplerArg> for SamplerKind {
    fn from(s: SamplerArg) -> Self {
        match s {
            SamplerArg::Uniform => SamplerKind::Uniform,
            SamplerArg::Power => SamplerKind::Power,
            SamplerArg::Hierarchy => SamplerKind::Hierarchy,
            SamplerArg::Cdf => SamplerKind::Cdf,
            SamplerArg::CdfHierarchy => SamplerKind::CdfHierarchy,
            SamplerArg::Oracle => SamplerKind::Oracle,
        }
    }
}

/// Where camera rays go within their pixel (`--pixel-filter`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PixelFilterArg {
    /// Uniform over the pixel's square: a one-pixel box filter, as renderers compared with use.
    Box,
    /// Every ray through the pixel centre.
    Center,
    /// A tent of radius one pixel (smoother, slightly blurrier).
    Tent,
}

impl From<PixelFilterArg> for PixelFilter {
    fn from(f: PixelFilterArg) -> Self {
        match f {
            PixelFilterArg::Box => PixelFilter::Box,
            PixelFilterArg::Center => PixelFilter::Center,
            PixelFilterArg::Tent => PixelFilter::Tent,
        }
    }
}

/// How the paths draw their numbers (`--sampler-pattern`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PatternArg {
    /// Owen-scrambled Sobol' (Burley 2020) in padded domains (pixel, light sample, BSDF sample,
    /// roulette): the first 2^k samples of each 2-D domain a (0, k, 2)-net.
    Sobol,
    /// A shuffled Kronecker sequence per dimension (stratified at powers of two only).
    Kronecker,
    /// Every number an independent hash.
    Independent,
    /// pbrt-v4's ZSobol: one Owen-scrambled Sobol' sequence over the image in Morton order, its
    /// index digits permuted per domain; each pixel's samples a net as Sobol's are, and
    /// neighbouring pixels' together (blue-noise error across pixels). Samples per pixel are
    /// rounded up to a power of two for its layout.
    Zsobol,
}

impl From<PatternArg> for SamplePattern {
    fn from(p: PatternArg) -> Self {
        match p {
            PatternArg::Sobol => SamplePattern::Sobol,
            PatternArg::Kronecker => SamplePattern::Kronecker,
            PatternArg::Independent => SamplePattern::Independent,
            PatternArg::Zsobol => SamplePattern::ZSobol,
        }
    }
}

/// Which dim paths go on past a bounce (`--roulette`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RouletteArg {
    /// Survive with the square root of the throughput's largest channel, as Cycles: 1.15–1.5×
    /// less error past direct light on the built-in scenes (16 and 64 spp) for 4–15% more time on
    /// the CPU twin
    Sqrt,
    /// Survive with the throughput's largest channel, as pbrt-v4 (raising a survivor's to 1)
    Linear,
}

impl From<RouletteArg> for Survival {
    fn from(r: RouletteArg) -> Self {
        match r {
            RouletteArg::Sqrt => Survival::Sqrt,
            RouletteArg::Linear => Survival::Linear,
        }
    }
}

/// Where a render runs (`--backend`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BackendArg {
    /// A hardware GPU if the device is one; on a CPU device (lavapipe), whichever of it and the
    /// CPU twin renders one sample of this scene faster (a line says which and why).
    Auto,
    /// The wavefront path tracer on the Vulkan device, whatever it is.
    Gpu,
    /// Its twin on all CPU cores (the reference renderer).
    Cpu,
}

impl BackendArg {
    /// The backend asked for, `None` for `auto`.
    pub fn fixed(self) -> Option<Backend> {
        match self {
            Self::Auto => None,
            Self::Gpu => Some(Backend::Gpu),
            Self::Cpu => Some(Backend::Cpu),
        }
    }
}
