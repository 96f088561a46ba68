//! The paths' sample stream is low-discrepancy along a pixel's samples, dimension by dimension,
//! and independent across pixels and dimensions, in both low-discrepancy patterns.

use shadowguide::rng::{PathRng, Rng, SamplePattern};

const PATTERNS: [SamplePattern; 2] = [SamplePattern::Sobol, SamplePattern::Kronecker];

/// Largest deviation of a 16-bin histogram of `values` from its expected count.
fn worst_bin_error(values: &[f32]) -> f64 {
    let mut bins = [0u32; 16];
    for v in values {
        bins[((v * 16.0) as usize).min(15)] += 1;
    }
    let e = values.len() as f64 / 16.0;
    bins.iter().map(|&b| (b as f64 - e).abs()).fold(0.0, f64::max)
}

fn dimension(pattern: SamplePattern, pixel: u32, dim: usize, samples: u32) -> Vec<f32> {
    (0..samples)
        .map(|n| {
            let mut r = PathRng::new(pixel, n, 9).pattern(pattern);
            (0..dim).for_each(|_| {
                r.next_f32();
            });
            r.next_f32()
        })
        .collect()
}

#[test]
fn every_dimension_is_stratified_along_samples() {
    // 256 samples in 16 bins: independent numbers miss the expected 16 by ~4 (σ) and their worst
    // bin by ~7 on average; the scrambled Kronecker segments stay within a few.
    let mut rng = Rng::seed(1, 2, 3);
    let (mut ld, mut random) = (0.0, 0.0);
    for pattern in PATTERNS {
        for pixel in [0, 7, 12345] {
            for dim in 0..64 {
                let err = worst_bin_error(&dimension(pattern, pixel, dim, 256));
                assert!(err <= 6.0, "{pattern:?}, pixel {pixel}, dimension {dim}: a bin is {err} off");
                ld += err;
                random += worst_bin_error(&(0..256).map(|_| rng.next_f32()).collect::<Vec<_>>());
            }
        }
    }
    let (ld, random) = (ld / 384.0, random / 384.0);
    // The independent mode (guided samplers) is not stratified.
    let indep: f64 = (0..64)
        .map(|dim| {
            let v: Vec<f32> = (0..256)
                .map(|n| {
                    let mut r = PathRng::new(3, n, 9).independent(true);
                    (0..dim).for_each(|_| {
                        r.next_f32();
                    });
                    r.next_f32()
                })
                .collect();
            worst_bin_error(&v)
        })
        .sum::<f64>()
        / 64.0;
    assert!(indep > 5.0, "independent mode looks stratified: {indep}");
    eprintln!("worst bin error, mean over dimensions: low-discrepancy {ld:.2}, independent {random:.2}");
    assert!(ld < 3.0 && random > 5.0, "low-discrepancy {ld}, independent {random}");
}

#[test]
fn pixels_and_dimensions_are_decorrelated() {
    // The same sample index at neighbouring pixels, and neighbouring dimensions at one pixel,
    // are uncorrelated (|r| small over many pairs).
    let corr = |a: &[f32], b: &[f32]| {
        let n = a.len() as f64;
        let (ma, mb) = (a.iter().map(|&x| x as f64).sum::<f64>() / n, b.iter().map(|&x| x as f64).sum::<f64>() / n);
        let cov: f64 = a.iter().zip(b).map(|(&x, &y)| (x as f64 - ma) * (y as f64 - mb)).sum::<f64>() / n;
        cov / (1.0 / 12.0)
    };
    for pattern in PATTERNS {
        let draw = |p: u32| PathRng::new(p, 3, 1).pattern(pattern).next_f32();
        let across: (Vec<f32>, Vec<f32>) = (0..4096u32).map(|p| (draw(p), draw(p + 1))).unzip();
        assert!(corr(&across.0, &across.1).abs() < 0.05, "{pattern:?}");
        // Neighbouring dimensions (Sobol': one-dimensional domains) at one pixel, over its samples.
        let mut worst = 0f64;
        for dim in 0..70 {
            let a = dimension(pattern, 5, dim, 1024);
            let b = dimension(pattern, 5, dim + 1, 1024);
            let r = corr(&a, &b);
            worst = worst.max(r.abs());
            // Rank-1 lattices keep a little structure between some pairs (worst seen: |r| = 0.11
            // over 1,024 samples, where independent numbers give about 0.03).
            assert!(r.abs() < 0.15, "{pattern:?}: dimensions {dim} and {} correlate (r = {r:.3})", dim + 1);
        }
        eprintln!("{pattern:?}: largest correlation between neighbouring dimensions: {worst:.3}");
    }
}

/// Relative squared error, over 4,096 pixels, of a light-sample estimate that looks like next-event
/// estimation among many lights: a light drawn uniformly from 1,000 of which a seventh are
/// visible, times a point on it inside a quarter disc (both discontinuous).
fn nee_like_error(pattern: SamplePattern, spp: u32) -> f64 {
    let visible = |light: u32| shadowguide::rng::pcg_hash(light).is_multiple_of(7);
    let lights = 1000u32;
    let fraction = (0..lights).filter(|&l| visible(l)).count() as f64 / lights as f64;
    let truth = fraction * std::f64::consts::FRAC_PI_4;
    let pixels = 4096u32;
    let sum: f64 = (0..pixels)
        .map(|pixel| {
            let estimate = (0..spp)
                .map(|n| {
                    let mut r = PathRng::new(pixel, n, 4).pattern(pattern);
                    r.next_2d(); // the pixel position, as a camera path draws it first
                    let (u_light, [x, y]) = r.next_light_sample();
                    let light = ((u_light * lights as f32) as u32).min(lights - 1);
                    (visible(light) && x * x + y * y < 1.0) as u32 as f64
                })
                .sum::<f64>()
                / spp as f64;
            (estimate - truth).powi(2)
        })
        .sum();
    sum / pixels as f64 / (truth * truth)
}

/// Error falls with every added sample count, not only at powers of two (issue 14): Sobol' at
/// 16, 20, ..., 40 spp, each below the last. The Kronecker pattern is printed beside it.
#[test]
fn sobol_error_falls_with_every_sample_count() {
    let counts = [16, 20, 24, 28, 32, 36, 40];
    let sobol: Vec<f64> = counts.iter().map(|&n| nee_like_error(SamplePattern::Sobol, n)).collect();
    let kronecker: Vec<f64> = counts.iter().map(|&n| nee_like_error(SamplePattern::Kronecker, n)).collect();
    let independent: Vec<f64> = counts.iter().map(|&n| nee_like_error(SamplePattern::Independent, n)).collect();
    eprintln!("spp {counts:?}\nSobol' {sobol:.3?}\nKronecker {kronecker:.3?}\nindependent {independent:.3?}");
    for (i, pair) in sobol.windows(2).enumerate() {
        assert!(pair[1] < pair[0], "Sobol' error rose from {} to {} spp: {sobol:?}", counts[i], counts[i + 1]);
    }
    // The light number meets white noise (which lights are visible), where stratification cannot
    // help, but a poor scramble hurts: Burley's hash constants were 10% above independent numbers.
    for (k, (s, u)) in sobol.iter().zip(&independent).enumerate() {
        assert!(*s < 1.02 * u, "Sobol' worse than independent numbers at {} spp: {s} vs {u}", counts[k]);
    }
}
