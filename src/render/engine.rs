//! One renderer over either backend: the Vulkan path tracer or its CPU twin, so that commands and
//! experiments do not care which one runs.

use std::path::PathBuf;

use anyhow::Result;

use super::cpu::render_cpu;
use super::gpu_scene::{GpuScene, SceneArrays};
use super::path_tracer::{PathTracer, PtImage, PtSettings, PtStats};
use crate::scene::{Camera, Scene};
use crate::vk::{Context, ContextOptions, DeviceInfo, ShaderLibrary};

/// How to open the Vulkan device and its shaders (`--device`, `--validate`, `--shader-dir`).
#[derive(Clone, Debug, Default)]
pub struct GpuOptions {
    /// `INDEX` or a case-insensitive substring of the device name; None: a GPU if there is one.
    pub device: Option<String>,
    /// `VK_LAYER_KHRONOS_validation` on (also when `SHADOWGUIDE_VALIDATE=1`); any message fails the run.
    pub validate: bool,
    /// Compile the GLSL in this directory at start-up instead of using the embedded SPIR-V.
    pub shader_dir: Option<PathBuf>,
}

impl GpuOptions {
    /// The device and the shaders these options name.
    pub fn open(&self) -> Result<(Context, ShaderLibrary)> {
        let ctx = Context::new(&ContextOptions::from_cli(self.validate, self.device.clone()))?;
        let shaders = ShaderLibrary::from_option(self.shader_dir.as_deref())?;
        Ok((ctx, shaders))
    }
}

/// Fails, saying how many, when the validation layer reported anything.
pub(super) fn ensure_validation_clean(ctx: &Context) -> Result<()> {
    let problems = ctx.validation().problems();
    anyhow::ensure!(problems == 0, "the Vulkan validation layer reported {problems} problem(s); see the log above");
    Ok(())
}

/// The Vulkan devices of this machine, with what `shadowguide devices` prints about each.
pub fn list_devices() -> Result<Vec<DeviceInfo>> {
    crate::vk::list_devices()
}

/// Where a render runs (`--backend`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// The wavefront path tracer on the Vulkan device.
    Gpu,
    /// Its twin on all CPU cores (the reference renderer).
    Cpu,
}

// One engine per process: the size of the GPU variant does not matter.
#[allow(clippy::large_enum_variant)]
pub enum Engine {
    Gpu { ctx: Context, tracer: PathTracer, scene: GpuScene },
    Cpu { arrays: SceneArrays },
}

impl Engine {
    /// The scene's arrays (BVH, lights and their samplers) on `backend`; refuses a scene without
    /// light to sample.
    pub fn open(scene: &Scene, backend: Backend, gpu: &GpuOptions) -> Result<Self> {
        let arrays = SceneArrays::build(scene)?;
        arrays.check_lights()?;
        match backend {
            Backend::Gpu => {
                let (ctx, shaders) = gpu.open()?;
                Engine::gpu(&ctx, &shaders, arrays)
            }
            Backend::Cpu => Ok(Engine::cpu(arrays)),
        }
    }

    pub fn gpu(ctx: &Context, shaders: &ShaderLibrary, arrays: SceneArrays) -> Result<Self> {
        Ok(Engine::Gpu {
            ctx: ctx.clone(),
            tracer: PathTracer::new(ctx, shaders)?,
            scene: GpuScene::upload_arrays(ctx, arrays)?,
        })
    }

    pub fn cpu(arrays: SceneArrays) -> Self {
        Engine::Cpu { arrays }
    }

    pub fn backend(&self) -> Backend {
        match self {
            Engine::Gpu { .. } => Backend::Gpu,
            Engine::Cpu { .. } => Backend::Cpu,
        }
    }

    pub fn arrays(&self) -> &SceneArrays {
        match self {
            Engine::Gpu { scene, .. } => scene,
            Engine::Cpu { arrays } => arrays,
        }
    }

    /// The device's name, or the CPU's thread count.
    pub fn device_name(&self) -> String {
        match self {
            Engine::Gpu { ctx, .. } => format!("{} ({})", ctx.info().name, ctx.info().type_name()),
            Engine::Cpu { .. } => format!("CPU twin, {} threads", rayon::current_num_threads()),
        }
    }

    /// Renders; per-pass GPU times in the stats when `profile` (GPU only).
    pub fn render(
        &self,
        camera: &Camera,
        settings: &PtSettings,
        profile: bool,
        progress: impl FnMut(u32, u32),
    ) -> Result<(PtImage, PtStats)> {
        let out = match self {
            Engine::Gpu { tracer, scene, .. } => tracer.render(scene, camera, settings, profile, progress)?,
            Engine::Cpu { arrays } => render_cpu(arrays, camera, settings, progress)?,
        };
        self.check_validation()?;
        Ok(out)
    }

    /// Validation-layer messages are errors for the user too.
    pub fn check_validation(&self) -> Result<()> {
        match self {
            Engine::Gpu { ctx, .. } => ensure_validation_clean(ctx),
            Engine::Cpu { .. } => Ok(()),
        }
    }
}
