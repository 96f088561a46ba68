//! The paths' random numbers: the GLSL stream (rng_probe.comp) and its Rust twin (src/rng.rs) draw
//! the same numbers bit for bit, for every dimension (the 64 Kronecker ones and the hashed ones past
//! them), the side and per-pixel numbers, with and without independent sampling.

mod common;

use shadowguide::rng::{pcg_hash, PathRng};
use shadowguide::vk::{groups_for, Buffer};

const DIMS: usize = 72;
const WORDS: usize = DIMS + 2 * (DIMS / 8);

#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct RngQuery {
    pixel: u32,
    sample_index: u32,
    seed: u32,
    independent: u32,
}

/// What rng_probe.comp writes for `q`, drawn by the Rust twin.
fn cpu_stream(q: &RngQuery) -> Vec<u32> {
    let mut rng = PathRng::new(q.pixel, q.sample_index, q.seed).independent(q.independent != 0);
    let mut out = Vec::with_capacity(WORDS);
    for d in 0..DIMS as u32 {
        if d % 8 == 0 {
            out.push(rng.side_f32(d / 8).to_bits());
            out.push(rng.pixel_f32(d / 8).to_bits());
        }
        out.push(rng.next_f32().to_bits());
    }
    out
}

#[test]
fn glsl_and_rust_paths_draw_the_same_numbers() {
    let ctx = common::gpu();
    let pipeline = common::probe_pipeline(&ctx, "rng_probe", 2, 4);
    // Pixels and samples over their whole range, including the first samples and large indices.
    let queries: Vec<RngQuery> = (0..20_000u32)
        .map(|i| RngQuery {
            pixel: if i % 3 == 0 { i } else { pcg_hash(i) % (1 << 25) },
            sample_index: if i % 5 == 0 { i % 7 } else { pcg_hash(i ^ 0xabc) % 100_000 },
            seed: pcg_hash(i / 1000) % 16,
            independent: i % 2,
        })
        .collect();
    let q = Buffer::from_slice(&ctx, "rng queries", &queries).unwrap();
    let out = Buffer::zeroed(&ctx, "rng out", (queries.len() * WORDS * 4) as u64).unwrap();
    let set = pipeline.bind(&[&q, &out]).unwrap();
    let count = queries.len() as u32;
    ctx.submit(|rec| rec.dispatch(&pipeline, &set, &count, groups_for(count, 64))).unwrap();
    let gpu: Vec<u32> = out.read(&ctx, queries.len() * WORDS).unwrap();
    let mut differing = 0;
    for (i, q) in queries.iter().enumerate() {
        let cpu = cpu_stream(q);
        let got = &gpu[i * WORDS..(i + 1) * WORDS];
        if got != cpu.as_slice() {
            let at = (0..WORDS).find(|&w| got[w] != cpu[w]).unwrap();
            if differing < 5 {
                eprintln!("{q:?}: word {at}: GPU {} CPU {}", f32::from_bits(got[at]), f32::from_bits(cpu[at]));
            }
            differing += 1;
        }
        // Every number is a 24-bit fraction in [0, 1).
        assert!(cpu.iter().all(|&b| (0.0..1.0).contains(&f32::from_bits(b))));
    }
    assert_eq!(differing, 0, "{differing} of {} streams differ between GLSL and Rust", queries.len());
    common::assert_validation_clean(&ctx);
}
