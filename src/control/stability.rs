//! Whether the formation loop is stable on the show drone. PH-IDA-PBC is designed for a
//! double integrator; the drone's autopilot (src/model/multirotor.rs) tracks its acceleration
//! setpoint through a velocity PID and an attitude lag `tau`, and a formation mode that is
//! too stiff for that lag grows. The graph's Laplacian modes decouple: mode `lambda` has the
//! stiffness `K = Kp + lambda Kc`, and per axis its linearised closed loop, state
//! `(e, v, T, eps_p, eps_v, I, z)` (hover, drag linearised away), is
//!
//! `e' = v`, `v' = T`, `u = -(1 + beta²) K e - r (v + beta z)`, `z' = beta K e`,
//! `T' = (u + K_vp (eps_v + K_p eps_p) + I - K_vd T - T) / tau`,
//! `eps_p' = eps_v`, `eps_v' = u - T`, `I' = K_vi (eps_v + K_p eps_p)`.
//!
//! Its poles are those of a 7×7 matrix; the Laplacian's spectrum lies in `[0, lambda_max]`
//! with `lambda_max <= 2 max_i deg_i` (Gershgorin), so the check scans that interval.

use crate::model::Multirotor;
use nalgebra::SMatrix;

/// Prefix of a scenario warning that is only a note on what a default chose (printed as a
/// notice).
pub const NOTE: &str = "note: ";

/// The slowest decay every mode must keep, 1/s (a 10 s time constant).
pub const MIN_DECAY: f64 = 0.1;

/// A show's fitted coupling is this share of the largest the linear model allows: the
/// model leaves out the 50 Hz sampling, the filter and the position error (measured: the
/// windy demo, RTK float with `ki = 0.5`, diverged at the model's limit kc = 0.255 and
/// holds at 0.2).
pub const FIT_MARGIN: f64 = 0.75;

/// Stiffness values scanned between the softest and the stiffest mode.
const SCAN: usize = 48;

/// One axis of the loop: the formation's gains and the autopilot's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisLoop {
    /// Own stiffness `Kp`, 1/s².
    pub kp: f64,
    /// Coupling stiffness `Kc`, 1/s².
    pub kc: f64,
    /// Damping `r`, 1/s.
    pub r: f64,
    /// Integral action `beta`.
    pub beta: f64,
    /// Autopilot position P, velocity P, I, D.
    pub autopilot: [f64; 4],
    /// Attitude/thrust time constant, s.
    pub tau: f64,
}

impl AxisLoop {
    /// The horizontal and the vertical axis of `drone` under the formation gains.
    pub fn axes(drone: &Multirotor, g: &super::Gains) -> [AxisLoop; 2] {
        let a = &drone.gains;
        let tau = drone.envelope.tau_s;
        [
            AxisLoop {
                kp: g.kp.x,
                kc: g.kc.x,
                r: g.r_along.min(g.r_cross),
                beta: g.ki,
                autopilot: [a.xy_p, a.xy_vel_p, a.xy_vel_i, a.xy_vel_d],
                tau,
            },
            AxisLoop {
                kp: g.kp.z,
                kc: g.kc.z,
                r: g.r_z,
                beta: g.ki,
                autopilot: [a.z_p, a.z_vel_p, a.z_vel_i, a.z_vel_d],
                tau,
            },
        ]
    }

    /// The largest real part of the poles of the mode with stiffness `k`, 1/s.
    pub fn growth(&self, k: f64) -> f64 {
        let [kpp, kvp, kvi, kvd] = self.autopilot;
        let (b, r, tau) = (self.beta, self.r, self.tau);
        // u as a row over the state (e, v, T, eps_p, eps_v, I, z).
        let u = [-(1.0 + b * b) * k, -r, 0.0, 0.0, 0.0, 0.0, -r * b];
        let mut m = SMatrix::<f64, 7, 7>::zeros();
        m[(0, 1)] = 1.0;
        m[(1, 2)] = 1.0;
        for c in 0..7 {
            m[(2, c)] = u[c] / tau;
            m[(4, c)] = u[c];
        }
        m[(2, 2)] += (-kvd - 1.0) / tau;
        m[(2, 3)] += kvp * kpp / tau;
        m[(2, 4)] += kvp / tau;
        m[(2, 5)] += 1.0 / tau;
        m[(3, 4)] = 1.0;
        m[(4, 2)] -= 1.0;
        m[(5, 3)] = kvi * kpp;
        m[(5, 4)] = kvi;
        m[(6, 0)] = b * k;
        if b == 0.0 {
            // z is then decoupled: give it a decaying pole instead of a spurious zero.
            m[(6, 6)] = -1.0;
        }
        m.complex_eigenvalues()
            .iter()
            .map(|z| z.re)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The worst growth over the modes of a Laplacian with spectrum in `[0, lambda_max]`, and
    /// the stiffness where it occurs.
    pub fn worst(&self, lambda_max: f64) -> (f64, f64) {
        (0..=SCAN)
            .map(|s| {
                let k = self.kp + self.kc * lambda_max * s as f64 / SCAN as f64;
                (self.growth(k), k)
            })
            .fold(
                (f64::NEG_INFINITY, 0.0),
                |a, b| if b.0 > a.0 { b } else { a },
            )
    }

    /// The decay rate of the mode of stiffness `k` on the ideal double integrator the law is
    /// designed for (`s² + r s + (1 + beta²) k`), 1/s.
    pub fn ideal_decay(&self, k: f64) -> f64 {
        let (r, k) = (self.r, (1.0 + self.beta * self.beta) * k);
        let disc = r * r - 4.0 * k;
        if disc < 0.0 {
            0.5 * r
        } else {
            0.5 * (r - disc.sqrt())
        }
    }

    /// Whether every mode decays at [`MIN_DECAY`], or at half the rate the design itself
    /// gives where that is slower (soft gains are slow by design, not unstable).
    pub fn stable(&self, lambda_max: f64) -> bool {
        (0..=SCAN).all(|s| {
            let k = self.kp + self.kc * lambda_max * s as f64 / SCAN as f64;
            self.growth(k) <= -MIN_DECAY.min(0.5 * self.ideal_decay(k))
        })
    }

    /// The largest coupling `kc' <= kc` that keeps every mode decaying at [`MIN_DECAY`]
    /// (bisection to 0.1 %), or None when even `kc' = 0` does not.
    pub fn fit_kc(&self, lambda_max: f64) -> Option<f64> {
        let with = |kc: f64| AxisLoop { kc, ..*self };
        if with(self.kc).stable(lambda_max) {
            return Some(self.kc);
        }
        if !with(0.0).stable(lambda_max) {
            return None;
        }
        let (mut lo, mut hi) = (0.0, self.kc);
        while hi - lo > 1e-3 * self.kc {
            let mid = 0.5 * (lo + hi);
            if with(mid).stable(lambda_max) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(lo)
    }
}

/// The Laplacian's largest eigenvalue, m: 80 power iterations from a fixed start (the
/// Rayleigh quotient converges from below), raised by 5 % and capped at Gershgorin's bound
/// (twice the largest weighted degree), which alone overstates it on irregular graphs (a
/// 100-drone hex lattice: 20 against 13.4).
pub fn lambda_max_bound(graph: &crate::graph::Csr) -> f64 {
    let n = graph.nodes();
    let gershgorin = (0..n).map(|i| graph.degree(i)).fold(0.0, f64::max) * 2.0;
    if n < 2 {
        return gershgorin;
    }
    // A deterministic start with every frequency in it.
    let mut x: Vec<f64> = (0..n)
        .map(|i| (i as f64 * 0.618_033_988_75).fract() - 0.5)
        .collect();
    let mut y = vec![0.0; n];
    let mut rq = 0.0;
    for _ in 0..80 {
        let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm == 0.0 {
            break;
        }
        x.iter_mut().for_each(|v| *v /= norm);
        graph.laplacian_apply(&x, &mut y);
        rq = x.iter().zip(&y).map(|(a, b)| a * b).sum::<f64>();
        std::mem::swap(&mut x, &mut y);
    }
    (1.05 * rq).min(gershgorin)
}

/// What the check found for both axes: `(horizontal, vertical)` worst growths (1/s) and
/// the stiffness of the worst mode (1/s²).
fn report(axes: &[AxisLoop; 2], lambda_max: f64) -> [(f64, f64); 2] {
    [axes[0].worst(lambda_max), axes[1].worst(lambda_max)]
}

/// A warning when a formation mode of `gains` over `graph` does not decay on `drone` (a
/// scenario's gains are the user's: they are reported, not changed).
pub fn check(
    drone: &Multirotor,
    gains: &super::Gains,
    graph: &crate::graph::Csr,
) -> Option<String> {
    let lmax = lambda_max_bound(graph);
    let axes = AxisLoop::axes(drone, gains);
    let r = report(&axes, lmax);
    let bad: Vec<String> = ["horizontal", "vertical"]
        .iter()
        .zip(r.iter().zip(&axes))
        .filter(|(_, (_, a))| !a.stable(lmax))
        .map(|(name, ((g, k), a))| {
            let fit = a
                .fit_kc(lmax)
                .map_or("no coupling fits: lower k1 or raise r".to_string(), |kc| {
                    format!("coupling kc <= {kc:.3} 1/s² fits")
                });
            format!("{name}: the mode of stiffness {k:.2} 1/s² grows at {g:+.3}/s ({fit})")
        })
        .collect();
    (!bad.is_empty()).then(|| {
        format!(
            "the formation loop is not stable on this drone (attitude lag tau = {} s, graph lambda_max {lmax:.1}): {}; docs/theory.md, \"The show drone\"",
            drone.envelope.tau_s,
            bad.join("; ")
        )
    })
}

/// `gains` with the coupling `Kc` lowered, axis by axis, to the largest that keeps every
/// mode decaying on `drone` (a show's default: the formation layer must not ask what the
/// drone's attitude lag cannot follow), and a note when it was lowered or cannot be fitted.
pub fn fit(
    drone: &Multirotor,
    gains: &super::Gains,
    graph: &crate::graph::Csr,
) -> (super::Gains, Option<String>) {
    let lmax = lambda_max_bound(graph);
    let axes = AxisLoop::axes(drone, gains);
    // The largest coupling the linear model allows, times FIT_MARGIN.
    let fitted = |a: &AxisLoop| {
        let ax = AxisLoop {
            kc: a.kc / FIT_MARGIN,
            ..*a
        };
        ax.fit_kc(lmax).map(|k| (k * FIT_MARGIN).min(a.kc))
    };
    let (h, v) = (fitted(&axes[0]), fitted(&axes[1]));
    let mut out = *gains;
    if let (Some(h), Some(v)) = (h, v) {
        out.kc = glam::DVec3::new(h, h, v);
        let note = (out.kc != gains.kc).then(|| {
            format!(
                "{NOTE}controller: coupling kc lowered from {:.3} to {h:.3} (horizontal) and {v:.3} (vertical) 1/s² so that every formation mode decays at >= {MIN_DECAY}/s on this drone (attitude lag tau = {} s, graph lambda_max {lmax:.1}); set controller.kc to choose it yourself",
                gains.kc.x, drone.envelope.tau_s
            )
        });
        (out, note)
    } else {
        (out, check(drone, gains, graph))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis(k: f64, r: f64, tau: f64) -> AxisLoop {
        AxisLoop {
            kp: k,
            kc: 0.0,
            r,
            beta: 0.0,
            autopilot: [0.95, 1.8, 0.4, 0.2],
            tau,
        }
    }

    #[test]
    fn soft_modes_decay_stiff_ones_grow_with_the_lag() {
        // Measured with the same matrix in numpy: critical stiffness 11.0 at r = 2,
        // tau = 0.15 s, and 17.75 at tau = 0.1 s.
        assert!(axis(10.5, 2.0, 0.15).growth(10.5) < 0.0);
        assert!(axis(11.5, 2.0, 0.15).growth(11.5) > 0.0);
        assert!(axis(17.0, 2.0, 0.1).growth(17.0) < 0.0);
        // The autopilot's slow integral mode bounds the decay of soft modes.
        let g = axis(1.0, 2.0, 0.15).growth(1.0);
        assert!((-0.3..-0.15).contains(&g), "{g}");
    }

    #[test]
    fn fit_kc_lands_on_the_margin() {
        let a = AxisLoop {
            kc: 1.0,
            ..axis(1.0, 2.0, 0.15)
        };
        let lmax = 16.0;
        assert!(!a.stable(lmax));
        let kc = a.fit_kc(lmax).unwrap();
        assert!(kc < 1.0 && kc > 0.2, "{kc}");
        assert!(AxisLoop { kc, ..a }.stable(lmax));
        assert!(!AxisLoop { kc: kc * 1.01, ..a }.stable(lmax));
    }
}
