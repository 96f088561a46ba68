//! Path space filtering (the talk's "partial CDF with path space filtering"; Binder, Fricke and
//! Keller, "Massively Parallel Path Space Filtering", arXiv 1902.05942): at the first vertex of a
//! path that is diffuse enough, what the path gathers beyond it — the vertex's outgoing radiance
//! divided by its albedo, so that texture detail stays in the pixel — goes into a hashed cell of
//! the same level-of-detail grid the guide uses (jittered descriptor, second hash as key, linear
//! probing); the pixel receives its radiance up to the vertex plus throughput × albedo × the
//! cell's mean. Consistent as the cells shrink, biased at any fixed size: off by default.
//!
//! Plain Rust here (the CPU twin, which gathers sequentially: its images do not depend on thread
//! timing); the GPU side is `glsl/render/psf.glsl` (the vertex, in `pt_shade`), `psf_gather.comp`
//! and `psf_resolve.comp`. Both use the guide's descriptor, hashes and table code.

use std::sync::atomic::{AtomicU32, Ordering};

use anyhow::{ensure, Result};
use glam::Vec3;

use crate::bsdf::Bsdf;
use crate::guide::{descriptor, hash, hash2, table, GridParams, GridVertex};
use crate::layout::{GpuPsfVertex, PSF_DIRECTION, PSF_ENABLED, PSF_JITTER, PSF_MIN_ALBEDO, PSF_NORMAL};

/// How the filter's cells are made (`--path-space-filter`, `--psf-*`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PsfSettings {
    /// Cells are about this many pixels across where the camera sees them (between half of it
    /// and all of it: the level of detail is a power of two).
    pub cell_pixels: f32,
    /// The normal's bucket (dominant axis and sign) in the descriptor: a corner's two walls do not
    /// share their light.
    pub normal: bool,
    /// The incident direction's bucket in the descriptor.
    pub direction: bool,
    /// Jitter the descriptor's position in the tangent plane by up to a cell, anew in every
    /// sample: cell boundaries become noise instead of blocks.
    pub jitter: bool,
    /// A vertex is diffuse enough to filter at from this glTF roughness on (Lambert always).
    pub min_roughness: f32,
    /// Linear-probing bound: a vertex that finds no slot within it keeps its own radiance.
    pub max_probe: u32,
    /// Finest cell edge as a fraction of the scene's bounding-box diagonal.
    pub finest_cell: f32,
}

impl Default for PsfSettings {
    fn default() -> Self {
        Self {
            cell_pixels: 4.0,
            normal: true,
            direction: false,
            jitter: true,
            min_roughness: 0.5,
            max_probe: 16,
            finest_cell: 1e-5,
        }
    }
}

impl PsfSettings {
    /// Refuses settings that cannot work, naming the option.
    pub fn check(&self) -> Result<()> {
        ensure!(
            self.cell_pixels > 0.0 && self.cell_pixels.is_finite(),
            "--psf-cell-pixels must be positive, not {}",
            self.cell_pixels
        );
        ensure!(
            (0.0..=1.0).contains(&self.min_roughness),
            "--psf-min-roughness must be in 0..=1, not {}",
            self.min_roughness
        );
        ensure!(self.max_probe >= 1, "the filter's probing bound must be at least 1");
        Ok(())
    }

    /// Slots for `paths` filter vertices per iteration: twice the most cells they can claim (one
    /// each), a power of two, so that the probes stay short even with cells of one pixel.
    pub fn table_size(&self, paths: u32) -> u32 {
        (2 * paths.max(512)).next_power_of_two()
    }

    /// The cells' geometry for a camera at `camera` with vertical field of view `yfov`, an image
    /// `height` pixels tall and a scene of bounding-box diagonal `scene_diagonal`.
    pub fn grid_params(&self, camera: Vec3, yfov: f32, height: u32, scene_diagonal: f32) -> GridParams {
        GridParams {
            jitter: self.jitter,
            use_normal: self.normal,
            use_direction: self.direction,
            use_layer: false,
            ..GridParams::new(camera, self.finest_cell * scene_diagonal.max(1e-6), yfov, height, self.cell_pixels)
        }
    }

    /// The GGX alpha from which on a vertex is filtered at (as `Bsdf::new` makes alpha).
    pub fn min_alpha(&self) -> f32 {
        self.min_roughness * self.min_roughness
    }

    /// The `PSF_*` flags of a render with these settings.
    pub fn gpu_flags(&self) -> u32 {
        PSF_ENABLED
            | if self.jitter { PSF_JITTER } else { 0 }
            | if self.normal { PSF_NORMAL } else { 0 }
            | if self.direction { PSF_DIRECTION } else { 0 }
    }
}

/// Whether a vertex with `bsdf` is diffuse enough to be a path's filter vertex: rough enough, and
/// not black (a black emitter's cell mates would receive its specular light over its albedo, 50×
/// over: the Cornell box's ceiling beside its light). Twin: `psf_filters_at`.
pub fn filters_at(bsdf: &Bsdf, min_alpha: f32) -> bool {
    (bsdf.lambert || bsdf.alpha >= min_alpha) && bsdf.base_color.max_element() >= PSF_MIN_ALBEDO
}

/// What a filter vertex divides its outgoing radiance by. Twin: `psf_albedo`.
pub fn albedo(bsdf: &Bsdf) -> Vec3 {
    bsdf.base_color.max(Vec3::splat(PSF_MIN_ALBEDO))
}

/// The record a path leaves at its filter vertex `v` (jittered by `u`), its radiance so far `pre`
/// and its throughput `beta` there; a key of 0 (no filtering) where the weight is not positive
/// and finite in every channel. Twin: `psf_vertex`.
pub fn vertex(params: &GridParams, v: &GridVertex, u: [f32; 2], pre: Vec3, beta: Vec3, albedo: Vec3) -> GpuPsfVertex {
    let weight = beta * albedo;
    let usable = weight.min_element() > 0.0 && weight.is_finite() && pre.is_finite();
    let d = descriptor(params, v, u);
    GpuPsfVertex {
        pre: pre.to_array(),
        hash: hash(&d),
        weight: weight.to_array(),
        key: if usable { hash2(&d) } else { 0 },
    }
}

/// What a path with final radiance `radiance` adds to its filter vertex's cell: its radiance
/// beyond the vertex over the vertex's weight. Twin: `psf_irradiance`.
pub fn irradiance(v: &GpuPsfVertex, radiance: Vec3) -> Vec3 {
    (radiance - Vec3::from_array(v.pre)) / Vec3::from_array(v.weight)
}

/// The filtered radiance of a path whose filter vertex's cell has mean irradiance `mean`.
pub fn filtered(v: &GpuPsfVertex, mean: Vec3) -> Vec3 {
    Vec3::from_array(v.pre) + Vec3::from_array(v.weight) * mean
}

/// How the filter fared in a render.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PsfStats {
    /// Cells claimed in the last iteration.
    pub cells: u64,
    /// Paths with a filter vertex, over all paths, in the last iteration.
    pub filtered_share: f64,
    /// Filter vertices (all iterations) whose cell found no slot: their paths kept their radiance.
    pub give_ups: u64,
    /// Float additions lost to contention (devices without float atomics; 0 on the CPU).
    pub float_give_ups: u64,
}

impl std::fmt::Display for PsfStats {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(
            f,
            "{} cells, {:.1}% of the paths filtered, {} vertices found no cell, {} float additions lost",
            self.cells,
            100.0 * self.filtered_share,
            self.give_ups,
            self.float_give_ups
        )
    }
}

/// The CPU twin's cells for one iteration: keys claimed as on the GPU (`guide::table`), sums of
/// irradiance and counts per slot.
pub struct PsfTable {
    keys: Vec<AtomicU32>,
    sums: Vec<[f32; 4]>,
    max_probe: u32,
    give_ups: u64,
    filtered: u64,
}

impl PsfTable {
    pub fn new(slots: u32, max_probe: u32) -> Self {
        Self {
            keys: (0..slots).map(|_| AtomicU32::new(0)).collect(),
            sums: vec![[0.0; 4]; slots as usize],
            max_probe,
            give_ups: 0,
            filtered: 0,
        }
    }

    /// Adds every path's irradiance to its filter vertex's cell (`radiance[i]` is path i's, whose
    /// record is `vertices[i]`), after emptying the cells of the last iteration. In path order:
    /// the sums do not depend on thread timing.
    pub fn gather(&mut self, vertices: &[GpuPsfVertex], radiance: &[Vec3]) {
        self.keys.iter().for_each(|k| k.store(0, Ordering::Relaxed));
        self.sums.iter_mut().for_each(|s| *s = [0.0; 4]);
        self.filtered = 0;
        for (v, &l) in vertices.iter().zip(radiance) {
            if v.key == 0 {
                continue;
            }
            self.filtered += 1;
            let Some(slot) = table::insert(&self.keys, v.hash, v.key, self.max_probe) else {
                self.give_ups += 1;
                continue;
            };
            let e = irradiance(v, l);
            let s = &mut self.sums[slot as usize];
            *s = [s[0] + e.x, s[1] + e.y, s[2] + e.z, s[3] + 1.0];
        }
    }

    /// Path `v`'s radiance after filtering: its cell's mean in place of its own irradiance, or
    /// `radiance` unchanged where it has no filter vertex or its cell no slot.
    pub fn resolve(&self, v: &GpuPsfVertex, radiance: Vec3) -> Vec3 {
        if v.key == 0 {
            return radiance;
        }
        let len = self.keys.len() as u32;
        let found = table::find_by(len, |s| self.keys[s].load(Ordering::Relaxed), v.hash, v.key, self.max_probe);
        match found {
            Some(slot) => {
                let s = self.sums[slot as usize];
                filtered(v, Vec3::new(s[0], s[1], s[2]) / s[3])
            }
            None => radiance,
        }
    }

    /// The filter's figures after the last `gather` of `paths` paths.
    pub fn stats(&self, paths: usize) -> PsfStats {
        PsfStats {
            cells: self.keys.iter().filter(|k| k.load(Ordering::Relaxed) != 0).count() as u64,
            filtered_share: self.filtered as f64 / paths.max(1) as f64,
            give_ups: self.give_ups,
            float_give_ups: 0,
        }
    }
}
