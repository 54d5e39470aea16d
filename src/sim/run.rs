//! Flies a scenario on a backend: steps in batches, samples telemetry and separation,
//! reduces the metrics, shows a progress bar on long runs.

use super::metrics::{reduce, Metrics};
use super::telemetry::Row;
use super::watch::Watch;
pub use super::watch::{collision_size, LIVE_LAMBDA2_SAMPLES};
use super::{Backend, Scenario, StepRecord};
use crate::error::Result;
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
    frames: Option<&mut dyn FrameSink>,
    monitor: &mut dyn FnMut(&super::Sample),
) -> Result<RunOutput> {
    let duration = opts.duration.unwrap_or(sc.duration);
    let dt = 1.0 / sc.control_rate;
    let steps = (duration / dt).round() as usize;
    let every = opts.sample_every.unwrap_or(sc.telemetry_every).max(1);
    let mut records = Vec::with_capacity(steps);
    let mut telemetry = Vec::with_capacity(steps / every + 2);
    let mut watch = Watch::new(sc, steps, every, opts.kinematics);
    let mut frames = FrameClock::new(frames, duration, dt);
    let mut progress = Progress::new(opts.progress);
    let mut done = 0;
    while done < steps {
        let e_max = records.last().map(|r: &StepRecord| r.e_max);
        let sep = (done % every == 0)
            .then(|| watch.sample(backend, e_max, monitor))
            .transpose()?;
        frames.record(sc, backend, done)?;
        // To the next sample, or to the next frame's step when it comes first.
        let mut batch = (every - done % every).min(steps - done);
        if let Some(s) = frames.next_step().filter(|&s| s > done) {
            batch = batch.min(s - done);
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
        progress.update(done, steps);
    }
    frames.record(sc, backend, steps)?;
    let e_max = records.last().map(|r| r.e_max);
    watch.sample(backend, e_max, monitor)?;
    // The stepping's cost: rendering frames is not part of it.
    let elapsed = progress.finish();
    let wall = (elapsed - frames.time.min(elapsed)).as_secs_f64();
    let end_positions = watch.end_positions(backend)?;
    let mut m = metrics_of(sc, &*backend, &records, wall);
    m.adapter = backend.adapter();
    watch.finish(backend, &mut m, &end_positions)?;
    Ok(RunOutput {
        metrics: m,
        telemetry,
        records,
    })
}

/// The frames a run records: frame k shows time k / fps, at the control instant nearest to
/// it, and the time spent on them (not the stepping's).
struct FrameClock<'f> {
    sink: Option<&'f mut dyn FrameSink>,
    dt: f64,
    fps: f64,
    count: usize,
    next: usize,
    time: Duration,
}

impl<'f> FrameClock<'f> {
    fn new(sink: Option<&'f mut dyn FrameSink>, duration: f64, dt: f64) -> Self {
        let fps = sink.as_ref().map_or(0.0, |f| f.fps());
        Self {
            count: if sink.is_some() {
                frame_count(duration, fps)
            } else {
                0
            },
            sink,
            dt,
            fps,
            next: 0,
            time: Duration::ZERO,
        }
    }

    /// The control step of frame `k`.
    fn step_of(&self, k: usize) -> usize {
        ((k as f64 / self.fps) / self.dt).round() as usize
    }

    /// The step of the next frame to record (None when all are).
    fn next_step(&self) -> Option<usize> {
        (self.next < self.count).then(|| self.step_of(self.next))
    }

    /// Records the frames due at `step` from `backend`'s state.
    fn record(&mut self, sc: &Scenario, backend: &mut dyn Backend, step: usize) -> Result<()> {
        let t0 = Instant::now();
        let mut r = Ok(());
        while r.is_ok() && self.next_step() == Some(step) {
            if let Some(sink) = self.sink.as_deref_mut() {
                r = sink.frame(sc, backend, step as f64 * self.dt);
            }
            self.next += 1;
        }
        self.time += t0.elapsed();
        r
    }
}

/// The progress bar of a run expected to take more than about two seconds.
struct Progress {
    on: bool,
    start: Instant,
    bar: Option<indicatif::ProgressBar>,
}

impl Progress {
    fn new(on: bool) -> Self {
        Self {
            on,
            start: Instant::now(),
            bar: None,
        }
    }

    /// `done` of `steps` steps flown.
    fn update(&mut self, done: usize, steps: usize) {
        let elapsed = self.start.elapsed();
        if self.on && self.bar.is_none() && elapsed > Duration::from_millis(300) {
            let eta = elapsed.as_secs_f64() * steps as f64 / done as f64;
            if eta > 2.0 {
                let b = indicatif::ProgressBar::new(steps as u64);
                b.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} steps ({eta} left)",
                    )
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
                self.bar = Some(b);
            }
        }
        if let Some(b) = &self.bar {
            b.set_position(done as u64);
        }
    }

    /// Clears the bar; the time since the run started.
    fn finish(self) -> Duration {
        let elapsed = self.start.elapsed();
        if let Some(b) = self.bar {
            b.finish_and_clear();
        }
        elapsed
    }
}
