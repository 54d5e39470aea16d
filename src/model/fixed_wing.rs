//! The seed's fixed-wing drone (planar kinematics + first-order autopilot) with its 3D
//! altitude channel, the hand point and the exact autopilot inversion (DESIGN §1.1).

use super::{rk4, Command, ControlRef, InitialDeviation, Vehicle};
use crate::reference::RefState;
use glam::DVec3;

/// Fixed-wing parameters. Defaults are the seed's table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixedWing {
    /// Speed autopilot gain `kV`, 1/s (default 0.5).
    pub k_v: f64,
    /// Heading autopilot gain `kpsi`, 1/s² (default 0.5).
    pub k_psi: f64,
    /// Turn-rate autopilot gain `komega`, 1/s (default 0.3).
    pub k_omega: f64,
    /// Climb-rate autopilot gain `kz`, 1/s (default 1.0).
    pub k_z: f64,
    /// Minimum airspeed, m/s (default 10).
    pub v_min: f64,
    /// Maximum airspeed, m/s (default 50).
    pub v_max: f64,
    /// Maximum along-track acceleration `|Vdot|`, m/s² (default 8).
    pub a_max: f64,
    /// Maximum climb/sink rate `|w|`, m/s (default 5).
    pub climb_max: f64,
    /// Hand-point projection distance `L`, m (default 10).
    pub hand: f64,
}

impl Default for FixedWing {
    fn default() -> Self {
        Self {
            k_v: 0.5,
            k_psi: 0.5,
            k_omega: 0.3,
            k_z: 1.0,
            v_min: 10.0,
            v_max: 50.0,
            a_max: 8.0,
            climb_max: 5.0,
            hand: 10.0,
        }
    }
}

/// State `[x, y, z, psi, V, omega, w]`, the controller state `psi_c`, and the held
/// commands `V_c`, `psidot_c`, `w_c`. Angles are not wrapped (continuous).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FixedWingState {
    /// Position, m.
    pub x: f64,
    /// Position, m.
    pub y: f64,
    /// Altitude, m.
    pub z: f64,
    /// Heading, rad.
    pub psi: f64,
    /// Airspeed, m/s.
    pub v: f64,
    /// Turn rate, rad/s.
    pub omega: f64,
    /// Climb rate, m/s.
    pub w: f64,
    /// Commanded heading (integrated at `psi_dot_c`), rad.
    pub psi_c: f64,
    /// Commanded speed, m/s.
    pub v_c: f64,
    /// Commanded heading rate, rad/s.
    pub psi_dot_c: f64,
    /// Commanded climb rate, m/s.
    pub w_c: f64,
}

impl FixedWing {
    /// `omegadot` of the autopilot under the held commands.
    #[inline(always)]
    fn omega_dot(&self, psi: f64, omega: f64, psi_c: f64, psi_dot_c: f64) -> f64 {
        self.k_psi * (psi_c - psi) + self.k_omega * (psi_dot_c - omega)
    }
}

impl Vehicle for FixedWing {
    type State = FixedWingState;
    const NAME: &'static str = "fixed_wing";

    fn initial(&self, r: &RefState, dev: &InitialDeviation) -> FixedWingState {
        let psi = r.v.y.atan2(r.v.x) + dev.heading;
        let s2 = (r.v.x * r.v.x + r.v.y * r.v.y).max(1e-12);
        let omega = (r.v.x * r.a.y - r.v.y * r.a.x) / s2;
        let v = (s2.sqrt() + dev.speed).clamp(self.v_min, self.v_max);
        let w = r.v.z.clamp(-self.climb_max, self.climb_max);
        let p = r.p + dev.position;
        FixedWingState {
            x: p.x,
            y: p.y,
            z: p.z,
            psi,
            v,
            omega,
            w,
            psi_c: psi,
            v_c: v,
            psi_dot_c: omega,
            w_c: w,
        }
    }

    #[inline(always)]
    fn body(&self, s: &FixedWingState) -> DVec3 {
        DVec3::new(s.x, s.y, s.z)
    }

    #[inline(always)]
    fn control_point(&self, s: &FixedWingState) -> (DVec3, DVec3) {
        let (sn, cs) = s.psi.sin_cos();
        let l = self.hand;
        (
            DVec3::new(s.x + l * cs, s.y + l * sn, s.z),
            DVec3::new(
                s.v * cs - l * s.omega * sn,
                s.v * sn + l * s.omega * cs,
                s.w,
            ),
        )
    }

    #[inline(always)]
    fn along(&self, s: &FixedWingState) -> (f64, f64) {
        let (sn, cs) = s.psi.sin_cos();
        (cs, sn)
    }

    /// `h_d = r + L hhat`, `hhat = rdot_xy / |rdot_xy|`, with the derivatives of `hhat`
    /// from the desired turn rate `(v x a)/|v|²` and its rate.
    #[inline(always)]
    fn control_reference(&self, r: &RefState) -> ControlRef {
        let l = self.hand;
        let s2 = (r.v.x * r.v.x + r.v.y * r.v.y).max(1e-12);
        let s = s2.sqrt();
        let (hx, hy) = (r.v.x / s, r.v.y / s);
        let cross_va = r.v.x * r.a.y - r.v.y * r.a.x;
        let dot_va = r.v.x * r.a.x + r.v.y * r.a.y;
        let cross_vj = r.v.x * r.j.y - r.v.y * r.j.x;
        let psid_dot = cross_va / s2;
        let psid_ddot = cross_vj / s2 - 2.0 * cross_va * dot_va / (s2 * s2);
        ControlRef {
            h: r.p + DVec3::new(l * hx, l * hy, 0.0),
            hdot: r.v + DVec3::new(-l * psid_dot * hy, l * psid_dot * hx, 0.0),
            hddot: r.a
                + DVec3::new(
                    l * (-psid_ddot * hy - psid_dot * psid_dot * hx),
                    l * (psid_ddot * hx - psid_dot * psid_dot * hy),
                    0.0,
                ),
        }
    }

    /// `hddot = (Vdot - L omega²) e1 + (V omega + L omegadot) e2`, `zddot = kz (wc - w)`.
    #[inline(always)]
    fn held_accel(&self, s: &FixedWingState) -> DVec3 {
        let (sn, cs) = s.psi.sin_cos();
        let l = self.hand;
        let v_dot = self.k_v * (s.v_c - s.v);
        let om_dot = self.omega_dot(s.psi, s.omega, s.psi_c, s.psi_dot_c);
        let a1 = v_dot - l * s.omega * s.omega;
        let a2 = s.v * s.omega + l * om_dot;
        DVec3::new(
            a1 * cs - a2 * sn,
            a1 * sn + a2 * cs,
            self.k_z * (s.w_c - s.w),
        )
    }

    /// The exact inversion: `Vdot* = e1·u + L omega²`, `omegadot* = (e2·u - V omega)/L`,
    /// `psidot_c` chosen so the autopilot produces `omegadot*` now; `wc = w + u_z/kz`.
    #[inline(always)]
    fn input_map(&self, s: &mut FixedWingState, u: DVec3) -> Command {
        let (sn, cs) = s.psi.sin_cos();
        let l = self.hand;
        let mut saturated = false;
        let mut v_dot = cs * u.x + sn * u.y + l * s.omega * s.omega;
        if v_dot.abs() > self.a_max {
            v_dot = v_dot.clamp(-self.a_max, self.a_max);
            saturated = true;
        }
        let mut v_c = s.v + v_dot / self.k_v;
        if !(self.v_min..=self.v_max).contains(&v_c) {
            v_c = v_c.clamp(self.v_min, self.v_max);
            saturated = true;
        }
        let om_dot = (-sn * u.x + cs * u.y - s.v * s.omega) / l;
        let psi_dot_c =
            (om_dot + self.k_omega * s.omega - self.k_psi * (s.psi_c - s.psi)) / self.k_omega;
        let mut w_c = s.w + u.z / self.k_z;
        if w_c.abs() > self.climb_max {
            w_c = w_c.clamp(-self.climb_max, self.climb_max);
            saturated = true;
        }
        let change = v_c - s.v_c;
        s.v_c = v_c;
        s.psi_dot_c = psi_dot_c;
        s.w_c = w_c;
        Command { saturated, change }
    }

    #[inline(always)]
    fn integrate(&self, s: &mut FixedWingState, dt: f64) -> bool {
        let (v_c, psi_dot_c, w_c) = (s.v_c, s.psi_dot_c, s.w_c);
        let y = [s.x, s.y, s.z, s.psi, s.v, s.omega, s.w, s.psi_c];
        let y = rk4(&y, dt, |y| {
            let (sn, cs) = y[3].sin_cos();
            [
                y[4] * cs,
                y[4] * sn,
                y[6],
                y[5],
                self.k_v * (v_c - y[4]),
                self.omega_dot(y[3], y[5], y[7], psi_dot_c),
                self.k_z * (w_c - y[6]),
                psi_dot_c,
            ]
        });
        let v = y[4].clamp(self.v_min, self.v_max);
        let w = y[6].clamp(-self.climb_max, self.climb_max);
        let clamped = v != y[4] || w != y[6];
        *s = FixedWingState {
            x: y[0],
            y: y[1],
            z: y[2],
            psi: y[3],
            v,
            omega: y[5],
            w,
            psi_c: y[7],
            ..*s
        };
        clamped
    }

    fn is_finite(&self, s: &FixedWingState) -> bool {
        [
            s.x,
            s.y,
            s.z,
            s.psi,
            s.v,
            s.omega,
            s.w,
            s.psi_c,
            s.v_c,
            s.psi_dot_c,
            s.w_c,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The inversion is exact: right after the input map, the held commands make the hand
    /// point accelerate at exactly `u` (when nothing saturates).
    #[test]
    fn input_map_inverts_the_autopilot() {
        let fw = FixedWing::default();
        let r = RefState {
            p: DVec3::new(0.0, 0.0, 100.0),
            v: DVec3::new(15.0, 8.0, 0.5),
            ..Default::default()
        };
        let mut s = fw.initial(
            &r,
            &InitialDeviation {
                heading: 0.2,
                ..Default::default()
            },
        );
        s.omega = 0.05;
        let u = DVec3::new(0.7, -1.1, 0.3);
        let cmd = fw.input_map(&mut s, u);
        assert!(!cmd.saturated);
        assert!((fw.held_accel(&s) - u).length() < 1e-12);
    }

    /// The hand-point reference derivatives agree with finite differences of `h_d(t)`.
    #[test]
    fn hand_reference_derivatives() {
        use crate::reference::{Leader, Reference};
        let fw = FixedWing::default();
        let r = Reference {
            leader: Leader::Circle {
                center: DVec3::ZERO,
                radius: 400.0,
                rate: 0.05,
                phase: 0.0,
            },
            offsets: vec![DVec3::new(20.0, 30.0, 0.0)],
            spin: 0.04,
        };
        let at = |t: f64| fw.control_reference(&r.eval(&r.frame(t), 0));
        let h = 1e-4;
        for t in [0.0, 7.0, 50.0] {
            let (m, c, p) = (at(t - h), at(t), at(t + h));
            assert!(((p.h - m.h) / (2.0 * h) - c.hdot).length() < 1e-6);
            assert!(((p.hdot - m.hdot) / (2.0 * h) - c.hddot).length() < 1e-6);
        }
    }
}
