//! The `shadowguide` command line.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context as _, Result};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

mod cli;

use cli::{BackendArg, PatternArg, PixelFilterArg, RouletteArg, SamplerArg};
use shadowguide::bench::{self, suite};
use shadowguide::compare::{self, CompareSpec, ReferenceSpec};
use shadowguide::eval;
use shadowguide::film;
use shadowguide::guide::GuideSettings;
use shadowguide::lights::SamplerKind;
use shadowguide::psf::PsfSettings;
use shadowguide::render::{list_devices, load_probe, Backend, Engine, GpuOptions, PtSettings, PtStats, Roulette};
use shadowguide::scene::{self, Scene};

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
    /// Loads per second on the device by access path (storage buffer, device address, uniform and
    /// storage texel buffers, uniform buffer, shared memory, one index for all lanes, private
    /// array): what a traversal's memory layout should be chosen by.
    BenchLoads(BenchLoadsArgs),
    /// Write one of the built-in generated scenes as glTF.
    Scene(SceneArgs),
    /// Render every sampler at every spp (and at equal time) against a reference: metrics,
    /// EXRs, a side-by-side figure with zoomed crops and a convergence plot.
    ///
    /// The table gives relMSE, MAPE, flux bias, time and throughput per row; with `oracle` among
    /// the samplers, each row's relMSE and MAPE over the oracle's (the MAPE ratio is the steadier:
    /// the oracle's relMSE is set by its own rare fireflies).
    Compare(CompareArgs),
    /// The fixed suite (maze and street × samplers × 16 and 64 spp): one markdown table.
    Bench(BenchArgs),
    /// Paths per second of whole renders on every built-in scene, the GPU beside the CPU twin,
    /// with GPU milliseconds per pass; with --sweeps, the cost per path from 64k to 4M paths per
    /// iteration and from 10 to 100k lights (emitting triangles, then points).
    BenchThroughput(BenchThroughputArgs),
}

/// How every path-traced image is made (shared by render, compare and bench).
#[derive(Args, Clone)]
struct FilmArgs {
    #[arg(long, default_value_t = 512)]
    width: u32,
    #[arg(long, default_value_t = 512)]
    height: u32,
    #[arg(long, default_value_t = 0)]
    seed: u32,
    /// Longest path in vertices after the camera, as pbrt-v4: 1 is direct lighting only.
    #[arg(long, default_value_t = 5)]
    max_depth: u32,
    /// Light samples (shadow rays) per path vertex, their lights one systematic sample of the
    /// sampler's pmf (the first's number plus k/K, the first's stratified over the pixel's
    /// samples; with `power` K numbers of their own, as a step leaves the alias table's coin alone).
    #[arg(long, default_value_t = 1)]
    shadow_rays: u32,
    /// Where camera rays go within their pixel.
    #[arg(long, value_enum, default_value_t = PixelFilterArg::Box)]
    pixel_filter: PixelFilterArg,
    /// How the paths draw their random numbers (the guided samplers with --guide-no-split draw
    /// independent ones).
    #[arg(long, value_enum, default_value_t = PatternArg::Sobol)]
    sampler_pattern: PatternArg,
    /// Sample triangle and quad lights that look large from the shading point uniformly in the
    /// solid angle they subtend (Arvo's spherical triangles; a rectangle by Ureña's map, another
    /// parallelogram as its two halves) instead of by area: on the Cornell box's rectangle 5% less
    /// error at direct light and 9% less at depth 3 (16 spp), for 14–33% more time on the CPU twin
    /// and 5–10% on lavapipe, so off by default.
    #[arg(long)]
    solid_angle_lights: bool,
    /// Russian roulette from vertex --roulette-start on: a path whose throughput's largest channel β is
    /// below 1 goes on with probability √β (Cycles' rule) or β (pbrt-v4's), reweighted by its
    /// inverse.
    #[arg(long, value_enum, default_value_t = RouletteArg::Sqrt)]
    roulette: RouletteArg,
    /// The first vertex (1: the camera ray's hit) after which roulette may end a path.
    #[arg(long, default_value_t = Roulette::DEFAULT_START, value_parser = clap::value_parser!(u32).range(1..=Roulette::MAX_START as i64))]
    roulette_start: u32,
    /// `lambert`: every material becomes Lambert with its (textured) base colour as albedo,
    /// emission kept — for comparisons with renderers on equal terms.
    #[arg(long, value_enum, default_value_t = Materials::Gltf)]
    materials: Materials,
    /// The camera to render through (by name); default: the file's first, else one framing the scene.
    #[arg(long)]
    camera: Option<String>,
    #[command(flatten)]
    guide: GuideArgs,
    #[command(flatten)]
    psf: PsfArgs,
    /// Where to render: the Vulkan path tracer, its CPU twin (the reference renderer), or `auto`:
    /// a hardware GPU, else whichever of the CPU device (lavapipe) and the twin is faster here.
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    backend: BackendArg,
    #[command(flatten)]
    gpu: GpuArgs,
}

impl FilmArgs {
    fn settings(&self, sampler: SamplerKind, spp: u32) -> PtSettings {
        PtSettings {
            width: self.width,
            height: self.height,
            spp,
            seed: self.seed,
            max_depth: self.max_depth,
            shadow_rays: self.shadow_rays,
            sampler,
            pixel_filter: self.pixel_filter.into(),
            pattern: self.sampler_pattern.into(),
            solid_angle_lights: self.solid_angle_lights,
            roulette: Roulette { survival: self.roulette.into(), start: self.roulette_start },
            lambert_only: self.materials == Materials::Lambert,
            guide: self.guide.settings(),
            psf: self.psf.settings(),
        }
    }
}

#[derive(Args)]
struct RenderArgs {
    /// A .gltf or .glb file. Default: the embedded Cornell box (scenes/cornell.gltf).
    scene: Option<PathBuf>,
    /// Output EXR (linear f32); the tonemapped PNG is written beside it with the same name.
    #[arg(long, default_value = "out.exr")]
    out: PathBuf,
    /// Samples (camera paths) per pixel.
    #[arg(long, default_value_t = 64)]
    spp: u32,
    /// Light sampler for next-event estimation.
    #[arg(long, value_enum, default_value_t = SamplerArg::CdfHierarchy)]
    sampler: SamplerArg,
    /// PNG exposure in stops (the EXR is never scaled).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true, value_parser = finite_stops)]
    exposure: f32,
    /// Time every GPU pass (timestamp queries): print a table and write a Chrome trace
    /// (OUT.trace.json, opens in Perfetto).
    #[arg(long)]
    profile: bool,
    #[command(flatten)]
    film: FilmArgs,
}

#[derive(Args)]
struct CompareArgs {
    /// A .gltf or .glb file. Default: the embedded Cornell box.
    scene: Option<PathBuf>,
    /// Samplers to compare, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "uniform,power,hierarchy,cdf-hierarchy")]
    samplers: Vec<SamplerArg>,
    /// Sample counts, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "16,64")]
    spp: Vec<u32>,
    /// Also render each sampler for this many seconds (at the spp its measured speed affords).
    #[arg(long, value_name = "SECONDS", value_parser = positive_seconds)]
    equal_time: Option<f64>,
    /// A trusted reference EXR; otherwise one is rendered (and cached in --out).
    #[arg(long, conflicts_with = "reference_spp")]
    reference: Option<PathBuf>,
    /// Samples per pixel of the rendered reference.
    #[arg(long, default_value_t = 1024)]
    reference_spp: u32,
    /// Sampler of the rendered reference (any unbiased one converges to the same image).
    #[arg(long, value_enum, default_value_t = SamplerArg::Hierarchy)]
    reference_sampler: SamplerArg,
    /// Output folder: EXRs, metrics.json, side-by-side.png, convergence.png.
    #[arg(long)]
    out: PathBuf,
    /// Time every GPU pass; per-render pass tables and Chrome traces.
    #[arg(long)]
    profile: bool,
    #[command(flatten)]
    film: FilmArgs,
}

#[derive(Args)]
struct BenchArgs {
    /// Output folder for the renders behind the table.
    #[arg(long, default_value = "bench-out")]
    out: PathBuf,
    /// Image size of the suite.
    #[arg(long, default_value_t = 320)]
    width: u32,
    #[arg(long, default_value_t = 200)]
    height: u32,
    /// Reference samples per pixel.
    #[arg(long, default_value_t = 1024)]
    reference_spp: u32,
    /// Where to render; `auto`: a hardware GPU, else whichever backend is faster here.
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    backend: BackendArg,
    #[command(flatten)]
    gpu: GpuArgs,
}

#[derive(Args)]
struct BenchThroughputArgs {
    /// Image size of the scene table (and of the lights sweep).
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..))]
    width: u32,
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..))]
    height: u32,
    /// Samples per pixel of each render (the sweeps of paths render one).
    #[arg(long, default_value_t = 4)]
    spp: u32,
    /// Longest path, as `render`'s (the lights sweep is direct light: 1).
    #[arg(long, default_value_t = 5)]
    max_depth: u32,
    /// Samplers of the scene table, comma-separated; each row's time is also given relative to
    /// the first's (the default pair shows what the guide costs). The sweeps use the last.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "hierarchy,cdf-hierarchy")]
    samplers: Vec<SamplerArg>,
    /// Renders per measurement; the median wall time is reported. The scene table renders in
    /// rounds (every sampler on every backend once, in turn), and its time over the first
    /// sampler's is the median of the rounds' ratios: a drifting machine moves both alike.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    repeat: u32,
    /// Only this backend (default, or `auto`: both, side by side).
    #[arg(long, value_enum)]
    backend: Option<BackendArg>,
    /// Also the scaling sweeps: Cornell at 256² to 2048² (64k to 4M paths per iteration) and a
    /// grid of 10 to 100k lights over a floor, as emitting triangles and as point lights (whose
    /// geometry stays the floor's: what the light count costs next-event estimation alone).
    #[arg(long)]
    sweeps: bool,
    /// Also render each built-in scene with Blender Cycles (CPU, light tree, as many threads as
    /// the twin) through this Python, one that has Blender's `bpy` module (`pip install
    /// bpy==5.0.1` for Python 3.11), and give every row's paths/s over Cycles'.
    #[arg(long, value_name = "PYTHON")]
    cycles: Option<PathBuf>,
    #[command(flatten)]
    gpu: GpuArgs,
}

/// The hash grid of partial CDFs, for `--sampler cdf` and `cdf-hierarchy`.
#[derive(Args, Clone)]
#[command(next_help_heading = "Guiding (--sampler cdf, cdf-hierarchy)")]
struct GuideArgs {
    /// Light references per cell: the k of the partial CDF (at most one more than the scene has lights).
    #[arg(long, default_value_t = GuideSettings::default().k)]
    guide_k: u32,
    /// Probability b of sampling the fallback (uniform or hierarchy) instead of the cell's CDF:
    /// the smallest b a cell may learn until it is confident (see --guide-confident-samples;
    /// every cell's b with --guide-fixed-b). Every light keeps at least its cell's b times its
    /// fallback probability, so the estimate is unbiased.
    #[arg(long, default_value_t = GuideSettings::default().b)]
    guide_b: f32,
    /// The smallest b a confident cell may learn (at most --guide-b). Default: 0.05, or --guide-b
    /// where that is smaller.
    #[arg(long)]
    guide_b_confident: Option<f32>,
    /// A cell is confident once its lights have seen this many samples each on average: its
    /// second-moment estimates are then trusted below --guide-b (with fewer, they pick too small
    /// a b too often; measured: the maze's direct light 1.25× less error, the rest within 1.5%).
    #[arg(long, default_value_t = GuideSettings::default().confident_samples)]
    guide_confident_samples: u32,
    /// Cells in the hash table.
    #[arg(long, default_value_t = GuideSettings::default().table_size)]
    guide_table_size: u32,
    /// Linear-probing bound; a lookup that finds no slot within it uses the fallback (counted).
    #[arg(long, default_value_t = GuideSettings::default().max_probe)]
    guide_probe: u32,
    /// Jitter each position in its tangent plane by up to a cell before quantizing, on learning
    /// and on sampling (the talk's stochastic interpolation: cell boundaries become noise). Off by
    /// default: the estimate is unbiased either way, and jitter spreads each cell's learning over
    /// twice its width (measured: 20% more error on the maze, nothing gained elsewhere)
    #[arg(long)]
    guide_jitter: bool,
    /// Leave the normal's bucket (dominant axis and sign) out of a cell's descriptor: the two
    /// sides of a wall, the floor and the wall beside it then share cells (measured: 1.23× more
    /// error on the punctual scene and 1.30× on the street, the rest within 2%).
    #[arg(long)]
    guide_no_normal: bool,
    /// Make the incident direction (dominant axis and sign) part of a cell's descriptor: glossy
    /// surfaces see different lights from different sides.
    #[arg(long)]
    guide_direction: bool,
    /// Make the BSDF layer (diffuse- or glossy-dominated) part of a cell's descriptor.
    #[arg(long)]
    guide_layer: bool,
    /// One set of cells learned by every pixel, with independent random numbers, instead of two
    /// checkerboard halves of the pixels that learn for each other with low-discrepancy numbers.
    #[arg(long)]
    guide_no_split: bool,
    /// Keep --guide-b in every cell instead of letting each cell choose its b by the second
    /// moments its samples estimate for each candidate (0.05 … 1).
    #[arg(long)]
    guide_fixed_b: bool,
    /// Keep looking up and learning cells after every cell has chosen b = 1 (by default the
    /// fallback then renders the rest of the samples alone: the same samples at its cost; the
    /// render's guide line says from which sample on).
    #[arg(long)]
    guide_never_step_aside: bool,
    /// Cells where the camera sees a glossy surface with a narrow lobe (glTF roughness below 0.5)
    /// as big as on a diffuse one, instead of a quarter of their edge and split by the incident
    /// direction (measured: the glossy hall's direct light 1.77× less error with the finer cells at
    /// 16 spp, 2.18× at 64; they cost it 5–15% more time past direct light).
    #[arg(long)]
    guide_same_cells_for_glossy: bool,
    /// Cells are about this many pixels across where the camera sees them. Default: 64, or two
    /// thirds of the image's shorter side where that is less (on a small image 64-pixel cells would span
    /// most of the view; measured at 80×50: 5–16% less error on four of the seven built-in scenes,
    /// the street within 2%, the rest unchanged).
    #[arg(long)]
    guide_cell_pixels: Option<f32>,
    /// Learning iterations at the start, with --guide-warmup-shadow-rays; they count toward
    /// --spp. Default: 1 when --spp is at least 2 (the first iteration has no CDF to sample with).
    #[arg(long)]
    guide_warmup: Option<u32>,
    /// Leave the warm-up samples out of the image (by default they are kept: they are unbiased).
    #[arg(long)]
    guide_discard_warmup: bool,
    /// Shadow rays per vertex in the warm-up iterations (at least --shadow-rays, at most the
    /// scene's number of lights): more for the first CDFs to learn from. Their lights are one
    /// systematic sample of the pmf they are drawn with (the first ray's number plus k/N), not N draws.
    #[arg(long, default_value_t = GuideSettings::default().warmup_shadow_rays)]
    guide_warmup_shadow_rays: u32,
    /// Make each cell's q proportional to each light's mean contribution instead of the root of
    /// its mean squared contribution (the default: the variance-optimal selection for one sample;
    /// measured 1.08× less error on the maze, 1.02× at 8 paths of length 4, the rest within 1%).
    #[arg(long)]
    guide_q_mean: bool,
    /// Let the cells learn each light's contribution without the BSDF, cos · L / p(x), instead of
    /// through it, f · cos · L / p(x) (the default: on glossy surfaces the lights in the
    /// reflection lobe; measured 1.40× less error on the glossy hall, 1.17× on the street, the
    /// rest within 0.5%). --guide-direction adds where the BSDF looks from to the descriptor.
    #[arg(long)]
    guide_no_bsdf: bool,
    /// Photons per learning iteration (the talk's "light paths (photons)"; 0: off, the default): each is emitted
    /// from a light chosen by power, traced to its first hit, and the cells there learn its light
    /// as a visible NEE sample of that point would teach them, on top of what the camera paths
    /// learn. Measured more error than without on every built-in scene but the glossy hall at
    /// equal spp (README, "Photons"): a camera path's sample is one from where the camera sees, a
    /// photon's one from where the light reaches.
    #[arg(long, default_value_t = 0)]
    guide_photons: u32,
}

impl GuideArgs {
    fn settings(&self) -> GuideSettings {
        GuideSettings {
            table_size: self.guide_table_size,
            k: self.guide_k,
            max_probe: self.guide_probe,
            b: self.guide_b,
            b_confident: self.guide_b_confident.unwrap_or(GuideSettings::default().b_confident.min(self.guide_b)),
            confident_samples: self.guide_confident_samples,
            jitter: self.guide_jitter,
            normal: !self.guide_no_normal,
            direction: self.guide_direction,
            layer: self.guide_layer,
            split: !self.guide_no_split,
            learn_b: !self.guide_fixed_b,
            step_aside: !self.guide_never_step_aside,
            fine_glossy: !self.guide_same_cells_for_glossy,
            pixels_per_cell: self.guide_cell_pixels,
            warmup: self.guide_warmup,
            discard_warmup: self.guide_discard_warmup,
            warmup_shadow_rays: self.guide_warmup_shadow_rays,
            q_rms: !self.guide_q_mean,
            bsdf: !self.guide_no_bsdf,
            photons: self.guide_photons,
            ..GuideSettings::default()
        }
    }
}

/// Path space filtering: off unless asked for (it trades noise for bias).
#[derive(Args, Clone)]
#[command(next_help_heading = "Path space filtering (--path-space-filter)")]
struct PsfArgs {
    /// Filter in path space (Binder, Fricke and Keller 2019; the talk's "partial CDF with path
    /// space filtering"): at each path's first vertex that is diffuse enough, the light it gathers
    /// beyond it is pooled in a jittered world-space cell of a few pixels, as irradiance (over the
    /// albedo), and the pixel receives the cell's irradiance times its own albedo. Far less noise after the first
    /// bounce; biased (light leaks across a cell), so off by default. `compare` renders every
    /// sampler with and without it, against an unfiltered reference.
    #[arg(long)]
    path_space_filter: bool,
    /// Cells are this many pixels across where the camera sees them (between half of it and all
    /// of it: levels of detail are powers of two). Smaller: less bias, more noise.
    #[arg(long, default_value_t = PsfSettings::default().cell_pixels, value_name = "PIXELS")]
    psf_cell_pixels: f32,
    /// Leave the normal's bucket (dominant axis and sign) out of a cell's descriptor: the two
    /// walls of a corner then share their light.
    #[arg(long)]
    psf_no_normal: bool,
    /// Make the incident direction's bucket part of a cell's descriptor.
    #[arg(long)]
    psf_direction: bool,
    /// Quantize positions as they are instead of jittered by up to a cell in the tangent plane
    /// (anew every sample): cell boundaries then show as blocks.
    #[arg(long)]
    psf_no_jitter: bool,
    /// A vertex is diffuse enough to filter at from this glTF roughness on (0..1); a path filters
    /// at its first such vertex, or not at all.
    #[arg(long, default_value_t = PsfSettings::default().min_roughness, value_name = "ROUGHNESS")]
    psf_min_roughness: f32,
}

impl PsfArgs {
    fn settings(&self) -> Option<PsfSettings> {
        self.path_space_filter.then(|| PsfSettings {
            cell_pixels: self.psf_cell_pixels,
            normal: !self.psf_no_normal,
            direction: self.psf_direction,
            jitter: !self.psf_no_jitter,
            min_roughness: self.psf_min_roughness,
            ..PsfSettings::default()
        })
    }
}

#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Materials {
    /// glTF metallic-roughness (GGX specular, Lambert diffuse).
    Gltf,
    /// Lambert with the base colour.
    Lambert,
}

#[derive(Args)]
struct BenchLoadsArgs {
    /// Words of data the loads pick from (a power of two; 2^20 words = 4 MiB, beyond the caches).
    #[arg(long, default_value_t = 1 << 20)]
    words: u32,
    /// Invocations per dispatch.
    #[arg(long, default_value_t = 1 << 18, value_parser = clap::value_parser!(u32).range(1..))]
    invocations: u32,
    /// Dependent loads per invocation.
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..))]
    loads: u32,
    /// Timed dispatches per access path (the median is reported).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..))]
    repeat: u32,
    #[command(flatten)]
    gpu: GpuArgs,
}

#[derive(Args)]
struct BenchTraceArgs {
    /// A .gltf or .glb file. Default: the embedded Cornell box.
    scene: Option<PathBuf>,
    /// Primary rays are a WIDTH × WIDTH grid.
    #[arg(long, default_value_t = 1024, value_parser = clap::value_parser!(u32).range(1..))]
    width: u32,
    /// Timed repetitions per measurement (the median is reported).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..))]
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
        scene::builtin::NAMES.iter().chain(scene::builtin::ON_DEMAND)
    ))]
    name: String,
    /// Output .gltf file (glTF 2.0 as JSON, its buffers embedded).
    #[arg(long, value_parser = gltf_path)]
    out: PathBuf,
}

/// A name for a written scene: `.gltf`, or no extension (a `.glb` or `.obj` name would hold JSON
/// glTF under a name that says otherwise).
fn gltf_path(text: &str) -> Result<PathBuf, String> {
    let path = PathBuf::from(text);
    match path.extension() {
        Some(e) if !e.eq_ignore_ascii_case("gltf") => {
            Err("the scene is written as glTF 2.0 JSON with its buffers embedded: name it .gltf".to_string())
        }
        _ => Ok(path),
    }
}

/// An exposure in stops: any finite number (NaN or an infinity would write a black or white PNG).
fn finite_stops(text: &str) -> Result<f32, String> {
    match text.parse::<f32>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err("an exposure must be a finite number of stops".to_string()),
        Err(e) => Err(e.to_string()),
    }
}

/// A time budget: a finite number of seconds above 0 (0 or NaN had given every sampler one
/// sample, an infinity a render that never ends).
fn positive_seconds(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(_) => Err("a time budget must be a finite number of seconds above 0".to_string()),
        Err(e) => Err(e.to_string()),
    }
}

fn main() -> ExitCode {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(a) => render(a),
        Command::Devices => devices(),
        Command::BenchTrace(a) => bench_trace(a),
        Command::BenchLoads(a) => bench_loads(a),
        Command::Scene(a) => write_scene(a),
        Command::Compare(a) => compare(a),
        Command::Bench(a) => bench_suite(a),
        Command::BenchThroughput(a) => bench_throughput(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", describe(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes, each said once (some messages already quote their cause).
fn describe(e: &anyhow::Error) -> String {
    let mut out = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !out.contains(&c) {
            out.push_str(": ");
            out.push_str(&c);
        }
    }
    out
}

fn load_scene(path: Option<&Path>) -> Result<Scene> {
    let scene = match path {
        Some(p) => scene::load_gltf(p)?,
        None => scene::default_scene()?,
    };
    let file = path.map_or_else(|| "the embedded scene".to_string(), |p| p.display().to_string());
    for w in &scene.warnings {
        eprintln!("warning: {file}: {w}");
    }
    Ok(scene)
}

impl GpuArgs {
    fn options(&self) -> GpuOptions {
        GpuOptions { device: self.device.clone(), validate: self.validate, shader_dir: self.shader_dir.clone() }
    }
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

/// The engine for `--backend` and the backend to render `settings` on: `auto` opens the device
/// (the CPU twin where none opens) and asks `compare::auto_backend`, with one line saying which and
/// why. `needs_gpu` (GPU timings asked for): `auto` means the device.
fn engine_for(
    arg: BackendArg,
    scene: &Scene,
    camera: &scene::Camera,
    settings: &PtSettings,
    gpu: &GpuArgs,
    needs_gpu: bool,
) -> Result<(Engine, Backend)> {
    if let Some(backend) = arg.fixed() {
        return Ok((engine(scene, backend, gpu)?, backend));
    }
    if needs_gpu {
        return Ok((engine(scene, Backend::Gpu, gpu)?, Backend::Gpu));
    }
    let engine = match engine(scene, Backend::Gpu, gpu) {
        Ok(e) => e,
        Err(e) => {
            eprintln!("backend auto: no Vulkan device ({}); the CPU twin renders", describe(&e));
            return Ok((Engine::open(scene, Backend::Cpu, &gpu.options())?, Backend::Cpu));
        }
    };
    let choice = compare::auto_backend(&engine, camera, settings)?;
    let (backend, why) = (choice.backend, choice.reason);
    let name = match backend {
        Backend::Gpu => "the Vulkan device",
        Backend::Cpu => "the CPU twin",
    };
    eprintln!("backend auto: {name} renders: {why} (--backend gpu|cpu chooses)");
    Ok((engine, backend))
}

/// The scene's arrays on the requested backend.
fn engine(scene: &Scene, backend: Backend, gpu: &GpuArgs) -> Result<Engine> {
    let engine = Engine::open(scene, backend, &gpu.options())?;
    let arrays = engine.arrays();
    eprintln!(
        "{} triangles, {} lights, BVH {} 4-wide nodes (binary depth {}) built in {:.0} ms; on {}",
        scene.triangles.len(),
        arrays.light_count(),
        arrays.bvh.wide.len(),
        arrays.bvh.depth,
        arrays.bvh.build_time.as_secs_f64() * 1e3,
        engine.device_name()
    );
    if let Some(w) = arrays.emitters_on_surfaces_warning(|m| scene.materials[m as usize].name.clone()) {
        eprintln!("warning: {w}");
    }
    Ok(engine)
}

fn print_guide_stats(stats: &PtStats, settings: &PtSettings) {
    if let Some(g) = stats.guide {
        // The cell size is the image's unless asked for (`GuideSettings::cell_pixels`): say which.
        let pixels = settings.guide.cell_pixels(settings.width, settings.height);
        let why = if settings.guide.pixels_per_cell.is_some() {
            ""
        } else if pixels < shadowguide::guide::CELL_PIXELS {
            " (two thirds of the image's shorter side: under the default 64)"
        } else {
            " (the default)"
        };
        let photons = match settings.guide.photons {
            0 => String::new(),
            n => format!("; {n} photons per learning iteration learned into them too"),
        };
        eprintln!("guide: {g}; cells {pixels:.0} pixels across where the camera sees them{why}{photons}");
    }
    if let Some(p) = stats.psf {
        eprintln!("path space filter: {p}");
    }
}

fn render(args: RenderArgs) -> Result<()> {
    film::check_output(&args.out)?;
    let scene = load_scene(args.scene.as_deref())?;
    let camera = scene.camera(args.film.camera.as_deref())?;
    let settings = args.film.settings(args.sampler.into(), args.spp);
    settings.check()?;
    let (engine, backend) = engine_for(args.film.backend, &scene, &camera, &settings, &args.film.gpu, args.profile)?;
    anyhow::ensure!(!args.profile || backend == Backend::Gpu, "--profile times GPU passes: use --backend gpu");
    let bar = progress_bar(args.spp as u64, "render", "spp");
    let (result, stats) =
        engine.render_on(backend, &camera, &settings, args.profile, |done, _| bar.set_position(done as u64))?;
    bar.finish_and_clear();
    let seconds = stats.seconds;
    print_guide_stats(&stats, &settings);
    if settings.guide_has_nothing_to_learn(engine.arrays().light_count()) {
        eprintln!("guide: {}", PtSettings::NOTHING_TO_LEARN);
    }
    let image = result.image();
    film::check_finite(&image)?;
    let png = film::png_beside(&args.out);
    film::write_exr(&image, &args.out)?;
    film::write_png(&image, &png, args.exposure)?;
    if args.profile {
        let trace = args.out.with_extension("trace.json");
        eval::write_chrome_trace(&trace, &stats.passes)?;
        println!("GPU time per pass ({} spp):\n\n{}", args.spp, eval::pass_table(&stats.passes));
        eprintln!("wrote {}", trace.display());
    }
    let paths = args.film.width as f64 * args.film.height as f64 * args.spp as f64;
    eprintln!(
        "{}×{} at {} spp, sampler {}, in {:.2} s: {:.3} M paths/s, {:.3} M shadow rays/s; wrote {} and {}",
        args.film.width,
        args.film.height,
        args.spp,
        settings.sampler.name(),
        seconds,
        paths / seconds / 1e6,
        result.shadow_rays / seconds / 1e6,
        args.out.display(),
        png.display()
    );
    Ok(())
}

fn compare(args: CompareArgs) -> Result<()> {
    let scene = load_scene(args.scene.as_deref())?;
    let camera = scene.camera(args.film.camera.as_deref())?;
    let base = args.film.settings(SamplerKind::Hierarchy, 1);
    base.check()?;
    let (engine, backend) = engine_for(args.film.backend, &scene, &camera, &base, &args.film.gpu, args.profile)?;
    let spec = CompareSpec {
        scene_id: compare::scene_id(args.scene.as_deref()),
        samplers: args.samplers.into_iter().map(SamplerKind::from).collect(),
        spps: args.spp,
        equal_time: args.equal_time,
        reference: match args.reference {
            Some(p) => ReferenceSpec::File(p),
            None => ReferenceSpec::Render { spp: args.reference_spp, sampler: args.reference_sampler.into() },
        },
        out: args.out,
        profile: args.profile,
        backend,
        base,
    };
    let result = run_compare(&engine, &camera, &spec, "")?;
    println!("{}", result.table);
    eprintln!("wrote {}", spec.out.display());
    Ok(())
}

/// `compare` with a progress bar per render and its log lines above the bars.
fn run_compare(
    engine: &Engine,
    camera: &scene::Camera,
    spec: &CompareSpec,
    prefix: &str,
) -> Result<compare::Comparison> {
    let bar = progress_bar(1, "", "spp");
    let prefix = if prefix.is_empty() { String::new() } else { format!("{prefix}: ") };
    let result = compare::compare(
        engine,
        camera,
        spec,
        compare::Progress {
            log: &mut |line| bar.println(format!("{prefix}{line}")),
            render: &mut |label, done, total| {
                bar.set_message(format!("{prefix}{label}"));
                bar.set_length(total as u64);
                bar.set_position(done as u64);
            },
        },
    );
    bar.finish_and_clear();
    result
}

fn bench_suite(args: BenchArgs) -> Result<()> {
    let mut lines = String::new();
    for entry in suite::SUITE {
        let name = entry.name;
        let text = scene::builtin::generate(name).context("built-in scene")?;
        let scene = scene::load_gltf_slice(text.as_bytes(), None)?;
        let camera = scene.camera(None)?;
        let base = suite::base_settings(args.width, args.height);
        let (engine, run_on) = engine_for(args.backend, &scene, &camera, &base, &args.gpu, false)?;
        let spec = CompareSpec {
            scene_id: format!("{name} (built-in)"),
            samplers: entry.samplers.to_vec(),
            spps: entry.spps.to_vec(),
            equal_time: None,
            reference: ReferenceSpec::Render { spp: args.reference_spp, sampler: suite::REFERENCE_SAMPLER },
            out: args.out.join(name),
            profile: false,
            backend: run_on,
            base,
        };
        let result = run_compare(&engine, &camera, &spec, name)?;
        lines.push_str(&format!("### {name}\n\n{}\n", result.table));
    }
    println!("{lines}");
    Ok(())
}

/// The median over `repeat` Cycles renders of built-in scene `name` (glTF `text`) with `s`.
fn cycles_seconds(python: &Path, name: &str, text: &str, s: &PtSettings, repeat: u32) -> Result<f64> {
    let file = std::env::temp_dir().join(format!("shadowguide-cycles-{}-{name}.gltf", std::process::id()));
    std::fs::write(&file, text).with_context(|| format!("writing {}", file.display()))?;
    let threads = rayon::current_num_threads();
    let runs: Result<Vec<f64>> = (0..repeat.max(1))
        .map(|_| bench::cycles::render_seconds(python, &file, s.width, s.height, s.spp, s.max_depth, threads))
        .collect();
    let _ = std::fs::remove_file(&file);
    let mut runs = runs?;
    runs.sort_by(f64::total_cmp);
    Ok(runs[runs.len() / 2])
}

fn bench_throughput(args: BenchThroughputArgs) -> Result<()> {
    use bench::throughput::{self, SceneRow};
    let backends: Vec<Backend> = match args.backend.and_then(BackendArg::fixed) {
        Some(b) => vec![b],
        None => vec![Backend::Gpu, Backend::Cpu],
    };
    let open_on = if backends.contains(&Backend::Gpu) { Backend::Gpu } else { Backend::Cpu };
    let samplers: Vec<SamplerKind> = args.samplers.iter().map(|&s| s.into()).collect();
    let sweep_sampler = *samplers.last().context("--samplers names none")?;
    let settings = |width: u32, height: u32, spp: u32, max_depth: u32| PtSettings {
        width,
        height,
        spp,
        max_depth,
        sampler: sweep_sampler,
        ..suite::base_settings(width, height)
    };
    let runs = |engine: &Engine, camera: &scene::Camera, s: &PtSettings, what: &str| -> Result<Vec<_>> {
        backends
            .iter()
            .map(|&b| {
                eprintln!("{what} on {b:?}…");
                throughput::measure(engine, camera, s, b, args.repeat)
            })
            .collect()
    };
    let base = settings(args.width, args.height, args.spp, args.max_depth);
    base.check()?;
    let mut rows = Vec::new();
    let mut cycles_rates = Vec::new();
    for &name in scene::builtin::NAMES {
        let text = scene::builtin::generate(name).context("built-in scene")?;
        if let Some(python) = &args.cycles {
            eprintln!("{name} on Cycles…");
            let seconds = cycles_seconds(python, name, &text, &base, args.repeat)?;
            cycles_rates.push((name.to_string(), base.width as f64 * base.height as f64 * base.spp as f64 / seconds));
        }
        let scene = scene::load_gltf_slice(text.as_bytes(), None)?;
        let camera = scene.camera(None)?;
        let scene_engine = engine(&scene, open_on, &args.gpu)?;
        let lights = scene_engine.arrays().light_count();
        // Every sampler on every backend in turns, so that each row's time over the first
        // sampler's compares renders of the same minute.
        let renders: Vec<(PtSettings, Backend)> = samplers
            .iter()
            .flat_map(|&sampler| backends.iter().map(move |&b| (PtSettings { sampler, ..base }, b)))
            .collect();
        eprintln!("{name}: {} samplers on {:?}, {} rounds…", samplers.len(), backends, args.repeat);
        for ((run, relative), (s, _)) in
            throughput::measure_in_rounds(&scene_engine, &camera, &renders, args.repeat)?.into_iter().zip(&renders)
        {
            let (triangles, sampler) = (scene.triangles.len(), s.sampler);
            rows.push(SceneRow { scene: name.to_string(), triangles, lights, sampler, run, relative });
        }
    }
    println!(
        "{}×{}, {} spp, max depth {}; GPU columns: ms per sample (all pixels) by pass; × first: the \
         render's time over the first sampler's on the same scene and backend\n\n{}",
        args.width,
        args.height,
        args.spp,
        args.max_depth,
        throughput::scene_table(&rows)
    );
    if !cycles_rates.is_empty() {
        println!(
            "The same renders beside Blender Cycles' (CPU, {} threads, its light tree; its time includes its \
             scene set-up, as the rows' do not: theirs is the render loop after start-up):\n\n{}",
            rayon::current_num_threads(),
            throughput::cycles_table(&rows, &cycles_rates)
        );
    }
    if !args.sweeps {
        return Ok(());
    }
    let cornell = scene::default_scene()?;
    let camera = cornell.camera(None)?;
    let cornell_engine = engine(&cornell, open_on, &args.gpu)?;
    let mut sweep = Vec::new();
    for size in throughput::PATH_SIZES {
        let s = settings(size, size, 1, args.max_depth);
        sweep.push((size as u64 * size as u64, runs(&cornell_engine, &camera, &s, &format!("Cornell {size}²"))?));
    }
    drop(cornell_engine);
    println!(
        "Paths per iteration (Cornell, 1 spp, max depth {}, {}):\n\n{}",
        args.max_depth,
        sweep_sampler.name(),
        throughput::sweep_table("paths", &sweep)
    );
    let light_sweep = |make: fn(u32) -> scene::Scene, kind: &str| -> Result<Vec<(u64, Vec<throughput::Throughput>)>> {
        let mut sweep = Vec::new();
        for lights in throughput::LIGHT_COUNTS {
            let grid = make(lights);
            let camera = grid.camera(None)?;
            let grid_engine = engine(&grid, open_on, &args.gpu)?;
            let s = settings(args.width, args.height, args.spp, 1);
            sweep.push((lights as u64, runs(&grid_engine, &camera, &s, &format!("{lights} {kind}"))?));
        }
        Ok(sweep)
    };
    let (size, spp, sampler) = (format!("{}×{}", args.width, args.height), args.spp, sweep_sampler.name());
    let sweep = light_sweep(throughput::light_grid, "lights")?;
    println!(
        "Lights (a grid of equal emitters over a floor, {size}, {spp} spp, direct light, {sampler}):\n\n{}",
        throughput::sweep_table("lights", &sweep)
    );
    let sweep = light_sweep(throughput::point_light_grid, "point lights")?;
    println!(
        "Point lights (the same grid as points: the geometry is the floor alone, so the light count \
         costs only next-event estimation; {size}, {spp} spp, direct light, {sampler}):\n\n{}",
        throughput::sweep_table("point lights", &sweep)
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
            "   timestamps {} ns/tick, {} valid bits; device-local heap {:.1} GiB; float atomic add {}",
            d.timestamp_period_ns,
            d.timestamp_valid_bits,
            d.heap_bytes as f64 / (1u64 << 30) as f64,
            if d.float_atomic_add { "yes" } else { "no (a compare-and-swap loop that counts its give-ups)" }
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
    let report = bench::bench_trace(&args.gpu.options(), &scene, &camera, args.width, args.repeat)?;
    print!("{report}");
    Ok(())
}

fn bench_loads(args: BenchLoadsArgs) -> Result<()> {
    let (device, rates, _) =
        load_probe::probe_loads(&args.gpu.options(), args.words, args.invocations, args.loads, args.repeat)?;
    println!(
        "device: {device}; {} invocations × {} dependent loads from {} words\n",
        args.invocations, args.loads, args.words
    );
    println!("| access path | shader | ms | M loads/s | GB/s | vs storage buffer |\n|---|---|---:|---:|---:|---:|");
    let base = rates[0].loads_per_second;
    for r in &rates {
        println!(
            "| {} | {} | {:.1} | {:.1} | {:.2} | {:.2} |",
            r.path,
            r.shader,
            r.ms,
            r.loads_per_second / 1e6,
            r.loads_per_second * load_probe::load_bytes(r.shader) as f64 / 1e9,
            r.loads_per_second / base
        );
    }
    println!("\nGPU time from timestamp queries, median of {}.", args.repeat);
    Ok(())
}

fn write_scene(args: SceneArgs) -> Result<()> {
    let text = scene::builtin::generate(&args.name).with_context(|| format!("no built-in scene {:?}", args.name))?;
    std::fs::write(&args.out, text).with_context(|| format!("writing {}", args.out.display()))?;
    eprintln!("wrote {}", args.out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{finite_stops, gltf_path, positive_seconds};

    #[test]
    fn a_written_scene_is_named_gltf() {
        assert!(gltf_path("maze.gltf").is_ok() && gltf_path("MAZE.GLTF").is_ok() && gltf_path("maze").is_ok());
        for bad in ["maze.glb", "maze.obj", "maze.gltf.json"] {
            assert!(gltf_path(bad).is_err(), "{bad:?} accepted as a glTF name");
        }
    }

    #[test]
    fn an_exposure_is_any_finite_number_of_stops() {
        assert_eq!(finite_stops("-2.5"), Ok(-2.5));
        assert_eq!(finite_stops("3"), Ok(3.0));
        for bad in ["nan", "inf", "-inf", "abc", ""] {
            assert!(finite_stops(bad).is_err(), "{bad:?} accepted as an exposure");
        }
    }

    #[test]
    fn a_time_budget_is_a_finite_number_of_seconds_above_zero() {
        assert_eq!(positive_seconds("0.5"), Ok(0.5));
        for bad in ["0", "-1", "nan", "inf", "abc"] {
            assert!(positive_seconds(bad).is_err(), "{bad:?} accepted as a time budget");
        }
    }
}
