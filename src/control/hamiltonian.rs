//! The desired Hamiltonian `H_d` (the seed's Lyapunov function) and the bound on how much
//! the zero-order hold may let it grow in one control period.
//!
//! # `H_d`
//! `H_d = 1/2 sum_i e_i' Kp e_i + 1/2 sum_(i,j) in E a_ij (e_i - e_j)' Kc (e_i - e_j) + 1/2 sum_i |edot_i|²`.
//! Each drone contributes `1/2 e'Kp e + 1/4 sum_(j in N_i) a_ij (e_i-e_j)'Kc(e_i-e_j) + 1/2|edot|²`
//! (an undirected edge is seen from both ends), so the sum over drones is `H_d`.
//!
//! # Why `H_d` may grow a little, and by how much (the `dh_bound`)
//! With the law evaluated continuously, `dH_d/dt = -sum_i edot_i' R_i edot_i <= 0`. The
//! controller runs at `f_c` with a zero-order hold: over `[t_k, t_k + dt]` the commands are
//! held, so the control point accelerates at `a_i(t)` instead of the law's `u_i*(t)`.
//! Writing `delta_i(t) = a_i(t) - u_i*(t)`:
//!
//! `H(t_k+dt) - H(t_k) = int [ -edot' R edot + sum_i edot_i · delta_i ] dt <= int sum_i |edot_i| |delta_i| dt`.
//!
//! The input map is an exact inversion, so `delta_i(t_k) = 0` on an unsaturated step, and
//! `delta_i` grows smoothly: `delta_i(t_k + s) = s · d_i + O(s²)`. Hence
//! `int_0^dt |edot_i||delta_i| ds = dt/2 · |edot_i| |delta_i(t_k+dt)| + O(dt³)`: the growth is
//! O(dt²) per step (O(dt) over a fixed time), and it vanishes with the errors. We evaluate
//! `delta_i(t_{k+1})` exactly at the next control instant (the held commands' acceleration
//! minus the new law) and allow twice the trapezoid value, which covers the O(dt³) remainder
//! and the variation of `|edot|` inside the period:
//!
//! `dh_bound_k = dt · sum_i |edot_i(t_{k+1})| |delta_i(t_{k+1})| + h_round + 1024 eps H(t_k)`.
//!
//! The last two terms are floating-point rounding, with `eps` the unit roundoff of the
//! backend (1.1e-16 in f64 on the CPU, 6e-8 in f32 on the GPU): `h_round =
//! 4 eps sum_i (|grad_i H| round_h_i + |edot_i| round_hdot_i)` is the first-order effect on
//! `H_d` of rounding the errors: the control points and their velocities (positions of
//! magnitude |h| carry an error of eps |h|, at both ends of the period and in the
//! integration) and the references they are compared with (`crate::reference::rounding`:
//! the offset, the move scaled by its time scaling's rounding, and the time's rounding
//! times the reference's speed; a show's km-long transitions need it: with the control point's
//! |h| alone the record show had 211 violations at its ~1e-20 floor), and `1024 eps H`
//! covers the rounding of the sum over drones. `hamiltonian_monotone`
//! means: on every period whose commands did not saturate, `H(t_{k+1}) - H(t_k) <= dh_bound_k`.
//! A saturated period breaks the matching (the hold is no longer an exact inversion), so
//! those periods are counted separately (`hamiltonian_saturated_steps`), not judged.

use super::Gains;
use glam::DVec3;

/// Relative rounding allowance of the sum `H_d`, in units of the unit roundoff.
pub const SUM_ROUNDING_ULPS: f64 = 1024.0;

/// Drone `i`'s own part of `H_d`: `1/2 e'Kp e + 1/2 |m|²`, with `e` and the momentum `m`
/// (`edot`, or `edot + ki z`) centred on the disturbed equilibrium (`src/control/integral.rs`;
/// plain `e`, `edot` in calm air without integral action).
#[inline(always)]
pub fn own(g: &Gains, e: DVec3, m: DVec3) -> f64 {
    0.5 * e.dot(g.kp * e) + 0.5 * m.length_squared()
}

/// Drone `i`'s share of one edge's energy: `1/4 a_ij (e_i - e_j)' Kc (e_i - e_j)`.
#[inline(always)]
pub fn edge(g: &Gains, a_ij: f64, de: DVec3) -> f64 {
    0.25 * a_ij * de.dot(g.kc * de)
}

/// Allowed growth of `H_d` over the period that ended now, from `sum_i |edot_i||delta_i|`,
/// the rounding allowance `h_round` and the unit roundoff `eps`.
pub fn dh_bound(dt: f64, edot_delta_sum: f64, h_round: f64, h_prev: f64, eps: f64) -> f64 {
    dt * edot_delta_sum + h_round + SUM_ROUNDING_ULPS * eps * h_prev.abs()
}
