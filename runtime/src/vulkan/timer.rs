//! GPU timings per pass from timestamp queries.
//!
//! A [`GpuTimer`] owns a query pool with two timestamps per pass. Within one command buffer:
//! [`GpuTimer::reset`] first, then [`GpuTimer::begin`] / [`GpuTimer::end`] around each named
//! pass; after the submission's fence, [`GpuTimer::read`] converts ticks to milliseconds with
//! the device's `timestampPeriod` (nanoseconds per tick). Timestamps are written at
//! `ALL_COMMANDS`, i.e. when all earlier work has finished, which measures a pass fully when
//! passes run one after another, as they do in the frame graph.

use std::sync::Arc;

use ash::vk;

use super::commands::CommandRecorder;
use super::deferred::Retired;
use super::device::{Device, DeviceShared};
use super::error::{vk_error, Result, RuntimeError};

/// The measured duration of one pass.
#[derive(Clone, Debug, PartialEq)]
pub struct PassTiming {
    pub name: String,
    pub milliseconds: f64,
}

#[derive(Debug)]
struct TimedPass {
    name: String,
    ended: bool,
}

pub struct GpuTimer {
    shared: Arc<DeviceShared>,
    pool: vk::QueryPool,
    capacity: usize,
    passes: Vec<TimedPass>,
}

impl GpuTimer {
    /// A timer for up to `capacity` passes per command buffer.
    pub fn new(device: &Device, capacity: usize) -> Result<Self> {
        let shared = &device.shared;
        if shared.timestamp_valid_bits == 0 || shared.properties.limits.timestamp_period <= 0.0 {
            return Err(RuntimeError::Timer {
                reason: format!(
                    "device `{}` does not support timestamps on its graphics queue",
                    shared.physical.info.name
                ),
            });
        }
        let query_count = u32::try_from(capacity * 2).ok().filter(|&n| n > 0).ok_or_else(|| RuntimeError::Timer {
            reason: format!("capacity {capacity} is not a usable number of passes"),
        })?;
        let info = vk::QueryPoolCreateInfo::default().query_type(vk::QueryType::TIMESTAMP).query_count(query_count);
        // SAFETY: the device is valid.
        let pool = unsafe { shared.raw.create_query_pool(&info, None) }.map_err(vk_error("vkCreateQueryPool"))?;
        Ok(Self { shared: Arc::clone(shared), pool, capacity, passes: Vec::new() })
    }

    /// Resets the queries and forgets earlier passes; record before the first `begin`,
    /// outside any rendering pass.
    pub fn reset(&mut self, rec: &mut CommandRecorder) {
        self.passes.clear();
        // SAFETY: the command buffer is recording; the pool has `capacity * 2` queries.
        unsafe { rec.device().cmd_reset_query_pool(rec.raw(), self.pool, 0, (self.capacity * 2) as u32) };
    }

    /// Writes the start timestamp of pass `name`.
    pub fn begin(&mut self, rec: &mut CommandRecorder, name: &str) -> Result<()> {
        if self.passes.len() == self.capacity {
            return Err(self.misuse(format!("pass `{name}` exceeds the capacity of {} passes", self.capacity)));
        }
        if self.passes.iter().any(|p| p.name == name) {
            return Err(self.misuse(format!("pass `{name}` was already timed")));
        }
        let query = (self.passes.len() * 2) as u32;
        self.passes.push(TimedPass { name: name.to_owned(), ended: false });
        self.write(rec, query);
        Ok(())
    }

    /// Writes the end timestamp of pass `name`.
    pub fn end(&mut self, rec: &mut CommandRecorder, name: &str) -> Result<()> {
        let index = self
            .passes
            .iter()
            .position(|p| p.name == name && !p.ended)
            .ok_or_else(|| self.misuse(format!("pass `{name}` was not begun")))?;
        self.passes[index].ended = true;
        self.write(rec, (index * 2 + 1) as u32);
        Ok(())
    }

    /// The duration of every pass, in the order they were begun. Call after the fence of the
    /// submission that recorded them.
    pub fn read(&self) -> Result<Vec<PassTiming>> {
        if let Some(open) = self.passes.iter().find(|p| !p.ended) {
            return Err(self.misuse(format!("pass `{}` was never ended", open.name)));
        }
        if self.passes.is_empty() {
            return Ok(Vec::new());
        }
        let mut ticks = vec![0u64; self.passes.len() * 2];
        // SAFETY: the pool has at least this many queries; without WAIT this never blocks.
        unsafe { self.shared.raw.get_query_pool_results(self.pool, 0, &mut ticks, vk::QueryResultFlags::TYPE_64) }
            .map_err(|result| match result {
                vk::Result::NOT_READY => {
                    self.misuse("results are not ready: read them after the submission's fence".to_owned())
                }
                other => vk_error("vkGetQueryPoolResults")(other),
            })?;
        let period_ns = f64::from(self.shared.properties.limits.timestamp_period);
        let mask = match self.shared.timestamp_valid_bits {
            64.. => u64::MAX,
            bits => (1u64 << bits) - 1,
        };
        Ok(self
            .passes
            .iter()
            .zip(ticks.chunks_exact(2))
            .map(|(pass, pair)| PassTiming {
                name: pass.name.clone(),
                milliseconds: elapsed_ms(pair[0], pair[1], mask, period_ns),
            })
            .collect())
    }

    fn write(&self, rec: &mut CommandRecorder, query: u32) {
        // SAFETY: the query was reset in this command buffer and is written once.
        unsafe {
            rec.device().cmd_write_timestamp2(rec.raw(), vk::PipelineStageFlags2::ALL_COMMANDS, self.pool, query)
        };
    }

    fn misuse(&self, reason: String) -> RuntimeError {
        RuntimeError::Timer { reason }
    }
}

impl Drop for GpuTimer {
    fn drop(&mut self) {
        self.shared.retire(Retired::QueryPool(self.pool));
    }
}

/// Milliseconds between two timestamps, allowing for the counter wrapping at `mask`.
fn elapsed_ms(begin: u64, end: u64, mask: u64, period_ns: f64) -> f64 {
    let ticks = end.wrapping_sub(begin) & mask;
    ticks as f64 * period_ns / 1.0e6
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_convert_with_period_and_wrap() {
        assert_eq!(elapsed_ms(1_000, 3_000_000, u64::MAX, 1.0), 2.999);
        // A 36-bit counter that wrapped between the two stamps.
        let mask = (1u64 << 36) - 1;
        let ms = elapsed_ms(mask - 9, 10, mask, 2.0);
        assert_eq!(ms, 20.0 * 2.0 / 1.0e6);
    }
}
