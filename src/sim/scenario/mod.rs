//! Scenario files (TOML): parsing with file/line/key errors, range validation with what is
//! allowed, and the resolved [`Scenario`] a backend flies.

use super::cpu::CpuBackend;
use super::{Backend, Swarm};
use crate::config::{parse_error, Check};
use crate::control::dmpc::DmpcParams;
use crate::control::{Gains, Law};
use crate::error::{Error, Result};
use crate::graph::{lambda2, Csr, Topology};
use crate::model::{FixedWing, InitialDeviation, Multirotor, Vehicle};
use crate::reference::shapes::{self, Plane};
use crate::reference::{Leader, Reference};
use crate::rng::SplitMix64;
use file::File;
use glam::DVec3;
use std::path::{Path, PathBuf};

pub(crate) mod file;
pub mod filter;

/// Most drones a scenario may hold (memory of the CPU backend stays under a few GiB).
pub const MAX_DRONES: usize = 20_000_000;

/// The vehicle model of a scenario.
#[derive(Clone, Copy, Debug, PartialEq)]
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
    /// Its algebraic connectivity (None when `graph.lambda2 = false`).
    pub lambda2: Option<f64>,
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
    /// Things worth telling the user that do not stop the run.
    pub warnings: Vec<String>,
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

        // [sim]
        let s = &file.sim;
        let duration = ck.positive("sim.duration_s", s.duration_s, 60.0)?;
        let control_rate = ck.positive("sim.control_rate_hz", s.control_rate_hz, 50.0)?;
        if control_rate > 10_000.0 {
            return Err(ck.fail(
                "sim.control_rate_hz",
                format!("= {control_rate}: allowed up to 10000 Hz"),
            ));
        }
        if duration * control_rate > 1e8 {
            return Err(ck.fail(
                "sim.duration_s",
                "is more than 1e8 control steps; shorten the run or lower the rate",
            ));
        }
        let telemetry_every = s.telemetry_every.unwrap_or(5);
        if telemetry_every < 1 {
            return Err(ck.fail(
                "sim.telemetry_every",
                format!("= {telemetry_every}: must be an integer >= 1 (control steps)"),
            ));
        }
        let backend = s.backend.clone().unwrap_or_else(|| "cpu".into());
        ck.kind(
            "sim.backend",
            &backend,
            &["cpu", "cpu-serial", "gpu", "auto"],
        )?;

        // [vehicle]
        let v = &file.vehicle;
        let vk = ck.kind("vehicle.kind", &v.kind, &["fixed_wing", "multirotor"])?;
        ck.only_for(
            "vehicle",
            vk,
            &[
                ("k_psi", v.k_psi.is_some(), "fixed_wing"),
                ("k_omega", v.k_omega.is_some(), "fixed_wing"),
                ("k_z", v.k_z.is_some(), "fixed_wing"),
                ("v_min", v.v_min.is_some(), "fixed_wing"),
                ("v_max", v.v_max.is_some(), "fixed_wing"),
                ("climb_max", v.climb_max.is_some(), "fixed_wing"),
                ("hand_distance_m", v.hand_distance_m.is_some(), "fixed_wing"),
                ("v_max_h", v.v_max_h.is_some(), "multirotor"),
                ("v_up", v.v_up.is_some(), "multirotor"),
                ("v_down", v.v_down.is_some(), "multirotor"),
                ("drag_per_s", v.drag_per_s.is_some(), "multirotor"),
            ],
        )?;
        let vehicle = if vk == "fixed_wing" {
            let d = FixedWing::default();
            let fw = FixedWing {
                k_v: ck.positive("vehicle.k_v", v.k_v, d.k_v)?,
                k_psi: ck.positive("vehicle.k_psi", v.k_psi, d.k_psi)?,
                k_omega: ck.positive("vehicle.k_omega", v.k_omega, d.k_omega)?,
                k_z: ck.positive("vehicle.k_z", v.k_z, d.k_z)?,
                v_min: ck.positive("vehicle.v_min", v.v_min, d.v_min)?,
                v_max: ck.positive("vehicle.v_max", v.v_max, d.v_max)?,
                a_max: ck.positive("vehicle.a_max", v.a_max, d.a_max)?,
                climb_max: ck.positive("vehicle.climb_max", v.climb_max, d.climb_max)?,
                hand: ck.positive("vehicle.hand_distance_m", v.hand_distance_m, d.hand)?,
            };
            if fw.v_min >= fw.v_max {
                return Err(ck.fail(
                    "vehicle.v_min",
                    format!(
                        "= {} is not below vehicle.v_max = {}; need 0 < v_min < v_max (m/s)",
                        fw.v_min, fw.v_max
                    ),
                ));
            }
            VehicleSpec::FixedWing(fw)
        } else {
            let d = Multirotor::default();
            VehicleSpec::Multirotor(Multirotor {
                k_v: ck.positive("vehicle.k_v", v.k_v, d.k_v)?,
                v_max_h: ck.positive("vehicle.v_max_h", v.v_max_h, d.v_max_h)?,
                v_up: ck.positive("vehicle.v_up", v.v_up, d.v_up)?,
                v_down: ck.positive("vehicle.v_down", v.v_down, d.v_down)?,
                a_max: ck.positive("vehicle.a_max", v.a_max, d.a_max)?,
                drag: ck.non_negative("vehicle.drag_per_s", v.drag_per_s, d.drag)?,
            })
        };
        let fixed_wing = matches!(vehicle, VehicleSpec::FixedWing(_));

        // [controller]
        let c = &file.controller;
        let ckind = ck.kind("controller.kind", &c.kind, &["ph", "cb", "dmpc"])?;
        let law = match ckind {
            "ph" => Law::Ph,
            "cb" => Law::Cb,
            _ => Law::Dmpc,
        };
        ck.only_for(
            "controller",
            ckind,
            &[
                ("kc", c.kc.is_some(), "ph"),
                ("kd", c.kd.is_some(), "cb"),
                ("pinning", c.pinning.is_some(), "cb"),
                ("horizon", c.horizon.is_some(), "dmpc"),
                ("step_s", c.step_s.is_some(), "dmpc"),
                ("q_track", c.q_track.is_some(), "dmpc"),
                ("q_vel", c.q_vel.is_some(), "dmpc"),
                ("q_form", c.q_form.is_some(), "dmpc"),
                ("r_effort", c.r_effort.is_some(), "dmpc"),
                ("r_delta", c.r_delta.is_some(), "dmpc"),
            ],
        )?;
        ck.only_for(
            "controller",
            vk,
            &[
                ("r_v", c.r_v.is_some(), "fixed_wing"),
                ("r_omega", c.r_omega.is_some(), "fixed_wing"),
                ("r", c.r.is_some(), "multirotor"),
            ],
        )?;
        let k1 = ck.positive("controller.k1", c.k1, 0.08)?;
        let axis = |key: &str, v: &Option<Vec<f64>>| -> Result<DVec3> {
            match v {
                None => Ok(DVec3::splat(k1)),
                Some(a) if a.len() == 2 && a.iter().all(|x| x.is_finite() && *x > 0.0) => {
                    Ok(DVec3::new(a[0], a[0], a[1]))
                }
                Some(a) => Err(ck.fail(
                    key,
                    format!("= {a:?}: must be [horizontal, vertical], both finite and > 0 (1/s²)"),
                )),
            }
        };
        let kp = axis("controller.kp", &c.kp)?;
        let (r_along, r_cross) = if fixed_wing {
            (
                ck.positive("controller.r_v", c.r_v, 1.0)?,
                ck.positive("controller.r_omega", c.r_omega, 2.0)?,
            )
        } else {
            let r = ck.positive("controller.r", c.r, 1.0)?;
            (r, r)
        };
        let r_z = ck.positive("controller.r_z", c.r_z, 1.0)?;
        let gains = Gains {
            kp,
            kc: if law == Law::Ph {
                axis("controller.kc", &c.kc)?
            } else {
                kp
            },
            r_along,
            r_cross,
            r_z,
            kd: ck.positive("controller.kd", c.kd, r_along)?,
            pinning: ck.positive("controller.pinning", c.pinning, 1.0)?,
            ki: ck.non_negative("controller.ki", c.ki, 0.0)?,
        };
        if gains.ki > 0.0 && law != Law::Ph {
            return Err(ck.fail(
                "controller.ki",
                "integral action is part of the PH law only (controller.kind = \"ph\")",
            ));
        }
        let dmpc = if law == Law::Dmpc {
            let a_max = match vehicle {
                VehicleSpec::FixedWing(fw) => fw.a_max,
                VehicleSpec::Multirotor(m) => m.a_max,
            };
            Some(dmpc_params(&ck, c, k1, r_along, a_max)?)
        } else {
            None
        };

        // [formation]
        let f = &file.formation;
        let fk = ck.kind(
            "formation.kind",
            &f.kind,
            &[
                "hexagon",
                "offsets",
                "grid",
                "ring",
                "disc",
                "sphere",
                "hex_lattice",
            ],
        )?;
        ck.only_for(
            "formation",
            fk,
            &[
                ("radius_m", f.radius_m.is_some(), "hexagon|ring|disc|sphere"),
                ("spacing_m", f.spacing_m.is_some(), "grid|hex_lattice"),
                (
                    "plane",
                    f.plane.is_some(),
                    "hexagon|grid|ring|disc|hex_lattice",
                ),
                ("offsets", f.offsets.is_some(), "offsets"),
            ],
        )?;
        let plane = match f.plane.as_deref().unwrap_or("horizontal") {
            "horizontal" => Plane::Horizontal,
            "vertical" => Plane::Vertical,
            other => {
                return Err(ck.fail(
                    "formation.plane",
                    format!("= \"{other}\" is unknown; allowed: horizontal, vertical"),
                ))
            }
        };
        let count = match (f.count, &f.offsets) {
            (Some(n), _) if n < 1 || n as usize > MAX_DRONES => {
                return Err(ck.fail(
                    "formation.count",
                    format!("= {n}: must be between 1 and {MAX_DRONES}"),
                ))
            }
            (Some(n), Some(o)) if n as usize != o.len() => {
                return Err(ck.fail(
                    "formation.count",
                    format!(
                        "= {n} does not match the {} entries of formation.offsets",
                        o.len()
                    ),
                ))
            }
            (Some(n), _) => n as usize,
            (None, Some(o)) => o.len(),
            (None, None) => {
                return Err(ck.fail("formation.count", "is required: the number of drones"))
            }
        };
        let offsets = match fk {
            "offsets" => {
                let o = f.offsets.as_ref().ok_or_else(|| {
                    ck.fail(
                        "formation.offsets",
                        "is required for kind = \"offsets\": [[x, y, z], ...] in m",
                    )
                })?;
                let mut v = Vec::with_capacity(o.len());
                for (i, p) in o.iter().enumerate() {
                    v.push(ck.vec3(&format!("formation.offsets[{i}]"), &Some(p.clone()), None)?);
                }
                v
            }
            "grid" | "hex_lattice" => {
                let sp = ck.positive("formation.spacing_m", f.spacing_m, 3.0)?;
                if fk == "grid" {
                    shapes::grid(count, sp, plane)
                } else {
                    shapes::hex_lattice(count, sp, plane)
                }
            }
            _ => {
                let r = ck.positive("formation.radius_m", f.radius_m, 40.0)?;
                match fk {
                    "hexagon" => shapes::hexagon(count, r, plane),
                    "ring" => shapes::ring(count, r, plane),
                    "disc" => shapes::disc(count, r, plane),
                    _ => shapes::sphere(count, r),
                }
            }
        };
        let spin = ck.finite("formation.spin_rad_s", f.spin_rad_s, 0.0)?;

        // [leader]
        let l = &file.leader;
        let lk = ck.kind("leader.kind", &l.kind, &["line", "circle", "hold"])?;
        ck.only_for(
            "leader",
            lk,
            &[
                ("start", l.start.is_some(), "line"),
                ("velocity", l.velocity.is_some(), "line"),
                ("center", l.center.is_some(), "circle"),
                ("radius_m", l.radius_m.is_some(), "circle"),
                ("speed_mps", l.speed_mps.is_some(), "circle"),
                ("direction", l.direction.is_some(), "circle"),
                ("phase_rad", l.phase_rad.is_some(), "circle"),
                ("position", l.position.is_some(), "hold"),
                ("heading_rad", l.heading_rad.is_some(), "hold"),
            ],
        )?;
        let leader = match lk {
            "line" => Leader::Line {
                start: ck.vec3("leader.start", &l.start, Some(DVec3::ZERO))?,
                velocity: ck.vec3("leader.velocity", &l.velocity, None)?,
            },
            "circle" => {
                let radius = ck.positive("leader.radius_m", l.radius_m, 500.0)?;
                let speed = ck.positive("leader.speed_mps", l.speed_mps, 20.0)?;
                let sign = match l.direction.as_deref().unwrap_or("ccw") {
                    "ccw" => 1.0,
                    "cw" => -1.0,
                    o => {
                        return Err(ck.fail(
                            "leader.direction",
                            format!("= \"{o}\" is unknown; allowed: ccw, cw"),
                        ))
                    }
                };
                Leader::Circle {
                    center: ck.vec3("leader.center", &l.center, Some(DVec3::ZERO))?,
                    radius,
                    rate: sign * speed / radius,
                    phase: ck.finite("leader.phase_rad", l.phase_rad, 0.0)?,
                }
            }
            _ => Leader::Hold {
                position: ck.vec3("leader.position", &l.position, Some(DVec3::ZERO))?,
                heading: ck.finite("leader.heading_rad", l.heading_rad, 0.0)?,
            },
        };
        let reference = Reference {
            leader,
            offsets,
            spin,
            motion: None,
        };

        // [graph]
        let g = &file.graph;
        let gk = ck.kind(
            "graph.kind",
            &g.kind,
            &["ring", "k_nearest", "radius", "complete", "edges"],
        )?;
        ck.only_for(
            "graph",
            gk,
            &[
                ("k", g.k.is_some(), "k_nearest"),
                ("radius_m", g.radius_m.is_some(), "radius"),
                ("edges", g.edges.is_some(), "edges"),
            ],
        )?;
        let weight = ck.positive("graph.weight", g.weight, 1.0)?;
        let topology = match gk {
            "ring" => Topology::Ring,
            "complete" => Topology::Complete,
            "k_nearest" => match g.k {
                Some(k) if k >= 1 => Topology::KNearest(k as usize),
                Some(k) => {
                    return Err(ck.fail("graph.k", format!("= {k}: must be an integer >= 1")))
                }
                None => return Err(ck.fail("graph.k", "is required for kind = \"k_nearest\"")),
            },
            "radius" => Topology::Radius(ck.positive("graph.radius_m", g.radius_m, f64::NAN)?),
            _ => {
                let list = g.edges.as_ref().ok_or_else(|| {
                    ck.fail(
                        "graph.edges",
                        "is required for kind = \"edges\": [[i, j], [i, j, weight], ...]",
                    )
                })?;
                let mut edges = Vec::with_capacity(list.len());
                for (k, e) in list.iter().enumerate() {
                    let idx = |x: f64| {
                        (x.fract() == 0.0 && x >= 0.0 && x < count as f64).then_some(x as usize)
                    };
                    let bad = || {
                        ck.fail(&format!("graph.edges[{k}]"), format!("= {e:?}: must be [i, j] or [i, j, weight] with drone indices in 0..{count} and weight > 0"))
                    };
                    if !(2..=3).contains(&e.len()) {
                        return Err(bad());
                    }
                    let (Some(i), Some(j)) = (idx(e[0]), idx(e[1])) else {
                        return Err(bad());
                    };
                    edges.push((i, j, e.get(2).copied().unwrap_or(weight)));
                }
                Topology::Edges(edges)
            }
        };
        let graph = Csr::build(&topology, &reference.offsets, weight)
            .map_err(|e| ck.fail("graph.kind", e.to_string()))?;
        let components = graph.components().1;
        let lambda2 = g.lambda2.unwrap_or(true).then(|| lambda2(&graph));
        if components > 1 {
            warnings.push(format!(
                "the communication graph is disconnected: {components} components (lambda_2 = 0); drones in different components do not coordinate"
            ));
        }

        // [initial]
        let i = &file.initial;
        let pos_err = ck.non_negative("initial.position_error_m", i.position_error_m, 0.0)?;
        let alt_err = ck.non_negative("initial.altitude_error_m", i.altitude_error_m, 0.0)?;
        let head_err = ck.non_negative("initial.heading_error_rad", i.heading_error_rad, 0.0)?;
        let speed_err = ck.non_negative("initial.speed_error_mps", i.speed_error_mps, 0.0)?;
        let seed = s.seed.unwrap_or(1);
        let mut rng = SplitMix64::new(seed);
        let initial = (0..count)
            .map(|_| {
                let r = pos_err * rng.uniform().sqrt();
                let a = std::f64::consts::TAU * rng.uniform();
                InitialDeviation {
                    position: DVec3::new(r * a.cos(), r * a.sin(), alt_err * rng.symmetric()),
                    heading: head_err * rng.symmetric(),
                    speed: speed_err * rng.symmetric(),
                }
            })
            .collect();

        if let VehicleSpec::FixedWing(fw) = vehicle {
            check_fixed_wing_reference(&ck, &fw, &reference, duration, &mut warnings)?;
        }

        let world = crate::world::config::world(
            &ck,
            &crate::world::config::FileWorld {
                wind: file.wind.clone(),
                position_error: file.position_error.clone(),
                faults: file.faults.clone(),
            },
            &crate::world::config::RunFacts {
                n: reference.offsets.len(),
                duration,
                dt: 1.0 / control_rate,
                seed,
                altitude_m: mean_altitude(&reference),
                multirotor: !fixed_wing,
            },
        )?;
        let filter = filter::filter(
            &ck,
            &file.safety,
            &filter::FilterFacts {
                default_on: false,
                min_distance_m: ck.positive(
                    "safety.min_distance_m",
                    file.safety.as_ref().and_then(|s| s.min_distance_m),
                    3.0,
                )?,
                a_max: match vehicle {
                    VehicleSpec::Multirotor(m) => Some(m.a_max),
                    VehicleSpec::FixedWing(_) => None,
                },
                position_sigma_m: world.position.as_ref().map_or(0.0, |p| p.sigma_m),
            },
        )?;
        let f0 = reference.frame(0.0);
        let refs: Vec<DVec3> = (0..reference.offsets.len())
            .map(|i| reference.eval(&f0, i).p)
            .collect();
        let spacing = crate::spatial::min_separation(&refs).map(|m| m.0);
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
            telemetry_every: telemetry_every as usize,
            backend,
            parallel: s.parallel.unwrap_or(true),
            vehicle,
            law,
            gains,
            topology,
            graph,
            lambda2,
            components,
            reference,
            initial,
            dmpc,
            world: std::sync::Arc::new(world),
            ground_z: 0.0,
            filter,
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
            self.lambda2.map_or("not computed".into(), |l| format!("{l:.4e}")),
            self.world.summary()
        )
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
