//! Which mode holds PH's t5 at the seed's gains: t5 measured over a sweep of the cross-track
//! damping rω (rV at the seed's 1) and of the along-track damping rV (rω at the seed's 2),
//! beside each mode's own 5 % time (what t5 would be if all of E(0) lay in that mode).

use super::{fly, variant, GainPair, Options, HEXAGON_LINE};
use crate::control::Law;
use crate::error::Result;

/// One point of the sweep.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DampingRow {
    /// Along-track damping rV, 1/s.
    pub r_v: f64,
    /// Cross-track damping rω, 1/s.
    pub r_omega: f64,
    /// Median t5 over the evaluation seeds, s (null when no seed converged).
    pub t5_median_s: Option<f64>,
    /// The along-track mode `s² + rV s + k1` alone falls to 5 % in this long, s.
    pub along_mode_t5_s: f64,
    /// The cross-track mode `s² + rω s + k1` alone, s.
    pub cross_mode_t5_s: f64,
}

/// rω values of the sweep (rV = 1) and rV values (rω = 2), 1/s.
pub const R_OMEGA: [f64; 5] = [1.0, 1.5, 2.0, 3.0, 4.0];
/// rV values of the sweep (rω = 2), 1/s.
pub const R_V: [f64; 3] = [0.5, 1.0, 2.0];

/// A mode `s² + r s + k` alone: the time its slowest exponential falls to 5 %, s.
pub fn mode_t5(k: f64, r: f64) -> f64 {
    let disc = r * r - 4.0 * k;
    let rate = if disc >= 0.0 {
        0.5 * (r - disc.sqrt())
    } else {
        0.5 * r
    };
    20f64.ln() / rate
}

/// Flies PH at the seed's k1 over both sweeps (every evaluation seed per point).
pub fn sweep(opts: &Options) -> Result<Vec<DampingRow>> {
    let k1 = GainPair::SEED.k1;
    let mut points: Vec<(f64, f64)> = R_OMEGA.iter().map(|&w| (1.0, w)).collect();
    points.extend(R_V.iter().filter(|&&v| v != 1.0).map(|&v| (v, 2.0)));
    let mut rows = Vec::new();
    for (r_v, r_omega) in points {
        let mut t5: Vec<f64> = Vec::new();
        for &seed in &opts.seeds {
            let g = GainPair { k1, r: r_v };
            let sc = variant(HEXAGON_LINE, Law::Ph, g, seed, opts.duration_s, |doc| {
                doc["controller"]["r_omega"] = toml_edit::value(r_omega);
            })?;
            if let Some(t) = fly(&sc, 1000)?.metrics.t5_s {
                t5.push(t);
            }
        }
        let t5 = super::Summary::of(t5);
        let t5_median_s = (t5.count > 0).then_some(t5.median);
        rows.push(DampingRow {
            r_v,
            r_omega,
            t5_median_s,
            along_mode_t5_s: mode_t5(k1, r_v),
            cross_mode_t5_s: mode_t5(k1, r_omega),
        });
    }
    Ok(rows)
}

/// The spread of median t5 over the rows where `fixed` holds (s), or 0 with fewer than two.
fn spread(rows: &[DampingRow], fixed: impl Fn(&DampingRow) -> bool) -> f64 {
    let t: Vec<f64> = rows
        .iter()
        .filter(|r| fixed(r))
        .filter_map(|r| r.t5_median_s)
        .collect();
    let (lo, hi) = t
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if t.len() < 2 {
        0.0
    } else {
        hi - lo
    }
}

/// The mode whose damping moves t5 most: `"cross-track"` or `"along-track"`, with the
/// spreads of t5 over the rω sweep and over the rV sweep (s).
pub fn holder(rows: &[DampingRow]) -> (&'static str, f64, f64) {
    let by_omega = spread(rows, |r| r.r_v == 1.0);
    let by_v = spread(rows, |r| r.r_omega == 2.0);
    let name = if by_omega >= by_v {
        "cross-track"
    } else {
        "along-track"
    };
    (name, by_omega, by_v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(r_v: f64, r_omega: f64, t5: f64) -> DampingRow {
        DampingRow {
            r_v,
            r_omega,
            t5_median_s: Some(t5),
            along_mode_t5_s: 0.0,
            cross_mode_t5_s: 0.0,
        }
    }

    /// The seed's modes: the cross-track one (rω = 2) is the slower, 73 s alone (rate
    /// (2 - √3.68) / 2 = 0.0408/s, ln 20 / rate = 73.37 s).
    #[test]
    fn mode_times_of_the_seed_gains() {
        assert!(
            (mode_t5(0.08, 1.0) - 34.16).abs() < 0.01,
            "{}",
            mode_t5(0.08, 1.0)
        );
        assert!(
            (mode_t5(0.08, 2.0) - 73.37).abs() < 0.01,
            "{}",
            mode_t5(0.08, 2.0)
        );
        // Critical damping: the rate is r / 2.
        assert!((mode_t5(0.25, 1.0) - 2.0 * 20f64.ln()).abs() < 1e-12);
    }

    /// The holder is the mode whose damping moves t5.
    #[test]
    fn holder_follows_the_larger_spread() {
        let rows = [
            row(1.0, 1.0, 20.0),
            row(1.0, 2.0, 31.0),
            row(2.0, 2.0, 30.0),
        ];
        assert_eq!(holder(&rows).0, "cross-track");
        let rows = [
            row(1.0, 1.0, 30.0),
            row(1.0, 2.0, 31.0),
            row(2.0, 2.0, 50.0),
        ];
        assert_eq!(holder(&rows).0, "along-track");
    }
}
