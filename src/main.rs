//! The `shadowguide` command line.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context as _, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use shadowguide::bench;
use shadowguide::lights::SamplerKind;
use shadowguide::render::{
    image_io, render_cpu, GpuScene, GuideSettings, PathTracer, PixelFilter, PtSettings, SceneArrays,
};
use shadowguide::scene::{self, Scene};
use shadowguide::vk::{list_devices, Context, ContextOptions, ShaderLibrary};

#[derive(Parser)]
#[command(
    name = "shadowguide",
    version,
    about = "Many-light rendering on Vulkan compute: next-event estimation that learns which lights \
             are visible, per hashed world-space cell",
    long_about = None
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Options shared by every command that uses the GPU.
#[derive(Args, Clone)]
struct GpuArgs {
    /// Vulkan device: an index from `shadowguide devices` or a substring of its name. Default: a
    /// discrete or integrated GPU if there is one, else the CPU device (lavapipe).
    #[arg(long, value_name = "INDEX|NAME")]
    device: Option<String>,
    /// Enable VK_LAYER_KHRONOS_validation and report its messages (also SHADOWGUIDE_VALIDATE=1).
    #[arg(long)]
    validate: bool,
    /// Compile the GLSL in DIR at start-up (includes from DIR/include) instead of using the
    /// embedded SPIR-V: edit sampling code without rebuilding. Start from a copy of `glsl/`.
    #[arg(long, value_name = "DIR")]
    shader_dir: Option<PathBuf>,
}

#[derive(Subcommand)]
enum Command {
    /// Render a glTF scene (default: the embedded Cornell box) to an EXR and a PNG beside it.
    Render(RenderArgs),
    /// List the Vulkan devices with their type, driver and the limits that matter here.
    Devices,
    /// Rays per second of the BVH: primary and diffuse-bounce rays, closest and any hit, on the GPU
    /// and on the CPU twin (all cores), side by side.
    BenchTrace(BenchTraceArgs),
    /// Write one of the built-in generated scenes as glTF.
    Scene(SceneArgs),
}

#[derive(Args)]
struct RenderArgs {
    /// A .gltf or .glb file. Default: the embedded Cornell box (scenes/cornell.gltf).
    scene: Option<PathBuf>,
    /// Output EXR (linear f32); the tonemapped PNG is written beside it with the same name.
    #[arg(long, default_value = "out.exr")]
    out: PathBuf,
    #[arg(long, default_value_t = 512)]
    width: u32,
    #[arg(long, default_value_t = 512)]
    height: u32,
    /// Samples (camera paths) per pixel.
    #[arg(long, default_value_t = 64)]
    spp: u32,
    #[arg(long, default_value_t = 0)]
    seed: u32,
    /// Light sampler for next-event estimation.
    #[arg(long, value_enum, default_value_t = SamplerKind::Hierarchy)]
    sampler: SamplerKind,
    /// Longest path in vertices after the camera, as pbrt-v4: 1 is direct lighting only.
    #[arg(long, default_value_t = 5)]
    max_depth: u32,
    /// Light samples (shadow rays) per path vertex.
    #[arg(long, default_value_t = 1)]
    shadow_rays: u32,
    /// Where camera rays go within their pixel.
    #[arg(long, value_enum, default_value_t = PixelFilter::Box)]
    pixel_filter: PixelFilter,
    /// `lambert`: every material becomes Lambert with its (textured) base colour as albedo,
    /// emission kept — for comparisons with renderers on equal terms.
    #[arg(long, value_enum, default_value_t = Materials::Gltf)]
    materials: Materials,
    /// The camera to render through (by name); default: the file's first, else one framing the scene.
    #[arg(long)]
    camera: Option<String>,
    /// PNG exposure in stops (the EXR is never scaled).
    #[arg(long, default_value_t = 0.0)]
    exposure: f32,
    #[command(flatten)]
    guide: GuideArgs,
    /// Where to render: the Vulkan path tracer, or its CPU twin (the reference renderer).
    #[arg(long, value_enum, default_value_t = Backend::Gpu)]
    backend: Backend,
    #[command(flatten)]
    gpu: GpuArgs,
}

/// The hash grid of partial CDFs, for `--sampler cdf` and `cdf-hierarchy`.
#[derive(Args, Clone)]
#[command(next_help_heading = "Guiding (--sampler cdf, cdf-hierarchy)")]
struct GuideArgs {
    /// Light references per cell: the k of the partial CDF.
    #[arg(long, default_value_t = GuideSettings::default().k)]
    guide_k: u32,
    /// Probability b of sampling the fallback (uniform or hierarchy) instead of the cell's CDF;
    /// every light keeps at least b times its fallback probability, so the estimate is unbiased.
    #[arg(long, default_value_t = GuideSettings::default().b)]
    guide_b: f32,
    /// Cells in the hash table.
    #[arg(long, default_value_t = GuideSettings::default().table_size)]
    guide_table_size: u32,
    /// Linear-probing bound; a lookup that finds no slot within it uses the fallback (counted).
    #[arg(long, default_value_t = GuideSettings::default().max_probe)]
    guide_probe: u32,
    /// Quantize without jitter (shows the cell boundaries that jitter turns into noise).
    #[arg(long)]
    guide_no_jitter: bool,
    /// Make the quantized normal part of a cell's descriptor.
    #[arg(long)]
    guide_normal: bool,
    /// Cells are about this many pixels across where the camera sees them.
    #[arg(long, default_value_t = GuideSettings::default().pixels_per_cell)]
    guide_cell_pixels: f32,
    /// Learning-only iterations at the start; they count toward --spp.
    #[arg(long, default_value_t = 0)]
    guide_warmup: u32,
    /// Leave the warm-up samples out of the image (by default they are kept: they are unbiased).
    #[arg(long)]
    guide_discard_warmup: bool,
}

impl GuideArgs {
    fn settings(&self) -> GuideSettings {
        GuideSettings {
            table_size: self.guide_table_size,
            k: self.guide_k,
            max_probe: self.guide_probe,
            b: self.guide_b,
            jitter: !self.guide_no_jitter,
            normal: self.guide_normal,
            pixels_per_cell: self.guide_cell_pixels,
            warmup: self.guide_warmup,
            discard_warmup: self.guide_discard_warmup,
            ..GuideSettings::default()
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Backend {
    Gpu,
    Cpu,
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Materials {
    /// glTF metallic-roughness (GGX specular, Lambert diffuse).
    Gltf,
    /// Lambert with the base colour.
    Lambert,
}

#[derive(Args)]
struct BenchTraceArgs {
    /// A .gltf or .glb file. Default: the embedded Cornell box.
    scene: Option<PathBuf>,
    /// Primary rays are a WIDTH × WIDTH grid.
    #[arg(long, default_value_t = 1024)]
    width: u32,
    /// Timed repetitions per measurement (the median is reported).
    #[arg(long, default_value_t = 3)]
    repeat: u32,
    #[arg(long)]
    camera: Option<String>,
    #[command(flatten)]
    gpu: GpuArgs,
}

#[derive(Args)]
struct SceneArgs {
    /// One of the built-in scenes (`scenes/` holds the committed ones; `terrain`, 1M triangles, is
    /// for benchmarks and generated on demand).
    #[arg(value_parser = clap::builder::PossibleValuesParser::new(
        scene::generate::NAMES.iter().chain(scene::generate::ON_DEMAND)
    ))]
    name: String,
    /// Output .gltf file.
    #[arg(long)]
    out: PathBuf,
}

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(a) => render(a),
        Command::Devices => devices(),
        Command::BenchTrace(a) => bench_trace(a),
        Command::Scene(a) => write_scene(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn load_scene(path: Option<&Path>) -> Result<Scene> {
    let scene = match path {
        Some(p) => scene::load_gltf(p)?,
        None => scene::default_scene()?,
    };
    for w in &scene.warnings {
        eprintln!("warning: {w}");
    }
    Ok(scene)
}

fn gpu_context(args: &GpuArgs) -> Result<(Context, ShaderLibrary)> {
    let ctx = Context::new(&ContextOptions::from_cli(args.validate, args.device.clone()))?;
    let shaders = ShaderLibrary::from_option(args.shader_dir.as_deref())?;
    Ok((ctx, shaders))
}

/// Validation messages are errors for the user too: say how many there were.
fn check_validation(ctx: &Context) -> Result<()> {
    let problems = ctx.validation().problems();
    anyhow::ensure!(problems == 0, "the Vulkan validation layer reported {problems} problem(s); see the log above");
    Ok(())
}

fn progress_bar(total: u64, what: &str, unit: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{msg}} [{{bar:40}}] {{pos}}/{{len}} {unit}, {{elapsed}} elapsed, ETA {{eta}}"
        ))
        .unwrap()
        .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

fn render(args: RenderArgs) -> Result<()> {
    let scene = load_scene(args.scene.as_deref())?;
    let camera = scene.camera(args.camera.as_deref())?;
    let build = Instant::now();
    let arrays = SceneArrays::build(&scene)?;
    eprintln!(
        "{} triangles, {} lights, BVH {} nodes (depth {}) in {:.0} ms",
        scene.triangles.len(),
        arrays.light_count(),
        arrays.bvh.nodes.len(),
        arrays.bvh.depth,
        build.elapsed().as_secs_f64() * 1e3,
    );
    anyhow::ensure!(
        arrays.light_count() > 0,
        "the scene has no lights: no emissive triangles (emissiveFactor > 0) and no \
         KHR_lights_punctual point or spot lights; it would render black"
    );
    let settings = PtSettings {
        width: args.width,
        height: args.height,
        spp: args.spp,
        seed: args.seed,
        max_depth: args.max_depth,
        shadow_rays: args.shadow_rays,
        sampler: args.sampler,
        pixel_filter: args.pixel_filter,
        lambert_only: args.materials == Materials::Lambert,
        guide: args.guide.settings(),
    };
    settings.check()?;
    let (result, stats) = match args.backend {
        Backend::Gpu => {
            let (ctx, shaders) = gpu_context(&args.gpu)?;
            eprintln!("on {}", ctx.info().name);
            let gpu_scene = GpuScene::upload_arrays(&ctx, arrays)?;
            let tracer = PathTracer::new(&ctx, &shaders)?;
            let bar = progress_bar(args.spp as u64, "render (GPU)", "spp");
            let out = tracer.render(&gpu_scene, &camera, &settings, false, |done, _| bar.set_position(done as u64))?;
            bar.finish_and_clear();
            check_validation(&ctx)?;
            out
        }
        Backend::Cpu => {
            eprintln!("on the CPU, {} threads", rayon::current_num_threads());
            let bar = progress_bar(args.spp as u64, "render (CPU)", "spp");
            let out = render_cpu(&arrays, &camera, &settings, |done, _| bar.set_position(done as u64))?;
            bar.finish_and_clear();
            out
        }
    };
    let seconds = stats.seconds;
    if let Some(g) = stats.guide {
        eprintln!(
            "guide: {} cells ({:.2}% of the table), {} lookups gave up, {} visible samples found their cell full",
            g.cells,
            100.0 * g.fill_ratio,
            g.give_ups,
            g.full_drops
        );
    }
    let image = result.image();
    image_io::check_finite(&image)?;
    let png = image_io::png_beside(&args.out);
    image_io::write_exr(&image, &args.out)?;
    image_io::write_png(&image, &png, args.exposure)?;
    let paths = args.width as f64 * args.height as f64 * args.spp as f64;
    eprintln!(
        "{}×{} at {} spp, sampler {}, in {:.2} s: {:.3} M paths/s, {:.3} M shadow rays/s; wrote {} and {}",
        args.width,
        args.height,
        args.spp,
        args.sampler.name(),
        seconds,
        paths / seconds / 1e6,
        result.shadow_rays / seconds / 1e6,
        args.out.display(),
        png.display()
    );
    Ok(())
}

fn devices() -> Result<()> {
    let devices = list_devices()?;
    if devices.is_empty() {
        println!("no Vulkan devices (on Debian: apt-get install mesa-vulkan-drivers)");
    }
    for d in devices {
        println!("{}: {} — {}, Vulkan {}", d.index, d.name, d.type_name(), d.api_string());
        println!("   driver: {}", d.driver);
        println!(
            "   maxStorageBufferRange {} MiB, workgroup ≤ {} invocations, groups ≤ {:?}, subgroup {}",
            d.max_storage_buffer_range / (1 << 20),
            d.max_workgroup_invocations,
            d.max_workgroup_count,
            d.subgroup_size
        );
        println!(
            "   timestamps {} ns/tick, {} valid bits; device-local heap {:.1} GiB",
            d.timestamp_period_ns,
            d.timestamp_valid_bits,
            d.heap_bytes as f64 / (1u64 << 30) as f64
        );
        match &d.unsupported {
            Some(why) => println!("   cannot run shadowguide: {why}"),
            None => println!("   usable"),
        }
    }
    Ok(())
}

fn bench_trace(args: BenchTraceArgs) -> Result<()> {
    let scene = load_scene(args.scene.as_deref())?;
    let camera = scene.camera(args.camera.as_deref())?;
    let (ctx, shaders) = gpu_context(&args.gpu)?;
    let report = bench::bench_trace(&ctx, &shaders, &scene, &camera, args.width, args.repeat.max(1))?;
    check_validation(&ctx)?;
    print!("{report}");
    Ok(())
}

fn write_scene(args: SceneArgs) -> Result<()> {
    let text = scene::generate::generate(&args.name).with_context(|| format!("no built-in scene {:?}", args.name))?;
    std::fs::write(&args.out, text).with_context(|| format!("writing {}", args.out.display()))?;
    eprintln!("wrote {}", args.out.display());
    Ok(())
}
