//! The GPU backend (wgpu, f32). State lives on the GPU for the whole run: ping-pong state
//! buffers, many control steps recorded per submit, the step counter advanced by the
//! `reduce` kernel; only step records (and, when asked, positions) are read back. One
//! backend may fly many worlds of one plan (the seeds of a verdict) as one swarm
//! (`worlds.rs`).

pub mod buffers;
pub mod kernels;
pub mod layout;
pub mod plain;
pub mod sampler;
pub mod step;
pub mod timing;
mod vehicle;
pub mod worlds;

pub use vehicle::GpuVehicle;

use super::{Backend, StepPartial, StepRecord, Swarm};
use crate::control::Law;
use crate::error::{Error, Result};
use crate::gpu::GpuContext;
use crate::world::faults::FaultMode;
use glam::DVec3;
use layout::*;
use step::{StepBuffers, StepKernel, StepKernels};
use wgpu::util::DeviceExt;

/// Threads per workgroup of every kernel (`WG` in WGSL).
pub const WORKGROUP: u32 = 256;
/// Most control steps recorded in one submit (frames and records buffers hold this many).
pub const MAX_BATCH: usize = 512;
/// Drones a lane of the packed reduction folds (`LANE` in `shaders/reduce_lanes.wgsl`).
pub const LANE: u32 = 32;
/// Unit roundoff of f32.
pub const EPS_F32: f64 = f32::EPSILON as f64 / 2.0;

/// GPU backend over vehicle model `V`.
pub struct GpuBackend<V: GpuVehicle> {
    swarm: Swarm<V>,
    origin: DVec3,
    ctx: GpuContext,
    records_read: wgpu::Buffer,
    states_read: wgpu::Buffer,
    links_read: Option<wgpu::Buffer>,
    world_read: wgpu::Buffer,
    /// The worlds flown as one swarm (one for a single flight): world `w`'s drones are the
    /// slots `w n .. (w + 1) n` of every per-drone buffer.
    worlds: Vec<WorldSlot>,
    /// The step's pipelines and bind groups, and the buffers they bind (the backend's own
    /// handles to them; kept to compile the kernels again when a collision switches the
    /// failures on).
    kernels: StepKernels,
    bufs: StepBuffers,
    cur: usize,
    step: u64,
    /// Workgroups of the per-drone kernels (all worlds').
    n_groups: u32,
    /// Lanes of [`LANE`] drones a world (the packed reduction's first fold).
    lanes: u32,
    /// Device time per kernel, while it is on (`time_kernels`).
    timing: Option<timing::KernelTiming>,
    /// The closest pair at the last sample, (distance m, drones): the next search's bound.
    last_closest: Option<(f64, [usize; 2])>,
    /// The sample on the GPU (None for fewer than two drones).
    sampler: Option<sampler::Sampler>,
    /// Where samples are reduced.
    sample_on: SampleOn,
    /// Samples reduced on the GPU so far (the rest on the host).
    gpu_samples: u64,
    /// The step at which a GPU sample last wrote each of the sampler's position buffers.
    prev_written: [Option<u64>; 2],
    /// The steps of the last sample and of the one before (any kind).
    sample_steps: [Option<u64>; 2],
    /// Read-backs of every drone's state so far.
    state_reads: u64,
    /// The body positions the last sample read and its step: `positions` at that step (the
    /// collision check right after the sample) takes them instead of reading them again.
    sampled: Option<(u64, Vec<DVec3>)>,
    /// The parameters as uploaded (a collision switches the failures on).
    params_host: GpuParams,
}

/// One world of the swarm: what differs between the seeds of one plan.
struct WorldSlot {
    /// Its wind, position error and faults (its own seed).
    world: std::sync::Arc<crate::world::World>,
    /// Its common position error, followed step by step.
    common: crate::world::position::CommonTrack,
    /// Its `H_d` at the previous step.
    h_prev: f64,
}

/// A bind group of `p`'s group 0 binding `bufs` in order.
fn bind_group(
    dev: &wgpu::Device,
    p: &wgpu::ComputePipeline,
    label: &str,
    bufs: &[&wgpu::Buffer],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = bufs
        .iter()
        .enumerate()
        .map(|(i, b)| wgpu::BindGroupEntry {
            binding: i as u32,
            resource: b.as_entire_binding(),
        })
        .collect();
    dev.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout: &p.get_bind_group_layout(0),
        entries: &entries,
    })
}

/// A zeroed buffer of `size` bytes (16 at least: wgpu refuses zero-sized bindings).
fn zeroed(dev: &wgpu::Device, label: &str, size: usize, usage: wgpu::BufferUsages) -> wgpu::Buffer {
    dev.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(16) as u64,
        usage,
        mapped_at_creation: false,
    })
}

fn storage(
    device: &wgpu::Device,
    label: &str,
    bytes: &[u8],
    extra: wgpu::BufferUsages,
) -> wgpu::Buffer {
    // wgpu refuses zero-sized bindings: pad empty arrays (an edgeless graph) to 16 bytes.
    let pad = [0u8; 16];
    let contents = if bytes.is_empty() { &pad[..] } else { bytes };
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents,
        usage: wgpu::BufferUsages::STORAGE | extra,
    })
}

impl<V: GpuVehicle> GpuBackend<V> {
    /// Uploads the swarm at t = 0 onto the context's device. Refuses, before allocating,
    /// swarms that exceed the device's buffer or dispatch limits.
    pub fn new(swarm: Swarm<V>, ctx: GpuContext) -> Result<Self> {
        Self::new_worlds(vec![swarm], ctx)
    }

    /// Uploads `swarms`, the worlds of one plan (the same vehicle, law, graph, references
    /// and world switches; their seeds, and so their wind fields, position errors, faults
    /// and initial deviations, may differ), as one swarm of `K n` drones at t = 0: every
    /// step is one dispatch chain for all of them, and each world flies as its single
    /// flight (`worlds.rs`). Refuses worlds that differ in more, and swarms beyond the
    /// device's limits, before allocating.
    pub fn new_worlds(swarms: Vec<Swarm<V>>, ctx: GpuContext) -> Result<Self> {
        let Some(swarm) = swarms.first().cloned() else {
            return Err(Error::Backend("no world to fly".into()));
        };
        let k = swarms.len();
        let n = swarm.len();
        if swarm.law == Law::Dmpc {
            return Err(Error::Backend(
                "controller.kind = \"dmpc\" runs on the CPU backend only (use --backend cpu)"
                    .into(),
            ));
        }
        let limits = ctx.device.limits();
        let slots = k * n;
        let n_groups = (slots as u64).div_ceil(WORKGROUP as u64).max(1);
        if n_groups > limits.max_compute_workgroups_per_dimension as u64 {
            return Err(Error::Backend(format!(
                "{k} world(s) of {n} drones need {n_groups} workgroups; {} allows {} per dispatch",
                ctx.adapter, limits.max_compute_workgroups_per_dimension
            )));
        }
        if k > WORKGROUP as usize {
            return Err(Error::Backend(format!(
                "{k} worlds: at most {WORKGROUP} fly as one swarm"
            )));
        }
        let n_groups = n_groups as u32;
        let lanes = (n as u32).div_ceil(LANE).max(1);
        let nnz = swarm.graph.col.len();
        let largest = [
            slots * std::mem::size_of::<GpuDroneError>(),
            slots * std::mem::size_of::<GpuState>(),
            n * swarm.reference.keyframes() * 16,
            k * nnz * 4,
            k * MAX_BATCH * std::mem::size_of::<GpuFrame>(),
        ]
        .into_iter()
        .max()
        .unwrap_or(0) as u64;
        let max_binding = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        if largest > max_binding {
            return Err(Error::Backend(format!(
                "{k} world(s) of {n} drones need a {largest}-byte storage buffer; {} allows {max_binding} bytes per binding (use fewer drones or the CPU backend)",
                ctx.adapter
            )));
        }
        let f0 = swarm.reference.frame(0.0);
        let origin = f0.leader.p;
        let g = &swarm.gains;
        let law = match swarm.law {
            Law::Ph => law_ids::PH,
            Law::Cb | Law::Dmpc => law_ids::CB,
        };
        let mut params = GpuParams {
            n: n as u32,
            vehicle: V::KIND,
            law,
            n_groups,
            dt: swarm.dt as f32,
            kp_h: g.kp.x as f32,
            kp_v: g.kp.z as f32,
            kc_h: g.kc.x as f32,
            kc_v: g.kc.z as f32,
            r_along: g.r_along as f32,
            r_cross: g.r_cross as f32,
            r_z: g.r_z as f32,
            kd: g.kd as f32,
            pinning: g.pinning as f32,
            eps: EPS_F32 as f32,
            one: 1.0,
            worlds: k as u32,
            nnz: nnz as u32,
            world_groups: lanes,
            ..Default::default()
        };
        swarm.vehicle.params(&mut params);
        world_params(&mut params, &swarm, origin);
        // The filter's grid (and the sample's) holds every world's drones.
        params.grid_mask = crate::control::cbf::table_size(k * n) as u32 - 1;
        params.world = worlds::same_plan(&swarms, &params, origin)?;
        let params_host = params;
        let (bufs, readback) = StepBuffers::new(&ctx, &swarms, &params_host, origin)?;
        let dev = &ctx.device;
        // The vehicle, the law and the world's bits as pipeline constants (the shaders'
        // VEHICLE, LAW and WORLD).
        let constants = step::constants(V::KIND, law, params_host.world);
        let kernels = StepKernels::new(dev, &bufs, &constants);
        // The sample's kernels know one world: many worlds are sampled on the host.
        let sampler = (n >= 2 && k == 1).then(|| {
            let inputs = sampler::Inputs {
                params: &bufs.params,
                states: [&bufs.states[0], &bufs.states[1]],
                faults: &bufs.faults,
                world: &bufs.world,
                clear: &kernels.pipelines[StepKernel::GridClear as usize],
                scan: &kernels.pipelines[StepKernel::GridScan as usize],
            };
            sampler::Sampler::new(dev, &params_host, inputs, &constants)
        });
        if let Some(e) = ctx.take_error() {
            return Err(Error::Backend(format!("{}: {e}", ctx.adapter)));
        }
        let worlds = swarms
            .into_iter()
            .map(|sw| WorldSlot {
                world: sw.world,
                common: Default::default(),
                h_prev: 0.0,
            })
            .collect();
        let sample_on = match k {
            1 => SampleOn::default_for(&ctx.adapter),
            _ => SampleOn::Host,
        };
        Ok(Self {
            last_closest: None,
            sampler,
            sample_on,
            gpu_samples: 0,
            prev_written: [None; 2],
            sample_steps: [None; 2],
            state_reads: 0,
            sampled: None,
            params_host,
            swarm,
            origin,
            ctx,
            records_read: readback.records,
            states_read: readback.states,
            links_read: readback.links,
            world_read: readback.world,
            worlds,
            kernels,
            bufs,
            cur: 0,
            step: 0,
            n_groups,
            lanes,
            timing: None,
        })
    }

    /// The device context (a renderer on the same device reads the state buffer directly).
    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    /// The current state buffer (`GpuState` records: position high parts in `a`, low parts
    /// in `lo`), for readers on the same device: no CPU copy of positions.
    pub fn state_buffer(&self) -> super::StateBuffer<'_> {
        super::StateBuffer {
            ctx: &self.ctx,
            buffer: &self.bufs.states[self.cur],
            n: self.swarm.len(),
            origin: self.origin,
            stride: (std::mem::size_of::<GpuState>() / 16) as u32,
            hi: (std::mem::offset_of!(GpuState, a) / 16) as u32,
            lo: (std::mem::offset_of!(GpuState, lo) / 16) as u32,
        }
    }

    /// Starts timing every kernel on the device (timestamp queries; each dispatch then runs
    /// in a pass of its own, so timed batches are slower than untimed ones).
    pub fn time_kernels(&mut self) -> Result<()> {
        let adapter = self.ctx.adapter.to_string();
        let names = StepKernel::ALL.map(StepKernel::name);
        self.timing = Some(timing::KernelTiming::new(
            &self.ctx.device,
            &self.ctx.queue,
            &adapter,
            &names,
        )?);
        Ok(())
    }

    /// Device time per kernel since `time_kernels` (empty when not timing).
    pub fn kernel_times(&self) -> Vec<timing::KernelTime> {
        self.timing.as_ref().map_or(Vec::new(), |t| t.times())
    }

    /// The adapter the backend runs on.
    pub fn adapter(&self) -> String {
        self.ctx.adapter.to_string()
    }

    /// Where samples are reduced from now on (default: [`SampleOn::default_for`] the adapter).
    pub fn set_sample_on(&mut self, on: SampleOn) {
        self.sample_on = on;
    }

    /// How many times every drone's state was read back so far.
    pub fn state_reads(&self) -> u64 {
        self.state_reads
    }

    /// How many samples were reduced on the GPU so far.
    pub fn gpu_samples(&self) -> u64 {
        self.gpu_samples
    }

    /// Replaces world 0's states (equivalence tests start both backends from the same
    /// states).
    pub fn set_states(&mut self, states: &[V::State]) {
        self.sampled = None;
        self.prev_written = [None; 2];
        let g: Vec<GpuState> = states.iter().map(|s| V::to_gpu(s, self.origin)).collect();
        self.ctx
            .queue
            .write_buffer(&self.bufs.states[self.cur], 0, bytemuck::cast_slice(&g));
    }

    /// Reads the current states back (f32 values widened to f64): world 0's.
    pub fn states(&mut self) -> Result<Vec<V::State>> {
        let g = self.gpu_states(0, 1)?;
        Ok(g.iter().map(|s| V::from_gpu(s, self.origin)).collect())
    }

    /// The raw states of worlds `first .. first + count`, world by world (`n` each).
    fn gpu_states(&mut self, first: usize, count: usize) -> Result<Vec<GpuState>> {
        let per = self.swarm.len() * std::mem::size_of::<GpuState>();
        let (at, len) = (first * per, count * per);
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(
            &self.bufs.states[self.cur],
            at as u64,
            &self.states_read,
            0,
            (len as u64).max(16),
        );
        self.ctx.queue.submit([enc.finish()]);
        let g = self.read(&self.states_read, len as u64)?;
        self.state_reads += 1;
        Ok(g)
    }

    fn wait(&self) -> Result<()> {
        crate::gpu::wait_idle(&self.ctx.device, &self.ctx.adapter.to_string())
            .map_err(Error::Backend)?;
        if let Some(e) = self.ctx.take_error() {
            return Err(Error::Backend(format!("{}: {e}", self.ctx.adapter)));
        }
        Ok(())
    }

    fn read<T: bytemuck::Pod>(&self, buf: &wgpu::Buffer, size: u64) -> Result<Vec<T>> {
        if size == 0 {
            return Ok(Vec::new());
        }
        let slice = buf.slice(..size);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.wait()?;
        rx.recv()
            .map_err(|_| Error::Backend("buffer map callback never ran".into()))?
            .map_err(|e| {
                Error::Backend(format!("{}: reading back failed: {e}", self.ctx.adapter))
            })?;
        let out = {
            let view = slice
                .get_mapped_range()
                .map_err(|e| Error::Backend(format!("{}: {e}", self.ctx.adapter)))?;
            bytemuck::cast_slice::<u8, T>(&view).to_vec()
        };
        buf.unmap();
        Ok(out)
    }

    /// The references' part of the frame at `step` (the leader, the rotation, the timeline),
    /// the same for every world; [`Self::world_frame`] fills in a world's part.
    fn reference_frame(&self, step: u64) -> GpuFrame {
        let sw = &self.swarm;
        let n = sw.len();
        let t = step as f64 * sw.dt;
        let f = sw.reference.frame(t);
        let (p, p_lo) = split3(f.leader.p - self.origin);
        GpuFrame {
            p,
            p_lo,
            v: v4(f.leader.v),
            a: v4(f.leader.a),
            j: v4(f.leader.j),
            rot: [f.cos as f32, f.sin as f32, f.rate as f32, t as f32],
            blend: f.blend.map(|b| b.map(|x| x as f32)),
            keys: [(f.from * n) as u32, (f.to * n) as u32, 0, 0],
            ..Default::default()
        }
    }

    /// `base` (the references' frame at `step`) with world `w`'s wind, position error and
    /// event.
    fn world_frame(&mut self, w: usize, step: u64, base: &GpuFrame) -> GpuFrame {
        let slot = &mut self.worlds[w];
        let ws = slot.world.at_step(&mut slot.common, step, self.swarm.dt);
        GpuFrame {
            keys: [base.keys[0], base.keys[1], ws.event.active, ws.event.ended],
            wind: v4(ws.wind),
            shift: v4(ws.shift),
            mean: v4(slot.world.mean),
            common_error: v4(ws.common),
            event: [
                ws.event.ab.0 as f32,
                ws.event.ab.1 as f32,
                ws.event.sigma as f32,
                if ws.event.start { 1.0 } else { 0.0 },
            ],
            event_common: v4(ws.event.common),
            ..*base
        }
    }

    /// Records `steps` (<= MAX_BATCH) control steps of every world in one submit and reads
    /// their records: each world's, or the error that ended it (a non-finite state).
    fn batch(&mut self, steps: usize) -> Result<Vec<Result<Vec<StepRecord>>>> {
        self.upload_frames(steps);
        let mut enc = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("steps"),
            });
        let list = self.dispatches(steps);
        self.encode(&mut enc, &list);
        // Which kernel each timed dispatch ran (only kept while timing).
        let kernels: Vec<usize> = match self.timing {
            Some(_) => list.iter().map(|d| d.0 as usize).collect(),
            None => Vec::new(),
        };
        let k_worlds = self.worlds.len();
        let size = (steps * k_worlds * std::mem::size_of::<GpuPartial>()) as u64;
        enc.copy_buffer_to_buffer(&self.bufs.records, 0, &self.records_read, 0, size);
        self.ctx.queue.submit([enc.finish()]);
        let recs: Vec<GpuPartial> = self.read(&self.records_read, size)?;
        if let Some(tm) = self.timing.as_mut() {
            tm.collect(&self.ctx.device, &kernels)?;
        }
        // The GPU ran every step of the batch: the counter and the ping-pong side follow it
        // whatever the records say (a non-finite step leaves the backend consistent).
        let first = self.step;
        self.step += steps as u64;
        if steps % 2 == 1 {
            self.cur = 1 - self.cur;
        }
        Ok(self.records_of(&recs, first, steps))
    }

    /// The batch's per-step frames of every world, and the step counter, to the GPU.
    fn upload_frames(&mut self, steps: usize) {
        let k_worlds = self.worlds.len();
        let mut frames = Vec::with_capacity(steps * k_worlds);
        for k in 0..steps {
            let step = self.step + k as u64;
            let base = self.reference_frame(step);
            for w in 0..k_worlds {
                frames.push(self.world_frame(w, step, &base));
            }
        }
        let q = &self.ctx.queue;
        q.write_buffer(&self.bufs.frames, 0, bytemuck::cast_slice(&frames));
        let counter = GpuCounter {
            k: 0,
            first: self.step.min(u32::MAX as u64) as u32,
            _pad: [0; 2],
        };
        q.write_buffer(&self.bufs.counter, 0, bytemuck::bytes_of(&counter));
    }

    /// Each step's dispatches in order: (kernel, bind group, workgroups).
    fn dispatches(&self, steps: usize) -> Vec<(StepKernel, &wgpu::BindGroup, u32)> {
        let k_worlds = self.worlds.len();
        let groups = self.n_groups;
        let lane_groups = (self.lanes * k_worlds as u32).div_ceil(WORKGROUP);
        let mut list: Vec<(StepKernel, &wgpu::BindGroup, u32)> = Vec::with_capacity(steps * 7);
        let mut cur = self.cur;
        for _ in 0..steps {
            let k = &self.kernels;
            if let Some((g, clear_groups)) = &k.grid_groups {
                list.push((StepKernel::GridClear, &g[0], *clear_groups));
            }
            if let Some(wg) = &k.wake_groups {
                list.push((StepKernel::GridClear, &wg.clear_scan[0], wg.clear_groups));
                list.push((StepKernel::WakeCount, &wg.fill[0][cur], groups));
            }
            list.push((StepKernel::Errors, &k.groups[0][cur], groups));
            if let Some((g, _)) = &k.grid_groups {
                list.push((StepKernel::GridScan, &g[1], 1));
                list.push((StepKernel::GridScatter, &g[2], groups));
            }
            if let Some(wg) = &k.wake_groups {
                list.push((StepKernel::GridScan, &wg.clear_scan[1], 1));
                list.push((StepKernel::WakeScatter, &wg.fill[1][cur], groups));
            }
            list.push((StepKernel::Control, &k.groups[1][cur], groups));
            if k_worlds == 1 {
                list.push((StepKernel::Reduce, &k.reduce_group, 1));
            } else {
                list.push((StepKernel::ReduceLanes, &k.reduce_lanes_group, lane_groups));
                list.push((StepKernel::ReduceWorlds, &k.reduce_worlds_group, 1));
            }
            cur = 1 - cur;
        }
        list
    }

    /// The dispatches into `enc`: one pass, or (timed) a pass per dispatch with its
    /// timestamps.
    fn encode(&self, enc: &mut wgpu::CommandEncoder, list: &[(StepKernel, &wgpu::BindGroup, u32)]) {
        match &self.timing {
            Some(tm) => {
                for (k, (kernel, group, n)) in list.iter().enumerate() {
                    let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                        label: Some(kernel.name()),
                        timestamp_writes: Some(tm.writes(k)),
                    });
                    pass.set_pipeline(&self.kernels.pipelines[*kernel as usize]);
                    pass.set_bind_group(0, *group, &[]);
                    pass.dispatch_workgroups(*n, 1, 1);
                }
                tm.resolve(enc, list.len());
            }
            None => {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("steps"),
                    timestamp_writes: None,
                });
                for (kernel, group, n) in list {
                    pass.set_pipeline(&self.kernels.pipelines[*kernel as usize]);
                    pass.set_bind_group(0, *group, &[]);
                    pass.dispatch_workgroups(*n, 1, 1);
                }
            }
        }
    }

    /// Each world's step records from the batch's partial sums `recs` (step-major, steps
    /// from `first`), or the non-finite step that ended it.
    fn records_of(
        &mut self,
        recs: &[GpuPartial],
        first: u64,
        steps: usize,
    ) -> Vec<Result<Vec<StepRecord>>> {
        let k_worlds = self.worlds.len();
        let dt = self.swarm.dt;
        let mut out: Vec<Result<Vec<StepRecord>>> = (0..k_worlds)
            .map(|_| Ok(Vec::with_capacity(steps)))
            .collect();
        for (at, r) in recs.iter().enumerate() {
            let (k, w) = (at / k_worlds, at % k_worlds);
            let Ok(records) = &mut out[w] else {
                continue;
            };
            let t = (first + k as u64) as f64 * dt;
            if r.nonfinite != u32::MAX {
                out[w] = Err(Error::NonFinite {
                    drone: r.nonfinite as usize,
                    time_s: t + dt,
                });
                continue;
            }
            let part = StepPartial {
                h_d: r.h_d as f64,
                edot_delta: r.edot_delta as f64,
                h_round: r.h_round as f64,
                e_max_sq: r.e_max_sq as f64,
                e_sq_sum: r.e_sq_sum as f64,
                cohesion_sq: r.cohesion_sq as f64,
                cmd_rate_sum: r.cmd_rate_sum as f64,
                cmd_rate_sq_sum: r.cmd_rate_sq_sum as f64,
                saturated: r.saturated,
                nonfinite: None,
                dropped: r.dropped,
                healthy: r.healthy,
                filtered: r.filtered,
                barrier_min: (r.barrier_min < f32::MAX).then_some(r.barrier_min as f64),
            };
            let judged = first + k as u64 > 0;
            let slot = &mut self.worlds[w];
            let rec = part.record(t, dt, slot.h_prev, judged, EPS_F32);
            slot.h_prev = rec.h_d;
            records.push(rec);
        }
        out
    }

    /// Advances every world `steps` control steps (in submits of at most [`MAX_BATCH`]):
    /// each world's records, or the error that ended it.
    pub(crate) fn advance_worlds(&mut self, steps: usize) -> Result<Vec<Result<Vec<StepRecord>>>> {
        // Timed batches are shorter: two queries per dispatch, at most 7 dispatches a step.
        let most = if self.timing.is_some() {
            timing::MAX_TIMED / 7
        } else {
            MAX_BATCH
        };
        let mut out: Vec<Result<Vec<StepRecord>>> =
            (0..self.worlds.len()).map(|_| Ok(Vec::new())).collect();
        let mut left = steps;
        while left > 0 {
            let b = left.min(most);
            for (o, r) in out.iter_mut().zip(self.batch(b)?) {
                match (o.as_mut(), r) {
                    (Ok(all), Ok(recs)) => all.extend(recs),
                    (Ok(_), Err(e)) => *o = Err(e),
                    (Err(_), _) => {}
                }
            }
            left -= b;
        }
        Ok(out)
    }

    /// Worlds flown as one swarm.
    pub fn worlds(&self) -> usize {
        self.worlds.len()
    }

    /// Fails `drones` of world `w` in `mode` from the next step on.
    pub(crate) fn fail_world(&mut self, w: usize, drones: &[usize], mode: FaultMode) -> Result<()> {
        let n = self.swarm.len();
        let faults = &mut std::sync::Arc::make_mut(&mut self.worlds[w].world).faults;
        faults.fail_from(n, drones, self.step, mode);
        let q = &self.ctx.queue;
        let at = (w * n * 4) as u64;
        q.write_buffer(&self.bufs.faults, at, bytemuck::cast_slice(&faults.fault));
        if self.params_host.world & world_bits::FAILURES == 0 {
            // The kernels were compiled without the failures: compile them with.
            let p = &mut self.params_host;
            p.world |= world_bits::FAILURES;
            q.write_buffer(&self.bufs.params, 0, bytemuck::bytes_of(p));
            let constants = step::constants(p.vehicle, p.law, p.world);
            self.kernels
                .recompile(&self.ctx.device, &self.bufs, &constants);
        }
        Ok(())
    }

    /// Which CSR entries' links of world `w` are down now (None when links never drop).
    pub(crate) fn links_down_world(&mut self, w: usize) -> Result<Option<Vec<bool>>> {
        let Some(read) = &self.links_read else {
            return Ok(None);
        };
        let size = (self.swarm.graph.col.len() * 4) as u64;
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(&self.bufs.links, w as u64 * size, read, 0, size.max(16));
        self.ctx.queue.submit([enc.finish()]);
        let v: Vec<u32> = self.read(read, size)?;
        Ok(Some(v.iter().map(|&d| d != 0).collect()))
    }

    /// Whether drone `i` of world `w` has failed by now.
    pub(crate) fn failed_in(&self, w: usize, i: usize) -> bool {
        let step = self.step.min(u32::MAX as u64) as u32;
        let word = self.worlds[w].world.faults.word(i);
        crate::world::faults::failed(word, step).is_some()
    }
}

/// A vector as a WGSL `vec4<f32>` (w = 0).
fn v4(v: DVec3) -> [f32; 4] {
    [v.x as f32, v.y as f32, v.z as f32, 0.0]
}

/// The positions a sample read, when it read them at `step` (the collision check right after
/// the sample takes them instead of reading them again).
fn sampled_at(sampled: &Option<(u64, Vec<DVec3>)>, step: u64) -> Option<Vec<DVec3>> {
    sampled
        .as_ref()
        .filter(|(at, _)| *at == step)
        .map(|(_, pos)| pos.clone())
}

/// `Params.law` (WGSL `LAW_*`): the consensus law also stands for the MPC one on the GPU.
pub mod law_ids {
    /// The PH-IDA-PBC law.
    pub const PH: u32 = 0;
    /// The consensus-based law.
    pub const CB: u32 = 1;
}

/// Bits of `Params.world` (WGSL `WORLD_*`).
pub mod world_bits {
    /// Turbulence grid sampled.
    pub const TURBULENCE: u32 = 1;
    /// Position error on.
    pub const POSITION: u32 = 2;
    /// Some drone may fail.
    pub const FAILURES: u32 = 4;
    /// Links drop.
    pub const LINKS: u32 = 8;
    /// In Gilbert-Elliott bursts.
    pub const BURSTS: u32 = 16;
    /// The CBF safety filter is on.
    pub const FILTER: u32 = 32;
    /// The drones' rotor wakes push down on the drones below (`[drones] downwash`).
    pub const DOWNWASH: u32 = 64;
}

/// The world's and the integral action's parameters (`origin`: the positions' origin).
fn world_params<V: crate::model::Vehicle>(p: &mut GpuParams, sw: &Swarm<V>, origin: DVec3) {
    let w = &sw.world;
    let mut bits = 0;
    if let Some(t) = &w.turbulence {
        bits |= world_bits::TURBULENCE;
        p.turb_every = t.every(sw.dt);
    }
    if let Some(pr) = &w.profile {
        p.profile_alpha = pr.alpha as f32;
        p.profile_measured_at_m = pr.measured_at_m as f32;
    }
    if let Some(pe) = &w.position {
        bits |= world_bits::POSITION;
        let (a, b) = crate::world::position::PositionError::coeffs(pe.sigma_m, pe.tau_s, sw.dt);
        p.noise_a = a as f32;
        p.noise_b = b as f32;
        p.noise_sigma = pe.sigma_m as f32;
    }
    if !w.faults.fault.is_empty() {
        bits |= world_bits::FAILURES;
    }
    let l = w.faults.links;
    if l.on {
        bits |= world_bits::LINKS;
        if l.bursty {
            bits |= world_bits::BURSTS;
        }
    }
    if let Some(f) = &sw.filter {
        bits |= world_bits::FILTER;
        p.cbf_d = f.d_s as f32;
        p.cbf_r = f.radius as f32;
        p.cbf_a = f.a_s as f32;
        p.cbf_gamma = f.gamma as f32;
        p.cbf_zs = f.z_scale as f32;
    }
    if let Some(wk) = sw.vehicle.wake() {
        bits |= world_bits::DOWNWASH;
        p.wake_cell = wk.cell as f32;
        p.wake_u0 = wk.u0 as f32;
        p.wake_zc = wk.zc as f32;
        p.wake_r0 = wk.r0 as f32;
        p.wake_z_end = wk.z_end as f32;
        p.wake_spread = crate::world::wake::JET_SPREAD_S as f32;
    }
    if let Some(pw) = sw.vehicle.power() {
        p.energy_induced = pw.k_induced as f32;
        p.energy_parasite = pw.k_parasite as f32;
        p.energy_climb = pw.k_climb as f32;
        p.energy_avionics = pw.train.avionics_w as f32;
    }
    p.world = bits;
    // The filter's grid and the sample's have this many slots.
    p.grid_mask = crate::control::cbf::table_size(sw.len()) as u32 - 1;
    p.seed = w.seed;
    p.link_p = l.p;
    p.link_gb = l.gb;
    p.link_bg = l.bg;
    p.ki = sw.gains.ki as f32;
    p.ki_range = sw.vehicle.integral_range().min(f32::MAX as f64) as f32;
    p.ground_z = (sw.ground_z - origin.z) as f32;
    p.fall_drag = (crate::world::GRAVITY / crate::world::FALL_TERMINAL_MPS) as f32;
    let sh = sw.shift();
    [p.shift_e_x, p.shift_e_y, p.shift_e_z] = sh.e.to_array().map(|x| x as f32);
    [p.shift_s_x, p.shift_s_y, p.shift_s_z] = sh.s.to_array().map(|x| x as f32);
    [p.shift_z_x, p.shift_z_y, p.shift_z_z] = sh.z.to_array().map(|x| x as f32);
}

impl<V: GpuVehicle> Backend for GpuBackend<V> {
    fn name(&self) -> String {
        "gpu".into()
    }

    fn advance(&mut self, steps: usize, out: &mut Vec<StepRecord>) -> Result<()> {
        for r in self.advance_worlds(steps)? {
            out.extend(r?);
        }
        Ok(())
    }

    fn positions(&mut self) -> Result<Vec<DVec3>> {
        if let Some(pos) = sampled_at(&self.sampled, self.step) {
            return Ok(pos);
        }
        let v = self.swarm.vehicle.clone();
        Ok(self.states()?.iter().map(|s| v.body(s)).collect())
    }

    fn time(&self) -> f64 {
        self.step as f64 * self.swarm.dt
    }

    fn adapter(&self) -> Option<String> {
        Some(GpuBackend::adapter(self))
    }

    fn sample(&mut self, kinematics: bool) -> Result<super::Sample> {
        // On the GPU where the last sample gave a bound (and, with kinematics, for the
        // multirotor, whose speeds the kernels know); the host's sample otherwise.
        let on_gpu = !kinematics || V::KIND == <crate::model::Multirotor as GpuVehicle>::KIND;
        let s = match self.last_closest {
            Some((d, pair))
                if self.sample_on == SampleOn::Gpu
                    && on_gpu
                    && d >= MIN_GPU_SAMPLE_M
                    && self.sampler.is_some() =>
            {
                let mut s = self.gpu_sample(kinematics, pair, d)?;
                self.gpu_samples += 1;
                if s.closest.is_none() {
                    // Nothing within the search radius: the host's exact search.
                    let pos = self.positions()?;
                    s.closest = crate::spatial::closest_pair(&pos, Some(pair));
                }
                s
            }
            _ => self.host_sample(kinematics)?,
        };
        self.last_closest = s.closest.map(|(d, i, j)| (d, [i, j]));
        self.sample_steps = [Some(self.step), self.sample_steps[0]];
        Ok(s)
    }

    fn fail(&mut self, drones: &[usize], mode: FaultMode) -> Result<()> {
        self.fail_world(0, drones, mode)
    }

    fn previous_sample_positions(&mut self) -> Result<Option<Vec<DVec3>>> {
        let before = self.sample_steps[1];
        let Some(side) = (0..2).find(|&k| before.is_some() && self.prev_written[k] == before)
        else {
            return Ok(None);
        };
        let Some(sm) = &self.sampler else {
            return Ok(None);
        };
        let size = (self.swarm.len() * 32) as u64;
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(sm.prev(side), 0, &self.states_read, 0, size);
        self.ctx.queue.submit([enc.finish()]);
        let v: Vec<[f32; 4]> = self.read(&self.states_read, size)?;
        let d3 = |a: &[f32; 4]| DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
        // As `from_gpu` adds them: a + lo + origin.
        Ok(Some(
            v.chunks_exact(2)
                .map(|p| d3(&p[0]) + d3(&p[1]) + self.origin)
                .collect(),
        ))
    }

    fn links_down(&mut self) -> Result<Option<Vec<bool>>> {
        self.links_down_world(0)
    }

    fn energies(&mut self) -> Result<Option<Vec<f64>>> {
        self.energies_world(0)
    }

    fn state_buffer(&self) -> Option<super::StateBuffer<'_>> {
        Some(GpuBackend::state_buffer(self))
    }
}

/// Where the GPU backend reduces a sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleOn {
    /// Read every drone's state back and reduce on the host.
    Host,
    /// Reduce on the GPU and read back the picks and the few drones they name
    /// (`sampler.rs`); the host's where no bound is known yet (the first sample, or the
    /// closest pair under 1 cm) or no pair lies within the search radius.
    Gpu,
}

impl SampleOn {
    /// On the GPU, but on a CPU adapter (lavapipe), where the kernels run on the same cores
    /// as the host's reduction and cost more than it (`bench --sample`).
    pub fn default_for(adapter: &crate::gpu::AdapterSummary) -> Self {
        if adapter.device_type == "Cpu" {
            SampleOn::Host
        } else {
            SampleOn::Gpu
        }
    }
}

/// Closest distance (m) below which a sample is taken on the host: the GPU grid's side is at
/// least 1 cm (its cell indices stay within i32).
const MIN_GPU_SAMPLE_M: f64 = 0.01;

impl<V: GpuVehicle> GpuBackend<V> {
    /// The sample from the state read back, reduced on the host.
    fn host_sample(&mut self, kinematics: bool) -> Result<super::Sample> {
        let k = if kinematics {
            self.kinematics()?
        } else {
            super::Kinematics {
                pos: self.positions()?,
                ..Default::default()
            }
        };
        let healthy = |i: usize| !self.failed_in(0, i);
        let hint = self.last_closest.map(|c| c.1);
        let s = super::Sample::of_kinematics(self.time(), &k, healthy, hint);
        self.sampled = Some((self.step, k.pos));
        Ok(s)
    }

    /// The sample reduced on the GPU (`sampler.rs`) with the search bounded by the pair
    /// `hint`, `d` m apart at the last sample; its `closest` is None when no pair lies
    /// within the radius (at most `2 d + 1` m).
    fn gpu_sample(&mut self, kinematics: bool, hint: [usize; 2], d: f64) -> Result<super::Sample> {
        let Some(sm) = &self.sampler else {
            return Err(Error::Backend(
                "no GPU sample for fewer than two drones".into(),
            ));
        };
        let sp = sampler::GpuSampleParams {
            hint_i: hint[0] as u32,
            hint_j: hint[1] as u32,
            cap: (2.0 * d + 1.0) as f32,
            kinematics: kinematics as u32,
            step: self.step.min(u32::MAX as u64) as u32,
            _pad: [0; 3],
        };
        // The moves are from the positions the previous sample wrote, when it was a GPU
        // sample; this one writes the other buffer (the previous stays for the collision
        // check, `previous_sample_positions`).
        let last = self.sample_steps[0];
        let from = (0..2).find(|&k| last.is_some() && self.prev_written[k] == last);
        let out = from.map_or(0, |k| 1 - k);
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        let pipes = &self.kernels.pipelines;
        let clear_scan = [
            &pipes[StepKernel::GridClear as usize],
            &pipes[StepKernel::GridScan as usize],
        ];
        let read = sm.record(&self.ctx.queue, &mut enc, clear_scan, self.cur, out, &sp);
        self.ctx.queue.submit([enc.finish()]);
        let size = std::mem::size_of::<sampler::GpuSampleResult>() as u64;
        let r: Vec<sampler::GpuSampleResult> = self.read(read, size)?;
        let r = r[0];
        self.prev_written[out] = Some(self.step);
        // An upper bound: the f32 rounding of the squared double-float difference is far
        // below the margin.
        let moved = from
            .filter(|_| r.part.moved.i != u32::MAX)
            .map(|_| (r.part.moved.hi as f64).sqrt() * (1.0 + 1e-5) + 1e-6);
        let v = &self.swarm.vehicle;
        let state = |k: usize| V::from_gpu(&r.states[k], self.origin);
        let wind = |k: usize| {
            DVec3::new(
                r.winds[k][0] as f64,
                r.winds[k][1] as f64,
                r.winds[k][2] as f64,
            )
        };
        let drone = |p: &sampler::GpuPick| (p.i != u32::MAX).then_some(p.i as usize);
        let pair = &r.part.pair;
        let closest = drone(pair).map(|i| {
            let (a, b) = (v.body(&state(0)), v.body(&state(1)));
            (a.distance(b), i, pair.j as usize)
        });
        let mut x = super::sample::Extremes::default();
        let p = &r.part;
        let picks = [(&p.top, 2), (&p.bottom, 3)];
        for ((pick, k), e) in picks.into_iter().zip([&mut x.top, &mut x.bottom]) {
            if let Some(i) = drone(pick) {
                *e = super::sample::Extreme {
                    value: v.body(&state(k)).z,
                    drone: Some(i),
                };
            }
        }
        if kinematics {
            let kin = |k: usize| {
                let s = state(k);
                let pre = v.prepare(&s);
                (
                    v.velocity(&s, &pre, wind(k)),
                    v.acceleration(&s, &pre, wind(k)),
                )
            };
            // (pick, its slot among the named drones, its value from (velocity, acceleration))
            type Measure<'a> = (&'a sampler::GpuPick, usize, fn(DVec3, DVec3) -> f64);
            let values: [Measure; 4] = [
                (&p.speed_h, 4, |v, _| (v.x * v.x + v.y * v.y).sqrt()),
                (&p.climb, 5, |v, _| v.z),
                (&p.descent, 6, |v, _| -v.z),
                (&p.accel, 7, |_, a| a.length()),
            ];
            let slots = [&mut x.speed_h, &mut x.climb, &mut x.descent, &mut x.accel];
            for ((pick, k, f), e) in values.into_iter().zip(slots) {
                // Kept above the maxima's start (0), as the host's sample keeps them.
                if let Some(i) = drone(pick) {
                    let (vel, acc) = kin(k);
                    let value = f(vel, acc);
                    if value > 0.0 {
                        *e = super::sample::Extreme {
                            value,
                            drone: Some(i),
                        };
                    }
                }
            }
        }
        Ok(super::Sample {
            t: self.time(),
            closest,
            extremes: x,
            moved,
            dmpc: None,
        })
    }

    /// Positions, velocities and accelerations now, read back from the state.
    pub fn kinematics(&mut self) -> Result<super::Kinematics> {
        let states = self.states()?;
        let winds = self.winds()?;
        Ok(super::kinematics_of(&self.swarm.vehicle, &states, &winds))
    }

    /// Each drone's wind as the last step held it (world frame, m/s), read back: world 0's.
    pub fn winds(&mut self) -> Result<Vec<DVec3>> {
        self.gpu_winds(1)
    }

    /// Each drone's energy drawn so far in world `w`, J (None: no energy model).
    pub(crate) fn energies_world(&mut self, w: usize) -> Result<Option<Vec<f64>>> {
        if self.swarm.vehicle.power().is_none() {
            return Ok(None);
        }
        let per = (self.swarm.len() * std::mem::size_of::<GpuWorld>()) as u64;
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(
            &self.bufs.world,
            w as u64 * per,
            &self.world_read,
            0,
            per.max(16),
        );
        self.ctx.queue.submit([enc.finish()]);
        let g: Vec<GpuWorld> = self.read(&self.world_read, per)?;
        Ok(Some(g.iter().map(|g| g.z_rate[3] as f64).collect()))
    }

    /// The winds of the first `count` worlds' slots (m/s), read back.
    fn gpu_winds(&mut self, count: usize) -> Result<Vec<DVec3>> {
        let size = (count * self.swarm.len() * std::mem::size_of::<GpuWorld>()) as u64;
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(&self.bufs.world, 0, &self.world_read, 0, size.max(16));
        self.ctx.queue.submit([enc.finish()]);
        let w: Vec<GpuWorld> = self.read(&self.world_read, size)?;
        Ok(w.iter()
            .map(|g| DVec3::new(g.wind[0] as f64, g.wind[1] as f64, g.wind[2] as f64))
            .collect())
    }
}
