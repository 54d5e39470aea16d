//! `swarmlight compare`: the seed's straight-line comparison of PH-IDA-PBC, consensus (CB)
//! and distributed MPC, flown from the same initial conditions over several seeds, with the
//! seed's gains and with gains tuned by one grid search applied to all three.

mod damping;
pub(crate) mod plot;
mod report;
mod scaling;
mod tune;

pub use damping::DampingRow;
pub use report::{Comparison, ControllerResult, SeedResult, Summary};
pub use scaling::ScalingRow;
pub use tune::{GridPoint, Tuning};

use crate::control::Law;
use crate::error::{Error, Result};
use crate::model::FixedWing;
use crate::sim::cpu::CpuBackend;
use crate::sim::metrics::Metrics;
use crate::sim::{run, Backend, RunOptions, Scenario, StepRecord, VehicleSpec};
use std::path::Path;
use std::time::Instant;

/// The seed's scenario: 7 fixed-wings, hexagon, straight line, seed parameters.
pub const HEXAGON_LINE: &str = include_str!("../../assets/scenarios/hexagon_line.toml");
/// The template of the cost-growth runs (a disc of fixed-wings, 6 nearest neighbours).
pub const FIXED_WING_1K: &str = include_str!("../../assets/scenarios/fixed_wing_1k.toml");

/// The three controllers, in the order of every table.
pub const LAWS: [Law; 3] = [Law::Ph, Law::Cb, Law::Dmpc];

/// What `compare` runs.
#[derive(Clone, Debug)]
pub struct Options {
    /// Seeds of the initial conditions of the evaluation runs.
    pub seeds: Vec<u64>,
    /// Seed of the tuning runs (not among the evaluation seeds).
    pub tuning_seed: u64,
    /// Evaluation run length, s (the scenario's 120 s).
    pub duration_s: f64,
    /// Tuning run length, s.
    pub tuning_duration_s: f64,
    /// Tuning grid: interconnection gains k1, 1/s².
    pub k1_grid: Vec<f64>,
    /// Tuning grid: damping ratios zeta of the slowest mode (r = 2 zeta sqrt(k1)).
    pub zeta_grid: Vec<f64>,
    /// Swarm sizes of the cost-growth table.
    pub scaling_sizes: Vec<usize>,
}

impl Options {
    /// The full comparison (a few minutes on two cores).
    pub fn full() -> Self {
        Self {
            seeds: (1..=5).collect(),
            tuning_seed: 1000,
            duration_s: 120.0,
            tuning_duration_s: 60.0,
            k1_grid: vec![0.04, 0.08, 0.16, 0.32, 0.64],
            zeta_grid: vec![0.75, 1.0, 1.4, 2.0],
            scaling_sizes: vec![7, 100, 1000, 10_000],
        }
    }

    /// A small version for tests: two seeds, a 2 × 2 grid, sizes up to 100.
    pub fn quick() -> Self {
        Self {
            seeds: vec![1, 2],
            tuning_seed: 1000,
            duration_s: 120.0,
            tuning_duration_s: 60.0,
            k1_grid: vec![0.08, 0.32],
            zeta_grid: vec![1.0, 1.4],
            scaling_sizes: vec![7, 100],
        }
    }
}

/// Gains of one controller: the interconnection gain and the damping.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GainPair {
    /// k1: PH's Kp = Kc, CB's kp, DMPC's q_track = q_form = k1², 1/s².
    pub k1: f64,
    /// r: PH's rV (rω = 2 r, the seed's ratio), CB's kd, DMPC's q_vel = r² − 2 k1, 1/s.
    pub r: f64,
}

impl GainPair {
    /// The seed's gains (k1 = 0.08, rV = 1, rω = 2).
    pub const SEED: GainPair = GainPair { k1: 0.08, r: 1.0 };
}

/// The `[controller]` table of `law` with gains `g`.
fn controller_table(law: Law, g: GainPair) -> toml_edit::Table {
    let mut t = toml_edit::Table::new();
    t["kind"] = toml_edit::value(law.name());
    t["k1"] = toml_edit::value(g.k1);
    t["r_v"] = toml_edit::value(g.r);
    match law {
        Law::Ph => t["r_omega"] = toml_edit::value(2.0 * g.r),
        Law::Cb => t["kd"] = toml_edit::value(g.r),
        Law::Dmpc => {}
    }
    t["r_z"] = toml_edit::value(1.0);
    t
}

/// `base` (a scenario file's text) with `law`, gains `g`, `seed` and `duration` (s).
pub fn variant(
    base: &str,
    law: Law,
    g: GainPair,
    seed: u64,
    duration: f64,
    edit: impl FnOnce(&mut toml_edit::DocumentMut),
) -> Result<Scenario> {
    let mut doc: toml_edit::DocumentMut = base
        .parse()
        .map_err(|e| Error::Backend(format!("compare: built-in scenario: {e}")))?;
    doc["sim"]["seed"] = toml_edit::value(seed as i64);
    doc["sim"]["duration_s"] = toml_edit::value(duration);
    doc["controller"] = toml_edit::Item::Table(controller_table(law, g));
    edit(&mut doc);
    let label = format!("<compare: {} {} seed {seed}>", law.name(), doc["name"]);
    Scenario::from_toml(&doc.to_string(), Path::new(&label))
}

/// One flight: metrics, every step's record, and the speed commands sampled for plots.
pub struct Flight {
    /// Metrics as `run` computes them from the records.
    pub metrics: Metrics,
    /// Every control step's record.
    pub records: Vec<StepRecord>,
    /// `(t, Vc of every drone)` every `sample_every` steps.
    pub vc: Vec<(f64, Vec<f64>)>,
    /// Controller time per drone per step, s.
    pub controller_s: f64,
}

/// Flies a fixed-wing scenario on the serial CPU backend (one core for every controller, so
/// their times compare) through the run loop, sampling the commands every `sample_every`
/// steps.
pub fn fly(sc: &Scenario, sample_every: usize) -> Result<Flight> {
    let VehicleSpec::FixedWing(fw) = sc.vehicle else {
        return Err(Error::Backend(
            "compare flies fixed-wing scenarios (the seed's vehicle)".into(),
        ));
    };
    let mut probe = Commands {
        be: CpuBackend::new(sc.swarm(fw), false),
        vc: Vec::new(),
    };
    let opts = RunOptions {
        sample_every: Some(sample_every.max(1)),
        ..Default::default()
    };
    let out = run(sc, &mut probe, &opts)?;
    Ok(Flight {
        metrics: out.metrics,
        records: out.records,
        controller_s: probe.be.controller_seconds(),
        vc: probe.vc,
    })
}

/// The serial CPU backend, noting every drone's commanded speed `V_c` at the start of each
/// batch the run loop advances (its samples).
struct Commands {
    be: CpuBackend<FixedWing>,
    vc: Vec<(f64, Vec<f64>)>,
}

impl Backend for Commands {
    fn name(&self) -> String {
        self.be.name()
    }
    fn advance(&mut self, steps: usize, out: &mut Vec<StepRecord>) -> Result<()> {
        let vc = self.be.states().iter().map(|s| s.v_c).collect();
        self.vc.push((self.be.time(), vc));
        self.be.advance(steps, out)
    }
    fn positions(&mut self) -> Result<Vec<glam::DVec3>> {
        self.be.positions()
    }
    fn time(&self) -> f64 {
        self.be.time()
    }
    fn sample(&mut self, kinematics: bool) -> Result<crate::sim::Sample> {
        self.be.sample(kinematics)
    }
    fn links_down(&mut self) -> Result<Option<Vec<bool>>> {
        self.be.links_down()
    }
}

/// The transient window of the cohesion figure, s: the same for every controller (the
/// largest value is set by the shared initial conditions at t = 0, so it cannot tell them
/// apart; the mean over the window can).
pub const TRANSIENT_S: f64 = 30.0;

/// Mean over `t < TRANSIENT_S` of the largest relative error on any edge, m.
pub fn transient_cohesion(records: &[StepRecord]) -> f64 {
    let (n, sum) = records
        .iter()
        .filter(|r| r.t < TRANSIENT_S)
        .fold((0usize, 0.0), |(n, s), r| (n + 1, s + r.cohesion));
    sum / n.max(1) as f64
}

/// Runs the whole comparison and writes `comparison.md`, `comparison.json` and the plots
/// into `out`. `log` receives one line per stage.
pub fn compare(opts: &Options, out: &Path, log: &mut dyn FnMut(&str)) -> Result<Comparison> {
    let start = Instant::now();
    let mut tunings = Vec::new();
    for law in LAWS {
        let t0 = Instant::now();
        let t = tune::tune(opts, law)?;
        log(&format!(
            "tuned {}: k1 = {}, r = {:.3} ({} grid points, {:.1} s)",
            law.name(),
            t.best.k1,
            t.best.r,
            t.grid.len(),
            t0.elapsed().as_secs_f64()
        ));
        tunings.push(t);
    }
    let mut sets = Vec::new();
    let mut traces = Vec::new();
    for (set, pick) in [("seed", None), ("tuned", Some(&tunings))] {
        let mut results = Vec::new();
        for (li, law) in LAWS.into_iter().enumerate() {
            let g = pick.map_or(GainPair::SEED, |t| t[li].best);
            let t0 = Instant::now();
            let (res, flight) = report::evaluate(opts, law, g)?;
            log(&format!(
                "{set} gains, {}: {} seeds in {:.1} s",
                law.name(),
                opts.seeds.len(),
                t0.elapsed().as_secs_f64()
            ));
            traces.push((set, law, flight));
            results.push(res);
        }
        sets.push((set.to_string(), results));
    }
    let t0 = Instant::now();
    let scaling = scaling::scaling(opts)?;
    log(&format!(
        "cost growth with N in {:.1} s",
        t0.elapsed().as_secs_f64()
    ));
    let t0 = Instant::now();
    let damping = damping::sweep(opts)?;
    log(&format!(
        "PH damping sweep ({} points) in {:.1} s",
        damping.len(),
        t0.elapsed().as_secs_f64()
    ));
    let cmp = Comparison::new(
        opts,
        tunings,
        sets,
        scaling,
        damping,
        start.elapsed().as_secs_f64(),
    );
    report::write(&cmp, out)?;
    plot::write(&traces, out)?;
    Ok(cmp)
}
