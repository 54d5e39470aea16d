//! The scenario file's sections, one function each: every key checked, errors naming the
//! file, line and key and saying what is allowed (`Scenario::from_toml` assembles them).

use super::drone::DroneKeys;
use super::file::{
    FileController, FileFormation, FileGraph, FileInitial, FileLeader, FileSim, FileVehicle,
};
use super::{dmpc_params, VehicleSpec, MAX_DRONES};
use crate::config::Check;
use crate::control::dmpc::DmpcParams;
use crate::control::{Gains, Law};
use crate::error::Result;
use crate::graph::{Csr, Topology};
use crate::model::{FixedWing, InitialDeviation, Multirotor};
use crate::reference::shapes::{self, Plane};
use crate::reference::Leader;
use crate::rng::SplitMix64;
use glam::DVec3;

/// A scenario's `[sim]`, checked (the names in the file beside each field).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Sim {
    /// `duration_s`: flight time, s (> 0, at most [`MAX_STEPS`] control steps; default 60).
    #[serde(rename = "duration_s")]
    pub duration: f64,
    /// `control_rate_hz`: control rate, Hz (> 0, at most 10,000; default
    /// [`CONTROL_RATE_HZ`]).
    #[serde(rename = "control_rate_hz")]
    pub control_rate: f64,
    /// `seed`: seed of the initial deviations and the world (default 1).
    pub seed: u64,
    /// `telemetry_every`: control steps between telemetry samples (≥ 1; default 5).
    pub telemetry_every: usize,
    /// `backend`: `cpu` (the default), `cpu-serial`, `gpu` or `auto`.
    pub backend: String,
    /// `parallel`: whether the CPU backend uses every core (default true).
    pub parallel: bool,
}

impl Sim {
    /// The defaults of every key, in one place.
    pub fn defaults() -> Sim {
        Sim {
            duration: 60.0,
            control_rate: CONTROL_RATE_HZ,
            seed: 1,
            telemetry_every: 5,
            backend: "cpu".into(),
            parallel: true,
        }
    }
}

/// The default control rate of scenario and show files, Hz (the formation law's sample
/// rate).
pub const CONTROL_RATE_HZ: f64 = 50.0;

/// Most control steps one run may take (a step record each stays in memory).
pub const MAX_STEPS: f64 = 1e8;

/// `sim.control_rate_hz` (default 50, at most 10,000 Hz): scenario and show files alike.
pub(crate) fn control_rate(ck: &Check, v: Option<f64>) -> Result<f64> {
    let rate = ck.positive("sim.control_rate_hz", v, CONTROL_RATE_HZ)?;
    if rate > 10_000.0 {
        return Err(ck.fail(
            "sim.control_rate_hz",
            format!("= {rate}: allowed up to 10000 Hz"),
        ));
    }
    Ok(rate)
}

/// Refuses a run of `duration` s at `rate` Hz longer than [`MAX_STEPS`], naming the key
/// `at`.
pub(crate) fn run_length(at: &crate::config::At, duration: f64, rate: f64) -> Result<()> {
    if duration * rate > MAX_STEPS {
        return Err(at.fail(
            format!(
                "makes {:.3e} control steps ({duration} s at {rate} Hz), more than {MAX_STEPS:e}; shorten the run or lower the rate",
                duration * rate
            ),
        ));
    }
    Ok(())
}

/// `[sim]`.
pub(super) fn sim(ck: &Check, s: &FileSim) -> Result<Sim> {
    let d = Sim::defaults();
    let duration = ck.positive("sim.duration_s", s.duration_s, d.duration)?;
    let control_rate = control_rate(ck, s.control_rate_hz)?;
    run_length(&ck.at("sim.duration_s"), duration, control_rate)?;
    let telemetry_every = s.telemetry_every.unwrap_or(d.telemetry_every as i64);
    if telemetry_every < 1 {
        return Err(ck.fail(
            "sim.telemetry_every",
            format!("= {telemetry_every}: must be an integer >= 1 (control steps)"),
        ));
    }
    let backend = s.backend.clone().unwrap_or(d.backend);
    ck.kind(
        "sim.backend",
        &backend,
        &["cpu", "cpu-serial", "gpu", "auto"],
    )?;
    Ok(Sim {
        duration,
        control_rate,
        telemetry_every: telemetry_every as usize,
        backend,
        seed: s.seed.unwrap_or(d.seed),
        parallel: s.parallel.unwrap_or(d.parallel),
    })
}

/// `[vehicle]`: the fixed-wing or multirotor model with its limits.
pub(super) fn vehicle(ck: &Check, v: &FileVehicle) -> Result<VehicleSpec> {
    let vk = ck.kind("vehicle.kind", &v.kind, &["fixed_wing", "multirotor"])?;
    ck.only_for(
        "vehicle",
        "vehicle.kind",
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
            ("k_v", v.k_v.is_some(), "fixed_wing"),
        ],
    )?;
    let keys = v.drone_keys();
    if vk == "fixed_wing" {
        if let Some(k) = keys.written().first() {
            return Err(ck.fail(
                &format!("vehicle.{k}"),
                "is not used by vehicle.kind = \"fixed_wing\" (it applies to: multirotor)",
            ));
        }
    }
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
        let a_max = ck.positive("vehicle.a_max", v.a_max, Multirotor::default_a_max())?;
        VehicleSpec::Multirotor(super::drone::drone(ck, "vehicle", &keys, a_max)?)
    };
    Ok(vehicle)
}

/// `[controller]` for `vehicle`: the law, its gains, and the DMPC planners' parameters when
/// the law is DMPC.
pub(super) fn controller(
    ck: &Check,
    c: &FileController,
    vehicle: &VehicleSpec,
) -> Result<(Law, Gains, Option<DmpcParams>)> {
    let fixed_wing = matches!(vehicle, VehicleSpec::FixedWing(_));
    let vk = if fixed_wing {
        "fixed_wing"
    } else {
        "multirotor"
    };
    let ckind = ck.kind("controller.kind", &c.kind, &["ph", "cb", "dmpc"])?;
    let law = match ckind {
        "ph" => Law::Ph,
        "cb" => Law::Cb,
        _ => Law::Dmpc,
    };
    ck.only_for(
        "controller",
        "controller.kind",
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
        "vehicle.kind",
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
        Some(dmpc_params(ck, c, k1, r_along, a_max)?)
    } else {
        None
    };
    Ok((law, gains, dmpc))
}

/// `[formation]`: the offsets (m) and the spin (rad/s).
pub(super) fn formation(ck: &Check, f: &FileFormation) -> Result<(Vec<DVec3>, f64)> {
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
        "formation.kind",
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
        (None, None) => return Err(ck.fail("formation.count", "is required: the number of drones")),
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
    Ok((offsets, spin))
}

/// `[leader]`.
pub(super) fn leader(ck: &Check, l: &FileLeader) -> Result<Leader> {
    let lk = ck.kind("leader.kind", &l.kind, &["line", "circle", "hold"])?;
    ck.only_for(
        "leader",
        "leader.kind",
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
    Ok(leader)
}

/// What `[graph]` gives over the formation's offsets.
pub(super) struct Graph {
    /// The topology asked for.
    pub topology: Topology,
    /// Its CSR Laplacian.
    pub graph: Csr,
    /// Connected components.
    pub components: usize,
    /// `lambda_2`, computing on its own thread (None when `graph.lambda2 = false`).
    pub lambda2: Option<crate::graph::Lambda2Job>,
    /// Building the graph took this long, s.
    pub build_s: f64,
}

/// `[graph]` over `offsets` (m); a disconnected graph adds a warning.
pub(super) fn graph(
    ck: &Check,
    g: &FileGraph,
    offsets: &[DVec3],
    warnings: &mut Vec<String>,
) -> Result<Graph> {
    let count = offsets.len();
    let gk = ck.kind(
        "graph.kind",
        &g.kind,
        &["ring", "k_nearest", "radius", "complete", "edges"],
    )?;
    ck.only_for(
        "graph",
        "graph.kind",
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
            Some(k) => return Err(ck.fail("graph.k", format!("= {k}: must be an integer >= 1"))),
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
    let t0 = std::time::Instant::now();
    let graph =
        Csr::build(&topology, offsets, weight).map_err(|e| ck.fail("graph.kind", e.to_string()))?;
    let components = graph.components().1;
    let build_s = t0.elapsed().as_secs_f64();
    let lambda2 = g
        .lambda2
        .unwrap_or(true)
        .then(|| crate::graph::Lambda2Job::spawn(graph.clone()));
    if components > 1 {
        warnings.push(format!(
            "the communication graph is disconnected: {components} components (lambda_2 = 0); drones in different components do not coordinate"
        ));
    }
    Ok(Graph {
        topology,
        graph,
        components,
        lambda2,
        build_s,
    })
}

/// `[initial]`: each of `count` drones' deviation from its reference, drawn from `seed`.
pub(super) fn initial(
    ck: &Check,
    i: &FileInitial,
    count: usize,
    seed: u64,
) -> Result<Vec<InitialDeviation>> {
    let pos_err = ck.non_negative("initial.position_error_m", i.position_error_m, 0.0)?;
    let alt_err = ck.non_negative("initial.altitude_error_m", i.altitude_error_m, 0.0)?;
    let head_err = ck.non_negative("initial.heading_error_rad", i.heading_error_rad, 0.0)?;
    let speed_err = ck.non_negative("initial.speed_error_mps", i.speed_error_mps, 0.0)?;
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
        .collect::<Vec<_>>();
    Ok(initial)
}
