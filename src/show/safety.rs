//! The safety report: minimum distance, horizontal speed, climb and descent rates,
//! acceleration, altitude ceiling and floor — each with its worst value, the drone(s) and
//! the time — on the planned trajectories and on the simulated flight. Spatial grid for
//! distances, never O(N²).

use super::file::Limits;
use super::plan::Plan;
use crate::reference::{QUINTIC_PEAK_ACCEL, QUINTIC_PEAK_SPEED};
use crate::spatial::min_separation;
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
    /// Whether every limit holds.
    pub fn ok(&self) -> bool {
        self.items.iter().all(|i| i.ok)
    }

    /// A text table.
    pub fn table(&self) -> String {
        let mut s = format!("safety ({}):\n", self.source);
        for i in &self.items {
            s += &format!(
                "  {:<4} {:<28} worst {:>9.3} (limit {:>7.2})  drone(s) {:?} at t = {:.2} s\n",
                if i.ok { "ok" } else { "FAIL" },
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

fn item(name: &str, limit: f64, worst: (f64, Vec<usize>, f64), ok: bool) -> Item {
    Item {
        name: name.into(),
        limit,
        worst: worst.0,
        drones: worst.1,
        time_s: worst.2,
        ok,
    }
}

/// The report on the planned trajectories (exact for quintic straight lines: peak speed
/// `15/8 D/T` at mid-transition, peak acceleration `10/√3 D/T²` at `τ = (3 ± √3)/6`,
/// altitude extremes at the keyframes, distances from the CAPT check and the holds).
pub fn check_plan(plan: &Plan, l: &Limits) -> Report {
    let n = plan.n;
    let mut dist = (f64::INFINITY, vec![], 0.0);
    let (mut vh, mut up, mut down, mut acc) = (
        (0.0, vec![], 0.0),
        (0.0, vec![], 0.0),
        (0.0, vec![], 0.0),
        (0.0, vec![], 0.0),
    );
    let (mut top, mut bottom) = (
        (f64::NEG_INFINITY, vec![], 0.0),
        (f64::INFINITY, vec![], 0.0),
    );
    // Closest approaches of the transitions.
    for c in plan.scenes.iter().map(|sc| &sc.capt) {
        if c.min_distance_m < dist.0 {
            dist = (c.min_distance_m, c.pair.to_vec(), c.at_s);
        }
    }
    let mut altitude = |k: usize, t: f64| {
        for (i, p) in plan.keyframe(k).iter().enumerate() {
            if p.z > top.0 {
                top = (p.z, vec![i], t);
            }
            if p.z < bottom.0 {
                bottom = (p.z, vec![i], t);
            }
        }
    };
    altitude(0, 0.0);
    for seg in &plan.segments {
        if seg.from == seg.to {
            // A hold: the formation's own spacing.
            if let Some((d, i, j)) = min_separation(plan.keyframe(seg.to)) {
                if d < dist.0 {
                    dist = (d, vec![i, j], seg.t0);
                }
            }
            continue;
        }
        altitude(seg.to, seg.t1);
        let (a, b) = (plan.keyframe(seg.from), plan.keyframe(seg.to));
        let t = seg.t1 - seg.t0;
        let mid = seg.t0 + 0.5 * t;
        let peak_a = seg.t0 + t * (3.0 - 3f64.sqrt()) / 6.0;
        for i in 0..n {
            let d = b[i] - a[i];
            let h = (d.x * d.x + d.y * d.y).sqrt() * QUINTIC_PEAK_SPEED / t;
            if h > vh.0 {
                vh = (h, vec![i], mid);
            }
            let z = d.z * QUINTIC_PEAK_SPEED / t;
            if z > up.0 {
                up = (z, vec![i], mid);
            }
            if -z > down.0 {
                down = (-z, vec![i], mid);
            }
            let ac = d.length() * QUINTIC_PEAK_ACCEL / (t * t);
            if ac > acc.0 {
                acc = (ac, vec![i], peak_a);
            }
        }
    }
    report("plan", l, dist, vh, up, down, acc, top, bottom)
}

type Worst = (f64, Vec<usize>, f64);

/// Resolution of the flight checks: 1 mm on distances and altitudes, 1 mm/s on speeds,
/// 1 mm/s² on accelerations — below it the simulated values are tracking noise (a landing
/// touches z = 0 within micrometres). The plan is checked to 1e-9.
pub const FLIGHT_RESOLUTION: f64 = 1e-3;

#[allow(clippy::too_many_arguments)]
fn report(
    source: &str,
    l: &Limits,
    dist: Worst,
    vh: Worst,
    up: Worst,
    down: Worst,
    acc: Worst,
    top: Worst,
    bottom: Worst,
) -> Report {
    let eps = if source == "flight" {
        FLIGHT_RESOLUTION
    } else {
        1e-9
    };
    Report {
        source: source.into(),
        items: vec![
            {
                let ok = dist.0 + eps >= l.min_distance_m;
                item("min distance (m)", l.min_distance_m, dist, ok)
            },
            {
                let ok = vh.0 <= l.v_max_h + eps;
                item("horizontal speed (m/s)", l.v_max_h, vh, ok)
            },
            {
                let ok = up.0 <= l.v_up + eps;
                item("climb rate (m/s)", l.v_up, up, ok)
            },
            {
                let ok = down.0 <= l.v_down + eps;
                item("descent rate (m/s)", l.v_down, down, ok)
            },
            {
                let ok = acc.0 <= l.a_max + eps;
                item("acceleration (m/s²)", l.a_max, acc, ok)
            },
            {
                let ok = top.0 <= l.ceiling_m + eps;
                item("altitude ceiling (m)", l.ceiling_m, top, ok)
            },
            {
                let ok = bottom.0 + eps >= l.floor_m;
                item("altitude floor (m)", l.floor_m, bottom, ok)
            },
        ],
    }
}

/// Streams the simulated flight's sampled positions into the same checks: speeds and
/// accelerations by first and second differences of samples `dt` apart (means over the
/// interval, so never above the true peak), distances by the spatial grid at each sample.
pub struct FlightMonitor {
    limits: Limits,
    prev: Vec<(f64, Vec<DVec3>)>,
    dist: Worst,
    vh: Worst,
    up: Worst,
    down: Worst,
    acc: Worst,
    top: Worst,
    bottom: Worst,
}

impl FlightMonitor {
    /// A monitor for `limits`.
    pub fn new(limits: Limits) -> Self {
        let z = || (0.0, vec![], 0.0);
        Self {
            limits,
            prev: Vec::new(),
            dist: (f64::INFINITY, vec![], 0.0),
            vh: z(),
            up: z(),
            down: z(),
            acc: z(),
            top: (f64::NEG_INFINITY, vec![], 0.0),
            bottom: (f64::INFINITY, vec![], 0.0),
        }
    }

    /// One sample at time `t` (s).
    pub fn sample(&mut self, t: f64, pos: &[DVec3]) {
        if let Some((d, i, j)) = min_separation(pos) {
            if d < self.dist.0 {
                self.dist = (d, vec![i, j], t);
            }
        }
        for (i, p) in pos.iter().enumerate() {
            if p.z > self.top.0 {
                self.top = (p.z, vec![i], t);
            }
            if p.z < self.bottom.0 {
                self.bottom = (p.z, vec![i], t);
            }
        }
        if let Some((t1, p1)) = self.prev.last() {
            let dt = t - t1;
            if dt > 0.0 {
                let tm = 0.5 * (t + t1);
                for (i, (a, b)) in p1.iter().zip(pos).enumerate() {
                    let v = (*b - *a) / dt;
                    let h = (v.x * v.x + v.y * v.y).sqrt();
                    if h > self.vh.0 {
                        self.vh = (h, vec![i], tm);
                    }
                    if v.z > self.up.0 {
                        self.up = (v.z, vec![i], tm);
                    }
                    if -v.z > self.down.0 {
                        self.down = (-v.z, vec![i], tm);
                    }
                }
                if self.prev.len() == 2 {
                    let (t0, p0) = &self.prev[0];
                    let h0 = t1 - t0;
                    for (i, ((a, b), c)) in p0.iter().zip(p1).zip(pos).enumerate() {
                        let acc = ((*c - *b) / dt - (*b - *a) / h0) / (0.5 * (dt + h0));
                        if acc.length() > self.acc.0 {
                            self.acc = (acc.length(), vec![i], *t1);
                        }
                    }
                }
            }
        }
        if self.prev.len() == 2 {
            self.prev.remove(0);
        }
        self.prev.push((t, pos.to_vec()));
    }

    /// The report so far.
    pub fn report(&self) -> Report {
        report(
            "flight",
            &self.limits,
            self.dist.clone(),
            self.vh.clone(),
            self.up.clone(),
            self.down.clone(),
            self.acc.clone(),
            self.top.clone(),
            self.bottom.clone(),
        )
    }
}
