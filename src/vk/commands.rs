//! One-shot command recording and submission. Every recorded operation is followed by a global
//! memory barrier: passes run in order and see each other's writes, and the host sees them after
//! the fence.

use anyhow::{Context as _, Result};
use ash::vk;
use std::ffi::CString;

use super::buffer::Buffer;
use super::context::Context;
use super::pipeline::{DescriptorSet, Pipeline};
use super::profiler::Profiler;

/// Records commands into one command buffer; see [`Context::submit`].
pub struct Recorder<'a> {
    ctx: &'a Context,
    cb: vk::CommandBuffer,
    profiler: Option<&'a mut Profiler>,
    open_pass: Option<usize>,
}

/// Workgroup counts for `n` invocations of a 1-D kernel with `local` threads per group, folded into
/// two dimensions past maxComputeWorkGroupCount.x (65535 on lavapipe). Shaders rebuild the flat
/// index with `flat_invocation()` from `common.glsl`.
pub fn groups_for(n: u32, local: u32) -> [u32; 3] {
    let groups = n.div_ceil(local).max(1);
    if groups <= MAX_GROUPS_X {
        [groups, 1, 1]
    } else {
        let y = groups.div_ceil(MAX_GROUPS_X);
        [groups.div_ceil(y), y, 1]
    }
}

/// Workgroups a dispatch's x dimension may hold on every device (the least
/// maxComputeWorkGroupCount.x Vulkan allows).
pub const MAX_GROUPS_X: u32 = 65535;

impl Recorder<'_> {
    fn barrier(&mut self) {
        let stages = vk::PipelineStageFlags::COMPUTE_SHADER
            | vk::PipelineStageFlags::DRAW_INDIRECT
            | vk::PipelineStageFlags::TRANSFER
            | vk::PipelineStageFlags::HOST;
        let barrier = vk::MemoryBarrier::default()
            .src_access_mask(vk::AccessFlags::SHADER_WRITE | vk::AccessFlags::TRANSFER_WRITE)
            .dst_access_mask(
                vk::AccessFlags::SHADER_READ
                    | vk::AccessFlags::SHADER_WRITE
                    | vk::AccessFlags::TRANSFER_READ
                    | vk::AccessFlags::TRANSFER_WRITE
                    | vk::AccessFlags::INDIRECT_COMMAND_READ
                    | vk::AccessFlags::HOST_READ,
            );
        unsafe {
            self.ctx.device().cmd_pipeline_barrier(
                self.cb,
                vk::PipelineStageFlags::COMPUTE_SHADER | vk::PipelineStageFlags::TRANSFER,
                stages,
                vk::DependencyFlags::empty(),
                &[barrier],
                &[],
                &[],
            )
        };
    }

    pub fn fill_zero(&mut self, buffer: &Buffer) {
        self.fill(buffer, 0);
    }

    /// Sets every 32-bit word of `buffer` to `word`.
    pub fn fill(&mut self, buffer: &Buffer, word: u32) {
        unsafe { self.ctx.device().cmd_fill_buffer(self.cb, buffer.raw, 0, vk::WHOLE_SIZE, word) };
        self.barrier();
    }

    pub fn copy(&mut self, src: &Buffer, dst: &Buffer, bytes: u64) {
        let region = [vk::BufferCopy { src_offset: 0, dst_offset: 0, size: bytes }];
        unsafe { self.ctx.device().cmd_copy_buffer(self.cb, src.raw, dst.raw, &region) };
        self.barrier();
    }

    /// Runs `pipeline` over `groups` workgroups with `push` as its push constants.
    pub fn dispatch<P: bytemuck::Pod>(&mut self, pipeline: &Pipeline, set: &DescriptorSet, push: &P, groups: [u32; 3]) {
        self.bind(pipeline, set, push);
        unsafe { self.ctx.device().cmd_dispatch(self.cb, groups[0], groups[1], groups[2]) };
        self.barrier();
    }

    /// Runs `pipeline` over the workgroups an earlier pass wrote into `args` at byte `offset` (a
    /// `VkDispatchIndirectCommand`).
    pub fn dispatch_indirect<P: bytemuck::Pod>(
        &mut self,
        pipeline: &Pipeline,
        set: &DescriptorSet,
        push: &P,
        args: &Buffer,
        offset: u64,
    ) {
        self.bind(pipeline, set, push);
        unsafe { self.ctx.device().cmd_dispatch_indirect(self.cb, args.raw, offset) };
        self.barrier();
    }

    fn bind<P: bytemuck::Pod>(&mut self, pipeline: &Pipeline, set: &DescriptorSet, push: &P) {
        let device = self.ctx.device();
        let bytes = bytemuck::bytes_of(push);
        debug_assert_eq!(bytes.len() as u32, pipeline.push_size, "push constants of {}", pipeline.name);
        unsafe {
            device.cmd_bind_pipeline(self.cb, vk::PipelineBindPoint::COMPUTE, pipeline.raw);
            if set.raw != vk::DescriptorSet::null() {
                device.cmd_bind_descriptor_sets(
                    self.cb,
                    vk::PipelineBindPoint::COMPUTE,
                    pipeline.layout,
                    0,
                    &[set.raw],
                    &[],
                );
            }
            if !bytes.is_empty() {
                device.cmd_push_constants(self.cb, pipeline.layout, vk::ShaderStageFlags::COMPUTE, 0, bytes);
            }
        }
    }

    /// Opens a named pass: a debug label, and a timestamp when profiling.
    pub fn begin_pass(&mut self, name: &str) {
        assert!(self.open_pass.is_none(), "pass {name} opened inside another pass");
        if let Some(dbg) = &self.ctx.inner.debug_device {
            let cname = CString::new(name).unwrap_or_default();
            let label = vk::DebugUtilsLabelEXT::default().label_name(&cname);
            unsafe { dbg.cmd_begin_debug_utils_label(self.cb, &label) };
        }
        if let Some(p) = self.profiler.as_deref_mut() {
            self.open_pass = p.begin(self.ctx, self.cb, name);
        } else {
            self.open_pass = Some(usize::MAX);
        }
    }

    pub fn end_pass(&mut self) {
        let slot = self.open_pass.take();
        if let (Some(p), Some(slot)) = (self.profiler.as_deref_mut(), slot) {
            if slot != usize::MAX {
                p.end(self.ctx, self.cb, slot);
            }
        }
        if let Some(dbg) = &self.ctx.inner.debug_device {
            unsafe { dbg.cmd_end_debug_utils_label(self.cb) };
        }
    }
}

impl Context {
    /// Records commands with `record`, submits them to the compute queue and waits.
    pub fn submit<R>(&self, record: impl FnOnce(&mut Recorder) -> R) -> Result<R> {
        self.submit_inner(None, record)
    }

    /// As [`Context::submit`], with the passes timed into `profiler`.
    pub fn submit_profiled<R>(&self, profiler: &mut Profiler, record: impl FnOnce(&mut Recorder) -> R) -> Result<R> {
        self.submit_inner(Some(profiler), record)
    }

    fn submit_inner<R>(&self, profiler: Option<&mut Profiler>, record: impl FnOnce(&mut Recorder) -> R) -> Result<R> {
        let device = self.device();
        let mut commands = self.inner.commands.lock().unwrap();
        let pool = commands.pool;
        let cb = unsafe {
            device.allocate_command_buffers(
                &vk::CommandBufferAllocateInfo::default()
                    .command_pool(pool)
                    .level(vk::CommandBufferLevel::PRIMARY)
                    .command_buffer_count(1),
            )
        }?[0];
        let fence = unsafe { device.create_fence(&vk::FenceCreateInfo::default(), None) }?;
        let result = (|| -> Result<R> {
            unsafe {
                device.begin_command_buffer(
                    cb,
                    &vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
                )
            }?;
            let mut rec = Recorder { ctx: self, cb, profiler, open_pass: None };
            if let Some(p) = rec.profiler.as_deref_mut() {
                p.reset(self, cb);
            }
            let value = record(&mut rec);
            assert!(rec.open_pass.is_none(), "a pass was left open");
            unsafe { device.end_command_buffer(cb) }?;
            let cbs = [cb];
            let submit = [vk::SubmitInfo::default().command_buffers(&cbs)];
            {
                let queue = self.inner.queue.lock().unwrap();
                unsafe { device.queue_submit(*queue, &submit, fence) }.context("vkQueueSubmit failed")?;
            }
            unsafe { device.wait_for_fences(&[fence], true, u64::MAX) }
                .context("waiting for the GPU failed (device lost?)")?;
            Ok(value)
        })();
        // The layer's queue thread has let go of the previous submission: it retires in order.
        if let Some((spent_cb, spent_fence)) = commands.spent.replace((cb, fence)) {
            unsafe {
                device.destroy_fence(spent_fence, None);
                device.free_command_buffers(pool, &[spent_cb]);
            }
        }
        result
    }
}
