//! The one place that drives `vk` with scene, BVH and lights: uploads, passes, read-backs.

mod direct;
pub mod gpu_scene;
pub mod image_io;
mod path_tracer;
pub mod rays;
mod tracer;

pub use direct::{camera_to_gpu, DirectRenderer, Image, RenderSettings};
pub use gpu_scene::GpuScene;
pub use path_tracer::{PathTracer, PixelFilter, PtImage, PtSettings, PtStats};
pub use tracer::GpuTracer;
