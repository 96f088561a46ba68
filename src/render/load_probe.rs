//! Load throughput on the device per access path (`shadowguide bench-loads`, glsl/bench/
//! load_probe.comp): a storage buffer at a per-lane index, the same through a buffer device
//! address, at an index (or an address) all lanes share, and a private array indexed at run time
//! against one read at compile-time indices, uniform and storage texel buffers, and 16-byte loads
//! (a storage `uvec4`, an RGBA32UI texel). What the traversal's data layout should be chosen by.

use anyhow::Result;

use super::engine::{ensure_validation_clean, GpuOptions};
use crate::rng::pcg_hash;
use crate::vk::{groups_for, Binding, Buffer, Pipeline, Profiler, TexelFormat, TexelView};

/// The probe's access paths: (shader, what it reads).
pub const LOAD_PATHS: [(&str, &str); 14] = [
    ("load_probe", "storage buffer binding, per-lane index"),
    ("load_probe.address", "buffer device address, per-lane index"),
    ("load_probe.texel", "uniform texel buffer R32UI, texelFetch, per-lane index"),
    ("load_probe.storage4", "storage buffer binding, uvec4 per-lane index (16 bytes)"),
    ("load_probe.texel4", "uniform texel buffer RGBA32UI, texelFetch (16 bytes)"),
    ("load_probe.storage_texel", "storage texel buffer R32UI, imageLoad, per-lane index"),
    ("load_probe.storage_texel4", "storage texel buffer RGBA32UI, imageLoad (16 bytes)"),
    ("load_probe.uniform", "uniform buffer, uvec4 per-lane index into 64 KiB (16 bytes)"),
    ("load_probe.shared", "workgroup shared memory, uvec4 per-lane index into 16 KiB, filled per group (16 bytes)"),
    ("load_probe.uniform_index", "storage buffer binding, one index for all lanes"),
    ("load_probe.uniform_address", "buffer device address, one address for all lanes"),
    ("load_probe.private_array", "private array uint[16], run-time index"),
    ("load_probe.registers", "the same 16 words at compile-time indices (select chain)"),
    ("load_probe.arithmetic", "no load: the index arithmetic alone"),
];

const LOCAL: u32 = 64;
const PRIVATE_WORDS: u32 = 16;
/// Quads the uniform-buffer and shared-memory rows index (`UNIFORM_QUADS`, `SHARED_QUADS`).
const UNIFORM_QUADS: u32 = 4096;
const SHARED_QUADS: u32 = 1024;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    data_address: [u32; 2],
    mask: u32,
    loads: u32,
    count: u32,
}

/// Bytes one load of `shader` reads.
pub fn load_bytes(shader: &str) -> u32 {
    if shader.ends_with('4') || shader.ends_with("uniform") || shader.ends_with("shared") {
        16
    } else {
        4
    }
}

/// One access path's speed.
#[derive(Clone, Debug)]
pub struct LoadRate {
    pub shader: &'static str,
    pub path: &'static str,
    /// GPU time of one dispatch (median), ms.
    pub ms: f64,
    pub loads_per_second: f64,
}

/// The data the probe reads: word i is a hash of i.
pub fn probe_data(words: u32) -> Vec<u32> {
    (0..words).map(pcg_hash).collect()
}

fn next_index(value: u32, k: u32) -> u32 {
    value.wrapping_add(k)
}

/// What invocation `i` of `shader` writes: the Rust twin of the probe's loop.
pub fn expected_sum(shader: &str, data: &[u32], i: u32, loads: u32) -> u32 {
    let mask = data.len() as u32 - 1;
    let quad = |q: u32| {
        let base = (q & (mask >> 2)) as usize * 4;
        data[base] ^ data[base + 1] ^ data[base + 2] ^ data[base + 3]
    };
    let words: Vec<u32> = (0..PRIVATE_WORDS).map(|k| data[((i + k) & mask) as usize]).collect();
    let (mut value, mut sum) = (i, 0u32);
    for k in 0..loads {
        value = match shader {
            "load_probe.private_array" | "load_probe.registers" => {
                words[(next_index(value, k) & (PRIVATE_WORDS - 1)) as usize]
            }
            "load_probe.uniform_index" | "load_probe.uniform_address" => {
                data[(k.wrapping_mul(0x9e37_79b9) & mask) as usize] ^ value
            }
            "load_probe.arithmetic" => next_index(value, k).wrapping_mul(0x9e37_79b9),
            "load_probe.storage4" | "load_probe.texel4" | "load_probe.storage_texel4" => quad(next_index(value, k)),
            "load_probe.uniform" => quad(next_index(value, k) & (UNIFORM_QUADS - 1)),
            "load_probe.shared" => quad(next_index(value, k) & (SHARED_QUADS - 1)),
            _ => data[(next_index(value, k) & mask) as usize],
        };
        sum = sum.wrapping_add(value);
    }
    sum
}

/// Runs every access path over `words` words (a power of two), `count` invocations of `loads`
/// loads each, `repeat` timed dispatches after a warm-up; returns the rates and each path's sums.
pub fn probe_loads(
    gpu: &GpuOptions,
    words: u32,
    count: u32,
    loads: u32,
    repeat: u32,
) -> Result<(String, Vec<LoadRate>, Vec<Vec<u32>>)> {
    let least = 4 * UNIFORM_QUADS;
    anyhow::ensure!(words.is_power_of_two() && words >= least, "the probe's data must be 2^n ≥ {least} words");
    let (ctx, shaders) = gpu.open()?;
    let data = Buffer::from_slice_for_image_loads(&ctx, "load probe data", &probe_data(words))?;
    let sums = Buffer::zeroed_array::<u32>(&ctx, "load probe sums", count as u64)?;
    let word_texels = TexelView::new(&ctx, &data, TexelFormat::R32Uint, "load probe words")?;
    let quad_texels = TexelView::new(&ctx, &data, TexelFormat::Rgba32Uint, "load probe quads")?;
    let push = Push { data_address: crate::layout::split_address(data.address()), mask: words - 1, loads, count };
    let mut profiler = Profiler::new(&ctx, 1)?;
    let (mut rates, mut all_sums) = (Vec::new(), Vec::new());
    for (shader, path) in LOAD_PATHS {
        // The same views, bound as uniform or as storage texel buffers.
        let storage = shader.contains("storage_texel");
        let texels = |v| if storage { Binding::StorageTexels(v) } else { Binding::Texels(v) };
        let bindings = [
            Binding::Buffer(&data),
            Binding::Buffer(&sums),
            texels(&word_texels),
            texels(&quad_texels),
            Binding::Uniform(&data),
        ];
        let slots = bindings.map(|b| b.slot());
        let pipeline =
            Pipeline::with_slots(&ctx, shader, shaders.get(shader)?, &slots, std::mem::size_of::<Push>() as u32)?;
        let set = pipeline.bind_slots(&bindings)?;
        let dispatch = |rec: &mut crate::vk::Recorder| {
            rec.begin_pass(shader);
            rec.dispatch(&pipeline, &set, &push, groups_for(count, LOCAL));
            rec.end_pass();
        };
        ctx.submit(dispatch)?;
        let mut times = Vec::new();
        for _ in 0..repeat.max(1) {
            ctx.submit_profiled(&mut profiler, dispatch)?;
            times.push(profiler.results()?.iter().map(|p| p.ms).sum::<f64>());
        }
        times.sort_by(f64::total_cmp);
        let ms = times[times.len() / 2];
        rates.push(LoadRate { shader, path, ms, loads_per_second: count as f64 * loads as f64 / (ms * 1e-3) });
        all_sums.push(sums.read(&ctx, count as usize)?);
    }
    ensure_validation_clean(&ctx)?;
    Ok((format!("{} ({})", ctx.info().name, ctx.info().type_name()), rates, all_sums))
}
