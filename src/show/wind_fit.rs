//! The planner knows the wind. A show drone flies through the air, not over the ground: to
//! hold a ground velocity `v` in a mean wind `w` it needs the tilt whose horizontal thrust
//! carries the drag of its airspeed `|v - w|` (plus the plan's own acceleration). Upwind legs
//! at the show's planned ground speed can ask more airspeed than the drone has, and then it
//! falls behind its plan whatever its autopilot does.
//!
//! So in wind the planner caps each drone's ground speed along its move by what its drone
//! can hold there, stretches an automatic transition (by 5 % at a time) until no drone needs
//! more tilt than it has, and the plan check reports the tilt each planned trajectory needs:
//!
//! - usable airspeed `V = sqrt(CRUISE_SHARE a_h / k) - 2 sigma_u`: the airspeed at which the
//!   drag `k V²` takes `CRUISE_SHARE` of the horizontal thrust at the tilt limit
//!   (`a_h = g tan(tilt_max)`), less two standard deviations of the Dryden horizontal
//!   turbulence (a 2-sigma gust at cruise then still leaves the autopilot room);
//! - along a horizontal direction `d`, the fastest ground speed whose airspeed stays within
//!   `V`: `|s d - w_h| = V`, i.e. `s = d.w_h + sqrt((d.w_h)² - |w_h|² + V²)`;
//! - the tilt a trajectory needs: `T = a + g ez + k (|v - w| + 2 sigma_u)² (v - w)/|v - w|`,
//!   `tilt = atan(|T_h| / T_z)`, against `tilt_max`.
//!
//! With a wind profile (`wind.measured_at_m`), `w` is the mean wind at the height where it is
//! needed: at each sample of a trajectory for the tilt, and at the higher end of a move for its
//! speed cap (the wind only grows with height, so that end is the move's worst).

use super::file::Show;
use super::plan::Plan;
use super::safety::{Item, Report};
use crate::model::multirotor::Envelope;
use crate::world::wind::WindProfile;
use crate::world::GRAVITY;
use glam::DVec3;

/// Share of the horizontal thrust at the tilt limit that steady flight may use (our choice:
/// the rest, 2 m/s² at 45°, is the autopilot's to accelerate and to reject gusts).
pub const CRUISE_SHARE: f64 = 0.8;

/// Turbulence standard deviations a plan must ride through.
pub const GUST_SIGMAS: f64 = 2.0;

/// Altitude at which the planner takes the turbulence when `wind.altitude_m` is not set, m
/// (show altitudes: σ_u grows with height below 1000 ft).
pub const PLANNING_ALTITUDE_M: f64 = 100.0;

/// The wind a show is planned against, and the drone that flies in it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanWind {
    /// Mean wind, m/s (as measured at the profile's height, when there is one).
    pub mean: DVec3,
    /// Its growth with height (None: the same at every height).
    pub profile: Option<WindProfile>,
    /// Dryden horizontal turbulence sigma_u, m/s (0 without turbulence).
    pub sigma_u: f64,
    /// The drone's quadratic drag per unit mass, 1/m.
    pub k: f64,
    /// Its tilt limit, degrees.
    pub tilt_max_deg: f64,
    /// Its usable airspeed (see the module doc), m/s.
    pub airspeed_mps: f64,
}

impl PlanWind {
    /// The planning wind of a mean `mean` (with its `profile`) and turbulence `sigma_u` for
    /// drone `e`; None in calm air.
    pub fn new(
        mean: DVec3,
        profile: Option<WindProfile>,
        sigma_u: f64,
        e: &Envelope,
    ) -> Option<Self> {
        if mean == DVec3::ZERO && sigma_u == 0.0 {
            return None;
        }
        let k = e.drag_k();
        let cruise = if k > 0.0 {
            (CRUISE_SHARE * e.a_max_h() / k).sqrt()
        } else {
            f64::INFINITY
        };
        Some(Self {
            mean,
            profile,
            sigma_u,
            k,
            tilt_max_deg: e.tilt_max_deg,
            airspeed_mps: (cruise - GUST_SIGMAS * sigma_u).max(0.0),
        })
    }

    /// The mean wind at height `z` m above the ground, m/s.
    pub fn mean_at(&self, z: f64) -> DVec3 {
        crate::world::wind::mean_at(self.mean, self.profile, z)
    }

    /// The horizontal mean wind's speed where it is measured, m/s.
    pub fn wind_h(&self) -> f64 {
        self.mean.truncate().length()
    }

    /// The fastest ground speed (m/s) the drone holds along the horizontal part of `d` in
    /// this wind at height `z` m (infinite for a vertical move; 0 when it cannot make way at
    /// all).
    pub fn speed_along(&self, d: DVec3, z: f64) -> f64 {
        let dh = d.truncate();
        let len = dh.length();
        if len <= 1e-9 {
            return f64::INFINITY;
        }
        let w = self.mean_at(z).truncate();
        let b = (dh / len).dot(w);
        let disc = b * b - w.length_squared() + self.airspeed_mps * self.airspeed_mps;
        if disc < 0.0 {
            0.0
        } else {
            (b + disc.sqrt()).max(0.0)
        }
    }

    /// The tilt (degrees) a drone needs to fly ground velocity `v` with acceleration `a`
    /// (m/s, m/s²) in this wind at height `z` m, its air-relative speed raised by the gust
    /// allowance.
    pub fn tilt_deg(&self, v: DVec3, a: DVec3, z: f64) -> f64 {
        let air = v - self.mean_at(z);
        let speed = air.length();
        let drag = if speed > 1e-12 {
            let s = speed + GUST_SIGMAS * self.sigma_u;
            self.k * s * s * (air / speed)
        } else {
            // Still air and at rest: a gust from any side.
            let s = GUST_SIGMAS * self.sigma_u;
            DVec3::new(self.k * s * s, 0.0, 0.0)
        };
        let t = a + GRAVITY * DVec3::Z + drag;
        t.truncate().length().atan2(t.z).to_degrees()
    }
}

/// Samples per drone and moving segment in the tilt check.
const SAMPLES: usize = 24;

/// The most tilt (degrees) drone `level`'s move `p` → `p + d` (m) on `seg` needs, and when
/// (s).
fn move_tilt(
    w: &PlanWind,
    p: DVec3,
    d: DVec3,
    seg: &crate::reference::Segment,
    level: usize,
) -> (f64, f64) {
    let m = seg.level(level);
    let mut worst = (f64::NEG_INFINITY, m.t0);
    for k in 0..=SAMPLES {
        let t = m.t0 + (m.t1 - m.t0) * k as f64 / SAMPLES as f64;
        let [s, ds, dds, _] = crate::reference::blend_level(seg, t, level);
        let tilt = w.tilt_deg(ds * d, dds * d, p.z + s * d.z);
        if tilt > worst.0 {
            worst = (tilt, t);
        }
    }
    worst
}

/// The most tilt (degrees) the synchronised moves `a` → `b` on `seg` need, and the drone.
pub fn transition_tilt(
    w: &PlanWind,
    a: &[DVec3],
    b: &[DVec3],
    seg: &crate::reference::Segment,
) -> (f64, usize) {
    let mut worst = (f64::NEG_INFINITY, 0);
    for (i, (p, q)) in a.iter().zip(b).enumerate() {
        if p != q {
            let (tilt, _) = move_tilt(w, *p, *q - *p, seg, 0);
            if tilt > worst.0 {
                worst = (tilt, i);
            }
        }
    }
    worst
}

/// Adds "tilt in this wind" to the plan report `rep` when the show is planned against a
/// wind, and returns what to do when a trajectory needs more than the drone's tilt limit.
pub fn check(show: &Show, plan: &Plan, rep: &mut Report) -> Vec<String> {
    let Some(w) = show.wind_plan else {
        return Vec::new();
    };
    // Holding station is the floor: every drone, at rest, in the wind at its height (at its
    // highest keyframe: the wind grows with height).
    let mut worst = (f64::NEG_INFINITY, 0usize, 0.0);
    for seg in &plan.segments {
        for (i, p) in plan.keyframe(seg.from).iter().enumerate() {
            let tilt = w.tilt_deg(DVec3::ZERO, DVec3::ZERO, p.z);
            if tilt > worst.0 {
                worst = (tilt, i, seg.t0);
            }
        }
    }
    for seg in plan.segments.iter().filter(|s| s.from != s.to) {
        let (a, b) = (plan.keyframe(seg.from), plan.keyframe(seg.to));
        for (i, (p, q)) in a.iter().zip(b).enumerate() {
            let (tilt, t) = move_tilt(&w, *p, *q - *p, seg, plan.level(seg, i));
            if tilt > worst.0 {
                worst = (tilt, i, t);
            }
        }
    }
    let ok = worst.0 <= w.tilt_max_deg + 1e-9;
    rep.items.push(Item {
        name: "tilt in this wind (deg)".into(),
        limit: w.tilt_max_deg,
        worst: worst.0,
        drones: vec![worst.1],
        time_s: worst.2,
        ok,
        over_s: None,
        envelope: None,
    });
    if ok {
        return Vec::new();
    }
    vec![format!(
        "drone {} needs {:.1}° of tilt at t = {:.2} s ({}) in {:.1} m/s of wind at its height with {:.1} m/s gusts (2 sigma), above its {:.0}°: the plan asks more than the drone can fly there; give that transition more time (transition_s), lower limits.a_max, or fly in less wind",
        worst.1,
        worst.0,
        worst.2,
        super::during(plan, worst.2),
        w.mean_at(plan.position(worst.1, worst.2).0.z).length(),
        GUST_SIGMAS * w.sigma_u,
        w.tilt_max_deg
    )]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shooting_star() -> Envelope {
        crate::model::Multirotor::default().envelope
    }

    #[test]
    fn upwind_is_slower_than_downwind_and_calm_air_plans_nothing() {
        let e = shooting_star();
        assert!(PlanWind::new(DVec3::ZERO, None, 0.0, &e).is_none());
        let w = PlanWind::new(DVec3::new(8.0, 0.0, 0.0), None, 0.0, &e).unwrap();
        let (up, down) = (
            w.speed_along(DVec3::new(-1.0, 0.0, 0.0), 50.0),
            w.speed_along(DVec3::new(1.0, 0.0, 0.0), 50.0),
        );
        // Along the wind the airspeed is exact: V - 8 upwind, V + 8 downwind.
        assert!((up - (w.airspeed_mps - 8.0)).abs() < 1e-12, "{up}");
        assert!((down - (w.airspeed_mps + 8.0)).abs() < 1e-12, "{down}");
        // Across it: the airspeed's square is the sum of the squares.
        let cross = w.speed_along(DVec3::new(0.0, 1.0, 0.0), 50.0);
        assert!((cross.hypot(8.0) - w.airspeed_mps).abs() < 1e-9);
        assert!(w.speed_along(DVec3::Z, 50.0).is_infinite());
        // Cruising at the usable airspeed in still air takes CRUISE_SHARE of tan(tilt_max).
        let calm = PlanWind::new(DVec3::new(1e-9, 0.0, 0.0), None, 0.0, &e).unwrap();
        let t = calm.tilt_deg(DVec3::new(calm.airspeed_mps, 0.0, 0.0), DVec3::ZERO, 50.0);
        let share = t.to_radians().tan() / e.tilt_max_deg.to_radians().tan();
        assert!((share - CRUISE_SHARE).abs() < 1e-6, "{share}");
    }

    #[test]
    fn with_a_profile_the_planner_meets_the_wind_of_each_height() {
        // 6 m/s measured at 10 m, alpha 0.14: about 8.4 m/s at 110 m, the planner's tilt
        // there is the tilt of 8.4 m/s in calm profile-free air, and an upwind leg is slower.
        let e = shooting_star();
        let profile = Some(WindProfile {
            measured_at_m: 10.0,
            alpha: 0.14,
        });
        let w = PlanWind::new(DVec3::new(6.0, 0.0, 0.0), profile, 0.0, &e).unwrap();
        let at110 = w.mean_at(110.0).x;
        assert!((at110 - 8.39).abs() < 0.01, "{at110}");
        let flat = PlanWind::new(DVec3::new(at110, 0.0, 0.0), None, 0.0, &e).unwrap();
        let still = |p: &PlanWind, z| p.tilt_deg(DVec3::ZERO, DVec3::ZERO, z);
        assert!((still(&w, 110.0) - still(&flat, 0.0)).abs() < 1e-9);
        assert!(still(&w, 110.0) > still(&w, 10.0) + 1.0);
        let up = DVec3::new(-1.0, 0.0, 0.0);
        assert!((w.speed_along(up, 110.0) - flat.speed_along(up, 0.0)).abs() < 1e-9);
        assert!(w.speed_along(up, 110.0) < w.speed_along(up, 10.0) - 2.0);
    }
}
