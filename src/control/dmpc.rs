//! The distributed MPC baseline (DESIGN §3, Luis & Schoellig 2019 style): every drone
//! solves a small QP each control period with Clarabel (a pure-Rust interior-point solver),
//! over a horizon of `K` steps of `h` seconds of its control point's error.
//!
//! Per drone `i`, per axis, the plan is the error acceleration `v_k = u_k - hddot_d(t + k h)`
//! held over each step of a discrete double integrator. The cost is
//!
//! ```text
//! J = sum_k=1..K h [ q_track |e_k|² + q_vel |edot_k|² + q_form sum_j a_ij |e_k - ê_j(t + k h)|² ]
//!   + sum_k=0..K-1 h r_effort |v_k|²  +  sum_k (r_delta / h) |u_k - u_k-1|²  +  z_Kᵀ P_T z_K
//! ```
//!
//! where `ê_j` is neighbour `j`'s plan broadcast at the previous period (all drones plan
//! from the same broadcast: synchronous, distributed), `u_-1` the command applied last
//! period and `P_T` the discrete Riccati cost-to-go of the own-tracking terms, so that
//! without constraints and neighbours the finite horizon acts like the infinite-horizon LQR.
//! With `r_effort = 1`, `q_track = k1²` and `q_vel = r² - 2 k1` that LQR is exactly the
//! feedback `-k1 e - r edot` of the PH law's own tracking: [`DmpcParams::from_gains`] is the
//! fair mapping the comparison uses.
//!
//! Constraint `|u_k| <= a_max` on every stage, as it is: one second-order cone per stage,
//! `(a_max, ff_k + v_k) ∈ SOC(4)` (OSQP, the earlier solver, took only linear rows, so the
//! ball was an inscribed polytope with `|u_z| <= a_max / 4`). The command is scaled back into
//! the ball after the solve to remove the solver's tolerance (how far that was, is reported as
//! [`DmpcStats::max_violation`]).
//!
//! **The closed form first.** The QP is strictly convex with one ball per stage. Its
//! unconstrained optimum solves `H v = -f` per axis (`H`, K × K, factored once per weighted
//! degree by Cholesky); where it keeps every stage inside its ball it is the constrained
//! optimum too, exactly, and no interior-point method runs. Only where a ball binds (large
//! errors: takeoff, a gust) is the QP handed to Clarabel. On the comparison's hexagon that is
//! the rule: the closed form is ~100x cheaper than an interior-point solve (`compare --quick
//! --sizes 7`: 3.4 µs against 348 µs a QP; [`DmpcStats::closed_form`] counts them).
//!
//! One Clarabel solver is kept per weighted degree: its `P` and `A` (and so the KKT system's
//! structure and equilibration) are fixed, and each period only `q` and `b` are written into
//! it (data updates, presolve off). An interior-point method starts each solve afresh: there
//! is no warm start. On the seed's hexagon a QP takes 5–7 iterations. No crate fitted better:
//! OSQP (C, needs cmake) is not buildable here, and the pure-Rust first-order solvers take
//! linear constraints or need many iterations for 1e-8; the closed form needs no solver.

use crate::control::DroneError;
use crate::error::{Error, Result};
use crate::graph::Csr;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SecondOrderConeT,
    SolverStatus,
};
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::time::Instant;

/// Constraint rows per horizon step: the cone `(a_max, u_x, u_y, u_z)`.
const ROWS: usize = 4;

/// DMPC horizon and weights (DESIGN §3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DmpcParams {
    /// Horizon `K`, steps (default 15).
    pub horizon: usize,
    /// Prediction step `h`, s (default 0.2).
    pub step_s: f64,
    /// Weight of the own tracking error `q_track`, 1/s⁴ (default k1²).
    pub q_track: f64,
    /// Weight of the velocity error `q_vel`, 1/s² (default r² - 2 k1).
    pub q_vel: f64,
    /// Weight of the relative error to each neighbour's plan `q_form`, 1/s⁴ (default k1²).
    pub q_form: f64,
    /// Weight of the effort `|u - hddot_d|²` (default 1; the others are relative to it).
    pub r_effort: f64,
    /// Weight of the input change `|u_k - u_k-1|²/h`, s² (default h²: a change over one step
    /// costs as much as holding it).
    pub r_delta: f64,
    /// Bound on the commanded acceleration `|u|`, m/s² (the vehicle's `a_max`).
    pub a_max: f64,
}

impl DmpcParams {
    /// The weights whose unconstrained, uncoupled LQR is the PH law's own feedback
    /// `-k1 e - r edot` (`r >= sqrt(2 k1)`; below, `q_vel` is 0 and the LQR is damped more).
    pub fn from_gains(k1: f64, r: f64, a_max: f64) -> Self {
        let h = 0.2;
        Self {
            horizon: 15,
            step_s: h,
            q_track: k1 * k1,
            q_vel: (r * r - 2.0 * k1).max(0.0),
            q_form: k1 * k1,
            r_effort: 1.0,
            r_delta: h * h,
            a_max,
        }
    }
}

/// What the planner did over a run (written to `metrics.json`).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct DmpcStats {
    /// QPs solved (drones × periods).
    pub solves: u64,
    /// QPs the solver did not solve (the previous plan was flown instead).
    pub failures: u64,
    /// Mean interior-point iterations per QP that Clarabel solved.
    pub mean_iterations: f64,
    /// QPs whose unconstrained optimum kept every stage inside `|u| <= a_max`: solved in
    /// closed form (one Cholesky solve per axis), exactly, without Clarabel.
    #[serde(default)]
    pub closed_form: u64,
    /// Wall time of planning (plans, QP data, solves), s.
    pub seconds: f64,
    /// Planning time per drone per period, s.
    pub seconds_per_solve: f64,
    /// Largest `|u|` commanded, m/s² (never above `a_max`).
    pub max_command: f64,
    /// Largest relative violation of the polytope by the solver's raw solution before projection.
    pub max_violation: f64,
}

/// The planners of every drone, with their broadcast plans.
pub struct Dmpc {
    p: DmpcParams,
    /// `s[(k-1) K + m]`: effect of `v_m` on `e_k`, per axis.
    s: Vec<f64>,
    /// `t[(k-1) K + m]`: effect of `v_m` on `edot_k`.
    t: Vec<f64>,
    /// Terminal cost `P_T` on `[e_K, edot_K]`.
    p_term: [[f64; 2]; 2],
    /// One solver per weighted degree (the quadratic part depends on it only).
    classes: HashMap<u64, Class>,
    degree: Vec<f64>,
    /// Broadcast plans: knots `e`, `edot` (K+1 per drone), inputs `v` (K per drone), made at `plan_t0`.
    plan_e: Vec<DVec3>,
    plan_edot: Vec<DVec3>,
    plan_v: Vec<DVec3>,
    next_e: Vec<DVec3>,
    next_edot: Vec<DVec3>,
    next_v: Vec<DVec3>,
    plan_t0: f64,
    started: bool,
    u_prev: Vec<DVec3>,
    commands: Vec<DVec3>,
    stats: DmpcStats,
    iterations: u64,
}

/// The QP of drones of one weighted degree: the Cholesky factor of its per-axis quadratic
/// part `H` (for the unconstrained optimum) and Clarabel's solver (for the rest).
struct Class {
    /// `H = L Lᵀ` (K × K): the same for the three axes.
    chol: nalgebra::Cholesky<f64, nalgebra::Dyn>,
    solver: DefaultSolver<f64>,
}

/// How one QP was solved.
enum Solved {
    /// The unconstrained optimum `H v = -f` (per axis) lies inside every stage's ball: it is
    /// the constrained optimum too, exactly (no interior-point iterations).
    ClosedForm(Vec<f64>),
    /// Clarabel's solution, with its iterations.
    Clarabel(Vec<f64>, u32),
    /// Clarabel did not solve it.
    Failed(u32),
}

/// Clarabel's settings: its default tolerances (1e-8 on gap and feasibility) and iteration
/// limit (200); presolve off so that `q` and `b` can be updated in place.
fn settings() -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .build()
        .expect("constant settings are valid")
}

impl Dmpc {
    /// Planners for the drones of `graph`.
    pub fn new(p: DmpcParams, graph: &Csr) -> Self {
        let (k, h) = (p.horizon, p.step_s);
        let mut s = vec![0.0; k * k];
        let mut t = vec![0.0; k * k];
        for kk in 1..=k {
            for m in 0..kk {
                s[(kk - 1) * k + m] = h * h * (kk as f64 - m as f64 - 0.5);
                t[(kk - 1) * k + m] = h;
            }
        }
        let n = graph.nodes();
        let degree = (0..n).map(|i| graph.degree(i)).collect();
        Self {
            p,
            s,
            t,
            p_term: riccati(p.q_track * h, p.q_vel * h, p.r_effort * h, h),
            classes: HashMap::new(),
            degree,
            plan_e: vec![DVec3::ZERO; n * (k + 1)],
            plan_edot: vec![DVec3::ZERO; n * (k + 1)],
            plan_v: vec![DVec3::ZERO; n * k],
            next_e: vec![DVec3::ZERO; n * (k + 1)],
            next_edot: vec![DVec3::ZERO; n * (k + 1)],
            next_v: vec![DVec3::ZERO; n * k],
            plan_t0: 0.0,
            started: false,
            u_prev: vec![DVec3::ZERO; n],
            commands: vec![DVec3::ZERO; n],
            stats: DmpcStats::default(),
            iterations: 0,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &DmpcParams {
        &self.p
    }

    /// The commands `u_i` of the last [`Dmpc::plan`], m/s².
    pub fn commands(&self) -> &[DVec3] {
        &self.commands
    }

    /// What the planners did so far.
    pub fn stats(&self) -> DmpcStats {
        let mut s = self.stats;
        if s.solves > 0 {
            s.mean_iterations = self.iterations as f64 / (s.solves - s.closed_form).max(1) as f64;
            s.seconds_per_solve = s.seconds / s.solves as f64;
        }
        s
    }

    /// Plans every drone at time `t` (s) from its errors `errs` and the neighbours' plans of
    /// the previous period; `ff(i, k)` is drone `i`'s feed-forward `hddot_d(t + k h)`.
    pub fn plan(
        &mut self,
        t: f64,
        errs: &[DroneError],
        graph: &Csr,
        ff: impl Fn(usize, usize) -> DVec3,
    ) -> Result<()> {
        let start = Instant::now();
        let (k, h) = (self.p.horizon, self.p.step_s);
        if !self.started {
            // No broadcast yet: everyone's plan is "no correction" from where it is.
            for (i, e) in errs.iter().enumerate() {
                let zero = vec![DVec3::ZERO; k];
                self.propagate(i, e.e, e.edot, &zero, false);
                self.u_prev[i] = e.hddot_d;
            }
            std::mem::swap(&mut self.plan_e, &mut self.next_e);
            std::mem::swap(&mut self.plan_edot, &mut self.next_edot);
            self.plan_t0 = t;
            self.started = true;
        }
        let s0 = t - self.plan_t0;
        let (nx, m) = (3 * k, ROWS * k);
        let mut q = vec![0.0; nx];
        let mut b = vec![0.0; m];
        let mut ffk = vec![DVec3::ZERO; k];
        let mut target = vec![DVec3::ZERO; k];
        let mut v = vec![DVec3::ZERO; k];
        for (i, err) in errs.iter().enumerate() {
            for (kk, f) in ffk.iter_mut().enumerate() {
                *f = if kk == 0 { err.hddot_d } else { ff(i, kk) };
            }
            // sum_j a_ij ê_j at t + k h, k = 1..K.
            target.iter_mut().for_each(|x| *x = DVec3::ZERO);
            for (j, a) in graph.neighbours(i) {
                for (kk, x) in target.iter_mut().enumerate() {
                    *x += a * self.plan_at(j, s0 + (kk + 1) as f64 * h);
                }
            }
            self.linear_term(err, self.degree[i], &ffk, &target, self.u_prev[i], &mut q);
            self.cone_offsets(&ffk, &mut b);
            let d = self.degree[i];
            let x = match self.solve(d, &q, &b, &ffk)? {
                Solved::ClosedForm(x) => {
                    self.stats.closed_form += 1;
                    Some(x)
                }
                Solved::Clarabel(x, it) => {
                    self.iterations += u64::from(it);
                    Some(x)
                }
                Solved::Failed(it) => {
                    self.iterations += u64::from(it);
                    None
                }
            };
            self.stats.solves += 1;
            let solved = x.is_some();
            if let Some(x) = x.filter(|_| solved) {
                for (kk, vk) in v.iter_mut().enumerate() {
                    *vk = DVec3::new(x[3 * kk], x[3 * kk + 1], x[3 * kk + 2]);
                }
            } else {
                // Fly the previous plan's input of this instant (and keep it as the plan).
                self.stats.failures += 1;
                for (kk, x) in v.iter_mut().enumerate() {
                    let st = ((s0 + kk as f64 * h) / h).floor() as usize;
                    *x = if st < k {
                        self.plan_v[j_idx(i, st, k)]
                    } else {
                        DVec3::ZERO
                    };
                }
            }
            let (u, violation) = self.project(ffk[0] + v[0]);
            self.stats.max_violation = self.stats.max_violation.max(violation);
            self.stats.max_command = self.stats.max_command.max(u.length());
            self.commands[i] = u;
            self.u_prev[i] = u;
            self.propagate(i, err.e, err.edot, &v, true);
        }
        std::mem::swap(&mut self.plan_e, &mut self.next_e);
        std::mem::swap(&mut self.plan_edot, &mut self.next_edot);
        std::mem::swap(&mut self.plan_v, &mut self.next_v);
        self.plan_t0 = t;
        self.stats.seconds += start.elapsed().as_secs_f64();
        Ok(())
    }

    /// Writes drone `i`'s next plan: knots from `(e0, edot0)` under inputs `v`.
    fn propagate(&mut self, i: usize, e0: DVec3, edot0: DVec3, v: &[DVec3], inputs: bool) {
        let (k, h) = (self.p.horizon, self.p.step_s);
        let (mut e, mut ed) = (e0, edot0);
        for kk in 0..=k {
            self.next_e[i * (k + 1) + kk] = e;
            self.next_edot[i * (k + 1) + kk] = ed;
            if let Some(&vk) = v.get(kk) {
                e += h * ed + 0.5 * h * h * vk;
                ed += h * vk;
                if inputs {
                    self.next_v[j_idx(i, kk, k)] = vk;
                }
            }
        }
    }

    /// Drone `j`'s broadcast error at `s` seconds after the broadcast (constant velocity
    /// beyond its horizon).
    fn plan_at(&self, j: usize, s: f64) -> DVec3 {
        let (k, h) = (self.p.horizon, self.p.step_s);
        let st = (s / h).floor().max(0.0) as usize;
        let b = j * (k + 1);
        if st >= k {
            return self.plan_e[b + k] + (s - k as f64 * h) * self.plan_edot[b + k];
        }
        let tau = s - st as f64 * h;
        self.plan_e[b + st]
            + tau * self.plan_edot[b + st]
            + 0.5 * tau * tau * self.plan_v[j_idx(j, st, k)]
    }

    /// The QP's `q` (twice the linear coefficient of `J` in the stacked inputs).
    fn linear_term(
        &self,
        err: &DroneError,
        degree: f64,
        ffk: &[DVec3],
        target: &[DVec3],
        u_prev: DVec3,
        q: &mut [f64],
    ) {
        let p = &self.p;
        let (k, h) = (p.horizon, p.step_s);
        let mut f = vec![DVec3::ZERO; k];
        let w_pos = h * (p.q_track + p.q_form * degree);
        for kk in 1..=k {
            let a = err.e + kk as f64 * h * err.edot;
            let b = err.edot;
            let mut cs = w_pos * a - h * p.q_form * target[kk - 1];
            let mut ct = h * p.q_vel * b;
            if kk == k {
                let pt = &self.p_term;
                cs += pt[0][0] * a + pt[0][1] * b;
                ct += pt[1][0] * a + pt[1][1] * b;
            }
            for (mm, fm) in f.iter_mut().enumerate().take(kk) {
                let row = (kk - 1) * k + mm;
                *fm += self.s[row] * cs + self.t[row] * ct;
            }
        }
        // Input change: (v_k - v_k-1 + c_k) with c_0 = ff_0 - u_prev, c_k = ff_k - ff_k-1.
        let w_d = p.r_delta / h;
        for kk in 0..k {
            let c = if kk == 0 {
                ffk[0] - u_prev
            } else {
                ffk[kk] - ffk[kk - 1]
            };
            f[kk] += w_d * c;
            if kk > 0 {
                f[kk - 1] -= w_d * c;
            }
        }
        for (kk, fk) in f.iter().enumerate() {
            q[3 * kk] = 2.0 * fk.x;
            q[3 * kk + 1] = 2.0 * fk.y;
            q[3 * kk + 2] = 2.0 * fk.z;
        }
    }

    /// The cones' offsets `b`: `s_k = b_k - A v = (a_max, ff_k + v_k)` for every stage.
    fn cone_offsets(&self, ffk: &[DVec3], b: &mut [f64]) {
        for (kk, f) in ffk.iter().enumerate() {
            b[ROWS * kk..ROWS * (kk + 1)].copy_from_slice(&[self.p.a_max, f.x, f.y, f.z]);
        }
    }

    /// Solves the QP of a drone of weighted degree `d` with linear term `q` and cone offsets
    /// `b` (feed-forwards `ffk`): in closed form where the unconstrained optimum is feasible,
    /// else by Clarabel.
    fn solve(&mut self, d: f64, q: &[f64], b: &[f64], ffk: &[DVec3]) -> Result<Solved> {
        let key = d.to_bits();
        if !self.classes.contains_key(&key) {
            let class = self.setup(d, q, b)?;
            self.classes.insert(key, class);
        }
        let class = self.classes.get_mut(&key).expect("inserted above");
        let k = self.p.horizon;
        // P = 2 H per axis and q = 2 f: the stationary point solves H v = -f.
        let mut x = vec![0.0; 3 * k];
        for axis in 0..3 {
            let f = nalgebra::DVector::from_iterator(k, (0..k).map(|kk| -0.5 * q[3 * kk + axis]));
            let v = class.chol.solve(&f);
            for kk in 0..k {
                x[3 * kk + axis] = v[kk];
            }
        }
        let inside = (0..k).all(|kk| {
            let u = ffk[kk] + DVec3::new(x[3 * kk], x[3 * kk + 1], x[3 * kk + 2]);
            u.length() <= self.p.a_max
        });
        if inside && x.iter().all(|v| v.is_finite()) {
            return Ok(Solved::ClosedForm(x));
        }
        let solver = &mut class.solver;
        solver
            .update_q(&q.to_vec())
            .and_then(|()| solver.update_b(&b.to_vec()))
            .map_err(|e| Error::Backend(format!("DMPC: Clarabel refused new data: {e}")))?;
        solver.solve();
        let sol = &solver.solution;
        let ok = matches!(
            sol.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        ) && sol.x.iter().all(|x| x.is_finite());
        Ok(if ok {
            Solved::Clarabel(sol.x.clone(), sol.iterations)
        } else {
            Solved::Failed(sol.iterations)
        })
    }

    /// The QP class of a drone of weighted degree `d`: its quadratic part's factor and
    /// Clarabel's solver with the constraint matrix (`q` and `b` are replaced at every solve).
    fn setup(&self, d: f64, q: &[f64], b: &[f64]) -> Result<Class> {
        let p = &self.p;
        let (k, h) = (p.horizon, p.step_s);
        // Per-axis quadratic H (K × K), J = vᵀ H v + 2 fᵀ v.
        let mut hm = vec![0.0; k * k];
        let w_pos = h * (p.q_track + p.q_form * d);
        let pt = &self.p_term;
        for kk in 1..=k {
            let r = (kk - 1) * k;
            for a in 0..k {
                for b in 0..k {
                    let (sa, sb, ta, tb) =
                        (self.s[r + a], self.s[r + b], self.t[r + a], self.t[r + b]);
                    let mut x = w_pos * sa * sb + h * p.q_vel * ta * tb;
                    if kk == k {
                        x += pt[0][0] * sa * sb
                            + pt[0][1] * (sa * tb + ta * sb)
                            + pt[1][1] * ta * tb;
                    }
                    hm[a * k + b] += x;
                }
            }
        }
        let w_d = p.r_delta / h;
        for a in 0..k {
            hm[a * k + a] += h * p.r_effort + w_d * if a + 1 < k { 2.0 } else { 1.0 };
            if a + 1 < k {
                hm[a * k + a + 1] -= w_d;
                hm[(a + 1) * k + a] -= w_d;
            }
        }
        let nx = 3 * k;
        // P: the upper triangle of the block-diagonal (one block per axis) 2 H.
        let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
        for col in 0..nx {
            for row in (col % 3..=col).step_by(3) {
                pi.push(row);
                pj.push(col);
                pv.push(2.0 * hm[(row / 3) * k + col / 3]);
            }
        }
        let pmat = CscMatrix::new_from_triplets(nx, nx, pi, pj, pv);
        // A: -I from v_k into rows 1..4 of stage k's cone (row 0 is the constant a_max).
        let m = ROWS * k;
        let (ai, aj): (Vec<usize>, Vec<usize>) = (0..nx)
            .map(|col| (ROWS * (col / 3) + 1 + col % 3, col))
            .unzip();
        let amat = CscMatrix::new_from_triplets(m, nx, ai, aj, vec![-1.0; nx]);
        let cones = vec![SecondOrderConeT(ROWS); k];
        let solver = DefaultSolver::new(&pmat, q, &amat, b, &cones, settings())
            .map_err(|e| Error::Backend(format!("DMPC: Clarabel refused the QP: {e}")))?;
        let chol = nalgebra::DMatrix::from_row_slice(k, k, &hm)
            .cholesky()
            .ok_or_else(|| {
                Error::Backend("DMPC: the QP's quadratic part is not positive definite".into())
            })?;
        Ok(Class { chol, solver })
    }

    /// `u` scaled back into the ball `|u| <= a_max`, and how far outside it was (relative).
    fn project(&self, u: DVec3) -> (DVec3, f64) {
        let over = u.length() / self.p.a_max;
        if over > 1.0 {
            (u / over, over - 1.0)
        } else {
            (u, 0.0)
        }
    }
}

/// Index of drone `i`'s input `st` in a plan of horizon `k`.
fn j_idx(i: usize, st: usize, k: usize) -> usize {
    i * k + st
}

/// Steady solution of the discrete Riccati equation of one axis of the double integrator
/// with step `h`, stage weights `qe` (position), `qv` (velocity), `r` (input).
fn riccati(qe: f64, qv: f64, r: f64, h: f64) -> [[f64; 2]; 2] {
    let a = [[1.0, h], [0.0, 1.0]];
    let b = [0.5 * h * h, h];
    let mut p = [[qe, 0.0], [0.0, qv]];
    for _ in 0..100_000 {
        // AᵀPA, AᵀPB, BᵀPB
        let pa = mat_mul(&p, &a);
        let atpa = mat_mul(&transpose(&a), &pa);
        let pb = [
            p[0][0] * b[0] + p[0][1] * b[1],
            p[1][0] * b[0] + p[1][1] * b[1],
        ];
        let atpb = [
            a[0][0] * pb[0] + a[1][0] * pb[1],
            a[0][1] * pb[0] + a[1][1] * pb[1],
        ];
        let btpb = b[0] * pb[0] + b[1] * pb[1];
        let g = 1.0 / (r + btpb);
        let next = [
            [
                qe + atpa[0][0] - g * atpb[0] * atpb[0],
                atpa[0][1] - g * atpb[0] * atpb[1],
            ],
            [
                atpa[1][0] - g * atpb[1] * atpb[0],
                qv + atpa[1][1] - g * atpb[1] * atpb[1],
            ],
        ];
        let change = (0..2)
            .flat_map(|i| (0..2).map(move |j| (i, j)))
            .map(|(i, j)| (next[i][j] - p[i][j]).abs())
            .fold(0.0, f64::max);
        p = next;
        if change <= 1e-14 * p[0][0].abs().max(p[1][1].abs()) {
            break;
        }
    }
    p
}

fn mat_mul(x: &[[f64; 2]; 2], y: &[[f64; 2]; 2]) -> [[f64; 2]; 2] {
    std::array::from_fn(|i| std::array::from_fn(|j| x[i][0] * y[0][j] + x[i][1] * y[1][j]))
}

fn transpose(x: &[[f64; 2]; 2]) -> [[f64; 2]; 2] {
    [[x[0][0], x[1][0]], [x[0][1], x[1][1]]]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Riccati gain of the mapped weights approaches the PH feedback `-k1 e - r edot`
    /// as the step shrinks (continuous LQR: gains sqrt(q) and sqrt(q_v + 2 sqrt(q))).
    #[test]
    fn mapped_weights_give_the_ph_feedback() {
        let (k1, r) = (0.08, 1.0);
        let p = DmpcParams::from_gains(k1, r, 8.0);
        let h = 0.001;
        let pt = riccati(p.q_track * h, p.q_vel * h, p.r_effort * h, h);
        // Gain (r h + BᵀPB)⁻¹ BᵀPA -> [P01, P11] / r_effort as h -> 0.
        let (kp, kd) = (pt[0][1] / p.r_effort, pt[1][1] / p.r_effort);
        assert!((kp - k1).abs() < 1e-3 * k1, "kp = {kp}");
        assert!((kd - r).abs() < 1e-3 * r, "kd = {kd}");
    }

    /// The polytope lies inside the ball: a command far outside projects to |u| <= a_max.
    #[test]
    fn projection_stays_in_the_ball() {
        let p = DmpcParams::from_gains(0.08, 1.0, 8.0);
        let g = Csr::from_edges(1, &[]).unwrap();
        let d = Dmpc::new(p, &g);
        for k in 0..64 {
            let a = k as f64 * 0.1;
            let (u, viol) = d.project(DVec3::new(30.0 * a.cos(), 30.0 * a.sin(), 9.0 * a.sin()));
            assert!(u.length() <= 8.0 * (1.0 + 1e-12), "|u| = {}", u.length());
            assert!(viol > 0.0);
        }
    }

    /// 1,000 random DMPC QPs (errors, neighbour targets, feed-forwards, last command and
    /// degree drawn): where the closed form is taken, its cost is no higher than Clarabel's
    /// (it is the exact optimum) and it lies within 1e-4 m/s² of Clarabel's solution
    /// (measured 1.7e-5: Clarabel stops at a 1e-8 duality gap, short of a ball it nearly
    /// touches); where the unconstrained optimum leaves a ball, Clarabel solves it and the
    /// result lies in every ball.
    #[test]
    fn the_closed_form_equals_clarabel_on_random_qps() {
        let p = DmpcParams::from_gains(0.08, 1.0, 4.0);
        let g = Csr::from_edges(1, &[]).unwrap();
        let mut d = Dmpc::new(p, &g);
        let k = p.horizon;
        let mut rng = crate::rng::SplitMix64::new(11);
        let mut r3 =
            |scale: f64| DVec3::new(rng.symmetric(), rng.symmetric(), rng.symmetric()) * scale;
        let (mut closed, mut clarabel, mut worst) = (0, 0, 0.0f64);
        for case in 0..1000 {
            let degree = [0.0, 1.0, 2.0, 3.0, 6.0][case % 5];
            let scale = [0.5, 3.0, 20.0][case % 3];
            let err = DroneError {
                e: r3(scale),
                edot: r3(0.3 * scale),
                eb: DVec3::ZERO,
                hddot_d: r3(1.0),
                round_h: 1.0,
                round_hdot: 1.0,
            };
            let ffk: Vec<DVec3> = (0..k)
                .map(|kk| if kk == 0 { err.hddot_d } else { r3(1.0) })
                .collect();
            let target: Vec<DVec3> = (0..k).map(|_| r3(degree * scale)).collect();
            let (mut q, mut b) = (vec![0.0; 3 * k], vec![0.0; ROWS * k]);
            d.linear_term(&err, degree, &ffk, &target, r3(2.0), &mut q);
            d.cone_offsets(&ffk, &mut b);
            let fast = d.solve(degree, &q, &b, &ffk).unwrap();
            let solver = &mut d.classes.get_mut(&degree.to_bits()).unwrap().solver;
            solver.update_q(&q).unwrap();
            solver.update_b(&b).unwrap();
            solver.solve();
            let reference = solver.solution.x.clone();
            match fast {
                Solved::ClosedForm(x) => {
                    closed += 1;
                    let diff = x
                        .iter()
                        .zip(&reference)
                        .map(|(a, b)| (a - b).abs())
                        .fold(0.0, f64::max);
                    worst = worst.max(diff);
                    // Exact: no lower cost anywhere, Clarabel's point included.
                    let h = {
                        let l = d.classes[&degree.to_bits()].chol.l();
                        &l * l.transpose()
                    };
                    let cost = |x: &[f64]| {
                        (0..3)
                            .map(|axis| {
                                let v = nalgebra::DVector::from_iterator(
                                    k,
                                    (0..k).map(|kk| x[3 * kk + axis]),
                                );
                                let f = nalgebra::DVector::from_iterator(
                                    k,
                                    (0..k).map(|kk| 0.5 * q[3 * kk + axis]),
                                );
                                v.dot(&(&h * &v)) + 2.0 * f.dot(&v)
                            })
                            .sum::<f64>()
                    };
                    let (a, b) = (cost(&x), cost(&reference));
                    assert!(a <= b + 1e-9 * b.abs().max(1.0), "case {case}: {a} > {b}");
                }
                Solved::Clarabel(x, _) => {
                    clarabel += 1;
                    for kk in 0..k {
                        let u = ffk[kk] + DVec3::new(x[3 * kk], x[3 * kk + 1], x[3 * kk + 2]);
                        assert!(
                            u.length() <= p.a_max * (1.0 + 1e-6),
                            "case {case}: |u| = {}",
                            u.length()
                        );
                    }
                }
                Solved::Failed(_) => panic!("case {case}: Clarabel failed"),
            }
        }
        eprintln!("closed form {closed}, Clarabel {clarabel}, worst difference {worst:.3e} m/s²");
        assert!(
            closed > 100 && clarabel > 100,
            "both paths: {closed} / {clarabel}"
        );
        assert!(worst < 1e-4, "{worst:e}");
    }
}
