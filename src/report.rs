//! Run outputs: `metrics.json`, `telemetry.csv` (both written atomically) and the short
//! human summary printed at the end of a run.

use crate::error::Result;
use crate::io::write_atomic;
use crate::sim::{telemetry, Metrics, RunOutput};
use std::path::Path;

/// Writes `DIR/metrics.json` and `DIR/telemetry.csv`.
pub fn write_outputs(dir: &Path, out: &RunOutput) -> Result<()> {
    let json = serde_json::to_string_pretty(&out.metrics)?;
    write_atomic(&dir.join("metrics.json"), format!("{json}\n").as_bytes())?;
    write_atomic(
        &dir.join("telemetry.csv"),
        telemetry::to_csv(&out.telemetry).as_bytes(),
    )?;
    Ok(())
}

/// Most failures the summary names one by one.
pub const SUMMARY_FAILURES: usize = 10;

/// A few lines a person reads after a run.
pub fn summary(m: &Metrics) -> String {
    summary_at(m, None)
}

/// Where a run's time went, in one line: reading the file (`read_s`, of which the
/// reference, graph and initial deviations), `lambda_2` on its own thread and how long the
/// end waited for it, the backend, the flight, and peak memory (per drone).
pub fn timings(m: &Metrics, read_s: f64) -> String {
    let t = &m.timings;
    format!(
        "timings: read {read_s:.3} s (reference {:.3} s, graph {:.3} s, initial {:.3} s); lambda2 {:.3} s on its own thread (the end waited {:.3} s); backend {:.3} s; flight {:.3} s; peak memory {:.0} MB ({:.1} KB a drone)",
        t.reference_s,
        t.graph_s,
        t.initial_s,
        t.lambda2_s,
        t.lambda2_wait_s,
        t.backend_s,
        t.flight_s,
        t.peak_memory_mb,
        1024.0 * t.peak_memory_mb / m.drones.max(1) as f64
    )
}

/// The error and energy lines: for a run that converges from its start, E(0) -> E, t5 and
/// the drop of `H_d`; for a show (`during` given: where in the show the worst error fell)
/// or a run that starts on its reference, the worst tracking error and when, and the peak
/// of `H_d` with the passivity check — a percentage drop from a zero start means nothing.
fn error_lines(m: &Metrics, during: Option<&str>, mono: &str) -> String {
    // With violations, how far over the bound the worst one went (H_d's own units): a
    // rounding-sized excess reads differently from an energy that rises.
    let excess = if m.hamiltonian_violations > 0 {
        format!(", largest excess {:.2e}", m.hamiltonian_max_excess)
    } else {
        String::new()
    };
    let checks = format!(
        "monotone within the ZOH bound: {mono} ({} violations{excess}, {} saturated periods)",
        m.hamiltonian_violations, m.hamiltonian_saturated_steps
    );
    if during.is_none() && crate::sim::metrics::converging(m) {
        let t5 = m
            .t5_s
            .map_or("not reached (E ends above 5 % of E(0))".to_string(), |t| {
                format!("{t:.2} s")
            });
        let drop =
            100.0 * (1.0 - m.hamiltonian_final / m.hamiltonian_initial.max(f64::MIN_POSITIVE));
        format!(
            "formation error: {e0:.3} m -> {ef:.4} m; t5 = {t5}; steady state {ss:.4} m (last {win:.0} s)\n\
             H_d: {h0:.4e} -> {hf:.4e} ({drop:.3} % drop), {checks}",
            e0 = m.initial_max_error_m,
            ef = m.final_max_error_m,
            ss = m.steady_state_error_m,
            win = m.steady_state_window_s,
            h0 = m.hamiltonian_initial,
            hf = m.hamiltonian_final,
        )
    } else {
        let at = during.map_or(String::new(), |d| format!(", {d}"));
        format!(
            "tracking error: worst {w:.4} m at t = {t:.2} s{at}; at the end {ef:.4} m (RMS {rms:.4} m)\n\
             H_d: peak {hmax:.3e}, {checks}",
            w = m.worst_error_m,
            t = m.worst_error_time_s,
            ef = m.final_max_error_m,
            rms = m.final_rms_error_m,
            hmax = m.hamiltonian_max,
        )
    }
}

/// [`summary`], with where in the show the worst tracking error happened (`during`, e.g.
/// `during the transition to "ring"`).
pub fn summary_at(m: &Metrics, during: Option<&str>) -> String {
    let sep = m
        .min_separation_m
        .map_or("n/a".into(), |d| format!("{d:.3} m"));
    let l2 = match (m.lambda2, m.lambda2_bound) {
        (None, _) => "not computed".into(),
        (Some(l), Some(b)) if b > 0.0 => format!("{l:.4e} (relative error < {b:.0e})"),
        (Some(l), _) => format!("{l:.4e}"),
    };
    let mono = match (&m.hamiltonian_note, m.hamiltonian_monotone) {
        (Some(why), _) => format!("not judged ({why})"),
        (None, true) => "yes".into(),
        (None, false) => "NO".into(),
    };
    let mut world = format!("world: {}", m.world_summary);
    if m.integral_gain > 0.0 {
        world += &format!("; integral action ki = {}", m.integral_gain);
    }
    if m.world_summary != "calm" || m.integral_gain > 0.0 {
        world += &format!("; H checked: {}", m.hamiltonian_kind);
    }
    for f in m.failed_drones.iter().take(SUMMARY_FAILURES) {
        let p = f.final_position_m;
        world += &format!(
            "\nfailure: drone {} at {:.2} s ({}), ended at [{:.1}, {:.1}, {:.1}] m",
            f.drone, f.time_s, f.mode, p[0], p[1], p[2]
        );
    }
    if m.failed_drones.len() > SUMMARY_FAILURES {
        world += &format!(
            "\n... and {} more failures (metrics.json `failed_drones` lists them all)",
            m.failed_drones.len() - SUMMARY_FAILURES
        );
    }
    for c in m.collisions.iter().take(SUMMARY_FAILURES) {
        let p = c.position_m;
        world += &format!(
            "\nCOLLISION: drones {} and {} at {:.2} s, centres {:.3} m apart at [{:.1}, {:.1}, {:.1}] m: both fell",
            c.drones[0], c.drones[1], c.time_s, c.distance_m, p[0], p[1], p[2]
        );
    }
    if m.collisions.len() > SUMMARY_FAILURES {
        world += &format!(
            "\n... and {} more collisions (metrics.json `collisions` lists them all)",
            m.collisions.len() - SUMMARY_FAILURES
        );
    }
    if m.filter != "none" {
        world += &format!(
            "\nsafety filter {}: acted in {} periods ({} drone-periods), worst barrier {}",
            m.filter,
            m.filter_periods,
            m.filter_drone_periods,
            m.barrier_min
                .map_or("n/a (nobody in range)".into(), |b| format!("{b:.3} m/s"))
        );
    }
    if let Some(d) = m.closest_to_failed_m {
        world += &format!("\nclosest a healthy drone came to a failed one: {d:.3} m");
    }
    if let Some(c) = m.components_max {
        world += &format!(
            "\nlive graph: {:.2} % of links down on average, at most {c} component(s), lambda2 min {}",
            100.0 * m.links_dropped_fraction,
            m.lambda2_min.map_or("n/a".into(), |l| format!("{l:.4e}"))
        );
    }
    let battery = m.battery.as_ref().map_or(String::new(), |b| {
        format!(
            "\nbattery: {used:.2} Wh used on average of {cap} Wh, the most {max:.2} Wh (drone {w}): lowest left {left:.1} % (reserve {res} %){landed}",
            used = b.used_mean_wh,
            cap = b.battery_wh,
            max = b.used_max_wh,
            w = b.worst_drone,
            left = b.lowest_left_pct,
            res = b.reserve_pct,
            landed = if b.reserve_landings.is_empty() {
                String::new()
            } else {
                format!(
                    "; {} drone(s) reached the reserve and landed, the first at {:.1} s",
                    b.reserve_landings.len(),
                    b.reserve_landings[0].t_s
                )
            }
        )
    });
    format!(
        "{name}: {n} {veh} drones, {ctl} on {backend}, {sim:.1} s simulated in {wall:.2} s ({rate:.3e} drone-steps/s)\n\
         {world}\n\
         {errors}\n\
         cohesion max {coh:.3} m, min separation {sep}, var(Vc-dot) {var:.4e}; graph: {edges} edges, {comp} component(s), lambda2 {l2}{battery}",
        name = m.scenario,
        n = m.drones,
        veh = m.vehicle,
        ctl = m.controller,
        backend = m.backend,
        sim = m.sim_time_s,
        wall = m.wall_s,
        rate = m.drone_steps_per_s,
        errors = error_lines(m, during, &mono),
        coh = m.cohesion_max_m,
        var = m.var_vc_dot,
        edges = m.graph_edges,
        comp = m.graph_components,
    )
}
