//! The BSDFs, in the manner of Mitsuba 3's chi-square tests and pbrt's bsdftest, on the GPU
//! (bsdf_probe.comp) and the CPU twin (src/bsdf.rs): sampled directions follow the pdf (Pearson's
//! χ² over bins centred on the mirror direction, scaled to the lobe, with failed samples as a bin
//! of their own), the pdf integrates to the share of samples that succeed (1 for Lambert), the value
//! is reciprocal, the albedo is at most 1, and GPU and CPU agree sample by sample. For Lambert and
//! for GGX at roughness 0.05, 0.3 and 1, metallic 0 and 1.

mod common;

use glam::{DVec3, Vec3};
use shadowguide::bsdf::{basis, Bsdf};
use shadowguide::rng::Rng;
use shadowguide::vk::{groups_for, Buffer, Context, Pipeline};

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct BsdfQuery {
    base_color: [f32; 3],
    metallic: f32,
    wo: [f32; 3],
    roughness: f32,
    u: [f32; 3],
    lambert: u32,
    wi: [f32; 3],
    _pad: u32,
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
struct BsdfResult {
    sampled: [f32; 3],
    sampled_pdf: f32,
    sampled_f: [f32; 3],
    ok: u32,
    f: [f32; 3],
    pdf: f32,
    f_swapped: [f32; 3],
    pdf_swapped: f32,
}

#[derive(Clone, Copy, Debug)]
struct Config {
    base_color: Vec3,
    metallic: f32,
    roughness: f32,
    lambert: bool,
}

impl Config {
    fn bsdf(&self) -> Bsdf {
        Bsdf::new(self.base_color, self.metallic, self.roughness, self.lambert)
    }
}

fn configs(base_color: Vec3) -> Vec<Config> {
    let mut c = vec![Config { base_color, metallic: 0.0, roughness: 1.0, lambert: true }];
    for roughness in [0.05, 0.3, 1.0] {
        for metallic in [0.0, 1.0] {
            c.push(Config { base_color, metallic, roughness, lambert: false });
        }
    }
    c
}

/// Outgoing directions: near the normal, oblique, grazing.
fn outgoing() -> [Vec3; 3] {
    [0.15f32, 0.9, 1.45]
        .map(|theta: f32| Vec3::new(theta.sin() * 0.7f32.cos(), theta.sin() * 0.7f32.sin(), theta.cos()))
}

struct Probe {
    ctx: Context,
    pipeline: Pipeline,
}

impl Probe {
    fn new(ctx: &Context) -> Self {
        Self { ctx: ctx.clone(), pipeline: common::probe_pipeline(ctx, "bsdf_probe", 2, 4) }
    }

    fn run(&self, queries: &[BsdfQuery]) -> Vec<BsdfResult> {
        let q = Buffer::from_slice(&self.ctx, "bsdf queries", queries).unwrap();
        let size = (queries.len() * std::mem::size_of::<BsdfResult>()) as u64;
        let out = Buffer::zeroed(&self.ctx, "bsdf results", size).unwrap();
        let set = self.pipeline.bind(&[&q, &out]).unwrap();
        let count = queries.len() as u32;
        self.ctx.submit(|rec| rec.dispatch(&self.pipeline, &set, &count, groups_for(count, 64))).unwrap();
        out.read(&self.ctx, queries.len()).unwrap()
    }
}

fn query(c: &Config, wo: Vec3, u: [f32; 3], wi: Vec3) -> BsdfQuery {
    BsdfQuery {
        base_color: c.base_color.to_array(),
        metallic: c.metallic,
        wo: wo.to_array(),
        roughness: c.roughness,
        u,
        lambert: c.lambert as u32,
        wi: wi.to_array(),
        _pad: 0,
    }
}

fn random_upper(rng: &mut Rng) -> Vec3 {
    let z = rng.next_f32().max(1e-3);
    let phi = 2.0 * std::f32::consts::PI * rng.next_f32();
    let r = (1.0 - z * z).max(0.0).sqrt();
    Vec3::new(r * phi.cos(), r * phi.sin(), z)
}

fn close(a: f32, b: f32, rel: f32) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + 1e-6
}

/// The CPU twin at one query, in the probe's layout.
fn cpu_result(q: &BsdfQuery) -> BsdfResult {
    let b = Bsdf::new(Vec3::from_array(q.base_color), q.metallic, q.roughness, q.lambert != 0);
    let (wo, wi) = (Vec3::from_array(q.wo), Vec3::from_array(q.wi));
    let s = b.sample(wo, q.u);
    BsdfResult {
        sampled: s.unwrap_or(Vec3::ZERO).to_array(),
        sampled_pdf: s.map_or(0.0, |w| b.pdf(wo, w)),
        sampled_f: s.map_or(Vec3::ZERO, |w| b.eval(wo, w)).to_array(),
        ok: s.is_some() as u32,
        f: b.eval(wo, wi).to_array(),
        pdf: b.pdf(wo, wi),
        f_swapped: b.eval(wi, wo).to_array(),
        pdf_swapped: b.pdf(wi, wo),
    }
}

/// Sample by sample, the GPU draws the direction the CPU draws, with the same value and pdf; and
/// both are reciprocal: f(wo, wi) = f(wi, wo).
#[test]
fn gpu_matches_cpu_and_both_are_reciprocal() {
    let ctx = common::gpu();
    let probe = Probe::new(&ctx);
    let mut rng = Rng::seed(1, 2, 3);
    let mut queries = Vec::new();
    for c in configs(Vec3::new(0.9, 0.6, 0.2)) {
        for _ in 0..20_000 {
            let (wo, wi) = (random_upper(&mut rng), random_upper(&mut rng));
            queries.push(query(&c, wo, [rng.next_f32(), rng.next_f32(), rng.next_f32()], wi));
        }
    }
    let gpu = probe.run(&queries);
    // GGX at roughness 0.05 (α = 0.0025) is so peaked that the last bits of h·n move D by a few
    // per cent, and near the rim of the visible-normal disc (u → 1) the last bits move the sampled
    // direction: directions are compared to 1e-4 and values to 1e-3, and one query in a thousand
    // may differ more.
    let mut loose = 0;
    for (q, g) in queries.iter().zip(&gpu) {
        let c = cpu_result(q);
        let dir = Vec3::from_array(g.sampled).distance(Vec3::from_array(c.sampled));
        let values = [(g.sampled_pdf, c.sampled_pdf), (g.pdf, c.pdf)]
            .into_iter()
            .chain((0..3).map(|k| (g.sampled_f[k], c.sampled_f[k])))
            .chain((0..3).map(|k| (g.f[k], c.f[k])));
        if g.ok != c.ok || dir > 1e-4 || values.clone().any(|(a, b)| !close(a, b, 1e-3)) {
            loose += 1;
            if loose < 3 {
                eprintln!("GPU and CPU differ: {q:?}\n  GPU {g:?}\n  CPU {c:?}");
            }
        }
        for (who, r) in [("GPU", g), ("CPU", &c)] {
            for k in 0..3 {
                assert!(
                    close(r.f[k], r.f_swapped[k], 1e-4),
                    "{who} {q:?}: f(wo, wi) {:?} ≠ f(wi, wo) {:?}",
                    r.f,
                    r.f_swapped
                );
            }
        }
    }
    eprintln!("{loose} of {} queries differ by more than 1e-3 between GPU and CPU", queries.len());
    assert!(loose * 1000 < queries.len(), "{loose} of {} queries differ beyond 1e-3", queries.len());
    common::assert_validation_clean(&ctx);
}

/// Bins over the sphere, centred on the mirror direction of wo: polar edges that start at half
/// the lobe's α and double every two bins (so that a narrow lobe is resolved as well as a wide
/// one), 32 azimuths.
struct Bins {
    frame: [DVec3; 3],
    theta: Vec<f64>,
}

const AZIMUTHS: usize = 32;

impl Bins {
    fn new(wo: Vec3, alpha: f32) -> Self {
        let r = Vec3::new(-wo.x, -wo.y, wo.z);
        let (t, b) = basis(r);
        let mut theta = vec![0.0];
        let mut edge = 0.5 * (alpha as f64).max(1e-3);
        while edge < std::f64::consts::PI {
            theta.push(edge);
            edge *= std::f64::consts::SQRT_2;
        }
        theta.push(std::f64::consts::PI);
        Self { frame: [t.as_dvec3(), b.as_dvec3(), r.as_dvec3()], theta }
    }

    fn count(&self) -> usize {
        (self.theta.len() - 1) * AZIMUTHS
    }

    fn direction(&self, theta: f64, phi: f64) -> Vec3 {
        let [t, b, r] = self.frame;
        (theta.sin() * (phi.cos() * t + phi.sin() * b) + theta.cos() * r).as_vec3()
    }

    fn bin_of(&self, w: Vec3) -> usize {
        let [t, b, r] = self.frame;
        let w = w.as_dvec3().normalize();
        // The angle to r from the chord: accurate where it is tiny.
        let theta = 2.0 * ((w - r).length() / 2.0).clamp(0.0, 1.0).asin();
        let phi = w.dot(b).atan2(w.dot(t)).rem_euclid(std::f64::consts::TAU);
        let i = self.theta.partition_point(|&e| e <= theta).clamp(1, self.theta.len() - 1) - 1;
        let j = ((phi / std::f64::consts::TAU * AZIMUTHS as f64) as usize).min(AZIMUTHS - 1);
        i * AZIMUTHS + j
    }

    /// ∫ pdf dω over every bin (nested adaptive Simpson in θ and φ, dω = sin θ dθ dφ).
    fn integrals(&self, pdf: &(dyn Fn(Vec3) -> f64 + Sync)) -> Vec<f64> {
        use rayon::prelude::*;
        (0..self.count())
            .into_par_iter()
            .map(|bin| {
                let (i, j) = (bin / AZIMUTHS, bin % AZIMUTHS);
                let (t0, t1) = (self.theta[i], self.theta[i + 1]);
                let dphi = std::f64::consts::TAU / AZIMUTHS as f64;
                let (p0, p1) = (j as f64 * dphi, (j + 1) as f64 * dphi);
                let ring = |theta: f64| theta.sin() * simpson(&|phi| pdf(self.direction(theta, phi)), p0, p1);
                simpson(&ring, t0, t1)
            })
            .collect()
    }
}

/// Adaptive Simpson on [a, b], subdividing at least three times.
fn simpson(f: &dyn Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    fn rule(fa: f64, fm: f64, fb: f64, a: f64, b: f64) -> f64 {
        (b - a) / 6.0 * (fa + 4.0 * fm + fb)
    }
    #[allow(clippy::too_many_arguments)]
    fn go(f: &dyn Fn(f64) -> f64, a: f64, b: f64, fa: f64, fm: f64, fb: f64, whole: f64, depth: u32) -> f64 {
        let m = 0.5 * (a + b);
        let (lm, rm) = (f(0.5 * (a + m)), f(0.5 * (m + b)));
        let (left, right) = (rule(fa, lm, fm, a, m), rule(fm, rm, fb, m, b));
        let error = left + right - whole;
        if depth >= 9 || (depth >= 3 && error.abs() <= 15.0 * (1e-6 * (left + right).abs()).max(1e-12)) {
            return left + right + error / 15.0;
        }
        go(f, a, m, fa, lm, fm, left, depth + 1) + go(f, m, b, fm, rm, fb, right, depth + 1)
    }
    let (fa, fm, fb) = (f(a), f(0.5 * (a + b)), f(b));
    go(f, a, b, fa, fm, fb, rule(fa, fm, fb, a, b), 0)
}

/// Pearson's χ² of `observed` against `expected` counts, merging bins expected below 5; returns
/// the statistic's z-score (Wilson–Hilferty) and the degrees of freedom.
fn chi_square(observed: &[u64], expected: &[f64]) -> (f64, usize) {
    let (mut chi2, mut df, mut rest_o, mut rest_e) = (0.0, 0usize, 0.0, 0.0);
    for (&o, &e) in observed.iter().zip(expected) {
        if e < 5.0 {
            rest_o += o as f64;
            rest_e += e;
        } else {
            chi2 += (o as f64 - e).powi(2) / e;
            df += 1;
        }
    }
    if rest_e >= 5.0 {
        chi2 += (rest_o - rest_e).powi(2) / rest_e;
        df += 1;
    } else if rest_o > 10.0 + 4.0 * rest_e {
        // Samples where the pdf says there are almost none.
        return (f64::INFINITY, df);
    }
    let k = (df.max(2) - 1) as f64;
    let z = ((chi2 / k).powf(1.0 / 3.0) - (1.0 - 2.0 / (9.0 * k))) / (2.0 / (9.0 * k)).sqrt();
    (z, df)
}

const SAMPLES: usize = 1 << 19;

/// Sampling histograms against the pdf, the pdf's integral against the share of samples drawn,
/// and the albedo, for every configuration and outgoing direction, on the GPU and the CPU.
#[test]
fn sampling_follows_the_pdf_which_integrates_to_the_drawn_share_and_albedo_is_at_most_one() {
    let ctx = common::gpu();
    let probe = Probe::new(&ctx);
    for c in configs(Vec3::ONE) {
        for (w, &wo) in outgoing().iter().enumerate() {
            let what = format!(
                "{} roughness {} metallic {}, θo {}",
                if c.lambert { "Lambert" } else { "GGX" },
                c.roughness,
                c.metallic,
                ["0.15", "0.9", "1.45"][w]
            );
            let bsdf = c.bsdf();
            let bins = Bins::new(wo, if c.lambert { 1.0 } else { bsdf.alpha });
            let integrals = bins.integrals(&|wi| bsdf.pdf(wo, wi) as f64);
            let total: f64 = integrals.iter().sum();
            let mut rng = Rng::seed(w as u32, c.roughness.to_bits(), c.metallic.to_bits() ^ c.lambert as u32);
            let queries: Vec<BsdfQuery> = (0..SAMPLES)
                .map(|_| query(&c, wo, [rng.next_f32(), rng.next_f32(), rng.next_f32()], Vec3::Z))
                .collect();
            let gpu = probe.run(&queries);
            let cpu: Vec<BsdfResult> = queries.iter().map(cpu_result).collect();
            for (who, results) in [("GPU", &gpu), ("CPU", &cpu)] {
                // One bin per direction bin, and one for the samples that drew nothing.
                let mut observed = vec![0u64; bins.count() + 1];
                let mut albedo = [0.0f64; 3];
                let mut albedo2 = [0.0f64; 3];
                for r in results.iter() {
                    if r.ok == 0 {
                        observed[bins.count()] += 1;
                        continue;
                    }
                    let wi = Vec3::from_array(r.sampled);
                    observed[bins.bin_of(wi)] += 1;
                    for k in 0..3 {
                        let x = (r.sampled_f[k] * wi.z / r.sampled_pdf) as f64;
                        albedo[k] += x;
                        albedo2[k] += x * x;
                    }
                }
                let n = SAMPLES as f64;
                let drawn = 1.0 - observed[bins.count()] as f64 / n;
                let mut expected: Vec<f64> = integrals.iter().map(|p| p * n).collect();
                expected.push((1.0 - total).max(0.0) * n);
                let (z, df) = chi_square(&observed, &expected);
                let sigma = (drawn * (1.0 - drawn) / n).sqrt();
                eprintln!(
                    "{who} {what}: χ² z {z:.2} ({df} bins); ∫pdf {total:.5}, drawn {drawn:.5}; albedo {:.4}",
                    albedo[1] / n
                );
                assert!(z < 4.5, "{who} {what}: the samples do not follow the pdf (χ² z-score {z:.2}, {df} bins)");
                assert!(total <= 1.0 + 2e-3, "{what}: the pdf integrates to {total} > 1");
                assert!(
                    (total - drawn).abs() <= 4.0 * sigma + 2e-3,
                    "{who} {what}: the pdf integrates to {total:.5} but {drawn:.5} of the samples drew a direction"
                );
                if c.lambert {
                    assert!((total - 1.0).abs() < 2e-3, "Lambert's pdf integrates to {total}");
                }
                for k in 0..3 {
                    let mean = albedo[k] / n;
                    let err = ((albedo2[k] / n - mean * mean).max(0.0) / n).sqrt();
                    assert!(mean <= 1.0 + 4.0 * err + 1e-3, "{who} {what}: albedo {mean} ± {err} exceeds 1");
                }
            }
        }
    }
    common::assert_validation_clean(&ctx);
}

#[test]
fn eval_pdf_gives_the_bits_of_eval_and_pdf() {
    let mut rng = Rng::seed(4, 5, 6);
    for c in configs(Vec3::new(0.8, 0.5, 0.2)).into_iter().chain([Config {
        base_color: Vec3::new(0.3, 0.9, 0.6),
        metallic: 0.4,
        roughness: 0.0025,
        lambert: false,
    }]) {
        let b = c.bsdf();
        for _ in 0..20_000 {
            let (wo, mut wi) = (random_upper(&mut rng), random_upper(&mut rng));
            // Below the surface too: both must give zeros there.
            if rng.next_f32() < 0.1 {
                wi.z = -wi.z;
            }
            let (f, pdf) = b.eval_pdf(wo, wi);
            let (f_alone, pdf_alone) = (b.eval(wo, wi), b.pdf(wo, wi));
            assert_eq!(f.to_array().map(f32::to_bits), f_alone.to_array().map(f32::to_bits), "{c:?} {wo} {wi}");
            assert_eq!(pdf.to_bits(), pdf_alone.to_bits(), "{c:?} {wo} {wi}");
        }
    }
}
