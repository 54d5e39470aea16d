//! Planning a show: every scene's formation built with exactly N points and checked for
//! spacing, drones assigned to it optimally (sum of squared distances), transitions timed
//! (quintic, the shortest that meets the limits, or as given and checked), and the CAPT
//! separation condition checked, with the pairs at risk named where it fails. Where CAPT
//! does not keep the drones apart (`[planning] collision_free`, default on), per-drone start
//! delays (`stagger.rs`) or spread waypoints (`spread.rs`) do, whichever adds less show time
//! (`[planning] method`).

use super::assign::assign;
use super::file::{Method, SceneLights, Show, Timing};
use super::formation::{build, Formation};
use super::spread::{bound_factors, horizontal_radius, lifted, smallest_factor, spread};
use super::stacked::kept;
use super::stagger::{closest_timed, path_pairs, stagger, Lines};
use crate::error::{Error, Result};
use crate::reference::profile::{Profile, SCurve};
use crate::reference::shapes::{self, Plane};
use crate::reference::{blend, Segment, QUINTIC_PEAK_ACCEL, QUINTIC_PEAK_SPEED};
use crate::spatial::closest_pair;
use crate::spatial::motion::{closest, MotionTree};
use glam::DVec3;
use serde::Serialize;
use std::time::Instant;

/// Seconds on the ground before the first transition and after landing.
pub const PRE_ROLL_S: f64 = 1.0;

/// The CAPT check of one transition (Turpin, Michael & Kumar 2014): with the optimal
/// assignment and synchronised straight lines, drones stay `d` apart when every start and
/// every goal are at least `√2 d` apart.
#[derive(Clone, Debug, Serialize)]
pub struct Capt {
    /// Smallest distance between start points, m.
    pub start_spacing_m: f64,
    /// Smallest distance between goal points, m.
    pub goal_spacing_m: f64,
    /// Whether the condition holds (so the transition is collision-free by the theorem).
    pub guaranteed: bool,
    /// Smallest distance between two drones during the transition (computed), m.
    pub min_distance_m: f64,
    /// Those two drones.
    pub pair: [usize; 2],
    /// When, s (show time).
    pub at_s: f64,
    /// Pairs closer than the limit during the transition: (drone, drone, distance m, time s),
    /// at most 20.
    pub at_risk: Vec<(usize, usize, f64, f64)>,
    /// How many pairs are closer than the limit.
    pub pairs_at_risk: usize,
}

/// One planned scene.
#[derive(Clone, Debug, Serialize)]
pub struct PlannedScene {
    /// Name.
    pub name: String,
    /// Transition start, s.
    pub t_start: f64,
    /// Arrival (transition end, hold start), s.
    pub t_arrive: f64,
    /// Hold end, s.
    pub t_end: f64,
    /// Transition duration, s.
    pub transition_s: f64,
    /// Whether it was `auto`.
    pub auto: bool,
    /// The shortest duration meeting the limits, s, and what bounds it.
    pub required_s: f64,
    /// `horizontal speed`, `climb`, `descent` or `acceleration`, and the drone.
    pub bound_by: (String, usize),
    /// Sum of squared travel distances of the optimal assignment, m².
    pub assignment_cost_m2: f64,
    /// Assignment wall time, s.
    pub assignment_s: f64,
    /// Closest-approach checks of the transition (CAPT, and the collision-free planner's
    /// checks when it ran), wall time, s.
    pub closest_approach_s: f64,
    /// Pricing rounds of the assignment's optimality proof.
    pub assignment_rounds: usize,
    /// Smallest distance within the formation, m (with `limits.min_vertical_m`, the kept
    /// volume's: z scaled by `min_distance_m / min_vertical_m`, `stacked::kept`; so is the
    /// CAPT check's).
    pub formation_spacing_m: f64,
    /// The CAPT check of the synchronised transition, or (staggered) the closest approach
    /// of the planned curves.
    pub capt: Capt,
    /// How the collision-free planner changed the transition (`None`: not needed or off).
    pub collision_free: Option<String>,
    /// Start-delay levels used (1: synchronised) and the delay between them, s.
    pub stagger: (usize, f64),
    /// Spread factors of the waypoints through which the transition passes: the start's and
    /// the goal's (1: none; `spread.rs`).
    pub spread: [f64; 2],
}

/// A planned show: keyframes (0 = the takeoff grid), colours, segments.
#[derive(Clone, Debug)]
pub struct Plan {
    /// Drones.
    pub n: usize,
    /// `keyframes[k n + i]`: drone `i` in keyframe `k`, m (absolute: the leader holds at 0).
    pub keyframes: Vec<DVec3>,
    /// `colors[k n + i]`: its light in keyframe `k` (linear RGB).
    pub colors: Vec<[f32; 3]>,
    /// The timeline.
    pub segments: Vec<Segment>,
    /// `levels[k n + i]`: drone `i`'s start-delay level on the segment into keyframe `k`.
    pub levels: Vec<u8>,
    /// The scenes (the landing is the last when the show lands).
    pub scenes: Vec<PlannedScene>,
    /// Show length, s.
    pub duration_s: f64,
    /// Planning wall time, s.
    pub seconds: f64,
    /// Of which building the formations (sampling, image and text sources, their spacing
    /// check), s.
    pub formation_s: f64,
    /// Of which the assignments (all transitions at once, on every core; each scene's
    /// `assignment_s` is its own), s.
    pub assignment_s: f64,
}

impl Plan {
    /// Keyframe `k`.
    pub fn keyframe(&self, k: usize) -> &[DVec3] {
        &self.keyframes[k * self.n..(k + 1) * self.n]
    }

    /// Drone `i`'s start-delay level on `seg`.
    pub fn level(&self, seg: &Segment, i: usize) -> usize {
        self.levels[seg.to * self.n + i] as usize
    }

    /// Drone `i`'s planned position and velocity (m, m/s) at `t` (s).
    pub fn motion(&self, i: usize, t: f64) -> (DVec3, DVec3) {
        let Some(seg) = crate::reference::segment_at(&self.segments, t) else {
            return (self.keyframes[i], DVec3::ZERO);
        };
        let [s, ds, ..] = crate::reference::blend_level(seg, t, self.level(seg, i));
        let a = self.keyframes[seg.from * self.n + i];
        let d = self.keyframes[seg.to * self.n + i] - a;
        (a + s * d, ds * d)
    }

    /// The times at which drone `i`'s motion may change its nature: every segment's start
    /// and end and its own start-delayed motion window in it, s, sorted.
    pub fn knots(&self, i: usize) -> Vec<f64> {
        let mut t = vec![0.0, self.duration_s];
        for seg in &self.segments {
            let m = seg.level(self.level(seg, i));
            t.extend([seg.t0, seg.t1, m.t0, m.t1]);
        }
        t.retain(|x| (0.0..=self.duration_s).contains(x));
        t.sort_by(f64::total_cmp);
        t.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        t
    }

    /// Drone `i`'s planned position and time scaling `s` at `t` (s).
    pub fn position(&self, i: usize, t: f64) -> (DVec3, f64) {
        match crate::reference::segment_at(&self.segments, t) {
            Some(seg) => self.position_on(seg, i, t),
            None => (self.keyframes[i], 0.0),
        }
    }

    /// [`Plan::position`] on `seg`, the segment `t` falls in.
    pub fn position_on(&self, seg: &Segment, i: usize, t: f64) -> (DVec3, f64) {
        let s = crate::reference::blend_level(seg, t, self.level(seg, i))[0];
        let a = self.keyframes[seg.from * self.n + i];
        (a + s * (self.keyframes[seg.to * self.n + i] - a), s)
    }
}

/// The takeoff grid on the ground.
pub fn takeoff_grid(show: &Show) -> Vec<DVec3> {
    shapes::grid(show.drones, show.takeoff.spacing_m, Plane::Horizontal)
        .into_iter()
        .map(|p| p + show.takeoff.center)
        .collect()
}

/// Fraction of the speed, acceleration and jerk limits an S-curve plans to.
pub const SCURVE_HEADROOM: f64 = 0.9;

/// The shortest duration for moving `a` → `b` within the limits, s, its bound and drone,
/// and the time scaling: a quintic, or (`show.scurve`) the fastest S-curve, whose limits in
/// units of `s` are the physical ones divided by the largest displacement they bind.
/// In wind, the duration is then stretched (5 % at a time, at most 40 times) until no drone
/// needs more tilt than its drone has (`wind_fit.rs`).
fn required(show: &Show, a: &[DVec3], b: &[DVec3]) -> (f64, String, usize, Profile) {
    let (mut t, mut what, mut who, profile) = required_by_limits(show, a, b);
    let Some(w) = show.wind_plan else {
        return (t, what, who, profile);
    };
    for _ in 0..40 {
        let seg = Segment {
            t0: 0.0,
            t1: t,
            from: 0,
            to: 1,
            profile,
            ..Default::default()
        };
        let (tilt, i) = super::wind_fit::transition_tilt(&w, a, b, &seg);
        if tilt <= w.tilt_max_deg {
            break;
        }
        t *= 1.05;
        what = "tilt in this wind".into();
        who = i;
    }
    (t, what, who, profile)
}

/// [`required`] in still air: the limits alone.
fn required_by_limits(show: &Show, a: &[DVec3], b: &[DVec3]) -> (f64, String, usize, Profile) {
    let l = &show.limits;
    let mut best = (0.0, "nothing".to_string(), 0);
    // S-curve limits on the speed, acceleration and jerk of s, and who binds them.
    let (mut v_s, mut a_s, mut j_s) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let mut v_who = ("horizontal speed", 0usize);
    let mut a_who = 0usize;
    for (i, (p, q)) in a.iter().zip(b).enumerate() {
        let d = *q - *p;
        let dh = (d.x * d.x + d.y * d.y).sqrt();
        let vz = if d.z > 0.0 { l.v_up } else { l.v_down };
        let vz_what = if d.z > 0.0 {
            "climb rate"
        } else {
            "descent rate"
        };
        // In wind, the ground speed this drone holds along its move (wind_fit.rs).
        // (The wind at the move's higher end: with a profile, where it blows hardest.)
        let (v_h, v_h_what) = match show.wind_plan.map(|w| w.speed_along(d, p.z.max(q.z))) {
            Some(s) if s < l.v_max_h => (s.max(0.1), "horizontal speed in this wind"),
            _ => (l.v_max_h, "horizontal speed"),
        };
        let cands = [
            (QUINTIC_PEAK_SPEED * dh / v_h, v_h_what),
            (QUINTIC_PEAK_SPEED * d.z.abs() / vz, vz_what),
            (
                (QUINTIC_PEAK_ACCEL * d.length() / l.a_max).sqrt(),
                "acceleration",
            ),
        ];
        for (t, what) in cands {
            if t > best.0 {
                best = (t, what.to_string(), i);
            }
        }
        if dh > 0.0 && v_h / dh < v_s {
            v_s = v_h / dh;
            v_who = (v_h_what, i);
        }
        if d.z != 0.0 && vz / d.z.abs() < v_s {
            v_s = vz / d.z.abs();
            v_who = (vz_what, i);
        }
        let dl = d.length();
        if dl > 0.0 && l.a_max / dl < a_s {
            a_s = l.a_max / dl;
            a_who = i;
            j_s = show.planning.jerk_mps3 / dl;
        }
    }
    if show.planning.profile != super::file::Profile::Scurve || !v_s.is_finite() {
        return (best.0, best.1, best.2, Profile::Quintic);
    }
    // Cruising exactly at a limit leaves the tracking controller no headroom (the
    // autopilot's own clamp stops it catching up: measured 0.25 m of lag on the demo's
    // landing at 2 m/s), so the S-curve plans at SCURVE_HEADROOM of each limit.
    let h = SCURVE_HEADROOM;
    let c = SCurve::fastest(h * v_s, h * a_s, h * j_s);
    // What binds: the cruise when it is reached at the limit, else the acceleration.
    let (what, who) = if (c.v - h * v_s).abs() <= 1e-9 * v_s {
        (v_who.0.to_string(), v_who.1)
    } else {
        ("acceleration and jerk".to_string(), a_who)
    };
    (c.duration(), what, who, Profile::SCurve(c))
}

/// Whether the synchronised straight lines `a` → `b` keep every pair at least `d` apart
/// (exact; stops at the first pair that comes closer).
pub fn sync_safe(a: &[DVec3], b: &[DVec3], d: f64) -> bool {
    let mut safe = true;
    MotionTree::new(a, b).pairs_within(d, |_, _, _, _| {
        safe = false;
        false
    });
    safe
}

/// The CAPT check of the synchronised straight-line transition `a` → `b` over `[t0, t1]`
/// with the quintic time scaling.
pub fn capt(a: &[DVec3], b: &[DVec3], d_min: f64, t0: f64, t1: f64) -> Capt {
    capt_timed(a, b, d_min, t0, t1, Profile::Quintic)
}

/// [`capt`] with the time scaling `profile`.
pub fn capt_timed(
    a: &[DVec3],
    b: &[DVec3],
    d_min: f64,
    t0: f64,
    t1: f64,
    profile: Profile,
) -> Capt {
    let start = closest_pair(a, None).map_or(f64::INFINITY, |m| m.0);
    let goal = closest_pair(b, None).map_or(f64::INFINITY, |m| m.0);
    // Every pair within 2 d_min at its closest approach, in closed form: the minimum below
    // that is exact, and the pairs at risk are all the pairs below d_min.
    let mut cand = Vec::new();
    MotionTree::new(a, b).pairs_within(2.0 * d_min, |i, j, d, s| {
        cand.push((i, j, d, s));
        true
    });
    cand.sort_unstable_by_key(|x| (x.0, x.1));
    let seg = Segment {
        t0,
        t1,
        from: 0,
        to: 1,
        profile,
        ..Default::default()
    };
    let time = |s: f64| {
        // Invert the time scaling by bisection (monotone on [t0, t1]).
        let (mut lo, mut hi) = (t0, t1);
        for _ in 0..60 {
            let m: f64 = 0.5 * (lo + hi);
            if blend(&seg, m)[0] < s {
                lo = m;
            } else {
                hi = m;
            }
        }
        0.5 * (lo + hi)
    };
    let mut best = (f64::INFINITY, [0usize, 0usize], t0);
    let mut risk = Vec::new();
    for &(i, j, d, s) in &cand {
        if d < best.0 {
            best = (d, [i, j], time(s));
        }
        if d < d_min {
            risk.push((i, j, d, time(s)));
        }
    }
    if cand.is_empty() {
        best.0 = start.min(goal);
    }
    risk.sort_by(|x, y| x.2.total_cmp(&y.2));
    let pairs_at_risk = risk.len();
    risk.truncate(20);
    Capt {
        start_spacing_m: start,
        goal_spacing_m: goal,
        guaranteed: start.min(goal) >= std::f64::consts::SQRT_2 * d_min,
        min_distance_m: best.0,
        pair: best.1,
        at_s: best.2,
        at_risk: risk,
        pairs_at_risk,
    }
}

/// Start delays for a transition whose synchronised lines break `d_min` (`sync`): on
/// success `seg` becomes staggered and the check is the planned curves' exact closest
/// approach. Returns the check, the note and each drone's level, or why no delay works.
fn start_delays(
    a: &[DVec3],
    b: &[DVec3],
    seg: &mut Segment,
    d_min: f64,
    sync: &Capt,
) -> std::result::Result<(Capt, String, Vec<u8>), String> {
    let lines = Lines::new(a, b);
    // Pairs whose paths come within 1.5 d_min: the report's minimum is exact below that.
    let near = path_pairs(&lines, 1.5 * d_min);
    let risky: Vec<(usize, usize)> = near
        .iter()
        .copied()
        .filter(|&(i, j)| {
            super::stagger::segment_distance(a[i], lines.d[i], a[j], lines.d[j]) < d_min
        })
        .collect();
    let mut drones: Vec<usize> = risky
        .iter()
        .filter(|&&(i, j)| closest(a[i] - a[j], lines.d[i] - lines.d[j]).0 < d_min)
        .flat_map(|&(i, j)| [i, j])
        .collect();
    drones.sort_unstable();
    drones.dedup();
    match stagger(&lines, seg, &risky, &drones, d_min) {
        Ok(st) => {
            let extra = (st.used - 1) as f64 * st.delay_s;
            seg.t1 += extra;
            seg.stagger_s = st.delay_s;
            seg.levels = st.used;
            let lv = |i: usize| st.levels[i] as usize;
            let mut best = (f64::INFINITY, [0, 0], seg.t0);
            if lv(sync.pair[0]) == lv(sync.pair[1]) {
                let dt = st.delay_s * lv(sync.pair[0]) as f64;
                best = (sync.min_distance_m, sync.pair, sync.at_s + dt);
            }
            let mut risk = Vec::new();
            for &(i, j) in &near {
                let (d, t) = closest_timed(&lines, seg, (i, lv(i)), (j, lv(j)), None);
                if d < best.0 {
                    best = (d, [i, j], t);
                }
                if d < d_min {
                    risk.push((i, j, d, t));
                }
            }
            let moved = st.levels.iter().filter(|&&l| l > 0).count();
            let note = format!(
                "{moved} drones start late, {} levels {:.1} s apart (+{extra:.1} s)",
                st.used, st.delay_s
            );
            let pairs_at_risk = risk.len();
            risk.truncate(20);
            let capt = Capt {
                min_distance_m: best.0,
                pair: best.1,
                at_s: best.2,
                at_risk: risk,
                pairs_at_risk,
                ..sync.clone()
            };
            Ok((capt, note, st.levels))
        }
        Err(e) => Err(match e.pairs.first() {
            Some(&(i, j)) => format!(
                "no start delay of up to {} levels separates drones {i} and {j}: their straight paths pass {:.2} m apart",
                crate::reference::STAGGER_LEVELS,
                super::stagger::segment_distance(a[i], lines.d[i], a[j], lines.d[j]),
            ),
            None => "no staggering found".into(),
        }),
    }
}

/// One leg of a transition: the keyframe it reaches and the lights there, its timing (`from`
/// and `to` set when it joins the timeline), and each drone's start-delay level.
struct Leg {
    to: Vec<DVec3>,
    colors: Vec<[f32; 3]>,
    seg: Segment,
    levels: Vec<u8>,
}

impl Leg {
    /// The synchronised move to `to` over `[t0, t0 + dur]` with the time scaling `profile`.
    fn moving(to: &[DVec3], colors: &[[f32; 3]], t0: f64, dur: f64, profile: Profile) -> Self {
        Leg {
            to: to.to_vec(),
            colors: colors.to_vec(),
            seg: Segment {
                t0,
                t1: t0 + dur,
                from: 0,
                to: 1, // a moving leg (from ≠ to); the timeline renumbers it
                profile,
                ..Default::default()
            },
            levels: vec![0; to.len()],
        }
    }
}

/// When the last of `legs` arrives, s.
fn arrival(legs: &[Leg]) -> f64 {
    legs.last().map_or(f64::NEG_INFINITY, |l| l.seg.t1)
}

/// The synchronised leg `a` → `b` from `t0`, its duration the shortest within the limits
/// times `slow` (≥ 1: a given `transition_s` slows every leg alike), rounded up to 0.1 s.
fn leg(show: &Show, a: &[DVec3], b: &[DVec3], colors: &[[f32; 3]], t0: f64, slow: f64) -> Leg {
    let (req, _, _, profile) = required(show, a, b);
    let dur = ((req * slow * 10.0 - 1e-9).ceil() / 10.0).max(0.1);
    Leg::moving(b, colors, t0, dur, profile)
}

/// The transition `a` → `b` through spread waypoints (`spread.rs`): of the choices of side
/// (start, goal, both) that pass the exact check, the shortest. A side on the ground (`ground`:
/// the takeoff grid) spreads in its plane and lifts by what it can climb (or descend) in the
/// time it spreads at full horizontal speed, at most to the other side's lowest point.
/// Returns its legs, their joint check, the factors `(start, goal)`, or `None` when no spread
/// fits within the limits.
#[allow(clippy::too_many_arguments)]
fn spread_legs(
    show: &Show,
    (a, ca): (&[DVec3], &[[f32; 3]]),
    (b, cb): (&[DVec3], &[[f32; 3]]),
    t0: f64,
    slow: f64,
    ground: (bool, bool),
    sync: &Capt,
) -> Option<(Vec<Leg>, Capt, (f64, f64))> {
    let (p, q) = (sync.start_spacing_m, sync.goal_spacing_m);
    let (d, l) = (
        super::world_fit::transition_distance_m(show, p, q),
        &show.limits,
    );
    let mut best: Option<(Vec<Leg>, Capt, (f64, f64))> = None;
    for (s_start, s_goal) in [(false, true), (true, false), (true, true)] {
        // The bound with 1 % to spare: at the bound itself the worst pair sits exactly at d.
        let Some((fa, fb)) = bound_factors(p, q, 1.01 * d, s_start, s_goal) else {
            continue;
        };
        let factors = |x: f64| (if s_start { x } else { 1.0 }, if s_goal { x } else { 1.0 });
        // A ground side's copy: spread and lifted towards the other side's copy.
        let on_ground = |g: &[DVec3], x: f64, other: &[DVec3], v_z: f64| {
            let floor = other.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
            let climb = v_z * (x - 1.0) * horizontal_radius(g) / l.v_max_h;
            let base = g.first().map_or(0.0, |p| p.z);
            lifted(g, x, climb.min(floor - base).max(0.0))
        };
        let copies = |x: f64| {
            let (xa, xb) = factors(x);
            Some(match ground {
                (true, _) => {
                    let wb = spread(b, xb, l.floor_m, l.ceiling_m)?;
                    (on_ground(a, xa, &wb, l.v_up), wb)
                }
                (_, true) => {
                    let wa = spread(a, xa, l.floor_m, l.ceiling_m)?;
                    (wa.clone(), on_ground(b, xb, &wa, l.v_down))
                }
                _ => (
                    spread(a, xa, l.floor_m, l.ceiling_m)?,
                    spread(b, xb, l.floor_m, l.ceiling_m)?,
                ),
            })
        };
        let safe = |x: f64| {
            copies(x).is_some_and(|(wa, wb)| sync_safe(&kept(show, &wa), &kept(show, &wb), d))
        };
        let Some(x) = smallest_factor(fa.max(fb), safe) else {
            continue;
        };
        let (wa, wb) = copies(x)?;
        let mut legs = Vec::new();
        let mut t = t0;
        let mut from = a;
        for (to, c) in [(&wa, ca), (&wb, cb), (&b.to_vec(), cb)] {
            if to.as_slice() != from {
                legs.push(leg(show, from, to, c, t, slow));
                t = arrival(&legs);
                from = to;
            }
        }
        // The joint check: every leg's exact closest approach (synchronised lines).
        let mut joint: Option<Capt> = None;
        let mut from = a;
        for lg in &legs {
            let (k0, k1) = (kept(show, from), kept(show, &lg.to));
            let c = capt_timed(&k0, &k1, d, lg.seg.t0, lg.seg.t1, lg.seg.profile);
            joint = Some(match joint {
                Some(j) if j.min_distance_m <= c.min_distance_m => j,
                _ => c,
            });
            from = &lg.to;
        }
        let joint = Capt {
            start_spacing_m: p,
            goal_spacing_m: q,
            guaranteed: false,
            ..joint?
        };
        if joint.pairs_at_risk > 0 {
            continue;
        }
        if best.as_ref().is_none_or(|(bl, _, _)| arrival(bl) > t) {
            best = Some((legs, joint, factors(x)));
        }
    }
    best
}

/// What [`keep_apart`] planned.
struct KeptApart {
    /// The legs of the transition.
    legs: Vec<Leg>,
    /// Their check.
    capt: Capt,
    /// What was done and what the other way would have cost (None: nothing was needed).
    note: Option<String>,
    /// The spread factors of the start and the goal (1: not spread).
    spread: [f64; 2],
}

/// The words of a transition's note when no spread waypoint fits (`world_fit.rs` reads
/// them to say what to change).
pub const NO_SPREAD_FITS: &str = "no spread waypoint fits within the altitude limits";

/// A transition whose synchronised lines `direct` (from `a`, checked by `sync`) break the
/// minimum distance: start delays and spread waypoints (`slow` and `ground` as for
/// [`spread_legs`]) as `[planning] method` allows, and the one that adds less show time; the
/// note says which, and what the other would have cost or why it failed.
fn keep_apart(
    show: &Show,
    (a, ca): (&[DVec3], &[[f32; 3]]),
    direct: Leg,
    sync: Capt,
    slow: f64,
    ground: (bool, bool),
) -> KeptApart {
    let d_min =
        super::world_fit::transition_distance_m(show, sync.start_spacing_m, sync.goal_spacing_m);
    let (t, dur) = (direct.seg.t0, direct.seg.t1 - direct.seg.t0);
    let mut delayed = direct.seg;
    let delays = if show.planning.method == Method::Spread {
        Err("start delays not tried ([planning] method = \"spread\")".to_string())
    } else {
        start_delays(
            &kept(show, a),
            &kept(show, &direct.to),
            &mut delayed,
            d_min,
            &sync,
        )
    };
    let spread = (show.planning.method != Method::StartDelays)
        .then(|| {
            spread_legs(
                show,
                (a, ca),
                (&direct.to, &direct.colors),
                t,
                slow,
                ground,
                &sync,
            )
        })
        .flatten();
    let head = format!(
        "{} pairs closer than {d_min:.2} m when synchronised: ",
        sync.pairs_at_risk
    );
    let spread_end = spread
        .as_ref()
        .map_or(f64::INFINITY, |(l, _, _)| arrival(l));
    match (delays, spread) {
        (Ok((c, why, lv)), sp) if spread_end >= delayed.t1 => {
            let alt = sp.map_or(String::new(), |(legs, _, _)| {
                format!(
                    "; spread waypoints would add {:.1} s",
                    arrival(&legs) - t - dur
                )
            });
            let leg = Leg {
                seg: delayed,
                levels: lv,
                ..direct
            };
            KeptApart {
                legs: vec![leg],
                capt: c,
                note: Some(head + &why + &alt),
                spread: [1.0, 1.0],
            }
        }
        (delays, Some((legs, c, (fa, fb)))) => {
            let side = |f: f64, on_ground: bool, what: &str| {
                if on_ground {
                    format!("the takeoff grid spread ×{f:.3} aloft")
                } else {
                    format!("the {what} spread ×{f:.3}")
                }
            };
            let which = match (fa > 1.0, fb > 1.0) {
                (true, true) => format!(
                    "{} and {}",
                    side(fa, ground.0, "start"),
                    side(fb, ground.1, "goal")
                ),
                (true, false) => side(fa, ground.0, "start"),
                _ => side(fb, ground.1, "goal"),
            };
            let alt = match delays {
                Ok(_) => format!("start delays would add {:.1} s", delayed.t1 - t - dur),
                Err(why) => why,
            };
            let note = format!(
                "{head}through {which} (+{:.1} s; {alt})",
                arrival(&legs) - t - dur
            );
            KeptApart {
                legs,
                capt: c,
                note: Some(note),
                spread: [fa, fb],
            }
        }
        (Err(why), _) => {
            let no_spread = if show.planning.method == Method::StartDelays {
                "spread waypoints not tried ([planning] method = \"start_delays\")"
            } else {
                NO_SPREAD_FITS
            };
            let note =
                format!("{head}{why}; {no_spread}; change the formations or their placement");
            KeptApart {
                legs: vec![direct],
                capt: sync,
                note: Some(note),
                spread: [1.0, 1.0],
            }
        }
        (Ok(_), None) => unreachable!("start delays are taken when no spread fits"),
    }
}

fn scene_colors(lights: &SceneLights, f: &Formation) -> Vec<[f32; 3]> {
    match lights {
        SceneLights::Constant(c) => vec![[c.x, c.y, c.z]; f.points.len()],
        SceneLights::Gradient { from, to, axis } => {
            let v: Vec<f64> = f.points.iter().map(|p| p[*axis]).collect();
            let (lo, hi) = v
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(*x), b.max(*x))
                });
            v.iter()
                .map(|x| {
                    let t = if hi > lo {
                        ((x - lo) / (hi - lo)) as f32
                    } else {
                        0.0
                    };
                    let c = from.lerp(*to, t);
                    [c.x, c.y, c.z]
                })
                .collect()
        }
        SceneLights::Source => f
            .colors
            .clone()
            .unwrap_or_else(|| vec![[1.0, 0.85, 0.6]; f.points.len()]),
    }
}

/// One step of the timeline before timing: name, formation, colours, timing, hold (s),
/// line and key of its timing (for messages).
/// One transition the planner makes, in show order: to a scene's formation, or the landing.
struct Step {
    /// The scene's name (`land` for the landing).
    name: String,
    /// The formation it reaches.
    formation: Formation,
    /// Each formation point's colour.
    colors: Vec<[f32; 3]>,
    /// Its timing (`auto` or seconds).
    timing: Timing,
    /// The hold after it, s.
    hold_s: f64,
    /// The line of its `transition_s` (0: none), and that key, for errors.
    line: usize,
    key: String,
}

/// Plans `show`. Errors name the scene (file, line, key) and what to change.
pub fn plan(show: &Show) -> Result<Plan> {
    if let Some(a) = &show.animation {
        return Ok(super::timeline::plan_of(show, a));
    }
    let start = Instant::now();
    let n = show.drones;
    let d_min = show.limits.min_distance_m;
    let fail = |line: usize, key: String, message: String| invalid_at(show, line, key, message);
    let grid = takeoff_grid(show);
    if let Some((d, i, j)) = closest_pair(&grid, None) {
        if d < d_min {
            return Err(fail(0, "takeoff.spacing_m".into(), format!("= {}: takeoff points {i} and {j} are {d:.3} m apart, below limits.min_distance_m = {d_min} m", show.takeoff.spacing_m)));
        }
    }
    let mut tl = Timeline {
        n,
        keyframes: grid.clone(),
        levels: vec![0u8; n],
        colors: Vec::new(),
        segments: Vec::new(),
    };
    let mut scenes = Vec::new();
    let mut t = PRE_ROLL_S;
    let mut current = grid.clone();
    let t_build = Instant::now();
    let steps = formation_steps(show, &grid)?;
    let formation_s = t_build.elapsed().as_secs_f64();
    let n_steps = steps.len();
    // Every transition's assignment at once, on every core: a transition starts from the
    // previous formation's points (whichever drone holds which), and the optimal assignment
    // of one point set onto another does not depend on how the drones are numbered.
    let t_assign = Instant::now();
    let assigned = crate::par::map(n_steps, |k| {
        let from = if k == 0 {
            &grid
        } else {
            &steps[k - 1].formation.points
        };
        // In the kept volume's coordinates: an assignment optimal there is CAPT's, whose
        // synchronised lines keep the ellipsoid as they keep a sphere.
        assign(&kept(show, from), &kept(show, &steps[k].formation.points))
    });
    let assignment_s = t_assign.elapsed().as_secs_f64();
    // `at[i]`: the index of drone i's position among the current transition's start points.
    let mut at: Vec<usize> = (0..n).collect();
    let steps = steps.into_iter().zip(assigned);
    for (k, (step, a)) in steps.enumerate() {
        let Step {
            name,
            formation: f,
            colors: c,
            timing,
            hold_s: hold,
            line,
            key,
        } = step;
        let target: Vec<usize> = at.iter().map(|&p| a.target_of[p]).collect();
        let goal: Vec<DVec3> = target.iter().map(|&j| f.points[j]).collect();
        let col: Vec<[f32; 3]> = target.iter().map(|&j| c[j]).collect();
        at = target;
        if k == 0 {
            tl.colors.extend(col.iter().copied()); // on the ground, the first scene's colours
        }
        let (req, what, drone, profile) = required(show, &current, &goal);
        let (dur, auto) = duration(timing, req).map_err(|s| {
            fail(line, key, format!(
                "= {s} s is impossible for {name:?}: drone {drone} would exceed the {what} limit; it needs at least {req:.2} s (or \"auto\")"
            ))
        })?;
        let t_apart = Instant::now();
        // Transitions keep the world's distance (world_fit.rs); formations are checked
        // against it after planning, with the scale factor that would fit.
        // (In the kept volume's coordinates: `stacked::kept`.)
        let (kc, kg) = (kept(show, &current), kept(show, &goal));
        let spacing = |p: &[DVec3]| closest_pair(p, None).map_or(f64::INFINITY, |m| m.0);
        let goal_spacing = spacing(&kg);
        let d = super::world_fit::transition_distance_m(show, spacing(&kc), goal_spacing);
        let sync = capt_timed(&kc, &kg, d, t, t + dur, profile);
        let direct = Leg::moving(&goal, &col, t, dur, profile);
        let KeptApart {
            legs,
            capt,
            note,
            spread,
        } = if show.planning.collision_free && sync.pairs_at_risk > 0 {
            let ground = (k == 0, show.sim.land && k == n_steps - 1);
            let slow = if auto { 1.0 } else { dur / req.max(1e-9) };
            let start_colors = &tl.colors[tl.colors.len() - n..];
            keep_apart(show, (&current, start_colors), direct, sync, slow, ground)
        } else {
            KeptApart {
                legs: vec![direct],
                capt: sync,
                note: None,
                spread: [1.0, 1.0],
            }
        };
        let closest_approach_s = t_apart.elapsed().as_secs_f64();
        let stagger = (legs[0].seg.levels.max(1), legs[0].seg.stagger_s);
        let t_arrive = legs.last().map_or(t + dur, |l| l.seg.t1);
        tl.push_legs(legs);
        let dur = t_arrive - t;
        tl.push_hold(t + dur, t + dur + hold);
        scenes.push(PlannedScene {
            name,
            t_start: t,
            t_arrive: t + dur,
            t_end: t + dur + hold,
            transition_s: dur,
            auto,
            required_s: req,
            bound_by: (what, drone),
            assignment_cost_m2: a.cost_m2,
            assignment_s: a.seconds,
            closest_approach_s,
            assignment_rounds: a.rounds,
            formation_spacing_m: goal_spacing,
            capt,
            collision_free: note,
            stagger,
            spread,
        });
        t += dur + hold;
        current = goal;
    }
    Ok(Plan {
        n,
        keyframes: tl.keyframes,
        colors: tl.colors,
        segments: tl.segments,
        levels: tl.levels,
        scenes,
        duration_s: t + PRE_ROLL_S,
        seconds: start.elapsed().as_secs_f64(),
        formation_s,
        assignment_s,
    })
}

/// A transition's duration and whether it was `auto`: the shortest that meets the limits
/// (`required` s, rounded up to 0.1 s), or the seconds asked (refused, `Err` with them,
/// when below `required`).
fn duration(timing: Timing, required: f64) -> std::result::Result<(f64, bool), f64> {
    match timing {
        Timing::Auto => Ok((((required * 10.0 - 1e-9).ceil() / 10.0).max(0.1), true)),
        Timing::Seconds(s) if s + 1e-9 >= required => Ok((s, false)),
        Timing::Seconds(s) => Err(s),
    }
}

/// The plan's keyframes (`n` points each), levels, colours and segments as they grow.
struct Timeline {
    n: usize,
    keyframes: Vec<DVec3>,
    levels: Vec<u8>,
    colors: Vec<[f32; 3]>,
    segments: Vec<Segment>,
}

impl Timeline {
    /// A transition's legs, each from the last keyframe to the one it adds.
    fn push_legs(&mut self, legs: Vec<Leg>) {
        for mut lg in legs {
            let kf = self.keyframes.len() / self.n - 1;
            lg.seg.from = kf;
            lg.seg.to = kf + 1;
            self.segments.push(lg.seg);
            self.levels.extend(lg.levels);
            self.keyframes.extend(lg.to);
            self.colors.extend(lg.colors);
        }
    }

    /// A hold at the last keyframe from `t0` to `t1`, s.
    fn push_hold(&mut self, t0: f64, t1: f64) {
        let at = self.keyframes.len() / self.n - 1;
        self.segments.push(Segment {
            t0,
            t1,
            from: at,
            to: at,
            ..Default::default()
        });
    }
}

/// An error at `line` (0: none) of the show file, on `key`.
fn invalid_at(show: &Show, line: usize, key: String, message: String) -> Error {
    Error::invalid(show.path.clone(), (line > 0).then_some(line), key, message)
}

/// Each scene's formation (built on every core) checked against the minimum distance and
/// the kept volume, with its colours and timing, then the landing back onto `grid`.
fn formation_steps(show: &Show, grid: &[DVec3]) -> Result<Vec<Step>> {
    let (n, d_min) = (show.drones, show.limits.min_distance_m);
    let fail = |line: usize, key: String, message: String| invalid_at(show, line, key, message);
    let mut steps: Vec<Step> = Vec::new();
    // Each scene's formation and its spacing, on every core.
    let built = crate::par::map(show.scenes.len(), |k| {
        let sc = &show.scenes[k];
        build(&sc.source, n, &sc.placement).map(|f| {
            let spacing = closest_pair(&f.points, None);
            (f, spacing)
        })
    });
    for (k, (sc, b)) in show.scenes.iter().zip(built).enumerate() {
        let (f, spacing) = b.map_err(|m| fail(sc.line, format!("scene[{k}].formation"), m))?;
        if let Some((d, i, j)) = spacing {
            if d < d_min {
                return Err(fail(sc.line, format!("scene[{k}].formation"), format!(
                    "({} {:?}): points {i} and {j} of the formation are {d:.3} m apart, below limits.min_distance_m = {d_min} m: make it larger or use fewer drones",
                    sc.source.kind(), sc.name
                )));
            }
        }
        if let Some(v) = show.limits.min_vertical_m {
            // The ellipsoid d_min wide and v tall: a sphere where z is scaled by d_min / v.
            let tall = kept(show, &f.points);
            if let Some((d, i, j)) = closest_pair(&tall, None).filter(|s| s.0 < d_min) {
                let (a, b) = (f.points[i], f.points[j]);
                return Err(fail(sc.line, format!("scene[{k}].formation"), format!(
                    "({} {:?}): points {i} and {j} of the formation are {:.2} m apart in height and {:.2} m across, inside the {d_min} m wide, {v} m tall volume of limits.min_vertical_m (scaled distance {d:.3} m): spread its layers {v} m apart or stagger them {d_min} m sideways",
                    sc.source.kind(), sc.name, (a.z - b.z).abs(), a.truncate().distance(b.truncate())
                )));
            }
        }
        let c = scene_colors(&sc.lights, &f);
        steps.push(Step {
            name: sc.name.clone(),
            formation: f,
            colors: c,
            timing: sc.transition,
            hold_s: sc.hold_s,
            line: sc.transition_line,
            key: format!("scene[{k}].transition_s"),
        });
    }
    if show.sim.land {
        let last = steps.last().map(|s| s.colors.clone()).unwrap_or_default();
        let f = Formation {
            points: grid.to_vec(),
            colors: None,
        };
        steps.push(Step {
            name: "land".into(),
            formation: f,
            colors: last,
            timing: Timing::Auto,
            hold_s: 0.0,
            line: 0,
            key: "sim.land".into(),
        });
    }
    Ok(steps)
}
