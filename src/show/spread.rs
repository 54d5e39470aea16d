//! Spread waypoints: a transition between dense formations passes through a spread-out copy
//! of one (or both) of them, scaled about its base, so that the synchronised straight lines
//! keep every pair apart with the optimal assignment unchanged.
//!
//! Why it is safe. The optimal assignment (least sum of squared distances) cannot gain by
//! swapping two drones' goals, so for every pair the start offset `Δa` and the goal offset
//! `Δb` satisfy `Δa · Δb ≥ 0`. Along synchronised lines the pair's offset runs straight
//! from `Δa` to `Δb`; its smallest length, minimised over angles up to 90°, is at the right
//! angle: `|Δa||Δb| / √(|Δa|² + |Δb|²)`. With start spacing `p` and goal spacing `q` every
//! pair therefore stays `pq / √(p² + q²)` apart (CAPT's `√2 d` condition is the case `p = q`).
//! Scaling a formation by `λ` about any centre scales every offset, keeps the assignment
//! optimal, and the scaling itself (all drones on the same time scaling, moving along rays
//! from the centre) only ever lengthens offsets. So `start → spread goal → goal` keeps every
//! pair at least `d` apart once `λ q ≥ p d / √(p² − d²)`; the planner searches below that
//! bound for the smallest `λ` whose middle leg passes the exact check. The takeoff grid on
//! the ground spreads in its own plane while it climbs (a common translation changes no
//! offset), and the landing's in reverse.

use glam::DVec3;

/// Bisection steps of the factor search below the first scanned factor that passes.
pub const SPREAD_STEPS: usize = 12;

/// The smallest distance synchronised lines can bring two drones to, with the optimal
/// assignment, between formations spaced `p` and `q` apart (m).
pub fn pair_bound(p: f64, q: f64) -> f64 {
    p * q / (p * p + q * q).sqrt()
}

/// The factors `(start, goal)` at which [`pair_bound`] reaches `d`, spreading only the
/// sides allowed (`None` where no factor does: the fixed side is not wider than `d`).
pub fn bound_factors(p: f64, q: f64, d: f64, start: bool, goal: bool) -> Option<(f64, f64)> {
    // 1/(λa p)² + 1/(λb q)² ≤ 1/d².
    match (start, goal) {
        (true, true) => {
            let l = (d * (p * p + q * q).sqrt() / (p * q)).max(1.0);
            Some((l, l))
        }
        (false, true) if p > d => Some((1.0, (p * d / ((p * p - d * d).sqrt() * q)).max(1.0))),
        (true, false) if q > d => Some(((q * d / ((q * q - d * d).sqrt() * p)).max(1.0), 1.0)),
        _ => None,
    }
}

/// `points` scaled by `factor` about (mean x, mean y, `z`), `z` as near the mean height as
/// the altitude limits `[floor, ceiling]` (m) allow; `None` when the spread copy does not fit
/// between them.
pub fn spread(points: &[DVec3], factor: f64, floor: f64, ceiling: f64) -> Option<Vec<DVec3>> {
    if factor <= 1.0 {
        return Some(points.to_vec());
    }
    let n = points.len().max(1) as f64;
    let mean = points.iter().copied().sum::<DVec3>() / n;
    let (lo, hi) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.z), b.max(p.z))
        });
    // c + λ (z − c) within the limits for the lowest and the highest point.
    let c_min = (factor * hi - ceiling) / (factor - 1.0);
    let c_max = (factor * lo - floor) / (factor - 1.0);
    if c_min > c_max + 1e-9 {
        return None;
    }
    let c = DVec3::new(mean.x, mean.y, mean.z.clamp(c_min, c_max.max(c_min)));
    Some(points.iter().map(|p| c + factor * (*p - c)).collect())
}

/// `points` (a formation on the ground) scaled by `factor` about their mean and lifted by
/// `lift` (m): a common translation changes no offset, so the move stays as safe as the
/// scaling alone, and the drones climb while they spread.
pub fn lifted(points: &[DVec3], factor: f64, lift: f64) -> Vec<DVec3> {
    let n = points.len().max(1) as f64;
    let c = points.iter().copied().sum::<DVec3>() / n;
    let up = DVec3::new(0.0, 0.0, lift);
    points.iter().map(|p| c + factor * (*p - c) + up).collect()
}

/// The largest horizontal distance from the mean of `points`, m.
pub fn horizontal_radius(points: &[DVec3]) -> f64 {
    let n = points.len().max(1) as f64;
    let c = points.iter().copied().sum::<DVec3>() / n;
    points
        .iter()
        .map(|p| (p.x - c.x).hypot(p.y - c.y))
        .fold(0.0, f64::max)
}

/// Factors tried on the way up from 1 to the bound, geometrically spaced.
pub const SPREAD_SCAN: usize = 16;

/// The smallest factor in `(1, hi]` for which `safe` holds: a geometric scan from 1 up to
/// `hi` ([`SPREAD_SCAN`] factors; the bound may not fit the altitude limits, and safety is
/// not monotone in the factor), then [`SPREAD_STEPS`] bisections below the first that
/// passes. `None` when none does.
pub fn smallest_factor(hi: f64, mut safe: impl FnMut(f64) -> bool) -> Option<f64> {
    let at = |k: usize| hi.powf(k as f64 / SPREAD_SCAN as f64);
    let k = (1..=SPREAD_SCAN).find(|&k| safe(at(k)))?;
    let (mut lo, mut hi) = (at(k - 1), at(k));
    for _ in 0..SPREAD_STEPS {
        let m = 0.5 * (lo + hi);
        if safe(m) {
            hi = m;
        } else {
            lo = m;
        }
    }
    Some(hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bound is the closest approach of the worst pair: offsets at a right angle.
    #[test]
    fn bound_is_reached_at_a_right_angle() {
        let (da, db) = (DVec3::new(4.0, 0.0, 0.0), DVec3::new(0.0, 3.0, 0.0));
        let d = (0..=100_000)
            .map(|k| (da + (k as f64 / 1e5) * (db - da)).length())
            .fold(f64::INFINITY, f64::min);
        assert!((d - pair_bound(4.0, 3.0)).abs() < 1e-6, "{d}");
        let (_, lb) = bound_factors(4.0, 3.16, 3.0, false, true).unwrap();
        assert!((pair_bound(4.0, lb * 3.16) - 3.0).abs() < 1e-12);
        assert!(bound_factors(3.0, 3.16, 3.0, false, true).is_none());
    }

    /// A spread copy keeps its shape, stays within the altitude limits, and refuses when it
    /// cannot.
    #[test]
    fn spread_stays_between_floor_and_ceiling() {
        let p = vec![DVec3::new(0.0, 0.0, 20.0), DVec3::new(10.0, 0.0, 120.0)];
        let s = spread(&p, 1.3, 0.0, 150.0).unwrap();
        assert!((s[0].distance(s[1]) - 1.3 * p[0].distance(p[1])).abs() < 1e-9);
        assert!(
            s.iter().all(|q| q.z >= -1e-9 && q.z <= 150.0 + 1e-9),
            "{s:?}"
        );
        assert!(spread(&p, 1.6, 0.0, 150.0).is_none());
    }
}
