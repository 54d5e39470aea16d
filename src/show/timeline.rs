//! An imported animation (`[timeline] csv`, `animation.rs`) as a plan, without planning:
//! its samples are the keyframes, straight lines at constant speed join them
//! ([`Profile::Linear`]), the colours blend along. The plan check then reads the same
//! limits off it — speeds on each line, accelerations at the joints, closest approaches
//! of the synchronised lines (exact: every drone moves on a line between two samples).

use super::animation::Animation;
use super::file::Show;
use super::plan::{capt_timed, Capt, Plan, PlannedScene};
use crate::reference::{profile::Profile, Segment};
use std::time::Instant;

/// The name the animation's one scene goes by.
pub const SCENE: &str = "imported animation";

/// The plan of `anim` for `show` (its limits judge it later, in `safety::check_plan`).
pub fn plan_of(show: &Show, anim: &Animation) -> Plan {
    let start = Instant::now();
    let n = anim.len();
    let d_min = show.limits.min_distance_m;
    let t = &anim.times;
    let mut segments = Vec::with_capacity(t.len());
    if t[0] > 0.0 {
        segments.push(Segment {
            t0: 0.0,
            t1: t[0],
            from: 0,
            to: 0,
            profile: Profile::Linear,
            ..Default::default()
        });
    }
    let key = |k: usize| &anim.positions[k * n..(k + 1) * n];
    let mut worst: Option<Capt> = None;
    let mut at_risk = Vec::new();
    let mut pairs_at_risk = 0;
    let mut spacing = f64::INFINITY;
    let t_apart = Instant::now();
    for k in 0..t.len() - 1 {
        segments.push(Segment {
            t0: t[k],
            t1: t[k + 1],
            from: k,
            to: k + 1,
            profile: Profile::Linear,
            ..Default::default()
        });
        let c = capt_timed(key(k), key(k + 1), d_min, t[k], t[k + 1], Profile::Linear);
        spacing = spacing.min(c.start_spacing_m).min(c.goal_spacing_m);
        pairs_at_risk += c.pairs_at_risk;
        at_risk.extend(c.at_risk.iter().copied());
        if worst
            .as_ref()
            .is_none_or(|w| c.min_distance_m < w.min_distance_m)
        {
            worst = Some(c);
        }
    }
    let closest_approach_s = t_apart.elapsed().as_secs_f64();
    at_risk.sort_by(|a, b| a.2.total_cmp(&b.2));
    at_risk.truncate(20);
    let mut capt =
        worst.unwrap_or_else(|| capt_timed(key(0), key(0), d_min, 0.0, 0.0, Profile::Linear));
    capt.at_risk = at_risk;
    capt.pairs_at_risk = pairs_at_risk;
    capt.guaranteed = pairs_at_risk == 0;
    let duration = *t.last().unwrap_or(&0.0);
    let scene = PlannedScene {
        name: SCENE.into(),
        t_start: 0.0,
        t_arrive: 0.0,
        t_end: duration,
        transition_s: 0.0,
        auto: false,
        required_s: 0.0,
        bound_by: ("nothing (imported)".into(), 0),
        assignment_cost_m2: 0.0,
        assignment_s: 0.0,
        closest_approach_s,
        assignment_rounds: 0,
        formation_spacing_m: spacing,
        capt,
        collision_free: Some(format!(
            "imported from {} ({} samples a drone, straight lines between them)",
            anim.source.display(),
            t.len()
        )),
        stagger: (1, 0.0),
        spread: [1.0, 1.0],
    };
    Plan {
        n,
        keyframes: anim.positions.clone(),
        colors: anim.colors.clone(),
        segments,
        levels: vec![0; t.len() * n],
        scenes: vec![scene],
        duration_s: duration,
        seconds: start.elapsed().as_secs_f64(),
        formation_s: 0.0,
        assignment_s: 0.0,
    }
}
