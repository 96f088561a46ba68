//! The one place that drives `vk` with scene, BVH and lights: uploads, passes, read-backs.

mod camera;
mod coplanar;
mod cpu;
mod engine;
pub mod gpu_scene;
pub mod load_probe;
mod path_tracer;
pub mod rays;
mod roulette;
mod tracer;

pub use crate::vk::DeviceInfo;
pub use camera::camera_to_gpu;
pub use cpu::{grid_for, learn_photons, render_cpu, render_cpu_with_grid};
pub use engine::{list_devices, Backend, Engine, GpuOptions};
pub use gpu_scene::{GpuScene, SceneArrays};
pub use path_tracer::{GuideBuffers, GuideStats, PathTracer, PixelFilter, PtImage, PtSettings, PtStats};
pub use roulette::{Roulette, Survival};
pub use tracer::{GpuTracer, TimedTrace};
