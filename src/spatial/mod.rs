//! Uniform spatial hashing grid: neighbour queries and the minimum pairwise distance in
//! O(N) expected time, never O(N²).

pub mod closest;
pub mod kept;
pub mod motion;
pub mod nearest;
pub mod regions;

pub use closest::{closest_pair, ClosestSearch};

use glam::DVec3;

/// Points bucketed into cubic cells of side `cell` (m), sorted by cell key.
pub struct Grid {
    /// Cell side, m.
    pub cell: f64,
    origin: DVec3,
    /// (cell key, point index), sorted by key then index.
    pub(crate) entries: Vec<(u64, u32)>,
    /// Open-addressing table of the occupied cells: (key, first entry, end entry), a
    /// power of two at least twice the number of cells (`EMPTY` key: free slot).
    table: Vec<(u64, u32, u32)>,
    /// The occupied cells in key order: (key, first entry, end entry).
    runs: Vec<(u64, u32, u32)>,
}

/// Key of a free slot in the cell table (no cell has it: coordinates use 63 bits).
const EMPTY: u64 = u64::MAX;

/// Slot of `key` in a table of `mask + 1` slots (Fibonacci hashing).
#[inline(always)]
fn slot(key: u64, mask: usize) -> usize {
    (key.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 32) as usize & mask
}

const AXIS_BITS: u32 = 21;
const AXIS_MAX: i64 = (1 << AXIS_BITS) - 1;

/// Axis-aligned bounding box of `points` (min, max); `(0, 0)` when empty.
pub fn bounds(points: &[DVec3]) -> (DVec3, DVec3) {
    if points.is_empty() {
        return (DVec3::ZERO, DVec3::ZERO);
    }
    points.iter().fold((points[0], points[0]), |(lo, hi), p| {
        (lo.min(*p), hi.max(*p))
    })
}

/// The measure (length, area or volume) of the box `points` occupy and its dimension: axes
/// thinner than 1e-6 of the largest are left out.
pub fn occupied(points: &[DVec3]) -> (f64, usize) {
    let (lo, hi) = bounds(points);
    let ext = hi - lo;
    let big = ext.max_element().max(1e-9);
    let axes: Vec<f64> = [ext.x, ext.y, ext.z]
        .into_iter()
        .filter(|e| *e > 1e-6 * big)
        .collect();
    (axes.iter().product::<f64>().max(1e-300), axes.len().max(1))
}

impl Grid {
    /// Builds a grid of cell side `cell` (clamped so that no axis needs more than 2^21 cells).
    pub fn new(points: &[DVec3], cell: f64) -> Self {
        let (lo, hi) = bounds(points);
        let extent = (hi - lo).max_element();
        let cell = cell.max(extent / (AXIS_MAX - 2) as f64).max(1e-9);
        let mut grid = Self {
            cell,
            origin: lo,
            entries: Vec::with_capacity(points.len()),
            table: Vec::new(),
            runs: Vec::new(),
        };
        grid.entries = points
            .iter()
            .enumerate()
            .map(|(i, p)| (grid.key(grid.coords(*p)), i as u32))
            .collect();
        grid.entries.sort_unstable();
        let cells = grid.entries.chunk_by(|a, b| a.0 == b.0).count();
        let size = (2 * cells).next_power_of_two().max(2);
        grid.table = vec![(EMPTY, 0, 0); size];
        let mut start = 0;
        for run in grid.entries.chunk_by(|a, b| a.0 == b.0) {
            let end = start + run.len();
            let mut k = slot(run[0].0, size - 1);
            while grid.table[k].0 != EMPTY {
                k = (k + 1) & (size - 1);
            }
            grid.table[k] = (run[0].0, start as u32, end as u32);
            grid.runs.push(grid.table[k]);
            start = end;
        }
        grid
    }

    /// Integer cell coordinates of a point.
    pub fn coords(&self, p: DVec3) -> [i64; 3] {
        let c = (p - self.origin) / self.cell;
        [c.x as i64, c.y as i64, c.z as i64].map(|v| v.clamp(0, AXIS_MAX))
    }

    fn key(&self, c: [i64; 3]) -> u64 {
        ((c[0] as u64) << (2 * AXIS_BITS)) | ((c[1] as u64) << AXIS_BITS) | c[2] as u64
    }

    /// The occupied cells in key order: (key, first entry, end entry).
    pub fn runs(&self) -> &[(u64, u32, u32)] {
        &self.runs
    }

    /// Point indices of the entries `range` (a run of [`Grid::runs`]).
    pub fn entry_points(&self, range: std::ops::Range<usize>) -> impl Iterator<Item = usize> + '_ {
        self.entries[range].iter().map(|e| e.1 as usize)
    }

    /// Cell coordinates of a key.
    pub fn key_coords(key: u64) -> [i64; 3] {
        let m = AXIS_MAX as u64;
        [
            (key >> (2 * AXIS_BITS)) & m,
            (key >> AXIS_BITS) & m,
            key & m,
        ]
        .map(|v| v as i64)
    }

    /// Every pair of points in the same or adjacent cells whose first cell is one of the
    /// occupied cells `runs` (indices into [`Grid::runs`]): each pair of adjacent cells is
    /// visited once, from the cell whose neighbour lies in the forward half.
    pub fn adjacent_pairs(&self, runs: std::ops::Range<usize>, mut f: impl FnMut(usize, usize)) {
        for &(key, s, e) in &self.runs[runs] {
            let own = s as usize..e as usize;
            for (a, i) in self.entry_points(own.clone()).enumerate() {
                for j in self.entry_points(own.start + a + 1..own.end) {
                    f(i, j);
                }
            }
            let c = Self::key_coords(key);
            for o in closest::FORWARD {
                for j in self.cell_points([c[0] + o[0], c[1] + o[1], c[2] + o[2]]) {
                    for i in self.entry_points(own.clone()) {
                        f(i, j);
                    }
                }
            }
        }
    }

    /// Indices of the points in cell `c` (empty for coordinates outside the grid).
    pub fn cell_points(&self, c: [i64; 3]) -> impl Iterator<Item = usize> + '_ {
        let inside = c.iter().all(|v| (0..=AXIS_MAX).contains(v));
        let (mut start, mut end) = (0, 0);
        if inside && !self.table.is_empty() {
            let key = self.key(c);
            let mask = self.table.len() - 1;
            let mut k = slot(key, mask);
            loop {
                let (kk, s, e) = self.table[k];
                if kk == key {
                    (start, end) = (s as usize, e as usize);
                    break;
                }
                if kk == EMPTY {
                    break;
                }
                k = (k + 1) & mask;
            }
        }
        self.entries[start..end].iter().map(|e| e.1 as usize)
    }

    /// Points in the cells whose Chebyshev distance from `c` is exactly `ring`.
    pub fn ring_points(&self, c: [i64; 3], ring: i64, mut f: impl FnMut(usize)) {
        for dx in -ring..=ring {
            for dy in -ring..=ring {
                for dz in -ring..=ring {
                    if dx.abs().max(dy.abs()).max(dz.abs()) != ring {
                        continue;
                    }
                    for j in self.cell_points([c[0] + dx, c[1] + dy, c[2] + dz]) {
                        f(j);
                    }
                }
            }
        }
    }
}

/// Every pair `(i, j)`, `i < j`, of points closer than `r` (m), through a grid of side `r`
/// whose occupied cells are visited with half of their neighbours (each pair of adjacent
/// cells once); in no particular order.
pub fn pairs_within(points: &[DVec3], r: f64) -> Vec<(usize, usize)> {
    let grid = Grid::new(points, r.max(1e-9));
    let mut out = Vec::new();
    grid.adjacent_pairs(0..grid.runs().len(), |i, j| {
        if points[i].distance_squared(points[j]) < r * r {
            out.push((i.min(j), i.max(j)));
        }
    });
    out
}

/// Brute-force O(N²) minimum distance, for tests and tiny swarms.
pub fn min_separation_brute(points: &[DVec3]) -> Option<(f64, usize, usize)> {
    let mut best: Option<(f64, usize, usize)> = None;
    for i in 0..points.len() {
        for j in i + 1..points.len() {
            let d = points[i].distance(points[j]);
            if best.is_none_or(|b| d < b.0) {
                best = Some((d, i, j));
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    #[test]
    fn grid_min_separation_matches_brute_force() {
        let mut rng = SplitMix64::new(3);
        for n in [2usize, 3, 10, 200, 1500] {
            let pts: Vec<DVec3> = (0..n)
                .map(|_| {
                    DVec3::new(
                        rng.symmetric() * 100.0,
                        rng.symmetric() * 50.0,
                        rng.uniform(),
                    )
                })
                .collect();
            let a = closest_pair(&pts, None).unwrap();
            let b = min_separation_brute(&pts).unwrap();
            assert_eq!(a.0, b.0, "n = {n}");
        }
    }

    #[test]
    fn pairs_within_are_the_brute_force_pairs() {
        let mut rng = SplitMix64::new(9);
        let pts: Vec<DVec3> = (0..700)
            .map(|_| {
                DVec3::new(
                    rng.symmetric() * 40.0,
                    rng.symmetric() * 30.0,
                    rng.uniform(),
                )
            })
            .collect();
        for r in [0.5, 2.0, 7.0] {
            let mut got = pairs_within(&pts, r);
            got.sort_unstable();
            let mut want = Vec::new();
            for i in 0..pts.len() {
                for j in i + 1..pts.len() {
                    if pts[i].distance_squared(pts[j]) < r * r {
                        want.push((i, j));
                    }
                }
            }
            assert_eq!(got, want, "r = {r}");
        }
    }

    #[test]
    fn coincident_points_give_zero() {
        let pts = vec![DVec3::ONE, DVec3::ZERO, DVec3::ONE];
        assert_eq!(closest_pair(&pts, None).unwrap().0, 0.0);
    }
}
