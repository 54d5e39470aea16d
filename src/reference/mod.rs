//! References: a virtual leader and formation offsets in the leader frame, optionally
//! rotating about the vertical. Every drone's reference `r_i(t)` comes with its first three
//! time derivatives (the fixed-wing hand point needs the jerk).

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

/// Per-instant quantities shared by all drones: the leader's state and the frame rotation.
/// Computed once per step, so the per-drone reference costs no trigonometry.
#[derive(Clone, Copy, Debug, Default)]
pub struct Frame {
    /// Leader state.
    pub leader: RefState,
    /// cos of the offset rotation angle.
    pub cos: f64,
    /// sin of the offset rotation angle.
    pub sin: f64,
    /// Rotation rate of the offsets (leader turn rate + formation spin), rad/s.
    pub rate: f64,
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
        Frame {
            leader,
            cos: theta.cos(),
            sin: theta.sin(),
            rate,
        }
    }

    /// Reference of drone `i` in the frame `f`. Named like the shader's `reference`.
    pub fn eval(&self, f: &Frame, i: usize) -> RefState {
        reference(f, self.offsets[i])
    }
}

/// `r_i = leader + Rz(theta) o_i` and its derivatives (the `reference` kernel's body).
pub fn reference(f: &Frame, o: DVec3) -> RefState {
    let d = rotating(o.x, o.y, f.cos, f.sin, f.rate);
    RefState {
        p: f.leader.p + d[0] + DVec3::new(0.0, 0.0, o.z),
        v: f.leader.v + d[1],
        a: f.leader.a + d[2],
        j: f.leader.j + d[3],
    }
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
        };
        let h = 1e-3;
        let at = |t: f64| r.eval(&r.frame(t), 0);
        for t in [0.0, 3.7, 41.0] {
            let (m, c, p) = (at(t - h), at(t), at(t + h));
            let fd = |a: DVec3, b: DVec3| (b - a) / (2.0 * h);
            assert!((fd(m.p, p.p) - c.v).length() < 1e-5);
            assert!((fd(m.v, p.v) - c.a).length() < 1e-6);
            assert!((fd(m.a, p.a) - c.j).length() < 1e-7);
        }
    }
}
