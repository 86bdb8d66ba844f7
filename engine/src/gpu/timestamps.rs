//! Timestamp queries: a pool of begin/end pairs, read back as milliseconds.

use std::sync::Arc;

use ash::vk;

use super::context::{GpuContext, GpuError, Shared, VkResultExt};

/// A pool of `pairs` begin/end timestamp pairs. Destroyed on drop.
pub struct TimestampPool {
    shared: Arc<Shared>,
    pool: vk::QueryPool,
    pairs: u32,
}

impl Drop for TimestampPool {
    fn drop(&mut self) {
        // SAFETY: the object was created by this owner on a live device (or instance) and is
        // destroyed once, after the work that used it completed (submissions are waited on).
        unsafe { self.shared.device.destroy_query_pool(self.pool, None) };
    }
}

impl TimestampPool {
    /// Creates a pool of `pairs` timestamp pairs, reset and ready to write.
    pub fn new(ctx: &GpuContext, pairs: u32) -> Result<Self, GpuError> {
        // SAFETY: the parent device (or instance) is live and the create info is complete and
        // outlives the call; the new object is owned and destroyed by the value made here.
        let pool = unsafe {
            ctx.shared.device.create_query_pool(
                &vk::QueryPoolCreateInfo::default()
                    .query_type(vk::QueryType::TIMESTAMP)
                    .query_count(2 * pairs.max(1)),
                None,
            )
        }
        .vk("vkCreateQueryPool")?;
        let p = TimestampPool { shared: ctx.shared.clone(), pool, pairs: pairs.max(1) };
        p.reset();
        Ok(p)
    }

    /// Resets every query from the host (hostQueryReset), before recording a new frame.
    pub fn reset(&self) {
        // SAFETY: host query reset (Vulkan 1.2, enabled at device creation) on a pool of this
        // device that no pending submission uses.
        unsafe { self.shared.device.reset_query_pool(self.pool, 0, 2 * self.pairs) };
    }

    /// Writes the begin (`end == false`) or end timestamp of pair `pair`.
    pub fn write(&self, cmd: vk::CommandBuffer, pair: u32, end: bool) {
        assert!(pair < self.pairs, "timestamp pair {pair} out of {}", self.pairs);
        let stage = if end {
            vk::PipelineStageFlags2::ALL_COMMANDS
        } else {
            vk::PipelineStageFlags2::TOP_OF_PIPE
        };
        // SAFETY: `cmd` is a recording command buffer of this device (the one `submit_once` or the
        // caller's contract hands in); every handle recorded belongs to this context.
        unsafe {
            self.shared.device.cmd_write_timestamp2(cmd, stage, self.pool, 2 * pair + end as u32)
        };
    }

    /// Milliseconds between begin and end of each of the first `count` pairs (waits for results).
    pub fn read_ms(&self, count: u32) -> Result<Vec<f64>, GpuError> {
        let count = count.min(self.pairs);
        if count == 0 {
            return Ok(Vec::new());
        }
        let mut raw = vec![0u64; 2 * count as usize];
        // SAFETY: the pool is this device's and `raw` holds one u64 per query read; WAIT returns
        // once the timestamps are written.
        unsafe {
            self.shared.device.get_query_pool_results(
                self.pool,
                0,
                &mut raw,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .vk("vkGetQueryPoolResults")?;
        let (bits, period) =
            (self.shared.timestamp_valid_bits, self.shared.report.limits.timestamp_period_ns);
        Ok(raw.chunks(2).map(|p| shadel_rg::timestamp_ms(p[0], p[1], bits, period)).collect())
    }
}
