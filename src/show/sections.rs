//! The show's own sections — `[limits]`, `[takeoff]`, `[controller]`, `[sim]`,
//! `[planning]` — each a documented struct with its defaults in one place and its parser;
//! `file.rs` reads them in turn (the other sections are their owners': `[drones]` the
//! vehicle's, `[safety]` the filter's, the world's, the look's, `[failsafe]`, `[site]`).

use crate::config::{At, Check};
use crate::error::Result;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// `[limits]` as written.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileLimits {
    pub(crate) min_distance_m: Option<f64>,
    pub(crate) v_max_h: Option<f64>,
    pub(crate) v_up: Option<f64>,
    pub(crate) v_down: Option<f64>,
    pub(crate) a_max: Option<f64>,
    pub(crate) ceiling_m: Option<f64>,
    pub(crate) floor_m: Option<f64>,
    pub(crate) min_vertical_m: Option<f64>,
}

/// `[takeoff]` as written.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileTakeoff {
    spacing_m: Option<f64>,
    center: Option<Vec<f64>>,
}

/// `[controller]` as written.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileController {
    k1: Option<f64>,
    kc: Option<f64>,
    r: Option<f64>,
    graph_k: Option<i64>,
    ki: Option<f64>,
}

/// `[sim]` as written.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileSim {
    control_rate_hz: Option<f64>,
    telemetry_every: Option<i64>,
    backend: Option<String>,
    land: Option<bool>,
    seed: Option<u64>,
}

/// `[planning]` as written.
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct FilePlanning {
    profile: Option<String>,
    jerk_mps3: Option<f64>,
    collision_free: Option<bool>,
    method: Option<String>,
}

/// `[limits]`: safety limits, checked on the plan and on the simulated flight (defaults:
/// Skybrush's).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Limits {
    /// Minimum distance between drones, m (> 0; default 3).
    pub min_distance_m: f64,
    /// Horizontal speed, m/s (> 0, at most the drone's; default 8).
    pub v_max_h: f64,
    /// Climb rate, m/s (> 0, at most the drone's; default 3).
    pub v_up: f64,
    /// Descent rate, m/s (> 0, at most the drone's; default 2).
    pub v_down: f64,
    /// Acceleration, m/s² (> 0, at most what the drone's tilt gives; default 4).
    pub a_max: f64,
    /// Altitude ceiling, m (> 0; default 150).
    pub ceiling_m: f64,
    /// Altitude floor, m (below the ceiling; default 0: the ground the drones take off from).
    pub floor_m: f64,
    /// Vertical minimum distance, m: the kept volume becomes an ellipsoid `min_distance_m`
    /// wide and this tall (None, the default: the sphere of `min_distance_m`; see
    /// `show/stacked.rs`). At least the drone's size.
    pub min_vertical_m: Option<f64>,
}

impl Limits {
    /// The defaults of every key, in one place: Skybrush Studio's default safety settings
    /// (the `settings.validation` a `.skyc` carries: 3 m apart, 8 m/s horizontally, 3 m/s
    /// up, 2 m/s down, 4 m/s², a 150 m ceiling), the floor the ground, and no vertical
    /// minimum (a sphere). A `.skyc`'s own settings replace them where it has them.
    pub const DEFAULT: Limits = Limits {
        min_distance_m: 3.0,
        v_max_h: 8.0,
        v_up: 3.0,
        v_down: 2.0,
        a_max: 4.0,
        ceiling_m: 150.0,
        floor_m: 0.0,
        min_vertical_m: None,
    };

    /// Parses `[limits]`; defaults: a .skyc's own validation settings `v`, else
    /// [`Limits::DEFAULT`].
    pub(crate) fn parse(
        ck: &Check,
        l: &FileLimits,
        v: &super::skyc::read::Validation,
    ) -> Result<Limits> {
        let d = Limits::DEFAULT;
        let limits = Limits {
            min_distance_m: ck.positive(
                "limits.min_distance_m",
                l.min_distance_m.or(v.min_distance_m),
                d.min_distance_m,
            )?,
            v_max_h: ck.positive("limits.v_max_h", l.v_max_h.or(v.v_max_h), d.v_max_h)?,
            v_up: ck.positive("limits.v_up", l.v_up.or(v.v_up), d.v_up)?,
            v_down: ck.positive("limits.v_down", l.v_down.or(v.v_down), d.v_down)?,
            a_max: ck.positive("limits.a_max", l.a_max.or(v.a_max), d.a_max)?,
            ceiling_m: ck.positive("limits.ceiling_m", l.ceiling_m.or(v.ceiling_m), d.ceiling_m)?,
            floor_m: ck.finite("limits.floor_m", l.floor_m.or(v.floor_m), d.floor_m)?,
            min_vertical_m: match l.min_vertical_m {
                Some(x) => Some(ck.positive("limits.min_vertical_m", Some(x), x)?),
                None => None,
            },
        };
        if limits.floor_m >= limits.ceiling_m {
            return Err(ck.fail(
                "limits.floor_m",
                format!(
                    "= {}: must be below limits.ceiling_m = {}",
                    limits.floor_m, limits.ceiling_m
                ),
            ));
        }
        Ok(limits)
    }
}

/// `[takeoff]`: the grid the drones take off from and land on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Takeoff {
    /// `spacing_m`: grid spacing, m (> 0; default [`Takeoff::default_spacing_m`]).
    pub spacing_m: f64,
    /// `center`: grid centre on the ground, m (default the origin).
    pub center: DVec3,
}

impl Takeoff {
    /// The default spacing for a minimum distance `min_distance_m`: 1.5 times it, at least
    /// 4 m (room for a drone to rise past its neighbours, Skybrush's 4 m grids).
    pub fn default_spacing_m(min_distance_m: f64) -> f64 {
        (1.5 * min_distance_m).max(4.0)
    }

    /// Parses `[takeoff]` for `limits`.
    pub(crate) fn parse(ck: &Check, t: &FileTakeoff, limits: &Limits) -> Result<Takeoff> {
        Ok(Takeoff {
            spacing_m: ck.positive(
                "takeoff.spacing_m",
                t.spacing_m,
                Takeoff::default_spacing_m(limits.min_distance_m),
            )?,
            center: ck.vec3("takeoff.center", &t.center, Some(DVec3::ZERO))?,
        })
    }
}

/// `[controller]`: PH-IDA-PBC on the show drone.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Controller {
    /// `k1`: position gain Kp, 1/s² (> 0; default 1).
    pub k1: f64,
    /// `kc`: coupling Kc, 1/s² (≥ 0; None, the default: k1, lowered until every formation
    /// mode decays on the drone, see [`crate::control::stability::fit`]).
    pub kc: Option<f64>,
    /// `r`: damping, 1/s (> 0; default 2).
    pub r: f64,
    /// `graph_k`: nearest neighbours of the communication graph, on the takeoff grid
    /// (1 to 64; default 6).
    pub graph_k: usize,
    /// `ki`: integral action of the PH law (dimensionless, ≥ 0; default 0 = off).
    pub ki: f64,
}

impl Controller {
    /// The defaults of every key, in one place.
    pub const DEFAULT: Controller = Controller {
        k1: 1.0,
        kc: None,
        r: 2.0,
        graph_k: 6,
        ki: 0.0,
    };

    /// Parses `[controller]`.
    pub(crate) fn parse(ck: &Check, c: &FileController) -> Result<Controller> {
        let d = Controller::DEFAULT;
        Ok(Controller {
            k1: ck.positive("controller.k1", c.k1, d.k1)?,
            kc: match c.kc {
                None => d.kc,
                Some(kc) => Some(ck.non_negative("controller.kc", Some(kc), 0.0)?),
            },
            r: ck.positive("controller.r", c.r, d.r)?,
            graph_k: match c.graph_k {
                None => d.graph_k,
                Some(k) if (1..=64).contains(&k) => k as usize,
                Some(k) => {
                    return Err(ck.fail(
                        "controller.graph_k",
                        format!("= {k}: must be an integer from 1 to 64"),
                    ))
                }
            },
            ki: ck.non_negative("controller.ki", c.ki, d.ki)?,
        })
    }
}

/// `[sim]`: how the show is flown.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Sim {
    /// `control_rate_hz`: controller rate, Hz (> 0, at most 10,000; default 50).
    pub control_rate_hz: f64,
    /// `telemetry_every`: control steps between telemetry rows and flight-safety samples
    /// (1 to 1000; default 5).
    pub telemetry_every: usize,
    /// `backend`: `auto` (the default), `cpu`, `cpu-serial` or `gpu`.
    pub backend: String,
    /// `land`: land back on the takeoff grid after the last scene (default true).
    pub land: bool,
    /// `seed`: seed of the flight's random draws (default 1).
    pub seed: u64,
    /// The place of `control_rate_hz` (the planned duration at this rate is checked when
    /// flown; in the defaults, the key alone).
    #[serde(skip)]
    pub rate_at: At,
}

impl Sim {
    /// The defaults of every key, in one place.
    pub fn defaults() -> Sim {
        Sim {
            control_rate_hz: crate::sim::scenario::sections::CONTROL_RATE_HZ,
            telemetry_every: 5,
            backend: "auto".into(),
            land: true,
            seed: 1,
            rate_at: At {
                path: Default::default(),
                line: None,
                key: "sim.control_rate_hz".into(),
            },
        }
    }

    /// Parses `[sim]`.
    pub(crate) fn parse(ck: &Check, s: &FileSim) -> Result<Sim> {
        let d = Sim::defaults();
        let backend = s.backend.clone().unwrap_or(d.backend);
        ck.kind(
            "sim.backend",
            &backend,
            &["auto", "cpu", "cpu-serial", "gpu"],
        )?;
        Ok(Sim {
            control_rate_hz: crate::sim::scenario::sections::control_rate(ck, s.control_rate_hz)?,
            telemetry_every: match s.telemetry_every {
                None => d.telemetry_every,
                Some(k) if (1..=1000).contains(&k) => k as usize,
                Some(k) => {
                    return Err(ck.fail(
                        "sim.telemetry_every",
                        format!("= {k}: must be an integer from 1 to 1000"),
                    ))
                }
            },
            backend,
            land: s.land.unwrap_or(d.land),
            seed: s.seed.unwrap_or(d.seed),
            rate_at: ck.at("sim.control_rate_hz"),
        })
    }
}

/// How transitions are shaped (`planning.profile`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// Jerk-limited S-curves that cruise at the limits (`"scurve"`, the default).
    Scurve,
    /// Quintics (`"quintic"`).
    Quintic,
}

/// How the planner keeps drones apart where synchronised straight lines do not.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Both, and the one that adds less show time (`"least_time"`, the default).
    LeastTime,
    /// Only per-drone start delays (`"start_delays"`, `stagger.rs`).
    StartDelays,
    /// Only spread waypoints (`"spread"`, `spread.rs`).
    Spread,
}

/// `[planning]`: how the planner shapes and separates the transitions.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Planning {
    /// `profile`: S-curves (the default) or quintics.
    pub profile: Profile,
    /// `jerk_mps3`: the S-curve's jerk limit, m/s³ (> 0; default 4).
    pub jerk_mps3: f64,
    /// `collision_free`: start delays or spread waypoints where synchronised straight
    /// lines break the minimum distance (default true).
    pub collision_free: bool,
    /// `method`: which of the two the planner may use (default both, keeping the one that
    /// adds less show time).
    pub method: Method,
}

impl Planning {
    /// The defaults of every key, in one place.
    pub const DEFAULT: Planning = Planning {
        profile: Profile::Scurve,
        jerk_mps3: 4.0,
        collision_free: true,
        method: Method::LeastTime,
    };

    /// Parses `[planning]`.
    pub(crate) fn parse(ck: &Check, p: &FilePlanning) -> Result<Planning> {
        let d = Planning::DEFAULT;
        let profile = ck.kind(
            "planning.profile",
            p.profile.as_deref().unwrap_or("scurve"),
            &["quintic", "scurve"],
        )?;
        let method = ck.kind(
            "planning.method",
            p.method.as_deref().unwrap_or("least_time"),
            &["least_time", "start_delays", "spread"],
        )?;
        Ok(Planning {
            profile: match profile {
                "quintic" => Profile::Quintic,
                _ => Profile::Scurve,
            },
            jerk_mps3: ck.positive("planning.jerk_mps3", p.jerk_mps3, d.jerk_mps3)?,
            collision_free: p.collision_free.unwrap_or(d.collision_free),
            method: match method {
                "start_delays" => Method::StartDelays,
                "spread" => Method::Spread,
                _ => Method::LeastTime,
            },
        })
    }
}
