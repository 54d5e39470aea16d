//! Drones above drones in the plan, sampled every [`SAMPLE_S`]: the time each drone spends in
//! another's rotor wake (with `[drones] downwash`: src/world/wake.rs, in the planned wind),
//! and the kept volume of `limits.min_vertical_m`, an ellipsoid `min_distance_m` wide and
//! `min_vertical_m` tall (drones `d` apart keep it when
//! `dx² + dy² + (dz · min_distance_m / min_vertical_m)² >= min_distance_m²`).
//!
//! An ellipsoid rather than a cylinder: its distance is smooth (a cylinder's has edges,
//! where the closest-approach search and a barrier have no gradient), and it is the volume
//! the Crazyswarm planners keep for downwash (Hönig et al. 2018, "Trajectory Planning for
//! Quadrotor Swarms", an ellipsoid of radii 0.12, 0.12, 0.3 m for Crazyflies).

use super::file::Show;
use super::plan::Plan;
use super::safety::{Item, Report};
use crate::control::cbf::{to_kept, CellGrid, Sensed};
use glam::DVec3;

/// `points` where the kept volume is a sphere (`limits.min_vertical_m`: z scaled by
/// `min_distance_m / min_vertical_m`; without it, `points` as they are). Straight lines stay
/// straight and a time scaling stays the same under it, so the planner's closest approaches,
/// start delays and spread checks on these points keep the ellipsoid; its timing (speeds,
/// climb, acceleration) is worked out on the points themselves.
pub fn kept<'a>(show: &Show, points: &'a [DVec3]) -> std::borrow::Cow<'a, [DVec3]> {
    match show.limits.min_vertical_m {
        None => std::borrow::Cow::Borrowed(points),
        Some(v) => {
            let s = show.limits.min_distance_m / v;
            std::borrow::Cow::Owned(points.iter().map(|&p| to_kept(p, s)).collect())
        }
    }
}

/// Sampling period of the checks, s.
pub const SAMPLE_S: f64 = 0.1;

/// Adds the checks `show` asks for to `rep`; returns their advice lines.
pub fn check(show: &Show, plan: &Plan, rep: &mut Report) -> Vec<String> {
    let wake = show.drone.wake;
    let tall = show.limits.min_vertical_m;
    if wake.is_none() && tall.is_none() || plan.n < 2 {
        return Vec::new();
    }
    let wind = show.wind_plan.map_or(DVec3::ZERO, |w| w.mean);
    let steps = (plan.duration_s / SAMPLE_S).ceil() as usize;
    let mut in_wake = vec![0.0f64; plan.n];
    let mut first_wake: Option<(f64, usize)> = None;
    // The ellipsoid's closest pair: (scaled distance, pair, t).
    let mut tallest = (f64::INFINITY, [0usize, 0], 0.0);
    let mut grid = CellGrid::default();
    let mut air = vec![Sensed::default(); plan.n];
    let mut scaled = vec![DVec3::ZERO; plan.n];
    let mut hint = None;
    for k in 0..=steps {
        let t = (k as f64 * SAMPLE_S).min(plan.duration_s);
        for (i, a) in air.iter_mut().enumerate() {
            let (p, v) = plan.motion(i, t);
            *a = crate::world::wake::source(p, v, wind);
        }
        if let Some(w) = &wake {
            grid.build(&air, w.cell);
            for (i, a) in air.iter().enumerate() {
                if a.p.z <= 0.0 {
                    continue;
                }
                if w.wake_at(i, a.p, &grid, |_| false) > 0.0 {
                    in_wake[i] += SAMPLE_S;
                    first_wake.get_or_insert((t, i));
                }
            }
        }
        if let Some(v) = tall {
            let s = show.limits.min_distance_m / v;
            for (q, a) in scaled.iter_mut().zip(&air) {
                *q = to_kept(a.p, s);
            }
            if let Some((d, i, j)) = crate::spatial::closest_pair(&scaled, hint) {
                hint = Some([i, j]);
                if d < tallest.0 {
                    tallest = (d, [i, j], t);
                }
            }
        }
    }
    let mut advice = Vec::new();
    if wake.is_some() {
        let (worst, drone) =
            in_wake.iter().enumerate().fold(
                (0.0f64, 0usize),
                |b, (i, &s)| if s > b.0 { (s, i) } else { b },
            );
        let total: f64 = in_wake.iter().sum();
        if worst > 0.0 {
            advice.push(format!(
                "{:.0} drone-seconds in another drone's rotor wake (the worst, drone {drone}, {worst:.1} s; the first at t = {:.1} s): spread the layers apart or stagger them sideways (limits.min_vertical_m keeps them apart)",
                total,
                first_wake.map_or(0.0, |f| f.0)
            ));
        }
        rep.items.push(Item {
            name: format!("time in another's wake (s; {total:.0} drone-s in all)"),
            limit: 0.0,
            worst,
            drones: vec![drone],
            time_s: first_wake.map_or(0.0, |f| f.0),
            ok: worst == 0.0,
            over_s: None,
            // Flagged, not failed: the flight with the wake says what it costs.
            envelope: Some(f64::INFINITY),
        });
    }
    if let Some(v) = tall {
        let d = show.limits.min_distance_m;
        rep.items.push(Item {
            name: format!("min distance, {v} m tall (m)"),
            limit: d,
            worst: tallest.0,
            drones: tallest.1.to_vec(),
            time_s: tallest.2,
            ok: tallest.0 + 1e-9 >= d,
            over_s: None,
            envelope: None,
        });
    }
    advice
}
