//! Flies a scenario on a backend: steps in batches, samples telemetry and separation,
//! reduces the metrics, shows a progress bar on long runs.

use super::collide::Collisions;
use super::metrics::{reduce, Metrics};
use super::telemetry::Row;
use super::{Backend, Scenario, StepRecord};
use crate::error::Result;
use crate::world::faults::FaultMode;
use std::time::{Duration, Instant};

/// How to fly a scenario.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Overrides the scenario's duration, s.
    pub duration: Option<f64>,
    /// Show a progress bar when the run is expected to take more than about two seconds.
    pub progress: bool,
    /// Hand the monitor velocities and accelerations from the state too (a show's flight
    /// safety report), not only positions.
    pub kinematics: bool,
    /// Overrides the scenario's `telemetry_every` (control steps between samples).
    pub sample_every: Option<usize>,
}

/// Results of one run.
#[derive(Clone, Debug)]
pub struct RunOutput {
    /// The metrics.
    pub metrics: Metrics,
    /// Telemetry rows.
    pub telemetry: Vec<Row>,
    /// Every step's record.
    pub records: Vec<StepRecord>,
}

/// What the run loop hands preview frames to. The recorder lives above `sim` (in `look`),
/// so the simulation knows nothing of rendering: it only asks for the frame of show time
/// `k / fps` at the control instant nearest to it, `k = 0 ..` [`frame_count`].
pub trait FrameSink {
    /// Frames per second of show time.
    fn fps(&self) -> f64;
    /// Records the frame of show time `t` (s) from `backend`'s state now.
    fn frame(&mut self, sc: &Scenario, backend: &mut dyn Backend, t: f64) -> Result<()>;
}

/// Frames a run of `duration` s records at `fps`: one at every `k / fps` up to the end.
pub fn frame_count(duration: f64, fps: f64) -> usize {
    (duration * fps).floor() as usize + 1
}

/// Runs a closure when dropped (timing that survives early returns).
struct Defer<F: FnMut()>(F);

impl<F: FnMut()> Drop for Defer<F> {
    fn drop(&mut self) {
        (self.0)()
    }
}

/// The metrics of `records` flown by `backend` in `wall` seconds of stepping (everything but
/// the separation samples, the DMPC statistics and the adapter, which the caller knows).
pub fn metrics_of(
    sc: &Scenario,
    backend: &dyn Backend,
    records: &[StepRecord],
    wall: f64,
) -> Metrics {
    let n = sc.drones();
    let steps = records.len();
    let dt = 1.0 / sc.control_rate;
    let mut m = Metrics {
        scenario: sc.name.clone(),
        drones: n,
        backend: backend.name(),
        controller: sc.law.name().into(),
        vehicle: sc.vehicle.name().into(),
        seed: sc.seed,
        control_rate_hz: sc.control_rate,
        steps: steps as u64,
        sim_time_s: steps as f64 * dt,
        wall_s: wall,
        drone_steps_per_s: (n * steps) as f64 / wall.max(1e-12),
        lambda2: None,
        graph_components: sc.components,
        graph_edges: sc.graph.edges(),
        integral_gain: sc.gains.ki,
        filter: sc.filter.map_or("none".into(), |f| {
            format!("cbf (D_s = {:.2} m, sensing radius {} m)", f.d_s, f.radius)
        }),
        hamiltonian_kind: hamiltonian_kind(sc).into(),
        hamiltonian_judged: sc.world.unjudged().is_none(),
        hamiltonian_note: sc.world.unjudged().map(String::from),
        world: sc.world.describe(),
        world_summary: sc.world.summary(),
        ..Default::default()
    };
    reduce(&mut m, records, steps as f64 * dt);
    // lambda_2 flew beside the run on its own thread; wait for it only now.
    let t0 = std::time::Instant::now();
    let l2 = sc.lambda2_job.as_ref().map(|j| j.wait());
    m.lambda2 = l2.map(|x| x.0.value);
    m.lambda2_bound = l2.map(|x| x.0.bound);
    m.timings = crate::sim::metrics::Timings {
        reference_s: sc.setup.reference_s,
        graph_s: sc.setup.graph_s,
        initial_s: sc.setup.initial_s,
        lambda2_s: l2.map_or(0.0, |x| x.1),
        lambda2_wait_s: if l2.is_some() {
            t0.elapsed().as_secs_f64()
        } else {
            0.0
        },
        backend_s: 0.0,
        flight_s: wall,
        peak_memory_mb: peak_memory_mb(),
    };
    m
}

/// Peak resident memory of this process, MB (`VmHWM` of /proc/self/status; 0 elsewhere).
pub fn peak_memory_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<f64>().ok())
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// Which Hamiltonian the run checks (see `src/control/integral.rs`, and for the multirotor's
/// autopilot in the loop `src/model/multirotor.rs`).
fn hamiltonian_kind(sc: &Scenario) -> &'static str {
    let autopilot = matches!(sc.vehicle, super::VehicleSpec::Multirotor(_));
    match (sc.gains.ki > 0.0, autopilot) {
        (true, true) => {
            "extended H (integral action), with the autopilot's mismatch |m||a - u| as allowance"
        }
        (true, false) => "extended H (integral action)",
        (false, true) => "H_d, with the autopilot's mismatch |m||a - u| as allowance",
        (false, false) => "H_d",
    }
}

/// Most instants at which the live graph's lambda_2 is computed (each costs a sparse
/// eigen-solve: about 1.6 s at 10k drones here when the live graph is connected).
pub const LIVE_LAMBDA2_SAMPLES: usize = 6;

/// The live graph and failure monitor, fed at every sample.
struct Live {
    on: bool,
    faults: Vec<(usize, u64, crate::world::faults::FaultMode)>,
    stride: usize,
    samples: usize,
    /// The live graph's lambda_2 at the samples that asked for it (some still solving).
    lambda2: Vec<super::live::LiveLambda2>,
    components_max: usize,
    closest: f64,
}

impl Live {
    fn new(sc: &Scenario, steps: usize, every: usize) -> Self {
        let f = &sc.world.faults;
        let total = steps / every + 2;
        Self {
            on: f.any(),
            faults: f.events(steps as u64),
            stride: total.div_ceil(LIVE_LAMBDA2_SAMPLES).max(1),
            samples: 0,
            lambda2: Vec::new(),
            components_max: 0,
            closest: f64::INFINITY,
        }
    }

    /// Which of the `n` drones still fly at `step` (the faults and failsafes due by then).
    fn healthy(&self, step: u64, n: usize) -> Vec<bool> {
        let mut healthy = vec![true; n];
        for &(i, at, _) in &self.faults {
            if at <= step {
                healthy[i] = false;
            }
        }
        healthy
    }

    fn sample(
        &mut self,
        sc: &Scenario,
        backend: &mut dyn Backend,
        pos: &[glam::DVec3],
    ) -> Result<()> {
        if !self.on {
            return Ok(());
        }
        let step = (backend.time() * sc.control_rate).round() as u64;
        let healthy = self.healthy(step, pos.len());
        let all_fly = healthy.iter().all(|&h| h);
        // The closest healthy drone to a failed one: a 3-d tree over the healthy, one query
        // a failed drone, pruned by the closest so far (O(N log N), not failures x N).
        let (closest, _) = crate::spatial::nearest::closest_to_failed(pos, &healthy, self.closest);
        self.closest = closest;
        let down = backend.links_down()?.unwrap_or_default();
        let with_l2 = self.samples % self.stride == 0;
        // While every drone flies and every link is up the live graph is the graph: its
        // lambda_2 is the one computed at the start (on its own thread), not solved again.
        let whole = all_fly && !down.contains(&true) && sc.lambda2_job.is_some();
        let (comps, l2) = super::live::live_graph(&sc.graph, &down, &healthy, with_l2 && !whole);
        self.components_max = self.components_max.max(comps);
        if let Some(l) = l2 {
            self.lambda2.push(l);
        } else if with_l2 && whole {
            self.lambda2.push(super::live::LiveLambda2::Start);
        }
        self.samples += 1;
        Ok(())
    }

    fn finish(&mut self, sc: &Scenario, m: &mut Metrics, end: &[glam::DVec3]) {
        if !self.on {
            return;
        }
        let dt = 1.0 / sc.control_rate;
        m.failed_drones = self
            .faults
            .iter()
            .map(|&(i, step, mode)| super::metrics::FailureEvent {
                drone: i,
                time_s: step as f64 * dt,
                mode: mode.name().into(),
                final_position_m: end.get(i).map_or([f64::NAN; 3], |p| p.to_array()),
            })
            .collect();
        m.closest_to_failed_m = self.closest.is_finite().then_some(self.closest);
        let start = sc.lambda2();
        let l2: Vec<f64> = self
            .lambda2
            .drain(..)
            .filter_map(|l| l.wait(start))
            .collect();
        m.lambda2_min = l2.iter().copied().reduce(f64::min);
        m.components_max = Some(self.components_max);
        m.live_graph_samples = [self.samples, l2.len()];
    }
}

/// The collision distance of `sc`'s drones (the multirotor's size), m; None for vehicles
/// whose collisions are not modelled (the fixed-wing).
pub fn collision_size(sc: &Scenario) -> Option<f64> {
    match &sc.vehicle {
        super::VehicleSpec::Multirotor(m) => Some(m.envelope.size_m),
        super::VehicleSpec::FixedWing(_) => None,
    }
}

/// The collisions since the previous sample, at time `t` with positions `pos` (closest
/// pair `closest` m apart): both drones of each fall from the next step on, and the failure
/// monitor learns of them.
fn collide(
    sc: &Scenario,
    backend: &mut dyn Backend,
    c: &mut Collisions,
    live: &mut Live,
    t: f64,
    pos: &[glam::DVec3],
    closest: Option<f64>,
) -> Result<()> {
    let step = (t * sc.control_rate).round() as u64;
    for &(i, at, mode) in &live.faults {
        if at <= step && mode == FaultMode::Fall {
            c.fell(i);
        }
    }
    let before = if c.needs_before() {
        let p = backend.previous_sample_positions()?.ok_or_else(|| {
            crate::error::Error::Backend(format!(
                "the {} backend skipped a collision check but kept no positions of that sample",
                backend.name()
            ))
        })?;
        Some(p)
    } else {
        None
    };
    let hit = c.check_near(t, pos, closest, before);
    if !hit.is_empty() {
        backend.fail(&hit, FaultMode::Fall)?;
        live.on = true;
        live.faults
            .extend(hit.iter().map(|&i| (i, step, FaultMode::Fall)));
    }
    Ok(())
}

/// The failsafes' sample at `t` with positions `pos`: the drones they take down fail from
/// the next step on (like collisions), and the failure monitor learns of them.
fn act(
    sc: &Scenario,
    backend: &mut dyn Backend,
    m: &mut super::failsafe::Monitor,
    live: &mut Live,
    t: f64,
    pos: &[glam::DVec3],
) -> Result<()> {
    let step = (t * sc.control_rate).round() as u64;
    let healthy = live.healthy(step, pos.len());
    let hits = m.sample(t, pos, &sc.reference, |i| !healthy[i]);
    for mode in [FaultMode::Land, FaultMode::Fall] {
        let drones: Vec<usize> = hits.iter().filter(|h| h.1 == mode).map(|h| h.0).collect();
        if !drones.is_empty() {
            backend.fail(&drones, mode)?;
            live.on = true;
            live.faults.extend(drones.iter().map(|&i| (i, step, mode)));
        }
    }
    Ok(())
}

/// Flies `sc` on `backend` from its current state (t = 0).
pub fn run(sc: &Scenario, backend: &mut dyn Backend, opts: &RunOptions) -> Result<RunOutput> {
    run_recorded(sc, backend, opts, None, &mut |_| {})
}

/// [`run_recorded`] without frames.
pub fn run_monitored(
    sc: &Scenario,
    backend: &mut dyn Backend,
    opts: &RunOptions,
    monitor: &mut dyn FnMut(&super::Sample),
) -> Result<RunOutput> {
    run_recorded(sc, backend, opts, None, monitor)
}

/// [`run`], handing every sample (every `telemetry_every` steps, and the last instant) to
/// `monitor` (speed and acceleration maxima only with `opts.kinematics`) and the frames to
/// `frames`. The samples are reduced on the backend; positions leave it only for frames and
/// the live-graph monitor of a run with failures. Time spent in `frames` is not counted in
/// the metrics' wall time.
pub fn run_recorded(
    sc: &Scenario,
    backend: &mut dyn Backend,
    opts: &RunOptions,
    mut frames: Option<&mut dyn FrameSink>,
    monitor: &mut dyn FnMut(&super::Sample),
) -> Result<RunOutput> {
    let duration = opts.duration.unwrap_or(sc.duration);
    let dt = 1.0 / sc.control_rate;
    let steps = (duration / dt).round() as usize;
    let every = opts.sample_every.unwrap_or(sc.telemetry_every).max(1);
    let mut records = Vec::with_capacity(steps);
    let mut telemetry = Vec::with_capacity(steps / every + 2);
    // The run's closest pair: distance (m), drones, when (s).
    let mut sep_min = Closest {
        d: f64::INFINITY,
        pair: [0, 0],
        t: 0.0,
    };
    let mut live = Live::new(sc, steps, every);
    let mut collisions = collision_size(sc).map(|size| Collisions::new(size, sc.drones()));
    let mut dmpc = None;
    let mut failsafe = sc
        .failsafe
        .as_ref()
        .map(|p| super::failsafe::Monitor::new(p, sc.drones()));
    // The largest move of the tracking error in one control period: both the drone and
    // its planned place move at most 30 m/s (a show drone's envelope is far below).
    let e_step = 2.0 * 30.0 * dt;
    let mut battery = sc
        .power()
        .map(|p| super::battery::Watch::new(p, sc.drones(), dt));
    let mut sample = |backend: &mut dyn Backend, e_max: Option<f64>| -> Result<f64> {
        if let Some(b) = battery.as_mut() {
            let t = backend.time();
            let step = (t / dt).round() as usize;
            let hit = b.check(backend, step, t)?;
            if !hit.is_empty() {
                live.on = true;
                let at = step as u64;
                live.faults
                    .extend(hit.iter().map(|&i| (i, at, FaultMode::Land)));
            }
        }
        let s = backend.sample(opts.kinematics)?;
        monitor(&s);
        dmpc = s.dmpc;
        // A collision check that can end on the sample's closest pair and largest move
        // needs no positions (the live graph always does).
        let quiet = match (collisions.as_mut(), s.moved) {
            (Some(c), Some(moved)) if !live.on => c.quiet(s.t, s.closest.map(|c| c.0), moved),
            _ => false,
        };
        // The failsafes need positions only where some drone may be past a threshold.
        let failsafe_quiet = match (failsafe.as_mut(), e_max) {
            (Some(m), Some(e)) if !live.on => m.quiet(e + e_step),
            (None, _) => true,
            _ => false,
        };
        if live.on || !failsafe_quiet || (collisions.is_some() && !quiet) {
            let pos = backend.positions()?;
            if let Some(c) = collisions.as_mut().filter(|_| !quiet) {
                let closest = s.closest.map(|c| c.0);
                collide(sc, backend, c, &mut live, s.t, &pos, closest)?;
            }
            if let Some(m) = failsafe.as_mut().filter(|_| !failsafe_quiet) {
                act(sc, backend, m, &mut live, s.t, &pos)?;
            }
            if live.on {
                live.sample(sc, backend, &pos)?;
            }
        }
        Ok(s.closest.map_or(f64::INFINITY, |(d, i, j)| {
            if d < sep_min.d {
                sep_min = Closest {
                    d,
                    pair: [i, j],
                    t: s.t,
                };
            }
            d
        }))
    };
    // Frame k shows time k / fps: the control instant nearest to it.
    let fps = frames.as_ref().map(|f| f.fps());
    let frame_step = |k: usize| fps.map(|f| ((k as f64 / f) / dt).round() as usize);
    let n_frames = fps.map_or(0, |f| frame_count(duration, f));
    let mut next_frame = 0usize;
    let frame_time = std::cell::Cell::new(Duration::ZERO);
    let mut record_frames =
        |backend: &mut dyn Backend, step: usize, next: &mut usize| -> Result<()> {
            let t0 = Instant::now();
            let _time = Defer(|| frame_time.set(frame_time.get() + t0.elapsed()));
            if let Some(r) = frames.as_deref_mut() {
                while *next < n_frames && frame_step(*next) == Some(step) {
                    r.frame(sc, backend, step as f64 * dt)?;
                    *next += 1;
                }
            }
            Ok(())
        };
    let start = Instant::now();
    let mut bar: Option<indicatif::ProgressBar> = None;
    let mut done = 0;
    while done < steps {
        let e_max = records.last().map(|r: &super::StepRecord| r.e_max);
        let sep = (done % every == 0)
            .then(|| sample(backend, e_max))
            .transpose()?;
        record_frames(backend, done, &mut next_frame)?;
        let mut batch = (every - done % every).min(steps - done);
        if next_frame < n_frames {
            if let Some(s) = frame_step(next_frame) {
                if s > done {
                    batch = batch.min(s - done);
                }
            }
        }
        let first = records.len();
        backend.advance(batch, &mut records)?;
        if let Some(sep) = sep {
            telemetry.push(Row {
                rec: records[first],
                min_separation: sep,
            });
        }
        done += batch;
        if opts.progress && bar.is_none() && start.elapsed() > Duration::from_millis(300) {
            let eta = start.elapsed().as_secs_f64() * steps as f64 / done as f64;
            if eta > 2.0 {
                let b = indicatif::ProgressBar::new(steps as u64);
                b.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} steps ({eta} left)",
                    )
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                bar = Some(b);
            }
        }
        if let Some(b) = &bar {
            b.set_position(done as u64);
        }
    }
    record_frames(backend, steps, &mut next_frame)?;
    let e_max = records.last().map(|r| r.e_max);
    sample(backend, e_max)?;
    // The stepping's cost: rendering frames is not part of it.
    let wall = (start.elapsed() - frame_time.get().min(start.elapsed())).as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let end_positions = if live.on {
        backend.positions()?
    } else {
        Vec::new()
    };
    let mut m = Metrics {
        min_separation_m: sep_min.d.is_finite().then_some(sep_min.d),
        min_separation_pair: sep_min.pair,
        min_separation_time_s: sep_min.t,
        ..metrics_of(sc, &*backend, &records, wall)
    };
    m.adapter = backend.adapter();
    m.dmpc = dmpc;
    m.collisions = collisions.map_or(Vec::new(), |c| c.events);
    live.finish(sc, &mut m, &end_positions);
    m.failsafe = failsafe.map(|f| f.finish());
    m.battery = match battery {
        Some(b) => b.finish(backend)?,
        None => None,
    };
    Ok(RunOutput {
        metrics: m,
        telemetry,
        records,
    })
}

/// The closest pair a run has seen.
#[derive(Clone, Copy, Debug)]
struct Closest {
    /// Their distance, m.
    d: f64,
    /// The drones.
    pair: [usize; 2],
    /// When, s.
    t: f64,
}
