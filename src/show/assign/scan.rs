//! Scans of one drone's reduced costs `c_ij - v_j` over the targets (the candidates and the
//! pricing passes of the assignment), pruned by a 4-D k-d tree so that a scan visits the
//! targets near its limit, not all N.
//!
//! **The lift.** With prices in m², `w_j = v_j q`, and `W = max_j w_j`, give target `j` a
//! fourth coordinate `h_j = sqrt(W - w_j)`. Then `|a - b_j|² - w_j = |(a, 0) - (b_j, h_j)|² - W`:
//! the reduced cost is a squared distance in four dimensions less a constant, and a box of
//! the tree bounds the reduced cost of every target in it from below.
//!
//! **Exactness.** The quantised cost is `c = round(d² / q)`; a scan computes `x = d² / q - v_j`
//! in f64, so `|c - v_j - x| <= 0.5` plus the rounding of `x` (below 1e-3 quanta for
//! distances under 30 km). A pair whose exact reduced cost is below an integer limit `L`
//! therefore has `x < L + 1`, and the caller re-checks every such pair exactly. A box is
//! skipped only when its bound, less a margin for the rounding of the lift, is at or above
//! the limit: nothing is missed and nothing approximate is kept.

use super::QUANTUM_M2;
use glam::DVec3;

/// Targets per leaf.
const LEAF: usize = 32;

/// A node's box in the lifted space and its children (`lo..hi` of the permuted targets).
#[derive(Clone, Copy)]
struct Node {
    min: [f64; 4],
    max: [f64; 4],
    lo: u32,
    hi: u32,
    /// Children, or `u32::MAX` for a leaf.
    left: u32,
    right: u32,
}

/// The targets at their prices, in tree order (structure of arrays).
pub struct Targets {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    v: Vec<f64>,
    /// Original index of each target in tree order.
    index: Vec<u32>,
    nodes: Vec<Node>,
    /// `W / q`, quanta.
    top: f64,
    /// The largest `|v_j|` and `|W / q|`, quanta (the scale of the lift's rounding).
    scale: f64,
}

impl Targets {
    /// The targets `to` at prices `v` (quanta).
    pub fn new(to: &[DVec3], v: &[i64]) -> Self {
        let top_q = v.iter().copied().max().unwrap_or(0) as f64;
        let lift = |j: usize| -> [f64; 4] {
            let b = to[j];
            let h = ((top_q - v[j] as f64) * QUANTUM_M2).max(0.0).sqrt();
            [b.x, b.y, b.z, h]
        };
        let pts: Vec<[f64; 4]> = (0..to.len()).map(lift).collect();
        let mut order: Vec<u32> = (0..to.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * to.len() / LEAF + 2);
        if !to.is_empty() {
            build(&pts, &mut order, 0, &mut nodes);
        }
        Self {
            x: order.iter().map(|&j| to[j as usize].x).collect(),
            y: order.iter().map(|&j| to[j as usize].y).collect(),
            z: order.iter().map(|&j| to[j as usize].z).collect(),
            v: order.iter().map(|&j| v[j as usize] as f64).collect(),
            index: order,
            nodes,
            top: top_q,
            scale: v.iter().map(|p| p.unsigned_abs()).max().unwrap_or(0) as f64 + top_q.abs(),
        }
    }

    /// Calls `hit(j)` for every target whose approximate reduced cost from `a` is below
    /// `limit` (quanta, f64); `hit` returns the limit for the rest of the scan (a running
    /// K-th best may tighten it). The order of the calls is the tree's, so callers break
    /// ties by target index themselves.
    pub fn scan(&self, a: DVec3, mut limit: f64, mut hit: impl FnMut(usize) -> f64) {
        if self.nodes.is_empty() {
            return;
        }
        let inv_q = 1.0 / QUANTUM_M2;
        let q = [a.x, a.y, a.z, 0.0];
        let bound = |n: &Node| -> f64 {
            let mut d2 = 0.0;
            for ((lo, hi), qk) in n.min.iter().zip(&n.max).zip(&q) {
                let e = (lo - qk).max(qk - hi).max(0.0);
                d2 += e * e;
            }
            let b = d2 * inv_q - self.top;
            // The lift rounds h (and so W - w_j) to about 1e-16 of W and of d²: the margin.
            b - 1e-9 * (self.scale + d2 * inv_q) - 1e-3
        };
        let mut stack: Vec<(u32, f64)> = vec![(0, bound(&self.nodes[0]))];
        while let Some((id, lb)) = stack.pop() {
            if lb >= limit {
                continue;
            }
            let n = self.nodes[id as usize];
            if n.left == u32::MAX {
                for k in n.lo as usize..n.hi as usize {
                    let (dx, dy, dz) = (self.x[k] - a.x, self.y[k] - a.y, self.z[k] - a.z);
                    let r = (dx * dx + dy * dy + dz * dz) * inv_q - self.v[k];
                    if r < limit {
                        limit = hit(self.index[k] as usize);
                    }
                }
                continue;
            }
            let (l, r) = (n.left, n.right);
            let (bl, br) = (
                bound(&self.nodes[l as usize]),
                bound(&self.nodes[r as usize]),
            );
            // The nearer child last, so it is popped first.
            if bl <= br {
                stack.push((r, br));
                stack.push((l, bl));
            } else {
                stack.push((l, bl));
                stack.push((r, br));
            }
        }
    }
}

/// Builds the subtree over `order[..]` (offset `base` in the whole order); returns its id.
fn build(pts: &[[f64; 4]], order: &mut [u32], base: usize, nodes: &mut Vec<Node>) -> u32 {
    let mut min = [f64::INFINITY; 4];
    let mut max = [f64::NEG_INFINITY; 4];
    for &j in order.iter() {
        for ((lo, hi), p) in min.iter_mut().zip(max.iter_mut()).zip(&pts[j as usize]) {
            *lo = lo.min(*p);
            *hi = hi.max(*p);
        }
    }
    let id = nodes.len() as u32;
    nodes.push(Node {
        min,
        max,
        lo: base as u32,
        hi: (base + order.len()) as u32,
        left: u32::MAX,
        right: u32::MAX,
    });
    if order.len() > LEAF {
        let axis = (0..4)
            .max_by(|&a, &b| (max[a] - min[a]).total_cmp(&(max[b] - min[b])))
            .unwrap_or(0);
        let mid = order.len() / 2;
        order.select_nth_unstable_by(mid, |&a, &b| {
            pts[a as usize][axis].total_cmp(&pts[b as usize][axis])
        });
        let (lo, hi) = order.split_at_mut(mid);
        let left = build(pts, lo, base, nodes);
        let right = build(pts, hi, base + mid, nodes);
        nodes[id as usize].left = left;
        nodes[id as usize].right = right;
    }
    id
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// Every target below the limit is reported, and only those, whatever the prices: the
    /// tree against a brute-force pass, with prices that tilt and bend the cost (as a long
    /// transition's do) and limits from tight to loose.
    #[test]
    fn scan_reports_exactly_the_targets_below_the_limit() {
        let mut rng = SplitMix64::new(17);
        let to: Vec<DVec3> = (0..3000)
            .map(|_| {
                DVec3::new(
                    rng.symmetric() * 300.0,
                    rng.symmetric() * 80.0,
                    rng.symmetric() * 5.0,
                )
            })
            .collect();
        let shift = DVec3::new(400.0, -50.0, 60.0);
        let v: Vec<i64> = to
            .iter()
            .map(|b| {
                let w = 2.0 * shift.dot(*b) + 0.01 * b.x * b.x + 50.0 * rng.symmetric();
                (w / QUANTUM_M2).round() as i64
            })
            .collect();
        let t = Targets::new(&to, &v);
        let reduced = |a: DVec3, j: usize| a.distance_squared(to[j]) / QUANTUM_M2 - v[j] as f64;
        let mut reported = 0;
        for k in 0..200 {
            let a = DVec3::new(rng.symmetric() * 400.0, rng.symmetric() * 100.0, 30.0);
            let mut all: Vec<f64> = (0..to.len()).map(|j| reduced(a, j)).collect();
            all.sort_by(f64::total_cmp);
            // From the row's minimum to its 500th value.
            let limit = all[[0, 1, 5, 40, 500][k % 5]] + 1.0;
            let mut hits: Vec<usize> = Vec::new();
            t.scan(a, limit, |j| {
                hits.push(j);
                limit
            });
            hits.sort_unstable();
            let brute: Vec<usize> = (0..to.len()).filter(|&j| reduced(a, j) < limit).collect();
            assert_eq!(hits, brute, "query {k} at {a}, limit {limit}");
            reported += hits.len();
        }
        assert!(
            reported >= 200 * 100,
            "{reported} hits: the limits are too tight to test"
        );
    }
}
