//! The closest pair of points, exactly: an upper bound from an actual pair, then a grid of
//! that side, whose occupied cells are visited with half of their neighbours (each pair of
//! adjacent cells once). The cells split into parts that threads may take in any order:
//! the answer is the least `(d, i, j)`, the same whatever the split.

use super::{bounds, Grid};
use glam::DVec3;
use std::ops::Range;

/// A pair `(distance m, i, j)`, `i < j`.
pub type Pair = (f64, usize, usize);

/// The lesser of two pairs (by distance, then indices).
#[inline(always)]
pub fn least(a: Pair, b: Pair) -> Pair {
    if b.0 < a.0 || (b.0 == a.0 && (b.1, b.2) < (a.1, a.2)) {
        b
    } else {
        a
    }
}

/// The forward half of the 26 neighbour offsets (lexicographically above zero).
pub(crate) const FORWARD: [[i64; 3]; 13] = [
    [0, 0, 1],
    [0, 1, -1],
    [0, 1, 0],
    [0, 1, 1],
    [1, -1, -1],
    [1, -1, 0],
    [1, -1, 1],
    [1, 0, -1],
    [1, 0, 0],
    [1, 0, 1],
    [1, 1, -1],
    [1, 1, 0],
    [1, 1, 1],
];

/// A prepared search over `points`.
pub struct ClosestSearch<'a> {
    points: &'a [DVec3],
    grid: Grid,
    bound: Pair,
}

/// An actual pair close to the closest: neighbours in a coarse grid's sorted order.
fn window_bound(points: &[DVec3]) -> Pair {
    let (lo, hi) = bounds(points);
    let n = points.len() as f64;
    let coarse = Grid::new(points, ((hi - lo).length() / n.cbrt()).max(1e-6));
    let mut best = (f64::INFINITY, 0usize, 1usize);
    for w in coarse.entries.windows(2) {
        let (i, j) = (w[0].1 as usize, w[1].1 as usize);
        best = least(best, (points[i].distance(points[j]), i.min(j), i.max(j)));
    }
    best
}

/// Typical spacing of `points`: the side of the cell that would hold one point over their
/// occupied extent (axes thinner than 1e-6 of the largest are left out).
fn spacing(points: &[DVec3]) -> f64 {
    let (measure, dims) = super::occupied(points);
    (measure / points.len().max(1) as f64).powf(1.0 / dims as f64)
}

/// An actual pair to start from (`points.len() >= 2`): `hint`, a pair that was closest a
/// moment ago, when it is still close (within four typical spacings); otherwise the coarse
/// grid's windows.
pub(crate) fn first_bound(points: &[DVec3], hint: Option<[usize; 2]>) -> Pair {
    let n = points.len();
    let hinted = hint
        .filter(|[i, j]| i != j && *i < n && *j < n)
        .map(|[i, j]| (points[i].distance(points[j]), i.min(j), i.max(j)));
    match hinted {
        Some(h) if h.0 <= 4.0 * spacing(points) => h,
        _ => window_bound(points),
    }
}

impl<'a> ClosestSearch<'a> {
    /// Prepares the search (None for fewer than two points). `hint`, a pair that was
    /// closest a moment ago, gives the bound when it is still close (within four typical
    /// spacings); otherwise the coarse grid's windows do.
    pub fn new(points: &'a [DVec3], hint: Option<[usize; 2]>) -> Option<Self> {
        let n = points.len();
        if n < 2 {
            return None;
        }
        let bound = first_bound(points, hint);
        // Every pair closer than the bound lies in the same or adjacent cells of this side
        // (the margin keeps the bound's own pair there despite rounding).
        let cell = if bound.0 > 0.0 {
            bound.0 * (1.0 + 1e-9)
        } else {
            1.0
        };
        Some(Self {
            grid: Grid::new(points, cell),
            points,
            bound,
        })
    }

    /// Occupied cells (the parts are ranges of them).
    pub fn cells(&self) -> usize {
        if self.bound.0 == 0.0 {
            0
        } else {
            self.grid.runs().len()
        }
    }

    /// The bound: an actual pair, the answer when no closer one is found.
    pub fn bound(&self) -> Pair {
        self.bound
    }

    /// The least pair found from the cells `range` (and the bound's pair).
    pub fn part(&self, range: Range<usize>) -> Pair {
        let pts = self.points;
        let mut best = self.bound;
        let offer = |i: usize, j: usize| {
            let d2 = pts[i].distance_squared(pts[j]);
            if d2 <= best.0 * best.0 {
                best = least(best, (d2.sqrt(), i.min(j), i.max(j)));
            }
        };
        self.grid.adjacent_pairs(range, offer);
        best
    }
}

/// The closest pair of `points` (serial), exactly; `hint` as in [`ClosestSearch::new`].
pub fn closest_pair(points: &[DVec3], hint: Option<[usize; 2]>) -> Option<Pair> {
    let s = ClosestSearch::new(points, hint)?;
    Some(s.part(0..s.cells()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    fn cloud(n: usize, seed: u64) -> Vec<DVec3> {
        let mut rng = SplitMix64::new(seed);
        (0..n)
            .map(|_| {
                let (x, y, z) = (rng.symmetric(), rng.symmetric(), rng.uniform());
                DVec3::new(x * 300.0, y * 200.0, z * 2.0)
            })
            .collect()
    }

    #[test]
    fn any_split_and_any_hint_give_the_brute_force_pair() {
        for (n, seed) in [(2usize, 1u64), (3, 2), (57, 3), (800, 4), (3000, 5)] {
            let pts = cloud(n, seed);
            let brute = crate::spatial::min_separation_brute(&pts).unwrap();
            for hint in [
                None,
                Some([0, 1]),
                Some([n - 1, 0]),
                Some([brute.1, brute.2]),
            ] {
                let s = ClosestSearch::new(&pts, hint).unwrap();
                let whole = s.part(0..s.cells());
                assert_eq!(whole.0, brute.0, "n {n} hint {hint:?}");
                let k = s.cells();
                let split = [0, k / 3, k / 2, k]
                    .windows(2)
                    .map(|w| s.part(w[0]..w[1]))
                    .fold(s.bound(), least);
                assert_eq!(split, whole, "n {n}: a split changed the pair");
            }
        }
    }
}
