//! `shadowguide compare`: every sampler at every spp (and at equal time) against one cached
//! reference, with metrics, a side-by-side figure, a convergence plot and, when profiled, GPU pass
//! tables and Chrome traces.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, ensure, Context as _, Result};
use serde_json::{json, Value};

use crate::eval::{self, Metrics, Series};
use crate::film::{self, Image};
use crate::lights::SamplerKind;
use crate::render::{Backend, Engine, GuideStats, PtSettings, PtStats};
use crate::scene::Camera;

/// Where the reference comes from.
#[derive(Clone, Debug)]
pub enum ReferenceSpec {
    /// An EXR the user trusts.
    File(PathBuf),
    /// Rendered (and cached in the output folder) at this spp with this sampler.
    Render { spp: u32, sampler: SamplerKind },
}

#[derive(Clone, Debug)]
pub struct CompareSpec {
    /// What identifies the scene in the reference cache (file name and size, or "default").
    pub scene_id: String,
    pub samplers: Vec<SamplerKind>,
    pub spps: Vec<u32>,
    pub equal_time: Option<f64>,
    pub reference: ReferenceSpec,
    pub out: PathBuf,
    pub profile: bool,
    /// Where the compared renders run (the reference picks the faster backend itself).
    pub backend: Backend,
    /// Film, depth, filter, materials, guide: everything but sampler and spp. With a path space
    /// filter, every sampler is rendered both without and with it; the reference never is.
    pub base: PtSettings,
}

/// One render's figures.
#[derive(Clone, Debug)]
pub struct Row {
    pub sampler: SamplerKind,
    pub spp: u32,
    pub equal_time: bool,
    /// Rendered with the path space filter.
    pub filtered: bool,
    pub metrics: Metrics,
    pub wall_s: f64,
    /// Sum of the profiled passes; None when not profiled or on the CPU.
    pub gpu_ms: Option<f64>,
    pub paths_per_s: f64,
    pub shadow_rays_per_s: f64,
    pub guide: Option<GuideStats>,
    pub exr: PathBuf,
}

impl Row {
    fn to_json(&self) -> Value {
        json!({
            "sampler": self.sampler.name(),
            "spp": self.spp,
            "equal_time": self.equal_time,
            "path_space_filter": self.filtered,
            "rel_mse": self.metrics.rel_mse,
            "flux_bias": self.metrics.flux_bias,
            "mape": self.metrics.mape,
            "mse": self.metrics.mse,
            "wall_s": self.wall_s,
            "gpu_ms": self.gpu_ms,
            "paths_per_s": self.paths_per_s,
            "shadow_rays_per_s": self.shadow_rays_per_s,
            "guide": self.guide.map(|g| json!({
                "give_ups": g.give_ups, "full_drops": g.full_drops, "float_give_ups": g.float_give_ups, "fill_ratio": g.fill_ratio, "cells": g.cells, "mean_b": g.mean_b,
            })),
            "exr": self.exr.file_name().map(|n| n.to_string_lossy().to_string()),
        })
    }
}

/// What was compared, and where the files are.
pub struct Comparison {
    pub rows: Vec<Row>,
    pub reference: Image,
    pub reference_backend: Option<Backend>,
    pub table: String,
}

fn settings_json(s: &PtSettings) -> Value {
    json!({
        "width": s.width, "height": s.height, "max_depth": s.max_depth, "shadow_rays": s.shadow_rays,
        "pixel_filter": format!("{:?}", s.pixel_filter), "pattern": format!("{:?}", s.pattern),
        "solid_angle_lights": s.solid_angle_lights,
        "lambert_only": s.lambert_only,
    })
}

/// The cache key of a rendered reference: everything that changes its expectation.
fn reference_key(spec: &CompareSpec, spp: u32, sampler: SamplerKind) -> Value {
    json!({ "scene": spec.scene_id, "settings": settings_json(&spec.base), "spp": spp, "sampler": sampler.name() })
}

fn gpu_ms(stats: &PtStats) -> Option<f64> {
    (!stats.passes.is_empty()).then(|| stats.passes.iter().map(|p| p.ms).sum())
}

/// What `auto_backend` chose and why.
#[derive(Clone, Debug)]
pub struct BackendChoice {
    pub backend: Backend,
    /// M paths/s of the probe on (lavapipe, the CPU twin), where it was measured.
    pub rates: Option<(f64, f64)>,
    /// One line for the user.
    pub reason: String,
}

/// Which backend renders `base` faster here: a hardware GPU without asking; the CPU twin where no
/// device was opened or the sampler runs only there; else the faster over one sample of at most
/// 256×256 pixels of this scene on each (the better of two runs), after an untimed 16×16 sample on
/// the device (llvmpipe compiles its shaders at the first dispatch, once).
pub fn auto_backend(engine: &Engine, camera: &Camera, base: &PtSettings) -> Result<BackendChoice> {
    let fixed = |backend, reason: String| Ok(BackendChoice { backend, rates: None, reason });
    // Before the device's kind: a hardware GPU cannot render these either.
    if base.sampler == SamplerKind::Oracle {
        return fixed(Backend::Cpu, "the oracle sampler runs on the CPU twin only".to_string());
    }
    let Engine::Gpu { ctx, tracer, .. } = engine else {
        return fixed(Backend::Cpu, "no Vulkan device is open: the CPU twin renders".to_string());
    };
    if let Some(why) = tracer.cannot_render(base) {
        return fixed(Backend::Cpu, format!("{why}: the CPU twin renders"));
    }
    let device = ctx.info().name.clone();
    if !ctx.info().is_cpu() {
        return fixed(Backend::Gpu, format!("{device} is a {}", ctx.info().type_name()));
    }
    let probe = PtSettings { spp: 1, width: base.width.min(256), height: base.height.min(256), ..*base };
    engine.render_on(Backend::Gpu, camera, &PtSettings { width: 16, height: 16, ..probe }, false, |_, _| {})?;
    let paths = probe.width as f64 * probe.height as f64;
    // The faster of two runs each: llvmpipe may still compile a variant on the first (it keys
    // them on more state than the warm-up's), and a shared machine stalls now and then.
    let rate = |backend| -> Result<f64> {
        let mut best = 0.0f64;
        for _ in 0..2 {
            let start = Instant::now();
            engine.render_on(backend, camera, &probe, false, |_, _| {})?;
            best = best.max(paths / start.elapsed().as_secs_f64() / 1e6);
        }
        Ok(best)
    };
    let (gpu, cpu) = (rate(Backend::Gpu)?, rate(Backend::Cpu)?);
    Ok(BackendChoice {
        backend: if gpu >= cpu { Backend::Gpu } else { Backend::Cpu },
        rates: Some((gpu, cpu)),
        reason: format!("one sample of this scene ran at {cpu:.2} M paths/s on the CPU twin, {gpu:.2} on {device}"),
    })
}

fn reference(
    engine: &Engine,
    camera: &Camera,
    spec: &CompareSpec,
    log: &mut dyn FnMut(&str),
    render: &mut dyn FnMut(&str, u32, u32),
) -> Result<(Image, Option<Backend>)> {
    match &spec.reference {
        ReferenceSpec::File(path) => {
            let img = film::read_exr(path)?;
            ensure!(
                img.width == spec.base.width && img.height == spec.base.height,
                "reference {} is {}×{}, the renders are {}×{}",
                path.display(),
                img.width,
                img.height,
                spec.base.width,
                spec.base.height
            );
            Ok((img, None))
        }
        ReferenceSpec::Render { spp, sampler } => {
            let exr = spec.out.join("reference.exr");
            let key_file = spec.out.join("reference.json");
            let key = reference_key(spec, *spp, *sampler);
            if let Ok(text) = std::fs::read_to_string(&key_file) {
                if serde_json::from_str::<Value>(&text).ok().as_ref() == Some(&key) && exr.exists() {
                    log(&format!("reference: cached {}", exr.display()));
                    return Ok((film::read_exr(&exr)?, None));
                }
            }
            let backend =
                auto_backend(engine, camera, &PtSettings { sampler: *sampler, psf: None, ..spec.base })?.backend;
            log(&format!("reference: {} at {spp} spp on the {backend:?} backend (the faster here)", sampler.name()));
            let settings =
                PtSettings { spp: *spp, sampler: *sampler, seed: spec.base.seed ^ 0x5eed, psf: None, ..spec.base };
            let (img, _) = engine.render_on(backend, camera, &settings, false, |d, t| render("reference", d, t))?;
            let img = img.image();
            film::check_finite(&img)?;
            film::write_exr(&img, &exr)?;
            std::fs::write(&key_file, serde_json::to_string_pretty(&key)?)?;
            Ok((img, Some(backend)))
        }
    }
}

/// A row's name: the sampler's, with " + psf" when filtered.
pub fn label(sampler: SamplerKind, filtered: bool) -> String {
    format!("{}{}", sampler.name(), if filtered { " + psf" } else { "" })
}

fn file_stem(sampler: SamplerKind, spp: u32, equal_time: bool, filtered: bool) -> String {
    let psf = if filtered { "-psf" } else { "" };
    if equal_time {
        format!("{}{psf}-equal-time", sampler.name())
    } else {
        format!("{}{psf}-{spp}spp", sampler.name())
    }
}

impl Engine {
    /// Renders on `backend`: a GPU engine can also run the CPU twin over its arrays.
    pub fn render_on(
        &self,
        backend: Backend,
        camera: &Camera,
        settings: &PtSettings,
        profile: bool,
        progress: impl FnMut(u32, u32),
    ) -> Result<(crate::render::PtImage, PtStats)> {
        match (backend, self) {
            (Backend::Gpu, Engine::Cpu { .. }) => bail!("this engine has no Vulkan device"),
            (Backend::Gpu, _) | (Backend::Cpu, Engine::Cpu { .. }) => self.render(camera, settings, profile, progress),
            (Backend::Cpu, Engine::Gpu { .. }) => crate::render::render_cpu(self.arrays(), camera, settings, progress),
        }
    }
}

/// What `compare` tells its caller as it goes: finished steps, and per render (label, done, total).
pub struct Progress<'a> {
    pub log: &'a mut dyn FnMut(&str),
    pub render: &'a mut dyn FnMut(&str, u32, u32),
}

/// Runs the comparison and writes its files into `spec.out`.
pub fn compare(engine: &Engine, camera: &Camera, spec: &CompareSpec, progress: Progress) -> Result<Comparison> {
    let Progress { log, render } = progress;
    ensure!(!spec.samplers.is_empty(), "--samplers lists no sampler");
    ensure!(!spec.spps.is_empty() && spec.spps.iter().all(|&s| s > 0), "--spp needs positive sample counts");
    std::fs::create_dir_all(&spec.out).with_context(|| format!("creating {}", spec.out.display()))?;
    let (reference, reference_backend) = reference(engine, camera, spec, log, render)?;
    let mut rows = Vec::new();
    let mut profiles = String::new();
    // Each sampler unfiltered, then filtered where a path space filter is asked for.
    let variants: &[bool] = if spec.base.psf.is_some() { &[false, true] } else { &[false] };
    let mut runs: Vec<(SamplerKind, u32, bool, bool)> = spec
        .samplers
        .iter()
        .flat_map(|&s| variants.iter().flat_map(move |&f| spec.spps.iter().map(move |&n| (s, n, false, f))))
        .collect();
    let mut i = 0;
    while i < runs.len() {
        let (sampler, spp, equal_time, filtered) = runs[i];
        i += 1;
        let psf = if filtered { spec.base.psf } else { None };
        let settings = PtSettings { sampler, spp, psf, ..spec.base };
        let stem = file_stem(sampler, spp, equal_time, filtered);
        // When each iteration ended, for the equal-time estimate below.
        let start = Instant::now();
        let mut ended = Vec::new();
        let (img, stats) = engine.render_on(spec.backend, camera, &settings, spec.profile, |d, t| {
            ended.push((d, start.elapsed().as_secs_f64()));
            render(&stem, d, t)
        })?;
        let image = img.image();
        film::check_finite(&image)?;
        let exr = spec.out.join(format!("{stem}.exr"));
        film::write_exr(&image, &exr)?;
        let metrics = Metrics::of(&image.rgb, &reference.rgb)?;
        let paths = settings.width as f64 * settings.height as f64 * spp as f64;
        let row = Row {
            sampler,
            spp,
            equal_time,
            filtered,
            metrics,
            wall_s: stats.seconds,
            gpu_ms: gpu_ms(&stats),
            paths_per_s: paths / stats.seconds,
            shadow_rays_per_s: img.shadow_rays / stats.seconds,
            guide: stats.guide,
            exr,
        };
        log(&format!(
            "{stem}: relMSE {:.4e}, flux {:+.2}%, in {:.2} s",
            row.metrics.rel_mse,
            100.0 * row.metrics.flux_bias,
            row.wall_s
        ));
        if let Some(p) = stats.psf {
            log(&format!("{stem}: path space filter: {p}"));
        }
        if spec.profile && !stats.passes.is_empty() {
            eval::write_chrome_trace(&spec.out.join(format!("{stem}-trace.json")), &stats.passes)?;
            writeln!(profiles, "\n{stem} — GPU time per pass:\n\n{}", eval::pass_table(&stats.passes))?;
        }
        // After a sampler's last spp: its equal-time run, at the spp its measured speed affords.
        if let Some(budget) = spec.equal_time.filter(|_| !equal_time && Some(&spp) == spec.spps.last()) {
            let afford = affordable_spp(budget, row.wall_s, spp, settings.warmup(), &ended);
            runs.insert(i, (sampler, afford, true, filtered));
        }
        rows.push(row);
    }

    let table = table(&rows, engine, spec);
    write_json(engine, spec, &rows, reference_backend)?;
    write_figures(spec, &rows, &reference)?;
    Ok(Comparison { rows, reference, reference_backend, table: table + &profiles })
}

/// The spp a render of `spp` samples that took `seconds` affords in `budget` seconds. Its first
/// `warmup` iterations cost more (a guided sampler's warm-up traces several shadow rays per
/// vertex): where the progress marks `ended` (samples done, seconds since the start) say when the
/// warm-up ended, the warm-up is paid once and the rest at the later iterations' rate; otherwise
/// every sample at the mean rate; a render too short to time, its own spp.
pub fn affordable_spp(budget: f64, seconds: f64, spp: u32, warmup: u32, ended: &[(u32, f64)]) -> u32 {
    // A render too short to time gives no rate to extrapolate from: keep its spp (budget / 0
    // would ask for u32::MAX samples).
    let mean = || if seconds > 0.0 { (budget * spp as f64 / seconds).floor() as u32 } else { spp };
    let warm_end = ended.iter().find(|&&(done, _)| done >= warmup && warmup > 0);
    let afford = match (warm_end, ended.last()) {
        (Some(&(w, t_w)), Some(&(n, t_n))) if n > w && t_n > t_w => {
            let rate = (t_n - t_w) / (n - w) as f64;
            // The warm-up's own cost, out of the render's time (the marks include start-up).
            let first = (seconds - rate * (spp - w) as f64).max(0.0);
            w + ((budget - first).max(0.0) / rate).floor() as u32
        }
        _ => mean(),
    };
    afford.max(1)
}

fn table(rows: &[Row], engine: &Engine, spec: &CompareSpec) -> String {
    let mut t = String::new();
    let b = &spec.base;
    let _ = writeln!(
        t,
        "scene {}, {}×{}, max depth {}, {} shadow ray(s)/vertex, on {}\n",
        spec.scene_id,
        b.width,
        b.height,
        b.max_depth,
        b.shadow_rays,
        if spec.backend == Backend::Gpu {
            engine.device_name()
        } else {
            format!("the CPU twin, {} threads", rayon::current_num_threads())
        }
    );
    let with_oracle = rows.iter().any(|r| r.sampler == SamplerKind::Oracle);
    let (oracle_head, oracle_rule) = if with_oracle { (" × oracle |", "---:|") } else { ("", "") };
    let _ = writeln!(
        t,
        "| sampler | spp | relMSE |{oracle_head} MAPE |{oracle_head} flux | wall s | GPU ms | Mpaths/s | M shadow rays/s |"
    );
    let _ = writeln!(t, "|---|---:|---:|{oracle_rule}---:|{oracle_rule}---:|---:|---:|---:|---:|");
    let ratio_cell = |x: Option<f64>| match x {
        Some(x) => format!(" {x:.2} |"),
        None if with_oracle => " – |".to_string(),
        None => String::new(),
    };
    for r in rows {
        let spp = if r.equal_time { format!("{} (equal time)", r.spp) } else { r.spp.to_string() };
        let gpu = r.gpu_ms.map_or("–".to_string(), |m| format!("{m:.1}"));
        let oracle = ratio_cell(over_oracle(r, rows));
        let mape_oracle = ratio_cell(mape_over_oracle(r, rows));
        let _ = writeln!(
            t,
            "| {} | {spp} | {:.4e} |{oracle} {:.4} |{mape_oracle} {:+.2}% | {:.2} | {gpu} | {:.3} | {:.3} |",
            label(r.sampler, r.filtered),
            r.metrics.rel_mse,
            r.metrics.mape,
            100.0 * r.metrics.flux_bias,
            r.wall_s,
            r.paths_per_s / 1e6,
            r.shadow_rays_per_s / 1e6
        );
    }
    for r in rows.iter().filter(|r| r.guide.is_some()) {
        let g = r.guide.unwrap();
        let _ = writeln!(t, "\n{} at {} spp: {g}", label(r.sampler, r.filtered), r.spp);
    }
    if rows.iter().any(|r| r.sampler.is_guided() && r.guide.is_none()) {
        let _ = writeln!(t, "\nguided samplers: {}", PtSettings::NOTHING_TO_LEARN);
    }
    t
}

/// The row's relMSE over the oracle's at the same spp (equal-spp rows) or the oracle's own
/// equal-time row (equal-time rows): how far a sampler is from the best light selection.
pub fn over_oracle(row: &Row, rows: &[Row]) -> Option<f64> {
    metric_over_oracle(row, rows, |m| m.rel_mse)
}

/// As [`over_oracle`], by MAPE. The oracle's relMSE is set by its own rare fireflies (a light
/// visible from the sampled point but from none of its four points keeps the 1% floor): on the
/// maze at 160×100, direct, 16 spp, it ranged 1.3e-3–2.1e-2 over seeds 0–3, and a sampler's
/// relMSE ratio with it 0.17–2.81, where the MAPE ratio stayed within 1.96–2.07.
pub fn mape_over_oracle(row: &Row, rows: &[Row]) -> Option<f64> {
    metric_over_oracle(row, rows, |m| m.mape)
}

fn metric_over_oracle(row: &Row, rows: &[Row], metric: impl Fn(&Metrics) -> f64) -> Option<f64> {
    let oracle = rows.iter().find(|o| {
        o.sampler == SamplerKind::Oracle
            && o.filtered == row.filtered
            && o.equal_time == row.equal_time
            && (row.equal_time || o.spp == row.spp)
    })?;
    let of_oracle = metric(&oracle.metrics);
    (of_oracle > 0.0).then(|| metric(&row.metrics) / of_oracle)
}

fn write_json(engine: &Engine, spec: &CompareSpec, rows: &[Row], reference_backend: Option<Backend>) -> Result<()> {
    let reference = match &spec.reference {
        ReferenceSpec::File(p) => json!({ "file": p.display().to_string() }),
        ReferenceSpec::Render { spp, sampler } => json!({
            "spp": spp, "sampler": sampler.name(),
            "backend": reference_backend.map(|b| format!("{b:?}")), "file": "reference.exr",
        }),
    };
    let doc = json!({
        "scene": spec.scene_id,
        "device": if spec.backend == Backend::Gpu { engine.device_name() } else { format!("CPU twin, {} threads", rayon::current_num_threads()) },
        "backend": format!("{:?}", spec.backend),
        "settings": settings_json(&spec.base),
        "path_space_filter": spec.base.psf.map(|p| json!({
            "cell_pixels": p.cell_pixels, "normal": p.normal, "direction": p.direction, "jitter": p.jitter,
            "min_roughness": p.min_roughness,
        })),
        "reference": reference,
        "rows": rows.iter().map(|r| {
            let mut row = r.to_json();
            row["over_oracle"] = json!(over_oracle(r, rows));
            row["mape_over_oracle"] = json!(mape_over_oracle(r, rows));
            row
        }).collect::<Vec<_>>(),
    });
    let path = spec.out.join("metrics.json");
    std::fs::write(&path, serde_json::to_string_pretty(&doc)?).with_context(|| format!("writing {}", path.display()))
}

fn write_figures(spec: &CompareSpec, rows: &[Row], reference: &Image) -> Result<()> {
    // Side by side: every sampler at the largest spp, then the reference, with the same crops.
    let top = *spec.spps.iter().max().unwrap();
    let images: Vec<(String, Image)> = rows
        .iter()
        .filter(|r| r.spp == top && !r.equal_time)
        .map(|r| Ok((format!("{} {top} spp", label(r.sampler, r.filtered)), film::read_exr(&r.exr)?)))
        .collect::<Result<_>>()?;
    let mut columns: Vec<(&str, &Image)> = images.iter().map(|(l, i)| (l.as_str(), i)).collect();
    columns.push(("reference", reference));
    let crops = eval::auto_crops(reference, 3);
    eval::side_by_side(&columns, &crops, 0.0)?
        .save(spec.out.join("side-by-side.png"))
        .context("writing side-by-side.png")?;
    // Convergence: error against spp and time, per sampler (log-log needs positive errors).
    let variants: &[bool] = if spec.base.psf.is_some() { &[false, true] } else { &[false] };
    let series: Vec<Series> = spec
        .samplers
        .iter()
        .flat_map(|&s| variants.iter().map(move |&f| (s, f)))
        .map(|(s, f)| Series {
            label: label(s, f),
            points: rows
                .iter()
                .filter(|r| r.sampler == s && r.filtered == f && !r.equal_time && r.metrics.rel_mse > 0.0)
                .map(|r| (r.spp, r.wall_s, r.metrics.rel_mse))
                .collect(),
        })
        .filter(|s| !s.points.is_empty())
        .collect();
    if !series.is_empty() {
        eval::convergence_plot(&spec.out.join("convergence.png"), &series)?;
    }
    Ok(())
}

/// A scene's identity for the reference cache: the file name and its size, or the default scene.
pub fn scene_id(path: Option<&Path>) -> String {
    match path {
        Some(p) => {
            let size = std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
            format!(
                "{} ({size} bytes)",
                p.file_name().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().to_string())
            )
        }
        None => "default (embedded cornell.gltf)".to_string(),
    }
}
