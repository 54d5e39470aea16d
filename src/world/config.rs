//! The world's sections of scenario and show files — `[wind]`, `[position_error]`,
//! `[faults]` — parsed once into [`WorldSections`], every key checked (file, line, key and
//! what is allowed); `resolve.rs` makes them the flight's [`super::World`].

use super::faults::FaultMode;
use super::position::{PositionError, MAX_EVENTS};
use super::wind::{Gust, Intensity, WindProfile, ALPHA_RANGE, TERRAINS};
use crate::config::{At, Check};
use crate::error::Result;
use glam::DVec3;
use serde::Deserialize;

/// `[wind]`.
#[derive(Deserialize, Default, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct FileWind {
    mean_mps: Option<Vec<f64>>,
    turbulence: Option<String>,
    altitude_m: Option<f64>,
    gusts: Option<Vec<FileGust>>,
    measured_at_m: Option<f64>,
    terrain: Option<String>,
    exponent: Option<f64>,
}

/// One entry of `wind.gusts`.
#[derive(Deserialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
struct FileGust {
    start_s: f64,
    duration_s: f64,
    peak_mps: Vec<f64>,
}

/// `[position_error]`.
#[derive(Deserialize, Default, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct FilePositionError {
    kind: Option<String>,
    sigma_m: Option<f64>,
    tau_s: Option<f64>,
    common_sigma_m: Option<f64>,
    common_tau_s: Option<f64>,
    offset_m: Option<Vec<f64>>,
    events: Option<Vec<FileEvent>>,
}

/// One entry of `position_error.events`: a loss of corrections.
#[derive(Deserialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
struct FileEvent {
    start_s: f64,
    duration_s: f64,
    fallback: String,
    drones: Option<String>,
    fraction: Option<f64>,
    ids: Option<Vec<i64>>,
}

/// `[faults]`.
#[derive(Deserialize, Default, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct FileFaults {
    drones: Option<Vec<FileFault>>,
    failure_rate_per_hour: Option<f64>,
    random_mode: Option<String>,
    link_drop: Option<f64>,
    link_burst_s: Option<f64>,
}

/// One entry of `faults.drones`.
#[derive(Deserialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
struct FileFault {
    id: i64,
    at_s: f64,
    mode: String,
}

/// The world sections, checked: everything but what needs the flight (its duration, its
/// drones, its seed), which [`WorldSections::resolve`] checks with the keys' places.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WorldSections {
    /// `[wind]` (None: calm air).
    pub wind: Option<WindSection>,
    /// `[position_error]` (None: the drones know where they are).
    pub position_error: Option<PositionErrorSection>,
    /// `[faults]` (None: no failures, no link drops).
    pub faults: Option<FaultsSection>,
}

/// `[wind]`, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct WindSection {
    /// `mean_mps`: the steady wind as measured, world frame, m/s (default calm; at most
    /// 30 m/s, show drones fly to about 10).
    pub mean_mps: DVec3,
    /// `measured_at_m` with `terrain` or `exponent`: the mean's growth with height (None
    /// without `measured_at_m`: the mean at every height). `terrain` defaults to open land
    /// (exponent 1/7).
    pub profile: Option<WindProfile>,
    /// `turbulence`: the Dryden intensity (MIL-F-8785C; default none).
    pub turbulence: Intensity,
    /// `altitude_m`: the turbulence's reference altitude, m (> 0; default the formation's
    /// mean altitude at t = 0, at least 3 m).
    pub altitude_m: Option<f64>,
    /// `gusts`: 1 − cos gusts, each with the place of its `start_s` (it must lie inside the
    /// run, which the parse does not know).
    pub gusts: Vec<(Gust, At)>,
}

/// `[position_error]`, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct PositionErrorSection {
    /// The error without its events: `kind`'s preset (`rtk_fixed`, `rtk_float`, `gnss`;
    /// `custom`, the default, [`PositionError::custom`]) with the keys given over it.
    pub error: PositionError,
    /// `events`: losses of corrections, in time order, not overlapping (at most
    /// [`MAX_EVENTS`]).
    pub events: Vec<EventSection>,
}

/// One entry of `position_error.events`, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct EventSection {
    /// `start_s`, s (≥ 0, before the end of the show), and its place.
    pub start_s: f64,
    /// `duration_s`, s (> 0).
    pub duration_s: f64,
    /// `fallback`: what the members fall back to (`rtk_float` or `gnss`).
    pub fallback: PositionError,
    /// Which drones (`drones = "all"`, the default, `fraction` or `ids`).
    pub drones: EventDrones,
    /// The place of `start_s`.
    pub start_at: At,
}

/// The members of a loss of corrections.
#[derive(Clone, Debug, PartialEq)]
pub enum EventDrones {
    /// Every drone.
    All,
    /// `round(fraction n)` drones (at least one) drawn from the seed; in (0, 1].
    Fraction(f64),
    /// These drones (each below the drone count), with the place of `ids`.
    Ids(Vec<i64>, At),
}

/// `[faults]`, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct FaultsSection {
    /// `drones`: failures at given times.
    pub drones: Vec<FaultSection>,
    /// `failure_rate_per_hour`: random failures per drone-hour (≥ 0, default 0).
    pub failure_rate_per_hour: f64,
    /// `random_mode`: what a random failure does (default land).
    pub random_mode: FaultMode,
    /// `link_drop`: the probability that a link drops in a control period (default 0).
    pub link_drop: f64,
    /// `link_burst_s`: mean burst length, s (0, the default: independent drops).
    pub link_burst_s: f64,
    /// The place of `link_drop` (the drop model's own check needs the control period).
    pub link_at: At,
}

/// One entry of `faults.drones`, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct FaultSection {
    /// `id`: the drone (below the drone count), and its place.
    pub id: i64,
    /// `at_s`: when it fails, s (≥ 0, before the end of the run).
    pub at_s: f64,
    /// `mode`: what it does.
    pub mode: FaultMode,
    /// The place of `id`.
    pub id_at: At,
    /// The place of `at_s`.
    pub at_at: At,
}

const TURBULENCE: [&str; 4] = ["none", "light", "moderate", "severe"];
const MODES: [&str; 3] = ["hover", "land", "fall"];
const POSITION_KINDS: [&str; 4] = ["rtk_fixed", "rtk_float", "gnss", "custom"];

fn probability(ck: &Check, key: &str, v: Option<f64>) -> Result<f64> {
    let x = v.unwrap_or(0.0);
    if !(x.is_finite() && (0.0..=1.0).contains(&x)) {
        return Err(ck.fail(key, format!("= {x}: must be a probability in [0, 1]")));
    }
    Ok(x)
}

fn mode(ck: &Check, key: &str, s: &str) -> Result<FaultMode> {
    ck.kind(key, s, &MODES)?;
    Ok(FaultMode::parse(s).unwrap_or(FaultMode::Fall))
}

impl WorldSections {
    /// Parses and checks the world sections of a file as written (`multirotor`: whether
    /// its drones are multirotors; failures are modelled for them only).
    pub(crate) fn parse(
        ck: &Check,
        wind_section: Option<&FileWind>,
        position_error_section: Option<&FilePositionError>,
        faults_section: Option<&FileFaults>,
        multirotor: bool,
    ) -> Result<Self> {
        Ok(Self {
            wind: wind_section.map(|w| wind(ck, w)).transpose()?,
            position_error: position_error_section
                .map(|p| position_error(ck, p))
                .transpose()?,
            faults: faults_section
                .map(|x| faults(ck, x, multirotor))
                .transpose()?,
        })
    }

    /// The per-drone position error's standard deviation (m) of `[position_error]` (0
    /// without one): what the planner's allowance and the filter's distance need.
    pub fn position_sigma(&self) -> f64 {
        self.position_error
            .as_ref()
            .map_or(0.0, |p| p.error.sigma_m)
    }

    /// The mean wind (m/s, as measured), its profile, and the Dryden horizontal turbulence
    /// sigma_u (m/s) at `wind.altitude_m` (or `altitude_m`): what a show's planner designs
    /// against.
    pub fn planning_wind(&self, altitude_m: f64) -> (DVec3, Option<WindProfile>, f64) {
        let Some(w) = &self.wind else {
            return (DVec3::ZERO, None, 0.0);
        };
        let sigma = if w.turbulence == Intensity::None {
            0.0
        } else {
            super::wind::Dryden::at(w.turbulence, w.altitude_m.unwrap_or(altitude_m)).sigma_u
        };
        (w.mean_mps, w.profile, sigma)
    }
}

/// `[wind]` checked.
fn wind(ck: &Check, wf: &FileWind) -> Result<WindSection> {
    let mean_mps = ck.vec3("wind.mean_mps", &wf.mean_mps, Some(DVec3::ZERO))?;
    if mean_mps.length() > 30.0 {
        return Err(ck.fail(
            "wind.mean_mps",
            format!(
                "= {:.1} m/s: allowed up to 30 m/s (show drones fly to about 10)",
                mean_mps.length()
            ),
        ));
    }
    let name = wf.turbulence.as_deref().unwrap_or("none");
    ck.kind("wind.turbulence", name, &TURBULENCE)?;
    let profile = profile(ck, wf)?;
    let altitude_m = match wf.altitude_m {
        Some(a) => Some(ck.positive("wind.altitude_m", Some(a), a)?),
        None => None,
    };
    let mut gusts = Vec::new();
    for (k, g) in wf.gusts.iter().flatten().enumerate() {
        let key = |s: &str| format!("wind.gusts[{k}].{s}");
        let gust = Gust {
            start_s: ck.non_negative(&key("start_s"), Some(g.start_s), 0.0)?,
            duration_s: ck.positive(&key("duration_s"), Some(g.duration_s), 1.0)?,
            peak: ck.vec3(&key("peak_mps"), &Some(g.peak_mps.clone()), None)?,
        };
        gusts.push((gust, ck.at(&key("start_s"))));
    }
    Ok(WindSection {
        mean_mps,
        profile,
        turbulence: Intensity::parse(name).unwrap_or(Intensity::None),
        altitude_m,
        gusts,
    })
}

/// The wind profile `[wind]` asks for: `measured_at_m` with `terrain` or `exponent` (None
/// without a reference height: the mean is then the wind at every height).
fn profile(ck: &Check, wf: &FileWind) -> Result<Option<WindProfile>> {
    let Some(z_ref) = wf.measured_at_m else {
        for (key, given) in [
            ("wind.terrain", wf.terrain.is_some()),
            ("wind.exponent", wf.exponent.is_some()),
        ] {
            if given {
                return Err(ck.fail(
                    key,
                    "shapes the wind profile, which needs wind.measured_at_m (the height the mean wind is measured at, m)",
                ));
            }
        }
        return Ok(None);
    };
    let measured_at_m = ck.positive("wind.measured_at_m", Some(z_ref), 10.0)?;
    let names: Vec<&str> = TERRAINS.iter().map(|t| t.0).collect();
    let alpha = match (&wf.terrain, wf.exponent) {
        (Some(_), Some(_)) => {
            return Err(ck.fail(
                "wind.exponent",
                "give wind.terrain or wind.exponent, not both",
            ))
        }
        (_, Some(a)) => {
            if !(a.is_finite() && (ALPHA_RANGE.0..=ALPHA_RANGE.1).contains(&a)) {
                return Err(ck.fail(
                    "wind.exponent",
                    format!(
                        "= {a}: a power-law exponent of the mean wind lies in [{}, {}] (0.11 over water, 1/7 over open land, 0.25 over suburbs)",
                        ALPHA_RANGE.0, ALPHA_RANGE.1
                    ),
                ));
            }
            a
        }
        (t, None) => {
            let t = ck.kind("wind.terrain", t.as_deref().unwrap_or("open"), &names)?;
            TERRAINS
                .iter()
                .find(|x| x.0 == t)
                .map_or(1.0 / 7.0, |x| x.1)
        }
    };
    Ok(Some(WindProfile {
        measured_at_m,
        alpha,
    }))
}

/// `[position_error]` checked.
fn position_error(ck: &Check, pf: &FilePositionError) -> Result<PositionErrorSection> {
    let mut pe = match pf.kind.as_deref() {
        None | Some("custom") => PositionError::custom(),
        Some(k) => {
            ck.kind("position_error.kind", k, &POSITION_KINDS)?;
            PositionError::preset(k).unwrap_or_else(PositionError::custom)
        }
    };
    let events = events(ck, pf)?;
    pe.sigma_m = ck.non_negative("position_error.sigma_m", pf.sigma_m, pe.sigma_m)?;
    pe.tau_s = ck.positive("position_error.tau_s", pf.tau_s, pe.tau_s)?;
    pe.common_sigma_m = ck.non_negative(
        "position_error.common_sigma_m",
        pf.common_sigma_m,
        pe.common_sigma_m,
    )?;
    pe.common_tau_s = ck.positive(
        "position_error.common_tau_s",
        pf.common_tau_s,
        pe.common_tau_s,
    )?;
    pe.offset_m = ck.vec3("position_error.offset_m", &pf.offset_m, Some(DVec3::ZERO))?;
    Ok(PositionErrorSection { error: pe, events })
}

/// `position_error.events` checked.
fn events(ck: &Check, pf: &FilePositionError) -> Result<Vec<EventSection>> {
    let list = pf.events.as_deref().unwrap_or(&[]);
    if list.len() > MAX_EVENTS {
        return Err(ck.fail(
            "position_error.events",
            format!("{} events: at most {MAX_EVENTS}", list.len()),
        ));
    }
    let mut out: Vec<EventSection> = Vec::new();
    for (e, f) in list.iter().enumerate() {
        let key = |s: &str| format!("position_error.events[{e}].{s}");
        let start = ck.non_negative(&key("start_s"), Some(f.start_s), 0.0)?;
        let duration = ck.positive(&key("duration_s"), Some(f.duration_s), 1.0)?;
        if let Some(prev) = out.last() {
            if start < prev.start_s + prev.duration_s {
                return Err(ck.fail(
                    &key("start_s"),
                    format!(
                        "= {start}: events must not overlap and come in time order; the one before lasts until {} s",
                        prev.start_s + prev.duration_s
                    ),
                ));
            }
        }
        ck.kind(&key("fallback"), &f.fallback, &["rtk_float", "gnss"])?;
        let fallback = PositionError::preset(&f.fallback).unwrap_or_else(PositionError::custom);
        let given = [f.drones.is_some(), f.fraction.is_some(), f.ids.is_some()];
        if given.iter().filter(|&&g| g).count() > 1 {
            return Err(ck.fail(
                &key("drones"),
                "give one of drones = \"all\", fraction or ids",
            ));
        }
        let drones = if let Some(frac) = f.fraction {
            if !(frac.is_finite() && frac > 0.0 && frac <= 1.0) {
                return Err(ck.fail(
                    &key("fraction"),
                    format!("= {frac}: a share of the drones in (0, 1]"),
                ));
            }
            EventDrones::Fraction(frac)
        } else if let Some(ids) = &f.ids {
            EventDrones::Ids(ids.clone(), ck.at(&key("ids")))
        } else {
            ck.kind(
                &key("drones"),
                f.drones.as_deref().unwrap_or("all"),
                &["all"],
            )?;
            EventDrones::All
        };
        out.push(EventSection {
            start_s: start,
            duration_s: duration,
            fallback,
            drones,
            start_at: ck.at(&key("start_s")),
        });
    }
    Ok(out)
}

/// `[faults]` checked.
fn faults(ck: &Check, ff: &FileFaults, multirotor: bool) -> Result<FaultsSection> {
    let mut drones = Vec::new();
    for (k, d) in ff.drones.iter().flatten().enumerate() {
        let key = |s: &str| format!("faults.drones[{k}].{s}");
        drones.push(FaultSection {
            id: d.id,
            at_s: ck.non_negative(&key("at_s"), Some(d.at_s), 0.0)?,
            mode: mode(ck, &key("mode"), &d.mode)?,
            id_at: ck.at(&key("id")),
            at_at: ck.at(&key("at_s")),
        });
    }
    let failure_rate_per_hour = ck.non_negative(
        "faults.failure_rate_per_hour",
        ff.failure_rate_per_hour,
        0.0,
    )?;
    let random_mode = mode(
        ck,
        "faults.random_mode",
        ff.random_mode.as_deref().unwrap_or("land"),
    )?;
    let link_drop = probability(ck, "faults.link_drop", ff.link_drop)?;
    let link_burst_s = ck.non_negative("faults.link_burst_s", ff.link_burst_s, 0.0)?;
    if (!drones.is_empty() || failure_rate_per_hour > 0.0) && !multirotor {
        return Err(ck.fail(
            "faults.drones",
            "drone failures are modelled for multirotors only (vehicle.kind = \"multirotor\"); link drops work for both",
        ));
    }
    Ok(FaultsSection {
        drones,
        failure_rate_per_hour,
        random_mode,
        link_drop,
        link_burst_s,
        link_at: ck.at("faults.link_drop"),
    })
}
