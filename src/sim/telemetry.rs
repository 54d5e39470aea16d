//! Telemetry: one row every `telemetry_every` control steps, written as CSV.

use super::StepRecord;
use std::fmt::Write;

/// One telemetry row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row {
    /// The step's record.
    pub rec: StepRecord,
    /// Minimum separation of the swarm at `rec.t`, m.
    pub min_separation: f64,
}

/// CSV header; the columns and their units.
pub const HEADER: &str = "time_s,hamiltonian,max_error_m,rms_error_m,cohesion_m,min_separation_m,saturated_drones,vc_dot_rms";

/// The telemetry as CSV text.
pub fn to_csv(rows: &[Row]) -> String {
    let mut s = String::with_capacity(64 * (rows.len() + 1));
    s.push_str(HEADER);
    s.push('\n');
    for r in rows {
        let c = &r.rec;
        let rate_rms = if c.cmd_rate_count > 0 {
            (c.cmd_rate_sq_sum / c.cmd_rate_count as f64).sqrt()
        } else {
            0.0
        };
        let _ = writeln!(
            s,
            "{:.4},{:.9e},{:.6},{:.6},{:.6},{:.6},{},{:.6}",
            c.t, c.h_d, c.e_max, c.e_rms, c.cohesion, r.min_separation, c.saturated, rate_rms
        );
    }
    s
}
