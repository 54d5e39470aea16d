//! The planner knows the world. Under a position error of σ per drone two estimates may err
//! by `√2 σ` along their line, and the safety filter keeps `k √2 σ` more than the minimum
//! distance (`safety.position_sigmas` = k): a plan that keeps only `limits.min_distance_m`
//! leaves the filter to fight it wherever drones are planned closer than that. So in such a
//! world the plan must keep `min_distance + k √2 σ`; a formation that is too dense gets the
//! scale factor that would fit it, and the plan check fails (exit code 3).

use super::file::Show;
use super::plan::Plan;
use super::safety::{Item, Report};

/// The closest the plan keeps: formations (holds) and transitions, m, with the scene and the
/// time.
pub fn plan_keeps(plan: &Plan) -> Option<(f64, &str, f64, [usize; 2])> {
    plan.scenes
        .iter()
        .flat_map(|s| {
            [
                (s.formation_spacing_m, s.name.as_str(), s.t_arrive, [0, 0]),
                (
                    s.capt.min_distance_m,
                    s.name.as_str(),
                    s.capt.at_s,
                    s.capt.pair,
                ),
            ]
        })
        .filter(|c| c.0.is_finite())
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// The distance the plan must keep in this world, m.
pub fn world_distance_m(show: &Show) -> f64 {
    show.limits.min_distance_m + show.world_allowance_m
}

/// The distance a transition between formations spaced `start_m` and `goal_m` is planned
/// to keep, m: the world's distance, but no more than the two formations themselves keep
/// (a transition out of a formation cannot keep more than its drones are apart, and
/// searching for it is wasted), and never less than `limits.min_distance_m`. A formation
/// too dense for the world fails the plan check on its own, with its scale factor.
pub fn transition_distance_m(show: &Show, start_m: f64, goal_m: f64) -> f64 {
    world_distance_m(show)
        .min(start_m)
        .min(goal_m)
        .max(show.limits.min_distance_m)
}

/// Adds the world's distance to the plan report `rep` when the world has a position error,
/// and returns what to do about each scene that is too dense for it.
pub fn check(show: &Show, plan: &Plan, rep: &mut Report) -> Vec<String> {
    if show.world_allowance_m <= 0.0 {
        return Vec::new();
    }
    let need = world_distance_m(show);
    let Some((keeps, scene, at, pair)) = plan_keeps(plan) else {
        return Vec::new();
    };
    let ok = keeps + 1e-9 >= need;
    rep.items.push(Item {
        name: "min distance in this world (m)".into(),
        limit: need,
        worst: keeps,
        drones: if pair == [0, 0] {
            vec![]
        } else {
            pair.to_vec()
        },
        time_s: at,
        ok,
        over_s: None,
        envelope: None,
    });
    let mut out: Vec<String> = plan
        .scenes
        .iter()
        .filter(|s| s.formation_spacing_m < need)
        .map(|s| {
            let what = if show.sim.land && s.name == "land" {
                "the takeoff grid: raise takeoff.spacing_m".to_string()
            } else {
                "the formation (its size key: width_m, radius_m, spacing_m)".to_string()
            };
            format!(
                "scene {:?}: its drones are {:.2} m apart, below the {need:.2} m this world needs (limits.min_distance_m {} + {:.2} m of position error): scale {what} by {:.3}, or fly with better positioning",
                s.name,
                s.formation_spacing_m,
                show.limits.min_distance_m,
                show.world_allowance_m,
                need / s.formation_spacing_m
            )
        })
        .collect();
    if !ok && out.is_empty() {
        // The formations keep the distance; the transition does not. A longer transition
        // changes nothing (the lines are the same), so the advice is what the planner's
        // note says stopped it.
        let note = plan
            .scenes
            .iter()
            .find(|s| s.name == scene)
            .and_then(|s| s.collision_free.as_deref())
            .unwrap_or("");
        let lever = if note.contains(super::plan::NO_SPREAD_FITS) {
            "no start delay separates its closest paths and no spread waypoint fits within the altitude limits: raise limits.ceiling_m (or lower the scenes) so that the spread fits"
        } else {
            "the planner could not keep it apart: space the two formations wider or place them apart"
        };
        out.push(format!(
            "the transition into scene {scene:?} brings drones to {keeps:.2} m at t = {at:.2} s, below the {need:.2} m this world needs (both formations keep it): {lever}, or fly with better positioning"
        ));
    }
    out
}
