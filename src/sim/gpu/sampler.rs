//! A sample reduced on the GPU: the closest pair by a grid whose side is the previous
//! closest pair's distance now (an actual pair, so the closest is at most that), and the
//! extremes over the drones still flying, as picks (which drone); the kernels copy the
//! named drones' states beside the picks, and the host measures each value in f64 from
//! them with the same code as the host-side sample. Only about a kilobyte comes back.
//!
//! The picks compare what the GPU holds: altitudes as double-floats (exact order), squared
//! speeds and accelerations and the double-float difference of two positions in f32. So the
//! drone picked is the host's but where two values tie within f32 rounding (a relative
//! 1e-7), and then the value reported is the other drone's, as close.

use super::layout::{GpuParams, GpuState};
use super::{bind_group, kernels, storage, zeroed, WORKGROUP};
use bytemuck::{Pod, Zeroable};

/// What a sample asks (`SampleParams` in WGSL).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuSampleParams {
    /// The previous sample's closest pair: its distance now bounds the search.
    pub hint_i: u32,
    /// Its second drone.
    pub hint_j: u32,
    /// The most the search radius may be, m.
    pub cap: f32,
    /// 1: the speed and acceleration maxima too (multirotors).
    pub kinematics: u32,
    /// The step (failed drones are left out of the extremes).
    pub step: u32,
    /// Padding to 16 bytes.
    pub _pad: [u32; 3],
}

/// One pick (`Pick` in WGSL): a value as the double-float `hi + lo`, its drone (`u32::MAX`:
/// none) and, for the closest pair (`hi`: squared distance), the second drone.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuPick {
    /// Value, high part.
    pub hi: f32,
    /// Value, low part.
    pub lo: f32,
    /// Drone.
    pub i: u32,
    /// Second drone of a pair.
    pub j: u32,
}

/// A sample's picks (`SamplePartial` in WGSL).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuSamplePartial {
    /// The closest pair within the search radius.
    pub pair: GpuPick,
    /// Highest altitude.
    pub top: GpuPick,
    /// Lowest altitude.
    pub bottom: GpuPick,
    /// Largest horizontal speed (squared).
    pub speed_h: GpuPick,
    /// Largest climb rate.
    pub climb: GpuPick,
    /// Largest descent rate.
    pub descent: GpuPick,
    /// Largest acceleration (squared).
    pub accel: GpuPick,
    /// Largest move since the previous sample (squared), failed drones included.
    pub moved: GpuPick,
}

/// What comes back (`SampleResult` in WGSL): the picks and the state and wind of each drone
/// they name, in the order pair i, pair j, top, bottom, speed, climb, descent, accel.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuSampleResult {
    /// The picks.
    pub part: GpuSamplePartial,
    /// The named drones' states.
    pub states: [GpuState; 8],
    /// Their winds, m/s.
    pub winds: [[f32; 4]; 8],
}

const _: () = {
    assert!(std::mem::size_of::<GpuSampleParams>() == 32);
    assert!(std::mem::size_of::<GpuSamplePartial>() == 128);
    assert!(std::mem::size_of::<GpuSampleResult>() == 128 + 8 * 112 + 8 * 16);
};

/// The sample kernels, in dispatch order after `grid_clear`: count, (`grid_scan`), scatter,
/// near, reduce.
pub const SAMPLE_KERNELS: [&str; 4] = [
    "sample_count",
    "sample_scatter",
    "sample_near",
    "sample_reduce",
];

/// The buffers, pipelines and bind groups of the GPU sample.
pub struct Sampler {
    params: wgpu::Buffer,
    result: wgpu::Buffer,
    result_read: wgpu::Buffer,
    pipelines: [wgpu::ComputePipeline; 4],
    /// [kernel][cur]: count, scatter, reduce over `states[cur]`.
    groups: [[wgpu::BindGroup; 2]; 3],
    /// The near kernel's [cur][out]: over `states[cur]`, writing `prev[out]`.
    near: [[wgpu::BindGroup; 2]; 2],
    /// Positions at two samples, n (a, 0), (lo, 0) pairs each: each sample reads one and
    /// writes the other.
    prev: [wgpu::Buffer; 2],
    /// `grid_clear` and `grid_scan` over the sample's grid.
    grid_groups: [wgpu::BindGroup; 2],
    table_groups: u32,
    n_groups: u32,
}

/// The backend's buffers the sample reads.
pub struct Inputs<'a> {
    /// Parameters (uniform).
    pub params: &'a wgpu::Buffer,
    /// The ping-pong states.
    pub states: [&'a wgpu::Buffer; 2],
    /// Fault words.
    pub faults: &'a wgpu::Buffer,
    /// The world's per-drone state (winds).
    pub world: &'a wgpu::Buffer,
    /// The `grid_clear` and `grid_scan` pipelines.
    pub clear: &'a wgpu::ComputePipeline,
    /// See `clear`.
    pub scan: &'a wgpu::ComputePipeline,
}

impl Sampler {
    /// The sample of `p.n` drones over `inp`, its pipelines built with `constants`.
    pub fn new(dev: &wgpu::Device, p: &GpuParams, inp: Inputs, constants: &[(&str, f64)]) -> Self {
        let n = p.n as usize;
        let table = p.grid_mask as usize + 1;
        let zeros = |label: &str, size: usize, usage| zeroed(dev, label, size, usage);
        let st = wgpu::BufferUsages::STORAGE;
        let dst = wgpu::BufferUsages::COPY_DST;
        let params = storage(
            dev,
            "sample params",
            bytemuck::bytes_of(&GpuSampleParams::default()),
            dst,
        );
        let grid = zeros("sample grid", 8 * table, st);
        let sorted = zeros("sample sorted", 32 * n, st);
        let size_part = std::mem::size_of::<GpuSamplePartial>();
        let partials = zeros("sample partials", p.n_groups as usize * size_part, st);
        let size_res = std::mem::size_of::<GpuSampleResult>();
        let result = zeros("sample result", size_res, st | wgpu::BufferUsages::COPY_SRC);
        let result_read = zeros(
            "sample result read",
            size_res,
            wgpu::BufferUsages::MAP_READ | dst,
        );
        let pipelines = SAMPLE_KERNELS.map(|k| kernels::pipeline(dev, k, constants));
        let prev = [0, 1].map(|_| zeros("sample prev", 32 * n, st | wgpu::BufferUsages::COPY_SRC));
        let bind = |pl: &wgpu::ComputePipeline, label: &str, bufs: &[&wgpu::Buffer]| {
            bind_group(dev, pl, label, bufs)
        };
        let groups = [
            [0, 1].map(|c| {
                bind(
                    &pipelines[0],
                    "sample_count",
                    &[inp.params, &params, inp.states[c], &grid],
                )
            }),
            [0, 1].map(|c| {
                bind(
                    &pipelines[1],
                    "sample_scatter",
                    &[inp.params, &params, inp.states[c], &grid, &sorted],
                )
            }),
            [0, 1].map(|c| {
                bind(
                    &pipelines[3],
                    "sample_reduce",
                    &[inp.params, &partials, inp.states[c], inp.world, &result],
                )
            }),
        ];
        let near = [0, 1].map(|c| {
            [0, 1].map(|out| {
                bind(
                    &pipelines[2],
                    "sample_near",
                    &[
                        inp.params,
                        &params,
                        inp.states[c],
                        &grid,
                        &sorted,
                        inp.faults,
                        inp.world,
                        &partials,
                        &prev[1 - out],
                        &prev[out],
                    ],
                )
            })
        });
        let grid_groups = [
            bind(inp.clear, "sample grid_clear", &[inp.params, &grid]),
            bind(inp.scan, "sample grid_scan", &[inp.params, &grid]),
        ];
        Self {
            params,
            result,
            result_read,
            pipelines,
            groups,
            near,
            prev,
            grid_groups,
            table_groups: (table as u32).div_ceil(WORKGROUP),
            n_groups: p.n_groups,
        }
    }

    /// Writes `sp` and records the sample of `states[cur]`, its positions into `prev[out]`
    /// (the moves are taken from the other), and the copy of its result for reading
    /// (`clear`, `scan`: the backend's `grid_clear` and `grid_scan` pipelines); returns the
    /// buffer to read once submitted.
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &self,
        queue: &wgpu::Queue,
        enc: &mut wgpu::CommandEncoder,
        [clear, scan]: [&wgpu::ComputePipeline; 2],
        cur: usize,
        out: usize,
        sp: &GpuSampleParams,
    ) -> &wgpu::Buffer {
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(sp));
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("sample"),
                timestamp_writes: None,
            });
            let steps: [(&wgpu::ComputePipeline, &wgpu::BindGroup, u32); 6] = [
                (clear, &self.grid_groups[0], self.table_groups),
                (&self.pipelines[0], &self.groups[0][cur], self.n_groups),
                (scan, &self.grid_groups[1], 1),
                (&self.pipelines[1], &self.groups[1][cur], self.n_groups),
                (&self.pipelines[2], &self.near[cur][out], self.n_groups),
                (&self.pipelines[3], &self.groups[2][cur], 1),
            ];
            for (pl, g, n) in steps {
                pass.set_pipeline(pl);
                pass.set_bind_group(0, g, &[]);
                pass.dispatch_workgroups(n, 1, 1);
            }
        }
        let size = std::mem::size_of::<GpuSampleResult>() as u64;
        enc.copy_buffer_to_buffer(&self.result, 0, &self.result_read, 0, size);
        &self.result_read
    }
}

impl Sampler {
    /// The positions buffer `side` (written by the sample that wrote it): n pairs of vec4,
    /// (a, 0) then (lo, 0).
    pub fn prev(&self, side: usize) -> &wgpu::Buffer {
        &self.prev[side]
    }
}
