//! Metrics exactly as DESIGN §5 defines them, reduced from the per-step records.

use super::StepRecord;
use serde::{Deserialize, Serialize};

/// Fraction of the initial formation error that defines convergence (`t5`).
pub const CONVERGED_FRACTION: f64 = 0.05;
/// Steady-state window: the last 20 s, or the last 20 % of runs shorter than 100 s.
pub const STEADY_WINDOW_S: f64 = 20.0;

/// Everything `metrics.json` holds. Timings (`wall_s`, `drone_steps_per_s`) are the only
/// fields that differ between two runs of the same scenario and seed.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Metrics {
    /// Scenario name.
    pub scenario: String,
    /// Number of drones.
    pub drones: usize,
    /// Backend that flew it (`cpu`, `cpu-serial`, `gpu`).
    pub backend: String,
    /// GPU adapter (name and API), when the GPU backend flew it.
    pub adapter: Option<String>,
    /// Formation law (`ph`, `cb`).
    pub controller: String,
    /// Vehicle model (`fixed_wing`, `multirotor`).
    pub vehicle: String,
    /// Random seed of the initial deviations.
    pub seed: u64,
    /// Control rate `f_c`, Hz.
    pub control_rate_hz: f64,
    /// Control steps flown.
    pub steps: u64,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// Wall-clock time of the stepping, s.
    pub wall_s: f64,
    /// Drones × steps / wall time.
    pub drone_steps_per_s: f64,
    /// Formation error `E(0) = max_i |p_i - r_i|` at the start, m.
    pub initial_max_error_m: f64,
    /// `inf{t : E(tau) <= 0.05 E(0) for all tau >= t}`, s; null when E ends above 5 %.
    pub t5_s: Option<f64>,
    /// Mean of E over the steady-state window, m.
    pub steady_state_error_m: f64,
    /// Length of that window, s.
    pub steady_state_window_s: f64,
    /// E at the last control instant, m.
    pub final_max_error_m: f64,
    /// RMS body error at the last control instant, m.
    pub final_rms_error_m: f64,
    /// Largest E over the whole run (every control instant), m: a show's worst tracking
    /// error.
    #[serde(default)]
    pub worst_error_m: f64,
    /// When it occurred, s.
    #[serde(default)]
    pub worst_error_time_s: f64,
    /// Largest `H_d` over the run.
    #[serde(default)]
    pub hamiltonian_max: f64,
    /// Where the time went before and during the run, s.
    #[serde(default)]
    pub timings: Timings,
    /// Variance over time and drones of the command rate ("Vc-dot"), (m/s²)².
    pub var_vc_dot: f64,
    /// Largest relative error over the graph's edges during the run, m.
    pub cohesion_max_m: f64,
    /// Smallest distance between any two drones at the sampled instants, m (null for one drone).
    pub min_separation_m: Option<f64>,
    /// The two drones of that minimum.
    pub min_separation_pair: [usize; 2],
    /// When it happened, s.
    pub min_separation_time_s: f64,
    /// `H_d(0)`.
    pub hamiltonian_initial: f64,
    /// `H_d` at the last control instant.
    pub hamiltonian_final: f64,
    /// True when no unsaturated period raised `H_d` by more than its zero-order-hold bound.
    pub hamiltonian_monotone: bool,
    /// Unsaturated periods that broke the bound.
    pub hamiltonian_violations: u64,
    /// Largest `H(t_k+1) - H(t_k) - bound` over unsaturated periods (<= 0 when monotone).
    pub hamiltonian_max_excess: f64,
    /// Periods in which some drone saturated (not judged for monotonicity).
    pub hamiltonian_saturated_steps: u64,
    /// Drone-periods clipped by a limit.
    pub saturated_drone_steps: u64,
    /// Algebraic connectivity of the communication graph (null when not computed).
    pub lambda2: Option<f64>,
    /// Relative error bound on `lambda2` (0: exact to rounding; above 400 drones the
    /// LOBPCG residual certificate, see `src/graph/lobpcg.rs`).
    pub lambda2_bound: Option<f64>,
    /// Connected components of the graph (1 = connected).
    pub graph_components: usize,
    /// Undirected edges of the graph.
    pub graph_edges: usize,
    /// What the DMPC planners did (null for the explicit laws).
    pub dmpc: Option<crate::control::dmpc::DmpcStats>,
    /// Integral action `ki` of the PH law (0 = off).
    pub integral_gain: f64,
    /// Which Hamiltonian the monotonicity check judges: `H_d`, `H_d shifted to the steady
    /// wind's offset` or `extended H (integral action)`, see `src/control/integral.rs`.
    pub hamiltonian_kind: String,
    /// Whether the check applies to this world (false under time-varying wind, position
    /// error, failures or link drops, which supply energy or switch the graph: then
    /// `hamiltonian_monotone` is reported but says nothing about the controller).
    pub hamiltonian_judged: bool,
    /// Why it is not judged.
    pub hamiltonian_note: Option<String>,
    /// What the world did: wind, turbulence, gusts, position error, faults.
    pub world: serde_json::Value,
    /// The same in one line (`calm` when nothing was on).
    pub world_summary: String,
    /// Each drone failure: drone, time, mode, where it ended.
    pub failed_drones: Vec<FailureEvent>,
    /// Each collision (two centres within the drone's size): both drones fell from the
    /// next step on, and are listed in `failed_drones` too.
    #[serde(default)]
    pub collisions: Vec<super::collide::CollisionEvent>,
    /// Closest any healthy drone came to a failed one at the sampled instants, m.
    pub closest_to_failed_m: Option<f64>,
    /// What the show firmware's failsafes saw and did (shows; absent for scenarios).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failsafe: Option<super::failsafe::FailsafeReport>,
    /// What each drone used of its battery and lands with (vehicles with an energy model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub battery: Option<super::battery::BatteryReport>,
    /// Fraction of (directed) graph edges down per control period, averaged over the run.
    pub links_dropped_fraction: f64,
    /// Smallest lambda_2 of the live graph (links up, drones healthy) over the sampled
    /// instants; null when links never drop and nothing fails.
    pub lambda2_min: Option<f64>,
    /// Most connected components of the live graph over the sampled instants.
    pub components_max: Option<usize>,
    /// Instants at which the live graph's components were counted (every telemetry
    /// sample) and at which its lambda_2 was computed.
    pub live_graph_samples: [usize; 2],
    /// The in-flight safety filter: `none` or `cbf (D_s = .. m, radius .. m)`.
    pub filter: String,
    /// Periods in which the filter changed some drone's command (counted among the
    /// saturated periods too: the PH matching is broken there).
    pub filter_periods: u64,
    /// Drone-periods it changed.
    pub filter_drone_periods: u64,
    /// Smallest barrier value `h_ij` it saw, m/s (negative: a pair inside the safety
    /// distance and closing; null when off or nobody came within the sensing radius).
    pub barrier_min: Option<f64>,
}

/// Set-up and flight times of a run, s, and its peak memory.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Timings {
    /// Formation offsets and the reference.
    pub reference_s: f64,
    /// The communication graph.
    pub graph_s: f64,
    /// The initial deviations.
    pub initial_s: f64,
    /// `lambda_2`, on its own thread while the run flew (0 when not computed).
    pub lambda2_s: f64,
    /// How long the end of the run waited for `lambda_2` (0: it was ready).
    pub lambda2_wait_s: f64,
    /// Opening the backend: allocations, uploads, pipelines (set by the caller that opened it).
    pub backend_s: f64,
    /// The flight (the run loop, as `wall_s`).
    pub flight_s: f64,
    /// Peak resident memory of the process, MB (Linux `VmHWM`; 0 where unknown).
    pub peak_memory_mb: f64,
}

/// One drone failure.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct FailureEvent {
    /// Drone index.
    pub drone: usize,
    /// When it failed, s.
    pub time_s: f64,
    /// `hover`, `land` or `fall`.
    pub mode: String,
    /// Where it was at the end of the run, m.
    pub final_position_m: [f64; 3],
}

/// Whether the run starts off its reference (E(0) above 1 mm), so that `t5` and the drop
/// of `H_d` mean something; a swarm that starts on its plan and tracks it (a show) does not.
pub fn converging(m: &Metrics) -> bool {
    m.initial_max_error_m > 1e-3
}

/// Fills the record-derived fields of `m` from the step records of one run.
pub fn reduce(m: &mut Metrics, recs: &[StepRecord], sim_time: f64) {
    let Some(first) = recs.first() else {
        return;
    };
    let last = recs.last().unwrap();
    let e0 = first.e_max;
    m.initial_max_error_m = e0;
    m.final_max_error_m = last.e_max;
    m.final_rms_error_m = last.e_rms;
    m.hamiltonian_initial = first.h_d;
    m.hamiltonian_final = last.h_d;
    // t5: the instant after the last record above 5 % of E(0).
    let limit = CONVERGED_FRACTION * e0;
    m.t5_s = match recs.iter().rposition(|r| r.e_max > limit) {
        None => Some(0.0),
        Some(k) if k + 1 < recs.len() => Some(recs[k + 1].t),
        Some(_) => None,
    };
    let window = if sim_time >= 5.0 * STEADY_WINDOW_S {
        STEADY_WINDOW_S
    } else {
        0.2 * sim_time
    };
    m.steady_state_window_s = window;
    let tail: Vec<f64> = recs
        .iter()
        .filter(|r| r.t >= sim_time - window - 1e-9)
        .map(|r| r.e_max)
        .collect();
    m.steady_state_error_m = tail.iter().sum::<f64>() / tail.len().max(1) as f64;
    let (mut n, mut s, mut s2) = (0u64, 0.0, 0.0);
    let mut dropped = 0u64;
    for r in recs {
        if r.e_max > m.worst_error_m {
            m.worst_error_m = r.e_max;
            m.worst_error_time_s = r.t;
        }
        m.hamiltonian_max = m.hamiltonian_max.max(r.h_d);
        dropped += r.dropped as u64;
        n += r.cmd_rate_count;
        s += r.cmd_rate_sum;
        s2 += r.cmd_rate_sq_sum;
        m.cohesion_max_m = m.cohesion_max_m.max(r.cohesion);
        m.saturated_drone_steps += r.saturated as u64;
        m.filter_drone_periods += r.filtered as u64;
        m.filter_periods += (r.filtered > 0) as u64;
        if r.barrier_min.is_finite() {
            m.barrier_min = Some(
                m.barrier_min
                    .map_or(r.barrier_min, |b: f64| b.min(r.barrier_min)),
            );
        }
    }
    let entries = 2 * m.graph_edges as u64 * recs.len() as u64;
    if entries > 0 {
        m.links_dropped_fraction = dropped as f64 / entries as f64;
    }
    if n > 0 {
        let mean = s / n as f64;
        m.var_vc_dot = (s2 / n as f64 - mean * mean).max(0.0);
    }
    m.hamiltonian_max_excess = f64::NEG_INFINITY;
    for w in recs.windows(2) {
        if w[0].saturated > 0 {
            m.hamiltonian_saturated_steps += 1;
            continue;
        }
        let excess = (w[1].h_d - w[0].h_d) - w[1].dh_bound;
        m.hamiltonian_max_excess = m.hamiltonian_max_excess.max(excess);
        if excess > 0.0 {
            m.hamiltonian_violations += 1;
        }
    }
    if !m.hamiltonian_max_excess.is_finite() {
        m.hamiltonian_max_excess = 0.0;
    }
    m.hamiltonian_monotone = m.hamiltonian_violations == 0;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(t: f64, e: f64, h: f64) -> StepRecord {
        StepRecord {
            t,
            e_max: e,
            h_d: h,
            dh_bound: 0.0,
            ..Default::default()
        }
    }

    #[test]
    fn t5_monotone_and_steady_state() {
        let recs = [
            rec(0.0, 10.0, 5.0),
            rec(1.0, 0.4, 4.0),
            rec(2.0, 0.6, 4.5),
            rec(3.0, 0.2, 1.0),
            rec(4.0, 0.1, 0.5),
        ];
        let mut m = Metrics::default();
        reduce(&mut m, &recs, 5.0);
        assert_eq!(m.t5_s, Some(3.0), "E returned above 5 % at t = 2");
        assert!(!m.hamiltonian_monotone && m.hamiltonian_violations == 1);
        assert!(
            (m.steady_state_error_m - 0.1).abs() < 1e-12,
            "last 20 % of 5 s = last 1 s"
        );
        let mut not = Metrics::default();
        reduce(&mut not, &recs[..3], 3.0);
        assert_eq!(not.t5_s, None);
    }
}
