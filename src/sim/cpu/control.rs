//! The `control` pass: coupling through the CSR neighbours, the formation law, the input
//! map and the RK4 integration of one drone, with its share of the step's reductions.
//! Mirrors `shaders/control.wgsl` (same names, same order).

use crate::control::{hamiltonian, law, Coupling, DroneError, Gains, Law};
use crate::graph::Csr;
use crate::model::Vehicle;
use crate::sim::StepPartial;
use glam::DVec3;

/// Everything the control pass reads that is the same for every drone.
pub struct ControlParams<'a, V: Vehicle> {
    /// The vehicle model.
    pub vehicle: &'a V,
    /// Which law.
    pub law: Law,
    /// Its gains.
    pub gains: &'a Gains,
    /// Communication graph.
    pub graph: &'a Csr,
    /// All drones' errors at this instant (the neighbours are read from here).
    pub errs: &'a [DroneError],
    /// Each drone's prepared per-step quantities, from the `errors` pass.
    pub pres: &'a [V::Pre],
    /// Control period, s.
    pub dt: f64,
    /// Unit roundoff of the backend's arithmetic (f64 here), for the rounding allowance.
    pub eps: f64,
    /// Whether the held commands came from the law (false on the first step), so the
    /// zero-order-hold mismatch is meaningful.
    pub judged: bool,
    /// Planned commands `u_i` (DMPC), used instead of the explicit law.
    pub commands: Option<&'a [DVec3]>,
}

/// Drone `i`'s coupling sums alone (what [`control`] gathers beside its metric terms).
#[inline(always)]
pub fn coupling(law: Law, graph: &Csr, errs: &[DroneError], i: usize) -> Coupling {
    let err = &errs[i];
    let mut c = Coupling::default();
    for (j, a_ij) in graph.neighbours(i) {
        c.de += a_ij * (err.e - errs[j].e);
        if law == Law::Cb {
            c.dedot += a_ij * (err.edot - errs[j].edot);
        }
    }
    c
}

/// Steps the drones `first..first + states.len()` and returns their partial reductions.
#[inline(always)]
pub fn control<V: Vehicle>(
    p: &ControlParams<V>,
    first: usize,
    states: &mut [V::State],
) -> StepPartial {
    let mut part = StepPartial::default();
    for (k, s) in states.iter_mut().enumerate() {
        let i = first + k;
        let err = &p.errs[i];
        // Coupling through the CSR neighbours.
        let mut c = Coupling::default();
        let mut h_edges = 0.0;
        let mut cohesion_sq: f64 = 0.0;
        for (j, a_ij) in p.graph.neighbours(i) {
            let nj = &p.errs[j];
            let de = err.e - nj.e;
            c.de += a_ij * de;
            if p.law == Law::Cb {
                c.dedot += a_ij * (err.edot - nj.edot);
            }
            h_edges += hamiltonian::edge(p.gains, a_ij, de);
            cohesion_sq = cohesion_sq.max((err.eb - nj.eb).length_squared());
        }
        // The law, and how far the held commands had drifted from it (the ZOH mismatch).
        let pre = p.pres[i];
        let e1 = p.vehicle.along(s, &pre);
        let u = match p.commands {
            Some(cmds) => cmds[i],
            None => law(p.law, p.gains, err, &c, e1),
        };
        if p.judged {
            let delta = p.vehicle.held_accel(s, &pre) - u;
            part.edot_delta += (err.edot.length_squared() * delta.length_squared()).sqrt();
        }
        // Rounding allowance of H_d: its gradient times the rounding of the control point.
        let (h, hdot) = p.vehicle.control_point(s, &pre);
        let grad = p.gains.kp * err.e + p.gains.kc * c.de;
        part.h_round +=
            4.0 * p.eps * (grad.length() * h.length() + err.edot.length() * hdot.length());
        // Input map, then the plant over one period.
        let cmd = p.vehicle.input_map(s, &pre, u);
        let clamped = p.vehicle.integrate(s, &pre, p.dt);
        // Reductions.
        part.h_d += hamiltonian::own(p.gains, err) + h_edges;
        let eb2 = err.eb.length_squared();
        part.e_max_sq = part.e_max_sq.max(eb2);
        part.e_sq_sum += eb2;
        part.cohesion_sq = part.cohesion_sq.max(cohesion_sq);
        let rate = cmd.change / p.dt;
        part.cmd_rate_sum += rate;
        part.cmd_rate_sq_sum += rate * rate;
        part.saturated += (cmd.saturated || clamped) as u32;
        if part.nonfinite.is_none() && !p.vehicle.is_finite(s) {
            part.nonfinite = Some(i);
        }
    }
    part
}
