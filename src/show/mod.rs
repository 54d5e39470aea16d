//! Light shows: formations from shapes, images and point files, the optimal drone-to-target
//! assignment, collision-aware transitions, light programs and the safety report.

pub mod animation;
pub mod assign;
pub mod envelope;
pub mod export;
pub mod file;
pub mod fly;
pub mod font;
pub mod formation;
pub mod open;
pub mod phases;
pub mod pipeline;
pub mod plan;
mod points;
mod rows;
pub mod safety;
mod scene;
pub mod sections;
pub mod site_fit;
pub mod skyc;
pub mod spread;
pub mod srgb;
pub mod stacked;
pub mod stagger;
pub mod timeline;
pub mod verdict;
pub mod wind_fit;
pub mod world_fit;

use crate::error::Result;
use crate::io::write_atomic;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// What `validate` and `show` write as `plan.json` and `safety.json`.
#[derive(Serialize)]
struct PlanJson<'a> {
    name: &'a str,
    drones: usize,
    duration_s: f64,
    planning_s: f64,
    scenes: &'a [plan::PlannedScene],
}

/// Where in the show `t` (s) falls, as a designer reads it: `during the transition to
/// "ring"`, `while holding "ring"`, or `after the show`.
pub fn during(p: &plan::Plan, t: f64) -> String {
    for sc in &p.scenes {
        if sc.name == timeline::SCENE {
            return "in the imported animation".into();
        }
        if t < sc.t_arrive {
            return format!("during the transition to \"{}\"", sc.name);
        }
        if t <= sc.t_end {
            return format!("while holding \"{}\"", sc.name);
        }
    }
    "after the show".into()
}

/// The plan checks of the show's world and site (position error, wind, the venue:
/// `world_fit.rs`, `wind_fit.rs`, `site_fit.rs`) added to `rep`, and what to do about each
/// one that fails.
pub fn world_checks(show: &file::Show, p: &plan::Plan, rep: &mut safety::Report) -> Vec<String> {
    let mut fits = world_fit::check(show, p, rep);
    fits.extend(wind_fit::check(show, p, rep));
    fits.extend(site_fit::check(show.site.as_ref(), p, rep));
    fits.extend(stacked::check(show, p, rep));
    fits
}

/// A one-line-per-scene description of a plan.
pub fn describe(p: &plan::Plan) -> String {
    let mut s = format!(
        "{} drones, {:.1} s of show, planned in {:.2} s\n",
        p.n, p.duration_s, p.seconds
    );
    for sc in &p.scenes {
        if sc.name == timeline::SCENE {
            let _ = writeln!(
                s,
                "  {}: {}; closest approach {:.2} m (drones {} and {} at t = {:.2} s), {} pairs closer than the limit",
                sc.name,
                sc.collision_free.as_deref().unwrap_or(""),
                sc.capt.min_distance_m,
                sc.capt.pair[0],
                sc.capt.pair[1],
                sc.capt.at_s,
                sc.capt.pairs_at_risk
            );
            continue;
        }
        let _ = writeln!(
            s,
            "  {:<14} t {:>7.2} -> {:>7.2} s: transition {:.1} s ({}; needs {:.2} s, bound by {} of drone {}), hold until {:.1} s; assignment {:.3} s ({} rounds, sum d² {:.4e} m²); CAPT {}: spacing {:.2} / {:.2} m, closest {:.2} m{}",
            sc.name,
            sc.t_start,
            sc.t_arrive,
            sc.transition_s,
            if sc.auto { "auto" } else { "given" },
            sc.required_s,
            sc.bound_by.0,
            sc.bound_by.1,
            sc.t_end,
            sc.assignment_s,
            sc.assignment_rounds,
            sc.assignment_cost_m2,
            if sc.capt.guaranteed { "holds" } else { "does not hold" },
            sc.capt.start_spacing_m,
            sc.capt.goal_spacing_m,
            sc.capt.min_distance_m,
            match (&sc.collision_free, sc.capt.pairs_at_risk) {
                (Some(note), _) => format!("; {note}"),
                (None, 0) => String::new(),
                (None, k) => format!(
                    "; {k} pairs closer than the limit, e.g. drones {} and {} at {:.2} m, t = {:.2} s (plan with [planning] collision_free = true, space the formations further apart, or lower the minimum distance)",
                    sc.capt.at_risk[0].0,
                    sc.capt.at_risk[0].1,
                    sc.capt.at_risk[0].2,
                    sc.capt.at_risk[0].3
                ),
            }
        );
    }
    s
}

/// Writes `dir/plan.json` and `dir/safety.json` (the plan's report and the flight's).
pub fn write_reports(
    dir: &Path,
    show: &file::Show,
    p: &plan::Plan,
    reports: &[&safety::Report],
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| crate::Error::io(dir, e))?;
    let pj = PlanJson {
        name: &show.name,
        drones: p.n,
        duration_s: p.duration_s,
        planning_s: p.seconds,
        scenes: &p.scenes,
    };
    write_atomic(
        &dir.join("plan.json"),
        serde_json::to_string_pretty(&pj)?.as_bytes(),
    )?;
    write_atomic(
        &dir.join("safety.json"),
        serde_json::to_string_pretty(reports)?.as_bytes(),
    )?;
    Ok(())
}
