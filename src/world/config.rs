//! The world's sections of scenario and show files — `[wind]`, `[position_error]`,
//! `[faults]` — with every key checked (file, line, key and what is allowed).

use super::faults::{FaultMode, Faults};
use super::position::{PositionError, PositionEvent, MAX_EVENTS};
use super::wind::{Gust, Intensity, Turbulence, WindProfile, ALPHA_RANGE, TERRAINS};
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
    /// Mean altitude of the formation at t = 0, m above the ground (default altitude of the
    /// turbulence).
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

/// The mean wind (m/s, as measured), its profile, and the Dryden horizontal turbulence
/// sigma_u (m/s) at `wind.altitude_m` (or `altitude_m`) that `f` asks for, checked as
/// [`world`] checks them: what a show's planner designs against.
pub(crate) fn planning_wind(
    ck: &Check,
    f: &FileWorld,
    altitude_m: f64,
) -> Result<(DVec3, Option<WindProfile>, f64)> {
    let Some(wf) = &f.wind else {
        return Ok((DVec3::ZERO, None, 0.0));
    };
    let mean = ck.vec3("wind.mean_mps", &wf.mean_mps, Some(DVec3::ZERO))?;
    let profile = profile(ck, wf)?;
    let name = wf.turbulence.as_deref().unwrap_or("none");
    ck.kind("wind.turbulence", name, &TURBULENCE)?;
    let intensity = Intensity::parse(name).unwrap_or(Intensity::None);
    let alt = ck.positive("wind.altitude_m", wf.altitude_m, altitude_m)?;
    let sigma = if intensity == Intensity::None {
        0.0
    } else {
        super::wind::Dryden::at(intensity, alt).sigma_u
    };
    Ok((mean, profile, sigma))
}

/// `position_error.events`, checked, and the drones' member bits.
fn events(
    ck: &Check,
    pf: &FilePositionError,
    run: &RunFacts,
    seed: u32,
) -> Result<(Vec<PositionEvent>, Vec<u32>)> {
    let list = pf.events.as_deref().unwrap_or(&[]);
    if list.is_empty() {
        return Ok((Vec::new(), Vec::new()));
    }
    if list.len() > MAX_EVENTS {
        return Err(ck.fail(
            "position_error.events",
            format!("{} events: at most {MAX_EVENTS}", list.len()),
        ));
    }
    let mut out: Vec<PositionEvent> = Vec::new();
    let mut members = vec![0u32; run.n];
    for (e, f) in list.iter().enumerate() {
        let key = |s: &str| format!("position_error.events[{e}].{s}");
        let start = ck.non_negative(&key("start_s"), Some(f.start_s), 0.0)?;
        if start >= run.duration {
            return Err(ck.fail(
                &key("start_s"),
                format!(
                    "= {start}: the event starts after the end of the show ({:.1} s)",
                    run.duration
                ),
            ));
        }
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
        let fallback = PositionError::preset(&f.fallback).unwrap_or_else(|| unreachable!());
        let bit = 1u32 << e;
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
            // round(fraction n) drones drawn from the seed (a partial Fisher-Yates shuffle).
            let k = ((frac * run.n as f64).round() as usize).clamp(1, run.n);
            let mut order: Vec<usize> = (0..run.n).collect();
            let mut rng = crate::rng::SplitMix64::new(seed as u64 ^ (0x6576_656e_7400 + e as u64));
            for j in 0..k {
                let pick = j + (rng.next_u64() % (run.n - j) as u64) as usize;
                order.swap(j, pick);
                members[order[j]] |= bit;
            }
            format!("{k} of {} ({:.0} %)", run.n, 100.0 * frac)
        } else if let Some(ids) = &f.ids {
            for &id in ids {
                if id < 0 || id as usize >= run.n {
                    return Err(ck.fail(
                        &key("ids"),
                        format!(
                            "= {id}: no such drone; ids run from 0 to {}",
                            run.n.saturating_sub(1)
                        ),
                    ));
                }
                members[id as usize] |= bit;
            }
            format!("{} listed", ids.len())
        } else {
            ck.kind(
                &key("drones"),
                f.drones.as_deref().unwrap_or("all"),
                &["all"],
            )?;
            members.iter_mut().for_each(|m| *m |= bit);
            "all".to_string()
        };
        out.push(PositionEvent {
            start_s: start,
            duration_s: duration,
            fallback: Box::new(fallback),
            drones,
        });
    }
    Ok((out, members))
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
        w.profile = profile(ck, wf)?;
        let alt = ck.positive("wind.altitude_m", wf.altitude_m, run.altitude_m.max(3.0))?;
        if intensity != Intensity::None {
            // The frozen field moves with the mean wind at its reference altitude.
            let advect = w.mean_at(alt);
            w.turbulence = Some(Turbulence::new(intensity, alt, advect, run.seed));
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
                events: Vec::new(),
                members: Vec::new(),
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
        (pe.events, pe.members) = events(ck, pf, run, seed)?;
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
        if pe.sigma_m > 0.0
            || pe.common_sigma_m > 0.0
            || pe.offset_m != DVec3::ZERO
            || !pe.events.is_empty()
        {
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
