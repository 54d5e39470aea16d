//! Scenario files (TOML): parsing with file/line/key errors, range validation with what is
//! allowed, and the resolved [`Scenario`] a backend flies.

use super::cpu::CpuBackend;
use super::{Backend, Swarm};
use crate::config::{parse_error, Check};
use crate::control::dmpc::DmpcParams;
use crate::control::{Gains, Law};
use crate::error::{Error, Result};
use crate::graph::{Csr, Topology};
use crate::model::{FixedWing, InitialDeviation, Multirotor, Vehicle};
use crate::reference::Reference;
use file::File;
use glam::DVec3;
use std::path::{Path, PathBuf};

pub(crate) mod drone;
pub(crate) mod file;
pub mod filter;
pub mod sections;

/// Most drones a scenario may hold (memory of the CPU backend stays under a few GiB).
pub const MAX_DRONES: usize = 20_000_000;

/// The vehicle model of a scenario (one per scenario: the multirotor's wake and power
/// train make it the larger variant, which costs nothing worth boxing).
#[derive(Clone, Copy, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub enum VehicleSpec {
    /// The seed's fixed-wing.
    FixedWing(FixedWing),
    /// A multirotor show drone.
    Multirotor(Multirotor),
}

impl VehicleSpec {
    /// Name in outputs.
    pub fn name(&self) -> &'static str {
        match self {
            VehicleSpec::FixedWing(_) => FixedWing::NAME,
            VehicleSpec::Multirotor(_) => Multirotor::NAME,
        }
    }
}

/// What reading a scenario file cost, s (the run adds the backend, `lambda_2` and the
/// flight: `Metrics::timings`).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SetupTimes {
    /// Formation offsets and the reference.
    pub reference_s: f64,
    /// The communication graph (CSR) and its components.
    pub graph_s: f64,
    /// The initial deviations.
    pub initial_s: f64,
}

/// A validated scenario, ready to fly.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Name (file stem unless given).
    pub name: String,
    /// One-line description.
    pub description: String,
    /// Where it came from.
    pub path: PathBuf,
    /// Duration, s (default 60).
    pub duration: f64,
    /// Control rate `f_c`, Hz (default 50).
    pub control_rate: f64,
    /// Seed of the initial deviations (default 1).
    pub seed: u64,
    /// Control steps between telemetry rows and separation samples (default 5).
    pub telemetry_every: usize,
    /// Backend named in the file: `cpu` (default), `cpu-serial`, `gpu`, `auto`.
    pub backend: String,
    /// Whether the CPU backend uses every core (default true).
    pub parallel: bool,
    /// Vehicle model.
    pub vehicle: VehicleSpec,
    /// Formation law.
    pub law: Law,
    /// Its gains.
    pub gains: Gains,
    /// Communication topology.
    pub topology: Topology,
    /// The graph built from it.
    pub graph: Csr,
    /// Its algebraic connectivity, computing on a thread of its own from the moment the
    /// file is read (None when `graph.lambda2 = false`); [`Scenario::lambda2`] waits for it.
    pub lambda2_job: Option<crate::graph::Lambda2Job>,
    /// Set-up times measured while reading the file, s.
    pub setup: SetupTimes,
    /// Its connected components.
    pub components: usize,
    /// Leader and offsets.
    pub reference: Reference,
    /// Each drone's initial deviation (drawn from `seed`).
    pub initial: Vec<InitialDeviation>,
    /// DMPC horizon and weights (`controller.kind = "dmpc"`).
    pub dmpc: Option<DmpcParams>,
    /// Wind, position error and faults (`[wind]`, `[position_error]`, `[faults]`).
    pub world: std::sync::Arc<crate::world::World>,
    /// Height of the ground, m (world z; failed drones stop there).
    pub ground_z: f64,
    /// The in-flight CBF safety filter (`[safety] filter`, default none for scenarios).
    pub filter: Option<crate::control::cbf::CbfParams>,
    /// The show firmware's failsafes (`[failsafe]`; shows only, None for scenarios).
    pub failsafe: Option<crate::sim::failsafe::Failsafe>,
    /// Things worth telling the user that do not stop the run.
    pub warnings: Vec<String>,
}

/// Refuses a start that puts a drone below the ground (z = 0), or (multirotors) two drones
/// within the drone's size of each other: at t = 0, the references plus `[initial]`'s
/// deviations. Either would pile drones up or collide them in the first step.
fn check_start(
    ck: &Check,
    vehicle: &VehicleSpec,
    refs: &[DVec3],
    initial: &[crate::model::InitialDeviation],
) -> Result<()> {
    let start: Vec<DVec3> = refs
        .iter()
        .zip(initial)
        .map(|(r, d)| *r + d.position)
        .collect();
    let low = start
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.z.total_cmp(&b.1.z));
    if let Some((i, p)) = low.filter(|(_, p)| p.z < 0.0) {
        let below = start.iter().filter(|p| p.z < 0.0).count();
        return Err(ck.fail(
            "formation.kind",
            format!(
                "puts {below} of {} drones below the ground at t = 0 (z = 0 m; [initial]'s deviations included): the lowest, drone {i}, at z = {:.2} m; raise the leader (leader.start or leader.position), lay the formation flat (formation.plane = \"horizontal\") or fly fewer drones",
                start.len(),
                p.z
            ),
        ));
    }
    if let VehicleSpec::Multirotor(m) = vehicle {
        if let Some((d, i, j)) = crate::spatial::closest_pair(&start, None) {
            if d < m.envelope.size_m {
                return Err(ck.fail(
                    "formation.kind",
                    format!(
                        "puts drones {i} and {j} {d:.3} m apart at t = 0 ([initial]'s deviations included), within the drone's size {} m (vehicle.size_m): they would collide in the first step; space the formation wider or lower initial.position_error_m",
                        m.envelope.size_m
                    ),
                ));
            }
        }
    }
    Ok(())
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::from_toml(&text, path)
    }

    /// Parses and validates scenario text; `path` is only used in messages and for the name.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self> {
        let file: File = toml::from_str(text).map_err(|e| parse_error(text, path, &e))?;
        let ck = Check { path, text };
        let mut warnings = Vec::new();

        let sim = sections::sim(&ck, &file.sim)?;
        let (duration, control_rate, seed) = (sim.duration, sim.control_rate, sim.seed);
        let vehicle = sections::vehicle(&ck, &file.vehicle)?;
        let fixed_wing = matches!(vehicle, VehicleSpec::FixedWing(_));
        let (law, gains, dmpc) = sections::controller(&ck, &file.controller, &vehicle)?;
        let t0 = std::time::Instant::now();
        let (offsets, spin) = sections::formation(&ck, &file.formation)?;
        let reference = Reference {
            leader: sections::leader(&ck, &file.leader)?,
            offsets,
            spin,
            motion: None,
        };
        let reference_s = t0.elapsed().as_secs_f64();
        let g = sections::graph(&ck, &file.graph, &reference.offsets, &mut warnings)?;
        if let (VehicleSpec::Multirotor(m), Law::Ph) = (&vehicle, law) {
            warnings.extend(crate::control::stability::check(m, &gains, &g.graph));
        }
        let t0 = std::time::Instant::now();
        let initial = sections::initial(&ck, &file.initial, reference.offsets.len(), seed)?;
        let initial_s = t0.elapsed().as_secs_f64();
        if let VehicleSpec::FixedWing(fw) = vehicle {
            check_fixed_wing_reference(&ck, &fw, &reference, duration, &mut warnings)?;
        }

        let world = crate::world::config::WorldSections::parse(
            &ck,
            file.wind.as_ref(),
            file.position_error.as_ref(),
            file.faults.as_ref(),
            !fixed_wing,
        )?
        .resolve(&crate::world::resolve::RunFacts {
            n: reference.offsets.len(),
            duration,
            dt: 1.0 / control_rate,
            seed,
            altitude_m: mean_altitude(&reference),
        })?;
        let safety = filter::Safety::parse(&ck, &file.safety, false)?;
        let filter = filter::filter(
            &ck,
            &safety,
            &filter::FilterFacts {
                min_distance_m: safety.min_distance_m,
                a_max: match vehicle {
                    VehicleSpec::Multirotor(m) => Some(m.a_max),
                    VehicleSpec::FixedWing(_) => None,
                },
                position_sigma_m: world.position.as_ref().map_or(0.0, |p| p.sigma_m),
                min_vertical_m: None,
            },
        )?;
        let f0 = reference.frame(0.0);
        let refs: Vec<DVec3> = (0..reference.offsets.len())
            .map(|i| reference.eval(&f0, i).p)
            .collect();
        let spacing = crate::spatial::closest_pair(&refs, None).map(|m| m.0);
        check_start(&ck, &vehicle, &refs, &initial)?;
        warnings.extend(filter::spacing_warning(&filter, spacing, "the formation"));
        if law == Law::Dmpc && (!world.is_calm() || filter.is_some()) {
            return Err(ck.fail(
                "controller.kind",
                "= \"dmpc\" flies in calm air without the safety filter only ([wind], [position_error], [faults] and [safety] filter are for ph and cb)",
            ));
        }
        let name = file.name.clone().unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scenario".into())
        });
        Ok(Scenario {
            name,
            description: file.description.clone().unwrap_or_default(),
            path: path.to_path_buf(),
            duration,
            control_rate,
            seed,
            telemetry_every: sim.telemetry_every,
            backend: sim.backend,
            parallel: sim.parallel,
            vehicle,
            law,
            gains,
            topology: g.topology,
            graph: g.graph,
            lambda2_job: g.lambda2,
            setup: SetupTimes {
                reference_s,
                graph_s: g.build_s,
                initial_s,
            },
            components: g.components,
            reference,
            initial,
            dmpc,
            world: std::sync::Arc::new(world),
            ground_z: 0.0,
            filter,
            failsafe: None,
            warnings,
        })
    }

    /// One paragraph saying what the scenario holds (`swarmlight check`).
    pub fn describe(&self) -> String {
        let ki = if self.gains.ki > 0.0 {
            format!("; integral action ki = {}", self.gains.ki)
        } else {
            String::new()
        };
        format!(
            "{}: {} {} drones, controller {}, {} s at {} Hz, graph {} edges / {} component(s), lambda2 {}\nworld: {}{ki}",
            self.name,
            self.drones(),
            self.vehicle.name(),
            self.law.name(),
            self.duration,
            self.control_rate,
            self.graph.edges(),
            self.components,
            self.lambda2().map_or("not computed".into(), |l| format!("{l:.4e}")),
            self.world.summary()
        )
    }

    /// `lambda_2` of the graph (None when not asked for), waiting for its thread.
    pub fn lambda2(&self) -> Option<f64> {
        self.lambda2_job.as_ref().map(|j| j.wait().0.value)
    }

    /// The drones' power train and battery (None: the vehicle has no energy model).
    pub fn power(&self) -> Option<crate::model::energy::Power> {
        match &self.vehicle {
            VehicleSpec::Multirotor(m) => m.power,
            _ => None,
        }
    }

    /// Number of drones.
    pub fn drones(&self) -> usize {
        self.reference.offsets.len()
    }

    /// The swarm for vehicle `v`.
    pub fn swarm<V: Vehicle>(&self, vehicle: V) -> Swarm<V> {
        Swarm {
            vehicle,
            law: self.law,
            gains: self.gains,
            graph: self.graph.clone(),
            reference: self.reference.clone(),
            initial: self.initial.clone(),
            dt: 1.0 / self.control_rate,
            dmpc: self.dmpc,
            world: self.world.clone(),
            ground_z: self.ground_z,
            filter: self.filter,
        }
    }

    /// A CPU backend at t = 0 (`parallel` overrides the file's choice when given).
    pub fn cpu_backend(&self, parallel: Option<bool>) -> Box<dyn Backend> {
        let par = parallel.unwrap_or(self.parallel);
        match self.vehicle {
            VehicleSpec::FixedWing(fw) => Box::new(CpuBackend::new(self.swarm(fw), par)),
            VehicleSpec::Multirotor(m) => Box::new(CpuBackend::new(self.swarm(m), par)),
        }
    }
}

/// Mean altitude of the reference at t = 0, m (the turbulence's default altitude).
pub(crate) fn mean_altitude(r: &Reference) -> f64 {
    let f = r.frame(0.0);
    let n = r.offsets.len().max(1);
    (0..r.offsets.len()).map(|i| r.eval(&f, i).p.z).sum::<f64>() / n as f64
}

/// A fixed-wing needs a moving reference (its hand point is defined by the direction of
/// motion), ideally within its speed envelope. Sampled every second of the run.
fn check_fixed_wing_reference(
    ck: &Check,
    fw: &FixedWing,
    r: &Reference,
    duration: f64,
    warnings: &mut Vec<String>,
) -> Result<()> {
    let stride = (r.offsets.len() / 2000).max(1);
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    let samples = duration.ceil().min(600.0) as usize;
    for k in 0..=samples {
        let f = r.frame(k as f64 * duration / samples.max(1) as f64);
        for i in (0..r.offsets.len()).step_by(stride) {
            let v = r.eval(&f, i).v;
            let s = (v.x * v.x + v.y * v.y).sqrt();
            lo = lo.min(s);
            hi = hi.max(s);
        }
    }
    if lo < 1e-3 {
        return Err(ck.fail(
            "leader.kind",
            format!("gives a fixed-wing drone a horizontal reference speed of {lo:.3} m/s; fixed-wings need a moving reference (line or circle) within [v_min, v_max]"),
        ));
    }
    if lo < fw.v_min || hi > fw.v_max {
        warnings.push(format!(
            "reference speeds span {lo:.1}..{hi:.1} m/s, outside the fixed-wing's [{}, {}] m/s: expect saturation and residual error",
            fw.v_min, fw.v_max
        ));
    }
    Ok(())
}

/// `[controller]` of kind `dmpc`: horizon, step and weights; unset weights come from the
/// fair mapping of `k1` and the damping `r` ([`DmpcParams::from_gains`]).
fn dmpc_params(
    ck: &Check,
    c: &file::FileController,
    k1: f64,
    r: f64,
    a_max: f64,
) -> Result<DmpcParams> {
    let d = DmpcParams::from_gains(k1, r, a_max);
    let horizon = match c.horizon {
        None => d.horizon,
        Some(k) if (1..=100).contains(&k) => k as usize,
        Some(k) => {
            return Err(ck.fail(
                "controller.horizon",
                format!("= {k}: must be an integer from 1 to 100 (steps)"),
            ))
        }
    };
    Ok(DmpcParams {
        horizon,
        step_s: ck.positive("controller.step_s", c.step_s, d.step_s)?,
        q_track: ck.non_negative("controller.q_track", c.q_track, d.q_track)?,
        q_vel: ck.non_negative("controller.q_vel", c.q_vel, d.q_vel)?,
        q_form: ck.non_negative("controller.q_form", c.q_form, d.q_form)?,
        r_effort: ck.positive("controller.r_effort", c.r_effort, d.r_effort)?,
        r_delta: ck.non_negative("controller.r_delta", c.r_delta, d.r_delta)?,
        a_max,
    })
}
