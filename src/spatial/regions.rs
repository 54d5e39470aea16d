//! Regions of a set of points at every scale, for bounds on how far any two of them can
//! have moved relative to each other: the points are grouped in cubes of a given side, then
//! of twice that side, and so on up to the level where every two cubes are neighbours. Two
//! points whose cubes are not neighbours at level `k` were more than level `k`'s side apart;
//! two whose cubes are neighbours moved relative to each other by at most the diagonal of
//! the box of both cubes' displacements. The closest pair's kept list (`kept.rs`) and the
//! safety filter's Verlet lists (`control/verlet.rs`) rest on it.

use super::Grid;
use glam::DVec3;

/// The box of the drones' displacements since the list's positions, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drift {
    lo: DVec3,
    hi: DVec3,
    /// Whether a displacement was not finite.
    bad: bool,
}

impl Default for Drift {
    fn default() -> Self {
        Self {
            lo: DVec3::INFINITY,
            hi: DVec3::NEG_INFINITY,
            bad: false,
        }
    }
}

impl Drift {
    /// One drone's displacement `d`, m.
    #[inline(always)]
    pub fn add(&mut self, d: DVec3) {
        self.lo = self.lo.min(d);
        self.hi = self.hi.max(d);
        self.bad |= !d.is_finite();
    }

    /// Both boxes (the same whatever the order).
    pub fn then(self, o: Drift) -> Drift {
        Drift {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
            bad: self.bad || o.bad,
        }
    }

    /// An upper bound on `|d_i - d_j|` over every two drones, m: the box's diagonal (0 for
    /// no drone; `+inf` if a displacement was not finite).
    pub fn spread(&self) -> f64 {
        self.spread2().sqrt()
    }

    /// The square of [`Drift::spread`], m².
    #[inline(always)]
    pub fn spread2(&self) -> f64 {
        if self.bad {
            return f64::INFINITY;
        }
        if self.lo.x > self.hi.x {
            return 0.0;
        }
        (self.hi - self.lo).length_squared()
    }
}

/// One level of the regions: cells of side `side` (the finest level's cells, whose indices
/// are shifted right by the level).
struct Level {
    /// m.
    side: f64,
    /// Each finest cell's cell at this level (an index into this level's cells).
    of_fine: Vec<u32>,
    /// Cells at this level.
    cells: usize,
    /// Pairs of this level's cells that are the same or adjacent.
    adjacent: Vec<[u32; 2]>,
}

/// Points grouped by regions at every scale (see the module header).
pub struct Regions {
    /// Each point's finest cell (an index into the finest level's cells).
    cell_of: Vec<u32>,
    levels: Vec<Level>,
}

/// The packed key of `c`'s cell `k` levels up.
fn key_up(c: [i64; 3], k: u32) -> u64 {
    let [x, y, z] = c.map(|v| (v >> k) as u64);
    (x << (2 * super::AXIS_BITS)) | (y << super::AXIS_BITS) | z
}

impl Regions {
    /// The regions of `points`, the finest cells of side `side` (m, at least; wider for a
    /// spread beyond the grid's range).
    pub fn new(points: &[DVec3], side: f64) -> Self {
        let grid = Grid::new(points, side);
        let mut cell_of = vec![0u32; points.len()];
        for (r, &(_, s, e)) in grid.runs().iter().enumerate() {
            for i in grid.entry_points(s as usize..e as usize) {
                cell_of[i] = r as u32;
            }
        }
        let fine: Vec<[i64; 3]> = grid.runs().iter().map(|r| Grid::key_coords(r.0)).collect();
        let mut levels = Vec::new();
        for k in 0..super::AXIS_BITS {
            let mut keys: Vec<u64> = fine.iter().map(|&c| key_up(c, k)).collect();
            keys.sort_unstable();
            keys.dedup();
            let index = |key: u64| keys.binary_search(&key).ok();
            let of_fine = fine
                .iter()
                .map(|&c| index(key_up(c, k)).expect("listed") as u32);
            let of_fine: Vec<u32> = of_fine.collect();
            let mut adjacent = Vec::new();
            let (mut lo, mut hi) = ([i64::MAX; 3], [i64::MIN; 3]);
            for (a, &key) in keys.iter().enumerate() {
                adjacent.push([a as u32, a as u32]);
                let c = Grid::key_coords(key);
                for d in 0..3 {
                    (lo[d], hi[d]) = (lo[d].min(c[d]), hi[d].max(c[d]));
                }
                for o in super::closest::FORWARD {
                    let n = [c[0] + o[0], c[1] + o[1], c[2] + o[2]];
                    if n.iter().all(|v| (0..=super::AXIS_MAX).contains(v)) {
                        if let Some(b) = index(key_up(n, 0)) {
                            adjacent.push([a as u32, b as u32]);
                        }
                    }
                }
            }
            levels.push(Level {
                side: grid.cell * (1u64 << k) as f64,
                of_fine,
                cells: keys.len(),
                adjacent,
            });
            // Every two cells of this level are neighbours: no level above adds a pair.
            if (0..3).all(|d| hi[d] - lo[d] <= 1) {
                break;
            }
        }
        Self { cell_of, levels }
    }

    /// Each point's finest cell.
    pub fn cell_of(&self) -> &[u32] {
        &self.cell_of
    }

    /// Finest cells.
    pub fn cells(&self) -> usize {
        self.levels.first().map_or(0, |l| l.cells)
    }

    /// Given each finest cell's box of displacements (`fine`, indexed like
    /// [`Regions::cell_of`]): `(near, excess)`, m. `near` bounds `|d_i - d_j|` for two points
    /// in the same or neighbouring finest cells. `excess` bounds how much nearer than
    /// `apart` (m) any two points that were at least `apart` apart can be now: a pair first
    /// in neighbouring cells at level k was more than level k - 1's side apart (less
    /// rounding: a point near a cell's face may be filed in the next cell).
    pub fn bound(&self, fine: &[Drift], apart: f64) -> (f64, f64) {
        let (mut near, mut excess, mut was) = (0.0f64, 0.0f64, apart);
        for (k, level) in self.levels.iter().enumerate() {
            let mut boxes = vec![Drift::default(); level.cells];
            for (f, &c) in fine.iter().zip(&level.of_fine) {
                boxes[c as usize] = boxes[c as usize].then(*f);
            }
            let moved = level
                .adjacent
                .iter()
                .map(|&[a, b]| boxes[a as usize].then(boxes[b as usize]).spread2())
                .fold(0.0, f64::max)
                .sqrt();
            if k == 0 {
                near = moved;
            }
            excess = excess.max(moved - (was - apart));
            was = was.max(level.side * (1.0 - 1e-9));
        }
        (near, excess)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    #[test]
    fn the_drift_bounds_every_relative_move() {
        let mut rng = SplitMix64::new(4);
        let d: Vec<DVec3> = (0..200)
            .map(|_| 3.0 * DVec3::new(rng.symmetric(), rng.symmetric(), rng.symmetric()))
            .collect();
        let mut drift = Drift::default();
        d.iter().for_each(|x| drift.add(*x));
        let worst = d
            .iter()
            .flat_map(|a| d.iter().map(move |b| a.distance(*b)))
            .fold(0.0, f64::max);
        assert!(worst <= drift.spread() && drift.spread() <= 2.0 * worst);
        assert_eq!(Drift::default().spread(), 0.0);
        let mut bad = Drift::default();
        bad.add(DVec3::new(1.0, 0.0, 0.0));
        bad.add(DVec3::new(f64::NAN, 0.0, 0.0));
        assert_eq!(bad.spread(), f64::INFINITY);
        assert_eq!(drift.then(bad).spread(), f64::INFINITY);
    }
}
