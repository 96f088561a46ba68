//! Ray batches on the GPU (`trace.comp`): for the tests against the CPU twin and for bench-trace.

use anyhow::Result;

use super::gpu_scene::GpuScene;
use crate::layout::{GpuHit, GpuRay, TracePush};
use crate::vk::{groups_for, Buffer, Context, Pipeline, Profiler, ShaderLibrary};

const LOCAL: u32 = 64;

pub struct GpuTracer {
    ctx: Context,
    pipeline: Pipeline,
}

impl GpuTracer {
    pub fn new(ctx: &Context, shaders: &ShaderLibrary) -> Result<Self> {
        let push = std::mem::size_of::<TracePush>() as u32;
        let pipeline = Pipeline::new(ctx, "trace", shaders.get("trace")?, 2, push)?;
        Ok(Self { ctx: ctx.clone(), pipeline })
    }

    /// Traces `rays` and returns one hit each.
    pub fn trace(&self, scene: &GpuScene, rays: &[GpuRay], any_hit: bool) -> Result<Vec<GpuHit>> {
        let ray_buf = Buffer::from_slice(&self.ctx, "rays", rays)?;
        let hit_buf = Buffer::zeroed(&self.ctx, "hits", (rays.len() * 16) as u64)?;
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
        let set = self.pipeline.bind(&[rays, hits])?;
        let push = TracePush { scene: scene.refs, ray_count: count, any_hit: any_hit as u32, _pad: [0; 2] };
        let record = |rec: &mut crate::vk::Recorder| {
            rec.begin_pass(if any_hit { "trace any-hit" } else { "trace closest" });
            rec.dispatch(&self.pipeline, &set, &push, groups_for(count, LOCAL));
            rec.end_pass();
        };
        match profiler {
            Some(p) => self.ctx.submit_profiled(p, record),
            None => self.ctx.submit(record),
        }
    }
}
