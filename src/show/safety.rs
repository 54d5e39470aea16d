//! The safety report: minimum distance, horizontal speed, climb and descent rates,
//! acceleration, altitude ceiling and floor — each with its worst value, the drone(s) and
//! the time — on the planned trajectories and on the simulated flight. Spatial grid for
//! distances, never O(N²).

use super::file::Limits;
use super::plan::Plan;
use super::rows::thousandths;
use crate::reference::profile::Profile;
use crate::spatial::closest_pair;
use glam::DVec3;
use serde::Serialize;

/// One limit checked.
#[derive(Clone, Debug, Serialize)]
pub struct Item {
    /// What is checked.
    pub name: String,
    /// The limit (its unit in `name`).
    pub limit: f64,
    /// The worst value found.
    pub worst: f64,
    /// The drone(s) concerned.
    pub drones: Vec<usize>,
    /// When, s.
    pub time_s: f64,
    /// Within the limit.
    pub ok: bool,
    /// Flight: show time during which some drone was over the limit, s (at the samples'
    /// resolution, every 0.1 s or finer); None on the plan.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub over_s: Option<f64>,
    /// Flight: the drone's own physical limit for this quantity (speeds and acceleration);
    /// a flight over the plan's limit but within it is `over`, not a failure.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub envelope: Option<f64>,
}

impl Item {
    /// Whether this item fails the verdict: over the limit and, where the drone has an
    /// envelope for it, over that too.
    pub fn fails(&self) -> bool {
        !self.ok && self.envelope.is_none_or(|e| self.worst > e)
    }

    /// `ok`, `over` (the plan's limit, within the drone's envelope) or `FAIL`.
    pub fn status(&self) -> &'static str {
        if self.ok {
            "ok"
        } else if self.fails() {
            "FAIL"
        } else {
            "over"
        }
    }
}

/// A report: every limit, on one source (`plan` or `flight`).
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// `plan` or `flight`.
    pub source: String,
    /// The checks.
    pub items: Vec<Item>,
}

impl Report {
    /// The item named `name` (one of [`item`]'s, or another check's).
    pub fn item(&self, name: &str) -> Option<&Item> {
        self.items.iter().find(|i| i.name == name)
    }

    /// Whether every limit holds.
    pub fn ok(&self) -> bool {
        self.items.iter().all(|i| i.ok)
    }

    /// Whether nothing fails the verdict (see [`Item::fails`]).
    pub fn passes(&self) -> bool {
        !self.items.iter().any(Item::fails)
    }

    /// A text table.
    pub fn table(&self) -> String {
        let mut s = format!("safety ({}):\n", self.source);
        for i in &self.items {
            let over = match (i.ok, i.over_s, i.envelope) {
                (false, Some(o), Some(e)) => {
                    format!(", over for {o:.1} s, drone's envelope {e:.2}")
                }
                (false, Some(o), None) => format!(", over for {o:.1} s"),
                _ => String::new(),
            };
            s += &format!(
                "  {:<4} {:<28} worst {:>9.3} (limit {:>7.2})  drone(s) {:?} at t = {:.2} s{over}\n",
                i.status(),
                i.name,
                i.worst,
                i.limit,
                i.drones,
                i.time_s
            );
        }
        s
    }
}

/// The names of the limit items every report (plan and flight) starts with, in this order.
pub mod item {
    /// The item `min distance (m)`.
    pub const MIN_DISTANCE: &str = "min distance (m)";
    /// The item `horizontal speed (m/s)`.
    pub const HORIZONTAL_SPEED: &str = "horizontal speed (m/s)";
    /// The item `climb rate (m/s)`.
    pub const CLIMB: &str = "climb rate (m/s)";
    /// The item `descent rate (m/s)`.
    pub const DESCENT: &str = "descent rate (m/s)";
    /// The item `acceleration (m/s²)`.
    pub const ACCELERATION: &str = "acceleration (m/s²)";
    /// The item `altitude ceiling (m)`.
    pub const CEILING: &str = "altitude ceiling (m)";
    /// The item `altitude floor (m)`.
    pub const FLOOR: &str = "altitude floor (m)";
    /// The motion and altitude limits (all but the distance).
    pub const MOTION: [&str; 6] = [
        HORIZONTAL_SPEED,
        CLIMB,
        DESCENT,
        ACCELERATION,
        CEILING,
        FLOOR,
    ];
}

/// A worst value, the drones that have it, and when.
#[derive(Clone, Debug)]
struct Worst {
    /// The value (in the limit's unit).
    value: f64,
    /// The drones.
    drones: Vec<usize>,
    /// When, s.
    time_s: f64,
}

impl Worst {
    /// `value` so far, no drone yet.
    fn start(value: f64) -> Self {
        Worst {
            value,
            drones: vec![],
            time_s: 0.0,
        }
    }

    /// Takes `value` of `drones` at `t` when it is above the one kept (a maximum).
    fn above(&mut self, value: f64, drones: &[usize], t: f64) {
        if value > self.value {
            self.set(value, drones, t);
        }
    }

    /// Takes `value` of `drones` at `t` when it is below the one kept (a minimum).
    fn below(&mut self, value: f64, drones: &[usize], t: f64) {
        if value < self.value {
            self.set(value, drones, t);
        }
    }

    fn set(&mut self, value: f64, drones: &[usize], t: f64) {
        *self = Worst {
            value,
            drones: drones.to_vec(),
            time_s: t,
        };
    }
}

/// Resolution of the flight checks: 1 mm on distances and altitudes, 1 mm/s on speeds,
/// 1 mm/s² on accelerations — below it the simulated values are tracking noise (a landing
/// touches z = 0 within micrometres). The plan is checked to 1e-9.
pub const FLIGHT_RESOLUTION: f64 = 1e-3;

/// The worst value of every limit seen so far, shared by the plan check and the flight.
#[derive(Clone, Debug)]
struct Worsts {
    dist: Worst,
    vh: Worst,
    up: Worst,
    down: Worst,
    acc: Worst,
    top: Worst,
    bottom: Worst,
}

impl Worsts {
    fn new() -> Self {
        Self {
            dist: Worst::start(f64::INFINITY),
            vh: Worst::start(0.0),
            up: Worst::start(0.0),
            down: Worst::start(0.0),
            acc: Worst::start(0.0),
            top: Worst::start(f64::NEG_INFINITY),
            bottom: Worst::start(f64::INFINITY),
        }
    }

    fn distance(&mut self, d: f64, pair: [usize; 2], t: f64) {
        self.dist.below(d, &pair, t);
    }

    /// Drone `i`'s velocity `v` (m/s) at `t`: horizontal speed, climb and descent.
    fn velocity(&mut self, i: usize, v: DVec3, t: f64) {
        let h = (v.x * v.x + v.y * v.y).sqrt();
        self.vh.above(h, &[i], t);
        self.up.above(v.z, &[i], t);
        self.down.above(-v.z, &[i], t);
    }

    fn accel(&mut self, i: usize, a: f64, t: f64) {
        self.acc.above(a, &[i], t);
    }

    fn altitudes(&mut self, pos: &[DVec3], t: f64) {
        for (i, p) in pos.iter().enumerate() {
            self.top.above(p.z, &[i], t);
            self.bottom.below(p.z, &[i], t);
        }
    }

    /// The report against `l`, within `eps` (the resolution of the source).
    fn report(&self, source: &str, l: &Limits, eps: f64) -> Report {
        let item = |name: &str, limit: f64, w: &Worst, ok: bool| Item {
            name: name.into(),
            limit,
            worst: w.value,
            drones: w.drones.clone(),
            time_s: w.time_s,
            ok,
            over_s: None,
            envelope: None,
        };
        Report {
            source: source.into(),
            items: vec![
                item(
                    item::MIN_DISTANCE,
                    l.min_distance_m,
                    &self.dist,
                    self.dist.value + eps >= l.min_distance_m,
                ),
                item(
                    item::HORIZONTAL_SPEED,
                    l.v_max_h,
                    &self.vh,
                    self.vh.value <= l.v_max_h + eps,
                ),
                item(item::CLIMB, l.v_up, &self.up, self.up.value <= l.v_up + eps),
                item(
                    item::DESCENT,
                    l.v_down,
                    &self.down,
                    self.down.value <= l.v_down + eps,
                ),
                item(
                    item::ACCELERATION,
                    l.a_max,
                    &self.acc,
                    self.acc.value <= l.a_max + eps,
                ),
                item(
                    item::CEILING,
                    l.ceiling_m,
                    &self.top,
                    self.top.value <= l.ceiling_m + eps,
                ),
                item(
                    item::FLOOR,
                    l.floor_m,
                    &self.bottom,
                    self.bottom.value + eps >= l.floor_m,
                ),
            ],
        }
    }
}

/// The report on the planned trajectories (exact for straight lines: the quintic's peak
/// speed `15/8 D/T` at mid-move, peak acceleration `10/√3 D/T²` at `τ = (3 ± √3)/6`, the
/// S-curve's cruise and acceleration; each drone's move delayed by its start-delay level;
/// altitude extremes at the keyframes; distances from the transitions' closest approaches
/// and the holds).
pub fn check_plan(plan: &Plan, l: &Limits) -> Report {
    let mut w = Worsts::new();
    for c in plan.scenes.iter().map(|sc| &sc.capt) {
        w.distance(c.min_distance_m, c.pair, c.at_s);
    }
    w.altitudes(plan.keyframe(0), 0.0);
    // Linear segments (an imported animation) change velocity at their joints: the
    // acceleration there is the change over the mean of the two durations. `joint` holds
    // each drone's velocity at the end of the previous segment (zero after a hold or a
    // scaling that ends at rest), `joint_dt` that segment's duration.
    let mut joint = vec![DVec3::ZERO; plan.n];
    let mut joint_dt = 0.0;
    let mut at_joints = |w: &mut Worsts, next: &dyn Fn(usize) -> DVec3, dt: f64, t: f64| {
        let span = 0.5 * (joint_dt + dt);
        for (i, v) in joint.iter_mut().enumerate() {
            let nv = next(i);
            if span > 0.0 && (*v != DVec3::ZERO || nv != DVec3::ZERO) {
                w.accel(i, (nv - *v).length() / span, t);
            }
            *v = nv;
        }
        joint_dt = dt;
    };
    for seg in &plan.segments {
        let linear = matches!(seg.profile, Profile::Linear) && seg.from != seg.to;
        if !linear {
            at_joints(&mut w, &|_| DVec3::ZERO, 0.0, seg.t0);
        }
        if seg.from == seg.to {
            // A hold: the formation's own spacing.
            if let Some((d, i, j)) = closest_pair(plan.keyframe(seg.to), None) {
                w.distance(d, [i, j], seg.t0);
            }
            continue;
        }
        w.altitudes(plan.keyframe(seg.to), seg.t1);
        let (a, b) = (plan.keyframe(seg.from), plan.keyframe(seg.to));
        // Peaks of s' (at mid-move for both scalings) and of s'' and when, per level.
        let (speed, accel) = seg.peaks();
        if linear {
            let dt = seg.t1 - seg.t0;
            at_joints(&mut w, &|i| (b[i] - a[i]) / dt, dt, seg.t0);
        }
        for (i, (p, q)) in a.iter().zip(b).enumerate() {
            let m = seg.level(plan.level(seg, i));
            let t = m.t1 - m.t0;
            let d = *q - *p;
            w.velocity(i, d * speed, m.t0 + 0.5 * t);
            let peak_a = match m.profile {
                Profile::Quintic => m.t0 + t * (3.0 - 3f64.sqrt()) / 6.0,
                Profile::SCurve(c) => m.t0 + c.peak_accel_time() / (c.duration() / t).min(1.0),
                Profile::Linear => continue,
            };
            w.accel(i, d.length() * accel, peak_a);
        }
    }
    at_joints(&mut w, &|_| DVec3::ZERO, 0.0, plan.duration_s);
    w.report("plan", l, 1e-9)
}

/// Streams the simulated flight's samples into the same checks: speeds and accelerations
/// read from the state at each sample (exact at that instant: the ground velocity, and the
/// held commands' acceleration plus the wind's), distances by the spatial grid. A show
/// samples at least every 0.1 s of show time (`fly.rs`).
pub struct FlightMonitor {
    limits: Limits,
    worst: Worsts,
    /// The drone's envelope: horizontal speed, climb, descent, acceleration.
    envelope: Option<[f64; 4]>,
    /// The drone's size: centres closer collide, m.
    size_m: Option<f64>,
    /// Show time over each limit of the report, in its order, s.
    over_s: [f64; 7],
    /// The previous sample's time, s.
    last_t: Option<f64>,
}

impl FlightMonitor {
    /// A monitor for `limits`.
    pub fn new(limits: Limits) -> Self {
        Self {
            limits,
            worst: Worsts::new(),
            envelope: None,
            size_m: None,
            over_s: [0.0; 7],
            last_t: None,
        }
    }

    /// A monitor for `limits` that tells exceedances within `drone`'s envelope (`over`)
    /// from those beyond it (`FAIL`).
    pub fn with_drone(limits: Limits, drone: &crate::model::Multirotor) -> Self {
        let e = &drone.envelope;
        Self {
            envelope: Some([e.v_max_h, e.v_up, e.v_down, e.a_max_h().hypot(e.a_max_up())]),
            size_m: Some(e.size_m),
            ..Self::new(limits)
        }
    }

    /// One sample of the flight (its extremes are over the drones still flying: a failed
    /// drone's fall is the failure's report, not a limit broken by the show).
    pub fn sample(&mut self, s: &crate::sim::Sample) {
        // Each sample stands for the time since the previous one.
        let span = s.t - self.last_t.unwrap_or(s.t);
        self.last_t = Some(s.t);
        let (l, e) = (&self.limits, &s.extremes);
        let eps = FLIGHT_RESOLUTION;
        let over = [
            s.closest.is_some_and(|c| c.0 + eps < l.min_distance_m),
            e.speed_h.value > l.v_max_h + eps,
            e.climb.value > l.v_up + eps,
            e.descent.value > l.v_down + eps,
            e.accel.value > l.a_max + eps,
            e.top.value > l.ceiling_m + eps,
            e.bottom.value + eps < l.floor_m,
        ];
        for (t, o) in self.over_s.iter_mut().zip(over) {
            if o {
                *t += span;
            }
        }
        let w = &mut self.worst;
        if let Some((d, i, j)) = s.closest {
            w.distance(d, [i, j], s.t);
        }
        let e = &s.extremes;
        for (worst, x) in [
            (&mut w.vh, e.speed_h),
            (&mut w.up, e.climb),
            (&mut w.down, e.descent),
            (&mut w.acc, e.accel),
            (&mut w.top, e.top),
        ] {
            if let Some(i) = x.drone {
                worst.above(x.value, &[i], s.t);
            }
        }
        if let Some(i) = e.bottom.drone {
            w.bottom.below(e.bottom.value, &[i], s.t);
        }
    }

    /// The report so far, with the run's `collisions` (from its metrics): a collision
    /// fails the flight; without one the item reports the closest sampled pair against
    /// the drone's size.
    pub fn report(&self, collisions: &[crate::sim::collide::CollisionEvent]) -> Report {
        let mut r = self.worst.report("flight", &self.limits, FLIGHT_RESOLUTION);
        for (k, item) in r.items.iter_mut().enumerate() {
            item.over_s = Some(self.over_s[k]);
            item.envelope = match (k, self.envelope) {
                (1..=4, Some(e)) => Some(e[k - 1]),
                _ => None,
            };
        }
        if let Some(size) = self.size_m {
            let d = &self.worst.dist;
            let (name, worst, drones, time_s, ok) = match collisions.first() {
                Some(c) => (
                    format!(
                        "collision (centres within drones.size_m; {} in the flight)",
                        collisions.len()
                    ),
                    c.distance_m,
                    c.drones.to_vec(),
                    c.time_s,
                    false,
                ),
                None => (
                    "collision (centres within drones.size_m)".into(),
                    d.value,
                    d.drones.clone(),
                    d.time_s,
                    d.value >= size || d.value.is_nan(),
                ),
            };
            let item = Item {
                name,
                limit: size,
                worst,
                drones,
                time_s,
                ok,
                over_s: None,
                envelope: None,
            };
            r.items.push(item);
        }
        r
    }
}

/// The flight's battery item: the least any drone lands with against the reserve, %.
pub fn battery_item(b: &crate::sim::battery::BatteryReport) -> Item {
    let landed = b.reserve_landings.len();
    Item {
        name: if landed == 0 {
            "battery at landing (% left, at least the reserve)".into()
        } else {
            format!(
                "battery at landing (% left, at least the reserve; {landed} drone(s) reached it and landed)"
            )
        },
        limit: b.reserve_pct,
        worst: b.lowest_left_pct,
        drones: vec![b.worst_drone],
        time_s: b.reserve_landings.first().map_or(0.0, |l| l.t_s),
        ok: b.lowest_left_pct >= b.reserve_pct && landed == 0,
        over_s: None,
        envelope: None,
    }
}

/// `Error::Safety` naming every broken limit of `reports`, or Ok.
pub fn verdict(reports: &[&Report]) -> crate::error::Result<()> {
    let broken: Vec<String> = reports
        .iter()
        .flat_map(|r| {
            r.items.iter().filter(|i| i.fails()).map(move |i| {
                let by = if i.drones.is_empty() {
                    String::new()
                } else {
                    format!(" by drone(s) {:?}", i.drones)
                };
                format!(
                    "{} {}: {:.3} (limit {}){by} at t = {:.2} s",
                    r.source,
                    i.name,
                    i.worst,
                    thousandths(i.limit),
                    i.time_s
                )
            })
        })
        .collect();
    if broken.is_empty() {
        Ok(())
    } else {
        Err(crate::error::Error::Safety(broken.join("; ")))
    }
}

/// The warning when the plan keeps its separation but the flight with the safety filter on
/// (scenario `sc`) does not: the filter pushed drones together.
pub fn filter_warning(
    sc: &crate::sim::Scenario,
    planned: &Report,
    flown: &Report,
) -> Option<String> {
    let (p, f) = (
        planned.item(item::MIN_DISTANCE)?,
        flown.item(item::MIN_DISTANCE)?,
    );
    (sc.filter.is_some() && f.fails() && p.ok).then(|| {
        format!(
            "the plan keeps {:.3} m but the flight with the safety filter came to {:.3} m: the filter pushed drones together (docs/theory.md, \"Staying apart\"); fly it with [safety] filter = \"none\" to compare",
            p.worst, f.worst
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn item(name: &str, limit: f64, worst: f64, drones: Vec<usize>) -> Item {
        Item {
            name: name.into(),
            limit,
            worst,
            drones,
            time_s: 82.4,
            ok: false,
            over_s: None,
            envelope: None,
        }
    }

    /// The verdict reads as the report's table does: limits to three decimals at most, and
    /// no empty list of drones where the worst is a formation's own spacing.
    #[test]
    fn the_verdict_names_limits_and_drones_as_a_user_reads_them() {
        let rep = Report {
            source: "plan".into(),
            items: vec![
                item("min distance (m)", 3.0, 2.999, vec![414, 436]),
                item(
                    "min distance in this world (m)",
                    3.0848528137423856,
                    3.072,
                    vec![],
                ),
                item("tilt in this wind (deg)", 45.0, 43.6, vec![1]),
            ],
        };
        let mut rep = rep;
        rep.items[2].ok = true;
        let Err(crate::error::Error::Safety(msg)) = verdict(&[&rep]) else {
            panic!("two limits are broken");
        };
        assert_eq!(
            msg,
            "plan min distance (m): 2.999 (limit 3) by drone(s) [414, 436] at t = 82.40 s; \
             plan min distance in this world (m): 3.072 (limit 3.085) at t = 82.40 s"
        );
        let text = |x: f64| thousandths(x).to_string();
        assert_eq!(
            (text(0.38), text(150.0), text(-0.0004)),
            ("0.38".into(), "150".into(), "0".into())
        );
    }
}
