//! GPU time per named pass from timestamp queries.

use std::sync::Arc;

use anyhow::Result;
use ash::vk;

use super::context::{Context, Inner};
use crate::timing::PassTime;

/// Timestamp query pool for up to `capacity` passes per submission.
pub struct Profiler {
    ctx: Arc<Inner>,
    pool: vk::QueryPool,
    capacity: usize,
    names: Vec<String>,
    period_ns: f64,
    valid_mask: u64,
}

impl Profiler {
    pub fn new(ctx: &Context, capacity: usize) -> Result<Self> {
        let info = ctx.info();
        anyhow::ensure!(
            info.timestamp_valid_bits > 0,
            "{} has no timestamp support on its compute queue; profiling is not available",
            info.name
        );
        let pool = unsafe {
            ctx.device().create_query_pool(
                &vk::QueryPoolCreateInfo::default()
                    .query_type(vk::QueryType::TIMESTAMP)
                    .query_count(2 * capacity as u32),
                None,
            )
        }?;
        let valid_mask =
            if info.timestamp_valid_bits >= 64 { u64::MAX } else { (1u64 << info.timestamp_valid_bits) - 1 };
        Ok(Self {
            ctx: ctx.inner.clone(),
            pool,
            capacity,
            names: Vec::new(),
            period_ns: info.timestamp_period_ns as f64,
            valid_mask,
        })
    }

    pub(crate) fn reset(&mut self, ctx: &Context, cb: vk::CommandBuffer) {
        self.names.clear();
        unsafe { ctx.device().cmd_reset_query_pool(cb, self.pool, 0, 2 * self.capacity as u32) };
    }

    pub(crate) fn begin(&mut self, ctx: &Context, cb: vk::CommandBuffer, name: &str) -> Option<usize> {
        if self.names.len() >= self.capacity {
            log::warn!("profiler full: pass {name} is not timed");
            return None;
        }
        let slot = self.names.len();
        self.names.push(name.to_string());
        unsafe {
            ctx.device().cmd_write_timestamp(cb, vk::PipelineStageFlags::TOP_OF_PIPE, self.pool, 2 * slot as u32)
        };
        Some(slot)
    }

    pub(crate) fn end(&mut self, ctx: &Context, cb: vk::CommandBuffer, slot: usize) {
        unsafe {
            ctx.device().cmd_write_timestamp(cb, vk::PipelineStageFlags::BOTTOM_OF_PIPE, self.pool, 2 * slot as u32 + 1)
        };
    }

    /// The passes of the last profiled submission, in recording order.
    pub fn results(&self) -> Result<Vec<PassTime>> {
        if self.names.is_empty() {
            return Ok(Vec::new());
        }
        let mut ticks = vec![0u64; 2 * self.names.len()];
        unsafe {
            self.ctx.device.get_query_pool_results(
                self.pool,
                0,
                &mut ticks,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }?;
        Ok(self
            .names
            .iter()
            .enumerate()
            .map(|(i, name)| {
                let begin = ticks[2 * i] & self.valid_mask;
                let end = ticks[2 * i + 1] & self.valid_mask;
                let delta = end.wrapping_sub(begin) & self.valid_mask;
                PassTime { name: name.clone(), ms: delta as f64 * self.period_ns * 1e-6 }
            })
            .collect())
    }
}

impl Drop for Profiler {
    fn drop(&mut self) {
        unsafe { self.ctx.device.destroy_query_pool(self.pool, None) };
    }
}
