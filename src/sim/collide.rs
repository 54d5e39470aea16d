//! Collisions as physics: two drones whose centres come within the drone's size collide, and
//! both lose their motors (they fail in `fall` mode from the next control step on).
//!
//! The run checks at every sample (a show samples at least every 0.1 s): each drone is taken
//! to move in a straight line between the previous sample and this one, and a pair collides
//! when the closest approach of those two segments is below `size_m`. The candidates come from
//! a grid query at `size_m + 2 max |d_k|` (`d_k`: drone k's move since the previous sample)
//! or, when the drones moved far, from the tree of synchronised straight-line motions
//! (`spatial/motion.rs`, whose cost does not grow with the time between samples); both are
//! exact, and each candidate is then tested on its segments.

use crate::spatial::motion::{closest, MotionTree};
use glam::DVec3;

/// Up to this many drone sizes, the candidates come from one grid query; beyond, from the
/// motion tree (measured on `lattice_10k`: the grid is ~7 % faster sampled every 10 steps,
/// the tree 1.7× faster sampled every 3,000).
const GRID_QUERY_SIZES: f64 = 10.0;
use serde::{Deserialize, Serialize};

/// One collision.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct CollisionEvent {
    /// The two drones, lower index first.
    pub drones: [usize; 2],
    /// When their centres were closest (on the straight segments between samples), s.
    pub time_s: f64,
    /// How close their centres came, m.
    pub distance_m: f64,
    /// Where: the midpoint of the two centres then, m (world frame).
    pub position_m: [f64; 3],
}

/// The collision monitor of one run.
#[derive(Clone, Debug)]
pub struct Collisions {
    /// Collision distance (the drone's size), m.
    pub size_m: f64,
    /// The previous sample's time, s, and its positions unless its check ended early
    /// without them ([`Collisions::quiet`]).
    prev: Option<(f64, Option<Vec<DVec3>>)>,
    fallen: Vec<bool>,
    /// Every collision so far, in time order of detection.
    pub events: Vec<CollisionEvent>,
}

impl Collisions {
    /// A monitor of `n` drones of size `size_m`; `fallen[i]` marks those already falling.
    pub fn new(size_m: f64, n: usize) -> Self {
        Self {
            size_m,
            prev: None,
            fallen: vec![false; n],
            events: Vec::new(),
        }
    }

    /// Marks drone `i` as falling (a scheduled `fall` failure): two falling drones that
    /// touch are not a new collision.
    pub fn fell(&mut self, i: usize) {
        if let Some(f) = self.fallen.get_mut(i) {
            *f = true;
        }
    }

    /// The positions `pos` at time `t` (s): the new collisions since the previous sample,
    /// and the drones that must fall now (each once, in index order).
    pub fn check(&mut self, t: f64, pos: &[DVec3]) -> Vec<usize> {
        self.check_near(t, pos, None, None)
    }

    /// Whether the next check needs the previous sample's positions from the backend (its
    /// check ended early without them).
    pub fn needs_before(&self) -> bool {
        matches!(self.prev, Some((_, None)))
    }

    /// The check at time `t` (s) ended without positions, where the backend knows the
    /// sample's closest pair (`closest` m apart) and the largest move of any drone since the
    /// previous sample, `moved` m (an upper bound): when the pair is at least `size + 2
    /// moved` apart, no pair can have come within the size, and true is returned (the next
    /// check then takes this sample's positions from the backend). False: check as usual.
    pub fn quiet(&mut self, t: f64, closest: Option<f64>, moved: f64) -> bool {
        let first = self.prev.is_none();
        if first || closest.is_some_and(|d| d >= self.size_m + 2.0 * moved) {
            self.prev = Some((t, None));
            return true;
        }
        false
    }

    /// [`Collisions::check`] knowing the closest pair of `pos` is `closest_now` m apart (the
    /// sample's exact closest pair, failed drones included): when that is at least
    /// `size + 2 max |d_k|` no pair can have come within the size since the previous sample
    /// (a pair now `r` apart came no closer than `r - |d_i| - |d_j|`), and no pair is
    /// searched for. Same collisions as without it. `before`: the previous sample's
    /// positions where its check ended early ([`Collisions::needs_before`]); without them
    /// this check starts afresh, as the first does (the run loop refuses to go on instead).
    pub fn check_near(
        &mut self,
        t: f64,
        pos: &[DVec3],
        closest_now: Option<f64>,
        before: Option<Vec<DVec3>>,
    ) -> Vec<usize> {
        let Some((t0, p0)) = self.prev.replace((t, Some(pos.to_vec()))) else {
            return Vec::new();
        };
        let Some(p0) = p0.or(before) else {
            return Vec::new();
        };
        if p0.len() != pos.len() || pos.len() < 2 {
            return Vec::new();
        }
        // Candidates. A pair now `r` apart came no closer than `r - |d_i| - |d_j|`, so the
        // pairs within `size + 2 max |d_k|` now hold every collision (one grid query). When
        // the drones moved far since the previous sample that query holds too many pairs;
        // then the motion tree gives the pairs whose segments come within the size (plus a
        // margin for the two computations' rounding), whatever the time between samples.
        // Either way each candidate is measured below the same way.
        let reach = pos
            .iter()
            .zip(&p0)
            .map(|(a, b)| a.distance(*b))
            .fold(0.0, f64::max);
        let query = self.size_m + 2.0 * reach;
        if closest_now.is_some_and(|d| d >= query) {
            return Vec::new();
        }
        let mut pairs = if query <= GRID_QUERY_SIZES * self.size_m {
            crate::spatial::pairs_within(pos, query)
        } else {
            let mut pairs = Vec::new();
            let near = self.size_m * (1.0 + 1e-9) + 1e-9;
            MotionTree::new(&p0, pos).pairs_within(near, |i, j, _, _| {
                pairs.push((i, j));
                true
            });
            pairs
        };
        pairs.sort_unstable();
        let mut hit = Vec::new();
        for (i, j) in pairs {
            if self.fallen[i] && self.fallen[j] {
                continue;
            }
            let (r0, r1) = (p0[j] - p0[i], pos[j] - pos[i]);
            let (d, s) = closest(r0, r1 - r0);
            if d < self.size_m {
                let mid = 0.5 * (p0[i].lerp(pos[i], s) + p0[j].lerp(pos[j], s));
                self.events.push(CollisionEvent {
                    drones: [i, j],
                    time_s: t0 + s * (t - t0),
                    distance_m: d,
                    position_m: mid.to_array(),
                });
                hit.extend([i, j]);
            }
        }
        hit.sort_unstable();
        hit.dedup();
        hit.retain(|&k| !std::mem::replace(&mut self.fallen[k], true));
        hit
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A check that ends early on the closest pair and the largest move (the GPU's sample)
    /// finds the collisions of checking every sample: two drones closing at 2 m a sample,
    /// 0.5 m apart at one sample and 1.5 m apart (crossed) at the next, where only
    /// `size + 2 moved` (2.38 m), not `size + moved`, keeps the check.
    #[test]
    fn quiet_checks_miss_no_collision() {
        let (mut every, mut quiet) = (Collisions::new(0.38, 3), Collisions::new(0.38, 3));
        let far = DVec3::new(100.0, 0.0, 10.0);
        let at = |d: f64| {
            vec![
                DVec3::new(-d / 2.0, 0.0, 10.0),
                DVec3::new(d / 2.0, 0.0, 10.0),
                far,
            ]
        };
        let mut kept: Option<Vec<DVec3>> = None;
        let (mut skipped, mut checked) = (0, 0);
        for k in 0..9 {
            let (t, d) = (0.1 * k as f64, 10.5 - 2.0 * k as f64);
            let pos = at(d);
            every.check(t, &pos);
            // The backend's view: the closest pair now and the move since the last sample.
            if quiet.quiet(t, Some(d.abs()), 1.0) {
                skipped += 1;
            } else {
                let before = quiet.needs_before().then(|| kept.clone().unwrap());
                quiet.check_near(t, &pos, Some(d.abs()), before);
                checked += 1;
            }
            kept = Some(pos);
        }
        assert_eq!(every.events.len(), 1, "{:?}", every.events);
        assert_eq!(quiet.events, every.events);
        assert!(
            skipped >= 4 && checked >= 2,
            "{skipped} skipped, {checked} checked"
        );
    }

    #[test]
    fn crossing_drones_collide_between_samples() {
        // Two drones swap places through each other in one sample: at both samples they are
        // 2 m apart, in between their centres meet.
        let mut c = Collisions::new(0.38, 3);
        let far = DVec3::new(100.0, 0.0, 10.0);
        c.check(
            0.0,
            &[DVec3::new(-1.0, 0.0, 10.0), DVec3::new(1.0, 0.0, 10.0), far],
        );
        let hit = c.check(
            0.1,
            &[DVec3::new(1.0, 0.0, 10.0), DVec3::new(-1.0, 0.0, 10.0), far],
        );
        assert_eq!(hit, vec![0, 1]);
        let e = &c.events[0];
        assert_eq!(e.drones, [0, 1]);
        assert!((e.time_s - 0.05).abs() < 1e-12 && e.distance_m < 1e-12);
        // Passing 0.5 m apart is a near miss, not a collision.
        let mut c = Collisions::new(0.38, 2);
        c.check(
            0.0,
            &[DVec3::new(-1.0, 0.0, 0.0), DVec3::new(1.0, 0.5, 0.0)],
        );
        assert!(c
            .check(
                0.1,
                &[DVec3::new(1.0, 0.0, 0.0), DVec3::new(-1.0, 0.5, 0.0)]
            )
            .is_empty());
    }

    #[test]
    fn a_pair_falls_once_and_a_falling_drone_still_hits_a_flying_one() {
        let mut c = Collisions::new(0.38, 3);
        let p = [
            DVec3::ZERO,
            DVec3::new(0.1, 0.0, 0.0),
            DVec3::new(5.0, 0.0, 0.0),
        ];
        c.check(0.0, &p);
        assert_eq!(c.check(0.1, &p), vec![0, 1]);
        // Both fall together: no new collision between them.
        assert!(c.check(0.2, &p).is_empty());
        // Drone 1 (falling) then meets drone 2 (flying).
        let q = [
            DVec3::ZERO,
            DVec3::new(4.9, 0.0, 0.0),
            DVec3::new(5.0, 0.0, 0.0),
        ];
        assert_eq!(c.check(0.3, &q), vec![2]);
        assert_eq!(c.events.len(), 2);
    }

    /// Long moves between samples (the motion tree's candidates): two drones passing each
    /// other 0.37 m apart over 20 m collide, 0.39 m apart they do not, whichever side.
    #[test]
    fn long_moves_between_samples_are_checked_to_the_size() {
        for (gap, want) in [(0.37, true), (0.39, false), (-0.37, true)] {
            let mut c = Collisions::new(0.38, 3);
            let far = DVec3::new(500.0, 0.0, 10.0);
            let a0 = [
                DVec3::new(-10.0, 0.0, 10.0),
                DVec3::new(10.0, gap, 10.0),
                far,
            ];
            let a1 = [
                DVec3::new(10.0, 0.0, 10.0),
                DVec3::new(-10.0, gap, 10.0),
                far,
            ];
            c.check(0.0, &a0);
            let hit = c.check(2.0, &a1);
            assert_eq!(!hit.is_empty(), want, "gap {gap} m");
            if want {
                assert!((c.events[0].time_s - 1.0).abs() < 1e-9);
                assert!((c.events[0].distance_m - gap.abs()).abs() < 1e-9);
            }
        }
    }

    /// The closest pair now lets a sample skip the search only when no pair can have hit:
    /// on random swarms moving up to 1.5 m between samples, `check_near` with the exact
    /// closest pair finds the same collisions as `check`, and a pair that touched at the
    /// previous sample and flew apart is still found (a skip bound one drone size too loose,
    /// `2 max |d_k|`, misses it: the test fails for it).
    #[test]
    fn the_closest_pair_skips_only_searches_that_find_nothing() {
        let mut rng = 0x9E37_79B9_7F4A_7C15u64;
        let mut u = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut hits = 0;
        for round in 0..200 {
            let n = 40;
            let p0: Vec<DVec3> = (0..n)
                .map(|_| DVec3::new(40.0 * u(), 40.0 * u(), 10.0 * u()))
                .collect();
            let mut p1: Vec<DVec3> = p0
                .iter()
                .map(|p| *p + 1.5 * DVec3::new(u() - 0.5, u() - 0.5, u() - 0.5))
                .collect();
            if round % 2 == 0 {
                // Two drones swap places 2 m apart: they meet halfway, both samples far apart.
                p1[0] = p0[0] + DVec3::new(2.0, 0.0, 0.0);
                p1[1] = p0[0];
                let mut q = p0.clone();
                q[1] = p0[0] + DVec3::new(2.0, 0.0, 0.0);
                let (mut a, mut b) = (Collisions::new(0.38, n), Collisions::new(0.38, n));
                a.check(0.0, &q);
                b.check_near(0.0, &q, None, None);
                let closest = (0..n)
                    .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
                    .map(|(i, j)| p1[i].distance(p1[j]))
                    .fold(f64::INFINITY, f64::min);
                let (ha, hb) = (
                    a.check(0.1, &p1),
                    b.check_near(0.1, &p1, Some(closest), None),
                );
                assert_eq!(ha, hb, "round {round}");
                assert_eq!(a.events, b.events);
                hits += ha.len();
                continue;
            }
            let closest = (0..n)
                .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
                .map(|(i, j)| p1[i].distance(p1[j]))
                .fold(f64::INFINITY, f64::min);
            let (mut a, mut b) = (Collisions::new(0.38, n), Collisions::new(0.38, n));
            a.check(0.0, &p0);
            b.check_near(0.0, &p0, None, None);
            assert_eq!(
                a.check(0.1, &p1),
                b.check_near(0.1, &p1, Some(closest), None)
            );
            assert_eq!(a.events, b.events);
            hits += a.events.len();
        }
        assert!(hits >= 200, "the swaps collide: {hits}");
        // Two drones that touched at the previous sample (0.19 m) and flew 1.5 m apart each
        // since: now 3.19 m apart, inside size + 2 max |d_k| = 3.38 m, so still searched.
        let p0 = [DVec3::ZERO, DVec3::new(0.19, 0.0, 0.0)];
        let p1 = [DVec3::new(-1.5, 0.0, 0.0), DVec3::new(1.69, 0.0, 0.0)];
        let mut c = Collisions::new(0.38, 2);
        c.check_near(0.0, &p0, None, None);
        assert_eq!(c.check_near(0.1, &p1, Some(3.19), None), vec![0, 1]);
    }
}
