//! Pairs of synchronised straight-line motions that come within a distance: a bounding-volume
//! tree over the 6-D points (start, displacement), joined with itself.
//!
//! Drone `i` moves on `a_i + s d_i`, every drone at the same `s` in [0, 1] (a synchronised
//! transition, whatever its time scaling). For two nodes of the tree with start boxes `A_P`,
//! `A_Q` and displacement boxes `D_P`, `D_Q`, every pair `i ∈ P`, `j ∈ Q` has its relative
//! position `(a_i - a_j) + s (d_i - d_j)` in the box `B(s) = (A_P - A_Q) + s (D_P - D_Q)`
//! (Minkowski differences; `s >= 0`). The distance from the origin to `B(s)` is, per axis, a
//! convex piecewise-linear gap, so its square is a piecewise quadratic in `s` whose pieces
//! end where a face of `B(s)` crosses zero: minimised piece by piece, exactly. A pair of
//! nodes whose minimum is at or beyond `r` (plus a margin of 1 µm for rounding) holds
//! no pair within `r`; the pairs of the rest are tested one by one, in closed form.
//!
//! Neighbours that fly in near-lockstep have nearly equal displacements, so their nodes stay
//! small in all six dimensions and a transition costs about N log N, where sampling the whole
//! swarm at the pace of its longest travel costs N × travel / r.

use glam::DVec3;

/// Drones per leaf.
const LEAF: usize = 8;
/// Margin of the pruning bound over rounding, m (show coordinates stay far below 1e6 m,
/// where f64 rounds at 1e-10 m).
const MARGIN_M: f64 = 1e-6;

/// Smallest distance over `s` in [0, 1] of `r0 + s dr`, and the `s` where it is.
pub fn closest(r0: DVec3, dr: DVec3) -> (f64, f64) {
    let dd = dr.length_squared();
    let s = if dd > 0.0 {
        (-r0.dot(dr) / dd).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((r0 + s * dr).length(), s)
}

/// A node: the boxes of its starts and displacements, its drones `lo..hi` in tree order, and
/// its children (`u32::MAX` for a leaf).
#[derive(Clone, Copy)]
struct Node {
    a_lo: DVec3,
    a_hi: DVec3,
    d_lo: DVec3,
    d_hi: DVec3,
    lo: u32,
    hi: u32,
    left: u32,
    right: u32,
}

/// The motions `a_i → b_i`, in a tree.
pub struct MotionTree {
    /// Starts and displacements in tree order, m.
    a: Vec<DVec3>,
    d: Vec<DVec3>,
    /// Original index of each drone in tree order.
    index: Vec<u32>,
    nodes: Vec<Node>,
}

impl MotionTree {
    /// The tree of the motions from `a` to `b` (same length).
    pub fn new(a: &[DVec3], b: &[DVec3]) -> Self {
        let n = a.len().min(b.len());
        let mut order: Vec<u32> = (0..n as u32).collect();
        let d: Vec<DVec3> = (0..n).map(|i| b[i] - a[i]).collect();
        let mut nodes = Vec::with_capacity(2 * n / LEAF + 2);
        if n > 0 {
            build(a, &d, &mut order, 0, &mut nodes);
        }
        Self {
            a: order.iter().map(|&i| a[i as usize]).collect(),
            d: order.iter().map(|&i| d[i as usize]).collect(),
            index: order,
            nodes,
        }
    }

    /// Calls `visit(i, j, distance, s)` (`i < j`, original indices) for every pair whose
    /// closest approach is below `r` (m), in no particular order, until `visit` returns false.
    pub fn pairs_within(&self, r: f64, mut visit: impl FnMut(usize, usize, f64, f64) -> bool) {
        if self.nodes.is_empty() {
            return;
        }
        let reach = (r + MARGIN_M).powi(2);
        let mut stack = vec![(0u32, 0u32)];
        while let Some((p, q)) = stack.pop() {
            let (np, nq) = (self.nodes[p as usize], self.nodes[q as usize]);
            if p != q && gap_squared(&np, &nq) >= reach {
                continue;
            }
            let (leaf_p, leaf_q) = (np.left == u32::MAX, nq.left == u32::MAX);
            if leaf_p && leaf_q {
                if !self.leaf_pairs(&np, &nq, p == q, r, &mut visit) {
                    return;
                }
            } else if p == q {
                stack.extend([
                    (np.left, np.left),
                    (np.right, np.right),
                    (np.left, np.right),
                ]);
            } else if leaf_q || (!leaf_p && np.hi - np.lo >= nq.hi - nq.lo) {
                stack.extend([(np.left, q), (np.right, q)]);
            } else {
                stack.extend([(p, nq.left), (p, nq.right)]);
            }
        }
    }

    /// The exact test of every pair of two leaves (each pair once when they are the same).
    fn leaf_pairs(
        &self,
        np: &Node,
        nq: &Node,
        same: bool,
        r: f64,
        visit: &mut impl FnMut(usize, usize, f64, f64) -> bool,
    ) -> bool {
        for x in np.lo as usize..np.hi as usize {
            let from = if same { x + 1 } else { nq.lo as usize };
            for y in from..nq.hi as usize {
                let (dist, s) = closest(self.a[x] - self.a[y], self.d[x] - self.d[y]);
                if dist < r {
                    let (i, j) = (self.index[x] as usize, self.index[y] as usize);
                    if !visit(i.min(j), i.max(j), dist, s) {
                        return false;
                    }
                }
            }
        }
        true
    }
}

/// Builds the node of `order` (drones at offset `lo` of the tree order) and its subtree;
/// returns its index. Splits at the median of the widest of the six extents.
fn build(a: &[DVec3], d: &[DVec3], order: &mut [u32], lo: usize, nodes: &mut Vec<Node>) -> u32 {
    let (mut a_lo, mut a_hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    let (mut d_lo, mut d_hi) = (a_lo, a_hi);
    for &i in order.iter() {
        let (p, q) = (a[i as usize], d[i as usize]);
        (a_lo, a_hi) = (a_lo.min(p), a_hi.max(p));
        (d_lo, d_hi) = (d_lo.min(q), d_hi.max(q));
    }
    let at = nodes.len();
    nodes.push(Node {
        a_lo,
        a_hi,
        d_lo,
        d_hi,
        lo: lo as u32,
        hi: (lo + order.len()) as u32,
        left: u32::MAX,
        right: u32::MAX,
    });
    if order.len() > LEAF {
        let (ea, ed) = (a_hi - a_lo, d_hi - d_lo);
        let (axis, of_d) = if ea.max_element() >= ed.max_element() {
            (ea.max_position(), false)
        } else {
            (ed.max_position(), true)
        };
        let key = |i: &u32| {
            let v = if of_d { d[*i as usize] } else { a[*i as usize] };
            v[axis]
        };
        let mid = order.len() / 2;
        order.select_nth_unstable_by(mid, |x, y| key(x).total_cmp(&key(y)));
        let (left, right) = order.split_at_mut(mid);
        let l = build(a, d, left, lo, nodes);
        let r = build(a, d, right, lo + mid, nodes);
        nodes[at].left = l;
        nodes[at].right = r;
    }
    at as u32
}

/// The least squared distance from the origin, over `s` in [0, 1], of the box of relative
/// positions `(A_P - A_Q) + s (D_P - D_Q)` (exact up to rounding: see the module header).
fn gap_squared(p: &Node, q: &Node) -> f64 {
    let (la, ha) = (p.a_lo - q.a_hi, p.a_hi - q.a_lo);
    let (ld, hd) = (p.d_lo - q.d_hi, p.d_hi - q.d_lo);
    // The pieces end where a face crosses zero: lo_k(s) = la + s ld, hi_k(s) = ha + s hd.
    let mut cuts = [0.0f64; 8];
    let mut n = 0;
    for k in 0..3 {
        for (c, v) in [(la[k], ld[k]), (ha[k], hd[k])] {
            if v != 0.0 {
                let s = -c / v;
                if s > 0.0 && s < 1.0 {
                    cuts[n] = s;
                    n += 1;
                }
            }
        }
    }
    cuts[n] = 0.0;
    cuts[n + 1] = 1.0;
    let cuts = &mut cuts[..n + 2];
    cuts.sort_unstable_by(f64::total_cmp);
    let mut best = f64::INFINITY;
    for w in cuts.windows(2) {
        let (s0, s1) = (w[0], w[1]);
        let m = 0.5 * (s0 + s1);
        // On this piece each axis's gap is one linear function, alpha + beta s.
        let (mut qa, mut qb, mut qc) = (0.0, 0.0, 0.0);
        for k in 0..3 {
            let (alpha, beta) = if la[k] + m * ld[k] > 0.0 {
                (la[k], ld[k])
            } else if ha[k] + m * hd[k] < 0.0 {
                (-ha[k], -hd[k])
            } else {
                continue;
            };
            qa += beta * beta;
            qb += alpha * beta;
            qc += alpha * alpha;
        }
        let s = if qa > 0.0 {
            (-qb / qa).clamp(s0, s1)
        } else {
            s0
        };
        best = best.min((qa * s + 2.0 * qb) * s + qc);
        if best <= 0.0 {
            return 0.0;
        }
    }
    best.max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64 as Rng;

    /// A displacement field: goal of drone `i` at `p`.
    type Field = dyn Fn(usize, DVec3, &mut Rng) -> DVec3;

    /// Every pair the brute force finds within `r`, and no other, on motions that are
    /// smooth (a formation scaled, turned and shifted), crossing, and random.
    #[test]
    fn pairs_within_are_the_brute_force_pairs() {
        let mut rng = Rng::new(7);
        let n = 700;
        let a: Vec<DVec3> = (0..n)
            .map(|_| {
                DVec3::new(
                    rng.uniform() * 80.0,
                    rng.uniform() * 80.0,
                    rng.uniform() * 5.0,
                )
            })
            .collect();
        let fields: [&Field; 3] = [
            &|_, p, _| DVec3::new(-p.y, p.x, p.z) * 1.3 + DVec3::new(40.0, 0.0, 30.0),
            &|i, p, _| {
                if i % 2 == 0 {
                    p + DVec3::X * 60.0
                } else {
                    p - DVec3::X * 60.0
                }
            },
            &|_, _, g| DVec3::new(g.uniform() * 80.0, g.uniform() * 80.0, g.uniform() * 80.0),
        ];
        for field in fields {
            let b: Vec<DVec3> = a
                .iter()
                .enumerate()
                .map(|(i, p)| field(i, *p, &mut rng))
                .collect();
            let tree = MotionTree::new(&a, &b);
            for r in [0.5, 3.0, 9.0] {
                let mut got = Vec::new();
                tree.pairs_within(r, |i, j, d, _| {
                    got.push((i, j, d));
                    true
                });
                got.sort_by_key(|x| (x.0, x.1));
                let mut want = Vec::new();
                for i in 0..n {
                    for j in i + 1..n {
                        let d = closest(a[i] - a[j], (b[i] - a[i]) - (b[j] - a[j])).0;
                        if d < r {
                            want.push((i, j, d));
                        }
                    }
                }
                assert!(!want.is_empty(), "the test needs pairs within {r} m");
                assert_eq!(got, want, "r = {r} m");
            }
        }
    }

    /// A visitor that returns false stops the search.
    #[test]
    fn the_visitor_stops_it() {
        let a: Vec<DVec3> = (0..50).map(|i| DVec3::X * i as f64).collect();
        let tree = MotionTree::new(&a, &a);
        let mut seen = 0;
        tree.pairs_within(10.0, |_, _, _, _| {
            seen += 1;
            seen < 3
        });
        assert_eq!(seen, 3);
    }
}
