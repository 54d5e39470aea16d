//! One run of a sweep, and a slice of them: the edited base flown on the CPU backend
//! (serially when several runs share the cores), its outputs written atomically into its
//! own folder, `result.json` with the figures the summary needs, then the `done` marker.

use super::{Entry, Sweep};
use crate::error::Result;
use crate::io::write_atomic;
use crate::show::{file::Show, fly, plan, safety};
use crate::sim::{run_monitored, RunOptions, Scenario};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// The marker a finished run leaves, written last.
pub const DONE: &str = "done";

/// What the summary reads of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// The manifest entry.
    pub entry: Entry,
    /// Smallest distance between two drones in flight, m (None: fewer than two).
    pub min_distance_m: Option<f64>,
    /// The limit it is judged against, m.
    pub min_distance_limit_m: f64,
    /// Largest formation (tracking) error of the run, m.
    pub worst_error_m: f64,
    /// t5, s (None: not reached, or a show that starts on its plan).
    pub t5_s: Option<f64>,
    /// Error at the end, m.
    pub final_error_m: f64,
    /// Drones that failed.
    pub failed_drones: usize,
    /// Control periods in which the safety filter acted.
    pub filter_periods: u64,
    /// Shows: whether the flight kept every limit.
    pub flight_ok: Option<bool>,
    /// Wall time of the run, s (the only field that differs between two runs).
    pub wall_s: f64,
}

/// Whether the edited base `text` parses (a show is not planned here).
pub fn check(sw: &Sweep, text: &str) -> Result<()> {
    if sw.show {
        Show::from_toml(text, &sw.base).map(|_| ())
    } else {
        Scenario::from_toml(text, &sw.base).map(|_| ())
    }
}

/// Flies run `entry` into `dir` (`parallel`: on every core).
pub fn run_one(sw: &Sweep, entry: &Entry, dir: &Path, parallel: bool) -> Result<RunResult> {
    let start = Instant::now();
    let _lock = crate::lock::lock_dir(dir)?;
    let _ = std::fs::remove_file(dir.join(DONE));
    let text = sw.edited(&sw.pick(entry.index))?;
    write_atomic(&dir.join("run.toml"), text.as_bytes())?;
    let opts = RunOptions {
        kinematics: sw.show,
        ..Default::default()
    };
    let (out, limit, flight_ok, min_d) = if sw.show {
        let sh = Show::from_toml(&text, &sw.base)?;
        let p = plan::plan(&sh)?;
        let plan_rep = safety::check_plan(&p, &sh.limits);
        let sc = fly::scenario(&sh, &p)?;
        let mut be = sc.cpu_backend(Some(parallel));
        let mut mon = safety::FlightMonitor::with_drone(sh.limits, &sh.drone);
        let out = run_monitored(&sc, be.as_mut(), &opts, &mut |s| mon.sample(s))?;
        let rep = mon.report(&out.metrics.collisions);
        crate::show::write_reports(dir, &sh, &p, &[&plan_rep, &rep])?;
        let min_d = rep
            .items
            .iter()
            .find(|i| i.name.starts_with("min distance"))
            .map(|i| i.worst)
            .filter(|d| d.is_finite());
        (out, sh.limits.min_distance_m, Some(rep.ok()), min_d)
    } else {
        let sc = Scenario::from_toml(&text, &sw.base)?;
        let mut be = sc.cpu_backend(Some(parallel));
        let out = run_monitored(&sc, be.as_mut(), &opts, &mut |_| {})?;
        let d = out.metrics.min_separation_m;
        (out, sw.min_distance_m, None, d)
    };
    crate::report::write_outputs(dir, &out)?;
    let m = &out.metrics;
    let r = RunResult {
        entry: entry.clone(),
        min_distance_m: min_d,
        min_distance_limit_m: limit,
        worst_error_m: m.worst_error_m,
        t5_s: m.t5_s,
        final_error_m: m.final_max_error_m,
        failed_drones: m.failed_drones.len(),
        filter_periods: m.filter_periods,
        flight_ok,
        wall_s: start.elapsed().as_secs_f64(),
    };
    write_atomic(
        &dir.join("result.json"),
        format!("{:#}\n", serde_json::to_value(&r)?).as_bytes(),
    )?;
    write_atomic(&dir.join(DONE), b"")?;
    Ok(r)
}

/// What a slice did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SliceReport {
    /// Runs flown now.
    pub ran: usize,
    /// Runs skipped: already done.
    pub skipped: usize,
    /// Runs that failed, with why (their folder has `error.txt`, no `done`).
    pub failed: Vec<(usize, String)>,
}

/// Runs `indices` into `out/runs/`, `threads` at a time (each run serial when more than one
/// thread; on every core when one), skipping runs already done. `log` gets a line a run.
pub fn run_slice(
    sw: &Sweep,
    out: &Path,
    indices: std::ops::Range<usize>,
    threads: usize,
    log: &(dyn Fn(&str) + Sync),
) -> Result<SliceReport> {
    let todo: Vec<usize> = indices
        .clone()
        .filter(|&i| !out.join(sw.entry(i).dir).join(DONE).is_file())
        .collect();
    let skipped = indices.len() - todo.len();
    let next = AtomicUsize::new(0);
    let threads = threads.clamp(1, todo.len().max(1));
    let results = std::sync::Mutex::new((0usize, Vec::new()));
    std::thread::scope(|sc| {
        for _ in 0..threads {
            sc.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(&i) = todo.get(k) else { return };
                let e = sw.entry(i);
                let dir = out.join(&e.dir);
                let params: Vec<String> =
                    e.params.iter().map(|(n, v)| format!("{n}={v}")).collect();
                match run_one(sw, &e, &dir, threads == 1) {
                    Ok(r) => {
                        log(&format!(
                            "run {i} ({}): min distance {}, worst error {:.3} m, {:.1} s",
                            params.join(", "),
                            r.min_distance_m
                                .map_or("n/a".into(), |d| format!("{d:.2} m")),
                            r.worst_error_m,
                            r.wall_s
                        ));
                        results.lock().unwrap_or_else(|e| e.into_inner()).0 += 1;
                    }
                    Err(err) => {
                        let _ = write_atomic(&dir.join("error.txt"), format!("{err}\n").as_bytes());
                        log(&format!("run {i} ({}) failed: {err}", params.join(", ")));
                        results
                            .lock()
                            .unwrap_or_else(|e| e.into_inner())
                            .1
                            .push((i, err.to_string()));
                    }
                }
            });
        }
    });
    let (ran, failed) = results.into_inner().unwrap_or_else(|e| e.into_inner());
    Ok(SliceReport {
        ran,
        skipped,
        failed,
    })
}
