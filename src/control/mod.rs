//! Formation laws: the seed's PH-IDA-PBC law and the consensus (CB) baseline, pure
//! functions of one drone's errors and its neighbours' coupling sums, and the distributed
//! MPC baseline, which plans (DESIGN §2-3).

pub mod cbf;
pub mod dmpc;
pub mod hamiltonian;
pub mod integral;
pub mod stability;
pub mod verlet;

use glam::DVec3;

/// Which formation law flies the swarm.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Law {
    /// PH-IDA-PBC: `u = hddot_d - Kp e - sum_j a_ij Kc (e_i - e_j) - R edot`.
    Ph,
    /// Consensus (Ren 2006): `u = hddot_d - sum_j a_ij [kp (e_i-e_j) + kd (edot_i-edot_j)] - b (kp e + kd edot)`.
    Cb,
    /// Distributed MPC: each drone's command is the first input of its QP plan
    /// ([`dmpc::Dmpc`]); CPU backend only.
    Dmpc,
}

impl Law {
    /// Name in outputs (`ph`, `cb`).
    pub fn name(self) -> &'static str {
        match self {
            Law::Ph => "ph",
            Law::Cb => "cb",
            Law::Dmpc => "dmpc",
        }
    }
}

/// Controller gains. Per-axis gains are `[x, y, z]` with x = y (horizontal) and z vertical.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// Own tracking stiffness `Kp` (the seed's M), 1/s² per axis (default k1 = 0.08).
    pub kp: DVec3,
    /// Relative formation stiffness `Kc` (the seed's N), 1/s² per axis (default k1 = 0.08).
    /// For CB this is unused: CB couples with `kp`.
    pub kc: DVec3,
    /// Along-track damping `rV` (multirotor: horizontal damping `r`), 1/s (default 1).
    pub r_along: f64,
    /// Cross-track damping `romega` (multirotor: equal to `r_along`), 1/s (default 2).
    pub r_cross: f64,
    /// Vertical damping `rz`, 1/s (default 1).
    pub r_z: f64,
    /// CB velocity gain `kd`, 1/s (default: `r_along`, the fair comparison of DESIGN §3).
    pub kd: f64,
    /// CB pinning gain `b_i` to the reference, applied to every drone (default 1).
    pub pinning: f64,
    /// Integral action `beta` of the PH law (dimensionless, default 0 = off; see
    /// [`integral`]).
    pub ki: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Self {
            kp: DVec3::splat(0.08),
            kc: DVec3::splat(0.08),
            r_along: 1.0,
            r_cross: 2.0,
            r_z: 1.0,
            kd: 1.0,
            pinning: 1.0,
            ki: 0.0,
        }
    }
}

/// One drone's tracking errors at a control instant (written by the `errors` pass).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DroneError {
    /// Control-point position error `e = h - h_d`, m.
    pub e: DVec3,
    /// Control-point velocity error `edot`, m/s.
    pub edot: DVec3,
    /// Body-point error `p - r` (what metrics report), m.
    pub eb: DVec3,
    /// Feed-forward `hddot_d`, m/s².
    pub hddot_d: DVec3,
    /// Scale of the rounding of `e`, m: `|h|` plus the reference's
    /// ([`crate::reference::rounding`]); `eps` times it bounds the error of `e`.
    pub round_h: f64,
    /// Scale of the rounding of `edot`, m/s: `|hdot|` plus the reference's.
    pub round_hdot: f64,
}

/// Sums over the neighbours `j` of drone `i`, gathered by the coupling loop.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Coupling {
    /// `sum_j a_ij (e_i - e_j)`, m.
    pub de: DVec3,
    /// `sum_j a_ij (edot_i - edot_j)`, m/s.
    pub dedot: DVec3,
}

/// The damping `R_i edot = r_along (e1·edot) e1 + r_cross (e2·edot) e2 + r_z edot_z`.
#[inline(always)]
pub fn damping(g: &Gains, e1: (f64, f64), edot: DVec3) -> DVec3 {
    let (c, s) = e1;
    let along = c * edot.x + s * edot.y;
    let cross = -s * edot.x + c * edot.y;
    DVec3::new(
        g.r_along * along * c - g.r_cross * cross * s,
        g.r_along * along * s + g.r_cross * cross * c,
        g.r_z * edot.z,
    )
}

/// The desired control-point acceleration `u_i` of `law` (named like the shader's `law`),
/// with the integrator state `z` of the PH law's integral action ([`integral`]).
/// DMPC's command comes from its planner, not from a formula: here it is the feed-forward
/// alone (the backend passes the planned commands instead).
#[inline(always)]
pub fn law(law: Law, g: &Gains, err: &DroneError, c: &Coupling, e1: (f64, f64), z: DVec3) -> DVec3 {
    match law {
        Law::Ph => {
            let b = 1.0 + g.ki * g.ki;
            err.hddot_d
                - b * (g.kp * err.e)
                - b * (g.kc * c.de)
                - damping(g, e1, err.edot + g.ki * z)
        }
        Law::Cb => {
            err.hddot_d
                - g.kp * c.de
                - g.kd * c.dedot
                - g.pinning * (g.kp * err.e + g.kd * err.edot)
        }
        Law::Dmpc => err.hddot_d,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The PH law equals the seed's matrix form `(I⊗Kp + L⊗Kc)` applied to the stacked
    /// errors, for a 3-drone path graph.
    #[test]
    fn ph_law_is_the_gradient_of_h_d() {
        let g = Gains {
            kp: DVec3::new(0.1, 0.1, 0.3),
            kc: DVec3::new(0.2, 0.2, 0.05),
            ..Default::default()
        };
        let e = [
            DVec3::new(1.0, -2.0, 0.5),
            DVec3::new(0.3, 0.1, -1.0),
            DVec3::new(-0.7, 0.4, 0.2),
        ];
        // Laplacian of the path 0-1-2
        let lap = [[1.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]];
        for i in 0..3 {
            let de = (0..3).fold(DVec3::ZERO, |acc, j| acc + lap[i][j] * e[j]);
            let err = DroneError {
                e: e[i],
                ..Default::default()
            };
            let u = law(
                Law::Ph,
                &g,
                &err,
                &Coupling {
                    de,
                    ..Default::default()
                },
                (1.0, 0.0),
                DVec3::ZERO,
            );
            let grad =
                g.kp * e[i] + (0..3).fold(DVec3::ZERO, |acc, j| acc + lap[i][j] * (g.kc * e[j]));
            assert!((u + grad).length() < 1e-15);
        }
    }
}
