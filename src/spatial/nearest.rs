//! The closest distance between two sets of points (the failed drones and the healthy ones)
//! without visiting every pair: a 3-d tree over one set, built in O(N log N), and one
//! nearest-point query per point of the other, pruned by the best distance so far. Unlike a
//! grid the tree needs no cell size: a failed drone lying on the ground 100 m below the
//! swarm costs a query of O(log N) like one inside it.

use glam::DVec3;

/// A balanced 3-d tree, stored implicitly: the node of a range is its middle element, split
/// along the axis where the range's points spread most.
pub struct KdTree {
    /// The points in tree order.
    points: Vec<DVec3>,
    /// The split axis of each node (0, 1, 2).
    axis: Vec<u8>,
}

impl KdTree {
    /// The tree of `points`.
    pub fn new(points: Vec<DVec3>) -> Self {
        let n = points.len();
        let mut t = KdTree {
            points,
            axis: vec![0; n],
        };
        t.build(0, n);
        t
    }

    fn build(&mut self, lo: usize, hi: usize) {
        if hi - lo <= 1 {
            return;
        }
        let (mut a, mut b) = (self.points[lo], self.points[lo]);
        for p in &self.points[lo..hi] {
            a = a.min(*p);
            b = b.max(*p);
        }
        let spread = b - a;
        let axis = if spread.x >= spread.y && spread.x >= spread.z {
            0
        } else if spread.y >= spread.z {
            1
        } else {
            2
        };
        let mid = (lo + hi) / 2;
        self.points[lo..hi].select_nth_unstable_by(mid - lo, |p, q| p[axis].total_cmp(&q[axis]));
        self.axis[mid] = axis as u8;
        self.build(lo, mid);
        self.build(mid + 1, hi);
    }

    /// The squared distance from `q` to its nearest point in the tree, when below `bound2`
    /// (m²; else `bound2` itself), and how many distances it evaluated.
    pub fn nearest2(&self, q: DVec3, bound2: f64) -> (f64, u64) {
        let mut best = bound2;
        let mut evals = 0;
        self.search(q, 0, self.points.len(), &mut best, &mut evals);
        (best, evals)
    }

    fn search(&self, q: DVec3, lo: usize, hi: usize, best: &mut f64, evals: &mut u64) {
        if lo >= hi {
            return;
        }
        let mid = (lo + hi) / 2;
        let x = self.points[mid];
        *evals += 1;
        let d2 = (x - q).length_squared();
        if d2 < *best {
            *best = d2;
        }
        if hi - lo == 1 {
            return;
        }
        let axis = self.axis[mid] as usize;
        let diff = q[axis] - x[axis];
        let (near, far) = if diff < 0.0 {
            ((lo, mid), (mid + 1, hi))
        } else {
            ((mid + 1, hi), (lo, mid))
        };
        self.search(q, near.0, near.1, best, evals);
        if diff * diff < *best {
            self.search(q, far.0, far.1, best, evals);
        }
    }
}

/// The closest distance (m) from any point of `pos` whose `healthy` flag is false to any
/// whose flag is true, when below `bound` (else `bound`), and how many distances it
/// evaluated. Equals the minimum over every such pair of `(healthy - failed).length()`.
pub fn closest_to_failed(pos: &[DVec3], healthy: &[bool], bound: f64) -> (f64, u64) {
    let mut good = Vec::with_capacity(pos.len());
    let mut bad = Vec::new();
    for (p, &h) in pos.iter().zip(healthy) {
        if h {
            good.push(*p);
        } else {
            bad.push(*p);
        }
    }
    if good.is_empty() || bad.is_empty() {
        return (bound, 0);
    }
    let tree = KdTree::new(good);
    let mut best2 = if bound.is_finite() {
        bound * bound
    } else {
        f64::INFINITY
    };
    let mut evals = 0;
    for q in bad {
        let (d2, e) = tree.nearest2(q, best2);
        best2 = d2;
        evals += e;
    }
    // sqrt is correctly rounded: the square root of the least squared distance is the
    // least distance, as the pairwise scan computed it.
    let d = best2.sqrt();
    (if d < bound { d } else { bound }, evals)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(pos: &[DVec3], healthy: &[bool]) -> f64 {
        let mut m = f64::INFINITY;
        for (i, q) in pos.iter().enumerate() {
            if healthy[i] {
                continue;
            }
            for (j, p) in pos.iter().enumerate() {
                if healthy[j] {
                    m = m.min((*p - *q).length());
                }
            }
        }
        m
    }

    /// Random clouds, a lattice with a far-off failed drone, ties: always the brute force's
    /// value, bit for bit.
    #[test]
    fn equals_the_pairwise_scan() {
        let mut rng = crate::rng::SplitMix64::new(7);
        for case in 0..200 {
            let n = 2 + case % 97;
            let mut pos: Vec<DVec3> = (0..n)
                .map(|_| DVec3::new(rng.uniform(), rng.uniform(), rng.uniform()) * 50.0)
                .collect();
            if case % 3 == 0 {
                // A lattice: many equal distances.
                pos = (0..n)
                    .map(|k| DVec3::new((k % 7) as f64, (k / 7) as f64, 0.0) * 2.0)
                    .collect();
            }
            let healthy: Vec<bool> = (0..n).map(|k| (k * 31 + case) % 5 != 0).collect();
            if case % 4 == 1 {
                pos[0] = DVec3::new(0.0, 0.0, -300.0);
            }
            let want = brute(&pos, &healthy);
            let (got, _) = closest_to_failed(&pos, &healthy, f64::INFINITY);
            assert_eq!(
                got.to_bits(),
                want.to_bits(),
                "case {case}: {got} vs {want}"
            );
            // A bound below the answer stays the bound; one above it changes nothing.
            let (b, _) = closest_to_failed(&pos, &healthy, 0.5 * want);
            if want.is_finite() {
                assert_eq!(b, 0.5 * want);
                assert_eq!(closest_to_failed(&pos, &healthy, 2.0 * want).0, want);
            }
        }
    }

    /// The sample's work grows linearly with the swarm: a flat lattice 2 m apart at 120 m,
    /// 10 % of the drones failed (half of them fallen to the ground below), at 25k, 50k and
    /// 100k drones. The distance evaluations (a count, not a time) double with N, as N log N
    /// does (x 2.1 to 2.2); the pairwise scan's failures x N would quadruple.
    #[test]
    fn the_work_is_linear_in_the_swarm() {
        let evals = |n: usize| {
            let side = (n as f64).sqrt().ceil() as usize;
            let mut pos: Vec<DVec3> = (0..n)
                .map(|k| DVec3::new((k % side) as f64 * 2.0, (k / side) as f64 * 2.0, 120.0))
                .collect();
            let healthy: Vec<bool> = (0..n)
                .map(|k| ((k as u64).wrapping_mul(2_654_435_761) >> 8) % 10 != 0)
                .collect();
            for (k, p) in pos.iter_mut().enumerate() {
                if !healthy[k] && (k / 3) % 2 == 0 {
                    p.z = 0.0;
                }
            }
            let (d, e) = closest_to_failed(&pos, &healthy, f64::INFINITY);
            assert_eq!(
                d, 2.0,
                "a failed drone still in the lattice has neighbours 2 m off"
            );
            let failed = healthy.iter().filter(|h| !**h).count();
            eprintln!("{n} drones, {failed} failed: {e} distance evaluations");
            e
        };
        let e: Vec<u64> = [25_000, 50_000, 100_000].map(evals).to_vec();
        for w in e.windows(2) {
            let ratio = w[1] as f64 / w[0] as f64;
            assert!(
                ratio < 2.5,
                "evaluations {e:?}: x{ratio:.2} for twice the drones"
            );
        }
        // Against the pairwise scan: 10 % failed x 90 % healthy of 100k pairs.
        assert!(e[2] < 100_000 * 100_000 / 100 / 50, "{e:?}");
    }
}
