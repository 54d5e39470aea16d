//! Device time per kernel from timestamp queries (`bench --kernels`): while it is on, each
//! dispatch of a batch runs in a compute pass of its own with a timestamp at its start and
//! its end, and the differences add up per kernel. Needs the adapter's `TIMESTAMP_QUERY`.

use crate::error::{Error, Result};

/// Most dispatches timed in one batch (two queries each; wgpu allows 4096 per set).
pub const MAX_TIMED: usize = 2048;

/// Device time of one kernel over the timed batches.
#[derive(Clone, Debug, serde::Serialize)]
pub struct KernelTime {
    /// Kernel (`shaders/NAME.wgsl`).
    pub kernel: String,
    /// Dispatches timed.
    pub dispatches: u64,
    /// Device time in all, s.
    pub seconds: f64,
}

/// The query set, its resolve and read-back buffers, and the totals so far.
pub struct KernelTiming {
    set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    read: wgpu::Buffer,
    /// Nanoseconds per timestamp tick.
    period_ns: f64,
    /// The kernels' names, by index.
    names: Vec<String>,
    totals: Vec<(u64, f64)>,
}

impl KernelTiming {
    /// Timing of the kernels `names` (a dispatch names its kernel by index) on `device`, or
    /// an error naming the missing feature.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        adapter: &str,
        names: &[&str],
    ) -> Result<Self> {
        if !device.features().contains(wgpu::Features::TIMESTAMP_QUERY) {
            return Err(Error::Backend(format!(
                "{adapter}: the adapter has no timestamp queries (TIMESTAMP_QUERY)"
            )));
        }
        let bytes = (MAX_TIMED * 2 * 8) as u64;
        let buffer = |label: &str, usage| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: bytes,
                usage,
                mapped_at_creation: false,
            })
        };
        Ok(Self {
            set: device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("kernel timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: (MAX_TIMED * 2) as u32,
            }),
            resolve: buffer(
                "timestamps resolve",
                wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            ),
            read: buffer(
                "timestamps read",
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            ),
            period_ns: queue.get_timestamp_period() as f64,
            names: names.iter().map(|n| n.to_string()).collect(),
            totals: vec![(0, 0.0); names.len()],
        })
    }

    /// The pass descriptor's timestamps of dispatch `k` of a batch.
    pub fn writes(&self, k: usize) -> wgpu::ComputePassTimestampWrites<'_> {
        wgpu::ComputePassTimestampWrites {
            query_set: &self.set,
            beginning_of_pass_write_index: Some(2 * k as u32),
            end_of_pass_write_index: Some(2 * k as u32 + 1),
        }
    }

    /// Resolves the first `count` dispatches' queries into the read-back buffer.
    pub fn resolve(&self, enc: &mut wgpu::CommandEncoder, count: usize) {
        let q = (2 * count) as u32;
        enc.resolve_query_set(&self.set, 0..q, &self.resolve, 0);
        enc.copy_buffer_to_buffer(&self.resolve, 0, &self.read, 0, q as u64 * 8);
    }

    /// After the batch's submission finished: adds the durations of `kernels` (the kernel
    /// index of each timed dispatch, in order).
    pub fn collect(&mut self, device: &wgpu::Device, kernels: &[usize]) -> Result<()> {
        let size = (kernels.len() * 16) as u64;
        if size == 0 {
            return Ok(());
        }
        let slice = self.read.slice(..size);
        slice.map_async(wgpu::MapMode::Read, |_| {});
        crate::gpu::wait_idle(device, "kernel timestamps").map_err(Error::Backend)?;
        {
            let view = slice
                .get_mapped_range()
                .map_err(|e| Error::Backend(format!("kernel timestamps: {e}")))?;
            let t: &[u64] = bytemuck::cast_slice(&view);
            for (k, &kernel) in kernels.iter().enumerate() {
                let ticks = t[2 * k + 1].saturating_sub(t[2 * k]);
                let e = &mut self.totals[kernel];
                e.0 += 1;
                e.1 += ticks as f64 * self.period_ns * 1e-9;
            }
        }
        self.read.unmap();
        Ok(())
    }

    /// The totals per kernel that ran, in the order of the names.
    pub fn times(&self) -> Vec<KernelTime> {
        self.names
            .iter()
            .zip(&self.totals)
            .filter(|(_, t)| t.0 > 0)
            .map(|(name, t)| KernelTime {
                kernel: name.clone(),
                dispatches: t.0,
                seconds: t.1,
            })
            .collect()
    }
}
