//! Where a CPU step's time goes: a wall clock per stage of the step, summed over the run's
//! chunks (and threads), read by `bench --stages`. Off unless asked (`time_stages`); on,
//! it costs two clock reads per chunk and stage (about 0.1 ns per drone-step at 512 drones a
//! chunk).

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// The stages of a CPU step, in the order they run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// The `errors` pass: each drone's reference, wind and position estimate, its errors.
    Errors,
    /// The safety filter's neighbour lists: moves since their build, rebuilt when stale.
    Lists,
    /// The PH (or CB) coupling through the live CSR neighbours, and the edges' `H_d` terms.
    Coupling,
    /// The formation law and the energy bookkeeping's per-drone terms.
    Law,
    /// The safety filter's scan of the listed neighbours and its projection.
    Filter,
    /// The input map: the autopilot's cascade.
    Cascade,
    /// The plant's RK4 over the period.
    Plant,
    /// The integrator, ground contact and the step's reductions.
    Reductions,
}

impl Stage {
    /// Every stage, in order.
    pub const ALL: [Stage; 8] = [
        Stage::Errors,
        Stage::Lists,
        Stage::Coupling,
        Stage::Law,
        Stage::Filter,
        Stage::Cascade,
        Stage::Plant,
        Stage::Reductions,
    ];

    /// Its name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Errors => "errors (reference, world)",
            Stage::Lists => "filter lists",
            Stage::Coupling => "coupling",
            Stage::Law => "law",
            Stage::Filter => "filter scan",
            Stage::Cascade => "cascade",
            Stage::Plant => "plant",
            Stage::Reductions => "reductions",
        }
    }
}

/// Nanoseconds spent in each [`Stage`] so far.
#[derive(Debug, Default)]
pub struct StageClock {
    ns: [AtomicU64; Stage::ALL.len()],
}

impl StageClock {
    /// Adds the time since `*since` to `stage` and restarts `*since` now.
    #[inline]
    pub fn lap(&self, stage: Stage, since: &mut Instant) {
        let now = Instant::now();
        let ns = now.duration_since(*since).as_nanos() as u64;
        self.ns[stage as usize].fetch_add(ns, Ordering::Relaxed);
        *since = now;
    }

    /// Seconds in each stage so far, in [`Stage::ALL`]'s order.
    pub fn seconds(&self) -> Vec<(Stage, f64)> {
        Stage::ALL
            .iter()
            .map(|&s| (s, self.ns[s as usize].load(Ordering::Relaxed) as f64 * 1e-9))
            .collect()
    }
}

/// A lap of `clock` (when on) into `stage`.
#[inline(always)]
pub fn lap(clock: Option<&StageClock>, stage: Stage, since: &mut Option<Instant>) {
    if let (Some(c), Some(t)) = (clock, since.as_mut()) {
        c.lap(stage, t);
    }
}
