//! Path space filtering (the talk's "partial CDF with path space filtering"; Binder, Fricke and
//! Keller, "Massively Parallel Path Space Filtering", arXiv 1902.05942): at the first vertex of a
//! path that is diffuse enough, the light the path reflects there (per unit throughput) and the
//! vertex's albedo go into a hashed cell of the same level-of-detail grid the guide uses (jittered
//! descriptor, second hash as key, linear probing); the pixel receives its radiance up to the
//! vertex plus throughput × albedo × the cell's irradiance, Σ reflected / Σ albedo — the
//! albedo-weighted mean of its vertices' reflected light over their albedo, so that texture
//! detail stays in the pixel and a cell of camera hits hands out exactly the light it gathered.
//! Consistent as the cells shrink, biased at any fixed size: off by default.
//!
//! Plain Rust here (the CPU twin, which gathers sequentially: its images do not depend on thread
//! timing); the GPU side is `glsl/render/psf.glsl` (the vertex, in `pt_shade`), `psf_gather.comp`
//! and `psf_resolve.comp`. Both use the guide's descriptor, hashes and table code.

use std::sync::atomic::{AtomicU32, Ordering};

use anyhow::{ensure, Result};
use glam::Vec3;
use rayon::prelude::*;

use crate::bsdf::Bsdf;
use crate::guide::{descriptor, hash, hash2, table, GridParams, GridVertex};
use crate::layout::{GpuMaterial, GpuPsfVertex, PSF_DIRECTION, PSF_ENABLED, PSF_JITTER, PSF_MIN_ALBEDO, PSF_NORMAL};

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

/// Whether a vertex with `bsdf` is diffuse enough to be a path's filter vertex. Twin: `psf_filters_at`.
pub fn filters_at(bsdf: &Bsdf, min_alpha: f32) -> bool {
    bsdf.lambert || bsdf.alpha >= min_alpha
}

/// Whether every vertex of these materials is a filter vertex, so that every path filters at its
/// first vertex: the passes after it may leave the filter out (lavapipe runs every branch, and the
/// filter vertex cost its shade pass 15% per dispatch).
pub fn filters_at_every_material(materials: &[GpuMaterial], lambert_only: bool, settings: &PsfSettings) -> bool {
    materials.iter().all(|m| {
        let bsdf = Bsdf::new(Vec3::ONE, m.metallic, m.roughness, lambert_only);
        filters_at(&bsdf, settings.min_alpha())
    })
}

/// What weighs a filter vertex's share of its cell's light (at least `PSF_MIN_ALBEDO` per
/// channel, so that no cell's albedo sums to 0). Twin: `psf_albedo`.
pub fn albedo(bsdf: &Bsdf) -> Vec3 {
    bsdf.base_color.max(Vec3::splat(PSF_MIN_ALBEDO))
}

/// The record a path leaves at its filter vertex `v` (jittered by `u`): its radiance so far
/// `pre`, its throughput `beta` there and the vertex's albedo; a key of 0 (no filtering) where the
/// throughput is not positive and finite in every channel. Twin: `psf_vertex`.
pub fn vertex(params: &GridParams, v: &GridVertex, u: [f32; 2], pre: Vec3, beta: Vec3, albedo: Vec3) -> GpuPsfVertex {
    let usable = beta.min_element() > 0.0 && beta.is_finite() && pre.is_finite();
    let d = descriptor(params, v, u);
    GpuPsfVertex {
        pre: pre.to_array(),
        hash: hash(&d),
        beta: beta.to_array(),
        key: if usable { hash2(&d) } else { 0 },
        albedo: albedo.to_array(),
        _pad: 0,
    }
}

/// What a path with final radiance `radiance` adds to its filter vertex's cell: the light it
/// reflects there per unit throughput, (L − pre) / β. Twin: `psf_reflected`.
pub fn reflected(v: &GpuPsfVertex, radiance: Vec3) -> Vec3 {
    (radiance - Vec3::from_array(v.pre)) / Vec3::from_array(v.beta)
}

/// The filtered radiance of a path whose filter vertex's cell sums `reflected` light and albedo
/// over its vertices: pre + β · albedo · Σ reflected / Σ albedo. The cell's irradiance is the
/// albedo-weighted mean of its vertices' reflected light over their albedo, so a texture stays
/// sharp, a dark texel's specular light (large over its small albedo) weighs little, and a cell
/// of primary vertices hands out exactly the light it gathered. Twin: `psf_filtered`.
pub fn filtered(v: &GpuPsfVertex, reflected: Vec3, albedo: Vec3) -> Vec3 {
    let weight = Vec3::from_array(v.beta) * Vec3::from_array(v.albedo);
    Vec3::from_array(v.pre) + weight * (reflected / albedo)
}

/// How the filter fared in a render.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PsfStats {
    /// Cells claimed in the last iteration (on the GPU, in its last turn of the path pool).
    pub cells: u64,
    /// Paths with a filter vertex, over all paths, in the last iteration (likewise).
    pub filtered_share: f64,
    /// The paths those two count: every pixel's, or the last turn's where the GPU's pool took
    /// several.
    pub paths: u64,
    /// Filter vertices (all iterations) whose cell found no slot: their paths kept their radiance.
    pub give_ups: u64,
    /// Float additions lost to contention (devices without float atomics; 0 on the CPU).
    pub float_give_ups: u64,
}

impl std::fmt::Display for PsfStats {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(
            f,
            "{} cells, {:.1}% of the paths filtered (of the last {} paths), {} vertices found no cell, {} float \
             additions lost",
            self.cells,
            100.0 * self.filtered_share,
            self.paths,
            self.give_ups,
            self.float_give_ups
        )
    }
}

/// The CPU twin's cells for one iteration: keys claimed as on the GPU (`guide::table`); per slot
/// the sums of reflected light and count, and of albedo (as `PsfSums` on the GPU). The slots are
/// `PARTS` tables side by side, a vertex's chosen by its key: the parts gather in parallel, each
/// in path order, so the sums do not depend on thread timing. (The GPU's one table puts a cell
/// in another slot; its vertices and their sums are the same.)
pub struct PsfTable {
    keys: Vec<AtomicU32>,
    sums: Vec<[f32; 8]>,
    max_probe: u32,
    give_ups: u64,
    filtered: u64,
}

/// Tables the CPU twin's slots are split into (a power of two: `PsfSettings::table_size` is one
/// of at least 1024).
const PARTS: usize = 8;

impl PsfTable {
    pub fn new(slots: u32, max_probe: u32) -> Self {
        assert!((slots as usize).is_multiple_of(PARTS), "{slots} slots do not split into {PARTS} tables");
        Self {
            keys: (0..slots).map(|_| AtomicU32::new(0)).collect(),
            sums: vec![[0.0; 8]; slots as usize],
            max_probe,
            give_ups: 0,
            filtered: 0,
        }
    }

    fn part_len(&self) -> usize {
        self.keys.len() / PARTS
    }

    /// Adds every path's reflected light and albedo to its filter vertex's cell (`radiance[i]` is
    /// path i's, whose record is `vertices[i]`), after emptying the cells of the last iteration.
    pub fn gather(&mut self, vertices: &[GpuPsfVertex], radiance: &[Vec3]) {
        let (len, max_probe) = (self.part_len(), self.max_probe);
        let parts = self.keys.par_chunks(len).zip(self.sums.par_chunks_mut(len)).enumerate();
        let (filtered, give_ups) = parts
            .map(|(part, (keys, sums))| {
                keys.iter().for_each(|k| k.store(0, Ordering::Relaxed));
                sums.iter_mut().for_each(|s| *s = [0.0; 8]);
                let (mut filtered, mut give_ups) = (0u64, 0u64);
                for (v, &l) in vertices.iter().zip(radiance) {
                    if v.key == 0 || v.key as usize % PARTS != part {
                        continue;
                    }
                    filtered += 1;
                    let Some(slot) = table::insert(keys, v.hash, v.key, max_probe) else {
                        give_ups += 1;
                        continue;
                    };
                    let (r, a) = (reflected(v, l), v.albedo);
                    let s = &mut sums[slot as usize];
                    *s = [s[0] + r.x, s[1] + r.y, s[2] + r.z, s[3] + 1.0, s[4] + a[0], s[5] + a[1], s[6] + a[2], 0.0];
                }
                (filtered, give_ups)
            })
            .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
        self.filtered = filtered;
        self.give_ups += give_ups;
    }

    /// Path `v`'s radiance after filtering: its cell's light in place of its own, or
    /// `radiance` unchanged where it has no filter vertex or its cell no slot.
    pub fn resolve(&self, v: &GpuPsfVertex, radiance: Vec3) -> Vec3 {
        if v.key == 0 {
            return radiance;
        }
        let (len, base) = (self.part_len(), (v.key as usize % PARTS) * self.part_len());
        let key_at = |s: usize| self.keys[base + s].load(Ordering::Relaxed);
        match table::find_by(len as u32, key_at, v.hash, v.key, self.max_probe) {
            Some(slot) => {
                let s = self.sums[base + slot as usize];
                filtered(v, Vec3::new(s[0], s[1], s[2]), Vec3::new(s[4], s[5], s[6]))
            }
            None => radiance,
        }
    }

    /// The filter's figures after the last `gather` of `paths` paths.
    pub fn stats(&self, paths: usize) -> PsfStats {
        PsfStats {
            cells: self.keys.iter().filter(|k| k.load(Ordering::Relaxed) != 0).count() as u64,
            filtered_share: self.filtered as f64 / paths.max(1) as f64,
            paths: paths as u64,
            give_ups: self.give_ups,
            float_give_ups: 0,
        }
    }
}
