//! The step's pipelines and bind groups, compiled for the run's vehicle, law and world.
//!
//! The world's bits (`Params.world`: turbulence, position error, failures, links, bursts,
//! the filter) are pipeline-overridable constants (`WORLD` in `shaders/common.wgsl`), as
//! the vehicle and the law are: a branch the run never takes is compiled out of the
//! kernels. On a CPU implementation such as lavapipe a branch that is not taken still costs
//! its registers and spills: with the bits read from the uniform instead, the fixed-wing
//! lattice of `bench` stepped at 100k in about twice the time (`bench --kernels`).
//! A collision can switch the failures on mid-run; [`StepKernels::recompile`] then
//! rebuilds the kernels that read the bits.

use super::kernels;
use super::WORKGROUP;

/// The step's kernels, in the order of [`StepKernels::pipelines`] (`k as usize`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepKernel {
    /// `errors.wgsl`: each drone's error, its wind and what the filter senses.
    Errors,
    /// `control.wgsl`: the law, the filter, the cascade and the plant.
    Control,
    /// `reduce.wgsl`: one world's step record.
    Reduce,
    /// `grid_clear.wgsl`: a neighbour grid's counts zeroed (the filter's and the wake's).
    GridClear,
    /// `grid_scan.wgsl`: a grid's counts into slot offsets.
    GridScan,
    /// `grid_scatter.wgsl`: the filter's drones into their slots.
    GridScatter,
    /// `reduce_lanes.wgsl`: many worlds' lanes.
    ReduceLanes,
    /// `reduce_worlds.wgsl`: many worlds' step records.
    ReduceWorlds,
    /// `wake_count.wgsl`: the rotor wake's grid counts.
    WakeCount,
    /// `wake_scatter.wgsl`: the wake's sources into their slots.
    WakeScatter,
}

impl StepKernel {
    /// Every step kernel, in pipeline order.
    pub const ALL: [StepKernel; 10] = [
        StepKernel::Errors,
        StepKernel::Control,
        StepKernel::Reduce,
        StepKernel::GridClear,
        StepKernel::GridScan,
        StepKernel::GridScatter,
        StepKernel::ReduceLanes,
        StepKernel::ReduceWorlds,
        StepKernel::WakeCount,
        StepKernel::WakeScatter,
    ];

    /// Its kernel's name (its file in `shaders/`, its entry in `kernels::KERNELS`).
    pub const fn name(self) -> &'static str {
        match self {
            StepKernel::Errors => "errors",
            StepKernel::Control => "control",
            StepKernel::Reduce => "reduce",
            StepKernel::GridClear => "grid_clear",
            StepKernel::GridScan => "grid_scan",
            StepKernel::GridScatter => "grid_scatter",
            StepKernel::ReduceLanes => "reduce_lanes",
            StepKernel::ReduceWorlds => "reduce_worlds",
            StepKernel::WakeCount => "wake_count",
            StepKernel::WakeScatter => "wake_scatter",
        }
    }

    /// Whether it reads the world's bits (compiled again when they change).
    pub const fn reads_world(self) -> bool {
        matches!(
            self,
            StepKernel::Errors
                | StepKernel::Control
                | StepKernel::GridScatter
                | StepKernel::WakeScatter
        )
    }
}

/// The pipeline constants of a run: the vehicle (`VEHICLE_*`), the law (`LAW_*`) and the
/// world's bits (`WORLD_*`, `super::world_bits`).
pub fn constants(vehicle: u32, law: u32, world: u32) -> [(&'static str, f64); 3] {
    [
        ("VEHICLE", vehicle as f64),
        ("LAW", law as f64),
        ("WORLD", world as f64),
    ]
}

/// The buffers the step's kernels bind.
pub struct StepBuffers {
    pub params: wgpu::Buffer,
    pub counter: wgpu::Buffer,
    pub frames: wgpu::Buffer,
    pub offsets: wgpu::Buffer,
    pub states: [wgpu::Buffer; 2],
    pub errs: wgpu::Buffer,
    pub world: wgpu::Buffer,
    pub turb: wgpu::Buffer,
    /// Each drone's position-error event bits.
    pub members: wgpu::Buffer,
    /// Each world's seed.
    pub seeds: wgpu::Buffer,
    pub row_ptr: wgpu::Buffer,
    pub col: wgpu::Buffer,
    pub weight: wgpu::Buffer,
    pub partials: wgpu::Buffer,
    /// Where worlds share workgroups: each drone's partial and each lane's (16 bytes else).
    pub drone_parts: wgpu::Buffer,
    pub lane_parts: wgpu::Buffer,
    pub records: wgpu::Buffer,
    pub faults: wgpu::Buffer,
    pub links: wgpu::Buffer,
    /// The safety filter's: what each drone senses, the grid, the drones slot by slot.
    pub sense: wgpu::Buffer,
    pub grid: wgpu::Buffer,
    pub sorted: wgpu::Buffer,
    /// Slots of the filter's grid; None when the filter is off.
    pub table: Option<usize>,
    /// The rotor wake's grid and its drones slot by slot (16 bytes with downwash off).
    pub wake_grid: wgpu::Buffer,
    pub wake_sorted: wgpu::Buffer,
    /// Slots of the wake's grid; None with downwash off.
    pub wake_table: Option<usize>,
}

/// The step's pipelines (in [`StepKernel::ALL`] order) and their bind groups.
pub struct StepKernels {
    pub pipelines: [wgpu::ComputePipeline; 10],
    /// `[errors, control][cur]`: `cur` is the state buffer read this step.
    pub groups: [[wgpu::BindGroup; 2]; 2],
    pub reduce_group: wgpu::BindGroup,
    /// The packed reduction's (many worlds): lanes, then worlds.
    pub reduce_lanes_group: wgpu::BindGroup,
    pub reduce_worlds_group: wgpu::BindGroup,
    /// The safety filter's grid kernels' groups (clear, scan, scatter) and workgroups of
    /// the clear, when the filter is on.
    pub grid_groups: Option<([wgpu::BindGroup; 3], u32)>,
    /// The wake grid's groups (clear, scan; then `[count, scatter][cur]`) and workgroups of
    /// the clear, when downwash is on.
    pub wake_groups: Option<WakeGroups>,
}

/// The rotor wake grid's bind groups.
pub struct WakeGroups {
    /// `grid_clear` and `grid_scan` on the wake's grid.
    pub clear_scan: [wgpu::BindGroup; 2],
    /// `[wake_count, wake_scatter][cur]`.
    pub fill: [[wgpu::BindGroup; 2]; 2],
    /// Workgroups of the clear.
    pub clear_groups: u32,
}

impl StepKernels {
    /// Every step kernel compiled with `constants` and bound to `b`.
    pub fn new(dev: &wgpu::Device, b: &StepBuffers, constants: &[(&str, f64)]) -> Self {
        let pipelines = StepKernel::ALL.map(|k| kernels::pipeline(dev, k.name(), constants));
        Self::bind(dev, b, pipelines)
    }

    /// Compiles the kernels that read the world's bits again with `constants`, and binds
    /// all again; the others are kept (a sampler's groups stay bound to `grid_clear` and
    /// `grid_scan`).
    pub fn recompile(&mut self, dev: &wgpu::Device, b: &StepBuffers, constants: &[(&str, f64)]) {
        let mut pipelines = self.pipelines.clone();
        for k in StepKernel::ALL.into_iter().filter(|k| k.reads_world()) {
            pipelines[k as usize] = kernels::pipeline(dev, k.name(), constants);
        }
        *self = Self::bind(dev, b, pipelines);
    }

    fn bind(dev: &wgpu::Device, b: &StepBuffers, pipelines: [wgpu::ComputePipeline; 10]) -> Self {
        let bind = |k: StepKernel, bufs: &[&wgpu::Buffer]| {
            super::bind_group(dev, &pipelines[k as usize], k.name(), bufs)
        };
        let groups = [
            [0usize, 1].map(|c| {
                bind(
                    StepKernel::Errors,
                    &[
                        &b.params,
                        &b.counter,
                        &b.frames,
                        &b.offsets,
                        &b.states[c],
                        &b.errs,
                        &b.world,
                        &b.turb,
                        &b.sense,
                        &b.grid,
                        &b.members,
                        &b.seeds,
                    ],
                )
            }),
            [0usize, 1].map(|c| {
                let (src, dst) = (&b.states[c], &b.states[1 - c]);
                bind(
                    StepKernel::Control,
                    &[
                        &b.params,
                        &b.counter,
                        &b.errs,
                        &b.row_ptr,
                        &b.col,
                        &b.weight,
                        src,
                        dst,
                        &b.partials,
                        &b.world,
                        &b.faults,
                        &b.links,
                        &b.sense,
                        &b.grid,
                        &b.sorted,
                        &b.seeds,
                        &b.drone_parts,
                        &b.wake_grid,
                        &b.wake_sorted,
                    ],
                )
            }),
        ];
        let reduce_group = bind(
            StepKernel::Reduce,
            &[&b.params, &b.counter, &b.partials, &b.records],
        );
        let reduce_lanes_group = bind(
            StepKernel::ReduceLanes,
            &[&b.params, &b.drone_parts, &b.lane_parts],
        );
        let reduce_worlds_group = bind(
            StepKernel::ReduceWorlds,
            &[&b.params, &b.counter, &b.lane_parts, &b.records],
        );
        let grid_groups = b.table.map(|table| {
            (
                [
                    bind(StepKernel::GridClear, &[&b.params, &b.grid]),
                    bind(StepKernel::GridScan, &[&b.params, &b.grid]),
                    bind(
                        StepKernel::GridScatter,
                        &[
                            &b.params, &b.counter, &b.sense, &b.grid, &b.sorted, &b.faults,
                        ],
                    ),
                ],
                (table as u32).div_ceil(WORKGROUP),
            )
        });
        let wake_groups = b.wake_table.map(|table| WakeGroups {
            clear_scan: [
                bind(StepKernel::GridClear, &[&b.params, &b.wake_grid]),
                bind(StepKernel::GridScan, &[&b.params, &b.wake_grid]),
            ],
            fill: [
                [0usize, 1].map(|c| {
                    bind(
                        StepKernel::WakeCount,
                        &[&b.params, &b.states[c], &b.wake_grid],
                    )
                }),
                [0usize, 1].map(|c| {
                    bind(
                        StepKernel::WakeScatter,
                        &[
                            &b.params,
                            &b.counter,
                            &b.states[c],
                            &b.world,
                            &b.wake_grid,
                            &b.wake_sorted,
                            &b.faults,
                        ],
                    )
                }),
            ],
            clear_groups: (table as u32).div_ceil(WORKGROUP),
        });
        Self {
            pipelines,
            groups,
            reduce_group,
            reduce_lanes_group,
            reduce_worlds_group,
            grid_groups,
            wake_groups,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::StepKernel;

    /// Each kernel's place in the pipelines is its discriminant, and its name a kernel of
    /// `kernels::KERNELS`.
    #[test]
    fn each_step_kernel_names_a_kernel_in_its_place() {
        for (k, sk) in StepKernel::ALL.into_iter().enumerate() {
            assert_eq!(sk as usize, k);
            assert!(super::kernels::source(sk.name()).is_some(), "{sk:?}");
        }
    }
}
