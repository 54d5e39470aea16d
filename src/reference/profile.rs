//! Time scalings `s(t)` of a synchronised transition (every drone at `o + s d`): the
//! quintic minimum-jerk polynomial, and a jerk-limited trapezoid (S-curve) that cruises at
//! the speed limit (DESIGN §10: a quintic's peak speed is 15/8 of its mean; the S-curve's
//! is its cruise, so long transitions get up to ~45 % shorter).
//!
//! The S-curve has seven phases: jerk `+j` for `tj`, constant acceleration `a` for `ta`,
//! jerk `-j` for `tj` (reaching the cruise speed `v`), cruise for `tv`, and the mirror image
//! down to rest. Limits are in units of `s` per second (the planner divides the physical
//! limits by the largest displacement they bind). When `v` is not reached the acceleration
//! peak drops to `sqrt(v j)`; when the whole transition is too short to cruise, `v` is
//! lowered (bisection) until accelerating and braking cover exactly `s = 1`.

/// How a segment is timed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Profile {
    /// `s = 10τ³ - 15τ⁴ + 6τ⁵`.
    #[default]
    Quintic,
    /// The fastest S-curve under its limits, stretched in time to the segment's duration.
    SCurve(SCurve),
    /// `s = τ`: constant speed, not at rest at the ends (an imported animation's samples,
    /// joined by straight lines as Skybrush's CSV export means them).
    Linear,
}

/// A jerk-limited trapezoidal scaling from `s = 0` to `s = 1` at rest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SCurve {
    /// Cruise speed, 1/s.
    pub v: f64,
    /// Peak acceleration, 1/s².
    pub a: f64,
    /// Jerk, 1/s³.
    pub j: f64,
    /// Duration of each jerk phase, s.
    pub tj: f64,
    /// Duration of the constant-acceleration phase, s.
    pub ta: f64,
    /// Duration of the cruise, s.
    pub tv: f64,
}

impl SCurve {
    /// The fastest scaling with `|s'| <= v`, `|s''| <= a`, `|s'''| <= j` (all > 0).
    pub fn fastest(v: f64, a: f64, j: f64) -> Self {
        let phase = |v: f64| {
            if v * j < a * a {
                let ap = (v * j).sqrt();
                (ap / j, 0.0, ap)
            } else {
                (a / j, v / a - a / j, a)
            }
        };
        // s covered by accelerating to v and braking from it: twice v (2 tj + ta) / 2.
        let covered = |v: f64| {
            let (tj, ta, _) = phase(v);
            v * (2.0 * tj + ta)
        };
        let mut vv = v;
        if covered(v) > 1.0 {
            let (mut lo, mut hi) = (0.0, v);
            for _ in 0..100 {
                let m = 0.5 * (lo + hi);
                if covered(m) > 1.0 {
                    hi = m;
                } else {
                    lo = m;
                }
            }
            vv = lo;
        }
        let (tj, ta, ap) = phase(vv);
        let tv = ((1.0 - covered(vv)) / vv).max(0.0);
        Self {
            v: vv,
            a: ap,
            j,
            tj,
            ta,
            tv,
        }
    }

    /// Its duration, s.
    pub fn duration(&self) -> f64 {
        2.0 * (2.0 * self.tj + self.ta) + self.tv
    }

    /// When the acceleration peaks (the middle of the constant-acceleration phase), s.
    pub fn peak_accel_time(&self) -> f64 {
        self.tj + 0.5 * self.ta
    }

    /// The accelerating half: `[s, s', s'', s''']` at `u` in `[0, 2 tj + ta]`.
    fn accelerating(&self, u: f64) -> [f64; 4] {
        let (j, tj, ta, ap, v) = (self.j, self.tj, self.ta, self.a, self.v);
        let end = 2.0 * tj + ta;
        if u < tj {
            [j * u * u * u / 6.0, 0.5 * j * u * u, j * u, j]
        } else if u < tj + ta {
            let w = u - tj;
            let (s1, v1) = (j * tj * tj * tj / 6.0, 0.5 * j * tj * tj);
            [s1 + v1 * w + 0.5 * ap * w * w, v1 + ap * w, ap, 0.0]
        } else {
            // back from the end of the phase (s = v end / 2, s' = v, s'' = 0) with jerk -j
            let w = (end - u).max(0.0);
            [
                0.5 * v * end - v * w + j * w * w * w / 6.0,
                v - 0.5 * j * w * w,
                j * w,
                -j,
            ]
        }
    }

    /// `[s, s', s'', s''']` at `u` s after the start.
    pub fn at(&self, u: f64) -> [f64; 4] {
        let acc = 2.0 * self.tj + self.ta;
        let total = self.duration();
        if u <= 0.0 {
            return [0.0; 4];
        }
        if u >= total {
            return [1.0, 0.0, 0.0, 0.0];
        }
        if u <= acc {
            self.accelerating(u)
        } else if u < total - acc {
            [0.5 * self.v * acc + self.v * (u - acc), self.v, 0.0, 0.0]
        } else {
            let [s, v, a, j] = self.accelerating(total - u);
            [1.0 - s, v, -a, j]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn s_curve_is_continuous_within_its_limits_and_cruises() {
        for (v, a, j) in [
            (0.02, 0.05, 0.1),
            (0.5, 0.2, 0.3),
            (3.0, 2.0, 1.0),
            (0.1, 1.0, 50.0),
        ] {
            let c = SCurve::fastest(v, a, j);
            let total = c.duration();
            let n = 20_000;
            let mut prev = c.at(0.0);
            for k in 1..=n {
                let u = total * k as f64 / n as f64;
                let x = c.at(u);
                let h = total / n as f64;
                assert!(x[1] <= v * (1.0 + 1e-9) && x[2].abs() <= a * (1.0 + 1e-9));
                // s, s', s'' continuous; s' and s'' the integrals of the next derivative
                assert!(
                    (x[0] - prev[0] - 0.5 * h * (x[1] + prev[1])).abs() < 1e-6,
                    "{v} {a} {j} at {u}"
                );
                let dv = (x[1] - prev[1] - 0.5 * h * (x[2] + prev[2])).abs();
                assert!(
                    dv < 1e-6 + j * h * h,
                    "{v} {a} {j} at {u}: {dv} {x:?} {prev:?} {c:?}"
                );
                prev = x;
            }
            assert!((prev[0] - 1.0).abs() < 1e-12 && prev[1].abs() < 1e-12);
        }
        // The 110 m landing at 2 m/s, 4 m/s², 4 m/s³: speed-bound, the acceleration never
        // reaches 4 m/s² (v j < a²), so each ramp is 2 tj with tj = sqrt(v/j): the duration
        // is 110/2 + 2 sqrt(2/4) = 56.41 s, against 15/8 110/2 = 103.1 s for the quintic.
        let c = SCurve::fastest(2.0 / 110.0, 4.0 / 110.0, 4.0 / 110.0);
        let want = 110.0 / 2.0 + 2.0 * (2.0f64 / 4.0).sqrt();
        assert!((c.duration() - want).abs() < 1e-9, "{}", c.duration());
    }
}
