//! What a run reads at each sample, reduced where the state lives: the closest pair of
//! drones and, over the drones still flying, the altitude extremes and (when asked) the
//! speed and acceleration maxima. Per-chunk partials combine in chunk order, so a parallel
//! reduction equals the serial one.

use super::Kinematics;
use glam::DVec3;

/// One extreme: its value and the drone that has it (None: no drone beat the start).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Extreme {
    /// The value (m, m/s or m/s²).
    pub value: f64,
    /// The drone.
    pub drone: Option<usize>,
}

impl Extreme {
    const fn start(value: f64) -> Self {
        Self { value, drone: None }
    }

    /// Keeps `x` of drone `i` when it is larger (`max`) or smaller than the value so far;
    /// ties keep the earlier drone.
    #[inline(always)]
    fn offer(&mut self, x: f64, i: usize, max: bool) {
        if (max && x > self.value) || (!max && x < self.value) {
            *self = Self {
                value: x,
                drone: Some(i),
            };
        }
    }

    fn then(self, o: Extreme, max: bool) -> Extreme {
        let mut e = self;
        if let Some(i) = o.drone {
            e.offer(o.value, i, max);
        }
        e
    }
}

/// Extremes over the drones still flying (a failed drone's fall is its failure's report).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Extremes {
    /// Highest body altitude, m.
    pub top: Extreme,
    /// Lowest body altitude, m.
    pub bottom: Extreme,
    /// Largest horizontal ground speed, m/s (0 unless kinematics were asked for).
    pub speed_h: Extreme,
    /// Largest climb rate, m/s.
    pub climb: Extreme,
    /// Largest descent rate, m/s.
    pub descent: Extreme,
    /// Largest acceleration magnitude, m/s².
    pub accel: Extreme,
}

impl Default for Extremes {
    fn default() -> Self {
        Self {
            top: Extreme::start(f64::NEG_INFINITY),
            bottom: Extreme::start(f64::INFINITY),
            speed_h: Extreme::start(0.0),
            climb: Extreme::start(0.0),
            descent: Extreme::start(0.0),
            accel: Extreme::start(0.0),
        }
    }
}

impl Extremes {
    /// Drone `i` at position `p`, with its ground velocity and acceleration when known.
    #[inline(always)]
    pub fn add(&mut self, i: usize, p: DVec3, kin: Option<(DVec3, DVec3)>) {
        self.top.offer(p.z, i, true);
        self.bottom.offer(p.z, i, false);
        if let Some((v, a)) = kin {
            self.speed_h.offer((v.x * v.x + v.y * v.y).sqrt(), i, true);
            self.climb.offer(v.z, i, true);
            self.descent.offer(-v.z, i, true);
            self.accel.offer(a.length(), i, true);
        }
    }

    /// `self` (lower drone indices) followed by `o`.
    pub fn then(&self, o: &Extremes) -> Extremes {
        Extremes {
            top: self.top.then(o.top, true),
            bottom: self.bottom.then(o.bottom, false),
            speed_h: self.speed_h.then(o.speed_h, true),
            climb: self.climb.then(o.climb, true),
            descent: self.descent.then(o.descent, true),
            accel: self.accel.then(o.accel, true),
        }
    }
}

/// One sample of the run at a control instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// Closest pair over every drone, failed ones included: (distance m, i, j), i < j;
    /// None for fewer than two drones.
    pub closest: Option<(f64, usize, usize)>,
    /// Extremes over the drones still flying.
    pub extremes: Extremes,
    /// The largest move of any drone since the previous sample, m, an upper bound, when the
    /// backend knows it without handing positions over (the GPU's sample; None otherwise).
    pub moved: Option<f64>,
    /// What the DMPC planners have done so far, when the law is DMPC (their solves are
    /// the backend's work like the step's).
    pub dmpc: Option<crate::control::dmpc::DmpcStats>,
}

impl Sample {
    /// The sample of host-side kinematics (the backends that read their state back):
    /// `healthy(i)` says whether drone i still flies; `hint` is the previous closest pair.
    pub fn of_kinematics(
        t: f64,
        k: &Kinematics,
        healthy: impl Fn(usize) -> bool,
        hint: Option<[usize; 2]>,
    ) -> Sample {
        let mut extremes = Extremes::default();
        let with_kin = k.vel.len() == k.pos.len() && k.acc.len() == k.pos.len();
        for (i, p) in k.pos.iter().enumerate() {
            if healthy(i) {
                extremes.add(i, *p, with_kin.then(|| (k.vel[i], k.acc[i])));
            }
        }
        Sample {
            t,
            closest: crate::spatial::closest_pair(&k.pos, hint),
            extremes,
            moved: None,
            dmpc: None,
        }
    }
}
