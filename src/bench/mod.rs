//! Benchmarks: `bench-trace` (rays per second, GPU beside the CPU twin) and the fixed suite that
//! `bench` renders through `compare`.

#[cfg(feature = "embree")]
pub mod embree;
pub mod suite;
mod trace;

pub use trace::bench_trace;
