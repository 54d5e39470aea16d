//! The one tuning procedure applied to every controller: a grid over the interconnection
//! gain k1 and the damping ratio zeta of the slowest mode (`r = 2 zeta sqrt(k1)`), flown on a
//! tuning seed; the admissible point with the smallest t5 wins (ties: smoother commands).

use super::{fly, variant, GainPair, Options, HEXAGON_LINE};
use crate::control::Law;
use crate::error::Result;
use serde::{Deserialize, Serialize};

/// Admissible: converged, steady-state error under the seed's 0.1 m, and commands clipped by
/// a limit in at most this fraction of drone-periods (the actuators stay inside their limits
/// but for a short initial transient).
pub const MAX_SATURATED_FRACTION: f64 = 0.02;
/// Steady-state bound of admissible gains, m (the seed's PH and DMPC figure).
pub const MAX_STEADY_STATE_M: f64 = 0.1;

/// One grid point's outcome.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct GridPoint {
    /// The gains.
    pub gains: GainPair,
    /// Damping ratio of the slowest mode.
    pub zeta: f64,
    /// t5, s (null: never converged).
    pub t5_s: Option<f64>,
    /// Steady-state error, m.
    pub steady_state_error_m: f64,
    /// Fraction of drone-periods whose commands were clipped.
    pub saturated_fraction: f64,
    /// var(Vc-dot), (m/s²)².
    pub var_vc_dot: f64,
    /// Why it was rejected (null: admissible).
    pub rejected: Option<String>,
}

/// A controller's tuning: the grid and the winner.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Tuning {
    /// `ph`, `cb`, `dmpc`.
    pub controller: String,
    /// Every grid point.
    pub grid: Vec<GridPoint>,
    /// The chosen gains (the seed's when no point is admissible).
    pub best: GainPair,
}

/// Grid-searches `law` on the hexagon line.
pub fn tune(opts: &Options, law: Law) -> Result<Tuning> {
    let mut grid = Vec::new();
    for &k1 in &opts.k1_grid {
        for &zeta in &opts.zeta_grid {
            let gains = GainPair {
                k1,
                r: 2.0 * zeta * k1.sqrt(),
            };
            let sc = variant(
                HEXAGON_LINE,
                law,
                gains,
                opts.tuning_seed,
                opts.tuning_duration_s,
                |_| {},
            )?;
            let f = fly(&sc, usize::MAX)?;
            let m = &f.metrics;
            let saturated_fraction =
                m.saturated_drone_steps as f64 / (m.drones as f64 * m.steps as f64).max(1.0);
            let rejected = if m.t5_s.is_none() {
                Some("did not converge".to_string())
            } else if m.steady_state_error_m >= MAX_STEADY_STATE_M {
                Some(format!("steady state {:.3} m", m.steady_state_error_m))
            } else if saturated_fraction > MAX_SATURATED_FRACTION {
                Some(format!("saturated {:.1} %", 100.0 * saturated_fraction))
            } else {
                None
            };
            grid.push(GridPoint {
                gains,
                zeta,
                t5_s: m.t5_s,
                steady_state_error_m: m.steady_state_error_m,
                saturated_fraction,
                var_vc_dot: m.var_vc_dot,
                rejected,
            });
        }
    }
    let best = grid
        .iter()
        .filter(|p| p.rejected.is_none())
        .min_by(|a, b| {
            let ka = (a.t5_s.unwrap_or(f64::INFINITY), a.var_vc_dot);
            let kb = (b.t5_s.unwrap_or(f64::INFINITY), b.var_vc_dot);
            ka.partial_cmp(&kb).unwrap_or(std::cmp::Ordering::Equal)
        })
        .map_or(GainPair::SEED, |p| p.gains);
    Ok(Tuning {
        controller: law.name().into(),
        grid,
        best,
    })
}
