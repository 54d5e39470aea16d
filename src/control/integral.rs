//! Integral action that keeps the closed loop port-Hamiltonian (DESIGN §2, §9), and the
//! Hamiltonian the run checks when a steady wind blows.
//!
//! # The law
//! Write `K e` for the stacked stiffness term `[K e]_i = Kp e_i + sum_j a_ij Kc (e_i - e_j)`
//! (what the coupling pass already computes), `v = edot`, and give each drone an integrator
//! state `z_i` (m/s). With the integrator gain `beta = ki` (dimensionless, 0 = off):
//!
//! `zdot_i = beta [K e]_i`,  `u_i = hddot_d_i - (1 + beta²) [K e]_i - R_i edot_i - beta R_i z_i`.
//!
//! # Why it is port-Hamiltonian
//! Take `s = v + beta z` and `H = 1/2 e'Ke + 1/2 |s|² + 1/2 |z|²`, so `grad H = (K e, s, z)`.
//! The closed loop `edot = v`, `vdot = u - hddot_d + d` (d the disturbance) reads
//!
//! `edot = s - beta z`                           `= dH/ds - beta dH/dz`
//! `sdot = vdot + beta zdot = -K e - R s + d`    `= -dH/de - R dH/ds + d`
//! `zdot = beta K e`                             `= beta dH/de`
//!
//! i.e. `xdot = (J - R) grad H + G d` with `J = [[0, I, -beta I], [-I, 0, 0], [beta I, 0, 0]]`
//! skew and `R = diag(0, R, 0) >= 0`: a port-Hamiltonian system, `dH/dt = -s'Rs + s'd`.
//! (A scaling of z by sqrt(gamma) turns this into the DESIGN's form with gamma; gamma = 1
//! loses nothing.) The scalar characteristic polynomial `s³ + r s² + (1 + beta²) k s +
//! beta² r k` is Hurwitz for every beta > 0 (Routh: `r (1 + beta²) k > beta² r k`).
//!
//! # A constant disturbance
//! For a constant, uniform d (a steady wind: `d = c_d w` on a multirotor) the equilibrium is
//! `e* = 0`, `s* = R⁻¹ d`, `z* = s* / beta`: the integrator removes the offset. Shifting,
//! `(J - R) grad H(x) + G d = (J - R) grad H~(x)` for `H~ = 1/2 e'Ke + 1/2 |s - s*|² +
//! 1/2 |z - z*|²` (check: the e-row gives `s* - beta z* = 0`, the s-row `-R s* + d = 0`), so
//! `dH~/dt = -(s - s*)' R (s - s*) <= 0`: this extended Hamiltonian is the one the run checks
//! (metrics.json `hamiltonian_kind`). Without integral action the equilibrium is
//! `e* = Kp⁻¹ d` (uniform d is in the Laplacian's kernel), the offset a user sees, and the
//! checked function is `H_d` shifted to it, `1/2 (e - e*)'Kp(e - e*) + edges + 1/2 |v|²`.
//!
//! # Saturation
//! Where a limit clips the command the loop is no longer this one, and an integrator that
//! keeps integrating winds up (a 300-drone show in 5 m/s wind with `ki = 0.8` diverged). The
//! integrator is held still (conditional integration) in every period whose command
//! saturated or was filtered, while the drone rests on the ground, and while its stiffness
//! demand `|[K e]_i|` exceeds the vehicle's integral range (`Vehicle::integral_range`: the
//! multirotor's horizontal acceleration at its tilt limit). The last is for a drone the
//! safety filter pushed far off its place: its error is a transient the drone closes at
//! its limit, and integrating it wound the integrator up into a growing swing (the windy
//! demo, RTK float and `ki = 0.5`: one drone swinging 200 m through the formation's plane
//! in calm air, now 8.3 m worst). Those periods are not judged anyway.
//!
//! # Zero-order hold
//! The integrator is advanced like the plant: its rate `beta [K e]_k` is held over the
//! period (z is continuous, piecewise linear). Its mismatch to the continuous law,
//! `delta_z = beta ([K e]_k - [K e]_(k+1))`, enters `dH~/dt` through `dH~/dz = beta (s - s*) +
//! (z - z*)`, exactly as the acceleration mismatch enters through `s - s*`; the per-period
//! bound of `hamiltonian.rs` takes both: `dt sum_i (|s~_i||delta_i| + |dH/dz_i||delta_z_i|)`.

use super::Gains;
use glam::DVec3;

/// The disturbed equilibrium the checked Hamiltonian is centred on.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Shift {
    /// `e*` (no integral action), m.
    pub e: DVec3,
    /// `s*`, m/s.
    pub s: DVec3,
    /// `z*`, m/s.
    pub z: DVec3,
}

impl Shift {
    /// The equilibrium under the constant control-point disturbance `d` (m/s²), for the
    /// multirotor's axis-aligned damping `R = diag(r_along, r_cross, r_z)`.
    pub fn of(g: &Gains, d: DVec3) -> Self {
        if d == DVec3::ZERO {
            return Self::default();
        }
        if g.ki > 0.0 {
            let s = d / DVec3::new(g.r_along, g.r_cross, g.r_z);
            Self {
                e: DVec3::ZERO,
                s,
                z: s / g.ki,
            }
        } else {
            Self {
                e: d / g.kp,
                ..Default::default()
            }
        }
    }
}

/// The integrator's per-drone state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Integrator {
    /// `z`, m/s.
    pub z: DVec3,
    /// Its rate held over the current period, m/s².
    pub rate: DVec3,
}
