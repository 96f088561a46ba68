//! The first picture: direct light with one shadow ray per sample (`direct.comp`). The path tracer
//! with many-light samplers replaces it in a later pass set.

use anyhow::{ensure, Result};

use super::gpu_scene::GpuScene;
use crate::layout::{DirectPush, GpuCamera};
use crate::scene::Camera;
use crate::vk::{groups_for, Buffer, Context, Pipeline, ShaderLibrary};

const LOCAL: u32 = 64;
/// Samples per pixel per submission: keeps each submission short (GPU watchdogs, progress).
const SAMPLES_PER_SUBMIT: u32 = 4;

/// What to render: film size, samples per pixel, seed.
#[derive(Clone, Copy, Debug)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub seed: u32,
}

/// A linear RGB image, row-major from the top-left.
#[derive(Clone, Debug)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<[f32; 3]>,
}

/// The camera as the shaders take it, for a `width × height` film.
pub fn camera_to_gpu(camera: &Camera, width: u32, height: u32) -> GpuCamera {
    let m = camera.camera_to_world;
    let tan = (camera.yfov * 0.5).tan();
    let aspect = width as f32 / height as f32;
    let right = m.x_axis.truncate().normalize() * tan * aspect;
    let up = m.y_axis.truncate().normalize() * tan;
    let forward = -m.z_axis.truncate().normalize();
    let o = camera.position();
    GpuCamera {
        origin: [o.x, o.y, o.z, 0.0],
        right: right.extend(0.0).to_array(),
        up: up.extend(0.0).to_array(),
        forward: forward.extend(0.0).to_array(),
    }
}

pub struct DirectRenderer {
    ctx: Context,
    pipeline: Pipeline,
}

impl DirectRenderer {
    pub fn new(ctx: &Context, shaders: &ShaderLibrary) -> Result<Self> {
        let push = std::mem::size_of::<DirectPush>() as u32;
        let pipeline = Pipeline::new(ctx, "direct", shaders.get("direct")?, 2, push)?;
        Ok(Self {
            ctx: ctx.clone(),
            pipeline,
        })
    }

    /// Renders `spp` samples per pixel; `progress(done, total)` after every submission.
    pub fn render(
        &self,
        scene: &GpuScene,
        camera: &Camera,
        settings: RenderSettings,
        mut progress: impl FnMut(u32, u32),
    ) -> Result<Image> {
        let RenderSettings {
            width,
            height,
            spp,
            seed,
        } = settings;
        ensure!(
            width > 0 && height > 0,
            "the image must be at least 1×1 pixels"
        );
        ensure!(spp > 0, "--spp must be at least 1");
        let pixels = width.checked_mul(height).filter(|p| *p <= 1 << 26);
        let pixels =
            pixels.ok_or_else(|| anyhow::anyhow!("{width}×{height} pixels is too many"))?;
        let cam = Buffer::from_slice(&self.ctx, "camera", &[camera_to_gpu(camera, width, height)])?;
        let radiance = Buffer::zeroed(&self.ctx, "radiance", pixels as u64 * 16)?;
        let set = self.pipeline.bind(&[&cam, &radiance])?;
        let mut done = 0;
        while done < spp {
            let batch = SAMPLES_PER_SUBMIT.min(spp - done);
            let push = DirectPush {
                scene: scene.refs,
                width,
                height,
                light_count: scene.light_count,
                sample_index: done,
                seed,
                samples: batch,
                _pad: [0; 2],
            };
            self.ctx.submit(|rec| {
                rec.begin_pass("direct");
                rec.dispatch(&self.pipeline, &set, &push, groups_for(pixels, LOCAL));
                rec.end_pass();
            })?;
            done += batch;
            progress(done, spp);
        }
        let sums: Vec<[f32; 4]> = radiance.read(&self.ctx, pixels as usize)?;
        let rgb = sums
            .iter()
            .map(|s| {
                let n = s[3].max(1.0);
                [s[0] / n, s[1] / n, s[2] / n]
            })
            .collect();
        Ok(Image { width, height, rgb })
    }
}
