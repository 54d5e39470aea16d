//! Collision-free transitions when CAPT does not hold: start delays. Every drone keeps its
//! optimal goal and its straight line; the drones of conflicting pairs get start-delay
//! levels (`level Δ` s late) so that one passes before the other (a prioritised search over
//! the few drones at risk). The closest approach of two planned curves is computed, not
//! sampled: a branch and bound on `f(t) = |r(t)|²` with the certified bound
//! `min f >= min(f(a), f(b)) - M h² / 8` on `[a, a + h]`, `M >= sup |f''| = 2 |r'|² + 2 r·r''`
//! from the profile's peak speed and acceleration, refined to 1e-6 m.

use crate::reference::{blend_level, Segment, STAGGER_LEVELS};
use crate::spatial::pairs_within;
use glam::DVec3;

/// A transition's straight lines: start `a[i]`, displacement `d[i]`.
pub struct Lines<'a> {
    /// Starts, m.
    pub a: &'a [DVec3],
    /// Displacements, m.
    pub d: Vec<DVec3>,
}

impl<'a> Lines<'a> {
    /// The lines from `a` to `b`.
    pub fn new(a: &'a [DVec3], b: &[DVec3]) -> Self {
        Self {
            a,
            d: a.iter().zip(b).map(|(p, q)| *q - *p).collect(),
        }
    }

    /// Drone `i` at `t` on `seg` at level `l`.
    pub fn at(&self, seg: &Segment, i: usize, l: usize, t: f64) -> DVec3 {
        self.a[i] + blend_level(seg, t, l)[0] * self.d[i]
    }
}

/// Smallest distance between the segments `p0 + s u` and `q0 + t v`, s, t in [0, 1].
pub fn segment_distance(p0: DVec3, u: DVec3, q0: DVec3, v: DVec3) -> f64 {
    let w = p0 - q0;
    let (a, b, c, d, e) = (u.dot(u), u.dot(v), v.dot(v), u.dot(w), v.dot(w));
    let den = a * c - b * b;
    // Closest point on each segment for the other's closest, clamped; try the boundary
    // cases too (robust for parallel and degenerate segments).
    let mut best = f64::INFINITY;
    let mut try_st = |s: f64, t: f64| {
        let s = s.clamp(0.0, 1.0);
        let t = t.clamp(0.0, 1.0);
        best = best.min((w + s * u - t * v).length());
    };
    if den > 1e-12 * a * c && a > 0.0 && c > 0.0 {
        let s = ((b * e - c * d) / den).clamp(0.0, 1.0);
        let t = ((b * s + e) / c).clamp(0.0, 1.0);
        try_st(((b * t - d) / a).clamp(0.0, 1.0), t);
    }
    for t in [0.0, 1.0] {
        let s = if a > 0.0 { (b * t - d) / a } else { 0.0 };
        try_st(s, t);
    }
    for s in [0.0, 1.0] {
        let t = if c > 0.0 { (b * s + e) / c } else { 0.0 };
        try_st(s, t);
    }
    best
}

/// Pairs whose straight paths come within `r` m of each other (at any times): samples along
/// every path at most `r` apart, neighbours within `2 r` by the grid, then the exact
/// segment-to-segment distance.
pub fn path_pairs(lines: &Lines, r: f64) -> Vec<(usize, usize)> {
    let mut pts = Vec::new();
    let mut owner = Vec::new();
    for (i, (a, d)) in lines.a.iter().zip(&lines.d).enumerate() {
        let k = (d.length() / r).ceil().max(1.0) as usize;
        for m in 0..=k {
            pts.push(*a + (m as f64 / k as f64) * *d);
            owner.push(i);
        }
    }
    // Two paths within r have samples within r + r/2 + r/2 = 2r.
    let mut cand: Vec<(usize, usize)> = pairs_within(&pts, 2.0 * r)
        .into_iter()
        .map(|(p, q)| (owner[p].min(owner[q]), owner[p].max(owner[q])))
        .filter(|(i, j)| i != j)
        .collect();
    cand.sort_unstable();
    cand.dedup();
    cand.retain(|&(i, j)| segment_distance(lines.a[i], lines.d[i], lines.a[j], lines.d[j]) < r);
    cand
}

/// Closest approach of drones `i` (level `li`) and `j` (level `lj`) on `seg`: (distance m,
/// time s), certified to `1e-6` m. With `stop_below`, it returns as soon as a distance
/// below it is found (the pair is unsafe; the value is then an upper bound).
pub fn closest_timed(
    lines: &Lines,
    seg: &Segment,
    (i, li): (usize, usize),
    (j, lj): (usize, usize),
    stop_below: Option<f64>,
) -> (f64, f64) {
    let (v1, a1) = seg.level(0).peaks();
    // r' = s_i' d_i - s_j' d_j, with |s'| <= v1 and |s''| <= a1 at every level (a level is
    // level 0 delayed). On one level s_i = s_j, so r' = s' (d_i - d_j): drones flying in
    // lockstep have r' = 0, and their pair is settled at once instead of bisected down to
    // the tolerance (24 drones crossing as a grid took 11.7 s of closest approach).
    let reach = if li == lj {
        (lines.d[i] - lines.d[j]).length()
    } else {
        lines.d[i].length() + lines.d[j].length()
    };
    let (vr, ar) = (v1 * reach, a1 * reach);
    let r = |t: f64| lines.at(seg, i, li, t) - lines.at(seg, j, lj, t);
    let f = |t: f64| r(t).length_squared();
    let (t0, t1) = (seg.t0, seg.t1);
    let (f0, f1) = (f(t0), f(t1));
    let mut best = if f0 <= f1 { (f0, t0) } else { (f1, t1) };
    let mut stack = vec![(t0, t1, f0, f1)];
    let stop = stop_below.map(|s| s * s);
    // A bound on the work: 200k evaluations (never reached by show geometry; the bound is
    // then reported as the value, which is conservative).
    let mut budget = 200_000usize;
    while let Some((a, b, fa, fb)) = stack.pop() {
        let h = b - a;
        let rmax = fa.min(fb).sqrt() + 0.5 * vr * h;
        let m_bound = 2.0 * vr * vr + 2.0 * rmax * ar;
        let lower = fa.min(fb) - m_bound * h * h / 8.0;
        let tol = 2e-6 * best.0.sqrt().max(1e-3);
        if lower >= best.0 - tol || stop.is_some_and(|s| lower >= s) {
            continue;
        }
        if budget == 0 {
            best = (lower.max(0.0), a);
            break;
        }
        budget -= 1;
        let m = 0.5 * (a + b);
        let fm = f(m);
        if fm < best.0 {
            best = (fm, m);
            if stop.is_some_and(|s| fm < s) {
                break;
            }
        }
        stack.push((a, m, fa, fm));
        stack.push((m, b, fm, fb));
    }
    (best.0.sqrt(), best.1)
}

/// A staggering of one transition: each drone's level, the delay between levels.
#[derive(Clone, Debug)]
pub struct Stagger {
    /// Level of each drone.
    pub levels: Vec<u8>,
    /// Delay between levels, s.
    pub delay_s: f64,
    /// Levels used (the highest + 1).
    pub used: usize,
}

/// Why no staggering was found: the drone that found no level and its conflicts.
#[derive(Clone, Debug)]
pub struct NoStagger {
    /// Pairs still closer than the limit (lower drone first). Their distances and times are
    /// on the search's trial timeline, not the show's, so they are not kept.
    pub pairs: Vec<(usize, usize)>,
}

/// Searches start delays for the transition `lines` timed by `core` (synchronised), so that
/// every pair in `risky` (path pairs within `d_min`) stays `d_min` apart. `at_risk` (sorted)
/// are the drones of the synchronised plan's conflicting pairs. Tries delays of `core`'s duration
/// times 1/16, 1/8, 1/4, 1/2 and two orders (longest travel first, shortest first) and
/// keeps the staggering that adds the least time.
pub fn stagger(
    lines: &Lines,
    core: &Segment,
    risky: &[(usize, usize)],
    at_risk: &[usize],
    d_min: f64,
) -> Result<Stagger, NoStagger> {
    let n = lines.a.len();
    let dur = core.t1 - core.t0;
    let mut nbrs: Vec<Vec<usize>> = vec![Vec::new(); n];
    for &(i, j) in risky {
        nbrs[i].push(j);
        nbrs[j].push(i);
    }
    let mut best: Option<Stagger> = None;
    let mut worst_fail: Option<NoStagger> = None;
    // The drones at risk first (longest travel first), then every other drone with a path
    // near another's: any of them may have to wait too.
    let travel = |x: &usize, y: &usize| {
        lines.d[*y]
            .length()
            .total_cmp(&lines.d[*x].length())
            .then(x.cmp(y))
    };
    let mut first: Vec<usize> = at_risk.to_vec();
    first.sort_by(travel);
    let mut rest: Vec<usize> = (0..n)
        .filter(|&i| !nbrs[i].is_empty() && at_risk.binary_search(&i).is_err())
        .collect();
    rest.sort_by(travel);
    let by_travel: Vec<usize> = first.iter().chain(&rest).copied().collect();
    let mut rev = first.clone();
    rev.reverse();
    rev.extend(rest.iter().rev());
    let orders = [by_travel, rev];
    for frac in [1.0 / 16.0, 0.125, 0.25, 0.5] {
        let delay = (dur * frac * 10.0).ceil() / 10.0;
        // Two priority orders, then the precedence layering.
        for order_or_layers in orders.iter().map(Some).chain([None]) {
            let seg = Segment {
                t1: core.t1 + (STAGGER_LEVELS - 1) as f64 * delay,
                stagger_s: delay,
                levels: STAGGER_LEVELS,
                ..*core
            };
            let found = match order_or_layers {
                Some(order) => prioritised(lines, &seg, &nbrs, order, d_min),
                None => layered(lines, &seg, risky, d_min),
            };
            match found {
                Ok(levels) => {
                    let used = levels.iter().map(|&l| l as usize + 1).max().unwrap_or(1);
                    let extra = (used - 1) as f64 * delay;
                    if best
                        .as_ref()
                        .is_none_or(|b| extra < (b.used - 1) as f64 * b.delay_s)
                    {
                        best = Some(Stagger {
                            levels,
                            delay_s: delay,
                            used,
                        });
                    }
                }
                Err(e) => worst_fail = Some(e),
            }
        }
    }
    best.ok_or_else(|| worst_fail.unwrap_or(NoStagger { pairs: vec![] }))
}

/// Precedence layering: for each pair that conflicts, which of the two must start later
/// (and by how many levels) is found by trying both; the levels are the longest paths of
/// those precedences (`level[after] >= level[before] + gap`); pairs that then conflict at
/// their new level gap get a precedence of their own, and so on, at most 32 rounds. Fails
/// on a cycle of precedences, more than [`STAGGER_LEVELS`] levels, or a pair no gap of up
/// to 3 levels in either order separates.
fn layered(
    lines: &Lines,
    seg: &Segment,
    risky: &[(usize, usize)],
    d_min: f64,
) -> Result<Vec<u8>, NoStagger> {
    let n = lines.a.len();
    let mut level = vec![0usize; n];
    let mut edges: Vec<(usize, usize, usize)> = Vec::new();
    let safe = |i: usize, li: usize, j: usize, lj: usize| {
        closest_timed(lines, seg, (i, li), (j, lj), Some(d_min)).0 >= d_min
    };
    for _ in 0..32 {
        let mut conflicts = Vec::new();
        for &(i, j) in risky {
            if !safe(i, level[i], j, level[j]) {
                conflicts.push((i, j));
            }
        }
        if conflicts.is_empty() {
            return Ok(level.iter().map(|&l| l as u8).collect());
        }
        for (i, j) in conflicts {
            // The smallest gap, either drone later, that keeps them apart.
            let fix = (1..=3).find_map(|g| {
                let (a, b) = (safe(i, g, j, 0), safe(i, 0, j, g));
                match (a, b) {
                    (true, false) => Some((j, i, g)),
                    (false, true) => Some((i, j, g)),
                    (true, true) => Some(if i < j { (j, i, g) } else { (i, j, g) }),
                    (false, false) => None,
                }
            });
            match fix {
                Some(e) => edges.push(e),
                None => {
                    return Err(NoStagger {
                        pairs: vec![(i.min(j), i.max(j))],
                    });
                }
            }
        }
        // Longest paths by relaxation; still relaxing after n rounds: a cycle.
        level.iter_mut().for_each(|l| *l = 0);
        let mut changed = true;
        let mut rounds = 0;
        while changed {
            changed = false;
            for &(before, after, gap) in &edges {
                if level[after] < level[before] + gap {
                    level[after] = level[before] + gap;
                    changed = true;
                }
            }
            rounds += 1;
            if rounds > n || level.iter().any(|&l| l >= STAGGER_LEVELS) {
                let &(b, a, _) = edges.last().unwrap_or(&(0, 0, 0));
                return Err(NoStagger {
                    pairs: vec![(a.min(b), a.max(b))],
                });
            }
        }
    }
    Err(NoStagger { pairs: vec![] })
}

/// Restarts of the prioritised search (each a greedy pass over the drones at risk).
pub const STAGGER_RESTARTS: usize = 48;

/// [`greedy`] with priorities that learn: a drone that found no level moves to the front
/// of the order and the search starts again (at most [`STAGGER_RESTARTS`]: it never loops,
/// and a transition that needs more is better served by spread waypoints).
fn prioritised(
    lines: &Lines,
    seg: &Segment,
    nbrs: &[Vec<usize>],
    order: &[usize],
    d_min: f64,
) -> Result<Vec<u8>, NoStagger> {
    let mut order = order.to_vec();
    let mut last = None;
    for _ in 0..STAGGER_RESTARTS.min(2 * order.len() + 8) {
        match greedy(lines, seg, nbrs, &order, d_min) {
            Ok(l) => return Ok(l),
            Err((i, e)) => {
                let k = order.iter().position(|&x| x == i).unwrap_or(0);
                if k == 0 {
                    return Err(e);
                }
                order[..=k].rotate_right(1);
                last = Some(e);
            }
        }
    }
    Err(last.unwrap_or(NoStagger { pairs: vec![] }))
}

/// Fixes every drone not in `order` at level 0, then gives each drone of `order` the lowest
/// level at which it keeps `d_min` from every fixed neighbour.
fn greedy(
    lines: &Lines,
    seg: &Segment,
    nbrs: &[Vec<usize>],
    order: &[usize],
    d_min: f64,
) -> Result<Vec<u8>, (usize, NoStagger)> {
    let n = lines.a.len();
    let mut level: Vec<Option<u8>> = vec![Some(0); n];
    for &i in order {
        level[i] = None;
    }
    for &i in order {
        let mut found = None;
        let mut conflicts = Vec::new();
        for l in 0..STAGGER_LEVELS {
            conflicts.clear();
            for &j in &nbrs[i] {
                let Some(lj) = level[j] else { continue };
                let (d, _) = closest_timed(lines, seg, (i, l), (j, lj as usize), Some(d_min));
                if d < d_min {
                    conflicts.push((i.min(j), i.max(j)));
                    break;
                }
            }
            if conflicts.is_empty() {
                found = Some(l as u8);
                break;
            }
        }
        match found {
            Some(l) => level[i] = Some(l),
            None => return Err((i, NoStagger { pairs: conflicts })),
        }
    }
    Ok(level.into_iter().map(|l| l.unwrap_or(0)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::profile::Profile;

    /// Two drones crossing at right angles through the same point: synchronised they
    /// collide; the closest approach agrees with a dense sampling; staggered they pass.
    #[test]
    fn crossing_pair_is_separated_by_a_delay() {
        let a = [DVec3::new(-20.0, 0.0, 10.0), DVec3::new(0.0, -20.0, 10.0)];
        let b = [DVec3::new(20.0, 0.0, 10.0), DVec3::new(0.0, 20.0, 10.0)];
        let lines = Lines::new(&a, &b);
        let core = Segment {
            t0: 1.0,
            t1: 21.0,
            from: 0,
            to: 1,
            profile: Profile::Quintic,
            ..Default::default()
        };
        let (d, t) = closest_timed(&lines, &core, (0, 0), (1, 0), None);
        assert!(d < 1e-6 && (t - 11.0).abs() < 1e-3, "{d} {t}");
        let risky = path_pairs(&lines, 3.0);
        assert_eq!(risky, vec![(0, 1)]);
        let s = stagger(&lines, &core, &risky, &[0, 1], 3.0).unwrap();
        assert!(s.used >= 2);
        let seg = Segment {
            t1: core.t1 + (STAGGER_LEVELS - 1) as f64 * s.delay_s,
            stagger_s: s.delay_s,
            levels: STAGGER_LEVELS,
            ..core
        };
        let l = |i: usize| s.levels[i] as usize;
        let (d, _) = closest_timed(&lines, &seg, (0, l(0)), (1, l(1)), None);
        // Dense sampling never goes below the certified minimum, and gets within 1e-4 of it.
        let sampled = (0..=400_000)
            .map(|k| {
                let t = seg.t0 + (seg.t1 - seg.t0) * k as f64 / 400_000.0;
                (lines.at(&seg, 0, l(0), t) - lines.at(&seg, 1, l(1), t)).length()
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            d >= 3.0 && sampled >= d - 1e-6 && sampled - d < 1e-4,
            "{d} {sampled}"
        );
    }

    #[test]
    fn segment_distance_matches_cases() {
        let z = DVec3::ZERO;
        let x = DVec3::X;
        // parallel, offset by 2
        assert!((segment_distance(z, x, DVec3::new(0.5, 2.0, 0.0), x) - 2.0).abs() < 1e-12);
        // skew lines crossing above each other at height 1
        let d = segment_distance(-x, 2.0 * x, DVec3::new(0.0, -1.0, 1.0), 2.0 * DVec3::Y);
        assert!((d - 1.0).abs() < 1e-12);
        // endpoint to endpoint
        let d = segment_distance(z, x, DVec3::new(3.0, 0.0, 0.0), x);
        assert!((d - 2.0).abs() < 1e-12);
        // a point
        assert!(
            (segment_distance(z, DVec3::ZERO, DVec3::new(0.0, 1.0, 0.0), x) - 1.0).abs() < 1e-12
        );
    }
}
