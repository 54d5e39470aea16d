//! The CPU reference backend (f64). Plain loops over drones in fixed chunks; the parallel
//! path runs the same chunks on a persistent team of threads (`team.rs`) and combines their
//! reductions in chunk order, so it is bit-identical to the serial path.

mod control;
mod errors;
mod sampling;
mod stages;
mod team;

pub use control::{control, ControlParams};
pub use errors::{errors, ErrorsWorld};
pub use stages::{Stage, StageClock};

use super::sample::Sample;
use super::{Backend, StepPartial, StepRecord, Swarm};
use crate::control::cbf::{CellGrid, Neighbours, Sensed};
use crate::control::dmpc::Dmpc;
use crate::control::verlet::{Moves, Reach};
use crate::control::DroneError;
use crate::error::{Error, Result};
use crate::model::Vehicle;
use crate::spatial::kept::CloseList;
use crate::world::position::{CommonTrack, PositionError};
use crate::world::step::{DroneWorld, WorldStep};
use crate::world::wake::{WakeList, WakeLists, WakeView};
use glam::DVec3;

/// Drones per work item. Fixed (not derived from the thread count) so reductions are the
/// same whatever the parallelism.
pub const CHUNK: usize = 512;
const _: () = assert!(CHUNK == crate::control::verlet::VERLET_BLOCK);

/// Unit roundoff of f64 (the rounding allowance of `H_d`).
const EPS_F64: f64 = f64::EPSILON / 2.0;

/// What the control pass reads of the drones near each drone: what they sense for the
/// filter, its neighbour lists and how much nearer a listed pair can be now than at their
/// build (m), and the rotor wake's lists, their grid and every drone's air.
struct Near<'a> {
    sense: &'a [Sensed],
    nbrs: &'a Neighbours,
    nearer: f64,
    wake: (f64, &'a CellGrid, &'a [WakeList], &'a [Sensed]),
}

/// The control pass's parameters for `step`, reading `errs` and `pres` of every drone.
fn control_params<'a, V: Vehicle>(
    sw: &'a Swarm<V>,
    errs: &'a [DroneError],
    pres: &'a [V::Pre],
    step: u64,
    commands: Option<&'a [DVec3]>,
    near: Near<'a>,
    clock: Option<&'a StageClock>,
) -> ControlParams<'a, V> {
    ControlParams {
        vehicle: &sw.vehicle,
        law: sw.law,
        gains: &sw.gains,
        graph: &sw.graph,
        errs,
        pres,
        dt: sw.dt,
        eps: EPS_F64,
        judged: step > 0,
        commands,
        faults: &sw.world.faults,
        seed: sw.world.seed,
        step: step.min(u32::MAX as u64) as u32,
        shift: sw.shift(),
        ground_z: sw.ground_z,
        filter: sw
            .filter
            .as_ref()
            .map(|f| (Reach::new(f), near.sense, near.nbrs, near.nearer)),
        wake: sw.vehicle.wake().map(|wake| WakeView {
            wake,
            skin: near.wake.0,
            grid: near.wake.1,
            lists: near.wake.2,
            air: near.wake.3,
        }),
        clock,
    }
}

/// The `errors` pass's view of the world at `ws`.
fn errors_world<'a, V: Vehicle>(sw: &'a Swarm<V>, ws: WorldStep) -> ErrorsWorld<'a> {
    ErrorsWorld {
        world: &sw.world,
        ws,
        origin: sw.origin(),
        ground_z: sw.ground_z - sw.origin().z,
        noise_ab: sw.world.position.as_ref().map_or((0.0, 0.0), |pe| {
            PositionError::coeffs(pe.sigma_m, pe.tau_s, sw.dt)
        }),
        sense_z_scale: sw.filter.as_ref().map_or(1.0, |f| f.z_scale),
    }
}

/// What the wake grid holds of each drone: where it is and how its air moves past it
/// (`air[k]` of `states[k]`, its wind as the `errors` pass held it).
fn wake_sources<V: Vehicle>(
    vehicle: &V,
    states: &[V::State],
    pres: &[V::Pre],
    dw: &[DroneWorld],
    air: &mut [Sensed],
) {
    for (((a, s), pre), d) in air.iter_mut().zip(states).zip(pres).zip(dw) {
        *a = crate::world::wake::source(vehicle.body(s), vehicle.velocity(s, pre, d.wind), d.wind);
    }
}

/// Folds the chunk partials of `step` in chunk order into its record (the serial and the
/// team path share this, which keeps them bit-identical), or the non-finite error.
fn reduce_step(parts: &[StepPartial], dt: f64, h_prev: f64, step: u64) -> Result<StepRecord> {
    let total = parts
        .iter()
        .fold(StepPartial::default(), |a, b| a.combine(b));
    let t = step as f64 * dt;
    if let Some(drone) = total.nonfinite {
        return Err(Error::NonFinite {
            drone,
            time_s: t + dt,
        });
    }
    Ok(total.record(t, dt, h_prev, step > 0, EPS_F64))
}

/// CPU backend over vehicle model `V`.
pub struct CpuBackend<V: Vehicle> {
    swarm: Swarm<V>,
    states: Vec<V::State>,
    errs: Vec<DroneError>,
    pres: Vec<V::Pre>,
    /// Each drone's wind, position error and integrator.
    dw: Vec<DroneWorld>,
    /// Down flags of the CSR entries (empty when links never drop).
    links: Vec<bool>,
    /// The common position error, step by step.
    common: CommonTrack,
    step: u64,
    parallel: bool,
    h_prev: f64,
    /// The DMPC planners, when the law is DMPC.
    dmpc: Option<Dmpc>,
    /// What each drone senses for the safety filter (empty when it is off).
    sense: Vec<Sensed>,
    /// Their Verlet neighbour lists.
    nbrs: Neighbours,
    /// The thread team, started at the first parallel call and kept for the backend's life.
    pool: Option<team::Pool>,
    /// Body positions at the last sample (reused buffer), m.
    pos: Vec<DVec3>,
    /// Body positions at the sample before (empty before the second sample), m.
    prev_pos: Vec<DVec3>,
    /// The closest pair's kept list.
    kept: CloseList,
    /// The closest pair at the last sample (the next search's bound).
    last_pair: Option<[usize; 2]>,
    /// Where the step's time goes, while `time_stages` has it on.
    clock: Option<std::sync::Arc<StageClock>>,
    /// Each drone's position and its velocity relative to its air (`downwash` on; empty
    /// otherwise), and each drone's wake sources with their grid.
    air: Vec<Sensed>,
    wake: WakeLists,
}

impl<V: Vehicle> CpuBackend<V> {
    /// A backend at t = 0 with the swarm's initial states; `parallel` uses every core.
    pub fn new(swarm: Swarm<V>, parallel: bool) -> Self {
        let states = swarm.initial_states();
        let n = states.len();
        let pres = states.iter().map(|s| swarm.vehicle.prepare(s)).collect();
        let dmpc = swarm.dmpc.map(|p| Dmpc::new(p, &swarm.graph));
        let links = if swarm.world.faults.links.on {
            vec![false; swarm.graph.col.len()]
        } else {
            Vec::new()
        };
        Self {
            dmpc,
            sense: vec![Sensed::default(); if swarm.filter.is_some() { n } else { 0 }],
            nbrs: Neighbours::default(),
            dw: vec![DroneWorld::default(); n],
            links,
            common: CommonTrack::default(),
            swarm,
            states,
            errs: vec![DroneError::default(); n],
            pres,
            step: 0,
            parallel,
            h_prev: 0.0,
            pool: None,
            pos: Vec::new(),
            prev_pos: Vec::new(),
            kept: CloseList::default(),
            last_pair: None,
            clock: None,
            air: Vec::new(),
            wake: WakeLists::default(),
        }
    }

    /// The thread team (one thread for the serial backend), started on first use.
    fn pool(&mut self) -> &team::Pool {
        let chunks = self.states.len().div_ceil(CHUNK).max(1);
        let threads = if self.parallel {
            crate::par::cores()
        } else {
            1
        };
        self.pool
            .get_or_insert_with(|| team::Pool::new(threads.min(chunks)))
    }

    /// Times each stage of the steps from now on (`bench --stages`), from zero.
    pub fn time_stages(&mut self) {
        self.clock = Some(Default::default());
    }

    /// Seconds in each stage since `time_stages` (empty when it is off).
    pub fn stage_times(&self) -> Vec<(Stage, f64)> {
        self.clock.as_ref().map_or(Vec::new(), |c| c.seconds())
    }

    /// The current states (for tests and the renderer's upload).
    pub fn states(&self) -> &[V::State] {
        &self.states
    }

    /// Each drone's wind as the last step held it (world frame, m/s).
    pub fn winds(&self) -> Vec<DVec3> {
        self.dw.iter().map(|d| d.wind).collect()
    }

    /// Replaces the states (tests start both backends from the same random states).
    pub fn set_states(&mut self, states: Vec<V::State>) {
        assert_eq!(states.len(), self.states.len());
        self.states = states;
    }

    /// Measured controller time per drone per step, s: the path from the errors of an
    /// instant to the command `u` (coupling gathers and the formula for PH and CB, timed
    /// here over repeated passes on the current errors; the planners' in-run mean for DMPC).
    pub fn controller_seconds(&self) -> f64 {
        if let Some(d) = &self.dmpc {
            return d.stats().seconds_per_solve;
        }
        let sw = &self.swarm;
        let n = self.errs.len().max(1);
        let passes = (4_000_000 / n).clamp(3, 200_000);
        let mut acc = DVec3::ZERO;
        let start = std::time::Instant::now();
        for _ in 0..passes {
            // Opaque inputs each pass: the passes cannot be folded into one.
            let errs = std::hint::black_box(&self.errs[..]);
            for (i, (s, pre)) in self.states.iter().zip(&self.pres).enumerate() {
                let c = control::coupling(sw.law, &sw.graph, errs, i);
                let e1 = sw.vehicle.along(s, pre);
                acc += crate::control::law(sw.law, &sw.gains, &errs[i], &c, e1, DVec3::ZERO);
            }
            std::hint::black_box(&mut acc);
        }
        start.elapsed().as_secs_f64() / (passes * n) as f64
    }

    /// Simulation time, s.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.swarm.dt
    }

    /// `steps` control steps on a team of `threads` threads, each owning a contiguous range
    /// of chunks; thread 0 also folds the chunk partials in chunk order, exactly as
    /// `one_step` does, so the results are bit-identical to the serial path.
    fn advance_team(&mut self, steps: usize, out: &mut Vec<StepRecord>) -> Result<()> {
        self.pool();
        let pool = self.pool.as_ref().expect("started above");
        let threads = pool.threads();
        let n = self.states.len();
        let chunks = n.div_ceil(CHUNK);
        let barrier = team::SpinBarrier::new(threads);
        let dealer = team::Dealer::new(chunks, threads);
        let stop = team::StopFlag::new(false);
        let mut parts_v = vec![StepPartial::default(); chunks];
        let states = team::Shared::new(&mut self.states);
        let errs = team::Shared::new(&mut self.errs);
        let pres = team::Shared::new(&mut self.pres);
        let parts = team::Shared::new(&mut parts_v);
        let sw = &self.swarm;
        let first_step = self.step;
        let worlds: Vec<WorldStep> = (0..steps as u64)
            .map(|k| sw.world.at_step(&mut self.common, first_step + k, sw.dt))
            .collect();
        let dw = team::Shared::new(&mut self.dw);
        let links = team::Shared::new(&mut self.links);
        let links_on = !self.links.is_empty();
        let filter_on = !self.sense.is_empty();
        let sense = team::Shared::new(&mut self.sense);
        if filter_on {
            self.nbrs.size_for(n);
        }
        let mut moves_v = vec![Moves::default(); threads];
        let moves = team::Shared::new(&mut moves_v);
        let blocks = team::Shared::new(self.nbrs.blocks_mut());
        let nbrs = team::Shared::new(std::slice::from_mut(&mut self.nbrs));
        let wake = sw.vehicle.wake();
        if wake.is_some() {
            self.air.resize(n, Sensed::default());
            self.wake.size_for(n);
        }
        let air = team::Shared::new(&mut self.air);
        let skin = self.wake.skin;
        let wake_grid = team::Shared::new(std::slice::from_mut(&mut self.wake.grid));
        let wake_lists = team::Shared::new(&mut self.wake.lists);
        let wake_at_build = team::Shared::new(&mut self.wake.at_build);
        let mut wake_moved_v = vec![0.0f64; threads];
        let wake_moved = team::Shared::new(&mut wake_moved_v);
        let clock = self.clock.as_deref();
        let mut h_prev = self.h_prev;
        let mut result: Result<()> = Ok(());
        let mut done = 0u64;
        let work = |t: usize, reduce: &mut dyn FnMut(u64) -> bool| {
            let _poison = barrier.poison_on_panic();
            let std::ops::Range { start: c0, end: c1 } = dealer.range(t);
            let (d0, d1) = (c0 * CHUNK, (c1 * CHUNK).min(n));
            for k in 0..steps as u64 {
                let step = first_step + k;
                let frame = sw.reference.frame(step as f64 * sw.dt);
                let wd = errors_world(sw, worlds[k as usize]);
                let mut since = clock.map(|_| std::time::Instant::now());
                // SAFETY (all blocks below): between barriers, thread t writes only its own
                // drones d0..d1 and blocks c0..c1 (errors, lists), or in the control pass the
                // chunks the dealer gave it alone, their drones and CSR entries; the control
                // pass reads `errs`/`pres` of all drones only after the barrier that ends
                // the errors pass.
                unsafe {
                    errors(
                        &sw.vehicle,
                        &frame,
                        &sw.reference,
                        &wd,
                        d0,
                        &states.all()[d0..d1],
                        errs.part(d0..d1),
                        pres.part(d0..d1),
                        dw.part(d0..d1),
                        if filter_on {
                            sense.part(d0..d1)
                        } else {
                            sense.part(0..0)
                        },
                    );
                    if filter_on {
                        // How this thread's drones moved since the neighbour lists' build
                        // (the lists are written only between the barriers below).
                        let m = &mut moves.part(t..t + 1)[0];
                        nbrs.all()[0].moves(n, d0, sense.part(d0..d1), m);
                    }
                    if wake.is_some() {
                        wake_sources(
                            &sw.vehicle,
                            &states.all()[d0..d1],
                            &pres.all()[d0..d1],
                            &dw.all()[d0..d1],
                            air.part(d0..d1),
                        );
                        // How far this thread's drones moved since the lists' build.
                        wake_moved.part(t..t + 1)[0] =
                            WakeLists::moved(&wake_at_build.all()[d0..d1], &air.all()[d0..d1]);
                    }
                }
                stages::lap(clock, Stage::Errors, &mut since);
                barrier.wait();
                if stop.load(std::sync::atomic::Ordering::Acquire) {
                    return;
                }
                // Every thread reaches the same verdict from the same moves.
                // SAFETY: the moves are written only before the barrier above, the lists and
                // their regions only after the barrier that follows every verdict.
                let held = if filter_on {
                    unsafe { nbrs.all()[0].verdict(moves.all().iter()) }
                } else {
                    Some(0.0)
                };
                if held.is_none() {
                    // The filter's neighbour lists: the grid by thread 0, then each thread
                    // its own chunks' blocks (a chunk is a block). Thread 0 rebuilds the
                    // regions the other threads' verdicts read: it waits until every
                    // verdict is done.
                    barrier.wait();
                    if t == 0 {
                        let radius = sw.filter.as_ref().map_or(1.0, |f| f.radius);
                        unsafe { nbrs.part(0..1)[0].regrid(sense.all(), radius) };
                    }
                    barrier.wait();
                    unsafe {
                        let nb = &nbrs.all()[0];
                        for (b, block) in (c0..c1).zip(blocks.part(c0..c1).iter_mut()) {
                            nb.fill(block, b);
                        }
                    }
                    barrier.wait();
                }
                // The wake's lists, when some drone has moved half their skin: the grid by
                // thread 0 (of every drone's `air`, written before the barrier that ended the
                // errors pass), then each thread its own drones' lists. Every thread reaches
                // the same verdict from the same moves.
                // SAFETY: the moves are written before the barrier above and again only after
                // the control pass's barrier; the grid, lists and build positions are
                // written only here, between barriers, and read in the control pass.
                if let Some(w) = &wake {
                    if WakeLists::due(skin, unsafe { wake_moved.all() }.iter().copied()) {
                        if t == 0 {
                            unsafe {
                                WakeLists::regrid(&mut wake_grid.part(0..1)[0], w, air.all())
                            };
                        }
                        barrier.wait();
                        unsafe {
                            WakeLists::fill(
                                &wake_grid.all()[0],
                                skin,
                                w,
                                d0,
                                air.all(),
                                wake_lists.part(d0..d1),
                                wake_at_build.part(d0..d1),
                            );
                        }
                        barrier.wait();
                    }
                }
                stages::lap(clock, Stage::Lists, &mut since);
                // The control pass: each thread its own chunks, then the others' left over
                // (the dealer hands each chunk out once: the thread that draws it alone
                // writes it).
                unsafe {
                    let near = Near {
                        sense: sense.all(),
                        nbrs: &nbrs.all()[0],
                        nearer: held.unwrap_or(0.0),
                        wake: (skin, &wake_grid.all()[0], wake_lists.all(), air.all()),
                    };
                    let params =
                        control_params(sw, errs.all(), pres.all(), step, None, near, clock);
                    while let Some(c) = dealer.deal(k, t) {
                        let (a, b) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
                        let lk = if links_on {
                            links.part(sw.graph.row_ptr[a] as usize..sw.graph.row_ptr[b] as usize)
                        } else {
                            links.part(0..0)
                        };
                        parts.part(c..c + 1)[0] =
                            control(&params, a, states.part(a..b), dw.part(a..b), lk);
                    }
                }
                barrier.wait();
                if t == 0 && !reduce(step) {
                    stop.store(true, std::sync::atomic::Ordering::Release);
                }
            }
        };
        let worker = |t: usize| work(t, &mut |_| true);
        pool.scope(&worker, || {
            work(0, &mut |step| {
                // SAFETY: the other threads write `parts` only after the next barrier.
                match reduce_step(unsafe { parts.all() }, sw.dt, h_prev, step) {
                    Ok(rec) => {
                        h_prev = rec.h_d;
                        out.push(rec);
                        done += 1;
                        true
                    }
                    Err(e) => {
                        result = Err(e);
                        false
                    }
                }
            });
        });
        self.h_prev = h_prev;
        self.step += done;
        result
    }

    /// One control step: the `errors` pass, then the `control` pass, then the reductions.
    fn one_step(&mut self) -> Result<StepRecord> {
        let sw = &self.swarm;
        let frame = sw.reference.frame(self.time());
        let wd = errors_world(sw, sw.world.at_step(&mut self.common, self.step, sw.dt));
        let n = self.states.len();
        let clock = self.clock.as_deref();
        let mut since = clock.map(|_| std::time::Instant::now());
        for (c, (((e, p), s), d)) in self
            .errs
            .chunks_mut(CHUNK)
            .zip(self.pres.chunks_mut(CHUNK))
            .zip(self.states.chunks(CHUNK))
            .zip(self.dw.chunks_mut(CHUNK))
            .enumerate()
        {
            let sense = if self.sense.is_empty() {
                &mut self.sense[0..0]
            } else {
                &mut self.sense[c * CHUNK..((c + 1) * CHUNK).min(n)]
            };
            errors(
                &sw.vehicle,
                &frame,
                &sw.reference,
                &wd,
                c * CHUNK,
                s,
                e,
                p,
                d,
                sense,
            );
        }
        stages::lap(clock, Stage::Errors, &mut since);
        if let Some(f) = &sw.filter {
            self.nbrs.update(&self.sense, f.radius);
        }
        if let Some(w) = sw.vehicle.wake() {
            self.air.resize(n, Sensed::default());
            wake_sources(
                &sw.vehicle,
                &self.states,
                &self.pres,
                &self.dw,
                &mut self.air,
            );
            let wl = &mut self.wake;
            wl.size_for(n);
            let moved = WakeLists::moved(&wl.at_build, &self.air);
            if WakeLists::due(wl.skin, std::iter::once(moved)) {
                WakeLists::regrid(&mut wl.grid, &w, &self.air);
                let lists = &mut wl.lists;
                WakeLists::fill(&wl.grid, wl.skin, &w, 0, &self.air, lists, &mut wl.at_build);
            }
        }
        stages::lap(clock, Stage::Lists, &mut since);
        if let Some(d) = self.dmpc.as_mut() {
            let t = self.step as f64 * sw.dt;
            let h = d.params().step_s;
            let frames: Vec<_> = (0..d.params().horizon)
                .map(|k| sw.reference.frame(t + k as f64 * h))
                .collect();
            d.plan(t, &self.errs, &sw.graph, |i, k| {
                sw.vehicle
                    .control_reference(&sw.reference.eval(&frames[k], i))
                    .hddot
            })?;
        }
        let commands = self.dmpc.as_ref().map(|d| d.commands());
        let params = control_params(
            sw,
            &self.errs,
            &self.pres,
            self.step,
            commands,
            Near {
                sense: &self.sense,
                nbrs: &self.nbrs,
                nearer: self.nbrs.nearer(),
                wake: (self.wake.skin, &self.wake.grid, &self.wake.lists, &self.air),
            },
            clock,
        );
        let links_on = !self.links.is_empty();
        let mut links: &mut [bool] = &mut self.links;
        let mut parts = Vec::with_capacity(n.div_ceil(CHUNK));
        for (c, (s, d)) in self
            .states
            .chunks_mut(CHUNK)
            .zip(self.dw.chunks_mut(CHUNK))
            .enumerate()
        {
            let (a, b) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
            let len = if links_on {
                (sw.graph.row_ptr[b] - sw.graph.row_ptr[a]) as usize
            } else {
                0
            };
            let (lk, rest) = std::mem::take(&mut links).split_at_mut(len);
            links = rest;
            parts.push(control(&params, a, s, d, lk));
        }
        let rec = reduce_step(&parts, sw.dt, self.h_prev, self.step)?;
        self.h_prev = rec.h_d;
        self.step += 1;
        Ok(rec)
    }
}

impl<V: Vehicle> Backend for CpuBackend<V> {
    fn name(&self) -> String {
        if self.parallel {
            "cpu".into()
        } else {
            "cpu-serial".into()
        }
    }

    fn advance(&mut self, steps: usize, out: &mut Vec<StepRecord>) -> Result<()> {
        // DMPC plans serially (its cost per drone is part of what it reports).
        if self.parallel && self.pool().threads() > 1 && steps > 1 && self.dmpc.is_none() {
            return self.advance_team(steps, out);
        }
        for _ in 0..steps {
            out.push(self.one_step()?);
        }
        Ok(())
    }

    fn positions(&mut self) -> Result<Vec<DVec3>> {
        Ok(self
            .states
            .iter()
            .map(|s| self.swarm.vehicle.body(s))
            .collect())
    }

    fn time(&self) -> f64 {
        CpuBackend::time(self)
    }

    fn fail(&mut self, drones: &[usize], mode: crate::world::faults::FaultMode) -> Result<()> {
        let n = self.states.len();
        let w = std::sync::Arc::make_mut(&mut self.swarm.world);
        w.faults.fail_from(n, drones, self.step, mode);
        Ok(())
    }

    fn sample(&mut self, kinematics: bool) -> Result<Sample> {
        self.sample_now(kinematics)
    }

    fn previous_sample_positions(&mut self) -> Result<Option<Vec<DVec3>>> {
        Ok(self.prev_sample_positions())
    }

    fn links_down(&mut self) -> Result<Option<Vec<bool>>> {
        Ok((!self.links.is_empty()).then(|| self.links.clone()))
    }

    fn energies(&mut self) -> Result<Option<Vec<f64>>> {
        let on = self.swarm.vehicle.power().is_some();
        Ok(on.then(|| self.dw.iter().map(|d| d.energy_j).collect()))
    }
}
