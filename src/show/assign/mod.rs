//! Exactly optimal drone-to-target assignment minimising the sum of squared distances
//! (the CAPT assignment of Turpin, Michael & Kumar), fast at 10,000 drones.
//!
//! Method: costs are quantised to integers of [`QUANTUM_M2`] (1e-6 m²), so optimality is
//! exact on them. Coarse to fine: every other drone and every other target along a Z-order
//! curve (an even half, see `spread_subset`) is solved first (recursively, down to 400);
//! its target prices `v`, extended to every target from the nearest
//! sampled one to first order (the potential's gradient at a target is that of the cost at
//! its optimal pair), approximate the dual potentials of the full problem (they are a function of
//! position, whatever N). Each drone's candidates are its [`K_ROW`] targets of least
//! `c_ij - v_j` (a scan of the targets pruned by a 4-D k-d tree, exact: see `scan.rs`). The sparse problem is solved exactly by
//! successive shortest augmenting paths (Dijkstra on reduced costs, Jonker–Volgenant
//! potential updates) started from those prices. Then a *pricing* pass checks dual
//! feasibility over all N² pairs (the same pruned scan, which skips only boxes of targets
//! that provably cannot violate): with `u_i = c_i,σ(i) - v_σ(i)`, the assignment is optimal
//! over every permutation iff `c_ij - v_j >= u_i` for all `i, j` (LP duality). Violating
//! pairs are added, their rows re-augmented, and the check repeated until none is left: the
//! result is proven optimal over all N² pairs, not only over the candidates.
//!
//! "Optimal" means: no permutation has a smaller sum of the quantised costs (integers, so
//! the comparison is exact); with the f64 sums, the optimum is within N/2 quanta
//! (N × 5e-7 m²) of the true one. `SWARMLIGHT_TRACE_ASSIGN=1` prints each pricing round.

mod scan;

use crate::spatial::Grid;
use glam::DVec3;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::time::Instant;

/// Cost quantum, m²: costs are `round(|a - b|² / QUANTUM_M2)` as integers.
pub const QUANTUM_M2: f64 = 1e-6;
const NONE: u32 = u32::MAX;
/// Candidate targets per drone before pricing.
pub const K_ROW: usize = 32;
/// Most violating pairs added per row and pricing round.
const ADD_PER_ROW: usize = 16;
/// Above this many drones, a coarse level is solved first for the prices.
const COARSE_ABOVE: usize = 400;
/// The coarse level holds one drone in this many.
const COARSE_RATIO: usize = 2;

/// An optimal assignment.
#[derive(Clone, Debug)]
pub struct Assignment {
    /// `target_of[i]`: the target of drone `i`.
    pub target_of: Vec<usize>,
    /// Sum of squared distances, m² (f64, from the coordinates).
    pub cost_m2: f64,
    /// Sum of the quantised costs (what is exactly optimal).
    pub cost_quanta: i64,
    /// Pricing rounds until no pair violated dual feasibility (1 = the candidates sufficed).
    pub rounds: usize,
    /// Candidate pairs at the end.
    pub pairs: usize,
    /// Wall time, s.
    pub seconds: f64,
}

/// Quantised squared distance.
#[inline(always)]
pub fn cost(a: DVec3, b: DVec3) -> i64 {
    (a.distance_squared(b) / QUANTUM_M2).round() as i64
}

/// A target's price (quanta) and its label in the current shortest-path search, kept together
/// so that relaxing an edge touches one cache line.
#[derive(Clone, Copy)]
struct Tgt {
    v: i64,
    /// Tentative distance (`i64::MAX`: not reached).
    dist: i64,
    /// Cost of the edge that last relaxed it (the matched cost after a flip).
    pred_c: i64,
    /// The row that last relaxed it.
    pred: u32,
    /// Its distance is final.
    done: bool,
}

impl Tgt {
    /// Unlabelled, price zero.
    const FREE: Tgt = Tgt {
        v: 0,
        dist: i64::MAX,
        pred_c: 0,
        pred: NONE,
        done: false,
    };
}

struct Solver<'a> {
    from: &'a [DVec3],
    to: &'a [DVec3],
    edges: Vec<Vec<(u32, i64)>>,
    /// Each target's price and shortest-path label.
    t: Vec<Tgt>,
    x: Vec<u32>,
    /// `xc[i]`: the cost of row i's matched pair (valid while `x[i]` is set).
    xc: Vec<i64>,
    y: Vec<u32>,
    touched: Vec<u32>,
    ready: Vec<u32>,
    heap: BinaryHeap<Reverse<(i64, u32)>>,
}

/// The optimal assignment of drones at `from` to the targets `to` (same count).
pub fn assign(from: &[DVec3], to: &[DVec3]) -> Assignment {
    assert_eq!(
        from.len(),
        to.len(),
        "assignment needs as many targets as drones"
    );
    let start = Instant::now();
    let (target_of, _, rounds, pairs) = solve(from, to);
    let cost_m2 = target_of
        .iter()
        .enumerate()
        .map(|(i, &j)| from[i].distance_squared(to[j]))
        .sum();
    let cost_quanta = target_of
        .iter()
        .enumerate()
        .map(|(i, &j)| cost(from[i], to[j]))
        .sum();
    Assignment {
        target_of,
        cost_m2,
        cost_quanta,
        rounds,
        pairs,
        seconds: start.elapsed().as_secs_f64(),
    }
}

/// Prices of the targets from a coarse level (zero for small problems).
fn coarse_prices(from: &[DVec3], to: &[DVec3]) -> Vec<i64> {
    let n = from.len();
    if n <= COARSE_ABOVE {
        return vec![0; n];
    }
    let m = n / COARSE_RATIO;
    let (rows, cols) = (spread_subset(from, m), spread_subset(to, m));
    let sub_from: Vec<DVec3> = rows.iter().map(|&i| from[i]).collect();
    let sub_to: Vec<DVec3> = cols.iter().map(|&j| to[j]).collect();
    let (sub_target, v_sub, _, _) = solve(&sub_from, &sub_to);
    let mut source_of = vec![DVec3::ZERO; m];
    for (i, &j) in sub_target.iter().enumerate() {
        source_of[j] = sub_from[i];
    }
    // First-order extension from the nearest sampled target: the potential's gradient at a
    // target b is that of the cost at its optimal pair, d|a - b|²/db = 2 (b - a).
    let grid = Grid::new(&sub_to, cell_for(&sub_to));
    to.iter()
        .map(|p| {
            let j = nearest_one(&grid, &sub_to, *p);
            let b = sub_to[j];
            let slope = 2.0 * (b - source_of[j]).dot(*p - b) / QUANTUM_M2;
            v_sub[j] + slope.round() as i64
        })
        .collect()
}

/// `m` of the points spread evenly over them: every `n / m`-th along a Z-order (Morton)
/// curve. A random subset would do in expectation, but its local densities fluctuate, and
/// the coarse transport, and so its prices, fluctuate with them: measured on the bench's
/// 16k grid-to-sphere transition, the coarse prices then missed the final ones by 575 m²
/// (standard deviation) against neighbouring costs of about 20 m², and the shortest paths
/// spent most of the assignment repairing that.
fn spread_subset(p: &[DVec3], m: usize) -> Vec<usize> {
    let (lo, hi) = crate::spatial::bounds(p);
    let span = (hi - lo).max_element().max(1e-9);
    let scale = ((1u64 << 21) - 1) as f64 / span;
    let spread = |x: f64| -> u64 {
        // The 21 bits of x, two zero bits between each.
        let mut v = (x.clamp(0.0, span) * scale) as u64 & 0x1f_ffff;
        v = (v | v << 32) & 0x1f_0000_0000_ffff;
        v = (v | v << 16) & 0x1f_0000_ff00_00ff;
        v = (v | v << 8) & 0x100f_00f0_0f00_f00f;
        v = (v | v << 4) & 0x10c3_0c30_c30c_30c3;
        (v | v << 2) & 0x1249_2492_4924_9249
    };
    let mut order: Vec<(u64, usize)> = p
        .iter()
        .enumerate()
        .map(|(i, q)| {
            let d = *q - lo;
            (spread(d.x) | spread(d.y) << 1 | spread(d.z) << 2, i)
        })
        .collect();
    order.sort_unstable();
    let n = p.len();
    (0..m).map(|k| order[k * n / m].1).collect()
}

/// Grid cell for about two points per cell over the occupied extent of `p`.
fn cell_for(p: &[DVec3]) -> f64 {
    let (measure, dims) = crate::spatial::occupied(p);
    (2.0 * measure / p.len().max(1) as f64).powf(1.0 / dims as f64)
}

/// Index of the point of `pts` (bucketed in `grid`) nearest to `q`.
fn nearest_one(grid: &Grid, pts: &[DVec3], q: DVec3) -> usize {
    let c = grid.coords(q);
    let mut best = (f64::INFINITY, 0usize);
    let mut ring = 0i64;
    loop {
        grid.ring_points(c, ring, |j| {
            let d = q.distance_squared(pts[j]);
            if d < best.0 {
                best = (d, j);
            }
        });
        // A point found at ring r is within (r + 1) cells; any closer one lies within ring
        // r + 1 or r + 2 (the query may sit anywhere in its cell, or outside the grid).
        if best.0.is_finite() && (ring as f64 - 1.0) * grid.cell > best.0.sqrt() {
            return best.1;
        }
        if ring > (1 << 21) {
            return best.1;
        }
        ring += 1;
    }
}

/// Each drone's `K_ROW` targets of least `c_ij - v_j` (ties by target), over all N² pairs
/// (pruned by the k-d tree of `scan.rs`; both cores).
fn candidates(from: &[DVec3], to: &[DVec3], v: &[i64]) -> Vec<Vec<(u32, i64)>> {
    let targets = scan::Targets::new(to, v);
    crate::par::map(from.len(), |i| {
        let mut best: Vec<(i64, u32, i64)> = Vec::with_capacity(K_ROW + 1);
        targets.scan(from[i], f64::INFINITY, |j| {
            let c = cost(from[i], to[j]);
            let r = c - v[j];
            keep_least(&mut best, K_ROW, (r, j as u32, c));
            if best.len() < K_ROW {
                f64::INFINITY
            } else {
                best[K_ROW - 1].0 as f64 + 1.0
            }
        });
        best.into_iter().map(|e| (e.1, e.2)).collect()
    })
}

/// Keeps `list` the `k` least `(key, target, cost)` entries seen, sorted by (key, target):
/// the same `k` whatever order the scan offers them in.
fn keep_least(list: &mut Vec<(i64, u32, i64)>, k: usize, e: (i64, u32, i64)) {
    if list.len() < k || (e.0, e.1) < (list[k - 1].0, list[k - 1].1) {
        let at = list.partition_point(|x| (x.0, x.1) < (e.0, e.1));
        list.insert(at, e);
        list.truncate(k);
    }
}

/// Solves exactly: (target of each drone, target prices, pricing rounds, candidate pairs).
fn solve(from: &[DVec3], to: &[DVec3]) -> (Vec<usize>, Vec<i64>, usize, usize) {
    let n = from.len();
    let v0 = coarse_prices(from, to);
    let mut s = Solver {
        from,
        to,
        edges: candidates(from, to, &v0),
        t: v0.iter().map(|&v| Tgt { v, ..Tgt::FREE }).collect(),
        x: vec![NONE; n],
        xc: vec![0; n],
        y: vec![NONE; n],
        touched: Vec::new(),
        ready: Vec::new(),
        heap: BinaryHeap::new(),
    };
    // Jonker–Volgenant augmenting row reduction (an auction without epsilon): a free row
    // takes its best target and lowers that target's price by its margin over the second
    // best, displacing the previous holder. The matched target stays each row's minimum
    // reduced cost, as the shortest-path phase requires; what is left free goes there.
    let mut free = s.reduce_rows((0..n).collect());
    let mut rounds = 0;
    let trace = std::env::var_os("SWARMLIGHT_TRACE_ASSIGN").is_some();
    loop {
        rounds += 1;
        let t0 = Instant::now();
        let nfree = free.len();
        for &f in &free {
            while !s.augment(f) {
                // No free target reachable through the candidates: give this row its next
                // best targets by reduced cost.
                s.widen(f);
            }
        }
        let t1 = Instant::now();
        let violations = s.pricing();
        if trace {
            eprintln!(
                "n {n} round {rounds}: {nfree} augmentations {:.3} s, pricing {:.3} s, {} rows violate",
                (t1 - t0).as_secs_f64(),
                t1.elapsed().as_secs_f64(),
                violations.len()
            );
        }
        if violations.is_empty() {
            break;
        }
        free.clear();
        for (i, add) in violations {
            s.edges[i].extend(add);
            let j = s.x[i];
            s.x[i] = NONE;
            s.y[j as usize] = NONE;
            free.push(i);
        }
    }
    let target_of = s.x.iter().map(|&j| j as usize).collect();
    let pairs = s.edges.iter().map(|e| e.len()).sum();
    let v = s.t.iter().map(|t| t.v).collect();
    (target_of, v, rounds, pairs)
}

impl Solver<'_> {
    /// Augments from the free row `f` along a shortest path of reduced costs to a free
    /// target; false when none is reachable through the candidate pairs.
    fn augment(&mut self, f: usize) -> bool {
        self.heap.clear();
        self.ready.clear();
        for &(j, c) in &self.edges[f] {
            let d = c - self.t[j as usize].v;
            relax(&mut self.t, &mut self.touched, &mut self.heap, (j, d, c), f);
        }
        let mut end = None;
        while let Some(Reverse((d, j))) = self.heap.pop() {
            let ju = j as usize;
            if self.t[ju].done || d != self.t[ju].dist {
                continue;
            }
            self.t[ju].done = true;
            self.ready.push(j);
            let i = self.y[ju];
            if i == NONE {
                end = Some((j, d));
                break;
            }
            let iu = i as usize;
            let ui = self.xc[iu] - self.t[ju].v;
            for &(k, c) in &self.edges[iu] {
                if !self.t[k as usize].done {
                    let nd = d + (c - self.t[k as usize].v) - ui;
                    relax(
                        &mut self.t,
                        &mut self.touched,
                        &mut self.heap,
                        (k, nd, c),
                        iu,
                    );
                }
            }
        }
        let ok = if let Some((jstar, big_d)) = end {
            for &j in &self.ready {
                self.t[j as usize].v += self.t[j as usize].dist - big_d;
            }
            let mut j = jstar;
            loop {
                let i = self.t[j as usize].pred;
                self.y[j as usize] = i;
                let prev = self.x[i as usize];
                self.x[i as usize] = j;
                self.xc[i as usize] = self.t[j as usize].pred_c;
                if i as usize == f {
                    break;
                }
                j = prev;
            }
            true
        } else {
            false
        };
        for &j in &self.touched {
            self.t[j as usize].dist = i64::MAX;
            self.t[j as usize].done = false;
            self.t[j as usize].pred = NONE;
        }
        self.touched.clear();
        ok
    }

    /// Augmenting row reduction over `rows` (at most a few steps per row); returns the rows
    /// left free.
    fn reduce_rows(&mut self, rows: Vec<usize>) -> Vec<usize> {
        let limit = 100 * rows.len() + 16;
        let mut queue: std::collections::VecDeque<usize> = rows.into();
        let mut left = Vec::new();
        let mut steps = 0;
        while let Some(i) = queue.pop_front() {
            steps += 1;
            if steps > limit {
                left.push(i);
                left.extend(queue.drain(..));
                break;
            }
            let (mut u1, mut j1, mut u2, mut j2) = (i64::MAX, NONE, i64::MAX, NONE);
            let (mut c1, mut c2) = (0i64, 0i64);
            for &(j, c) in &self.edges[i] {
                let r = c - self.t[j as usize].v;
                if r < u1 {
                    (u2, j2, c2, u1, j1, c1) = (u1, j1, c1, r, j, c);
                } else if r < u2 {
                    (u2, j2, c2) = (r, j, c);
                }
            }
            if j1 == NONE {
                left.push(i);
                continue;
            }
            let mut k = self.y[j1 as usize];
            let strict = u1 < u2 && u2 != i64::MAX;
            if strict {
                self.t[j1 as usize].v -= u2 - u1;
            } else if k != NONE && j2 != NONE {
                (j1, c1) = (j2, c2);
                k = self.y[j1 as usize];
            }
            self.x[i] = j1;
            self.xc[i] = c1;
            self.y[j1 as usize] = i as u32;
            if k != NONE {
                self.x[k as usize] = NONE;
                if strict {
                    queue.push_front(k as usize);
                } else {
                    queue.push_back(k as usize);
                }
            }
        }
        left
    }

    /// Adds to row `f` its best `2 K_ROW` targets by reduced cost that it lacks.
    fn widen(&mut self, f: usize) {
        let have: std::collections::HashSet<u32> = self.edges[f].iter().map(|e| e.0).collect();
        let mut more: Vec<(i64, u32, i64)> = self
            .to
            .iter()
            .enumerate()
            .filter(|(j, _)| !have.contains(&(*j as u32)))
            .map(|(j, b)| {
                let c = cost(self.from[f], *b);
                (c - self.t[j].v, j as u32, c)
            })
            .collect();
        more.sort_unstable();
        more.truncate(2 * K_ROW.max(have.len()));
        self.edges[f].extend(more.into_iter().map(|e| (e.1, e.2)));
    }

    /// Every row's most violating pairs over all N² (empty: the assignment is optimal).
    fn pricing(&self) -> Vec<(usize, Vec<(u32, i64)>)> {
        let v: Vec<i64> = self.t.iter().map(|t| t.v).collect();
        let targets = scan::Targets::new(self.to, &v);
        let rows = crate::par::map(self.from.len(), |i| {
            let ji = self.x[i] as usize;
            let ui = cost(self.from[i], self.to[ji]) - self.t[ji].v;
            // The ADD_PER_ROW most violating pairs, kept sorted by (violation, target) as the
            // scan goes: the pairs a full sort of every violation would keep, in any order.
            let mut worst: Vec<(i64, u32, i64)> = Vec::with_capacity(ADD_PER_ROW + 1);
            targets.scan(self.from[i], ui as f64 + 1.0, |j| {
                let c = cost(self.from[i], self.to[j]);
                let r = c - self.t[j].v - ui;
                if r < 0 {
                    keep_least(&mut worst, ADD_PER_ROW, (r, j as u32, c));
                }
                let bar = if worst.len() < ADD_PER_ROW {
                    0
                } else {
                    worst[ADD_PER_ROW - 1].0
                };
                (bar + ui) as f64 + 1.0
            });
            worst.into_iter().map(|w| (w.1, w.2)).collect::<Vec<_>>()
        });
        rows.into_iter()
            .enumerate()
            .filter(|(_, w)| !w.is_empty())
            .collect()
    }
}

#[inline(always)]
fn relax(
    t: &mut [Tgt],
    touched: &mut Vec<u32>,
    heap: &mut BinaryHeap<Reverse<(i64, u32)>>,
    (j, d, c): (u32, i64, i64),
    from_row: usize,
) {
    let tj = &mut t[j as usize];
    if d < tj.dist {
        if tj.dist == i64::MAX {
            touched.push(j);
        }
        tj.dist = d;
        tj.pred = from_row as u32;
        tj.pred_c = c;
        heap.push(Reverse((d, j)));
    }
}

/// Exact O(N³) Hungarian method on the same quantised costs (an independent check for tests
/// and small swarms).
pub fn hungarian(from: &[DVec3], to: &[DVec3]) -> Vec<usize> {
    let n = from.len();
    let (mut u, mut v) = (vec![0i64; n + 1], vec![0i64; n + 1]);
    let (mut p, mut way) = (vec![0usize; n + 1], vec![0usize; n + 1]);
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0;
        let mut minv = vec![i64::MAX; n + 1];
        let mut used = vec![false; n + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let (mut delta, mut j1) = (i64::MAX, 0);
            for j in 1..=n {
                if !used[j] {
                    let cur = cost(from[i0 - 1], to[j - 1]) - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=n {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut target_of = vec![0; n];
    for j in 1..=n {
        target_of[p[j] - 1] = j - 1;
    }
    target_of
}
