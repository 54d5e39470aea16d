//! One run of a sweep, and a slice of them: the edited base flown on the backend its
//! `sim.backend` asks for (a [`Fleet`]: CPU runs serially on the cores, GPU runs on the GPU,
//! those that differ only in their seed as one swarm of worlds), its outputs written
//! atomically into its own folder, `result.json` with the figures the summary needs, then
//! the `done` marker.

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
            fleet.lane(&sh.sim.backend, sh.drones, crate::control::Law::Ph)
        })
    } else {
        Scenario::from_toml(&text, &sw.base)
            .map_or(Lane::Cpu, |sc| fleet.lane(&sc.backend, sc.drones(), sc.law))
    }
}

/// A run made ready to fly: its folder locked, its file written and checked.
struct Ready {
    start: Instant,
    _lock: crate::lock::OutLock,
    flight: Flight,
}

/// What a run flies.
enum Flight {
    /// A show, planned and checked.
    Show(Box<crate::show::pipeline::Checked>),
    /// A scenario.
    Scenario(Box<Scenario>),
}

impl Flight {
    fn scenario(&self) -> &Scenario {
        match self {
            Flight::Show(c) => &c.scenario,
            Flight::Scenario(sc) => sc,
        }
    }
}

/// Locks run `entry`'s folder `dir`, writes its file and checks it.
fn ready(sw: &Sweep, entry: &Entry, dir: &Path) -> Result<Ready> {
    let start = Instant::now();
    let lock = crate::lock::lock_dir(dir)?;
    let _ = std::fs::remove_file(dir.join(DONE));
    let text = sw.edited(&sw.pick(entry.index))?;
    write_atomic(&dir.join("run.toml"), text.as_bytes())?;
    let flight = if sw.show {
        Flight::Show(Box::new(crate::show::pipeline::check(
            crate::show::open::Source::text(&text, &sw.base),
            &Default::default(),
        )?))
    } else {
        Flight::Scenario(Box::new(Scenario::from_toml(&text, &sw.base)?))
    };
    Ok(Ready {
        start,
        _lock: lock,
        flight,
    })
}

/// Flies run `entry` into `dir` in `lane` of `fleet`.
pub fn run_one(
    sw: &Sweep,
    entry: &Entry,
    dir: &Path,
    fleet: &Fleet,
    lane: Lane,
) -> Result<RunResult> {
    let r = ready(sw, entry, dir)?;
    let mut be = fleet.backend(r.flight.scenario(), lane)?;
    fly_ready(sw, entry, dir, r, be.as_mut())
}

/// Flies the ready run `r` on `be` and writes its outputs, `result.json` and `done`.
fn fly_ready(
    sw: &Sweep,
    entry: &Entry,
    dir: &Path,
    r: Ready,
    be: &mut dyn crate::sim::Backend,
) -> Result<RunResult> {
    let opts = RunOptions {
        kinematics: sw.show,
        ..Default::default()
    };
    let (out, limit, flight_ok, min_d) = match &r.flight {
        Flight::Show(c) => {
            let f = c.fly(be, false, None)?;
            let (out, rep) = (f.output, f.report);
            crate::show::write_reports(dir, &c.show, &c.plan, &[&c.report, &rep])?;
            let min_d = rep
                .items
                .iter()
                .find(|i| i.name.starts_with("min distance"))
                .map(|i| i.worst)
                .filter(|d| d.is_finite());
            (out, c.show.limits.min_distance_m, Some(rep.ok()), min_d)
        }
        Flight::Scenario(sc) => {
            let out = run_monitored(sc, be, &opts, &mut |_| {})?;
            let d = out.metrics.min_separation_m;
            (out, sw.min_distance_m, None, d)
        }
    };
    crate::report::write_outputs(dir, &out)?;
    let m = &out.metrics;
    let res = RunResult {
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
        wall_s: r.start.elapsed().as_secs_f64(),
    };
    write_atomic(
        &dir.join("result.json"),
        format!("{:#}\n", serde_json::to_value(&res)?).as_bytes(),
    )?;
    write_atomic(&dir.join(DONE), b"")?;
    Ok(res)
}

/// Flies the GPU runs `entries` (into `dirs`), which differ only in their seed, as one GPU
/// swarm (`sim/gpu/worlds.rs`), each run's loop on its own thread; a run that cannot be
/// made ready fails alone, and the others fly.
fn run_worlds(
    sw: &Sweep,
    entries: &[Entry],
    dirs: &[std::path::PathBuf],
    fleet: &Fleet,
) -> Vec<Result<RunResult>> {
    let mut out: Vec<Option<Result<RunResult>>> = entries.iter().map(|_| None).collect();
    let mut flying = Vec::new();
    for (k, (e, d)) in entries.iter().zip(dirs).enumerate() {
        match ready(sw, e, d) {
            Ok(r) => flying.push((k, r)),
            Err(err) => out[k] = Some(Err(err)),
        }
    }
    let scenarios: Vec<Scenario> = flying
        .iter()
        .map(|(_, r)| r.flight.scenario().clone())
        .collect();
    match fleet
        .gpu()
        .and_then(|ctx| crate::sim::gpu_worlds_on(&scenarios, ctx))
    {
        Ok(views) => std::thread::scope(|s| {
            let runs: Vec<_> = views
                .into_iter()
                .zip(flying)
                .map(|(mut be, (k, r))| {
                    let (e, d) = (&entries[k], &dirs[k]);
                    (k, s.spawn(move || fly_ready(sw, e, d, r, be.as_mut())))
                })
                .collect();
            for (k, h) in runs {
                out[k] = Some(h.join().unwrap_or_else(|_| {
                    Err(crate::error::Error::Backend(
                        "a world's flight panicked".into(),
                    ))
                }));
            }
        }),
        Err(err) => {
            let msg = err.to_string();
            for (k, _) in flying {
                out[k] = Some(Err(crate::error::Error::Backend(msg.clone())));
            }
        }
    }
    out.into_iter()
        .map(|r| r.expect("every run is answered"))
        .collect()
}

/// Whether parameter `name` is the seed (runs that differ only in it fly as one GPU swarm).
fn is_seed(name: &str) -> bool {
    name == "seed" || name == "sim.seed"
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
/// time (each serial when more than one thread; on every core when one), GPU runs beside
/// them, those that differ only in their seed as one GPU swarm. `log` gets a line a run.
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
    // The GPU runs that differ only in their seed, in groups of the worlds one swarm holds;
    // every other run alone.
    let mut jobs: Vec<(Lane, Vec<usize>)> = Vec::new();
    // (the parameters but the seed, the runs)
    type Group = (Vec<(String, serde_json::Value)>, Vec<usize>);
    let mut groups: Vec<Group> = Vec::new();
    for (k, &lane) in lanes.iter().enumerate() {
        if lane == Lane::Cpu {
            jobs.push((lane, vec![k]));
            continue;
        }
        let key: Vec<_> = sw
            .entry(todo[k])
            .params
            .into_iter()
            .filter(|(n, _)| !is_seed(n))
            .collect();
        match groups.iter_mut().find(|g| g.0 == key) {
            Some(g) => g.1.push(k),
            None => groups.push((key, vec![k])),
        }
    }
    let drones = |k: usize| {
        let text = sw.edited(&sw.pick(todo[k])).ok();
        let drones = text.and_then(|t| match sw.show {
            true => Show::from_toml(&t, &sw.base).ok().map(|s| s.drones),
            false => Scenario::from_toml(&t, &sw.base).ok().map(|s| s.drones()),
        });
        drones.unwrap_or(crate::show::verdict::MAX_WORLD_DRONES)
    };
    for (_, g) in groups {
        let per = crate::show::verdict::worlds_per_swarm(0, g.len(), drones(g[0]));
        jobs.extend(g.chunks(per).map(|c| (Lane::Gpu, c.to_vec())));
    }
    let said = |e: &Entry, dir: &Path, r: Result<RunResult>| {
        let i = e.index;
        let params: Vec<String> = e.params.iter().map(|(n, v)| format!("{n}={v}")).collect();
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
    };
    let job_lanes: Vec<Lane> = jobs.iter().map(|j| j.0).collect();
    let results = fleet.run(&job_lanes, &|j, lane| {
        let (_, ks) = &jobs[j];
        let entries: Vec<Entry> = ks.iter().map(|&k| sw.entry(todo[k])).collect();
        let dirs: Vec<std::path::PathBuf> = entries.iter().map(|e| out.join(&e.dir)).collect();
        let rs = match ks.len() {
            1 => vec![run_one(sw, &entries[0], &dirs[0], &fleet, lane)],
            _ => run_worlds(sw, &entries, &dirs, &fleet),
        };
        rs.into_iter()
            .zip(entries.iter().zip(&dirs))
            .map(|(r, (e, dir))| said(e, dir, r))
            .collect::<Vec<_>>()
    });
    let failed: Vec<(usize, String)> = results
        .into_iter()
        .flatten()
        .filter_map(|r| r.err())
        .collect();
    Ok(SliceReport {
        ran: todo.len() - failed.len(),
        skipped,
        failed,
    })
}
