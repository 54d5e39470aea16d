//! Position error: what the controller sees is `p_hat = p + n_i + c`, `n_i` a first-order
//! Gauss-Markov process per drone and axis (sigma, tau) and `c` a part common to every drone
//! (an RTK base's drift: its own Gauss-Markov process plus a constant offset). The safety
//! report and the metrics always use the true positions.
//!
//! Discrete form at the control period dt: `n_k = a n_(k-1) + b xi_k`, `a = exp(-dt/tau)`,
//! `b = sigma sqrt(1 - a²)`, `n_0 = sigma xi_0` (stationary from the start), `xi` standard
//! normals from the counter-based hash of (seed, drone, step).

use super::hash::{gauss3, STREAM_COMMON, STREAM_NOISE};
use glam::DVec3;

/// A position-error model (per axis, m and s).
#[derive(Clone, Debug, PartialEq)]
pub struct PositionError {
    /// Preset name (`rtk_fixed`, `rtk_float`, `gnss`) or `custom`.
    pub kind: String,
    /// Per-drone standard deviation per axis, m.
    pub sigma_m: f64,
    /// Its correlation time, s.
    pub tau_s: f64,
    /// Common part's standard deviation per axis, m.
    pub common_sigma_m: f64,
    /// Its correlation time, s.
    pub common_tau_s: f64,
    /// Constant common offset, m.
    pub offset_m: DVec3,
}

impl PositionError {
    /// The presets (our reading of typical receivers, DESIGN §9): RTK fixed 2 cm per drone
    /// (tau 5 s) + 1 cm common; RTK float 0.3 m (20 s) + 0.2 m common; plain GNSS 1.5 m
    /// (60 s) + 2.5 m common (about 3 m in all per axis; most of a GNSS error is shared by
    /// nearby receivers). Common parts drift with tau = 300 s.
    pub fn preset(kind: &str) -> Option<Self> {
        let (s, t, c) = match kind {
            "rtk_fixed" => (0.02, 5.0, 0.01),
            "rtk_float" => (0.3, 20.0, 0.2),
            "gnss" => (1.5, 60.0, 2.5),
            _ => return None,
        };
        Some(Self {
            kind: kind.into(),
            sigma_m: s,
            tau_s: t,
            common_sigma_m: c,
            common_tau_s: 300.0,
            offset_m: DVec3::ZERO,
        })
    }

    /// `(a, b)` of the recursion at period `dt` for (sigma, tau).
    pub fn coeffs(sigma: f64, tau: f64, dt: f64) -> (f64, f64) {
        let a = (-dt / tau).exp();
        (a, sigma * (1.0 - a * a).sqrt())
    }

    /// Drone `drone`'s error at `step` from the previous one (`prev` ignored at step 0).
    #[inline(always)]
    pub fn next(&self, ab: (f64, f64), prev: DVec3, seed: u32, drone: u32, step: u32) -> DVec3 {
        let xi = DVec3::from_array(gauss3(seed, drone, step, STREAM_NOISE));
        if step == 0 {
            self.sigma_m * xi
        } else {
            ab.0 * prev + ab.1 * xi
        }
    }

    /// The common part's Gauss-Markov state at `step` from the previous one.
    pub fn next_common(&self, dt: f64, prev: DVec3, seed: u32, step: u32) -> DVec3 {
        let xi = DVec3::from_array(gauss3(seed, u32::MAX, step, STREAM_COMMON));
        if step == 0 {
            return self.common_sigma_m * xi;
        }
        let (a, b) = Self::coeffs(self.common_sigma_m, self.common_tau_s, dt);
        a * prev + b * xi
    }
}

/// The common part followed step by step (both backends hold one; it is a pure function
/// of the step, computed in order).
#[derive(Clone, Debug, Default)]
pub struct CommonTrack {
    next_step: u32,
    state: DVec3,
}

impl CommonTrack {
    /// The common error (offset included) at `step`; steps must be asked in order.
    pub fn at(&mut self, pe: &PositionError, dt: f64, seed: u32, step: u32) -> DVec3 {
        while self.next_step <= step {
            self.state = pe.next_common(dt, self.state, seed, self.next_step);
            self.next_step += 1;
        }
        pe.offset_m + self.state
    }
}
