//! Show files (TOML): drones, takeoff grid, safety limits, controller, and a timeline of
//! scenes (formation, transition time or `auto`, hold time, lights), plus `[render]` and
//! `[camera]` as in scenario files. Every key is checked; errors name file, line and key.
//! The file is parsed once, top to bottom: the show's own sections (`sections.rs`, the
//! scenes), then each lower layer's (the site, the look, the drone, the filter, the
//! failsafes, the world), then the checks across sections.

use super::formation::{Placement, Source};
pub use super::sections::{Controller, Limits, Method, Planning, Profile, Sim, Takeoff};
use super::sections::{FileController, FileLimits, FilePlanning, FileSim, FileTakeoff};
use crate::config::{parse_error, Check};
use crate::control::cbf::CbfParams;
use crate::error::{Error, Result};
use crate::look::parse::{FileCamera, FileRender};
use crate::render::RenderSettings;
use crate::sim::scenario::drone::DroneKeys;
use crate::sim::scenario::filter::Safety;
use crate::world::config::WorldSections;
use glam::Vec3;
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
    controller: FileController,
    #[serde(default)]
    sim: FileSim,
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

/// A parsed, validated show: each section as its owner parsed it.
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
    /// `[takeoff]`.
    pub takeoff: Takeoff,
    /// `[limits]`.
    pub limits: Limits,
    /// `[controller]`.
    pub controller: Controller,
    /// `[sim]`.
    pub sim: Sim,
    /// `[planning]`.
    pub planning: Planning,
    /// The scenes in order (none with a timeline).
    pub scenes: Vec<Scene>,
    /// `[timeline]`: an imported animation flown without planning.
    pub animation: Option<std::sync::Arc<super::animation::Animation>>,
    /// The venue (`[site]`, or `--site SITE.toml`, which replaces it): placement, geofence
    /// and audience areas, checked against the plan (`site_fit.rs`). None: no site checks.
    pub site: Option<crate::site::Site>,
    /// Render settings (`[render]`).
    pub render: RenderSettings,
    /// Frames per second of previews (`render.fps`).
    pub fps: f64,
    /// Camera (`[camera]`; default: framed on the show).
    pub camera: Option<crate::render::CameraMode>,
    /// The show drone (`[drones]`): its envelope, its autopilot and the planning
    /// acceleration (`limits.a_max`) ([`crate::model::Multirotor`]'s defaults).
    pub drone: crate::model::Multirotor,
    /// `[safety]`.
    pub safety: Safety,
    /// The show firmware's failsafes (`[failsafe]`, Skybrush's defaults: `sim/failsafe.rs`).
    pub failsafe: crate::sim::failsafe::Failsafe,
    /// The hard fence's distance beyond the site's fence and its timeout (m, s), None off.
    pub hard_fence: crate::sim::failsafe::HardFenceKeys,
    /// `[wind]`, `[position_error]`, `[faults]` (made the flight's world against the plan's
    /// duration when flown).
    pub world: WorldSections,
    /// The safety filter of `[safety]` for these limits and this world (None: off); when
    /// flown its distance is fitted to the plan's closest formation (`fly.rs`).
    pub filter: Option<CbfParams>,
    /// The position-error allowance the plan must keep above `limits.min_distance_m`, m
    /// (`safety.position_sigmas` √2 σ of `[position_error]`; 0 without one).
    pub world_allowance_m: f64,
    /// The wind the plan is made for (`[wind]`'s mean and turbulence; None in calm air):
    /// each drone's ground speed is capped by what it holds in it (`wind_fit.rs`).
    pub wind_plan: Option<super::wind_fit::PlanWind>,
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

    /// Parses `text` as the show file at `path` (relative paths inside resolve from there),
    /// once, top to bottom.
    pub fn from_toml(text: &str, path: &Path) -> Result<Show> {
        let file: ShowToml = toml::from_str(text).map_err(|e| parse_error(text, path, &e))?;
        let ck = Check { path, text };
        let base = path.parent().unwrap_or(Path::new("."));
        // The show's own sections.
        let (animation, validation) = timeline(&ck, &file, base)?;
        let drones = drone_count(&ck, &file, &animation)?;
        let limits = Limits::parse(&ck, &file.limits, &validation)?;
        let takeoff = Takeoff::parse(&ck, &file.takeoff, &limits)?;
        let controller = Controller::parse(&ck, &file.controller)?;
        let sim = Sim::parse(&ck, &file.sim)?;
        let planning = Planning::parse(&ck, &file.planning)?;
        if file.scene.is_empty() && animation.is_none() {
            return Err(ck.fail(
                "scene",
                "a show needs at least one [[scene]] (or a [timeline] csv or skyc)",
            ));
        }
        let scenes = (file.scene.iter().enumerate())
            .map(|(k, s)| super::scene::scene(&ck, text, base, k, s))
            .collect::<Result<Vec<_>>>()?;
        // The lower layers' sections, each by its owner.
        let site = (file.site.as_ref())
            .map(|f| crate::site::Site::of_show(f, path, text))
            .transpose()?;
        let look = crate::look::parse::look_of(&ck, &file.render, &file.camera, &None, 1.0, 1.0)?;
        let drone = crate::sim::scenario::drone::drone(
            &ck,
            "drones",
            &file.drones.drone_keys(),
            limits.a_max,
        )?;
        let safety = Safety::parse(&ck, &file.safety, true)?;
        let (failsafe, hard_fence) = crate::sim::failsafe::parse(&ck, &file.failsafe)?;
        let world = WorldSections::parse(
            &ck,
            file.wind.as_ref(),
            file.position_error.as_ref(),
            file.faults.as_ref(),
            true,
        )?;
        // The checks across sections.
        drone_within(&ck, &drone, &limits)?;
        let wind_plan = wind_plan(&ck, &world, &drone.envelope)?;
        let filter = crate::sim::scenario::filter::filter(
            &ck,
            &safety,
            &crate::sim::scenario::filter::FilterFacts {
                min_distance_m: limits.min_distance_m,
                a_max: Some(limits.a_max),
                position_sigma_m: world.position_sigma(),
                min_vertical_m: limits.min_vertical_m,
            },
        )?;
        let show = Show {
            name: file.name,
            description: file.description,
            path: path.to_path_buf(),
            drones,
            takeoff,
            limits,
            controller,
            sim,
            planning,
            scenes,
            animation,
            site,
            render: look.settings,
            fps: look.fps,
            camera: look.camera,
            drone,
            world_allowance_m: crate::sim::scenario::filter::position_allowance(
                safety.position_sigmas,
                world.position_sigma(),
            ),
            safety,
            failsafe,
            hard_fence,
            world,
            filter,
            wind_plan,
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

/// The vertical minimum at least the drone's size, and the limits within what it can do.
fn drone_within(ck: &Check, drone: &crate::model::Multirotor, limits: &Limits) -> Result<()> {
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
    )
}

/// The wind the plan is made for (`[wind]`'s mean, profile and turbulence at the planning
/// altitude), refused when the drone cannot hold station in it.
fn wind_plan(
    ck: &Check,
    world: &WorldSections,
    en: &crate::model::multirotor::Envelope,
) -> Result<Option<super::wind_fit::PlanWind>> {
    let (mean, profile, sigma_u) = world.planning_wind(super::wind_fit::PLANNING_ALTITUDE_M);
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
