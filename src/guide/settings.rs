//! How a guided render's grid is set up (`--guide-*`): one struct that yields the grid's geometry
//! (`GridParams`) for both twins and the `GUIDE_*` flags for the GPU. The measurements behind the
//! defaults are in docs/tuning.md.

use anyhow::{ensure, Result};
use glam::Vec3;

use super::descriptor::GridParams;
use crate::layout::{
    GUIDE_BSDF, GUIDE_DIRECTION, GUIDE_ENABLED, GUIDE_FINE_GLOSSY, GUIDE_JITTER, GUIDE_LAYER, GUIDE_LEARN,
    GUIDE_LEARN_B, GUIDE_NORMAL, GUIDE_Q_RMS, GUIDE_SPLIT, GUIDE_STEP_ASIDE,
};

/// Pixels across a cell where the camera sees it, by default: as many samples per cell per
/// iteration whatever the resolution (docs/tuning.md: 32 gains the maze 8.5% at 160×100 and
/// loses the street 6.5%, for 6–25% more twin time at 256²).
pub const CELL_PIXELS: f32 = 64.0;

/// The largest share of the image's shorter side a cell takes by default. On a small image
/// 64-pixel cells would span most of the view, one CDF for every wall the camera sees at a
/// distance: at 80×50 (16 spp, direct light, seeds 0–7) two thirds of the height (33 pixels) instead of 64
/// gained the maze 16%, the punctual scene 12%, the terrain 13%, the glossy hall 5% (its MAPE
/// 17%), the street's MAPE 5% (its relMSE +2%), and changed nothing on the textured scene and the
/// Cornell box; images of 96 pixels and more on each side keep 64-pixel cells.
pub const CELL_SHARE_OF_SIDE: f32 = 2.0 / 3.0;

/// The most photons an iteration emits (`--guide-photons`): 2^24, some seconds of the twin's time.
pub const MAX_PHOTONS: u32 = 1 << 24;

/// The hash grid of partial CDFs (`--sampler cdf`, `cdf-hierarchy`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuideSettings {
    /// Cells in the hash table.
    pub table_size: u32,
    /// Light references per cell (the k of the partial CDF).
    pub k: u32,
    /// Linear-probing bound: past it a lookup gives up (fallback sampling, counted).
    pub max_probe: u32,
    /// Fallback probability b (each cell's learned b goes below it only once the cell is
    /// confident, `confident_samples`).
    pub b: f32,
    /// The least b a confident cell may learn (`--guide-b-confident`).
    pub b_confident: f32,
    /// A cell whose entries have seen at least this many samples each on average is confident:
    /// its second-moment estimates are trusted down to `b_confident`.
    pub confident_samples: u32,
    /// Jitter descriptors on store and load (stochastic interpolation).
    pub jitter: bool,
    /// Quantized normal as part of the descriptor.
    pub normal: bool,
    /// Quantized incident direction as part of the descriptor.
    pub direction: bool,
    /// BSDF layer id (diffuse- or glossy-dominated) as part of the descriptor.
    pub layer: bool,
    /// Two checkerboard halves of the pixels learn separate cells and sample from each other's,
    /// so the paths keep their low-discrepancy numbers (off: one set of cells, independent numbers).
    pub split: bool,
    /// Every cell chooses its b among `guide::cdf::B_CANDIDATES` by estimated second moments.
    pub learn_b: bool,
    /// Once a build finds every cell choosing b = 1 by its statistics (with `learn_b`), the
    /// fallback renders the remaining samples alone: no lookups, no learning, no builds. A mixture
    /// of b = 1 samples exactly what the fallback does, so it changes the cost, not the samples,
    /// unless a cell would have chosen a mixture again later.
    pub step_aside: bool,
    /// Cells `NARROW_LOBE_LEVELS` levels finer, with the incident direction's bucket, at vertices
    /// whose BSDF is glossy with a narrow lobe (`guide::vertex_layer`).
    pub fine_glossy: bool,
    /// Cells are about this many pixels across where the camera sees them. None: the size the
    /// image calls for (`cell_pixels`).
    pub pixels_per_cell: Option<f32>,
    /// Finest cell edge as a fraction of the scene's bounding-box diagonal.
    pub finest_cell: f32,
    /// Learning iterations at the start, with `warmup_shadow_rays`; they count toward the spp
    /// budget. None: one, when there are at least two samples per pixel (the first iteration has
    /// no CDF to sample with: it is the one that learns most).
    pub warmup: Option<u32>,
    /// Throw the warm-up samples away instead of keeping them (both are unbiased).
    pub discard_warmup: bool,
    /// Shadow rays per vertex in the warm-up iterations (at least `--shadow-rays`, at most the
    /// scene's lights: see `PtSettings::for_scene`): more data for the first CDFs.
    pub warmup_shadow_rays: u32,
    /// q proportional to each entry's root mean squared contribution instead of its mean.
    pub q_rms: bool,
    /// Cells learn f · cos · L / p(x) (the BSDF included) instead of cos · L / p(x).
    pub bsdf: bool,
    /// Photons per learning iteration (`guide::photons`): emitted from the lights by power and
    /// traced to their first hits, whose cells learn each photon's light as a visible NEE sample
    /// of that point. 0: off.
    pub photons: u32,
}

impl Default for GuideSettings {
    fn default() -> Self {
        Self {
            // Holds the 10^3–10^4 cells a 320×200 … 1080p view uses; the build pass visits every
            // slot each iteration, so a bigger table costs time on every scene.
            table_size: 1 << 16,
            // The street's cells see more than 64 lights (16 spp, seeds 0–1: 0.116 at 64, 0.074 at
            // 128, 0.068 at 256; every other scene equal); 128 costs 32 MiB per entry buffer, and
            // a crowded cell's q is a binary search (its built lights ascend).
            k: 128,
            max_probe: 16,
            b: 0.2,
            // Below 0.2 the b statistics of a cell with few samples per light choose too small a
            // b too often (16 spp, 160×100, seeds 0–3, floor 0.05 for every cell: the maze's
            // direct light −31%, the street +12%, the glossy hall +48%). Trusted only where each
            // entry has seen 64 samples on average, 0.05 takes the maze's direct light 4.48e-3 →
            // 3.60e-3 and its depth 5 2.25e-2 → 2.04e-2; every other built-in scene within
            // ±1.5% (32: the punctual scene +7%).
            b_confident: 0.05,
            confident_samples: 64,
            // Off: it cost the maze 20% and gained nothing elsewhere (it moves the pmf, never the
            // estimate, so there are no cell artefacts to hide).
            jitter: false,
            // On: the two sides of a wall see different lights (16 spp, seeds 0–3: punctual
            // 5.78e-2 → 4.70e-2, street 0.160 → 0.123, maze8 −2%, the rest within 1%).
            normal: true,
            direction: false,
            layer: false,
            split: true,
            learn_b: true,
            step_aside: true,
            // The glossy hall's direct light (160×100, seeds 0–2): 16 spp 0.399 → 0.226, 64 spp
            // 0.0906 → 0.0416 (finer cells split by direction); no other scene has such vertices (street and the rest within 0.2%).
            fine_glossy: true,
            pixels_per_cell: None,
            finest_cell: 1e-4,
            warmup: None,
            discard_warmup: false,
            warmup_shadow_rays: 16,
            // 16 spp, seeds 0–3, mean → rms: maze direct 6.05e-3 → 5.61e-3, 8 paths of length 4
            // 9.46e-2 → 9.24e-2, punctual and street −1%, textured and Cornell equal.
            q_rms: true,
            // 16 spp, seeds 0–1: street direct 7.42e-2 → 6.33e-2, the glossy hall direct
            // (160×100) 0.750 → 0.535 (hierarchy 0.611), every other scene within 0.5%.
            bsdf: true,
            // Off: measured more error on every built-in scene (README, "photons").
            photons: 0,
        }
    }
}

impl GuideSettings {
    /// Refuses settings that would bias the image or cannot be allocated, naming the option.
    pub fn check(&self) -> Result<()> {
        ensure!(
            self.warmup_shadow_rays >= 1 && self.warmup_shadow_rays <= 64,
            "--guide-warmup-shadow-rays must be in 1..=64"
        );
        ensure!(
            self.b > 0.0 && self.b <= 1.0,
            "--guide-b must be in (0, 1]: with b = 0 a light the cell never saw could not be sampled (bias)"
        );
        ensure!(
            self.b_confident > 0.0 && self.b_confident <= self.b,
            "--guide-b-confident must be in (0, --guide-b]: it is the least b a cell that has seen enough may learn"
        );
        ensure!(self.confident_samples <= 1 << 20, "--guide-confident-samples must be at most 2^20");
        ensure!(self.k >= 1 && self.k <= 256, "--guide-k must be in 1..=256");
        ensure!(
            self.table_size >= 1 && (self.table_size as u64) * (self.k as u64) <= 1 << 28,
            "--guide-table-size × --guide-k is too large"
        );
        ensure!(self.max_probe >= 1, "--guide-probe must be at least 1");
        ensure!(self.photons <= MAX_PHOTONS, "--guide-photons must be at most 2^24 per iteration");
        ensure!(
            self.pixels_per_cell.is_none_or(|p| p > 0.0 && p.is_finite()) && self.finest_cell > 0.0,
            "cell sizes must be positive"
        );
        Ok(())
    }

    /// How many pixels across a cell is where the camera sees it, in an image of `width` ×
    /// `height` pixels: `pixels_per_cell` where given, else `CELL_PIXELS`, or `CELL_SHARE_OF_SIDE`
    /// of the shorter side where that is less.
    pub fn cell_pixels(&self, width: u32, height: u32) -> f32 {
        self.pixels_per_cell.unwrap_or(CELL_PIXELS.min(CELL_SHARE_OF_SIDE * width.min(height) as f32))
    }

    /// The grid geometry: the finest cell a fraction of the scene's diagonal, cells
    /// `cell_pixels` pixels across where a camera at `camera` with vertical field of view
    /// `yfov` sees them in an image of `width` × `height` pixels, and the descriptor parts asked for.
    pub fn grid_params(&self, camera: Vec3, yfov: f32, (width, height): (u32, u32), scene_diagonal: f32) -> GridParams {
        GridParams {
            jitter: self.jitter,
            use_normal: self.normal,
            use_direction: self.direction,
            use_layer: self.layer,
            ..GridParams::new(
                camera,
                self.finest_cell * scene_diagonal.max(1e-6),
                yfov,
                height,
                self.cell_pixels(width, height),
            )
        }
    }

    /// The `GUIDE_*` flags of a guided render with these settings.
    pub fn gpu_flags(&self) -> u32 {
        GUIDE_ENABLED
            | GUIDE_LEARN
            | if self.jitter { GUIDE_JITTER } else { 0 }
            | if self.normal { GUIDE_NORMAL } else { 0 }
            | if self.direction { GUIDE_DIRECTION } else { 0 }
            | if self.layer { GUIDE_LAYER } else { 0 }
            | if self.split { GUIDE_SPLIT } else { 0 }
            | if self.learn_b { GUIDE_LEARN_B } else { 0 }
            | if self.q_rms { GUIDE_Q_RMS } else { 0 }
            | if self.bsdf { GUIDE_BSDF } else { 0 }
            | if self.step_aside { GUIDE_STEP_ASIDE } else { 0 }
            | if self.fine_glossy { GUIDE_FINE_GLOSSY } else { 0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// By default a cell is 64 pixels across, but at most two thirds of the image's shorter side;
    /// a size asked for is kept whatever the image, and the grid's levels follow the size used.
    #[test]
    fn cells_are_64_pixels_across_but_at_most_two_thirds_of_the_shorter_side() {
        let default = GuideSettings::default();
        assert_eq!(default.cell_pixels(512, 512), 64.0);
        assert_eq!(default.cell_pixels(160, 96), 64.0);
        assert!(default.cell_pixels(160, 95) < 64.0 && default.cell_pixels(95, 160) < 64.0);
        assert!((default.cell_pixels(80, 50) - 100.0 / 3.0).abs() < 1e-4);
        assert_eq!(default.cell_pixels(50, 80), default.cell_pixels(80, 50));
        let asked = GuideSettings { pixels_per_cell: Some(12.0), ..default };
        assert_eq!((asked.cell_pixels(80, 50), asked.cell_pixels(1000, 1000)), (12.0, 12.0));
        let at = |s: &GuideSettings, size| s.grid_params(Vec3::ZERO, 0.8, size, 10.0);
        let capped = GuideSettings { pixels_per_cell: Some(default.cell_pixels(80, 50)), ..default };
        assert_eq!(at(&default, (80, 50)), at(&capped, (80, 50)));
        let sixty_four = GuideSettings { pixels_per_cell: Some(64.0), ..default };
        assert_eq!(at(&default, (320, 200)), at(&sixty_four, (320, 200)));
        assert!(at(&default, (80, 50)).lod_factor2 < at(&sixty_four, (80, 50)).lod_factor2);
    }
}
