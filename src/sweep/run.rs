//! One run of a sweep, and a slice of them: the edited base flown on the backend its
//! `sim.backend` asks for (a [`Fleet`]: CPU runs serially on the cores, GPU runs one at a
//! time on the GPU), its outputs written atomically into its own folder, `result.json` with
//! the figures the summary needs, then the `done` marker.

use super::{Entry, Sweep};
use crate::error::Result;
use crate::io::write_atomic;
use crate::show::file::Show;
use crate::sim::fleet::{Fleet, Lane};
use crate::sim::{run_monitored, RunOptions, Scenario};
use serde::{Deserialize, Serialize};
use std::path::Path;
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
    /// The backend that flew it (`cpu-serial`, `cpu`, `gpu`; empty in results written
    /// before sweeps honoured `sim.backend`, which flew `cpu-serial`).
    #[serde(default)]
    pub backend: String,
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

/// The lane run `index` asks for (the CPU where its file does not parse: the run then
/// fails with the parser's message).
pub fn lane(sw: &Sweep, fleet: &Fleet, index: usize) -> Lane {
    let Ok(text) = sw.edited(&sw.pick(index)) else {
        return Lane::Cpu;
    };
    if sw.show {
        Show::from_toml(&text, &sw.base).map_or(Lane::Cpu, |sh| {
            fleet.lane(&sh.backend, sh.drones, crate::control::Law::Ph)
        })
    } else {
        Scenario::from_toml(&text, &sw.base)
            .map_or(Lane::Cpu, |sc| fleet.lane(&sc.backend, sc.drones(), sc.law))
    }
}

/// Flies run `entry` into `dir` in `lane` of `fleet`.
pub fn run_one(
    sw: &Sweep,
    entry: &Entry,
    dir: &Path,
    fleet: &Fleet,
    lane: Lane,
) -> Result<RunResult> {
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
        let c = crate::show::pipeline::check(
            crate::show::open::Source::text(&text, &sw.base),
            &Default::default(),
        )?;
        let mut be = fleet.backend(&c.scenario, lane)?;
        let f = c.fly(be.as_mut(), false, None)?;
        let (out, rep) = (f.output, f.report);
        crate::show::write_reports(dir, &c.show, &c.plan, &[&c.report, &rep])?;
        let sh = c.show;
        let min_d = rep
            .items
            .iter()
            .find(|i| i.name.starts_with("min distance"))
            .map(|i| i.worst)
            .filter(|d| d.is_finite());
        (out, sh.limits.min_distance_m, Some(rep.ok()), min_d)
    } else {
        let sc = Scenario::from_toml(&text, &sw.base)?;
        let mut be = fleet.backend(&sc, lane)?;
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
        backend: m.backend.clone(),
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

/// Runs `indices` into `out/runs/`, skipping runs already done: CPU runs `threads` at a
/// time (each serial when more than one thread; on every core when one), GPU runs one at a
/// time beside them. `log` gets a line a run.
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
    let fleet = Fleet::new(threads);
    let lanes: Vec<Lane> = todo.iter().map(|&i| lane(sw, &fleet, i)).collect();
    let fleet = fleet.for_cpu_runs(lanes.iter().filter(|&&l| l == Lane::Cpu).count());
    let results = fleet.run(&lanes, &|k, lane| {
        let i = todo[k];
        let e = sw.entry(i);
        let dir = out.join(&e.dir);
        let params: Vec<String> = e.params.iter().map(|(n, v)| format!("{n}={v}")).collect();
        let r = run_one(sw, &e, &dir, &fleet, lane);
        match &r {
            Ok(r) => log(&format!(
                "run {i} ({}) on {}: min distance {}, worst error {:.3} m, {:.1} s",
                params.join(", "),
                r.backend,
                r.min_distance_m
                    .map_or("n/a".into(), |d| format!("{d:.2} m")),
                r.worst_error_m,
                r.wall_s
            )),
            Err(err) => {
                let _ = write_atomic(&dir.join("error.txt"), format!("{err}\n").as_bytes());
                log(&format!("run {i} ({}) failed: {err}", params.join(", ")));
            }
        }
        r.map_err(|e| (i, e.to_string()))
    });
    let failed: Vec<(usize, String)> = results.into_iter().filter_map(|r| r.err()).collect();
    Ok(SliceReport {
        ran: todo.len() - failed.len(),
        skipped,
        failed,
    })
}
