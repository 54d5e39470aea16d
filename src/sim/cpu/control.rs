//! The `control` pass: coupling through the live CSR neighbours, the formation law with its
//! integral action, the input map and the RK4 integration of one drone under its wind (or
//! the failed drone's own motion), with its share of the step's reductions; the safety
//! filter between the law and the input map when it is on.
//! Mirrors `shaders/control.wgsl` (same names, same order).

use super::stages::{lap, Stage, StageClock};
use crate::control::cbf::{cbf, Neighbours, Sensed};
use crate::control::integral::Shift;
use crate::control::verlet::Reach;
use crate::control::{hamiltonian, law, Coupling, DroneError, Gains, Law};
use crate::graph::Csr;
use crate::model::{Command, InputCtx, Vehicle};
use crate::sim::StepPartial;
use crate::world::faults::{failed, FaultMode, Faults};
use crate::world::step::DroneWorld;
use crate::world::wake::WakeView;
use glam::DVec3;
use std::time::Instant;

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
    /// Failures and link drops.
    pub faults: &'a Faults,
    /// Seed of the link draws.
    pub seed: u32,
    /// This step's index.
    pub step: u32,
    /// The disturbed equilibrium the checked Hamiltonian is centred on.
    pub shift: Shift,
    /// Height of the ground, m.
    pub ground_z: f64,
    /// The safety filter (its constants and the broad phase's, worked out once), what every
    /// drone senses, their neighbour lists and how much nearer than at the lists' build a
    /// listed pair can be now, m (None: off).
    pub filter: Option<(Reach, &'a [Sensed], &'a Neighbours, f64)>,
    /// The drones' rotor wake: each drone's sources and where each drone is and how its air
    /// moves past it (None: `downwash` is off).
    pub wake: Option<WakeView<'a>>,
    /// Where the time goes, when `bench --stages` asks (None: not timed).
    pub clock: Option<&'a StageClock>,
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

/// What the coupling, the law and the filter leave for the reductions about one healthy
/// drone, after the plant has moved: its terms of the step's reductions, added then in the
/// order the shader adds them.
#[derive(Clone, Copy, Default)]
pub(super) struct Held {
    /// The formation's command, m/s².
    pub u: DVec3,
    /// `|m|`, the momentum error's norm, m/s.
    pub m_len: f64,
    /// `|a - u|` at the period's start, m/s².
    pub delta0: f64,
    /// The ZOH mismatch terms (the command's, the integrator's) of `edot_delta`.
    pub edot_delta: [f64; 2],
    /// The rounding allowance term.
    pub h_round: f64,
    /// The integrator's term of `H_d`.
    pub h_z: f64,
    /// The drone's own and its edges' terms of `H_d`.
    pub h_own: f64,
    /// Largest squared body-error difference to a live neighbour, m².
    pub cohesion_sq: f64,
    /// The stiffness demand's norm `|grad|`, m/s².
    pub grad_len: f64,
    /// The integral action holds still this period: on the ground, filtered, or the
    /// stiffness demand beyond the vehicle's integral range (and where the autopilot
    /// saturates, which the input map tells later).
    pub integ_held: bool,
    /// Otherwise its rate `K_i grad`, m/s².
    pub integ_rate: DVec3,
    /// The safety filter changed it.
    pub filtered: bool,
}

/// What the coupling stage gathers for one drone from its live CSR neighbours.
#[derive(Clone, Copy, Default)]
pub(super) struct Gathered {
    /// The coupling sums.
    pub c: Coupling,
    /// The drone's edges' terms of `H_d`.
    pub h_edges: f64,
    /// Largest squared body-error difference to a live neighbour, m².
    pub cohesion_sq: f64,
}

/// Steps the drones `first..first + states.len()` and returns their partial reductions;
/// `dw` are their world states and `links` the down flags of their CSR entries (empty when
/// links never drop).
///
/// In stages over the chunk, where the shader does one drone start to end: the coupling
/// (each drone's gathers through its live neighbours); the law and its energy terms; the
/// safety filter; the input map and the plant over the period for all of them at once
/// ([`Vehicle::input_map_many`], [`Vehicle::integrate_many`], in lanes); then each drone's
/// integrator, ground contact and reductions. Each drone's arithmetic and the order of the
/// sums are the one-pass order, so the results are the one-pass results bit for bit.
#[inline(always)]
pub fn control<V: Vehicle>(
    p: &ControlParams<V>,
    first: usize,
    states: &mut [V::State],
    dw: &mut [DroneWorld],
    links: &mut [bool],
) -> StepPartial {
    let mut part = StepPartial::default();
    let n = states.len();
    if let Some(wake) = &p.wake {
        // The wakes of the drones above, added to each drone's wind (the held wind the
        // plant, the autopilot and the checks read).
        let failed_j = |j: usize| failed(p.faults.word(j), p.step).is_some();
        for (k, d) in dw.iter_mut().enumerate() {
            d.wind.z -= wake.wake_at(first + k, failed_j);
        }
    }
    let base = p.graph.row_ptr[first] as usize;
    for a in (0..n).step_by(BLOCK) {
        let b = (a + BLOCK).min(n);
        let lk = if links.is_empty() {
            &mut links[0..0]
        } else {
            let at = |k: usize| p.graph.row_ptr[first + k] as usize - base;
            &mut links[at(a)..at(b)]
        };
        control_block(
            p,
            first + a,
            &mut states[a..b],
            &mut dw[a..b],
            lk,
            &mut part,
        );
    }
    part
}

/// Drones per block of the stages: a block's scratch (about 300 bytes a drone) stays in the
/// first-level cache from stage to stage, on the stack. A multiple of the plant's lanes.
pub const BLOCK: usize = 64;
const _: () = assert!(BLOCK % crate::model::lanes::LANES == 0);

/// [`control`]'s stages on one block of drones, adding to `part` in drone order.
#[inline(always)]
fn control_block<V: Vehicle>(
    p: &ControlParams<V>,
    first: usize,
    states: &mut [V::State],
    dw: &mut [DroneWorld],
    links: &mut [bool],
    part: &mut StepPartial,
) {
    let mut since = p.clock.map(|_| Instant::now());
    let n = states.len();
    let mut gathered = [Gathered::default(); BLOCK];
    let gathered = &mut gathered[..n];
    let mut live = [false; BLOCK];
    let live = &mut live[..n];
    coupling_stage(p, first, states, dw, links, gathered, live, part);
    lap(p.clock, Stage::Coupling, &mut since);
    let mut held = [Held::default(); BLOCK];
    let held = &mut held[..n];
    let mut grounded = [false; BLOCK];
    let grounded = &mut grounded[..n];
    law_stage(p, first, states, dw, gathered, live, held, grounded);
    lap(p.clock, Stage::Law, &mut since);
    let mut u_cmds = [DVec3::ZERO; BLOCK];
    let u_cmds = &mut u_cmds[..n];
    let mut ctxs = [InputCtx::default(); BLOCK];
    let ctxs = &mut ctxs[..n];
    let mut winds = [DVec3::ZERO; BLOCK];
    let winds = &mut winds[..n];
    filter_stage(
        p, first, dw, live, grounded, held, u_cmds, ctxs, winds, part,
    );
    lap(p.clock, Stage::Filter, &mut since);
    // The input map (the autopilot), then the plant over one period under each drone's
    // wind.
    let pres = &p.pres[first..first + n];
    let mut cmds = [Command::default(); BLOCK];
    let cmds = &mut cmds[..n];
    p.vehicle
        .input_map_many(states, pres, u_cmds, ctxs, live, cmds);
    lap(p.clock, Stage::Cascade, &mut since);
    let mut clamped = [false; BLOCK];
    let clamped = &mut clamped[..n];
    p.vehicle
        .integrate_many(states, pres, p.dt, winds, live, clamped);
    lap(p.clock, Stage::Plant, &mut since);
    reductions(p, first, states, dw, held, live, winds, cmds, clamped, part);
    lap(p.clock, Stage::Reductions, &mut since);
}

/// The coupling through the live CSR neighbours of every drone of the chunk (and a failed
/// drone's own motion: it is not live).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn coupling_stage<V: Vehicle>(
    p: &ControlParams<V>,
    first: usize,
    states: &mut [V::State],
    dw: &mut [DroneWorld],
    links: &mut [bool],
    gathered: &mut [Gathered],
    live: &mut [bool],
    part: &mut StepPartial,
) {
    let g = p.gains;
    let lk = p.faults.links;
    let base = p.graph.row_ptr[first] as usize;
    for (k, (s, d)) in states.iter_mut().zip(dw.iter_mut()).enumerate() {
        let i = first + k;
        let err = &p.errs[i];
        let fault = failed(p.faults.word(i), p.step);
        // Sums in locals (kept in registers), written once.
        let mut c = Coupling::default();
        let (mut h_edges, mut cohesion_sq) = (0.0, 0.0f64);
        let (r0, r1) = (p.graph.row_ptr[i] as usize, p.graph.row_ptr[i + 1] as usize);
        for e in r0..r1 {
            let j = p.graph.col[e] as usize;
            let mut down = false;
            if lk.on {
                let was = &mut links[e - base];
                down = lk.down(p.seed, i as u32, j as u32, p.step, *was);
                *was = down;
                part.dropped += down as u32;
            }
            if down || fault.is_some() || failed(p.faults.word(j), p.step).is_some() {
                continue;
            }
            let a_ij = p.graph.weight[e];
            let nj = &p.errs[j];
            let de = err.e - nj.e;
            c.de += a_ij * de;
            if p.law == Law::Cb {
                c.dedot += a_ij * (err.edot - nj.edot);
            }
            h_edges += hamiltonian::edge(g, a_ij, de);
            cohesion_sq = cohesion_sq.max((err.eb - nj.eb).length_squared());
        }
        gathered[k] = Gathered {
            c,
            h_edges,
            cohesion_sq,
        };
        if let Some(mode) = fault {
            p.vehicle.failed_step(s, mode, d.wind, p.ground_z, p.dt);
            // A drone that hovers or lands still draws power; one that falls has its
            // motors off.
            if mode != FaultMode::Fall {
                d.energy_j += p.dt * p.vehicle.power_w(s, d.wind, p.ground_z);
            }
            live[k] = false;
            continue;
        }
        part.healthy += 1;
        live[k] = true;
    }
}

/// The law of every live drone, and how far the held commands (and the integrator's held
/// rate) had drifted from it (the ZOH mismatch, see control/integral.rs), with its other
/// terms of the step's reductions.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn law_stage<V: Vehicle>(
    p: &ControlParams<V>,
    first: usize,
    states: &[V::State],
    dw: &[DroneWorld],
    gathered: &[Gathered],
    live: &[bool],
    held: &mut [Held],
    grounded: &mut [bool],
) {
    let g = p.gains;
    for k in (0..states.len()).filter(|&k| live[k]) {
        let (i, s, d) = (first + k, &states[k], &dw[k]);
        let (err, pre, c) = (&p.errs[i], &p.pres[i], &gathered[k].c);
        let e1 = p.vehicle.along(s, pre);
        let z = d.integ.z;
        let u = match p.commands {
            Some(cmds) => cmds[i],
            None => law(p.law, g, err, c, e1, z),
        };
        grounded[k] = p.vehicle.on_ground(s, p.ground_z);
        let h = &mut held[k];
        *h = Held::default();
        let grad = g.kp * (err.e - p.shift.e) + g.kc * c.de;
        let m = err.edot + g.ki * z - p.shift.s;
        if p.judged {
            let delta = p.vehicle.held_accel(s, pre, d.wind) - u;
            h.delta0 = delta.length();
            h.edot_delta[0] = (m.length_squared() * delta.length_squared()).sqrt();
            if g.ki > 0.0 {
                let dz = d.integ.rate - g.ki * grad;
                let hz = g.ki * m + (z - p.shift.z);
                h.edot_delta[1] = (hz.length_squared() * dz.length_squared()).sqrt();
            }
        }
        // Rounding allowance of H_d: its gradient times the rounding of the errors (the
        // control point's and the reference's, scaled in the errors pass).
        let grad_len = grad.length();
        h.grad_len = grad_len;
        h.h_round = 4.0 * p.eps * (grad_len * err.round_h + m.length() * err.round_hdot);
        if g.ki > 0.0 {
            h.integ_rate = g.ki * grad;
            h.h_z = 0.5 * (z - p.shift.z).length_squared();
        }
        let es = err.e - p.shift.e;
        h.h_own = hamiltonian::own(g, es, m) + gathered[k].h_edges;
        h.u = u;
        h.m_len = m.length();
        h.cohesion_sq = gathered[k].cohesion_sq;
    }
}

/// The safety filter on every live drone in the air (the law's command where no barrier is
/// threatened; a drone resting on the ground is not filtered: the ground holds it, and the
/// filter's braking bound would only keep it from lifting off), then the input map's
/// context and the integrator's hold.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn filter_stage<V: Vehicle>(
    p: &ControlParams<V>,
    first: usize,
    dw: &[DroneWorld],
    live: &[bool],
    grounded: &[bool],
    held: &mut [Held],
    u_cmds: &mut [DVec3],
    ctxs: &mut [InputCtx],
    winds: &mut [DVec3],
    part: &mut StepPartial,
) {
    let mut cands = Vec::new();
    let integral_range = p.vehicle.integral_range();
    for k in (0..dw.len()).filter(|&k| live[k]) {
        let (i, d, h) = (first + k, &dw[k], &mut held[k]);
        let err = &p.errs[i];
        let (u_cmd, filtered) = match &p.filter {
            Some((rc, sense, nbrs, nearer)) if !grounded[k] => {
                let dist = p.vehicle.disturbance(d.wind);
                let failed_j = |j: usize| failed(p.faults.word(j), p.step).is_some();
                let f = cbf(
                    i,
                    h.u,
                    dist,
                    sense,
                    nbrs.listed_at(i, *nearer),
                    failed_j,
                    rc,
                    part.barrier_min.unwrap_or(f64::INFINITY),
                    &mut cands,
                );
                if f.h_min.is_finite() {
                    part.barrier_min = Some(part.barrier_min.map_or(f.h_min, |b| b.min(f.h_min)));
                }
                (f.u, f.acted)
            }
            _ => (h.u, false),
        };
        // Input map (the autopilot), then the integrator: its rate held over the period (z
        // continuous, piecewise linear), and held still (conditional integration, no
        // wind-up) while the command saturates or is filtered, the stiffness demand is beyond
        // the vehicle's integral range, or the drone rests on the ground; the autopilot's own
        // integrators hold on the first conditions.
        ctxs[k] = InputCtx {
            // The multirotor's control point is its body: e - eb is the estimate's error.
            position_error: err.e - err.eb,
            wind: d.wind,
            hold: grounded[k] || filtered,
            dt: p.dt,
        };
        u_cmds[k] = u_cmd;
        h.integ_held = p.gains.ki > 0.0 && (grounded[k] || filtered || h.grad_len > integral_range);
        h.filtered = filtered;
        winds[k] = d.wind;
    }
}

/// After the plant: each live drone's integrator and ground contact, and the step's
/// reductions in drone order.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn reductions<V: Vehicle>(
    p: &ControlParams<V>,
    first: usize,
    states: &mut [V::State],
    dw: &mut [DroneWorld],
    held: &[Held],
    live: &[bool],
    winds: &[DVec3],
    cmds: &[Command],
    clamped: &[bool],
    part: &mut StepPartial,
) {
    let g = p.gains;
    for (k, s) in states.iter_mut().enumerate() {
        let i = first + k;
        if !live[k] {
            if part.nonfinite.is_none() && !p.vehicle.is_finite(s) {
                part.nonfinite = Some(i);
            }
            continue;
        }
        let (h, err, pre, wind, cmd) = (&held[k], &p.errs[i], &p.pres[i], winds[k], cmds[k]);
        // The integrator's rate, held over the period.
        if g.ki > 0.0 {
            let d = &mut dw[k];
            d.integ.rate = if h.integ_held || cmd.saturated {
                DVec3::ZERO
            } else {
                h.integ_rate
            };
            d.integ.z += p.dt * d.integ.rate;
        }
        if p.judged {
            part.edot_delta += h.edot_delta[0];
            if g.ki > 0.0 {
                part.edot_delta += h.edot_delta[1];
            }
        }
        part.h_round += h.h_round;
        if g.ki > 0.0 {
            part.h_d += h.h_z;
        }
        let clamped = p.vehicle.ground_contact(s, p.ground_z) || clamped[k];
        // The energy drawn over the period, at the power of its end.
        dw[k].energy_j += p.dt * p.vehicle.power_w(s, wind, p.ground_z);
        // A lagged actuator's mismatch moves within the period: the bound takes the larger
        // of its values at the period's ends (the thrust moves on a near-straight line, so
        // |a - u| is largest at an end), and |m| grown by at most dt (|u - hddot_d| + |a - u|)
        // over the period.
        if p.judged && V::LAGGED {
            let delta1 = (p.vehicle.held_accel(s, pre, wind) - h.u).length();
            let dmax = h.delta0.max(delta1);
            let m_max = h.m_len + p.dt * ((h.u - err.hddot_d).length() + dmax);
            part.edot_delta += m_max * dmax - h.m_len * h.delta0;
        }
        // Reductions.
        part.h_d += h.h_own;
        let eb2 = err.eb.length_squared();
        part.e_max_sq = part.e_max_sq.max(eb2);
        part.e_sq_sum += eb2;
        part.cohesion_sq = part.cohesion_sq.max(h.cohesion_sq);
        let rate = cmd.change / p.dt;
        part.cmd_rate_sum += rate;
        part.cmd_rate_sq_sum += rate * rate;
        part.saturated += (cmd.saturated || clamped || h.filtered) as u32;
        part.filtered += h.filtered as u32;
        if part.nonfinite.is_none() && !p.vehicle.is_finite(s) {
            part.nonfinite = Some(i);
        }
    }
}
