//! Cost growth with the swarm size: controller time and whole-step time per drone for each
//! controller at N = 7 (the seed hexagon) and discs of 100, 1k, 10k fixed-wings (6 nearest
//! neighbours), each flown for a short stretch on one core.

use super::{fly, variant, GainPair, Options, FIXED_WING_1K, HEXAGON_LINE, LAWS};
use crate::control::Law;
use crate::error::Result;
use serde::{Deserialize, Serialize};

/// Drone-steps the DMPC stretch aims at (its steps shrink with N, 5 at least).
const DMPC_WORK: usize = 200_000;
/// Steps the explicit laws fly at every N.
const EXPLICIT_STEPS: usize = 100;

/// One controller at one swarm size.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ScalingRow {
    /// `ph`, `cb`, `dmpc`.
    pub controller: String,
    /// Drones.
    pub drones: usize,
    /// Control steps flown.
    pub steps: u64,
    /// Controller time (errors to command) per drone per step, µs.
    pub controller_us: f64,
    /// Whole step (controller, plant, metrics) per drone, µs.
    pub step_us: f64,
    /// Wall time of the stretch, s.
    pub wall_s: f64,
}

/// Steps flown by `law` at `n` drones.
fn steps_for(law: Law, n: usize) -> usize {
    match law {
        Law::Dmpc => (DMPC_WORK / n).clamp(5, EXPLICIT_STEPS),
        _ => EXPLICIT_STEPS,
    }
}

/// The cost-growth table.
pub fn scaling(opts: &Options) -> Result<Vec<ScalingRow>> {
    let mut rows = Vec::new();
    for &n in &opts.scaling_sizes {
        for law in LAWS {
            let steps = steps_for(law, n);
            let duration = steps as f64 / 50.0;
            let sc = if n == 7 {
                variant(HEXAGON_LINE, law, GainPair::SEED, 1, duration, |_| {})?
            } else {
                variant(FIXED_WING_1K, law, GainPair::SEED, 1, duration, |d| {
                    d["formation"]["count"] = toml_edit::value(n as i64);
                    // About 30 m between neighbours whatever N.
                    let radius = 550.0 * (n as f64 / 1000.0).sqrt();
                    d["formation"]["radius_m"] = toml_edit::value(radius);
                    d["graph"]["lambda2"] = toml_edit::value(false);
                })?
            };
            let f = fly(&sc, usize::MAX)?;
            let m = &f.metrics;
            rows.push(ScalingRow {
                controller: law.name().into(),
                drones: n,
                steps: m.steps,
                controller_us: 1e6 * f.controller_s,
                step_us: 1e6 * m.wall_s / (m.steps as f64 * n as f64).max(1.0),
                wall_s: m.wall_s,
            });
        }
    }
    Ok(rows)
}
