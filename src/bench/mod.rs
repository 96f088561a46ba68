//! Benchmarks: `bench-trace` (rays per second, GPU beside the CPU twin), `bench-throughput` (paths
//! per second of whole renders, per pass, and how they scale) and the fixed suite that `bench`
//! renders through `compare`; Blender Cycles as `bench-throughput`'s anchor.

pub mod cycles;
#[cfg(feature = "embree")]
pub mod embree;
pub mod suite;
pub mod throughput;
mod trace;

pub use trace::bench_trace;
