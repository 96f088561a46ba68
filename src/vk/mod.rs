//! The thin Vulkan layer (ash): it knows buffers, pipelines, submissions and timers, and no
//! renderer.

mod buffer;
mod commands;
mod context;
mod pipeline;
mod profiler;
mod shaders;
mod texels;
/// `// variant NAME: MACRO…` lines in a shader: extra compilations with macros defined (also read
/// by build.rs).
mod variants;

pub use buffer::Buffer;
pub use commands::{groups_for, Recorder};
pub use context::{list_devices, validation_layer_installed, Context, ContextOptions, DeviceInfo, ValidationLog};
pub use pipeline::{Binding, DescriptorSet, Pipeline, Slot};
pub use profiler::Profiler;
pub use shaders::{ShaderLibrary, PROBE_FOLDER};
pub use texels::{TexelFormat, TexelView};
