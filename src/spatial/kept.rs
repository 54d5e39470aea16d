//! The closest pair kept from one sample to the next, exactly: the pairs within a reach of
//! the closest at the last full search are listed with the positions then; at a later
//! sample the least listed pair is the closest of all while no unlisted pair can have come
//! nearer. An unlisted pair was at least `reach` apart, and two drones' relative position
//! changed by `|d_i - d_j|` (`d_k`: drone k's displacement since the list). That is bounded
//! region by region: the drones are grouped in cells of a few reaches, then of twice that
//! side, and so on up; for two drones whose cells are first neighbours at some level, by
//! the diagonal of the box of both cells' displacements, while they were more than the
//! level below's side apart. A swarm that holds, drifts, flies in lockstep or moves
//! smoothly (a transition's neighbours move alike) keeps its list far longer than one
//! bound for the whole swarm would let it.

use super::closest::{first_bound, least, Pair};
use super::regions::{Drift, Regions};
use super::Grid;
use glam::DVec3;
use std::ops::Range;

/// Pairs within `(1 + CLOSE_SKIN)` times the closest distance are listed (a hexagonal or
/// square lattice lists its nearest neighbours, not the next ring at √3 or √2 spacings).
pub const CLOSE_SKIN: f64 = 0.3;

/// A list is rebuilt (rather than a plain search run) only when the drift per sample since
/// the last search would let it hold this many samples: a search for the list tests
/// `(1 + CLOSE_SKIN)³` as many pairs as a plain one.
pub const HOLD_SAMPLES: f64 = 3.0;

/// The finest regions are cubes of this many times the list's reach (or the closest
/// distance); each level above doubles the side.
const REGION_REACHES: f64 = 2.0;

/// The kept list (empty until the first search).
#[derive(Default)]
pub struct CloseList {
    /// Positions at the last search, m (empty before the first).
    base: Vec<DVec3>,
    /// Samples since then.
    age: u32,
    /// The pairs `i < j` closer than `reach` then.
    pairs: Vec<[u32; 2]>,
    /// m (0: nothing listed, the last search was a plain one).
    reach: f64,
    /// The positions' regions.
    regions: Option<Regions>,
}

impl CloseList {
    /// The listed pairs.
    pub fn pairs(&self) -> usize {
        self.pairs.len()
    }

    /// The least of the listed pairs `range` at `points` (None for none).
    pub fn least_in(&self, points: &[DVec3], range: Range<usize>) -> Option<Pair> {
        let mut best: Option<Pair> = None;
        for &[i, j] in &self.pairs[range] {
            let (i, j) = (i as usize, j as usize);
            let d2 = points[i].distance_squared(points[j]);
            if best.is_none_or(|b| d2 <= b.0 * b.0) {
                let p = (d2.sqrt(), i, j);
                best = Some(best.map_or(p, |b| least(b, p)));
            }
        }
        best
    }

    /// How much nearer than `reach` an unlisted pair can be at `points` (m; `+inf` before
    /// the first search or for other points). Two drones' relative position changed by
    /// `|d_i - d_j|` (`d_k`: drone k's displacement since the list); for drones in the same
    /// or neighbouring regions that is at most the diagonal of the box of both regions'
    /// displacements; drones in other regions were more than a region's side apart, and
    /// moved by at most the diagonal of the box of all displacements.
    pub fn excess(&self, points: &[DVec3]) -> f64 {
        let Some(r) = self
            .regions
            .as_ref()
            .filter(|_| self.base.len() == points.len())
        else {
            return f64::INFINITY;
        };
        let mut fine = vec![Drift::default(); r.cells()];
        for (i, &c) in r.cell_of().iter().enumerate() {
            fine[c as usize].add(points[i] - self.base[i]);
        }
        r.bound(&fine, self.reach).1
    }

    /// Whether `best`, the least listed pair now, is the closest pair of all, where an
    /// unlisted pair may be `excess` nearer than the reach ([`CloseList::excess`]): every
    /// unlisted pair is now at least `reach - excess` apart (less a margin for the rounding
    /// of both measurements), and `best` is strictly closer. Counts the sample when it holds.
    pub fn holds(&mut self, best: Option<Pair>, excess: f64) -> bool {
        let floor = self.reach - excess * (1.0 + 1e-12) - 1e-9 * (1.0 + self.reach);
        let ok = best.is_some_and(|b| b.0 < floor);
        self.age += ok as u32;
        ok
    }

    /// Whether a search should list pairs again: the excess per sample since the last search
    /// (`excess`, over `age + 1` samples) would keep a list of the closest distance `near`
    /// (m) for [`HOLD_SAMPLES`] samples. True before the first search.
    pub fn worth_listing(&self, excess: f64, near: f64) -> bool {
        if self.base.is_empty() {
            return true;
        }
        let per_sample = excess / (self.age + 1) as f64;
        HOLD_SAMPLES * per_sample < CLOSE_SKIN * near
    }

    /// After a search at `points` that found the closest pair `near` m apart: the pairs it
    /// listed within `reach` (m; none and 0 for a plain search).
    pub fn set(&mut self, points: &[DVec3], pairs: Vec<[u32; 2]>, reach: f64, near: f64) {
        self.base.clear();
        self.base.extend_from_slice(points);
        self.pairs = pairs;
        self.reach = reach;
        self.age = 0;
        let side = REGION_REACHES * reach.max(near);
        self.regions = Some(Regions::new(points, if side > 0.0 { side } else { 1.0 }));
    }
}

/// A search of `points` that lists every pair within `(1 + CLOSE_SKIN)` times a bound on
/// the closest distance; its cells split into parts that threads may take in any order.
pub struct ListSearch<'a> {
    points: &'a [DVec3],
    grid: Grid,
    bound: Pair,
    /// m.
    pub reach: f64,
}

impl<'a> ListSearch<'a> {
    /// Prepares the search (None for fewer than two points); `hint` as in
    /// [`super::ClosestSearch::new`].
    pub fn new(points: &'a [DVec3], hint: Option<[usize; 2]>) -> Option<Self> {
        if points.len() < 2 {
            return None;
        }
        let bound = first_bound(points, hint);
        // Every pair closer than the reach lies in the same or adjacent cells of that side;
        // the bound's own pair is closer (the margin keeps it so despite rounding).
        let reach = bound.0 * (1.0 + CLOSE_SKIN);
        let cell = if reach > 0.0 { reach } else { 1.0 };
        Some(Self {
            grid: Grid::new(points, cell),
            points,
            bound,
            reach,
        })
    }

    /// Occupied cells (none when the bound is a coincident pair: that is the answer).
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

    /// The least pair of the cells `range` (and the bound's), and their pairs within the
    /// reach appended to `out`.
    pub fn part(&self, range: Range<usize>, out: &mut Vec<[u32; 2]>) -> Pair {
        let (pts, r2) = (self.points, self.reach * self.reach);
        let mut best = self.bound;
        self.grid.adjacent_pairs(range, |i, j| {
            let d2 = pts[i].distance_squared(pts[j]);
            if d2 < r2 {
                let (a, b) = (i.min(j), i.max(j));
                out.push([a as u32, b as u32]);
                if d2 <= best.0 * best.0 {
                    best = least(best, (d2.sqrt(), a, b));
                }
            }
        });
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;
    use crate::spatial::{closest_pair, min_separation_brute};

    /// The serial use of the list, as the CPU backend's sample does it in parts.
    fn kept(list: &mut CloseList, pts: &[DVec3], last: Option<Pair>) -> (Pair, bool) {
        let excess = list.excess(pts);
        let best = list.least_in(pts, 0..list.pairs());
        if list.holds(best, excess) {
            return (best.unwrap(), true);
        }
        let hint = last.map(|p| [p.1, p.2]);
        if list.worth_listing(excess, last.map_or(0.0, |p| p.0)) {
            let s = ListSearch::new(pts, hint).unwrap();
            let mut pairs = Vec::new();
            let k = s.cells();
            // Two parts, as two threads would take them.
            let a = s.part(0..k / 2, &mut pairs);
            let b = s.part(k / 2..k, &mut pairs);
            let best = least(a, b);
            list.set(pts, pairs, s.reach, best.0);
            (best, false)
        } else {
            let best = closest_pair(pts, hint).unwrap();
            list.set(pts, Vec::new(), 0.0, best.0);
            (best, false)
        }
    }

    /// Over swarms that drift in lockstep, hold with jitter, rotate, cross, contract and
    /// jump, the kept pair is the brute force's at every sample, and the list is used on
    /// most samples of the lockstep ones.
    #[test]
    fn the_kept_pair_is_the_brute_force_pair_at_every_sample() {
        let mut rng = SplitMix64::new(21);
        let n = 600;
        // A jittered square lattice, 2 m apart, in a vertical plane.
        let start: Vec<DVec3> = (0..n)
            .map(|k| {
                let (a, b) = ((k % 30) as f64, (k / 30) as f64);
                DVec3::new(0.0, 2.0 * a, 2.0 * b)
                    + 0.3 * DVec3::new(rng.symmetric(), rng.symmetric(), rng.symmetric())
            })
            .collect();
        let vel: Vec<DVec3> = (0..n)
            .map(|_| DVec3::new(rng.symmetric(), rng.symmetric(), rng.symmetric()))
            .collect();
        type Motion = Box<dyn Fn(usize, f64, DVec3) -> DVec3>;
        let motions: Vec<(&str, Motion, bool)> = vec![
            (
                "lockstep drift, 1.5 m a sample",
                Box::new(|_, t, p| p + DVec3::new(1.5, 0.3, -0.2) * t),
                true,
            ),
            (
                "holding, 2 cm of jitter a sample",
                Box::new(move |k, t, p| p + 0.02 * (t * 0.7 + k as f64).sin() * vel[k]),
                true,
            ),
            (
                "rotating about the x axis",
                Box::new(|_, t, p| {
                    let (s, c) = (0.05 * t).sin_cos();
                    DVec3::new(p.x, c * p.y - s * p.z, s * p.y + c * p.z)
                }),
                false,
            ),
            (
                "two halves crossing",
                Box::new(|k, t, p| {
                    p + DVec3::new(if k % 2 == 0 { 0.4 } else { -0.4 } * t, 0.0, 0.0)
                }),
                false,
            ),
            (
                "contracting towards a point",
                Box::new(|_, t, p| p * (1.0 - 0.02 * t)),
                false,
            ),
        ];
        for (name, motion, lockstep) in motions {
            let mut list = CloseList::default();
            let (mut last, mut used) = (None, 0);
            for s in 0..40 {
                let t = s as f64;
                let mut pts: Vec<DVec3> = start
                    .iter()
                    .enumerate()
                    .map(|(k, p)| motion(k, t, *p))
                    .collect();
                if s == 25 {
                    // A jump of one drone onto another's neighbour.
                    pts[7] = pts[300] + DVec3::new(0.0, 0.05, 0.0);
                }
                let (got, listed) = kept(&mut list, &pts, last);
                let want = min_separation_brute(&pts).unwrap();
                assert_eq!(got.0, want.0, "{name}, sample {s}");
                assert_eq!(got, closest_pair(&pts, None).unwrap(), "{name}, sample {s}");
                used += listed as usize;
                last = Some(got);
            }
            if lockstep {
                assert!(used >= 30, "{name}: the list held {used} of 40 samples");
            }
        }
    }

    /// A listing search's parts list exactly the pairs within its reach (against brute
    /// force) and find the closest pair, whatever the split and the hint.
    #[test]
    fn the_list_holds_every_pair_within_its_reach() {
        let mut rng = SplitMix64::new(8);
        // Random clouds, and jittered lattices (where the reach holds many pairs: a square
        // one in a plane, 2 m apart, and a cubic one), 0.2 m of jitter.
        let mut jitter = |k: usize, side: usize, cube: bool| {
            let (a, b, c) = (k % side, (k / side) % side, k / (side * side));
            let p = 2.0 * DVec3::new(a as f64, b as f64, if cube { c as f64 } else { 0.0 });
            p + 0.2 * DVec3::new(rng.symmetric(), rng.symmetric(), rng.symmetric())
        };
        let square: Vec<DVec3> = (0..900).map(|k| jitter(k, 30, false)).collect();
        let cube: Vec<DVec3> = (0..1000).map(|k| jitter(k, 10, true)).collect();
        let mut rng = SplitMix64::new(9);
        let mut cloud = |n: usize| -> Vec<DVec3> {
            (0..n)
                .map(|_| {
                    DVec3::new(
                        rng.symmetric() * 60.0,
                        rng.symmetric() * 40.0,
                        rng.uniform(),
                    )
                })
                .collect()
        };
        for pts in [cloud(2), cloud(40), cloud(1500), square, cube] {
            let n = pts.len();
            for hint in [None, Some([0, 1])] {
                let s = ListSearch::new(&pts, hint).unwrap();
                let (mut pairs, k) = (Vec::new(), s.cells());
                let best = [0, k / 3, k]
                    .windows(2)
                    .map(|w| s.part(w[0]..w[1], &mut pairs))
                    .fold(s.bound(), least);
                pairs.sort_unstable();
                let mut brute = Vec::new();
                for i in 0..n {
                    for j in i + 1..n {
                        if pts[i].distance_squared(pts[j]) < s.reach * s.reach {
                            brute.push([i as u32, j as u32]);
                        }
                    }
                }
                assert!(
                    pairs == brute,
                    "n {n}, hint {hint:?}: {} pairs listed, {} within the reach",
                    pairs.len(),
                    brute.len()
                );
                assert_eq!(best, closest_pair(&pts, None).unwrap(), "n {n}");
                assert!(s.reach >= best.0 * (1.0 + CLOSE_SKIN));
            }
        }
    }

    /// A 10,000-drone lattice expanding as in a transition (0.1 % a sample, so drones 300 m
    /// apart part by 0.4 m a sample while neighbours hardly move apart) keeps its list on
    /// most samples, where one bound for the whole swarm would hold about two; two sheets
    /// 60 m apart that close and pass through each other never do while they meet; the
    /// pair is the exact one at every sample.
    #[test]
    fn regions_keep_a_smooth_transitions_list_and_catch_sheets_that_meet() {
        let mut rng = SplitMix64::new(5);
        let sheet = |k: usize, rng: &mut SplitMix64| {
            let (a, b) = ((k % 100) as f64, (k / 100) as f64);
            DVec3::new(3.0 * a, 3.0 * b, 0.0)
                + 0.3 * DVec3::new(rng.symmetric(), rng.symmetric(), rng.symmetric())
        };
        let lattice: Vec<DVec3> = (0..10_000).map(|k| sheet(k, &mut rng)).collect();
        let mut list = CloseList::default();
        let (mut last, mut used) = (None, 0);
        for s in 0..40 {
            let f = 1.0 + 0.001 * s as f64;
            let pts: Vec<DVec3> = lattice
                .iter()
                .map(|p| *p * f + DVec3::new(0.5 * s as f64, 0.0, 0.0))
                .collect();
            let (got, listed) = kept(&mut list, &pts, last);
            assert_eq!(
                got,
                closest_pair(&pts, None).unwrap(),
                "expanding, sample {s}"
            );
            used += listed as usize;
            last = Some(got);
        }
        assert!(
            used >= 30,
            "the expanding lattice's list held {used} of 40 samples"
        );
        // Two 30 x 30 sheets 60 m apart in z, closing at 0.5 m a sample, offset by half a
        // spacing so that they pass between each other's drones.
        let one: Vec<DVec3> = (0..900)
            .map(|k| sheet(k % 30 + 100 * (k / 30), &mut rng))
            .collect();
        let (mut list, mut last, mut used) = (CloseList::default(), None, 0);
        for s in 0..100 {
            let z = 30.0 - 0.5 * s as f64;
            let pts: Vec<DVec3> = one
                .iter()
                .map(|p| *p + DVec3::new(0.0, 0.0, z))
                .chain(one.iter().map(|p| *p + DVec3::new(1.5, 1.5, -z)))
                .collect();
            let (got, listed) = kept(&mut list, &pts, last);
            assert_eq!(
                got,
                min_separation_brute(&pts).unwrap(),
                "sheets, sample {s}"
            );
            assert_eq!(got, closest_pair(&pts, None).unwrap(), "sheets, sample {s}");
            used += listed as usize;
            last = Some(got);
        }
        assert!(
            used < 100,
            "the sheets' list cannot hold throughout: {used}"
        );
    }
}
