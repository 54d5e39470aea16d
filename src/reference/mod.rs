//! References: a virtual leader and formation offsets in the leader frame, optionally
//! rotating about the vertical, and optionally moving between keyframes along a timeline of
//! synchronised minimum-jerk (quintic) segments (a show). Every drone's reference `r_i(t)`
//! comes with its first three time derivatives (the fixed-wing hand point needs the jerk).
//! A segment may be staggered: drone `i` starts its move `level_i Δ` late (at most
//! [`STAGGER_LEVELS`] levels), so the collision-free planner can let one drone pass before
//! another; the frame carries the time scaling of every level.

pub mod profile;
pub mod shapes;

use glam::DVec3;

/// Motion of the virtual leader.
#[derive(Clone, Debug, PartialEq)]
pub enum Leader {
    /// `start + velocity t`. Heading (leader frame) = direction of the horizontal velocity.
    Line {
        /// Position at t = 0, m.
        start: DVec3,
        /// Constant velocity, m/s.
        velocity: DVec3,
    },
    /// Horizontal circle at the centre's altitude, `center + R [cos phi, sin phi, 0]`,
    /// `phi = phase + rate t`. Heading = the direction of motion.
    Circle {
        /// Centre, m.
        center: DVec3,
        /// Radius, m.
        radius: f64,
        /// Angular rate, rad/s (positive = counter-clockwise seen from above).
        rate: f64,
        /// Angle at t = 0, rad.
        phase: f64,
    },
    /// Standing still at `position`, leader frame at heading `heading` (rad).
    Hold {
        /// Position, m.
        position: DVec3,
        /// Heading of the leader frame, rad.
        heading: f64,
    },
}

/// A reference point and its derivatives at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RefState {
    /// Position, m.
    pub p: DVec3,
    /// Velocity, m/s.
    pub v: DVec3,
    /// Acceleration, m/s².
    pub a: DVec3,
    /// Jerk, m/s³.
    pub j: DVec3,
}

/// Derivatives 0..=3 of `R [cos(theta), sin(theta)]` with `theta = theta0 + rate t`,
/// given `c = cos theta`, `s = sin theta`: the k-th is `rate^k R [cos, sin](theta + k pi/2)`.
fn rotating(x: f64, y: f64, c: f64, s: f64, rate: f64) -> [DVec3; 4] {
    // Rotate (x, y) by theta, then by k * 90 degrees, scaled by rate^k.
    let (rx, ry) = (c * x - s * y, s * x + c * y);
    let r2 = rate * rate;
    [
        DVec3::new(rx, ry, 0.0),
        DVec3::new(-ry * rate, rx * rate, 0.0),
        DVec3::new(-rx * r2, -ry * r2, 0.0),
        DVec3::new(ry * r2 * rate, -rx * r2 * rate, 0.0),
    ]
}

/// One segment of a timeline: from `t0` to `t1` every drone moves from its offset in
/// keyframe `from` to its offset in keyframe `to` with the segment's time scaling: the
/// quintic `s = 10τ³ - 15τ⁴ + 6τ⁵`, `τ = (t - t0)/(t1 - t0)`, or an S-curve
/// ([`profile`]) (a hold has `from == to`). Staggered (`levels > 1`): a drone of level `l`
/// moves over `[t0 + l stagger_s, t0 + l stagger_s + core]`, `core = t1 - t0 - (levels - 1)
/// stagger_s`, and stands still before and after.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Segment {
    /// Start, s.
    pub t0: f64,
    /// End, s.
    pub t1: f64,
    /// Keyframe at the start.
    pub from: usize,
    /// Keyframe at the end.
    pub to: usize,
    /// Its time scaling.
    pub profile: profile::Profile,
    /// Start delay between consecutive levels, s (0: synchronised).
    pub stagger_s: f64,
    /// Levels in use (0 or 1: synchronised; at most [`STAGGER_LEVELS`]).
    pub levels: usize,
}

/// Most start-delay levels of a staggered segment.
pub const STAGGER_LEVELS: usize = 8;

impl Segment {
    /// The motion of the drones of level `level`: the same scaling, delayed.
    pub fn level(&self, level: usize) -> Segment {
        if self.levels <= 1 || self.from == self.to {
            return *self;
        }
        let core = self.t1 - self.t0 - (self.levels - 1) as f64 * self.stagger_s;
        let t0 = self.t0 + level as f64 * self.stagger_s;
        Segment {
            t0,
            t1: t0 + core,
            levels: 1,
            stagger_s: 0.0,
            ..*self
        }
    }

    /// Peaks of `|s'|` (1/s) and `|s''|` (1/s²) of one drone's move (exact: the quintic's
    /// `15/8 / T` and `10/√3 / T²`, the S-curve's stretched cruise and acceleration).
    pub fn peaks(&self) -> (f64, f64) {
        let core = self.level(0);
        let t = core.t1 - core.t0;
        if t <= 0.0 || self.from == self.to {
            return (0.0, 0.0);
        }
        match self.profile {
            profile::Profile::Quintic => (QUINTIC_PEAK_SPEED / t, QUINTIC_PEAK_ACCEL / (t * t)),
            profile::Profile::SCurve(c) => {
                let l = (c.duration() / t).min(1.0);
                (l * c.v, l * l * c.a)
            }
            // Constant speed; its accelerations are at the joints (`safety::check_plan`).
            profile::Profile::Linear => (1.0 / t, 0.0),
        }
    }
}

/// Keyframes of every drone and the segments between them.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    /// `keyframes[k * n + i]`: drone `i`'s offset in keyframe `k`, m (keyframe 0 equals
    /// [`Reference::offsets`]).
    pub keyframes: Vec<DVec3>,
    /// Time-ordered segments; before the first the first's start holds, after the last its end.
    pub segments: Vec<Segment>,
    /// `levels[k * n + i]`: drone `i`'s start-delay level on the segment into keyframe `k`
    /// (empty: every drone at level 0).
    pub levels: Vec<u8>,
}

/// The quintic minimum-jerk scaling of a segment at `t`: `[s, s', s'', s''']` (per second).
pub fn quintic(seg: &Segment, t: f64) -> [f64; 4] {
    let dur = seg.t1 - seg.t0;
    if seg.from == seg.to || dur <= 0.0 {
        return [if t >= seg.t1 { 1.0 } else { 0.0 }, 0.0, 0.0, 0.0];
    }
    let tau = ((t - seg.t0) / dur).clamp(0.0, 1.0);
    let (t2, t3) = (tau * tau, tau * tau * tau);
    let inside = (0.0..1.0).contains(&tau) && tau > 0.0;
    let k = if inside { 1.0 } else { 0.0 };
    [
        t3 * (10.0 - 15.0 * tau + 6.0 * t2),
        k * 30.0 * t2 * (1.0 - tau) * (1.0 - tau) / dur,
        k * 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau) / (dur * dur),
        k * 60.0 * (1.0 - 6.0 * tau + 6.0 * t2) / (dur * dur * dur),
    ]
}

/// The time scaling of a segment at `t`, `[s, s', s'', s''']` (per second): its quintic,
/// or its S-curve stretched from the fastest duration to the segment's (`lambda` <= 1);
/// of a staggered segment, its level-0 drones'.
pub fn blend(seg: &Segment, t: f64) -> [f64; 4] {
    blend_level(seg, t, 0)
}

/// [`blend`] for the drones of start-delay level `level`.
pub fn blend_level(seg: &Segment, t: f64, level: usize) -> [f64; 4] {
    let seg = &seg.level(level);
    match seg.profile {
        profile::Profile::Quintic => quintic(seg, t),
        profile::Profile::Linear => {
            let dur = seg.t1 - seg.t0;
            if seg.from == seg.to || dur <= 0.0 {
                return [if t >= seg.t1 { 1.0 } else { 0.0 }, 0.0, 0.0, 0.0];
            }
            let tau = ((t - seg.t0) / dur).clamp(0.0, 1.0);
            let inside = t >= seg.t0 && t < seg.t1;
            [tau, if inside { 1.0 / dur } else { 0.0 }, 0.0, 0.0]
        }
        profile::Profile::SCurve(c) => {
            let dur = seg.t1 - seg.t0;
            if seg.from == seg.to || dur <= 0.0 {
                return [if t >= seg.t1 { 1.0 } else { 0.0 }, 0.0, 0.0, 0.0];
            }
            let l = (c.duration() / dur).min(1.0);
            let [s, v, a, j] = c.at(l * (t - seg.t0));
            [s, l * v, l * l * a, l * l * l * j]
        }
    }
}

/// The segment in force at `t`: the last that has started (the first before any has).
pub fn segment_at(segments: &[Segment], t: f64) -> Option<&Segment> {
    segments.get(segments.partition_point(|s| s.t0 <= t).saturating_sub(1))
}

/// Peak speed of a quintic segment per metre of travel and second of duration: `15/8`.
pub const QUINTIC_PEAK_SPEED: f64 = 1.875;
/// Peak acceleration per metre and s²: `10/√3`.
pub const QUINTIC_PEAK_ACCEL: f64 = 5.773_502_691_896_258;

/// Per-instant quantities shared by all drones: the leader's state and the frame rotation.
/// Computed once per step, so the per-drone reference costs no trigonometry.
#[derive(Clone, Copy, Debug, Default)]
pub struct Frame {
    /// Time, s.
    pub t: f64,
    /// Leader state.
    pub leader: RefState,
    /// cos of the offset rotation angle.
    pub cos: f64,
    /// sin of the offset rotation angle.
    pub sin: f64,
    /// Rotation rate of the offsets (leader turn rate + formation spin), rad/s.
    pub rate: f64,
    /// Keyframe the offsets come from (0 without a timeline).
    pub from: usize,
    /// Keyframe they go to.
    pub to: usize,
    /// Time scaling `[s, s', s'', s''']` between them for each start-delay level (zero
    /// without a timeline).
    pub blend: [[f64; 4]; STAGGER_LEVELS],
}

/// The formation reference of a whole swarm: leader + offsets.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    /// Virtual leader.
    pub leader: Leader,
    /// Offsets of the drones in the leader frame (x forward, y left, z up), m.
    pub offsets: Vec<DVec3>,
    /// Spin of the formation about the vertical, on top of the leader frame, rad/s.
    pub spin: f64,
    /// Keyframes and timeline (shows); `None`: the offsets are fixed.
    pub motion: Option<Motion>,
}

impl Reference {
    /// The per-instant frame at time `t` (s).
    pub fn frame(&self, t: f64) -> Frame {
        let (leader, heading0, turn) = match self.leader {
            Leader::Line { start, velocity } => {
                let heading = if velocity.x == 0.0 && velocity.y == 0.0 {
                    0.0
                } else {
                    velocity.y.atan2(velocity.x)
                };
                (
                    RefState {
                        p: start + velocity * t,
                        v: velocity,
                        ..Default::default()
                    },
                    heading,
                    0.0,
                )
            }
            Leader::Circle {
                center,
                radius,
                rate,
                phase,
            } => {
                let phi = phase + rate * t;
                let d = rotating(radius, 0.0, phi.cos(), phi.sin(), rate);
                let heading = phase + rate.signum() * std::f64::consts::FRAC_PI_2;
                (
                    RefState {
                        p: center + d[0],
                        v: d[1],
                        a: d[2],
                        j: d[3],
                    },
                    heading,
                    rate,
                )
            }
            Leader::Hold { position, heading } => (
                RefState {
                    p: position,
                    ..Default::default()
                },
                heading,
                0.0,
            ),
        };
        let rate = turn + self.spin;
        let theta = heading0 + rate * t;
        let mut blends = [[0.0; 4]; STAGGER_LEVELS];
        let (from, to) = match &self.motion {
            None => (0, 0),
            Some(m) => match segment_at(&m.segments, t) {
                Some(seg) => {
                    // Levels beyond the segment's move like level 0 (holds, synchronised).
                    let used = seg.levels.max(1);
                    for l in 0..STAGGER_LEVELS {
                        blends[l] = if l < used {
                            blend_level(seg, t, l)
                        } else {
                            blends[0]
                        };
                    }
                    (seg.from, seg.to)
                }
                None => (0, 0),
            },
        };
        Frame {
            t,
            leader,
            cos: theta.cos(),
            sin: theta.sin(),
            rate,
            from,
            to,
            blend: blends,
        }
    }

    /// Drone `i`'s offset at the start of the frame's segment and its change over it.
    pub fn offset_pair(&self, f: &Frame, i: usize) -> (DVec3, DVec3) {
        match &self.motion {
            None => (self.offsets[i], DVec3::ZERO),
            Some(m) => {
                let n = self.offsets.len();
                let a = m.keyframes[f.from * n + i];
                (a, m.keyframes[f.to * n + i] - a)
            }
        }
    }

    /// Drone `i`'s start-delay level in the frame's segment.
    pub fn level(&self, f: &Frame, i: usize) -> usize {
        match &self.motion {
            Some(m) if !m.levels.is_empty() => m.levels[f.to * self.offsets.len() + i] as usize,
            _ => 0,
        }
    }

    /// Reference of drone `i` in the frame `f`. Named like the shader's `reference`.
    pub fn eval(&self, f: &Frame, i: usize) -> RefState {
        let (o, d) = self.offset_pair(f, i);
        reference(f, o, d, &f.blend[self.level(f, i)])
    }

    /// Keyframes (1 without a timeline).
    pub fn keyframes(&self) -> usize {
        self.motion
            .as_ref()
            .map_or(1, |m| m.keyframes.len() / self.offsets.len().max(1))
    }
}

/// `r_i = leader + Rz(theta) (o_i + s d_i)` and its derivatives (the `reference` kernel's
/// body): the offset `o_i` moving by `d_i` along the time scaling `b` of its level.
pub fn reference(f: &Frame, o: DVec3, d: DVec3, b: &[f64; 4]) -> RefState {
    let [s, s1, s2, s3] = *b;
    let q = o + s * d;
    let r = rotating(q.x, q.y, f.cos, f.sin, f.rate);
    let mut out = RefState {
        p: f.leader.p + r[0] + DVec3::new(0.0, 0.0, q.z),
        v: f.leader.v + r[1],
        a: f.leader.a + r[2],
        j: f.leader.j + r[3],
    };
    if s1 != 0.0 || s2 != 0.0 || s3 != 0.0 {
        // d/dt of R(theta) s(t) d: the product rule over the rotation and the scaling.
        let e = rotating(d.x, d.y, f.cos, f.sin, f.rate);
        let z = DVec3::new(0.0, 0.0, d.z);
        out.v += s1 * (e[0] + z);
        out.a += 2.0 * s1 * e[1] + s2 * (e[0] + z);
        out.j += 3.0 * s1 * e[2] + 3.0 * s2 * e[1] + s3 * (e[0] + z);
    }
    out
}

/// The time scaling's rounding, in units of the unit roundoff per unit of `s` (and `s'`):
/// the largest sum of its polynomials' coefficient magnitudes (the quintic's 10 + 15 + 6; the
/// S-curve's pieces sum to at most 4) plus one for the product `s d`: the quintic cancels
/// terms up to 15 into `s` in [0, 1].
pub const SCALING_ROUNDING: f64 = 32.0;

/// Scales of the rounding of a drone's reference `r` (`reference(f, o, d, b)`), m and m/s:
/// the error of the evaluated `r.p` is at most about `eps` times the first, of `r.v` the
/// second. The terms: the offset `|o|`, the move `|d|` scaled by [`SCALING_ROUNDING`] (and
/// by `|s'|` for the velocity), and the rounding of the time `t` itself (`eps t` of time
/// moves the reference by `|r.v| eps t`). The leader's and the endpoints' own rounding,
/// `eps |r.p|`, is in the control point's `|h|`, which the allowance adds.
pub fn rounding(f: &Frame, o: DVec3, d: DVec3, b: &[f64; 4], r: &RefState) -> (f64, f64) {
    let dl = d.length();
    let t = f.t.abs();
    (
        o.length() + SCALING_ROUNDING * dl + r.v.length() * t,
        SCALING_ROUNDING * dl * b[1].abs() + r.a.length() * t,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The analytic derivatives agree with central finite differences.
    #[test]
    fn derivatives_match_finite_differences() {
        let r = Reference {
            leader: Leader::Circle {
                center: DVec3::new(5.0, -3.0, 100.0),
                radius: 300.0,
                rate: -0.06,
                phase: 0.4,
            },
            offsets: vec![DVec3::new(30.0, -12.0, 4.0)],
            spin: 0.1,
            motion: Some(Motion {
                keyframes: vec![DVec3::new(30.0, -12.0, 4.0), DVec3::new(-10.0, 25.0, 40.0)],
                segments: vec![Segment {
                    t0: 2.0,
                    t1: 30.0,
                    from: 0,
                    to: 1,
                    ..Default::default()
                }],
                levels: vec![],
            }),
        };
        let h = 1e-3;
        let at = |t: f64| r.eval(&r.frame(t), 0);
        for t in [0.0, 3.7, 17.0, 29.5, 41.0] {
            let (m, c, p) = (at(t - h), at(t), at(t + h));
            let fd = |a: DVec3, b: DVec3| (b - a) / (2.0 * h);
            assert!((fd(m.p, p.p) - c.v).length() < 1e-5);
            assert!((fd(m.v, p.v) - c.a).length() < 1e-6);
            assert!((fd(m.a, p.a) - c.j).length() < 1e-7);
        }
    }
}
