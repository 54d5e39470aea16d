//! A drone's planned curve as Skybrush trajectory segments: cubic Béziers through the plan
//! at knots with the plan's velocities there (Hermite form), split in half until the curve
//! stays within [`FIT_TOL_M`] of the plan at [`FIT_CHECKS`] instants inside each segment;
//! segments where the drone stands still are linear (no control points).

use crate::show::plan::Plan;
use glam::DVec3;

/// Largest distance a fitted segment may stray from the plan at its check instants, m.
pub const FIT_TOL_M: f64 = 0.01;
/// Instants checked inside each segment (evenly spaced, the ends excluded).
pub const FIT_CHECKS: usize = 24;
/// Shortest segment split further, s (Skybrush wants points >= 1 ms apart).
pub const MIN_SEGMENT_S: f64 = 0.05;

/// One trajectory segment: it ends at `t` (s) at `p` (m); `controls` are the Bézier's inner
/// control points (none: linear).
#[derive(Clone, Debug, PartialEq)]
pub struct Piece {
    /// End time, s (a whole millisecond).
    pub t: f64,
    /// End point, m.
    pub p: DVec3,
    /// Inner control points: none (linear) or two (cubic).
    pub controls: Vec<DVec3>,
}

/// A fitted trajectory: the start point and the segments, and the largest deviation from
/// the plan found at the check instants, m.
#[derive(Clone, Debug, PartialEq)]
pub struct Fit {
    /// Position at t = 0, m.
    pub start: DVec3,
    /// Segments in time order.
    pub pieces: Vec<Piece>,
    /// Largest distance from the plan at the check instants, m.
    pub max_error_m: f64,
}

/// Rounds to a whole millisecond.
fn ms(t: f64) -> f64 {
    (t * 1000.0).round() / 1000.0
}

/// The Bézier through `p0`, the control points `c` and `p1` at `u` in [0, 1]: a line, a
/// quadratic, a cubic (what the writer fits), or of any higher degree (de Casteljau), as
/// Skybrush reads a segment.
pub fn bezier(p0: DVec3, c: &[DVec3], p1: DVec3, u: f64) -> DVec3 {
    let w = 1.0 - u;
    match c {
        [] => p0 + u * (p1 - p0),
        [c1] => w * w * p0 + 2.0 * w * u * *c1 + u * u * p1,
        [c1, c2] => w * w * w * p0 + 3.0 * w * w * u * *c1 + 3.0 * w * u * u * *c2 + u * u * u * p1,
        _ => {
            let mut pts: Vec<DVec3> = std::iter::once(p0)
                .chain(c.iter().copied())
                .chain(std::iter::once(p1))
                .collect();
            for len in (1..pts.len()).rev() {
                for j in 0..len {
                    pts[j] = pts[j].lerp(pts[j + 1], u);
                }
            }
            pts[0]
        }
    }
}

/// Fits drone `i`'s planned curve.
pub fn fit(plan: &Plan, i: usize) -> Fit {
    let mut knots: Vec<f64> = plan.knots(i).into_iter().map(ms).collect();
    knots.dedup();
    let start = plan.motion(i, 0.0).0;
    let mut fit = Fit {
        start,
        pieces: Vec::new(),
        max_error_m: 0.0,
    };
    for w in knots.windows(2) {
        piece(plan, i, w[0], w[1], &mut fit);
    }
    fit
}

/// Appends the segments of `t0..t1` (s), halving until each is within tolerance.
fn piece(plan: &Plan, i: usize, t0: f64, t1: f64, fit: &mut Fit) {
    let h = t1 - t0;
    if h < 0.0005 {
        return;
    }
    let ((p0, v0), (p1, v1)) = (plan.motion(i, t0), plan.motion(i, t1));
    let still = p0.distance(p1) < 1e-9 && v0.length() < 1e-12 && v1.length() < 1e-12;
    let controls = if still {
        Vec::new()
    } else {
        vec![p0 + v0 * (h / 3.0), p1 - v1 * (h / 3.0)]
    };
    let err = (1..=FIT_CHECKS)
        .map(|k| {
            let u = k as f64 / (FIT_CHECKS + 1) as f64;
            bezier(p0, &controls, p1, u).distance(plan.motion(i, t0 + u * h).0)
        })
        .fold(0.0, f64::max);
    if err > FIT_TOL_M && h > MIN_SEGMENT_S {
        let mid = ms(t0 + h / 2.0);
        piece(plan, i, t0, mid, fit);
        piece(plan, i, mid, t1, fit);
        return;
    }
    fit.max_error_m = fit.max_error_m.max(err);
    fit.pieces.push(Piece {
        t: t1,
        p: p1,
        controls,
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Hermite form reproduces a cubic exactly (and so a straight line at constant speed).
    #[test]
    fn hermite_controls_reproduce_a_cubic() {
        let f = |t: f64| DVec3::new(t * t * t - 2.0 * t, 0.5 * t * t, 3.0 - t);
        let df = |t: f64| DVec3::new(3.0 * t * t - 2.0, t, -1.0);
        let (t0, t1) = (0.5, 2.0);
        let h = t1 - t0;
        let c = [f(t0) + df(t0) * (h / 3.0), f(t1) - df(t1) * (h / 3.0)];
        for k in 0..=10 {
            let u = k as f64 / 10.0;
            assert!(bezier(f(t0), &c, f(t1), u).distance(f(t0 + u * h)) < 1e-12);
        }
    }
}
