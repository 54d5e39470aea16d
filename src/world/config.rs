//! The world's sections of scenario and show files — `[wind]`, `[position_error]`,
//! `[faults]` — with every key checked (file, line, key and what is allowed).

use super::faults::{FaultMode, Faults};
use super::position::PositionError;
use super::wind::{Gust, Intensity, Turbulence};
use super::World;
use crate::config::Check;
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

/// The world sections as read from a file.
#[derive(Default, Clone, Debug)]
pub struct FileWorld {
    /// `[wind]`.
    pub wind: Option<FileWind>,
    /// `[position_error]`.
    pub position_error: Option<FilePositionError>,
    /// `[faults]`.
    pub faults: Option<FileFaults>,
}

/// What the world needs to know of the run.
pub struct RunFacts {
    /// Drones.
    pub n: usize,
    /// Duration, s.
    pub duration: f64,
    /// Control period, s.
    pub dt: f64,
    /// Seed.
    pub seed: u64,
    /// Mean altitude of the formation at t = 0, m (default altitude of the turbulence).
    pub altitude_m: f64,
    /// Whether the vehicle is a multirotor (faults are modelled for multirotors only).
    pub multirotor: bool,
}

const TURBULENCE: [&str; 4] = ["none", "light", "moderate", "severe"];
const MODES: [&str; 3] = ["hover", "land", "fall"];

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

/// Resolves and checks the world sections.
/// The per-drone position error's standard deviation (m) that `[position_error]` gives (0
/// without one): what the planner's allowance needs before the world is resolved.
pub(crate) fn position_sigma(ck: &Check, f: &FileWorld) -> Result<f64> {
    let Some(pf) = &f.position_error else {
        return Ok(0.0);
    };
    let preset = match pf.kind.as_deref() {
        None | Some("custom") => 0.0,
        Some(k) => {
            ck.kind(
                "position_error.kind",
                k,
                &["rtk_fixed", "rtk_float", "gnss", "custom"],
            )?;
            PositionError::preset(k).map_or(0.0, |p| p.sigma_m)
        }
    };
    ck.non_negative("position_error.sigma_m", pf.sigma_m, preset)
}

/// The mean wind (m/s) and the Dryden horizontal turbulence sigma_u (m/s) at `wind.altitude_m`
/// (or `altitude_m`) that `f` asks for, checked as [`world`] checks them: what a show's
/// planner designs against.
pub(crate) fn planning_wind(ck: &Check, f: &FileWorld, altitude_m: f64) -> Result<(DVec3, f64)> {
    let Some(wf) = &f.wind else {
        return Ok((DVec3::ZERO, 0.0));
    };
    let mean = ck.vec3("wind.mean_mps", &wf.mean_mps, Some(DVec3::ZERO))?;
    let name = wf.turbulence.as_deref().unwrap_or("none");
    ck.kind("wind.turbulence", name, &TURBULENCE)?;
    let intensity = Intensity::parse(name).unwrap_or(Intensity::None);
    let alt = ck.positive("wind.altitude_m", wf.altitude_m, altitude_m)?;
    let sigma = if intensity == Intensity::None {
        0.0
    } else {
        super::wind::Dryden::at(intensity, alt).sigma_u
    };
    Ok((mean, sigma))
}

pub(crate) fn world(ck: &Check, f: &FileWorld, run: &RunFacts) -> Result<World> {
    let seed = super::hash::seed32(run.seed);
    let mut w = World::calm(seed);
    if let Some(wf) = &f.wind {
        w.mean = ck.vec3("wind.mean_mps", &wf.mean_mps, Some(DVec3::ZERO))?;
        if w.mean.length() > 30.0 {
            return Err(ck.fail(
                "wind.mean_mps",
                format!(
                    "= {:.1} m/s: allowed up to 30 m/s (show drones fly to about 10)",
                    w.mean.length()
                ),
            ));
        }
        let name = wf.turbulence.as_deref().unwrap_or("none");
        ck.kind("wind.turbulence", name, &TURBULENCE)?;
        let intensity = Intensity::parse(name).unwrap_or(Intensity::None);
        let alt = ck.positive("wind.altitude_m", wf.altitude_m, run.altitude_m.max(3.0))?;
        if intensity != Intensity::None {
            w.turbulence = Some(Turbulence::new(intensity, alt, w.mean, run.seed));
        }
        for (k, g) in wf.gusts.iter().flatten().enumerate() {
            let key = |s: &str| format!("wind.gusts[{k}].{s}");
            let start = ck.non_negative(&key("start_s"), Some(g.start_s), 0.0)?;
            let dur = ck.positive(&key("duration_s"), Some(g.duration_s), 1.0)?;
            let peak = ck.vec3(&key("peak_mps"), &Some(g.peak_mps.clone()), None)?;
            if start + dur > run.duration {
                return Err(ck.fail(
                    &key("start_s"),
                    format!(
                        "= {start}: the gust ends at {} s, after the run ({} s); it must lie inside the run",
                        start + dur,
                        run.duration
                    ),
                ));
            }
            w.gusts.push(Gust {
                start_s: start,
                duration_s: dur,
                peak,
            });
        }
    }
    if let Some(pf) = &f.position_error {
        let mut pe = match pf.kind.as_deref() {
            None | Some("custom") => PositionError {
                kind: "custom".into(),
                sigma_m: 0.0,
                tau_s: 10.0,
                common_sigma_m: 0.0,
                common_tau_s: 300.0,
                offset_m: DVec3::ZERO,
            },
            Some(k) => {
                ck.kind(
                    "position_error.kind",
                    k,
                    &["rtk_fixed", "rtk_float", "gnss", "custom"],
                )?;
                PositionError::preset(k).unwrap_or_else(|| unreachable!())
            }
        };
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
        if pe.sigma_m > 0.0 || pe.common_sigma_m > 0.0 || pe.offset_m != DVec3::ZERO {
            w.position = Some(pe);
        }
    }
    if let Some(ff) = &f.faults {
        let mut explicit = Vec::new();
        for (k, d) in ff.drones.iter().flatten().enumerate() {
            let key = |s: &str| format!("faults.drones[{k}].{s}");
            if d.id < 0 || d.id as usize >= run.n {
                return Err(ck.fail(
                    &key("id"),
                    format!(
                        "= {}: no such drone; ids run from 0 to {}",
                        d.id,
                        run.n.saturating_sub(1)
                    ),
                ));
            }
            let at = ck.non_negative(&key("at_s"), Some(d.at_s), 0.0)?;
            if at >= run.duration {
                return Err(ck.fail(
                    &key("at_s"),
                    format!("= {at}: after the end of the run ({} s)", run.duration),
                ));
            }
            explicit.push((d.id as usize, at, mode(ck, &key("mode"), &d.mode)?));
        }
        let rate = ck.non_negative(
            "faults.failure_rate_per_hour",
            ff.failure_rate_per_hour,
            0.0,
        )?;
        let random_mode = mode(
            ck,
            "faults.random_mode",
            ff.random_mode.as_deref().unwrap_or("land"),
        )?;
        let drop = probability(ck, "faults.link_drop", ff.link_drop)?;
        let burst = ck.non_negative("faults.link_burst_s", ff.link_burst_s, 0.0)?;
        if (!explicit.is_empty() || rate > 0.0) && !run.multirotor {
            return Err(ck.fail(
                "faults.drones",
                "drone failures are modelled for multirotors only (vehicle.kind = \"multirotor\"); link drops work for both",
            ));
        }
        w.faults = Faults::schedule(
            run.n,
            &explicit,
            rate,
            random_mode,
            run.duration,
            run.dt,
            seed,
            (drop, burst),
        )
        .map_err(|m| ck.fail("faults.link_drop", m))?;
    }
    Ok(w)
}
