//! Multirotor show drone: holonomic 3D point mass with a first-order velocity autopilot and
//! the show industry's speed and acceleration limits (DESIGN §1.2).

use super::{rk4, Command, ControlRef, InitialDeviation, Vehicle};
use crate::reference::RefState;
use glam::DVec3;

/// Multirotor parameters. Limits default to Skybrush's show defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Multirotor {
    /// Velocity autopilot gain `kv`, 1/s (default 2.0).
    pub k_v: f64,
    /// Maximum horizontal speed, m/s (default 8).
    pub v_max_h: f64,
    /// Maximum climb speed, m/s (default 3).
    pub v_up: f64,
    /// Maximum descent speed, m/s (default 2).
    pub v_down: f64,
    /// Maximum commanded acceleration `|u|`, m/s² (default 4).
    pub a_max: f64,
    /// Linear drag on the air-relative velocity `c_d`, 1/s (default 0.3, a ~250 g show
    /// drone). The velocity autopilot is the drone's closed loop in still air (it already
    /// balances the drag on its ground velocity) and does not know the wind: the wind's
    /// share of the drag, `c_d w`, is a force it does not cancel.
    pub drag: f64,
}

impl Default for Multirotor {
    fn default() -> Self {
        Self {
            k_v: 2.0,
            v_max_h: 8.0,
            v_up: 3.0,
            v_down: 2.0,
            a_max: 4.0,
            drag: 0.3,
        }
    }
}

/// Position and velocity, and the held velocity command.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MultirotorState {
    /// Position, m.
    pub p: DVec3,
    /// Velocity, m/s.
    pub v: DVec3,
    /// Commanded velocity, m/s.
    pub v_c: DVec3,
}

impl Vehicle for Multirotor {
    type State = MultirotorState;
    type Pre = ();
    const NAME: &'static str = "multirotor";

    fn initial(&self, r: &RefState, dev: &InitialDeviation) -> MultirotorState {
        MultirotorState {
            p: r.p + dev.position,
            v: r.v,
            v_c: r.v,
        }
    }

    #[inline(always)]
    fn prepare(&self, _s: &MultirotorState) {}

    #[inline(always)]
    fn body(&self, s: &MultirotorState) -> DVec3 {
        s.p
    }

    #[inline(always)]
    fn control_point(&self, s: &MultirotorState, _pre: &()) -> (DVec3, DVec3) {
        (s.p, s.v)
    }

    #[inline(always)]
    fn along(&self, _s: &MultirotorState, _pre: &()) -> (f64, f64) {
        (1.0, 0.0)
    }

    #[inline(always)]
    fn control_reference(&self, r: &RefState) -> ControlRef {
        ControlRef {
            h: r.p,
            hdot: r.v,
            hddot: r.a,
        }
    }

    #[inline(always)]
    fn held_accel(&self, s: &MultirotorState, _pre: &()) -> DVec3 {
        self.k_v * (s.v_c - s.v)
    }

    /// `vc = v + u / kv`, with `|u| <= a_max`, `|vc_xy| <= v_max_h`, `-v_down <= vc_z <= v_up`.
    #[inline(always)]
    fn input_map(&self, s: &mut MultirotorState, _pre: &(), u: DVec3) -> Command {
        let mut saturated = false;
        let mut u = u;
        let un = u.length();
        if un > self.a_max {
            u *= self.a_max / un;
            saturated = true;
        }
        let mut v_c = s.v + u / self.k_v;
        let h = (v_c.x * v_c.x + v_c.y * v_c.y).sqrt();
        if h > self.v_max_h {
            v_c.x *= self.v_max_h / h;
            v_c.y *= self.v_max_h / h;
            saturated = true;
        }
        if v_c.z > self.v_up || v_c.z < -self.v_down {
            v_c.z = v_c.z.clamp(-self.v_down, self.v_up);
            saturated = true;
        }
        let change = (v_c - s.v_c).length();
        s.v_c = v_c;
        Command { saturated, change }
    }

    /// `pdot = v`, `vdot = kv (vc - v) + c_d w`.
    #[inline(always)]
    fn integrate(&self, s: &mut MultirotorState, _pre: &(), dt: f64, wind: DVec3) -> bool {
        let (vc, k) = (s.v_c, self.k_v);
        let f = self.drag * wind;
        let y = [s.p.x, s.p.y, s.p.z, s.v.x, s.v.y, s.v.z];
        let y = rk4(&y, dt, |y| {
            [
                y[3],
                y[4],
                y[5],
                k * (vc.x - y[3]) + f.x,
                k * (vc.y - y[4]) + f.y,
                k * (vc.z - y[5]) + f.z,
            ]
        });
        s.p = DVec3::new(y[0], y[1], y[2]);
        s.v = DVec3::new(y[3], y[4], y[5]);
        false
    }

    const WIND_IN_VELOCITY: bool = false;

    #[inline(always)]
    fn disturbance(&self, wind: DVec3) -> DVec3 {
        self.drag * wind
    }

    /// hover: `vc = 0`; land: `vc = (0, 0, -v_down)`; fall: `vdot = g + c_fall (w - v)`,
    /// `c_fall = GRAVITY / FALL_TERMINAL_MPS`. At the ground a drone stops.
    #[inline(always)]
    fn failed_step(
        &self,
        s: &mut MultirotorState,
        mode: crate::world::faults::FaultMode,
        wind: DVec3,
        ground_z: f64,
        dt: f64,
    ) {
        use crate::world::faults::FaultMode;
        if s.p.z <= ground_z {
            s.p.z = ground_z;
            s.v = DVec3::ZERO;
            s.v_c = DVec3::ZERO;
            return;
        }
        match mode {
            FaultMode::Hover | FaultMode::Land => {
                s.v_c = if mode == FaultMode::Hover {
                    DVec3::ZERO
                } else {
                    DVec3::new(0.0, 0.0, -self.v_down)
                };
                self.integrate(s, &(), dt, wind);
            }
            FaultMode::Fall => {
                let c = crate::world::GRAVITY / crate::world::FALL_TERMINAL_MPS;
                let y = [s.p.x, s.p.y, s.p.z, s.v.x, s.v.y, s.v.z];
                let y = rk4(&y, dt, |y| {
                    [
                        y[3],
                        y[4],
                        y[5],
                        c * (wind.x - y[3]),
                        c * (wind.y - y[4]),
                        c * (wind.z - y[5]) - crate::world::GRAVITY,
                    ]
                });
                s.p = DVec3::new(y[0], y[1], y[2]);
                s.v = DVec3::new(y[3], y[4], y[5]);
                s.v_c = DVec3::ZERO;
            }
        }
        if s.p.z <= ground_z {
            s.p.z = ground_z;
            s.v = DVec3::ZERO;
        }
    }

    #[inline(always)]
    fn on_ground(&self, s: &MultirotorState, ground_z: f64) -> bool {
        s.p.z <= ground_z
    }

    #[inline(always)]
    fn ground_contact(&self, s: &mut MultirotorState, ground_z: f64) -> bool {
        if s.p.z < ground_z {
            s.p.z = ground_z;
            s.v = DVec3::ZERO;
            s.v_c = DVec3::ZERO;
            return true;
        }
        false
    }

    #[inline(always)]
    fn velocity(&self, s: &MultirotorState, _pre: &(), _wind: DVec3) -> DVec3 {
        s.v
    }

    #[inline(always)]
    fn acceleration(&self, s: &MultirotorState, _pre: &(), wind: DVec3) -> DVec3 {
        self.k_v * (s.v_c - s.v) + self.drag * wind
    }

    fn is_finite(&self, s: &MultirotorState) -> bool {
        s.p.is_finite() && s.v.is_finite() && s.v_c.is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn input_map_is_exact_and_limits_hold() {
        let m = Multirotor::default();
        let mut s = MultirotorState {
            v: DVec3::new(1.0, 2.0, 0.0),
            ..Default::default()
        };
        let u = DVec3::new(0.5, -0.2, 0.1);
        assert!(!m.input_map(&mut s, &(), u).saturated);
        assert!((m.held_accel(&s, &()) - u).length() < 1e-12);
        let c = m.input_map(&mut s, &(), DVec3::new(100.0, 0.0, -100.0));
        assert!(c.saturated);
        assert!(m.held_accel(&s, &()).length() <= m.a_max + 1e-12);
        let mut fast = MultirotorState {
            v: DVec3::new(7.9, 0.0, 0.0),
            ..Default::default()
        };
        m.input_map(&mut fast, &(), DVec3::new(4.0, 0.0, -4.0));
        assert!(fast.v_c.x <= m.v_max_h + 1e-12 && fast.v_c.z >= -m.v_down - 1e-12);
    }
}
