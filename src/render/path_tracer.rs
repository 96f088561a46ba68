//! The wavefront path tracer on the GPU: per sample, `pt_camera`, then per vertex `pt_extend`
//! (closest hit), `pt_shade` (emission + MIS, NEE into shadow rays, BSDF sampling, roulette),
//! `pt_shadow` (any hit), and finally `pt_accumulate` (Σ L, Σ L² per pixel); a guided render then
//! its photons (`pt_photons`, with `--guide-photons`) and the guide's prior and build.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use anyhow::{ensure, Result};

use super::camera::camera_to_gpu;
use super::gpu_scene::{GpuScene, SceneArrays, TEXEL_ARRAYS};
use super::roulette::Roulette;
use super::tracer::Placeholder;
use crate::film::Image;
use crate::guide::{GridParams, GuideSettings};
use crate::layout::*;
use crate::lights::SamplerKind;
use crate::psf::{PsfSettings, PsfStats};
use crate::rng::{SamplePattern, ZSobolLayout};
use crate::scene::Camera;
use crate::timing::PassTime;
use crate::vk::{
    groups_for, Binding, Buffer, Context, DescriptorSet, Pipeline, Profiler, Recorder, ShaderLibrary, Slot,
    TexelFormat, TexelView, MAX_GROUPS_X,
};

const LOCAL: u32 = 64;
/// Samples per pixel per submission: keeps submissions short (watchdogs) and progress live.
const SAMPLES_PER_SUBMIT: u32 = 2;

/// Where camera rays go within their pixel (`--pixel-filter`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PixelFilter {
    /// Uniform over the pixel's square: a one-pixel box filter, as renderers compared with use.
    Box,
    /// Every ray through the pixel centre.
    Center,
    /// A tent of radius one pixel (smoother, slightly blurrier).
    Tent,
}

impl PixelFilter {
    pub fn gpu_id(self) -> u32 {
        match self {
            PixelFilter::Box => FILTER_BOX,
            PixelFilter::Center => FILTER_CENTER,
            PixelFilter::Tent => FILTER_TENT,
        }
    }
}

/// Everything a path-traced render is asked for.
#[derive(Clone, Copy, Debug)]
pub struct PtSettings {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub seed: u32,
    /// pbrt-v4's meaning: 1 is direct lighting only.
    pub max_depth: u32,
    /// Light samples (shadow rays) per vertex.
    pub shadow_rays: u32,
    pub sampler: SamplerKind,
    pub pixel_filter: PixelFilter,
    /// How the paths draw their numbers (the guided samplers without split halves draw
    /// independent ones whatever this says: `sample_pattern`).
    pub pattern: SamplePattern,
    /// Triangle lights that look large from the shading point sampled by solid angle instead of
    /// by area (`src/lights/spherical.rs`).
    pub solid_angle_lights: bool,
    /// Which dim paths go on past a bounce (`--roulette`).
    pub roulette: Roulette,
    /// Every material as Lambert with its base colour (`--materials lambert`).
    pub lambert_only: bool,
    pub guide: GuideSettings,
    /// Path space filtering (`--path-space-filter`); None: off (it is biased).
    pub psf: Option<PsfSettings>,
}

impl PtSettings {
    pub fn check(&self) -> Result<()> {
        ensure!(self.width > 0 && self.height > 0, "the image must be at least 1×1 pixels");
        ensure!(
            (self.width as u64) * (self.height as u64) <= 1 << 25,
            "{}×{} pixels is too many",
            self.width,
            self.height
        );
        ensure!(self.spp > 0, "--spp must be at least 1");
        ensure!(self.max_depth >= 1 && self.max_depth <= 64, "--max-depth must be in 1..=64");
        ensure!(
            (1..=Roulette::MAX_START).contains(&self.roulette.start),
            "--roulette-start must be in 1..={}",
            Roulette::MAX_START
        );
        ensure!(self.shadow_rays >= 1 && self.shadow_rays <= 64, "--shadow-rays must be in 1..=64");
        self.guide.check()?;
        if let Some(psf) = &self.psf {
            psf.check()?;
        }
        let g = &self.guide;
        ensure!(
            !self.sampler.is_guided() || !g.discard_warmup || self.warmup() < self.spp,
            "--guide-warmup {} --guide-discard-warmup discards every one of the {} samples",
            self.warmup(),
            self.spp
        );
        Ok(())
    }

    /// Whether the paths draw independent numbers instead of the low-discrepancy sequence: a sampler
    /// that learns from earlier samples must not see numbers those samples determine — unless
    /// the pixels are split, and a path samples only what other pixels' paths taught.
    pub fn independent_samples(&self) -> bool {
        self.sampler.is_guided() && !self.guide.split
    }

    /// The pattern the paths draw: the one asked for, or independent numbers where
    /// `independent_samples` says so.
    /// Where the pixels and samples sit in ZSobol's sequence (read when the pattern is ZSobol).
    pub fn zsobol_layout(&self) -> ZSobolLayout {
        ZSobolLayout::new(self.width, self.height, self.spp)
    }

    pub fn sample_pattern(&self) -> SamplePattern {
        if self.independent_samples() {
            SamplePattern::Independent
        } else {
            self.pattern
        }
    }

    /// Warm-up iterations of this render (0 for the classic samplers).
    pub fn warmup(&self) -> u32 {
        if !self.sampler.is_guided() {
            return 0;
        }
        match self.guide.warmup {
            Some(n) => n.min(self.spp),
            None => (self.spp > 1) as u32,
        }
    }

    /// These settings for a scene of `light_count` lights: the warm-up traces no more rays per
    /// vertex than there are lights (at least `--shadow-rays`). The extra rays are there to find
    /// the visible few among many lights; with two, two rays per vertex learn as well as sixteen
    /// (Cornell and textured scenes: equal error within 0.4%, 23% less time per spp). A cell
    /// holds at most one entry more than there are lights: it could never fill the rest, which
    /// every build, search and learning scan would still walk over, and the spare one keeps a
    /// cell that has seen every light from counting as full (a build evicts from full cells).
    /// With one light (`guide_has_nothing_to_learn`) a guided sampler is its fallback alone.
    pub fn for_scene(&self, light_count: u32) -> PtSettings {
        let cap = self.shadow_rays.max(light_count);
        let warmup_shadow_rays = self.guide.warmup_shadow_rays.min(cap);
        let k = self.guide.k.min(light_count.saturating_add(1));
        let sampler = if self.guide_has_nothing_to_learn(light_count) { self.sampler.fallback() } else { self.sampler };
        PtSettings { sampler, guide: GuideSettings { warmup_shadow_rays, k, ..self.guide }, ..*self }
    }

    /// What a render says where `guide_has_nothing_to_learn`.
    pub const NOTHING_TO_LEARN: &'static str =
        "the scene has one light, which every sampler picks with probability 1: \
         no guide, the fallback renders alone (the same image, bit for bit, at the fallback's cost)";

    /// Whether a guided sampler would render its fallback's image bit for bit, at the guide's cost:
    /// with one light every pmf picks it with probability 1 (the warm-up traces no more rays than
    /// there are lights, and the light's point draws the same numbers either way). Not with
    /// `--guide-no-split`, whose independent numbers would change the image, nor with
    /// `--guide-discard-warmup`, which changes the samples kept.
    pub fn guide_has_nothing_to_learn(&self, light_count: u32) -> bool {
        self.sampler.is_guided() && light_count == 1 && self.guide.split && !self.guide.discard_warmup
    }

    /// Shadow rays per vertex in iteration `sample`: never fewer than `--shadow-rays`.
    pub fn shadow_rays_at(&self, sample: u32) -> u32 {
        if sample < self.warmup() {
            self.shadow_rays.max(self.guide.warmup_shadow_rays)
        } else {
            self.shadow_rays
        }
    }

    /// The most shadow rays per vertex of any iteration.
    pub fn max_shadow_rays(&self) -> u32 {
        self.shadow_rays_at(0)
    }

    /// Iterations whose samples go into the image.
    pub fn kept_samples(&self) -> u32 {
        if self.sampler.is_guided() && self.guide.discard_warmup {
            self.spp - self.warmup()
        } else {
            self.spp
        }
    }
}

/// A rendered image with the variance of each pixel's mean (its squared error bar).
#[derive(Clone, Debug)]
pub struct PtImage {
    pub width: u32,
    pub height: u32,
    pub mean: Vec<[f32; 3]>,
    pub variance_of_mean: Vec<[f32; 3]>,
    pub spp: u32,
    /// Shadow rays traced in all.
    pub shadow_rays: f64,
}

impl PtImage {
    /// From per-pixel Σ L (w: count) and Σ L².
    pub fn from_sums(width: u32, height: u32, sum: &[[f32; 4]], sum2: &[[f32; 4]]) -> Self {
        let mut mean = Vec::with_capacity(sum.len());
        let mut var = Vec::with_capacity(sum.len());
        for (s, q) in sum.iter().zip(sum2) {
            let n = s[3].max(1.0);
            let m = [s[0] / n, s[1] / n, s[2] / n];
            let v =
                std::array::from_fn(|c| if n > 1.0 { ((q[c] / n - m[c] * m[c]) / (n - 1.0)).max(0.0) } else { 0.0 });
            mean.push(m);
            var.push(v);
        }
        let shadow_rays = sum2.iter().map(|q| q[3] as f64).sum();
        Self { width, height, mean, variance_of_mean: var, spp: sum.first().map_or(0, |s| s[3] as u32), shadow_rays }
    }

    pub fn image(&self) -> Image {
        Image { width: self.width, height: self.height, rgb: self.mean.clone() }
    }
}

/// What a render measured besides the image.
#[derive(Clone, Debug, Default)]
pub struct PtStats {
    pub seconds: f64,
    /// GPU time per pass of every submission, when profiled.
    pub passes: Vec<PassTime>,
    /// Guided samplers only.
    pub guide: Option<GuideStats>,
    /// Path-space-filtered renders only.
    pub psf: Option<PsfStats>,
}

/// How the hash grid fared.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GuideStats {
    /// Lookups that ran past the probe bound (sampled by the fallback alone).
    pub give_ups: u64,
    /// Unoccluded samples of a light that found its cell's k entries taken.
    pub full_drops: u64,
    /// Float additions (learned weights, b statistics) that the compare-and-swap loop gave up on
    /// under contention: 0 on devices with float atomics and on the CPU.
    pub float_give_ups: u64,
    /// Cells in use / table size.
    pub fill_ratio: f64,
    /// Cells in use.
    pub cells: u64,
    /// The fallback probability b averaged over the cells in use (each learns its own).
    pub mean_b: f64,
    /// Cells the last build let learn b below `--guide-b` (`GuideSettings::confident_samples`).
    pub confident_cells: u64,
    /// The first sample that the fallback rendered alone, every cell having chosen b = 1
    /// (`GuideSettings::step_aside`).
    pub stepped_aside_at: Option<u32>,
}

/// The path tracer's passes, each compiled against the one binding table [`PtBuffers`].
impl std::fmt::Display for GuideStats {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(
            f,
            "{} cells ({:.2}% of the table), {} lookups gave up, {} visible samples found their cell full, \
             {} float additions lost to contention, mean b over the cells {:.3} ({} confident enough to \
             learn it below --guide-b)",
            self.cells,
            100.0 * self.fill_ratio,
            self.give_ups,
            self.full_drops,
            self.float_give_ups,
            self.mean_b,
            self.confident_cells
        )?;
        if let Some(sample) = self.stepped_aside_at {
            write!(
                f,
                "; every cell chose the fallback alone (b = 1): it rendered alone from sample {} on",
                sample + 1
            )?;
        }
        Ok(())
    }
}

pub struct PathTracer {
    ctx: Context,
    camera: Pipeline,
    extend: Pipeline,
    /// `psf_gather` reading the vertices through their binding, and through their address.
    psf_gather: [Pipeline; 2],
    guide_build: Pipeline,
    guide_prior: Pipeline,
    /// The pass built to read the scene's arrays through their addresses, for arrays too large
    /// to bind.
    extend_via_address: Pipeline,
    /// The shade and shadow passes' SPIR-V; their pipelines are specialised per `Features`.
    shade_code: [Vec<u32>; 2],
    shadow_code: [Vec<u32>; 2],
    /// `pt_accumulate`'s (address variant, bound), specialised per `Features` too (the filter's
    /// resolve compiled out).
    accumulate_code: [Vec<u32>; 2],
    /// `pt_photons`'s (address variant, bound), specialised per `Features` where a render asks for
    /// photons (`--guide-photons`).
    photons_code: [Vec<u32>; 2],
    /// Shade, shadow and accumulate pipelines made so far, by features and access path (texels: true).
    specialized: Mutex<HashMap<(Features, bool), Specialized>>,
    /// Photon pipelines made so far, likewise.
    photon_passes: Mutex<HashMap<(Features, bool), Arc<Pipeline>>>,
    /// Stands in for the scene's bindings where they are not read.
    placeholder_texels: Placeholder,
    /// Run the address variants even where the arrays fit texel bindings (for the tests).
    force_addresses: bool,
    /// Where the later vertices' dispatches fold into a second dimension (`GpuPtGlobals`).
    fold_groups: u32,
    /// The most paths in flight, below what the device's bindings allow (for the tests).
    pool_limit: Option<u32>,
}

/// A render's shade, shadow and accumulate pipelines.
type Specialized = Arc<[Pipeline; 3]>;

/// What a render uses, set as the shade and shadow passes' specialisation constants
/// (glsl/render/features.glsl): lavapipe executes both sides of every branch, so what a render
/// does not use is compiled out instead of branched around (the texture code alone was 44% of
/// shade on the Cornell box).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct Features {
    textures: bool,
    gltf_materials: bool,
    guide: bool,
    punctual: bool,
    /// The light sampler's kind as the shaders read it (`SAMPLER_*`).
    sampler: u32,
    psf: bool,
}

impl Features {
    fn of(scene: &SceneArrays, settings: &PtSettings) -> Self {
        Features {
            textures: !scene.textures.is_empty(),
            gltf_materials: !settings.lambert_only,
            guide: settings.sampler.is_guided(),
            punctual: scene.light_set.lights.iter().any(|l| l.kind & 0xff != LIGHT_TRIANGLE),
            sampler: settings.sampler.gpu_id(),
            psf: settings.psf.is_some(),
        }
    }

    /// The constants in `constant_id` order.
    fn constants(self) -> [u32; 6] {
        [
            self.textures as u32,
            self.gltf_materials as u32,
            self.guide as u32,
            self.punctual as u32,
            self.sampler,
            self.psf as u32,
        ]
    }
}

/// The guide's snapshot arrays the shade pass reads as texels: cdf_lights, cdf_values, cdf_b.
const GUIDE_TEXEL_ARRAYS: usize = 3;
/// The guide's arrays the shade and shadow passes bind as storage: the learning entries they
/// search and add to (cell_lights, cell_counts, cell_weights, b_stats), then what the lookup and
/// learning touch besides (keys, cdf_keys, counters, cell_half, claimed, cell_sorted,
/// cell_dropped; guide.glsl says why).
const GUIDE_STORAGE_ARRAYS: usize = 11;

/// What every path-tracer pass binds, in the binding order of `glsl/render/pt_common.glsl`, but
/// for the scene's arrays (bindings 6–15, texels: `GpuScene::texel_bindings`).
struct PtBuffers {
    globals: Buffer,
    paths: Buffer,
    hits: Buffer,
    shadows: Buffer,
    sum: Buffer,
    sum2: Buffer,
    /// `paths`, `hits` and `shadows` as texels (bindings 16–18), which the passes read them as;
    /// `None` where one exceeds the device's texel buffer limit.
    texels: Option<[TexelView; Self::TEXELS]>,
    /// Binding 19 of a render without the path space filter (or reading it through addresses).
    no_psf_vertices: Buffer,
    /// The live paths of the even and the odd vertices (bindings 34, 35), each vertex's dispatch
    /// and count of them and of its paths with shadow rays (36), and those paths (37);
    /// `LiveDispatch` in pt_common.glsl.
    live: [Buffer; 2],
    live_dispatch: Buffer,
    live_shadow: Buffer,
    /// What `live_dispatch` starts every sample as: no workgroups, no paths.
    live_dispatch_reset: Buffer,
}

/// A queue's dispatch before anything is queued (an entry of `live_dispatch`, the head of
/// `GuideBuffers::claimed`): a `VkDispatchIndirectCommand` of no workgroups (x 0, y and z 1),
/// then the count.
const NO_WORKGROUPS: [u32; 4] = [0, 1, 1, 0];

impl PtBuffers {
    const OWN: usize = 6;
    const TEXELS: usize = 3;
    /// The path space filter's vertices (binding 19).
    const PSF: usize = Self::OWN + TEXEL_ARRAYS + Self::TEXELS;
    /// The guide's sampling snapshot as texels (bindings 20–22, `GUIDE_BINDING` in
    /// pt_common.glsl), then its arrays as storage (23–33).
    const GUIDE: usize = Self::PSF + 1;
    const GUIDE_STORAGE: usize = Self::GUIDE + GUIDE_TEXEL_ARRAYS;
    /// The live paths' queues and dispatches (bindings 34–37, pt_common.glsl).
    const LIVE: usize = Self::GUIDE_STORAGE + GUIDE_STORAGE_ARRAYS;
    const COUNT: u32 = (Self::LIVE + 4) as u32;

    /// For a pool of `paths` paths of up to `shadow_rays` shadow rays at each of `vertices`
    /// vertices, over `pixels` pixels.
    fn new(
        ctx: &Context,
        globals: &GpuPtGlobals,
        paths: u64,
        pixels: u64,
        shadow_rays: u64,
        vertices: usize,
    ) -> Result<Self> {
        let paths_buffer = Buffer::zeroed_array::<GpuPathState>(ctx, "paths", paths)?;
        let hits = Buffer::zeroed_array::<GpuHit>(ctx, "hits", paths)?;
        let shadows = Buffer::zeroed_array::<GpuShadowRay>(ctx, "shadow rays", paths * shadow_rays)?;
        let view = |b: &Buffer, name| TexelView::new(ctx, b, TexelFormat::Rgba32Uint, name).ok();
        let texels =
            match (view(&paths_buffer, "path texels"), view(&hits, "hit texels"), view(&shadows, "shadow texels")) {
                (Some(p), Some(h), Some(s)) => Some([p, h, s]),
                _ => None,
            };
        Ok(Self {
            globals: Buffer::from_slice(ctx, "pt globals", std::slice::from_ref(globals))?,
            paths: paths_buffer,
            hits,
            shadows,
            sum: Buffer::zeroed_array::<[f32; 4]>(ctx, "radiance sum", pixels)?,
            sum2: Buffer::zeroed_array::<[f32; 4]>(ctx, "radiance sum of squares", pixels)?,
            texels,
            no_psf_vertices: Buffer::zeroed_array::<GpuPsfVertex>(ctx, "no psf vertices", 1)?,
            live: [
                Buffer::zeroed_array::<u32>(ctx, "live paths (even vertices)", paths)?,
                Buffer::zeroed_array::<u32>(ctx, "live paths (odd vertices)", paths)?,
            ],
            live_dispatch: Buffer::zeroed_array::<[u32; 4]>(ctx, "live path dispatches", 2 * vertices as u64)?,
            live_dispatch_reset: Buffer::from_slice(ctx, "no live paths", &vec![NO_WORKGROUPS; 2 * vertices])?,
            live_shadow: Buffer::zeroed_array::<u32>(ctx, "paths with shadow rays", paths)?,
        })
    }

    /// The byte offset of queue `entry`'s dispatch in `live_dispatch`.
    fn live_dispatch_at(entry: u32) -> u64 {
        entry as u64 * std::mem::size_of_val(&NO_WORKGROUPS) as u64
    }

    /// Binding i's kind: the passes' own storage buffers, texel buffers, the filter's vertices.
    fn slots() -> [Slot; Self::COUNT as usize] {
        std::array::from_fn(|i| {
            if i < Self::OWN || i == Self::PSF || i >= Self::GUIDE_STORAGE {
                Slot::Storage
            } else {
                Slot::Texels
            }
        })
    }

    /// The binding table over the scene's texels, the filter's vertices `psf` and the guide's
    /// snapshot texels and learning arrays (each if any), or over `placeholder` (and a small
    /// buffer for storage) where the passes read through addresses (`scene` `None`, or this
    /// render's own arrays past the texel limit).
    fn table<'a>(
        &'a self,
        scene: Option<[Binding<'a>; TEXEL_ARRAYS]>,
        placeholder: Binding<'a>,
        psf: Option<&'a Buffer>,
        guide: Option<&'a GuideBuffers>,
    ) -> [Binding<'a>; Self::COUNT as usize] {
        let own = [&self.globals, &self.paths, &self.hits, &self.shadows, &self.sum, &self.sum2];
        // Storage bindings nothing reads stand on a small buffer of the passes' own.
        let unused = &self.no_psf_vertices;
        let (scene, texels, psf, guide_texels, guide_storage) = match (scene, &self.texels) {
            (Some(scene), Some(t)) => (
                scene,
                [Binding::Texels(&t[0]), Binding::Texels(&t[1]), Binding::Texels(&t[2])],
                psf.unwrap_or(unused),
                guide
                    .and_then(|g| g.texels.as_ref())
                    .map_or([placeholder; GUIDE_TEXEL_ARRAYS], |t| t.each_ref().map(Binding::Texels)),
                guide.map_or([unused; GUIDE_STORAGE_ARRAYS], |g| g.storage()),
            ),
            _ => (
                [placeholder; TEXEL_ARRAYS],
                [placeholder; Self::TEXELS],
                unused,
                [placeholder; GUIDE_TEXEL_ARRAYS],
                [unused; GUIDE_STORAGE_ARRAYS],
            ),
        };
        std::array::from_fn(|i| match i {
            i if i < Self::OWN => Binding::Buffer(own[i]),
            i if i < Self::OWN + TEXEL_ARRAYS => scene[i - Self::OWN],
            i if i < Self::PSF => texels[i - Self::OWN - TEXEL_ARRAYS],
            Self::PSF => Binding::Buffer(psf),
            i if i < Self::GUIDE_STORAGE => guide_texels[i - Self::GUIDE],
            i if i < Self::LIVE => Binding::Buffer(guide_storage[i - Self::GUIDE_STORAGE]),
            i if i < Self::LIVE + 2 => Binding::Buffer(&self.live[i - Self::LIVE]),
            i if i == Self::LIVE + 2 => Binding::Buffer(&self.live_dispatch),
            _ => Binding::Buffer(&self.live_shadow),
        })
    }

    /// Whether `table` bound texels: the passes that read them can run, not the address variants.
    fn bound(&self, scene: &GpuScene) -> bool {
        self.texels.is_some() && scene.texel_bindings().is_some()
    }
}

/// What a pass runs over: the workgroups given, or the paths in a queue of `live_dispatch` that
/// a shade pass filled (pt_common.glsl).
#[derive(Clone, Copy)]
enum Over {
    Groups([u32; 3]),
    Queue(u32),
}

/// A pass ready to record: its pipeline and its descriptor set over the binding table.
struct Bound<'a> {
    name: &'static str,
    pipeline: &'a Pipeline,
    set: DescriptorSet,
}

impl<'a> Bound<'a> {
    fn new(name: &'static str, pipeline: &'a Pipeline, table: &[Binding]) -> Result<Self> {
        Ok(Self { name, pipeline, set: pipeline.bind_slots(table)? })
    }
}

/// Passes of one sample of `settings`: camera, extend and shade per vertex, shadow below the
/// last vertex, accumulate, the guide's two and the path space filter's two. What the profiler
/// must have room for.
fn passes_per_sample(settings: &PtSettings) -> usize {
    let depth = settings.max_depth as usize;
    1 + 2 * (depth + 1) + depth + 1 + 2 + 2 + (settings.guide.photons > 0) as usize
}

/// The path space filter's device buffers for one render (the GPU side of `psf::PsfTable`): the
/// paths' filter vertices, and the cells' keys and sums, emptied before every turn of the pool.
struct PsfBuffers {
    vertices: Buffer,
    keys: Buffer,
    sums: Buffer,
    /// `PSF_GIVE_UPS`, `PSF_FLOAT_GIVE_UPS`.
    counters: Buffer,
    refs: GpuPsfRefs,
}

impl PsfBuffers {
    fn new(ctx: &Context, p: &PsfSettings, grid: &GridParams, paths: u32) -> Result<Self> {
        let slots = p.table_size(paths);
        let vertices = Buffer::zeroed_array::<GpuPsfVertex>(ctx, "psf vertices", paths as u64)?;
        let keys = Buffer::zeroed_array::<u32>(ctx, "psf keys", slots as u64)?;
        let sums = Buffer::zeroed_array::<[f32; 8]>(ctx, "psf sums", slots as u64)?;
        let counters = Buffer::zeroed_array::<u32>(ctx, "psf counters", PSF_COUNTERS)?;
        let a = |b: &Buffer| split_address(b.address());
        let refs = GpuPsfRefs {
            vertices: a(&vertices),
            keys: a(&keys),
            sums: a(&sums),
            counters: a(&counters),
            table_size: slots,
            max_probe: p.max_probe,
            flags: p.gpu_flags(),
            scale: grid.scale,
            lod_factor2: grid.lod_factor2,
            min_alpha: p.min_alpha(),
            _pad: [0; 2],
        };
        Ok(Self { vertices, keys, sums, counters, refs })
    }

    /// Whether the vertices fit a storage binding (else the passes read them through their address).
    fn bindable(&self, ctx: &Context) -> bool {
        self.vertices.bytes() <= ctx.info().max_storage_buffer_range as u64
    }

    fn stats(&self, ctx: &Context, paths: u32) -> Result<PsfStats> {
        let counters: Vec<u32> = self.counters.read(ctx, PSF_COUNTERS as usize)?;
        let keys: Vec<u32> = self.keys.read(ctx, self.refs.table_size as usize)?;
        let vertices: Vec<GpuPsfVertex> = self.vertices.read(ctx, paths as usize)?;
        Ok(PsfStats {
            cells: keys.iter().filter(|&&k| k != 0).count() as u64,
            filtered_share: vertices.iter().filter(|v| v.key != 0).count() as f64 / paths.max(1) as f64,
            paths: paths as u64,
            give_ups: counters[PSF_GIVE_UPS] as u64,
            float_give_ups: counters[PSF_FLOAT_GIVE_UPS] as u64,
        })
    }
}

/// The hash grid's device buffers for one render (the GPU side of `guide::HashGrid`): learning
/// writes `keys` and `cell_*`, sampling reads the `cdf_*` snapshot that the guide passes build.
pub struct GuideBuffers {
    pub keys: Buffer,
    pub cdf_keys: Buffer,
    pub cell_lights: Buffer,
    pub cell_weights: Buffer,
    pub cell_counts: Buffer,
    pub cdf_lights: Buffer,
    pub cdf_values: Buffer,
    /// `GUIDE_GIVE_UPS`, `GUIDE_FULL_DROPS`, `GUIDE_FLOAT_GIVE_UPS`, `GUIDE_MIXING_CELLS`,
    /// `GUIDE_STEPPED_ASIDE`, `GUIDE_CONFIDENT_CELLS`.
    pub counters: Buffer,
    pub cell_dropped: Buffer,
    pub cdf_b: Buffer,
    pub b_stats: Buffer,
    pub cell_half: Buffer,
    /// Per cell: its entries in light order after the last build (`GpuGuideRefs::cell_sorted`).
    pub cell_sorted: Buffer,
    pub b_prior: Buffer,
    /// The claimed cells after the dispatch over them (`GpuGuideRefs::claimed`): what
    /// guide_build runs from.
    pub claimed: Buffer,
    /// Their addresses, the table's size and the grid geometry, for the shaders.
    pub refs: GpuGuideRefs,
    /// `cdf_lights`, `cdf_values` and `cdf_b` as texels, which the shade pass samples from
    /// (bench-loads: a texel costs lavapipe a third of a load through an address; the lookups'
    /// binary searches are most of the guide's loads); `None` past the device's texel limit.
    pub texels: Option<[TexelView; GUIDE_TEXEL_ARRAYS]>,
}

impl GuideBuffers {
    pub fn new(ctx: &Context, g: &GuideSettings, grid: &GridParams, flags: u32) -> Result<Self> {
        let slots = g.table_size as u64;
        let entries = slots * g.k as u64;
        let b_stats = crate::guide::cdf::B_STATS as u64;
        let buffers = Self {
            keys: Buffer::zeroed_array::<u32>(ctx, "guide keys", slots)?,
            cdf_keys: Buffer::zeroed_array::<u32>(ctx, "guide sampling keys", slots)?,
            cell_lights: Buffer::filled_words(ctx, "guide cell lights", entries, MISS)?,
            cell_weights: Buffer::zeroed_array::<f32>(ctx, "guide cell weights", entries)?,
            cell_counts: Buffer::zeroed_array::<u32>(ctx, "guide cell sample counts", entries)?,
            cdf_lights: Buffer::filled_words(ctx, "guide cdf lights", entries, MISS)?,
            // Free entries' Q is 1 (guide_build.comp, guided_sample).
            cdf_values: Buffer::filled_words(ctx, "guide cdf values", entries, 1f32.to_bits())?,
            counters: Buffer::zeroed_array::<u32>(ctx, "guide counters", GUIDE_COUNTERS)?,
            cell_dropped: Buffer::zeroed_array::<f32>(ctx, "guide dropped weight", slots)?,
            cdf_b: Buffer::filled_words(ctx, "guide cell b", slots, g.b.to_bits())?,
            b_stats: Buffer::zeroed_array::<f32>(ctx, "guide b statistics", slots * b_stats)?,
            cell_half: Buffer::zeroed_array::<u32>(ctx, "guide cell halves", slots)?,
            cell_sorted: Buffer::zeroed_array::<u32>(ctx, "guide cells' sorted entries", slots)?,
            b_prior: Buffer::zeroed_array::<f32>(ctx, "guide b prior", 2 * b_stats)?,
            claimed: Buffer::zeroed_array::<u32>(ctx, "guide claimed cells", 4 + slots)?,
            refs: GpuGuideRefs::default(),
            texels: None,
        };
        let view = |b: &Buffer, name| TexelView::new(ctx, b, TexelFormat::R32Uint, name).ok();
        let texels = match (
            view(&buffers.cdf_lights, "guide cdf light texels"),
            view(&buffers.cdf_values, "guide cdf value texels"),
            view(&buffers.cdf_b, "guide cdf b texels"),
        ) {
            (Some(l), Some(v), Some(b)) => Some([l, v, b]),
            _ => None,
        };
        let a = |b: &Buffer| split_address(b.address());
        let refs = GpuGuideRefs {
            keys: a(&buffers.keys),
            cdf_keys: a(&buffers.cdf_keys),
            cell_lights: a(&buffers.cell_lights),
            cell_weights: a(&buffers.cell_weights),
            cdf_lights: a(&buffers.cdf_lights),
            cdf_values: a(&buffers.cdf_values),
            counters: a(&buffers.counters),
            cell_dropped: a(&buffers.cell_dropped),
            cdf_b: a(&buffers.cdf_b),
            b_stats: a(&buffers.b_stats),
            cell_half: a(&buffers.cell_half),
            cell_sorted: a(&buffers.cell_sorted),
            b_prior: a(&buffers.b_prior),
            cell_counts: a(&buffers.cell_counts),
            claimed: a(&buffers.claimed),
            table_size: g.table_size,
            k: g.k,
            max_probe: g.max_probe,
            flags,
            scale: grid.scale,
            lod_factor2: grid.lod_factor2,
            b: g.b,
            b_confident: g.b_confident,
            confident_samples: g.confident_samples,
            _pad: 0,
        };
        buffers.claimed.write(ctx, &NO_WORKGROUPS)?;
        Ok(Self { refs, texels, ..buffers })
    }

    /// Whether the render passes can read the guide through bindings: the snapshot's texels
    /// exist and the learning entries fit storage bindings (else they read through addresses).
    fn bindable(&self, ctx: &Context) -> bool {
        let range = ctx.info().max_storage_buffer_range as u64;
        self.texels.is_some() && self.storage().iter().all(|b| b.bytes() <= range)
    }

    /// The arrays the path tracer's passes bind as storage (bindings 23–33, in guide.glsl's order).
    fn storage(&self) -> [&Buffer; GUIDE_STORAGE_ARRAYS] {
        [
            &self.cell_lights,
            &self.cell_counts,
            &self.cell_weights,
            &self.b_stats,
            &self.keys,
            &self.cdf_keys,
            &self.counters,
            &self.cell_half,
            &self.claimed,
            &self.cell_sorted,
            &self.cell_dropped,
        ]
    }

    fn stats(&self, ctx: &Context) -> Result<GuideStats> {
        let counters: Vec<u32> = self.counters.read(ctx, GUIDE_COUNTERS as usize)?;
        let keys: Vec<u32> = self.keys.read(ctx, self.refs.table_size as usize)?;
        let cells = keys.iter().filter(|&&k| k != 0).count() as u64;
        let b: Vec<f32> = self.cdf_b.read(ctx, self.refs.table_size as usize)?;
        let b_sum: f64 = keys.iter().zip(&b).filter(|(&k, _)| k != 0).map(|(_, &b)| b as f64).sum();
        Ok(GuideStats {
            mean_b: if cells > 0 { b_sum / cells as f64 } else { 0.0 },
            confident_cells: counters[GUIDE_CONFIDENT_CELLS] as u64,
            give_ups: counters[GUIDE_GIVE_UPS] as u64,
            full_drops: counters[GUIDE_FULL_DROPS] as u64,
            float_give_ups: counters[GUIDE_FLOAT_GIVE_UPS] as u64,
            stepped_aside_at: (counters[GUIDE_STEPPED_ASIDE] != 0).then_some(counters[GUIDE_STEPPED_ASIDE]),
            fill_ratio: cells as f64 / self.refs.table_size as f64,
            cells,
        })
    }
}

impl PathTracer {
    pub fn new(ctx: &Context, shaders: &ShaderLibrary) -> Result<Self> {
        let push = std::mem::size_of::<PtPush>() as u32;
        let slots = PtBuffers::slots();
        let make = |name: &str| Pipeline::with_slots(ctx, name, shaders.get(name)?, &slots, push);
        // Learning adds floats: one atomic each where the device can.
        let atomic = if ctx.info().float_atomic_add { "atomic_float_" } else { "" };
        let shadow = if atomic.is_empty() { "pt_shadow".to_string() } else { "pt_shadow.atomic_float".to_string() };
        let photons = if atomic.is_empty() { "pt_photons".to_string() } else { "pt_photons.atomic_float".to_string() };

        let code = |name: &str| shaders.get(name).map(|c| c.to_vec());
        Ok(Self {
            ctx: ctx.clone(),
            camera: make("pt_camera")?,
            extend: make("pt_extend")?,
            extend_via_address: make("pt_extend.address")?,
            shade_code: [code("pt_shade.address")?, code("pt_shade")?],
            shadow_code: [code(&format!("pt_shadow.{atomic}address"))?, code(&shadow)?],
            specialized: Mutex::new(HashMap::new()),
            placeholder_texels: Placeholder::new(ctx)?,
            force_addresses: false,
            fold_groups: MAX_GROUPS_X,
            pool_limit: None,
            accumulate_code: [code("pt_accumulate.address")?, code("pt_accumulate")?],
            photons_code: [code(&format!("pt_photons.{atomic}address"))?, code(&photons)?],
            photon_passes: Mutex::new(HashMap::new()),
            psf_gather: [
                make(if atomic.is_empty() { "psf_gather.address" } else { "psf_gather.atomic_float_address" })?,
                make(if atomic.is_empty() { "psf_gather" } else { "psf_gather.atomic_float" })?,
            ],
            guide_build: make("guide_build")?,
            guide_prior: make("guide_prior")?,
        })
    }

    /// The shade, shadow and accumulate pipelines for `features`, reading texels (`bound`) or
    /// addresses: made at their first use and kept (lavapipe compiles a pipeline at its first dispatch).
    fn specialized_passes(&self, features: Features, bound: bool) -> Result<Specialized> {
        let mut made = self.specialized.lock().unwrap();
        if let Some(p) = made.get(&(features, bound)) {
            return Ok(p.clone());
        }
        let make = |name, code: &[Vec<u32>; 2]| self.specialize(name, &code[bound as usize], features);
        let passes = Arc::new([
            make("pt_shade", &self.shade_code)?,
            make("pt_shadow", &self.shadow_code)?,
            make("pt_accumulate", &self.accumulate_code)?,
        ]);
        made.insert((features, bound), passes.clone());
        Ok(passes)
    }

    /// The photon pass for `features`, as `specialized_passes` makes the others (only for renders
    /// that ask for photons).
    fn photon_pass(&self, features: Features, bound: bool) -> Result<Arc<Pipeline>> {
        let mut made = self.photon_passes.lock().unwrap();
        if let Some(p) = made.get(&(features, bound)) {
            return Ok(p.clone());
        }
        let pass = Arc::new(self.specialize("pt_photons", &self.photons_code[bound as usize], features)?);
        made.insert((features, bound), pass.clone());
        Ok(pass)
    }

    /// A path-tracer pass's pipeline from its SPIR-V `code`, specialised for `features`.
    fn specialize(&self, name: &str, code: &[u32], features: Features) -> Result<Pipeline> {
        let (push, slots) = (std::mem::size_of::<PtPush>() as u32, PtBuffers::slots());
        Pipeline::specialized(&self.ctx, name, code, &slots, push, &features.constants())
    }

    /// This path tracer, reading every array through device addresses and storage bindings even
    /// where texel bindings would hold them: the passes that scenes beyond the device's texel
    /// buffer limit run.
    pub fn through_addresses(mut self) -> Self {
        self.force_addresses = true;
        self
    }

    /// This path tracer, with at most `paths` paths in flight (rounded down to whole workgroups,
    /// at least one): so a test renders a small image in several turns of the pool.
    pub fn with_path_pool(mut self, paths: u32) -> Self {
        self.pool_limit = Some(paths);
        self
    }

    /// Paths in flight for `settings`: every pixel's at once where the path arrays fit the
    /// device's storage bindings, else as many whole workgroups as fit — the pixels then run
    /// through the pool in turns (the path space filter then pools each turn's paths, its cells
    /// emptied between turns: the CPU twin pools a sample's). With 16 warm-up shadow rays of 80
    /// bytes a path, lavapipe's 128 MiB bindings hold 104,832 paths: a 512² render takes three
    /// turns a sample.
    fn pool_size(&self, settings: &PtSettings) -> u32 {
        let pixels = settings.width * settings.height;
        let per_path = [
            std::mem::size_of::<GpuPathState>() as u64,
            std::mem::size_of::<GpuHit>() as u64,
            std::mem::size_of::<GpuShadowRay>() as u64 * settings.max_shadow_rays() as u64,
        ];
        let limit = self.ctx.info().max_storage_buffer_range as u64;
        let fit = (limit / per_path.into_iter().max().unwrap_or(1)).min(u32::MAX as u64) as u32;
        let pool = self.pool_limit.map_or(fit, |l| l.min(fit));
        let pool = (pool / LOCAL * LOCAL).max(LOCAL);
        pool.min(pixels)
    }

    /// Why this device cannot render `settings`, if it cannot: the pixels' sums (16 bytes each,
    /// bound whole) past one storage binding — 8.4M pixels on lavapipe.
    pub fn cannot_render(&self, settings: &PtSettings) -> Option<String> {
        let limit = self.ctx.info().max_storage_buffer_range as u64;
        let sums = settings.width as u64 * settings.height as u64 * std::mem::size_of::<[f32; 4]>() as u64;
        (sums > limit).then(|| {
            format!(
                "{}×{} pixels need {:.1} MiB of sums in one binding, more than {}'s {:.1} MiB",
                settings.width,
                settings.height,
                sums as f64 / 1048576.0,
                self.ctx.info().name,
                limit as f64 / 1048576.0
            )
        })
    }

    /// This path tracer, folding the later vertices' dispatches into rows of `groups` workgroups
    /// (at least 1) instead of the device's least limit: so a test reaches the fold with a few
    /// thousand paths instead of four million.
    pub fn folding_dispatches_at(mut self, groups: u32) -> Self {
        self.fold_groups = groups.max(1);
        self
    }

    /// The passes between two iterations of a guided render, on their own: each half's b prior
    /// (when learning b) and the sampling snapshot (`HashGrid::build`'s twin). For the tests.
    pub fn build_guide(&self, guide: &GuideBuffers) -> Result<()> {
        let ctx = &self.ctx;
        let globals = GpuPtGlobals { guide: guide.refs, ..bytemuck::Zeroable::zeroed() };
        // The guide passes read only the globals: one path's worth of the rest.
        let buffers = PtBuffers::new(ctx, &globals, 1, 1, 1, 1)?;
        let table = buffers.table(None, self.placeholder_texels.binding(), None, None);
        let prior = self.guide_prior.bind_slots(&table)?;
        let build = self.guide_build.bind_slots(&table)?;
        let push = PtPush::of(&globals);
        ctx.submit(|rec| {
            if guide.refs.flags & GUIDE_LEARN_B != 0 {
                rec.dispatch(&self.guide_prior, &prior, &push, [1, 1, 1]);
            }
            rec.dispatch_indirect(&self.guide_build, &build, &push, &guide.claimed, 0);
        })
    }

    /// Renders; `progress(done, total)` after each submission; per-pass GPU times when `profile`.
    pub fn render(
        &self,
        scene: &GpuScene,
        camera: &Camera,
        settings: &PtSettings,
        profile: bool,
        mut progress: impl FnMut(u32, u32),
    ) -> Result<(PtImage, PtStats)> {
        settings.check()?;
        scene.check_lights()?;
        let settings = &settings.for_scene(scene.light_count());
        ensure!(
            settings.sampler != SamplerKind::Oracle,
            "--sampler oracle traces a shadow ray to every light at every vertex: it runs on --backend cpu only"
        );
        let ctx = &self.ctx;
        if let Some(why) = self.cannot_render(settings) {
            anyhow::bail!("{why}: render a smaller image, or on --backend cpu");
        }
        let pixels = settings.width * settings.height;
        let pool = self.pool_size(settings);
        let guided = settings.sampler.is_guided();
        let g = &settings.guide;
        let guide = if guided {
            let grid =
                g.grid_params(camera.position(), camera.yfov, (settings.width, settings.height), scene.diagonal());
            Some(GuideBuffers::new(ctx, g, &grid, g.gpu_flags())?)
        } else {
            None
        };
        let psf = match &settings.psf {
            Some(p) => {
                let grid = p.grid_params(camera.position(), camera.yfov, settings.height, scene.diagonal());
                Some(PsfBuffers::new(ctx, p, &grid, pool)?)
            }
            None => None,
        };
        let globals = GpuPtGlobals {
            scene: scene.refs,
            light_sampler: scene.sampler_refs(settings.sampler),
            camera: camera_to_gpu(camera, settings.width, settings.height),
            width: settings.width,
            height: settings.height,
            max_depth: settings.max_depth,
            shadow_rays: settings.max_shadow_rays(),
            seed: settings.seed,
            pixel_filter: settings.pixel_filter.gpu_id(),
            flags: if settings.lambert_only { PT_LAMBERT_ONLY } else { 0 }
                | settings.sample_pattern().gpu_flags()
                | if settings.solid_angle_lights { PT_SOLID_ANGLE } else { 0 }
                | settings.roulette.gpu_flags(),
            fold_groups: self.fold_groups,
            zsobol: settings.zsobol_layout().words(),
            guide: guide.as_ref().map_or_else(GpuGuideRefs::default, |b| b.refs),
            psf: psf.as_ref().map_or_else(GpuPsfRefs::default, |b| b.refs),
        };
        let vertices = settings.max_depth as usize + 1;
        let k = settings.max_shadow_rays() as u64;
        let buffers = PtBuffers::new(ctx, &globals, pool as u64, pixels as u64, k, vertices)?;
        // Vertices of the filter past the storage-binding limit (48 bytes a path: 2.8M paths on
        // lavapipe) send every pass to the address variants, as arrays past the texel limit do.
        // So does a guide table past the texel limit.
        let bound = buffers.bound(scene)
            && !self.force_addresses
            && psf.as_ref().is_none_or(|p| p.bindable(ctx))
            && guide.as_ref().is_none_or(|g| g.bindable(ctx));
        let texels = scene.texel_bindings().filter(|_| bound);
        let table =
            buffers.table(texels, self.placeholder_texels.binding(), psf.as_ref().map(|p| &p.vertices), guide.as_ref());
        let pick = |bound_pipeline, via_address| if bound { bound_pipeline } else { via_address };
        let camera_pass = Bound::new("camera", &self.camera, &table)?;
        let extend = Bound::new("extend", pick(&self.extend, &self.extend_via_address), &table)?;
        let specialized = self.specialized_passes(Features::of(scene, settings), bound)?;
        let shade = Bound::new("shade", &specialized[0], &table)?;
        // Where every material filters, every path's first vertex is its filter vertex: the
        // later vertices' shade passes leave the filter out.
        let later = match &settings.psf {
            Some(p) if crate::psf::filters_at_every_material(&scene.materials, settings.lambert_only, p) => {
                Some(self.specialized_passes(Features { psf: false, ..Features::of(scene, settings) }, bound)?)
            }
            _ => None,
        };
        let shade_later = match &later {
            Some(passes) => Bound::new("shade", &passes[0], &table)?,
            None => Bound::new("shade", &specialized[0], &table)?,
        };
        let shadow = Bound::new("shadow", &specialized[1], &table)?;
        let accumulate = Bound::new("accumulate", &specialized[2], &table)?;
        let psf_gather = Bound::new("psf gather", &self.psf_gather[bound as usize], &table)?;
        let guide_prior = Bound::new("guide prior", &self.guide_prior, &table)?;
        let guide_build = Bound::new("guide build", &self.guide_build, &table)?;
        let photons = if guided { g.photons } else { 0 };
        let photon_pipeline =
            if photons > 0 { Some(self.photon_pass(Features::of(scene, settings), bound)?) } else { None };
        let photon_pass = photon_pipeline.as_deref().map(|p| Bound::new("photons", p, &table)).transpose()?;
        let turns = pixels.div_ceil(pool);
        let profiler_capacity = SAMPLES_PER_SUBMIT as usize * turns as usize * passes_per_sample(settings);
        let mut profiler = if profile { Some(Profiler::new(ctx, profiler_capacity)?) } else { None };
        let mut stats = PtStats::default();
        let start = std::time::Instant::now();
        let warmup = settings.warmup();
        let mut done = 0;
        while done < settings.spp {
            let batch = SAMPLES_PER_SUBMIT.min(settings.spp - done);
            let record = |rec: &mut Recorder| {
                for sample in done..done + batch {
                    // The pixels in turns of the pool: each turn's paths run to their end.
                    for turn in 0..turns {
                        if let Some(p) = &psf {
                            // Every turn's cells from scratch: the filter pools the paths in
                            // flight, a sample's when they fit one turn (the twin's always).
                            rec.begin_pass("psf clear");
                            rec.fill_zero(&p.vertices);
                            rec.fill_zero(&p.keys);
                            rec.fill_zero(&p.sums);
                            rec.end_pass();
                        }
                        let first_pixel = turn * pool;
                        let path_count = pool.min(pixels - first_pixel);
                        let groups = groups_for(path_count, LOCAL);
                        let push = |depth| PtPush {
                            depth,
                            sample_index: sample,
                            shadow_rays: settings.shadow_rays_at(sample),
                            stratified_rays: settings.shadow_rays,
                            first_pixel,
                            path_count,
                            ..PtPush::of(&globals)
                        };
                        let pass = |rec: &mut Recorder, bound: &Bound, depth: u32, over: Over| {
                            rec.begin_pass(bound.name);
                            match over {
                                Over::Groups(groups) => rec.dispatch(bound.pipeline, &bound.set, &push(depth), groups),
                                Over::Queue(entry) => {
                                    let at = PtBuffers::live_dispatch_at(entry);
                                    let args = &buffers.live_dispatch;
                                    rec.dispatch_indirect(bound.pipeline, &bound.set, &push(depth), args, at)
                                }
                            }
                            rec.end_pass();
                        };
                        // Vertex 0 runs every path; each shade pass queues the paths of the next
                        // vertex and those it gave shadow rays (pt_common.glsl's entries).
                        let vertex = |depth| if depth == 0 { Over::Groups(groups) } else { Over::Queue(depth) };
                        let shadowed = |depth| Over::Queue(settings.max_depth + 1 + depth);
                        rec.copy(&buffers.live_dispatch_reset, &buffers.live_dispatch, buffers.live_dispatch.bytes());
                        pass(rec, &camera_pass, 0, Over::Groups(groups));
                        for depth in 0..=settings.max_depth {
                            pass(rec, &extend, depth, vertex(depth));
                            pass(rec, if depth == 0 { &shade } else { &shade_later }, depth, vertex(depth));
                            if depth < settings.max_depth {
                                pass(rec, &shadow, depth, shadowed(depth));
                            }
                        }
                        if !(sample < warmup && g.discard_warmup) {
                            if psf.is_some() {
                                pass(rec, &psf_gather, 0, Over::Groups(groups));
                            }
                            pass(rec, &accumulate, 0, Over::Groups(groups));
                        }
                    }
                    if let Some(p) = &photon_pass {
                        // One invocation per photon: path_count is theirs here.
                        let push = PtPush { sample_index: sample, path_count: photons, ..PtPush::of(&globals) };
                        rec.begin_pass(p.name);
                        rec.dispatch(p.pipeline, &p.set, &push, groups_for(photons, LOCAL));
                        rec.end_pass();
                    }
                    let push = PtPush { sample_index: sample, ..PtPush::of(&globals) };
                    if guided && g.learn_b {
                        rec.begin_pass(guide_prior.name);
                        rec.dispatch(guide_prior.pipeline, &guide_prior.set, &push, [1, 1, 1]);
                        rec.end_pass();
                    }
                    if let Some(gb) = &guide {
                        // Over the claimed cells only (guide_lookup lists them).
                        rec.begin_pass(guide_build.name);
                        rec.dispatch_indirect(guide_build.pipeline, &guide_build.set, &push, &gb.claimed, 0);
                        rec.end_pass();
                    }
                }
            };
            match profiler.as_mut() {
                Some(p) => {
                    ctx.submit_profiled(p, record)?;
                    stats.passes.extend(p.results()?);
                }
                None => ctx.submit(record)?,
            }
            done += batch;
            progress(done, settings.spp);
        }
        stats.seconds = start.elapsed().as_secs_f64();
        if let Some(gb) = &guide {
            stats.guide = Some(gb.stats(ctx)?);
        }
        if let Some(p) = &psf {
            // The last turn's paths (all of them when they fit one).
            stats.psf = Some(p.stats(ctx, pixels - (turns - 1) * pool)?);
        }
        let s: Vec<[f32; 4]> = buffers.sum.read(ctx, pixels as usize)?;
        let s2: Vec<[f32; 4]> = buffers.sum2.read(ctx, pixels as usize)?;
        Ok((PtImage::from_sums(settings.width, settings.height, &s, &s2), stats))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_are_refused_below_the_storage_bindings_the_passes_have() {
        let storage = PtBuffers::slots().iter().filter(|s| matches!(s, Slot::Storage)).count() as u32;
        assert_eq!(storage, crate::vk::MIN_STORAGE_BUFFERS_PER_STAGE);
    }
}
