//! The simulator: a scenario flown by a backend, step records reduced into metrics and
//! telemetry. Backends (the CPU reference, `cpu/`, and the GPU, `gpu/`) only step and reduce; everything else is here.

pub mod battery;
pub mod collide;
pub mod cpu;
pub mod failsafe;
pub mod fleet;
pub mod gpu;
pub mod live;
pub mod metrics;
pub mod run;
pub mod sample;
pub mod scenario;
pub mod select;
pub mod telemetry;
mod watch;

pub use metrics::Metrics;
pub use run::{run, run_monitored, run_recorded, FrameSink, RunOptions, RunOutput};
pub use sample::{Extreme, Extremes, Sample};
pub use scenario::{Scenario, VehicleSpec};
pub use select::{auto_pick, gpu_worlds_on, BackendChoice, AUTO_GPU_MIN_DRONES};

use crate::control::{hamiltonian, Gains, Law};
use crate::error::Result;
use crate::graph::Csr;
use crate::model::{InitialDeviation, Vehicle};
use crate::reference::Reference;
use glam::DVec3;

/// What a backend flies: the vehicle, the law, the graph and the references.
#[derive(Clone, Debug)]
pub struct Swarm<V: Vehicle> {
    /// Vehicle model (shared by every drone).
    pub vehicle: V,
    /// Formation law.
    pub law: Law,
    /// Its gains.
    pub gains: Gains,
    /// Communication graph.
    pub graph: Csr,
    /// Leader and offsets.
    pub reference: Reference,
    /// Initial deviation of each drone from its reference.
    pub initial: Vec<InitialDeviation>,
    /// Control period `1/f_c`, s.
    pub dt: f64,
    /// DMPC horizon and weights, when the law is DMPC.
    pub dmpc: Option<crate::control::dmpc::DmpcParams>,
    /// Wind, position error and faults.
    pub world: std::sync::Arc<crate::world::World>,
    /// Height of the ground, m (world z).
    pub ground_z: f64,
    /// The CBF safety filter (None: off).
    pub filter: Option<crate::control::cbf::CbfParams>,
}

impl<V: Vehicle> Swarm<V> {
    /// Number of drones.
    pub fn len(&self) -> usize {
        self.reference.offsets.len()
    }

    /// Whether the swarm is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The show origin: the leader's position at t = 0 (the GPU's positions are relative
    /// to it, and turbulence is sampled relative to it on both backends), m.
    pub fn origin(&self) -> DVec3 {
        self.reference.frame(0.0).leader.p
    }

    /// The disturbed equilibrium of the mean wind, the centre of the checked Hamiltonian.
    pub fn shift(&self) -> crate::control::integral::Shift {
        let d = self.vehicle.disturbance(self.world.mean);
        crate::control::integral::Shift::of(&self.gains, d)
    }

    /// States at t = 0: references plus the scenario's deviations, drones in the air
    /// trimmed for the uniform wind at t = 0 at their height (a drone flying before the run began has its
    /// autopilot's integrator carrying the wind's drag; one on the ground learns it after
    /// takeoff).
    pub fn initial_states(&self) -> Vec<V::State> {
        let f = self.reference.frame(0.0);
        let wind = self.world.uniform_wind(0.0);
        (0..self.len())
            .map(|i| {
                let mut s = self
                    .vehicle
                    .initial(&self.reference.eval(&f, i), &self.initial[i]);
                let z = self.vehicle.body(&s).z;
                if z > self.ground_z {
                    let mean = self.world.mean_at(z - self.ground_z) - self.world.mean;
                    self.vehicle.trim(&mut s, wind + mean);
                }
                s
            })
            .collect()
    }
}

/// One chunk's share of a step's reductions (combined in chunk order).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepPartial {
    /// Sum of the drones' `H_d` shares.
    pub h_d: f64,
    /// `sum_i |edot_i| |delta_i|` (zero-order-hold mismatch, see [`hamiltonian`]).
    pub edot_delta: f64,
    /// Rounding allowance of `H_d` (see [`hamiltonian`]).
    pub h_round: f64,
    /// Largest squared body error, m².
    pub e_max_sq: f64,
    /// Sum of squared body errors, m².
    pub e_sq_sum: f64,
    /// Largest squared relative body error over the edges, m².
    pub cohesion_sq: f64,
    /// Sum of the command rates ("Vc-dot").
    pub cmd_rate_sum: f64,
    /// Sum of their squares.
    pub cmd_rate_sq_sum: f64,
    /// Drones whose command or state was clipped by a limit.
    pub saturated: u32,
    /// First drone whose new state is not finite.
    pub nonfinite: Option<usize>,
    /// CSR entries whose link was down.
    pub dropped: u32,
    /// Drones that had not failed.
    pub healthy: u32,
    /// Drones whose command the safety filter changed.
    pub filtered: u32,
    /// Smallest barrier value seen by the filter, m/s (None: no neighbour in range).
    pub barrier_min: Option<f64>,
}

impl StepPartial {
    /// Combines two partials (the left one covers the lower drone indices).
    pub fn combine(&self, o: &StepPartial) -> StepPartial {
        StepPartial {
            h_d: self.h_d + o.h_d,
            edot_delta: self.edot_delta + o.edot_delta,
            h_round: self.h_round + o.h_round,
            e_max_sq: self.e_max_sq.max(o.e_max_sq),
            e_sq_sum: self.e_sq_sum + o.e_sq_sum,
            cohesion_sq: self.cohesion_sq.max(o.cohesion_sq),
            cmd_rate_sum: self.cmd_rate_sum + o.cmd_rate_sum,
            cmd_rate_sq_sum: self.cmd_rate_sq_sum + o.cmd_rate_sq_sum,
            saturated: self.saturated + o.saturated,
            nonfinite: self.nonfinite.or(o.nonfinite),
            dropped: self.dropped + o.dropped,
            healthy: self.healthy + o.healthy,
            filtered: self.filtered + o.filtered,
            barrier_min: match (self.barrier_min, o.barrier_min) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            },
        }
    }

    /// The step record at time `t`; `judged` when the previous period's commands came from
    /// the law (every step but the first); `eps` is the unit roundoff of the backend's
    /// arithmetic. Errors and rates are over the healthy drones.
    pub fn record(&self, t: f64, dt: f64, h_prev: f64, judged: bool, eps: f64) -> StepRecord {
        let n = self.healthy as usize;
        StepRecord {
            t,
            h_d: self.h_d,
            dh_bound: if judged {
                hamiltonian::dh_bound(dt, self.edot_delta, self.h_round, h_prev, eps)
            } else {
                f64::NAN
            },
            e_max: self.e_max_sq.sqrt(),
            e_rms: (self.e_sq_sum / n.max(1) as f64).sqrt(),
            cohesion: self.cohesion_sq.sqrt(),
            cmd_rate_sum: if judged { self.cmd_rate_sum } else { 0.0 },
            cmd_rate_sq_sum: if judged { self.cmd_rate_sq_sum } else { 0.0 },
            cmd_rate_count: if judged { n as u64 } else { 0 },
            saturated: self.saturated,
            dropped: self.dropped,
            healthy: self.healthy,
            filtered: self.filtered,
            barrier_min: self.barrier_min.unwrap_or(f64::INFINITY),
        }
    }
}

/// What one control step reports, at the instant `t` before the step's integration.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepRecord {
    /// Time of the control instant, s.
    pub t: f64,
    /// Desired Hamiltonian `H_d(t)`.
    pub h_d: f64,
    /// Allowed growth `H_d(t) - H_d(t - dt)` from the zero-order hold (NaN on the first step).
    pub dh_bound: f64,
    /// Formation error `E = max_i |p_i - r_i|`, m.
    pub e_max: f64,
    /// RMS body error, m.
    pub e_rms: f64,
    /// Cohesion `max_(i,j) in E |(p_i - p_j) - (r_i - r_j)|`, m.
    pub cohesion: f64,
    /// Sum over drones of the command rate `(Vc[k] - Vc[k-1])/dt`.
    pub cmd_rate_sum: f64,
    /// Sum of its squares.
    pub cmd_rate_sq_sum: f64,
    /// How many rates the sums hold (0 on the first step: no previous command).
    pub cmd_rate_count: u64,
    /// Drones clipped by a limit during this step's period.
    pub saturated: u32,
    /// CSR entries (directed edges) whose link was down this period.
    pub dropped: u32,
    /// Drones that had not failed.
    pub healthy: u32,
    /// Drones whose command the safety filter changed this period (counted in `saturated`
    /// too: the PH matching is broken there).
    pub filtered: u32,
    /// Smallest barrier value the filter saw, m/s (+inf: filter off or nobody in range).
    pub barrier_min: f64,
}

/// Positions, velocities and accelerations of every drone at one instant, read from the
/// state (the safety report's inputs): velocity is the ground velocity, acceleration the
/// held commands' plus the wind's at that instant.
#[derive(Clone, Debug, Default)]
pub struct Kinematics {
    /// Body positions, m.
    pub pos: Vec<DVec3>,
    /// Ground velocities, m/s (empty when not asked for).
    pub vel: Vec<DVec3>,
    /// Accelerations, m/s² (empty when not asked for).
    pub acc: Vec<DVec3>,
}

/// The kinematics of `states` under their held winds.
pub fn kinematics_of<V: Vehicle>(v: &V, states: &[V::State], winds: &[DVec3]) -> Kinematics {
    let mut k = Kinematics::default();
    for (s, w) in states.iter().zip(winds) {
        let pre = v.prepare(s);
        k.pos.push(v.body(s));
        k.vel.push(v.velocity(s, &pre, *w));
        k.acc.push(v.acceleration(s, &pre, *w));
    }
    k
}

/// A simulation backend: owns the swarm's state and advances it.
pub trait Backend {
    /// Name written to metrics (`cpu`, `cpu-serial`, `gpu`).
    fn name(&self) -> String;
    /// Advances `steps` control steps, appending one record per step.
    fn advance(&mut self, steps: usize, out: &mut Vec<StepRecord>) -> Result<()>;
    /// Body positions of every drone now, m.
    fn positions(&mut self) -> Result<Vec<DVec3>>;
    /// Simulation time now, s.
    fn time(&self) -> f64;
    /// The sample of the state now, reduced where the state lives: the closest pair, and
    /// over the drones still flying the altitude extremes and, with `kinematics`, the speed
    /// and acceleration maxima.
    fn sample(&mut self, kinematics: bool) -> Result<sample::Sample>;
    /// Fails `drones` in `mode` from the next step on (a collision: both drones lose their
    /// motors). Backends that cannot fail drones mid-run refuse.
    fn fail(&mut self, drones: &[usize], mode: crate::world::faults::FaultMode) -> Result<()> {
        Err(crate::error::Error::Backend(format!(
            "the {} backend cannot fail drones {drones:?} ({}) during the run",
            self.name(),
            mode.name()
        )))
    }
    /// The body positions at the previous sample, when the backend kept them (a backend
    /// whose samples report `moved` must: the collision check asks for them when the
    /// previous sample's check ended without positions).
    fn previous_sample_positions(&mut self) -> Result<Option<Vec<DVec3>>> {
        Ok(None)
    }
    /// Which CSR entries' links are down now (None when links never drop).
    fn links_down(&mut self) -> Result<Option<Vec<bool>>> {
        Ok(None)
    }
    /// Each drone's energy drawn from its battery so far, J (None: the vehicle has no
    /// energy model).
    fn energies(&mut self) -> Result<Option<Vec<f64>>> {
        Ok(None)
    }
    /// The GPU adapter (name and API), for GPU backends.
    fn adapter(&self) -> Option<String> {
        None
    }
    /// The state on the device, for readers on the same device (a renderer draws from it in
    /// place); None for backends whose state lives on the host.
    fn state_buffer(&self) -> Option<StateBuffer<'_>> {
        None
    }
}

/// A backend's state buffer on its device: record `i` is `stride` `vec4<f32>`s, and the
/// drone's body position relative to `origin` is the double-float `rec[hi].xyz + rec[lo].xyz`.
#[derive(Clone, Copy)]
pub struct StateBuffer<'a> {
    /// The device the buffer lives on.
    pub ctx: &'a crate::gpu::GpuContext,
    /// The buffer.
    pub buffer: &'a wgpu::Buffer,
    /// Drones in it.
    pub n: usize,
    /// The simulation origin, m.
    pub origin: DVec3,
    /// `vec4<f32>`s per record.
    pub stride: u32,
    /// The record's vec4 of position high parts.
    pub hi: u32,
    /// Its vec4 of low parts.
    pub lo: u32,
}
