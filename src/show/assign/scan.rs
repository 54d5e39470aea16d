//! Blocked scans of one drone's reduced costs `c_ij - v_j` over every target: the N² passes
//! of the assignment (candidates, pricing) in f64 lanes, exact integers only near the limit.
//!
//! The quantised cost is `c = round(d² / q)`; the scan computes `x = d² / q` in f64, so
//! `|c - x| <= 0.5` plus the rounding of `x` (below 1e-3 quanta for distances under 30 km).
//! A pair whose exact reduced cost is below an integer limit `L` therefore has
//! `x - v_j < L + 1`, and the caller re-checks every such pair exactly: nothing is missed
//! and nothing approximate is kept.

use super::QUANTUM_M2;
use glam::DVec3;

/// Targets per block (the lane loop's length).
const BLOCK: usize = 64;

/// The targets in structure-of-arrays form with their prices as f64 (exact: |v| < 2^53).
pub struct Targets {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    v: Vec<f64>,
}

impl Targets {
    /// The targets `to` at prices `v` (quanta).
    pub fn new(to: &[DVec3], v: &[i64]) -> Self {
        Self {
            x: to.iter().map(|p| p.x).collect(),
            y: to.iter().map(|p| p.y).collect(),
            z: to.iter().map(|p| p.z).collect(),
            v: v.iter().map(|&p| p as f64).collect(),
        }
    }

    /// Calls `hit(j)` for every target whose approximate reduced cost from `a` is below
    /// `limit` (quanta, f64), in target order; `hit` returns the limit for the rest of the
    /// scan (a running K-th best may tighten it).
    pub fn scan(&self, a: DVec3, mut limit: f64, mut hit: impl FnMut(usize) -> f64) {
        let n = self.x.len();
        let inv_q = 1.0 / QUANTUM_M2;
        let mut r = [0.0f64; BLOCK];
        let mut base = 0;
        while base < n {
            let m = (n - base).min(BLOCK);
            let (xs, ys) = (&self.x[base..base + m], &self.y[base..base + m]);
            let (zs, vs) = (&self.z[base..base + m], &self.v[base..base + m]);
            for k in 0..m {
                let (dx, dy, dz) = (xs[k] - a.x, ys[k] - a.y, zs[k] - a.z);
                r[k] = (dx * dx + dy * dy + dz * dz) * inv_q - vs[k];
            }
            let below = r[..m].iter().filter(|&&x| x < limit).count();
            if below > 0 {
                for (k, &x) in r[..m].iter().enumerate() {
                    if x < limit {
                        limit = hit(base + k);
                    }
                }
            }
            base += m;
        }
    }
}
