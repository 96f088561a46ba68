//! The wavefront path tracer on the GPU: per sample, `pt_camera`, then per vertex `pt_extend`
//! (closest hit), `pt_shade` (emission + MIS, NEE into shadow rays, BSDF sampling, roulette),
//! `pt_shadow` (any hit), and finally `pt_accumulate` (Σ L, Σ L² per pixel).

use anyhow::{ensure, Result};

use super::camera::camera_to_gpu;
use super::gpu_scene::GpuScene;
use crate::layout::*;
use crate::lights::SamplerKind;
use crate::scene::Camera;
use crate::vk::{
    groups_for, Buffer, Context, PassTime, Pipeline, Profiler, Recorder, ShaderLibrary,
};

const LOCAL: u32 = 64;
/// Samples per pixel per submission: keeps submissions short (watchdogs) and progress live.
const SAMPLES_PER_SUBMIT: u32 = 2;

/// Where camera rays go within their pixel (`--pixel-filter`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PixelFilter {
    /// Uniform over the pixel's square: a one-pixel box filter, as renderers compared with use.
    Box,
    /// Every ray through the pixel centre.
    Center,
    /// A tent of radius one pixel (smoother, slightly blurrier).
    Tent,
}

impl PixelFilter {
    pub fn gpu_id(self) -> u32 {
        match self {
            PixelFilter::Box => FILTER_BOX,
            PixelFilter::Center => FILTER_CENTER,
            PixelFilter::Tent => FILTER_TENT,
        }
    }
}

/// Everything a path-traced render is asked for.
#[derive(Clone, Copy, Debug)]
pub struct PtSettings {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub seed: u32,
    /// pbrt-v4's meaning: 1 is direct lighting only.
    pub max_depth: u32,
    /// Light samples (shadow rays) per vertex.
    pub shadow_rays: u32,
    pub sampler: SamplerKind,
    pub pixel_filter: PixelFilter,
    /// Every material as Lambert with its base colour (`--materials lambert`).
    pub lambert_only: bool,
}

impl PtSettings {
    pub fn check(&self) -> Result<()> {
        ensure!(
            self.width > 0 && self.height > 0,
            "the image must be at least 1×1 pixels"
        );
        ensure!(
            (self.width as u64) * (self.height as u64) <= 1 << 25,
            "{}×{} pixels is too many",
            self.width,
            self.height
        );
        ensure!(self.spp > 0, "--spp must be at least 1");
        ensure!(
            self.max_depth >= 1 && self.max_depth <= 64,
            "--max-depth must be in 1..=64"
        );
        ensure!(
            self.shadow_rays >= 1 && self.shadow_rays <= 64,
            "--shadow-rays must be in 1..=64"
        );
        Ok(())
    }
}

/// A rendered image with the variance of each pixel's mean (its squared error bar).
#[derive(Clone, Debug)]
pub struct PtImage {
    pub width: u32,
    pub height: u32,
    pub mean: Vec<[f32; 3]>,
    pub variance_of_mean: Vec<[f32; 3]>,
    pub spp: u32,
    /// Shadow rays traced in all.
    pub shadow_rays: f64,
}

impl PtImage {
    /// From per-pixel Σ L (w: count) and Σ L².
    pub fn from_sums(width: u32, height: u32, sum: &[[f32; 4]], sum2: &[[f32; 4]]) -> Self {
        let mut mean = Vec::with_capacity(sum.len());
        let mut var = Vec::with_capacity(sum.len());
        for (s, q) in sum.iter().zip(sum2) {
            let n = s[3].max(1.0);
            let m = [s[0] / n, s[1] / n, s[2] / n];
            let v = std::array::from_fn(|c| {
                if n > 1.0 {
                    ((q[c] / n - m[c] * m[c]) / (n - 1.0)).max(0.0)
                } else {
                    0.0
                }
            });
            mean.push(m);
            var.push(v);
        }
        let shadow_rays = sum2.iter().map(|q| q[3] as f64).sum();
        Self {
            width,
            height,
            mean,
            variance_of_mean: var,
            spp: sum.first().map_or(0, |s| s[3] as u32),
            shadow_rays,
        }
    }

    pub fn image(&self) -> super::Image {
        super::Image {
            width: self.width,
            height: self.height,
            rgb: self.mean.clone(),
        }
    }
}

/// What a render measured besides the image.
#[derive(Clone, Debug, Default)]
pub struct PtStats {
    pub seconds: f64,
    /// GPU time per pass of every submission, when profiled.
    pub passes: Vec<PassTime>,
}

pub struct PathTracer {
    ctx: Context,
    camera: Pipeline,
    extend: Pipeline,
    shade: Pipeline,
    shadow: Pipeline,
    accumulate: Pipeline,
}

impl PathTracer {
    pub fn new(ctx: &Context, shaders: &ShaderLibrary) -> Result<Self> {
        let push = std::mem::size_of::<PtPush>() as u32;
        let make = |name: &str| Pipeline::new(ctx, name, shaders.get(name)?, 6, push);
        Ok(Self {
            ctx: ctx.clone(),
            camera: make("pt_camera")?,
            extend: make("pt_extend")?,
            shade: make("pt_shade")?,
            shadow: make("pt_shadow")?,
            accumulate: make("pt_accumulate")?,
        })
    }

    /// Renders; `progress(done, total)` after each submission; per-pass GPU times when `profile`.
    pub fn render(
        &self,
        scene: &GpuScene,
        camera: &Camera,
        settings: &PtSettings,
        profile: bool,
        mut progress: impl FnMut(u32, u32),
    ) -> Result<(PtImage, PtStats)> {
        settings.check()?;
        let ctx = &self.ctx;
        let paths = settings.width * settings.height;
        let globals = GpuPtGlobals {
            scene: scene.refs,
            light_sampler: scene.sampler_refs(settings.sampler),
            camera: camera_to_gpu(camera, settings.width, settings.height),
            width: settings.width,
            height: settings.height,
            max_depth: settings.max_depth,
            shadow_rays: settings.shadow_rays,
            seed: settings.seed,
            pixel_filter: settings.pixel_filter.gpu_id(),
            flags: if settings.lambert_only {
                PT_LAMBERT_ONLY
            } else {
                0
            },
            path_count: paths,
            _pad: [0; 2],
        };
        let n = paths as u64;
        let g = Buffer::from_slice(ctx, "pt globals", &[globals])?;
        let path_buf =
            Buffer::zeroed(ctx, "paths", n * std::mem::size_of::<GpuPathState>() as u64)?;
        let hit_buf = Buffer::zeroed(ctx, "hits", n * 16)?;
        let shadow_buf = Buffer::zeroed(ctx, "shadow rays", n * settings.shadow_rays as u64 * 48)?;
        let sum = Buffer::zeroed(ctx, "radiance sum", n * 16)?;
        let sum2 = Buffer::zeroed(ctx, "radiance sum of squares", n * 16)?;
        let bufs = [&g, &path_buf, &hit_buf, &shadow_buf, &sum, &sum2];
        let sets = [
            &self.camera,
            &self.extend,
            &self.shade,
            &self.shadow,
            &self.accumulate,
        ]
        .map(|p| p.bind(&bufs))
        .into_iter()
        .collect::<Result<Vec<_>>>()?;
        let groups = groups_for(paths, LOCAL);
        let mut profiler = if profile {
            Some(Profiler::new(ctx, 512)?)
        } else {
            None
        };
        let mut stats = PtStats::default();
        let start = std::time::Instant::now();
        let mut done = 0;
        while done < settings.spp {
            let batch = SAMPLES_PER_SUBMIT.min(settings.spp - done);
            let record = |rec: &mut Recorder| {
                for sample in done..done + batch {
                    let mut pass = |name: &str, pipeline: &Pipeline, set: usize, depth: u32| {
                        rec.begin_pass(name);
                        let push = PtPush {
                            depth,
                            sample_index: sample,
                            _pad: [0; 2],
                        };
                        rec.dispatch(pipeline, &sets[set], &push, groups);
                        rec.end_pass();
                    };
                    pass("camera", &self.camera, 0, 0);
                    for depth in 0..=settings.max_depth {
                        pass("extend", &self.extend, 1, depth);
                        pass("shade", &self.shade, 2, depth);
                        if depth < settings.max_depth {
                            pass("shadow", &self.shadow, 3, depth);
                        }
                    }
                    pass("accumulate", &self.accumulate, 4, 0);
                }
            };
            match profiler.as_mut() {
                Some(p) => {
                    ctx.submit_profiled(p, record)?;
                    stats.passes.extend(p.results()?);
                }
                None => ctx.submit(record)?,
            }
            done += batch;
            progress(done, settings.spp);
        }
        stats.seconds = start.elapsed().as_secs_f64();
        let s: Vec<[f32; 4]> = sum.read(ctx, paths as usize)?;
        let s2: Vec<[f32; 4]> = sum2.read(ctx, paths as usize)?;
        Ok((
            PtImage::from_sums(settings.width, settings.height, &s, &s2),
            stats,
        ))
    }
}
