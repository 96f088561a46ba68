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

/// Held while a device is created and while a pipeline is compiled: LLVM's pass registry races
/// when two lavapipe devices of one process initialise LLVM or compile at once
/// (llvm/llvm-project#105547, Mesa issue 11797). A renderer holds one device, so it costs
/// nothing; the tests, which create a device per test on parallel threads, also run one GPU test
/// at a time (tests/common: with this lock alone a heap corruption inside lavapipe still aborted
/// one run in twelve of tests/path_tracer.rs).
pub(crate) static DRIVER_INIT_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

pub use buffer::Buffer;
pub use commands::{groups_for, Recorder, MAX_GROUPS_X};
pub use context::{
    list_devices, validation_layer_installed, Context, ContextOptions, DeviceInfo, ValidationLog,
    MIN_STORAGE_BUFFERS_PER_STAGE,
};
pub use pipeline::{Binding, DescriptorSet, Pipeline, Slot};
pub use profiler::Profiler;
pub use shaders::{ShaderLibrary, PROBE_FOLDER};
pub use texels::{TexelFormat, TexelView};
