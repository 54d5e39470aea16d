//! `gpu-plain`, the baseline row of `swarmlight bench`: the fixed-wing PH step at its
//! plainest (`shaders/plain.wgsl`: f32, two kernels per step, a straight-line leader, no
//! world, faults, integral action, filter or reductions), on the same device, graph and
//! drones as the full GPU step, so the bench table shows what the full step costs beyond it.
//! Not a backend: it flies only the bench's scenario and returns nothing but positions.

use crate::error::{Error, Result};
use crate::gpu::GpuContext;
use crate::reference::Leader;
use crate::sim::{Scenario, VehicleSpec};
use bytemuck::{Pod, Zeroable};
use glam::DVec3;

/// Uniform stride per step (the dynamic offset alignment wgpu guarantees), bytes.
const STRIDE: u64 = 256;
/// Steps per submission (the uniform buffer holds one block per step).
const BATCH: usize = 64;
/// Threads per workgroup (`@workgroup_size` in the shader).
const WG: u32 = 256;

/// `Plain` in `shaders/plain.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Default, Pod, Zeroable)]
struct PlainUniform {
    n: u32,
    _pad: [u32; 3],
    clock: [f32; 4],
    start: [f32; 4],
    vel: [f32; 4],
    kp: [f32; 4],
    kc: [f32; 4],
    r: [f32; 4],
    fw: [f32; 4],
    lim: [f32; 4],
}

/// `PlainState`: (x, y, z, psi), (V, omega, w, psi_c), (V_c, psidot_c, w_c, 0).
#[repr(C)]
#[derive(Clone, Copy, Default, Pod, Zeroable)]
struct PlainState {
    a: [f32; 4],
    b: [f32; 4],
    c: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<PlainUniform>() == 144);

/// The plain step of a fixed-wing, straight-line-leader scenario on its own device.
pub struct PlainStep {
    ctx: GpuContext,
    errors: wgpu::ComputePipeline,
    control: wgpu::ComputePipeline,
    uniforms: wgpu::Buffer,
    states: [wgpu::Buffer; 2],
    /// Bind groups reading `states[k]` and writing `states[1 - k]`.
    groups: [wgpu::BindGroup; 2],
    base: PlainUniform,
    n: usize,
    cur: usize,
    step: u64,
    dt: f64,
    /// Device time per kernel, while it is on.
    timing: Option<super::timing::KernelTiming>,
}

fn f4(v: DVec3, w: f64) -> [f32; 4] {
    [v.x as f32, v.y as f32, v.z as f32, w as f32]
}

impl PlainStep {
    /// The plain step of `sc` (fixed-wing, PH, line leader) on `ctx`, from its initial states.
    pub fn new(ctx: GpuContext, sc: &Scenario) -> Result<Self> {
        let VehicleSpec::FixedWing(fw) = sc.vehicle else {
            return Err(Error::Backend("gpu-plain flies fixed-wings only".into()));
        };
        let Leader::Line { start, velocity } = sc.reference.leader else {
            return Err(Error::Backend("gpu-plain flies a line leader only".into()));
        };
        let swarm = sc.swarm(fw);
        let n = swarm.len();
        let g = &sc.gains;
        let base = PlainUniform {
            n: n as u32,
            clock: [0.0, swarm.dt as f32, fw.hand as f32, 0.0],
            start: f4(start, 0.0),
            vel: f4(velocity, 0.0),
            kp: f4(g.kp, 0.0),
            kc: f4(g.kc, 0.0),
            r: [g.r_along as f32, g.r_cross as f32, g.r_z as f32, 0.0],
            fw: [fw.k_v, fw.k_psi, fw.k_omega, fw.k_z].map(|x| x as f32),
            lim: [fw.v_min, fw.v_max, fw.a_max, fw.climb_max].map(|x| x as f32),
            ..Default::default()
        };
        let init: Vec<PlainState> = swarm
            .initial_states()
            .iter()
            .map(|s| PlainState {
                a: [s.x, s.y, s.z, s.psi].map(|x| x as f32),
                b: [s.v, s.omega, s.w, s.psi_c].map(|x| x as f32),
                c: [s.v_c, s.psi_dot_c, s.w_c, 0.0].map(|x| x as f32),
            })
            .collect();
        let d = &ctx.device;
        use wgpu::util::DeviceExt;
        let storage = |label: &str, bytes: &[u8], extra: wgpu::BufferUsages| {
            let mut contents = bytes.to_vec();
            contents.resize(contents.len().max(16), 0);
            d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: &contents,
                usage: wgpu::BufferUsages::STORAGE | extra,
            })
        };
        let offsets: Vec<[f32; 4]> = sc.reference.offsets.iter().map(|o| f4(*o, 0.0)).collect();
        let gr = &swarm.graph;
        let weight: Vec<f32> = gr.weight.iter().map(|w| *w as f32).collect();
        let copy = wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST;
        let offsets = storage("plain offsets", bytemuck::cast_slice(&offsets), copy);
        let row_ptr = storage("plain row_ptr", bytemuck::cast_slice(&gr.row_ptr), copy);
        let col = storage("plain col", bytemuck::cast_slice(&gr.col), copy);
        let weight = storage("plain weight", bytemuck::cast_slice(&weight), copy);
        let states = [
            storage("plain states 0", bytemuck::cast_slice(&init), copy),
            storage("plain states 1", bytemuck::cast_slice(&init), copy),
        ];
        let errs = storage(
            "plain errs",
            &vec![0u8; n.max(1) * 32],
            wgpu::BufferUsages::empty(),
        );
        let uniforms = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("plain uniforms"),
            size: STRIDE * BATCH as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let entry = |binding: u32, ty: wgpu::BindingType| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty,
            count: None,
        };
        let buf = |read_only: bool| wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        };
        let layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("plain"),
            entries: &[
                entry(
                    0,
                    wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: true,
                        min_binding_size: wgpu::BufferSize::new(
                            std::mem::size_of::<PlainUniform>() as u64,
                        ),
                    },
                ),
                entry(1, buf(true)),
                entry(2, buf(true)),
                entry(3, buf(true)),
                entry(4, buf(true)),
                entry(5, buf(true)),
                entry(6, buf(false)),
                entry(7, buf(false)),
            ],
        });
        let pl = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("plain"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let module = d.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("plain"),
            source: wgpu::ShaderSource::Wgsl(include_str!("../../../shaders/plain.wgsl").into()),
        });
        let pipeline = |entry: &str| {
            d.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(&pl),
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let (errors, control) = (pipeline("plain_errors"), pipeline("plain_control"));
        let group = |k: usize| {
            let res = [
                wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &uniforms,
                    offset: 0,
                    size: wgpu::BufferSize::new(std::mem::size_of::<PlainUniform>() as u64),
                }),
                offsets.as_entire_binding(),
                row_ptr.as_entire_binding(),
                col.as_entire_binding(),
                weight.as_entire_binding(),
                states[k].as_entire_binding(),
                states[1 - k].as_entire_binding(),
                errs.as_entire_binding(),
            ];
            let entries: Vec<wgpu::BindGroupEntry> = res
                .into_iter()
                .enumerate()
                .map(|(b, resource)| wgpu::BindGroupEntry {
                    binding: b as u32,
                    resource,
                })
                .collect();
            d.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("plain"),
                layout: &layout,
                entries: &entries,
            })
        };
        let groups = [group(0), group(1)];
        Ok(Self {
            errors,
            control,
            uniforms,
            groups,
            states,
            base,
            n,
            cur: 0,
            step: 0,
            dt: swarm.dt,
            timing: None,
            ctx,
        })
    }

    /// The plain step of `sc` on a device of its own; None when `sc` is not a fixed-wing
    /// PH scenario with a line leader in calm air (what the plain step flies).
    pub fn new_for(sc: &Scenario) -> Option<Result<Self>> {
        let plain = matches!(sc.vehicle, VehicleSpec::FixedWing(_))
            && sc.law == crate::control::Law::Ph
            && matches!(sc.reference.leader, Leader::Line { .. })
            && sc.world.is_calm()
            && sc.filter.is_none()
            && sc.gains.ki == 0.0;
        if !plain {
            return None;
        }
        Some(match GpuContext::new() {
            Ok(Some(ctx)) => Self::new(ctx, sc),
            Ok(None) => Err(Error::Backend("gpu-plain: no GPU adapter".into())),
            Err(e) => Err(Error::Backend(e)),
        })
    }

    /// Advances `steps` control steps, `BATCH` per submission, and waits for the device.
    pub fn advance(&mut self, steps: usize) -> Result<()> {
        let groups = (self.n as u32).div_ceil(WG).max(1);
        let mut left = steps;
        while left > 0 {
            let k = left.min(BATCH);
            let mut blocks = vec![0u8; STRIDE as usize * k];
            for j in 0..k {
                let mut u = self.base;
                u.clock[0] = ((self.step + j as u64) as f64 * self.dt) as f32;
                let at = j * STRIDE as usize;
                blocks[at..at + std::mem::size_of::<PlainUniform>()]
                    .copy_from_slice(bytemuck::bytes_of(&u));
            }
            self.ctx.queue.write_buffer(&self.uniforms, 0, &blocks);
            let mut enc = self.ctx.device.create_command_encoder(&Default::default());
            match &self.timing {
                // Timed: a pass per dispatch, with its timestamps.
                Some(tm) => {
                    for j in 0..2 * k {
                        let off = ((j / 2) as u64 * STRIDE) as u32;
                        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                            label: None,
                            timestamp_writes: Some(tm.writes(j)),
                        });
                        pass.set_bind_group(0, &self.groups[self.cur], &[off]);
                        pass.set_pipeline([&self.errors, &self.control][j % 2]);
                        pass.dispatch_workgroups(groups, 1, 1);
                        if j % 2 == 1 {
                            self.cur = 1 - self.cur;
                        }
                    }
                    tm.resolve(&mut enc, 2 * k);
                }
                None => {
                    let mut pass = enc.begin_compute_pass(&Default::default());
                    for j in 0..k {
                        let off = (j as u64 * STRIDE) as u32;
                        pass.set_bind_group(0, &self.groups[self.cur], &[off]);
                        pass.set_pipeline(&self.errors);
                        pass.dispatch_workgroups(groups, 1, 1);
                        pass.set_pipeline(&self.control);
                        pass.dispatch_workgroups(groups, 1, 1);
                        self.cur = 1 - self.cur;
                    }
                }
            }
            self.ctx.queue.submit([enc.finish()]);
            crate::gpu::wait_idle(&self.ctx.device, "gpu-plain").map_err(Error::Backend)?;
            if let Some(tm) = self.timing.as_mut() {
                let kernels: Vec<usize> = (0..2 * k).map(|j| j % 2).collect();
                tm.collect(&self.ctx.device, &kernels)?;
            }
            if let Some(e) = self.ctx.take_error() {
                return Err(Error::Backend(format!("gpu-plain: {e}")));
            }
            self.step += k as u64;
            left -= k;
        }
        Ok(())
    }

    /// Starts timing its two kernels on the device (timestamp queries).
    pub fn time_kernels(&mut self) -> Result<()> {
        let adapter = self.ctx.adapter.to_string();
        self.timing = Some(super::timing::KernelTiming::new(
            &self.ctx.device,
            &self.ctx.queue,
            &adapter,
            &["plain_errors", "plain_control"],
        )?);
        Ok(())
    }

    /// Device time per kernel since `time_kernels`.
    pub fn kernel_times(&self) -> Vec<super::timing::KernelTime> {
        self.timing.as_ref().map_or(Vec::new(), |t| t.times())
    }

    /// Body positions now (origin-free f32, widened), m.
    pub fn positions(&mut self) -> Result<Vec<DVec3>> {
        let size = (self.n.max(1) * std::mem::size_of::<PlainState>()) as u64;
        let read = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("plain read"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut enc = self.ctx.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(&self.states[self.cur], 0, &read, 0, size);
        self.ctx.queue.submit([enc.finish()]);
        let slice = read.slice(..);
        slice.map_async(wgpu::MapMode::Read, |_| {});
        crate::gpu::wait_idle(&self.ctx.device, "gpu-plain").map_err(Error::Backend)?;
        let view = slice
            .get_mapped_range()
            .map_err(|e| Error::Backend(format!("gpu-plain: {e}")))?;
        let s: &[PlainState] = bytemuck::cast_slice(&view);
        Ok(s[..self.n]
            .iter()
            .map(|s| DVec3::new(s.a[0] as f64, s.a[1] as f64, s.a[2] as f64))
            .collect())
    }
}
