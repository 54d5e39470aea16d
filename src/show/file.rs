//! Show files (TOML): drones, takeoff grid, safety limits, controller, and a timeline of
//! scenes (formation, transition time or `auto`, hold time, lights), plus `[render]` and
//! `[camera]` as in scenario files. Every key is checked; errors name file, line and key.

use super::formation::{Placement, Source};
use crate::config::{parse_error, Check};
use crate::error::{Error, Result};
use crate::look::parse::{FileCamera, FileRender};
use crate::render::RenderSettings;
use crate::sim::scenario::drone::DroneKeys;
use glam::{DVec3, Vec3};
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ShowToml {
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default)]
    drones: FileDrones,
    #[serde(default)]
    takeoff: FileTakeoff,
    #[serde(default)]
    limits: FileLimits,
    #[serde(default)]
    controller: FileShowController,
    #[serde(default)]
    sim: FileShowSim,
    #[serde(default)]
    scene: Vec<super::scene::FileScene>,
    timeline: Option<FileTimeline>,
    #[serde(default)]
    render: FileRender,
    camera: Option<FileCamera>,
    wind: Option<crate::world::config::FileWind>,
    position_error: Option<crate::world::config::FilePositionError>,
    faults: Option<crate::world::config::FileFaults>,
    #[serde(default)]
    planning: FilePlanning,
    safety: Option<crate::sim::scenario::filter::FileSafety>,
    site: Option<crate::site::FileSite>,
    failsafe: Option<crate::sim::failsafe::FileFailsafe>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FilePlanning {
    profile: Option<String>,
    jerk_mps3: Option<f64>,
    collision_free: Option<bool>,
    method: Option<String>,
}

/// `[timeline]`: a show designed elsewhere, flown as it is (one of the two keys).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileTimeline {
    /// A folder or zip of per-drone Skybrush CSVs, relative to the show file.
    csv: Option<String>,
    /// A Skybrush compiled show (`.skyc`), relative to the show file.
    skyc: Option<String>,
}

crate::sim::scenario::drone::with_drone_keys! {
    #[derive(Deserialize, Default)]
    #[serde(deny_unknown_fields)]
    struct FileDrones {
        count: Option<i64>,
    }
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileTakeoff {
    spacing_m: Option<f64>,
    center: Option<Vec<f64>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileLimits {
    min_distance_m: Option<f64>,
    v_max_h: Option<f64>,
    v_up: Option<f64>,
    v_down: Option<f64>,
    a_max: Option<f64>,
    ceiling_m: Option<f64>,
    floor_m: Option<f64>,
    min_vertical_m: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileShowController {
    k1: Option<f64>,
    kc: Option<f64>,
    r: Option<f64>,
    graph_k: Option<i64>,
    ki: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct FileShowSim {
    control_rate_hz: Option<f64>,
    telemetry_every: Option<i64>,
    backend: Option<String>,
    land: Option<bool>,
    seed: Option<u64>,
}

/// Safety limits, checked on the plan and on the simulated flight (defaults: Skybrush's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Minimum distance between drones, m (default 3).
    pub min_distance_m: f64,
    /// Horizontal speed, m/s (default 8).
    pub v_max_h: f64,
    /// Climb rate, m/s (default 3).
    pub v_up: f64,
    /// Descent rate, m/s (default 2).
    pub v_down: f64,
    /// Acceleration, m/s² (default 4).
    pub a_max: f64,
    /// Altitude ceiling, m (default 150).
    pub ceiling_m: f64,
    /// Altitude floor, m (default 0: the ground the drones take off from).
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
}

/// How the planner keeps drones apart where synchronised straight lines do not.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Both, and the one that adds less show time (`"least_time"`, the default).
    LeastTime,
    /// Only per-drone start delays (`"start_delays"`, `stagger.rs`).
    StartDelays,
    /// Only spread waypoints (`"spread"`, `spread.rs`).
    Spread,
}

/// A scene's lights.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneLights {
    /// One colour (linear RGB).
    Constant(Vec3),
    /// From `from` to `to` along an axis of the formation (0 = x, 1 = y, 2 = z).
    Gradient { from: Vec3, to: Vec3, axis: usize },
    /// The source's own colours (images, coloured point files).
    Source,
}

/// When a transition starts to when it ends: a number of seconds, or the shortest that meets
/// the limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Timing {
    /// The shortest duration whose quintic profile meets the speed and acceleration limits.
    Auto,
    /// This many seconds.
    Seconds(f64),
}

/// One scene: a formation, the transition into it, how long it holds, its lights.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Name (default `scene N`).
    pub name: String,
    /// The formation's source.
    pub source: Source,
    /// Where it stands.
    pub placement: Placement,
    /// Transition into this scene.
    pub transition: Timing,
    /// Hold, s (default 4).
    pub hold_s: f64,
    /// Lights.
    pub lights: SceneLights,
    /// Line of its `formation` key (or of its `[[scene]]` header), for messages.
    pub line: usize,
    /// Line of its `transition_s` key (or of its header).
    pub transition_line: usize,
}

/// A parsed, validated show.
#[derive(Clone, Debug)]
pub struct Show {
    /// Name.
    pub name: String,
    /// Description.
    pub description: String,
    /// File it came from.
    pub path: PathBuf,
    /// Drones.
    pub drones: usize,
    /// The show drone: its envelope, its autopilot and the planning acceleration
    /// (`limits.a_max`) ([`crate::model::Multirotor`]'s defaults).
    pub drone: crate::model::Multirotor,
    /// The position-error allowance the plan must keep above `limits.min_distance_m`, m
    /// (`safety.position_sigmas` √2 σ of `[position_error]`; 0 without one).
    pub world_allowance_m: f64,
    /// The wind the plan is made for (`[wind]`'s mean and turbulence; None in calm air):
    /// each drone's ground speed is capped by what it holds in it (`wind_fit.rs`).
    pub wind_plan: Option<super::wind_fit::PlanWind>,
    /// Integral action of the PH law (dimensionless, default 0 = off).
    pub ki: f64,
    /// Seed of the flight's random draws (default 1).
    pub seed: u64,
    /// The world sections as written (resolved against the plan's duration when flown).
    pub world: crate::world::config::FileWorld,
    /// The file's text (for messages about the world sections).
    pub text: String,
    /// Transitions as jerk-limited S-curves that cruise at the limits (`[planning] profile =
    /// "scurve"`, the default), or quintics (`"quintic"`).
    pub scurve: bool,
    /// The S-curve's jerk limit, m/s³ (default 4).
    pub jerk_mps3: f64,
    /// `[safety]` as written (the filter is resolved with the world when flown; default
    /// `cbf`).
    pub safety: Option<crate::sim::scenario::filter::FileSafety>,
    /// The venue (`[site]`, or `--site SITE.toml`, which replaces it): placement, geofence
    /// and audience areas, checked against the plan (`site_fit.rs`). None: no site checks.
    pub site: Option<crate::site::Site>,
    /// The show firmware's failsafes (`[failsafe]`, Skybrush's defaults: `sim/failsafe.rs`).
    pub failsafe: crate::sim::failsafe::Failsafe,
    /// The hard fence's distance beyond the site's fence and its timeout (m, s), None off.
    pub hard_fence: crate::sim::failsafe::HardFenceKeys,
    /// Start delays or spread waypoints where synchronised straight lines break the minimum
    /// distance (`[planning] collision_free`, default true).
    pub collision_free: bool,
    /// Which of the two the planner may use (`[planning] method`, default both, keeping the
    /// one that adds less show time).
    pub method: Method,
    /// Takeoff grid spacing, m (default: max(min distance × 1.5, 4)).
    pub takeoff_spacing_m: f64,
    /// Takeoff grid centre on the ground, m.
    pub takeoff_center: DVec3,
    /// Safety limits.
    pub limits: Limits,
    /// PH gains (multirotor): k1, 1/s² (default 1) and r, 1/s (default 2).
    pub k1: f64,
    /// Coupling Kc, 1/s² (None: k1, lowered until every formation mode decays on the
    /// drone, see [`crate::control::stability::fit`]).
    pub kc: Option<f64>,
    /// Damping r.
    pub r: f64,
    /// Nearest neighbours of the communication graph (on the takeoff grid; default 6).
    pub graph_k: usize,
    /// Controller rate, Hz (default 50).
    pub control_rate_hz: f64,
    /// Control steps between telemetry rows and flight-safety samples (default 5).
    pub telemetry_every: usize,
    /// Backend name (default "auto").
    pub backend: String,
    /// Land back on the takeoff grid after the last scene (default true).
    pub land: bool,
    /// The scenes in order (none with a timeline).
    pub scenes: Vec<Scene>,
    /// `[timeline] csv`: an imported animation flown without planning.
    pub animation: Option<std::sync::Arc<super::animation::Animation>>,
    /// Render settings.
    pub render: RenderSettings,
    /// Frames per second of previews.
    pub fps: f64,
    /// Camera (default: framed on the show).
    pub camera: Option<crate::render::CameraMode>,
}

/// Most drones a show may hold.
pub const MAX_SHOW_DRONES: usize = 100_000;

impl Show {
    /// Reads and validates a show file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Show> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Show::from_toml(&text, path)
    }

    /// Refuses a site the show cannot keep from its takeoff on (`Site::check_takeoff`).
    pub fn check_site(&self) -> Result<()> {
        match &self.site {
            Some(s) => s.check_takeoff(&super::plan::takeoff_grid(self)),
            None => Ok(()),
        }
    }

    /// Parses `text` as the show file at `path` (relative paths inside resolve from there).
    pub fn from_toml(text: &str, path: &Path) -> Result<Show> {
        let file: ShowToml = toml::from_str(text).map_err(|e| parse_error(text, path, &e))?;
        let ck = Check { path, text };
        let base = path.parent().unwrap_or(Path::new("."));
        let (animation, validation) = timeline(&ck, &file, base)?;
        let count = drone_count(&ck, &file, &animation)?;
        let limits = limits(&ck, &file.limits, &validation)?;
        let drone = drone_within(&ck, &file, &limits)?;
        let en = &drone.envelope;
        // The world sections, kept as written (fly.rs resolves them against the plan's
        // duration); the plan reads the wind's mean and the position error's sigma now.
        let world = crate::world::config::FileWorld {
            wind: file.wind.clone(),
            position_error: file.position_error.clone(),
            faults: file.faults.clone(),
        };
        let wind_plan = wind_plan(&ck, &world, en)?;
        if limits.floor_m >= limits.ceiling_m {
            return Err(ck.fail(
                "limits.floor_m",
                format!(
                    "= {}: must be below limits.ceiling_m = {}",
                    limits.floor_m, limits.ceiling_m
                ),
            ));
        }
        let spacing = ck.positive(
            "takeoff.spacing_m",
            file.takeoff.spacing_m,
            (1.5 * limits.min_distance_m).max(4.0),
        )?;
        let takeoff_center = ck.vec3("takeoff.center", &file.takeoff.center, Some(DVec3::ZERO))?;
        let graph_k = match file.controller.graph_k {
            None => 6,
            Some(k) if (1..=64).contains(&k) => k as usize,
            Some(k) => {
                return Err(ck.fail(
                    "controller.graph_k",
                    format!("= {k}: must be an integer from 1 to 64"),
                ))
            }
        };
        let telemetry_every = match file.sim.telemetry_every {
            None => 5,
            Some(k) if (1..=1000).contains(&k) => k as usize,
            Some(k) => {
                return Err(ck.fail(
                    "sim.telemetry_every",
                    format!("= {k}: must be an integer from 1 to 1000"),
                ))
            }
        };
        let backend = file.sim.backend.clone().unwrap_or_else(|| "auto".into());
        ck.kind(
            "sim.backend",
            &backend,
            &["auto", "cpu", "cpu-serial", "gpu"],
        )?;
        if file.scene.is_empty() && animation.is_none() {
            return Err(ck.fail(
                "scene",
                "a show needs at least one [[scene]] (or a [timeline] csv or skyc)",
            ));
        }
        let mut scenes = Vec::new();
        for (k, s) in file.scene.iter().enumerate() {
            scenes.push(super::scene::scene(&ck, text, base, k, s)?);
        }
        let look = crate::look::parse::look_of(&ck, &file.render, &file.camera, &None, 1.0, 1.0)?;
        let (failsafe, hard_fence) = crate::sim::failsafe::parse(&ck, &file.failsafe)?;
        let show = Show {
            failsafe,
            hard_fence,
            name: file.name,
            description: file.description,
            path: path.to_path_buf(),
            drones: count as usize,
            drone,
            world_allowance_m: crate::sim::scenario::filter::position_allowance(
                crate::sim::scenario::filter::position_sigmas(&ck, &file.safety)?,
                crate::world::config::position_sigma(&ck, &world)?,
            ),
            wind_plan,
            ki: ck.non_negative("controller.ki", file.controller.ki, 0.0)?,
            seed: file.sim.seed.unwrap_or(1),
            world,
            text: text.to_string(),
            scurve: ck.kind(
                "planning.profile",
                file.planning.profile.as_deref().unwrap_or("scurve"),
                &["quintic", "scurve"],
            )? == "scurve",
            jerk_mps3: ck.positive("planning.jerk_mps3", file.planning.jerk_mps3, 4.0)?,
            collision_free: file.planning.collision_free.unwrap_or(true),
            method: match ck.kind(
                "planning.method",
                file.planning.method.as_deref().unwrap_or("least_time"),
                &["least_time", "start_delays", "spread"],
            )? {
                "start_delays" => Method::StartDelays,
                "spread" => Method::Spread,
                _ => Method::LeastTime,
            },
            site: file
                .site
                .as_ref()
                .map(|f| crate::site::Site::of_show(f, path, text))
                .transpose()?,
            safety: match file.safety {
                Some(s) if s.min_distance_m.is_some() => {
                    return Err(ck.fail(
                        "safety.min_distance_m",
                        "is for scenarios: a show's filter keeps limits.min_distance_m",
                    ))
                }
                s => s,
            },
            takeoff_spacing_m: spacing,
            takeoff_center,
            limits,
            k1: ck.positive("controller.k1", file.controller.k1, 1.0)?,
            kc: match file.controller.kc {
                None => None,
                Some(kc) => Some(ck.non_negative("controller.kc", Some(kc), 0.0)?),
            },
            r: ck.positive("controller.r", file.controller.r, 2.0)?,
            graph_k,
            control_rate_hz: crate::sim::scenario::sections::control_rate(
                &ck,
                file.sim.control_rate_hz,
            )?,
            telemetry_every,
            backend,
            land: file.sim.land.unwrap_or(true),
            scenes,
            animation,
            render: look.settings,
            fps: look.fps,
            camera: look.camera,
        };
        show.check_site()?;
        Ok(show)
    }
}

/// `[timeline]`: the animation it imports and (a .skyc) its validation settings, the show's
/// default limits.
fn timeline(
    ck: &Check,
    file: &ShowToml,
    base: &Path,
) -> Result<(
    Option<std::sync::Arc<super::animation::Animation>>,
    super::skyc::read::Validation,
)> {
    let l = &file.limits;
    match &file.timeline {
        None => Ok((None, Default::default())),
        Some(t) => {
            let key = if t.skyc.is_some() {
                "timeline.skyc"
            } else {
                "timeline.csv"
            };
            if !file.scene.is_empty() {
                return Err(ck.fail(
                    key,
                    "and [[scene]] exclude each other: a timeline is the whole show",
                ));
            }
            match (&t.csv, &t.skyc) {
                (Some(csv), None) => Ok((
                    Some(std::sync::Arc::new(super::animation::read(&base.join(csv))?)),
                    Default::default(),
                )),
                (None, Some(skyc)) => {
                    // The descent to a landAt spot is timed at the limits as written
                    // (the defaults where the file gives none).
                    let d = Limits::DEFAULT;
                    let v_down = l.v_down.filter(|v| *v > 0.0).unwrap_or(d.v_down);
                    let v_h = l.v_max_h.filter(|v| *v > 0.0).unwrap_or(d.v_max_h);
                    let im = super::skyc::read::read(&base.join(skyc), v_down, v_h)?;
                    Ok((Some(std::sync::Arc::new(im.animation)), im.validation))
                }
                _ => {
                    Err(ck.fail(
                        "timeline",
                        "takes exactly one of csv (a folder or zip of per-drone CSVs) and skyc (a .skyc file)",
                    ))
                }
            }
        }
    }
}

/// `drones.count`, or the timeline's (they must agree when both are given).
fn drone_count(
    ck: &Check,
    file: &ShowToml,
    animation: &Option<std::sync::Arc<super::animation::Animation>>,
) -> Result<usize> {
    let count = match (file.drones.count, animation) {
        (Some(c), Some(a)) if c != a.len() as i64 => {
            return Err(ck.fail(
                "drones.count",
                format!("= {c}, but the timeline holds {} drones (files)", a.len()),
            ))
        }
        (_, Some(a)) => a.len() as i64,
        (Some(c), None) => c,
        (None, None) => return Err(ck.fail("drones.count", "is required")),
    };
    if !(1..=MAX_SHOW_DRONES as i64).contains(&count) {
        return Err(ck.fail(
            "drones.count",
            format!("= {count}: must be an integer from 1 to {MAX_SHOW_DRONES}"),
        ));
    }
    Ok(count as usize)
}

/// `[limits]`; defaults: a .skyc's own validation settings `v`, else [`Limits::DEFAULT`].
fn limits(ck: &Check, l: &FileLimits, v: &super::skyc::read::Validation) -> Result<Limits> {
    let d = Limits::DEFAULT;
    Ok(Limits {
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
    })
}

/// `[drones]`' vehicle keys (src/sim/scenario/drone.rs), the vertical minimum at least its
/// size, and the limits within what it can do.
fn drone_within(ck: &Check, file: &ShowToml, limits: &Limits) -> Result<crate::model::Multirotor> {
    let drone =
        crate::sim::scenario::drone::drone(ck, "drones", &file.drones.drone_keys(), limits.a_max)?;
    let en = &drone.envelope;
    if let Some(v) = limits.min_vertical_m.filter(|&v| v < en.size_m) {
        return Err(ck.fail(
            "limits.min_vertical_m",
            format!(
                "= {v} m is below the drone's size ({} m, drones.size_m): drones that far apart vertically touch; need at least the size",
                en.size_m
            ),
        ));
    }
    crate::sim::scenario::drone::limits_within(
        ck,
        &[
            (
                "limits.v_max_h",
                limits.v_max_h,
                "drones.v_max_h",
                en.v_max_h,
            ),
            ("limits.v_up", limits.v_up, "drones.v_up", en.v_up),
            ("limits.v_down", limits.v_down, "drones.v_down", en.v_down),
            (
                "limits.a_max",
                limits.a_max,
                "g tan(drones.tilt_max_deg)",
                en.a_max_h().min(en.a_max_up()),
            ),
        ],
    )?;
    Ok(drone)
}

/// The wind the plan is made for (`[wind]`'s mean, profile and turbulence at the planning
/// altitude), refused when the drone cannot hold station in it.
fn wind_plan(
    ck: &Check,
    world: &crate::world::config::FileWorld,
    en: &crate::model::multirotor::Envelope,
) -> Result<Option<super::wind_fit::PlanWind>> {
    let (mean, profile, sigma_u) =
        crate::world::config::planning_wind(ck, world, super::wind_fit::PLANNING_ALTITUDE_M)?;
    let wind_plan = super::wind_fit::PlanWind::new(mean, profile, sigma_u, en);
    if let Some(w) = wind_plan.filter(|w| w.wind_h() >= w.airspeed_mps) {
        return Err(ck.fail(
            "wind.mean_mps",
            format!(
                "= {:.1} m/s horizontally: the drone holds {:.1} m/s of airspeed ({:.0} % of its tilt's thrust against drag, {:.1} m/s kept for gusts); it cannot hold station in this wind",
                w.wind_h(),
                w.airspeed_mps,
                100.0 * super::wind_fit::CRUISE_SHARE,
                super::wind_fit::GUST_SIGMAS * w.sigma_u
            ),
        ));
    }
    Ok(wind_plan)
}
