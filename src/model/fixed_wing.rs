//! The seed's fixed-wing drone (planar kinematics + first-order autopilot) with its 3D
//! altitude channel, the hand point and the exact autopilot inversion (DESIGN §1.1).

use super::{rk4, Command, ControlRef, InitialDeviation, InputCtx, Vehicle};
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

/// `sin`, `cos` of `psi0 + d` from `(sin psi0, cos psi0)`: angle addition with short
/// Taylor series of `sin d`, `cos d` for `|d| < 0.02` (truncation `d^9/9! < 2e-21`,
/// `d^8/8! < 1e-18`; what remains is the rounding of the addition, < 1e-15), else the library. An RK4 stage turns by `omega dt/2`, about 0.01 rad.
#[inline(always)]
pub fn sin_cos_near(psi0: f64, (s0, c0): (f64, f64), d: f64) -> (f64, f64) {
    if d.abs() >= 0.02 {
        return (psi0 + d).sin_cos();
    }
    // Coefficients 1/k! as multiplications (a division costs ten of them).
    let d2 = d * d;
    let sd = d * (1.0 + d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 + d2 * (-1.0 / 5040.0))));
    let cd = 1.0 + d2 * (-0.5 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0)));
    (s0 * cd + c0 * sd, c0 * cd - s0 * sd)
}

impl Vehicle for FixedWing {
    type State = FixedWingState;
    /// `(sin psi, cos psi)`.
    type Pre = (f64, f64);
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
    fn prepare(&self, s: &FixedWingState) -> (f64, f64) {
        s.psi.sin_cos()
    }

    #[inline(always)]
    fn body(&self, s: &FixedWingState) -> DVec3 {
        DVec3::new(s.x, s.y, s.z)
    }

    #[inline(always)]
    fn control_point(&self, s: &FixedWingState, pre: &(f64, f64)) -> (DVec3, DVec3) {
        let (sn, cs) = *pre;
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
    fn along(&self, _s: &FixedWingState, pre: &(f64, f64)) -> (f64, f64) {
        (pre.1, pre.0)
    }

    /// `h_d = r + L hhat`, `hhat = rdot_xy / |rdot_xy|`, with the derivatives of `hhat`
    /// from the desired turn rate `(v x a)/|v|²` and its rate.
    #[inline(always)]
    fn control_reference(&self, r: &RefState) -> ControlRef {
        let l = self.hand;
        let inv_s2 = 1.0 / (r.v.x * r.v.x + r.v.y * r.v.y).max(1e-12);
        let inv_s = inv_s2.sqrt();
        let (hx, hy) = (r.v.x * inv_s, r.v.y * inv_s);
        let cross_va = r.v.x * r.a.y - r.v.y * r.a.x;
        let dot_va = r.v.x * r.a.x + r.v.y * r.a.y;
        let cross_vj = r.v.x * r.j.y - r.v.y * r.j.x;
        let psid_dot = cross_va * inv_s2;
        let psid_ddot = (cross_vj - 2.0 * cross_va * dot_va * inv_s2) * inv_s2;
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
    fn held_accel(&self, s: &FixedWingState, pre: &(f64, f64), _wind: DVec3) -> DVec3 {
        let (sn, cs) = *pre;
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
    fn input_map(
        &self,
        s: &mut FixedWingState,
        pre: &(f64, f64),
        u: DVec3,
        _ctx: &InputCtx,
    ) -> Command {
        let (sn, cs) = *pre;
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

    /// RK4 under the held commands. The stages' `sin`/`cos` of `psi` come from the
    /// prepared `sin psi0`, `cos psi0` by angle addition ([`sin_cos_near`]): the same
    /// values as `sin_cos` to within 1e-15, at a fraction of the cost.
    #[inline(always)]
    fn integrate(&self, s: &mut FixedWingState, pre: &(f64, f64), dt: f64, wind: DVec3) -> bool {
        let (v_c, psi_dot_c, w_c) = (s.v_c, s.psi_dot_c, s.w_c);
        let psi0 = s.psi;
        let y = [s.x, s.y, s.z, s.psi, s.v, s.omega, s.w, s.psi_c];
        let y = rk4(&y, dt, |y| {
            let (sn, cs) = sin_cos_near(psi0, *pre, y[3] - psi0);
            [
                y[4] * cs + wind.x,
                y[4] * sn + wind.y,
                y[6] + wind.z,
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

    /// In groups of [`super::lanes::LANES`] (`model/groups.rs`), bit for bit `integrate`'s.
    fn integrate_many(
        &self,
        states: &mut [FixedWingState],
        pres: &[(f64, f64)],
        dt: f64,
        winds: &[DVec3],
        live: &[bool],
        clamped: &mut [bool],
    ) {
        let simd = super::lanes::Simd::detect();
        self.integrate_lanes(states, pres, dt, winds, live, clamped, simd);
    }

    const WIND_IN_VELOCITY: bool = true;

    #[inline(always)]
    fn disturbance(&self, _wind: DVec3) -> DVec3 {
        DVec3::ZERO
    }

    /// Failures are modelled for multirotors only (the scenario refuses them for
    /// fixed-wings); a failed fixed-wing keeps its held commands.
    fn failed_step(
        &self,
        s: &mut FixedWingState,
        _mode: crate::world::faults::FaultMode,
        wind: DVec3,
        _ground_z: f64,
        dt: f64,
    ) {
        let pre = self.prepare(s);
        self.integrate(s, &pre, dt, wind);
    }

    #[inline(always)]
    fn velocity(&self, s: &FixedWingState, pre: &(f64, f64), wind: DVec3) -> DVec3 {
        DVec3::new(s.v * pre.1, s.v * pre.0, s.w) + wind
    }

    /// Body acceleration `Vdot e1 + V omega e2` (+ climb), the wind held constant.
    fn acceleration(&self, s: &FixedWingState, pre: &(f64, f64), _wind: DVec3) -> DVec3 {
        let (sn, cs) = *pre;
        let v_dot = self.k_v * (s.v_c - s.v);
        let a2 = s.v * s.omega;
        DVec3::new(
            v_dot * cs - a2 * sn,
            v_dot * sn + a2 * cs,
            self.k_z * (s.w_c - s.w),
        )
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
        let pre = fw.prepare(&s);
        let cmd = fw.input_map(&mut s, &pre, u, &InputCtx::default());
        assert!(!cmd.saturated);
        assert!((fw.held_accel(&s, &pre, DVec3::ZERO) - u).length() < 1e-12);
    }

    #[test]
    fn sin_cos_near_matches_the_library() {
        for psi0 in [-7.0, -0.3, 0.0, 1.2, 40.0] {
            for d in [-0.2, -0.0199, -1e-3, 0.0, 2e-5, 0.015, 0.0199, 0.15] {
                let (s, c) = sin_cos_near(psi0, f64::sin_cos(psi0), d);
                let (se, ce) = (psi0 + d).sin_cos();
                // The library's argument `psi0 + d` is itself rounded, by up to |psi0| eps / 2.
                let tol = 1e-15 + psi0.abs() * f64::EPSILON;
                assert!((s - se).abs() < tol && (c - ce).abs() < tol, "{psi0} {d}");
            }
        }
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
            motion: None,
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
