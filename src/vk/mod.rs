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

/// Held while a device is created and while a pipeline is compiled: Mesa's lavapipe (22.3 with
/// LLVM 15 here) corrupts the heap now and then when two devices of one process initialise LLVM
/// or compile at once (llvm/llvm-project#105547, Mesa issue 11797: a race in LLVM's pass
/// registry). Tests create a device per test on parallel threads, and one run in ten of a test
/// binary aborted ("malloc(): unaligned fastbin chunk detected", or a C++ exception through Rust).
/// A renderer holds one device, so the lock costs it nothing.
pub(crate) static DRIVER_INIT_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

pub use buffer::Buffer;
pub use commands::{groups_for, Recorder};
pub use context::{list_devices, validation_layer_installed, Context, ContextOptions, DeviceInfo, ValidationLog};
pub use pipeline::{Binding, DescriptorSet, Pipeline, Slot};
pub use profiler::Profiler;
pub use shaders::{ShaderLibrary, PROBE_FOLDER};
pub use texels::{TexelFormat, TexelView};
