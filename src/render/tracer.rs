//! Ray batches on the GPU (`trace.comp`): for the tests against the CPU twin and for bench-trace.

use anyhow::Result;

use super::engine::{ensure_validation_clean, GpuOptions};
use super::gpu_scene::GpuScene;
use crate::bvh::Bvh;
use crate::layout::{GpuHit, GpuRay, TracePush};
use crate::scene::Scene;
use crate::vk::{
    groups_for, Binding, Buffer, Context, Pipeline, Profiler, ShaderLibrary, Slot, TexelFormat, TexelView,
};

const LOCAL: u32 = 64;

fn hits_bytes(count: usize) -> u64 {
    (count * std::mem::size_of::<GpuHit>()) as u64
}

pub struct GpuTracer {
    ctx: Context,
    /// The BVH bound at bindings 2 and 3 (texels); and read through its addresses, for BVHs too
    /// large to bind.
    bound: Pipeline,
    via_address: Pipeline,
    /// Stands in for the BVH bindings of `via_address`.
    placeholder: Placeholder,
    /// Read the BVH through its addresses even where it could be bound (for the tests).
    force_addresses: bool,
    /// At most this many rays a texel view (for the tests; the device's limit otherwise).
    rays_per_view: Option<u32>,
}

/// The rays (texels: lavapipe loads a storage buffer lane by lane, bounds-checked, and those loads
/// of the rays' eight words were a sixth of bench-trace's time), the hits, then the BVH's nodes
/// and triangles.
const TRACE_SLOTS: [Slot; 4] = [Slot::Texels, Slot::Storage, Slot::Texels, Slot::Texels];

/// Two RGBA32UI texels a ray.
const RAY_TEXELS: u64 = (std::mem::size_of::<GpuRay>() / 16) as u64;

/// The most rays one dispatch reads through one texel view: within the device's texel limit (and
/// `cap`), a multiple of the workgroup and of the views' offset alignment, so the next view can
/// start there.
fn rays_per_view(ctx: &Context, cap: Option<u32>) -> u32 {
    let info = ctx.info();
    let ray_bytes = RAY_TEXELS * 16;
    let step = (info.min_texel_buffer_offset_alignment.div_ceil(ray_bytes)).max(1).next_multiple_of(LOCAL as u64);
    let most = (info.max_texel_buffer_elements as u64 / RAY_TEXELS).min(cap.map_or(u64::MAX, |c| c as u64));
    ((most / step) * step).clamp(step, u32::MAX as u64) as u32
}

impl GpuTracer {
    pub fn new(ctx: &Context, shaders: &ShaderLibrary) -> Result<Self> {
        let push = std::mem::size_of::<TracePush>() as u32;
        let make = |name: &str| Pipeline::with_slots(ctx, name, shaders.get(name)?, &TRACE_SLOTS, push);
        Ok(Self {
            ctx: ctx.clone(),
            bound: make("trace")?,
            via_address: make("trace.address")?,
            placeholder: Placeholder::new(ctx)?,
            force_addresses: false,
            rays_per_view: None,
        })
    }

    /// This tracer, reading the BVH through buffer device addresses even where it fits a texel
    /// binding: the path that scenes beyond the device's texel buffer limit take.
    pub fn through_addresses(mut self) -> Self {
        self.force_addresses = true;
        self
    }

    /// This tracer, reading at most about `rays` rays through one texel view (rounded up to a
    /// workgroup and the views' alignment): a batch past the device's texel limit is traced in
    /// views of that many rays each, as this one is.
    pub fn in_views_of(mut self, rays: u32) -> Self {
        self.rays_per_view = Some(rays);
        self
    }

    /// A tracer on the device `gpu` names.
    pub fn open(gpu: &GpuOptions) -> Result<Self> {
        let (ctx, shaders) = gpu.open()?;
        Self::new(&ctx, &shaders)
    }

    /// `scene` on this tracer's device, over an already built BVH.
    pub fn upload(&self, scene: &Scene, bvh: Bvh) -> Result<GpuScene> {
        GpuScene::upload_with_bvh(&self.ctx, scene, bvh)
    }

    /// The device's name and type.
    pub fn device_name(&self) -> String {
        format!("{} ({})", self.ctx.info().name, self.ctx.info().type_name())
    }

    /// Fails when the validation layer reported anything so far.
    pub fn check_validation(&self) -> Result<()> {
        ensure_validation_clean(&self.ctx)
    }

    /// `rays` on the device, traced once untimed (the first dispatch is slow: lavapipe compiles
    /// the shader), for timed dispatches one at a time — so a benchmark can take turns with
    /// other tracers on a machine whose speed drifts.
    pub fn timed<'a>(&'a self, scene: &'a GpuScene, rays: &[GpuRay], any_hit: bool) -> Result<TimedTrace<'a>> {
        let timed = TimedTrace {
            tracer: self,
            scene,
            rays: Buffer::from_slice(&self.ctx, "bench rays", rays)?,
            hits: Buffer::zeroed(&self.ctx, "bench hits", hits_bytes(rays.len()))?,
            count: rays.len() as u32,
            any_hit,
            profiler: Profiler::new(&self.ctx, 4)?,
        };
        self.trace_buffers(scene, &timed.rays, &timed.hits, timed.count, any_hit, None)?;
        Ok(timed)
    }

    /// Traces `rays` and returns one hit each.
    pub fn trace(&self, scene: &GpuScene, rays: &[GpuRay], any_hit: bool) -> Result<Vec<GpuHit>> {
        let ray_buf = Buffer::from_slice(&self.ctx, "rays", rays)?;
        let hit_buf = Buffer::zeroed(&self.ctx, "hits", hits_bytes(rays.len()))?;
        self.trace_buffers(scene, &ray_buf, &hit_buf, rays.len() as u32, any_hit, None)?;
        hit_buf.read(&self.ctx, rays.len())
    }

    /// Traces rays already on the device, timed as the pass "trace" when a profiler is given.
    pub fn trace_buffers(
        &self,
        scene: &GpuScene,
        rays: &Buffer,
        hits: &Buffer,
        count: u32,
        any_hit: bool,
        profiler: Option<&mut Profiler>,
    ) -> Result<()> {
        let (pipeline, [nodes, triangles]) = match scene.bvh_bindings() {
            Some(bvh) if !self.force_addresses => (&self.bound, bvh),
            _ => (&self.via_address, [self.placeholder.binding(); 2]),
        };
        let per_view = rays_per_view(&self.ctx, self.rays_per_view);
        let mut parts = Vec::new();
        for first in (0..count).step_by(per_view as usize) {
            let n = per_view.min(count - first);
            let view = TexelView::part(
                &self.ctx,
                rays,
                TexelFormat::Rgba32Uint,
                first as u64 * RAY_TEXELS,
                n as u64 * RAY_TEXELS,
                "rays",
            )?;
            let set = pipeline.bind_slots(&[Binding::Texels(&view), Binding::Buffer(hits), nodes, triangles])?;
            let push =
                TracePush { scene: scene.refs, ray_count: n, any_hit: any_hit as u32, first_ray: first, _pad: 0 };
            parts.push((view, set, push));
        }
        let record = |rec: &mut crate::vk::Recorder| {
            rec.begin_pass(if any_hit { "trace any-hit" } else { "trace closest" });
            for (_, set, push) in &parts {
                rec.dispatch(pipeline, set, push, groups_for(push.ray_count, LOCAL));
            }
            rec.end_pass();
        };
        match profiler {
            Some(p) => self.ctx.submit_profiled(p, record),
            None => self.ctx.submit(record),
        }
    }
}

/// Rays on the device for `GpuTracer::timed`.
pub struct TimedTrace<'a> {
    tracer: &'a GpuTracer,
    scene: &'a GpuScene,
    rays: Buffer,
    hits: Buffer,
    count: u32,
    any_hit: bool,
    profiler: Profiler,
}

impl TimedTrace<'_> {
    /// One dispatch over the rays: its GPU time in ms (timestamp queries).
    pub fn once(&mut self) -> Result<f64> {
        let t = self.tracer;
        t.trace_buffers(self.scene, &self.rays, &self.hits, self.count, self.any_hit, Some(&mut self.profiler))?;
        Ok(self.profiler.results()?.iter().map(|p| p.ms).sum::<f64>())
    }
}

/// A one-texel buffer and its view, bound where a pipeline's texel slot is not read.
pub(crate) struct Placeholder {
    _buffer: Buffer,
    view: TexelView,
}

impl Placeholder {
    pub(crate) fn new(ctx: &Context) -> Result<Self> {
        let buffer = Buffer::zeroed(ctx, "unbound texels", 16)?;
        let view = TexelView::new(ctx, &buffer, TexelFormat::Rgba32Uint, "unbound texels")?;
        Ok(Self { _buffer: buffer, view })
    }

    pub(crate) fn binding(&self) -> Binding<'_> {
        Binding::Texels(&self.view)
    }
}
