//! Flies a scenario on a backend: steps in batches, samples telemetry and separation,
//! reduces the metrics, shows a progress bar on long runs.

use super::metrics::{reduce, Metrics};
use super::record::{FrameOptions, Recorder};
use super::telemetry::Row;
use super::{Backend, Scenario, StepRecord};
use crate::error::Result;
use crate::spatial::min_separation;
use std::time::{Duration, Instant};

/// How to fly a scenario.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Overrides the scenario's duration, s.
    pub duration: Option<f64>,
    /// Show a progress bar when the run is expected to take more than about two seconds.
    pub progress: bool,
    /// Record preview frames.
    pub frames: Option<FrameOptions>,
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
    /// Preview frames written.
    pub frames: usize,
}

/// Runs a closure when dropped (timing that survives early returns).
struct Defer<F: FnMut()>(F);

impl<F: FnMut()> Drop for Defer<F> {
    fn drop(&mut self) {
        (self.0)()
    }
}

/// The metrics of `records` flown by `backend` in `wall` seconds of stepping (everything but
/// the separation samples and the adapter, which the caller knows).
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
        lambda2: sc.lambda2,
        graph_components: sc.components,
        graph_edges: sc.graph.edges(),
        dmpc: backend.dmpc_stats(),
        ..Default::default()
    };
    reduce(&mut m, records, steps as f64 * dt);
    m
}

/// Flies `sc` on `backend` from its current state (t = 0).
pub fn run(sc: &Scenario, backend: &mut dyn Backend, opts: &RunOptions) -> Result<RunOutput> {
    run_monitored(sc, backend, opts, &mut |_, _| {})
}

/// [`run`], handing every sample of the positions (every `telemetry_every` steps, and the
/// last instant) to `monitor(t, positions)`.
pub fn run_monitored(
    sc: &Scenario,
    backend: &mut dyn Backend,
    opts: &RunOptions,
    monitor: &mut dyn FnMut(f64, &[glam::DVec3]),
) -> Result<RunOutput> {
    let duration = opts.duration.unwrap_or(sc.duration);
    let dt = 1.0 / sc.control_rate;
    let steps = (duration / dt).round() as usize;
    let every = sc.telemetry_every.max(1);
    let mut records = Vec::with_capacity(steps);
    let mut telemetry = Vec::with_capacity(steps / every + 2);
    let mut sep_min = (f64::INFINITY, [0usize, 0usize], 0.0);
    let mut sample = |backend: &mut dyn Backend| -> Result<f64> {
        let pos = backend.positions()?;
        let t = backend.time();
        monitor(t, &pos);
        let d = min_separation(&pos).map_or(f64::INFINITY, |(d, i, j)| {
            if d < sep_min.0 {
                sep_min = (d, [i, j], t);
            }
            d
        });
        Ok(d)
    };
    // Frame k shows time k / fps: the control instant nearest to it.
    let fps = opts.frames.as_ref().map(|f| f.fps);
    let frame_step = |k: usize| fps.map(|f| ((k as f64 / f) / dt).round() as usize);
    let n_frames = fps.map_or(0, |f| (duration * f).floor() as usize + 1);
    let mut recorder = match &opts.frames {
        Some(f) => Some(Recorder::new(f.clone(), sc, &*backend, duration, n_frames)?),
        None => None,
    };
    let mut next_frame = 0usize;
    let frame_time = std::cell::Cell::new(Duration::ZERO);
    let mut record_frames =
        |backend: &mut dyn Backend, step: usize, next: &mut usize| -> Result<()> {
            let t0 = Instant::now();
            let _time = Defer(|| frame_time.set(frame_time.get() + t0.elapsed()));
            if let Some(r) = recorder.as_mut() {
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
        let sep = (done % every == 0).then(|| sample(backend)).transpose()?;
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
    let frames_written = match recorder {
        Some(r) => r.finish()?,
        None => 0,
    };
    sample(backend)?;
    // The stepping's cost: rendering frames is not part of it.
    let wall = (start.elapsed() - frame_time.get().min(start.elapsed())).as_secs_f64();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let mut m = Metrics {
        min_separation_m: sep_min.0.is_finite().then_some(sep_min.0),
        min_separation_pair: sep_min.1,
        min_separation_time_s: sep_min.2,
        ..metrics_of(sc, &*backend, &records, wall)
    };
    m.adapter = backend.adapter();
    Ok(RunOutput {
        metrics: m,
        telemetry,
        records,
        frames: frames_written,
    })
}
