//! The paths' random numbers: the GLSL stream (rng_probe.comp) and its Rust twin (src/rng.rs) draw
//! the same numbers bit for bit, for every kind of domain and pattern (Sobol', Kronecker with its
//! 64 constant dimensions and the hashed ones past them, independent), the side and per-pixel
//! numbers and the warm-up's systematic light numbers; and the Sobol' pattern stratifies as a
//! (0, k, 2)-net should.

mod common;

use shadowguide::rng::{
    morton2, pcg_hash, permuted_digit, sobol, sobol_by_bits, systematic_light_number, zsobol_index, PathRng,
    SamplePattern, ZSobolLayout,
};
use shadowguide::vk::{groups_for, Buffer};

const ROUNDS: u32 = 8;
const WORDS: usize = 12 * ROUNDS as usize;
/// In the order of RNG_* in common.glsl.
const PATTERNS: [SamplePattern; 4] =
    [SamplePattern::Kronecker, SamplePattern::Sobol, SamplePattern::Independent, SamplePattern::ZSobol];

#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct RngQuery {
    pixel: u32,
    sample_index: u32,
    seed: u32,
    pattern: u32,
    /// ZSobol: the pixel's position and the image's layout.
    x: u32,
    y: u32,
    zsobol: [u32; 2],
}

/// What rng_probe.comp writes for `q`, drawn by the Rust twin.
fn cpu_stream(q: &RngQuery) -> Vec<u32> {
    let layout = ZSobolLayout { log2_spp: q.zsobol[0], digits: q.zsobol[1] };
    let mut rng =
        PathRng::new(q.pixel, q.sample_index, q.seed).pattern(PATTERNS[q.pattern as usize]).zsobol(q.x, q.y, layout);
    let mut out = Vec::with_capacity(WORDS);
    for k in 0..ROUNDS {
        out.push(rng.side_f32(k).to_bits());
        out.push(rng.pixel_f32(k).to_bits());
        out.push(rng.next_f32().to_bits());
        out.extend(rng.next_2d().map(f32::to_bits));
        out.extend(rng.next_3d().map(f32::to_bits));
        let (light, point) = rng.next_light_sample();
        out.push(light.to_bits());
        out.extend(point.map(f32::to_bits));
        out.push(systematic_light_number(light, k, ROUNDS + q.pixel % 57).to_bits());
    }
    out
}

#[test]
fn glsl_and_rust_paths_draw_the_same_numbers() {
    let ctx = common::gpu();
    let pipeline = common::probe_pipeline(&ctx, "rng_probe", 2, 4);
    // Pixels and samples over their whole range, including the first samples and large indices.
    // ZSobol over images of 1 to 4096 pixels a side and 1 to 2^12 samples (odd and even log2 spp),
    // the sample within the pixel's 2^log2_spp.
    let queries: Vec<RngQuery> = (0..20_000u32)
        .map(|i| {
            let side = 1 + pcg_hash(i ^ 0x51de) % 4096;
            let spp = 1 + pcg_hash(i ^ 0x5a) % 4096;
            let layout = ZSobolLayout::new(side, side / 2 + 1, spp);
            let pattern = i % 4;
            let sample_index = if i % 5 == 0 { i % 7 } else { pcg_hash(i ^ 0xabc) % 100_000 };
            RngQuery {
                pixel: if i % 3 == 0 { i } else { pcg_hash(i) % (1 << 25) },
                sample_index: if pattern == 3 { sample_index % (1 << layout.log2_spp) } else { sample_index },
                seed: pcg_hash(i / 1000) % 16,
                pattern,
                x: pcg_hash(i ^ 0x78) % side,
                y: pcg_hash(i ^ 0x79) % (side / 2 + 1),
                zsobol: layout.words(),
            }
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

/// The first 2^k Sobol' samples of a pixel's 2-D domain put exactly one point in every elementary
/// interval of area 2^-k (every split of k bits between x and y): what Owen scrambling and the
/// index shuffle must keep. A pattern that is merely uniform fails at the first k.
#[test]
fn sobol_domains_are_nets_for_every_power_of_two() {
    for pixel in [0u32, 1, 77, 123_456] {
        for k in 1..=8u32 {
            let n = 1u32 << k;
            let points: Vec<[f32; 2]> = (0..n)
                .map(|sample| {
                    let mut rng = PathRng::new(pixel, sample, 3).pattern(SamplePattern::Sobol);
                    rng.next_2d(); // a later domain, scrambled apart from the first
                    rng.next_2d()
                })
                .collect();
            for x_bits in 0..=k {
                let mut seen = std::collections::HashSet::new();
                for p in &points {
                    let cell = ((p[0] * (1 << x_bits) as f32) as u32, (p[1] * (1 << (k - x_bits)) as f32) as u32);
                    assert!(
                        seen.insert(cell),
                        "pixel {pixel}, {n} samples: two points in cell {cell:?} ({x_bits} x bits)"
                    );
                }
            }
        }
    }
}

/// Sobol' dimension 1 starts 0, 1/2, 3/4, 1/4, 5/8, 1/8, 3/8, 7/8 (Bratley and Fox, no Gray code);
/// dimension 0 is the van der Corput sequence; dimensions 1–3 in Gray-code order are Joe and Kuo's.
#[test]
fn sobol_points_are_the_published_sequence() {
    let first: Vec<f64> = (0..8).map(|i| sobol(i, 1) as f64 / 4_294_967_296.0).collect();
    assert_eq!(first, [0.0, 0.5, 0.75, 0.25, 0.625, 0.125, 0.375, 0.875]);
    let vdc: Vec<f64> = (0..4).map(|i| sobol(i, 0) as f64 / 4_294_967_296.0).collect();
    assert_eq!(vdc, [0.0, 0.5, 0.25, 0.75]);
    // Joe and Kuo's first eight points in Gray-code order, dimensions 2–4 of their table.
    let gray = |d: usize| -> Vec<f64> { (0..8u32).map(|i| sobol(i ^ (i >> 1), d) as f64 / 4_294_967_296.0).collect() };
    assert_eq!(gray(1), [0.0, 0.5, 0.25, 0.75, 0.375, 0.875, 0.125, 0.625]);
    assert_eq!(gray(2), [0.0, 0.5, 0.25, 0.75, 0.625, 0.125, 0.875, 0.375]);
    assert_eq!(gray(3), [0.0, 0.5, 0.25, 0.75, 0.875, 0.375, 0.625, 0.125]);
}

/// The twin's byte tables give the bits the GPU's loop over the index's bits gives, at indices
/// with every bit pattern a scrambled index may have.
#[test]
fn sobol_by_byte_tables_is_sobol_by_bits() {
    let mut rng = shadowguide::rng::Rng::seed(1, 2, 3);
    let indices = (0..32).map(|b| 1u32 << b).chain([0, u32::MAX]).chain((0..4096).map(|_| {
        let (a, b) = (rng.next_f32(), rng.next_f32());
        ((a * 65536.0) as u32) << 16 | (b * 65536.0) as u32
    }));
    for index in indices {
        for d in 0..4 {
            assert_eq!(sobol(index, d), sobol_by_bits(index, d), "index {index:#x}, dimension {d}");
        }
    }
}

/// A ZSobol pixel's 2^k samples of a 2-D domain in its image, as `PathRng` draws them.
fn zsobol_points(layout: ZSobolLayout, x: u32, y: u32, domain: u32, seed: u32) -> Vec<[f32; 2]> {
    (0..1u32 << layout.log2_spp)
        .map(|sample| {
            let mut rng = PathRng::new(y * 64 + x, sample, seed).pattern(SamplePattern::ZSobol).zsobol(x, y, layout);
            for _ in 0..domain {
                rng.next_2d();
            }
            rng.next_2d()
        })
        .collect()
}

/// Whether `points` put one point in every elementary interval of area 1 / len (len a power of 2).
fn is_net(points: &[[f32; 2]]) -> bool {
    let k = points.len().trailing_zeros();
    (0..=k).all(|x_bits| {
        let mut seen = std::collections::HashSet::new();
        points
            .iter()
            .all(|p| seen.insert(((p[0] * (1 << x_bits) as f32) as u32, (p[1] * (1 << (k - x_bits)) as f32) as u32)))
    })
}

/// ZSobol (pbrt-v4's ZSobolSampler): a pixel's 2^k samples of every 2-D domain are a (0, k, 2)-net,
/// as with Sobol', and — what makes its error blue noise — so are the 4 · 2^k samples of every
/// aligned 2×2 block of pixels together, for odd and even k. Sobol' scrambled per pixel, the
/// default, fails the second.
#[test]
fn zsobol_pixels_and_their_2x2_blocks_are_nets() {
    for log2_spp in 1..=6u32 {
        let layout = ZSobolLayout::new(64, 64, 1 << log2_spp);
        assert_eq!(layout.log2_spp, log2_spp);
        for (bx, by) in [(0u32, 0u32), (2, 6), (30, 12), (62, 62)] {
            for domain in [0u32, 3] {
                let mut block = Vec::new();
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let points = zsobol_points(layout, bx + dx, by + dy, domain, 9);
                    assert!(is_net(&points), "pixel ({}, {}), domain {domain}, 2^{log2_spp} spp", bx + dx, by + dy);
                    block.extend(points);
                }
                assert!(is_net(&block), "block at ({bx}, {by}), domain {domain}, 2^{log2_spp} spp");
            }
        }
        // Per-pixel Sobol', for contrast: its pixels are nets, their blocks not.
        let per_pixel: Vec<[f32; 2]> = [(0u32, 0u32), (1, 0), (0, 1), (1, 1)]
            .iter()
            .flat_map(|&(x, y)| {
                (0..1u32 << log2_spp)
                    .map(move |s| PathRng::new(y * 64 + x, s, 9).pattern(SamplePattern::Sobol).next_2d())
            })
            .collect();
        assert!(!is_net(&per_pixel), "2^{log2_spp} spp: per-pixel Sobol' happened to make a net");
    }
}

/// The digit orders are the 24 permutations of 0..3, each once; the index a bijection of the
/// pixel-and-sample indices of an image (no two samples share a Sobol' point).
#[test]
fn zsobol_permutes_digits_and_indices_one_to_one() {
    let orders: std::collections::HashSet<[u32; 4]> =
        (0..24).map(|p| std::array::from_fn(|d| permuted_digit(p, d as u32))).collect();
    assert_eq!(orders.len(), 24);
    assert!(orders.iter().all(|o| {
        let mut s = *o;
        s.sort();
        s == [0, 1, 2, 3]
    }));
    for (side, spp) in [(8u32, 4u32), (16, 8), (5, 3)] {
        let layout = ZSobolLayout::new(side, side, spp);
        let mut seen = std::collections::HashSet::new();
        let pixels = side.next_power_of_two();
        for y in 0..pixels {
            for x in 0..pixels {
                for s in 0..1u32 << layout.log2_spp {
                    let index = zsobol_index((morton2(x, y) << layout.log2_spp) | s, layout, 7);
                    assert!(seen.insert(index), "{side}², {spp} spp: index {index} twice");
                }
            }
        }
    }
}

/// Layouts of extreme images and sample counts stay within 32-bit indices (no overflow, no
/// undefined shift on the GPU).
#[test]
fn zsobol_layouts_of_extreme_sizes_fit_32_bits() {
    for (w, h, spp) in [(1u32, 1u32, 1u32), (65_536, 3, 7), (u32::MAX, 1, u32::MAX), (4096, 4096, 1 << 31)] {
        let layout = ZSobolLayout::new(w, h, spp);
        assert!(layout.log2_spp <= 30 && layout.digits <= 16, "{w}×{h}, {spp} spp: {layout:?}");
        let mut rng = PathRng::new(0, 0, 1).pattern(SamplePattern::ZSobol).zsobol(w - 1, h - 1, layout);
        assert!(rng.next_2d().iter().all(|v| (0.0..1.0).contains(v)));
    }
}
