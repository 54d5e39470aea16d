//! The step's buffers for K worlds of one plan ([`StepBuffers::new`]), uploaded once, and
//! the read-back buffers the host maps ([`Readback`]).

use super::layout::*;
use super::step::StepBuffers;
use super::{storage, zeroed, GpuVehicle, MAX_BATCH};
use crate::error::{Error, Result};
use crate::gpu::GpuContext;
use crate::sim::Swarm;
use glam::DVec3;
use wgpu::util::DeviceExt;

/// The buffers the host copies results into and maps.
pub struct Readback {
    /// The step records of a batch.
    pub records: wgpu::Buffer,
    /// The drones' states.
    pub states: wgpu::Buffer,
    /// The drones' world states.
    pub world: wgpu::Buffer,
    /// The links' states (None when links never drop).
    pub links: Option<wgpu::Buffer>,
}

impl StepBuffers {
    /// Every buffer the step binds for `swarms` (world `w`'s drones at slots `w n ..`), with
    /// `params_host` uploaded, and the read-back buffers; an error when the device runs out
    /// of memory.
    pub fn new<V: GpuVehicle>(
        ctx: &GpuContext,
        swarms: &[Swarm<V>],
        params_host: &GpuParams,
        origin: DVec3,
    ) -> Result<(Self, Readback)> {
        let swarm = &swarms[0];
        let (k, n) = (swarms.len(), swarm.len());
        let slots = k * n;
        let (n_groups, lanes, nnz) = (
            params_host.n_groups,
            params_host.world_groups,
            params_host.nnz as usize,
        );
        let dev = &ctx.device;
        let scope = dev.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let params = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("params"),
            contents: bytemuck::bytes_of(params_host),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let init = initial_states(swarms, origin);
        let copy = wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST;
        let states = [
            storage(dev, "states[0]", bytemuck::cast_slice(&init), copy),
            storage(dev, "states[1]", bytemuck::cast_slice(&init), copy),
        ];
        let offsets = storage(
            dev,
            "offsets",
            bytemuck::cast_slice(&keyframes(swarm)),
            wgpu::BufferUsages::empty(),
        );
        let zeros = |label: &str, size: usize, usage| zeroed(dev, label, size, usage);
        let st = wgpu::BufferUsages::STORAGE;
        let errs = zeros("errs", slots * std::mem::size_of::<GpuDroneError>(), st);
        let frames = zeros(
            "frames",
            k * MAX_BATCH * std::mem::size_of::<GpuFrame>(),
            st | copy,
        );
        let counter = zeros("counter", std::mem::size_of::<GpuCounter>(), st | copy);
        let part = std::mem::size_of::<GpuPartial>();
        let partials = zeros("partials", n_groups as usize * part, st);
        // Where worlds share workgroups: every drone's partial, and every lane's.
        let packed = k > 1;
        // (One partial at least: the binding's struct is 64 bytes.)
        let drone_parts = zeros("drone_parts", if packed { slots } else { 1 } * part, st);
        let lane_parts = zeros(
            "lane_parts",
            if packed { k * lanes as usize } else { 1 } * part,
            st,
        );
        let rec_size = k * MAX_BATCH * std::mem::size_of::<GpuPartial>();
        let records = zeros("records", rec_size, st | copy);
        let read = wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST;
        let records_read = zeros("records_read", rec_size, read);
        let states_read = zeros("states_read", slots * std::mem::size_of::<GpuState>(), read);
        let w = &swarm.world;
        let world = zeros("world", slots * std::mem::size_of::<GpuWorld>(), st | copy);
        let world_read = zeros("world_read", slots * std::mem::size_of::<GpuWorld>(), read);
        let faults = storage(
            dev,
            "faults",
            bytemuck::cast_slice(&fault_words(swarms)),
            wgpu::BufferUsages::COPY_DST,
        );
        let links_on = w.faults.links.on;
        let link_bytes = if links_on { k * nnz * 4 } else { 0 };
        let links = zeros("links", link_bytes, st | copy);
        let links_read = links_on.then(|| zeros("links_read", link_bytes, read));
        let modes: Vec<f32> = swarms
            .iter()
            .flat_map(|sw| {
                sw.world
                    .turbulence
                    .iter()
                    .flat_map(|t| t.modes.iter().copied())
            })
            .collect();
        let turb = storage(
            dev,
            "turbulence",
            bytemuck::cast_slice(&modes),
            wgpu::BufferUsages::empty(),
        );
        let members = storage(
            dev,
            "members",
            bytemuck::cast_slice(&event_members(swarms)),
            wgpu::BufferUsages::empty(),
        );
        let seeds: Vec<u32> = swarms.iter().map(|sw| sw.world.seed).collect();
        let seeds = storage(
            dev,
            "seeds",
            bytemuck::cast_slice(&seeds),
            wgpu::BufferUsages::empty(),
        );
        let row_ptr = storage(
            dev,
            "row_ptr",
            bytemuck::cast_slice(&swarm.graph.row_ptr),
            wgpu::BufferUsages::empty(),
        );
        let col = storage(
            dev,
            "col",
            bytemuck::cast_slice(&swarm.graph.col),
            wgpu::BufferUsages::empty(),
        );
        let w32: Vec<f32> = swarm.graph.weight.iter().map(|&w| w as f32).collect();
        let weight = storage(
            dev,
            "weight",
            bytemuck::cast_slice(&w32),
            wgpu::BufferUsages::empty(),
        );
        // The safety filter's buffers (16 bytes when it is off).
        let filter_on = swarm.filter.is_some();
        let table = params_host.grid_mask as usize + 1;
        let sense = zeros("sense", if filter_on { 32 * slots } else { 0 }, st);
        let grid = zeros("grid", if filter_on { 8 * table } else { 0 }, st);
        let sorted = zeros("sorted", if filter_on { 32 * slots } else { 0 }, st);
        // The rotor wake's (16 bytes with downwash off).
        let wake_on = swarm.vehicle.wake().is_some();
        let wake_grid = zeros("wake grid", if wake_on { 8 * table } else { 0 }, st);
        let wake_sorted = zeros("wake sorted", if wake_on { 32 * slots } else { 0 }, st);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Backend(format!(
                "{}: allocating {k} world(s) of {n} drones failed: {e}",
                ctx.adapter
            )));
        }
        let bufs = StepBuffers {
            params,
            counter,
            frames,
            offsets,
            states,
            errs,
            world,
            turb,
            members,
            seeds,
            row_ptr,
            col,
            weight,
            partials,
            drone_parts,
            lane_parts,
            records,
            faults,
            links,
            sense,
            grid,
            sorted,
            table: filter_on.then_some(table),
            wake_grid,
            wake_sorted,
            wake_table: wake_on.then_some(table),
        };
        Ok((
            bufs,
            Readback {
                records: records_read,
                states: states_read,
                world: world_read,
                links: links_read,
            },
        ))
    }
}

/// Per-drone words of every world at their slots (world `w`'s drones at `w n ..`; the
/// padding `pad` is never read).
fn per_slot<V: GpuVehicle>(
    swarms: &[Swarm<V>],
    fill: impl Fn(&Swarm<V>, &mut [u32]),
    pad: u32,
) -> Vec<u32> {
    let n = swarms[0].len();
    let mut v = vec![pad; swarms.len() * n];
    for (w, sw) in swarms.iter().enumerate() {
        fill(sw, &mut v[w * n..(w + 1) * n]);
    }
    v
}

/// Every world's initial states at their slots, positions relative to `origin`.
fn initial_states<V: GpuVehicle>(swarms: &[Swarm<V>], origin: DVec3) -> Vec<GpuState> {
    let n = swarms[0].len();
    let mut init = vec![GpuState::default(); swarms.len() * n];
    for (w, sw) in swarms.iter().enumerate() {
        for (i, s) in sw.initial_states().iter().enumerate() {
            init[w * n + i] = V::to_gpu(s, origin);
        }
    }
    init
}

/// Every keyframe of a timeline (the fixed offsets otherwise), keyframe-major; w: the
/// drone's start-delay level on the segment into that keyframe.
fn keyframes<V: GpuVehicle>(swarm: &Swarm<V>) -> Vec<[f32; 4]> {
    let keys = match &swarm.reference.motion {
        Some(m) => &m.keyframes,
        None => &swarm.reference.offsets,
    };
    let levels = swarm.reference.motion.as_ref().map(|m| &m.levels);
    keys.iter()
        .enumerate()
        .map(|(k, o)| {
            let l = levels.and_then(|l| l.get(k)).copied().unwrap_or(0);
            [o.x as f32, o.y as f32, o.z as f32, l as f32]
        })
        .collect()
}

/// Each drone's fault word: one per drone even when nothing is scheduled, since a
/// collision fails drones mid-run.
fn fault_words<V: GpuVehicle>(swarms: &[Swarm<V>]) -> Vec<u32> {
    per_slot(
        swarms,
        |sw, out| {
            for (i, o) in out.iter_mut().enumerate() {
                *o = sw.world.faults.word(i);
            }
        },
        u32::MAX,
    )
}

/// Each drone's position-error event bits (none when the first world has no events).
fn event_members<V: GpuVehicle>(swarms: &[Swarm<V>]) -> Vec<u32> {
    match &swarms[0].world.position {
        Some(pe) if !pe.members.is_empty() => per_slot(
            swarms,
            |sw, out| {
                if let Some(pe) = &sw.world.position {
                    out.copy_from_slice(&pe.members[..]);
                }
            },
            0,
        ),
        _ => Vec::new(),
    }
}
