//! The comparison's results: per-seed metrics, their median and spread, and the two files
//! `comparison.json` (everything) and `comparison.md` (the seed's table beside ours).

use super::damping::{self, DampingRow};
use super::scaling::ScalingRow;
use super::tune::{Tuning, MAX_SATURATED_FRACTION, MAX_STEADY_STATE_M};
use super::{
    fly, transient_cohesion, variant, Flight, GainPair, Options, HEXAGON_LINE, TRANSIENT_S,
};
use crate::control::Law;
use crate::error::Result;
use crate::io::write_atomic;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// One seed's figures for one controller.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SeedResult {
    /// Seed of the initial conditions.
    pub seed: u64,
    /// Mean formation error over the last 20 s, m.
    pub steady_state_error_m: f64,
    /// Convergence time to 5 % of E(0), s (null: never).
    pub t5_s: Option<f64>,
    /// Variance of Vc-dot over time and drones, (m/s²)².
    pub var_vc_dot: f64,
    /// Controller time per drone per step, µs (measured).
    pub controller_us: f64,
    /// Mean over the first 30 s of the largest relative error on an edge, m.
    pub transient_cohesion_m: f64,
    /// Fraction of drone-periods with a clipped command.
    pub saturated_fraction: f64,
    /// Whether H_d stayed within its zero-order-hold bound (PH's promise; reported for all).
    pub hamiltonian_monotone: bool,
    /// Largest DMPC command |u|, m/s² (DMPC only).
    pub max_command: Option<f64>,
}

/// Median and spread of one metric over the seeds.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct Summary {
    /// Median.
    pub median: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Seeds that had a value (t5 is missing where a run never converged).
    pub count: usize,
}

impl Summary {
    /// Median, extremes and count of the finite values of `v`.
    pub fn of(mut v: Vec<f64>) -> Summary {
        v.retain(|x| x.is_finite());
        v.sort_by(|a, b| a.total_cmp(b));
        let n = v.len();
        if n == 0 {
            return Summary {
                median: f64::NAN,
                min: f64::NAN,
                max: f64::NAN,
                count: 0,
            };
        }
        let median = if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        Summary {
            median,
            min: v[0],
            max: v[n - 1],
            count: n,
        }
    }
}

/// The five figures of the seed's table (and two more), summarised over the seeds.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Summaries {
    /// Steady-state position error, m.
    pub steady_state_error_m: Summary,
    /// t5, s.
    pub t5_s: Summary,
    /// var(Vc-dot), (m/s²)².
    pub var_vc_dot: Summary,
    /// Controller time per drone per step, µs.
    pub controller_us: Summary,
    /// Cohesion during the transient, m.
    pub transient_cohesion_m: Summary,
    /// Fraction of clipped drone-periods.
    pub saturated_fraction: Summary,
}

/// One controller with one gain set over every seed.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ControllerResult {
    /// `ph`, `cb`, `dmpc`.
    pub controller: String,
    /// Its gains.
    pub gains: GainPair,
    /// Per seed.
    pub seeds: Vec<SeedResult>,
    /// Median and spread.
    pub summary: Summaries,
}

/// Everything `compare` measured.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Comparison {
    /// The scenario flown.
    pub scenario: String,
    /// Evaluation seeds.
    pub seeds: Vec<u64>,
    /// Run length, s.
    pub duration_s: f64,
    /// Seed of the tuning runs.
    pub tuning_seed: u64,
    /// Tuning run length, s.
    pub tuning_duration_s: f64,
    /// The tuning of each controller.
    pub tuning: Vec<Tuning>,
    /// Results per gain set (`seed`, `tuned`), controllers in the order PH, CB, DMPC.
    pub gain_sets: Vec<(String, Vec<ControllerResult>)>,
    /// Cost growth with N.
    pub scaling: Vec<ScalingRow>,
    /// PH's t5 over the damping sweep (which mode holds t5 at the seed's gains).
    #[serde(default)]
    pub damping: Vec<DampingRow>,
    /// Wall time of the whole comparison, s.
    pub wall_s: f64,
    /// Cores available.
    pub cores: usize,
}

impl Comparison {
    /// Bundles the results.
    pub fn new(
        opts: &Options,
        tuning: Vec<Tuning>,
        gain_sets: Vec<(String, Vec<ControllerResult>)>,
        scaling: Vec<ScalingRow>,
        damping: Vec<DampingRow>,
        wall_s: f64,
    ) -> Self {
        Self {
            scenario: "hexagon_line".into(),
            seeds: opts.seeds.clone(),
            duration_s: opts.duration_s,
            tuning_seed: opts.tuning_seed,
            tuning_duration_s: opts.tuning_duration_s,
            tuning,
            gain_sets,
            scaling,
            damping,
            wall_s,
            cores: crate::par::cores(),
        }
    }
}

/// Flies `law` with gains `g` over every seed; returns the results and the first seed's flight.
pub fn evaluate(opts: &Options, law: Law, g: GainPair) -> Result<(ControllerResult, Flight)> {
    let mut seeds = Vec::new();
    let mut first = None;
    for &seed in &opts.seeds {
        let sc = variant(HEXAGON_LINE, law, g, seed, opts.duration_s, |_| {})?;
        let f = fly(&sc, 5)?;
        let m = &f.metrics;
        seeds.push(SeedResult {
            seed,
            steady_state_error_m: m.steady_state_error_m,
            t5_s: m.t5_s,
            var_vc_dot: m.var_vc_dot,
            controller_us: 1e6 * f.controller_s,
            transient_cohesion_m: transient_cohesion(&f.records),
            saturated_fraction: m.saturated_drone_steps as f64
                / (m.drones as f64 * m.steps as f64).max(1.0),
            hamiltonian_monotone: m.hamiltonian_monotone,
            max_command: m.dmpc.map(|d| d.max_command),
        });
        if first.is_none() {
            first = Some(f);
        }
    }
    let col = |f: fn(&SeedResult) -> f64| Summary::of(seeds.iter().map(f).collect());
    let summary = Summaries {
        steady_state_error_m: col(|s| s.steady_state_error_m),
        t5_s: col(|s| s.t5_s.unwrap_or(f64::NAN)),
        var_vc_dot: col(|s| s.var_vc_dot),
        controller_us: col(|s| s.controller_us),
        transient_cohesion_m: col(|s| s.transient_cohesion_m),
        saturated_fraction: col(|s| s.saturated_fraction),
    };
    let res = ControllerResult {
        controller: law.name().into(),
        gains: g,
        seeds,
        summary,
    };
    let flight = first.ok_or_else(|| crate::Error::Backend("compare: no seeds given".into()))?;
    Ok((res, flight))
}

/// The seed's figures: (metric, PH, CB, DMPC).
const SEED_TABLE: [(&str, [&str; 3]); 6] = [
    (
        "Steady-state position error",
        ["< 0.1 m", "< 0.15 m", "< 0.1 m"],
    ),
    (
        "Convergence time (to 5 % error)",
        ["~12 s", "~18 s", "~15 s"],
    ),
    ("Smoothness: var(Vc-dot)", ["Low", "High", "Medium"]),
    (
        "Computational load per drone",
        ["Very Low", "Low", "Very High"],
    ),
    ("Scalability to large swarms", ["Excellent", "Good", "Poor"]),
    ("Cohesion during transients", ["Excellent", "Good", "Good"]),
];

fn fmt(s: &Summary, digits: usize, unit: &str) -> String {
    if s.count == 0 {
        return "never".into();
    }
    format!(
        "{:.d$}{unit} [{:.d$}, {:.d$}]",
        s.median,
        s.min,
        s.max,
        d = digits
    )
}

fn fmt_g(s: &Summary, unit: &str) -> String {
    format!("{:.3e}{unit} [{:.2e}, {:.2e}]", s.median, s.min, s.max)
}

/// The rank (1 = smallest median) of each controller for one metric, as "PH < CB < DMPC".
fn order(results: &[ControllerResult], f: fn(&Summaries) -> f64) -> String {
    let mut v: Vec<(f64, &str)> = results
        .iter()
        .map(|r| (f(&r.summary), r.controller.as_str()))
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v.iter()
        .map(|(_, c)| c.to_uppercase())
        .collect::<Vec<_>>()
        .join(" < ")
}

fn table(md: &mut String, results: &[ControllerResult], cmp: &Comparison) {
    let scaling_at = |c: &str| {
        cmp.scaling
            .iter()
            .filter(|r| r.controller == c)
            .max_by_key(|r| r.drones)
            .map_or("—".to_string(), |r| {
                format!("{:.2} µs/drone at N = {}", r.controller_us, r.drones)
            })
    };
    let _ = writeln!(
        md,
        "| Metric | PH ours | PH seed | CB ours | CB seed | DMPC ours | DMPC seed |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for (row, (name, seed)) in SEED_TABLE.iter().enumerate() {
        let _ = write!(md, "| {name} |");
        for (c, r) in results.iter().enumerate() {
            let s = &r.summary;
            let ours = match row {
                0 => fmt(&s.steady_state_error_m, 4, " m"),
                1 => fmt(&s.t5_s, 2, " s"),
                2 => fmt_g(&s.var_vc_dot, ""),
                3 => fmt(&s.controller_us, 3, " µs"),
                4 => scaling_at(&r.controller),
                _ => fmt(&s.transient_cohesion_m, 2, " m"),
            };
            let _ = write!(md, " {ours} | {} |", seed[c]);
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(
        md,
        "\nMedian [min, max] over seeds {:?}. Orderings by median — t5: {}; var(Vc-dot): {}; steady state: {}; controller time: {}.\n",
        cmp.seeds,
        order(results, |s| s.t5_s.median),
        order(results, |s| s.var_vc_dot.median),
        order(results, |s| s.steady_state_error_m.median),
        order(results, |s| s.controller_us.median),
    );
    for r in results {
        let conv = r.summary.t5_s.count;
        let worst = r
            .seeds
            .iter()
            .map(|s| s.steady_state_error_m)
            .fold(0.0, f64::max);
        let _ = writeln!(
            md,
            "- {}: converged on {conv} of {} seeds; worst steady state {worst:.4} m; clipped commands in {:.2} % of drone-periods (median); H_d within its ZOH bound on {} of {} seeds{}.",
            r.controller.to_uppercase(),
            r.seeds.len(),
            100.0 * r.summary.saturated_fraction.median,
            r.seeds.iter().filter(|s| s.hamiltonian_monotone).count(),
            r.seeds.len(),
            r.seeds
                .iter()
                .filter_map(|s| s.max_command)
                .reduce(f64::max)
                .map_or(String::new(), |u| format!("; largest |u| commanded {u:.3} m/s² (a_max 8)")),
        );
    }
    let _ = writeln!(md);
}

/// Why nobody reaches the seed's ~12 s at its gains, and which mode holds t5: the modes'
/// own 5 % times and the measured damping sweep.
fn convergence_note(md: &mut String, cmp: &Comparison) {
    let k = GainPair::SEED;
    let (along, cross) = (
        damping::mode_t5(k.k1, k.r),
        damping::mode_t5(k.k1, 2.0 * k.r),
    );
    let crit = 2.0 * k.k1.sqrt();
    let _ = write!(md, "- Convergence time. At k1 = {} the along-track mode s² + rV s + k1 (rV = {}) falls to 5 % in {along:.1} s and the cross-track mode s² + rω s + k1 (rω = {}) in {cross:.1} s — if all of E(0) lay in that mode. t5 is shorter than either because E(0) is shared between the modes: it is the time at which the slowest mode's share of E(0) has decayed to 5 % of the whole E(0). No controller with these gains reaches the seed's ~12 s on this scenario; damping near critical (r = 2√k1 = {crit:.3}: {:.1} s for a mode alone) or a larger k1 does, which is what the tuning finds.", k.k1, k.r, 2.0 * k.r, damping::mode_t5(k.k1, crit));
    if cmp.damping.is_empty() {
        let _ = writeln!(md);
        return;
    }
    let (holder, by_omega, by_v) = damping::holder(&cmp.damping);
    let t5 = |r: &DampingRow| {
        r.t5_median_s
            .map_or("—".to_string(), |t| format!("{t:.2} s"))
    };
    let ratios: Vec<f64> = cmp
        .damping
        .iter()
        .filter(|r| r.r_v == 1.0 && r.r_omega >= 2.0)
        .filter_map(|r| r.t5_median_s.map(|t| t / r.cross_mode_t5_s))
        .collect();
    let (lo, hi) = ratios
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let share = if ratios.is_empty() {
        String::new()
    } else {
        format!(" From rω = 2 up, t5 grows in proportion to the cross-track mode's own time: t5 / (that time) = {lo:.2}–{hi:.2}.")
    };
    let _ = writeln!(md, " Measured (PH, k1 = {}, median over the evaluation seeds): the **{holder}** mode holds t5 at the seed's gains — t5 moves by {by_omega:.1} s over the rω sweep (rV = 1) and by {by_v:.1} s over the rV sweep (rω = 2).{share}\n", k.k1);
    let _ = writeln!(
        md,
        "  | rV (1/s) | rω (1/s) | t5 measured | along-track mode alone | cross-track mode alone |"
    );
    let _ = writeln!(md, "  |---:|---:|---:|---:|---:|");
    for r in &cmp.damping {
        let _ = writeln!(
            md,
            "  | {} | {} | {} | {:.1} s | {:.1} s |",
            r.r_v,
            r.r_omega,
            t5(r),
            r.along_mode_t5_s,
            r.cross_mode_t5_s
        );
    }
}

fn markdown(cmp: &Comparison) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# PH-IDA-PBC vs consensus (CB) vs distributed MPC — the seed's straight-line comparison\n"
    );
    let _ = writeln!(
        md,
        "Written by `swarmlight compare`. Scenario: the seed's 7 fixed-wings (hexagon of 40 m with a centre drone, wheel graph), leader on a straight line at 20 m/s, seed vehicle parameters (kV 0.5, kψ 0.5, kω 0.3, V in [10, 50] m/s, a_max 8 m/s²), {} s per run at 50 Hz, initial errors up to 20 m, 5 m, 0.3 rad, 3 m/s drawn from each seed. All three controllers fly the same vehicle with the same limits from the same initial conditions, on one core of the CPU backend. Whole comparison: {:.0} s on this machine ({} cores).\n",
        cmp.duration_s, cmp.wall_s, cmp.cores
    );
    for (set, results) in &cmp.gain_sets {
        let title = if set == "seed" {
            "With the seed's gains"
        } else {
            "With tuned gains (one grid search for all three)"
        };
        let _ = writeln!(md, "## {title}\n");
        let gains: Vec<String> = results
            .iter()
            .map(|r| {
                format!(
                    "{} k1 = {}, r = {:.3}",
                    r.controller.to_uppercase(),
                    r.gains.k1,
                    r.gains.r
                )
            })
            .collect();
        let _ = writeln!(md, "Gains: {}.\n", gains.join("; "));
        table(&mut md, results, cmp);
    }
    let _ = writeln!(md, "## How the gains map across controllers\n");
    let _ = writeln!(
        md,
        "- PH: Kp = Kc = k1, rV = r, rω = 2 r (the seed's ratio), rz = 1."
    );
    let _ = writeln!(
        md,
        "- CB (DESIGN §3's fair mapping): kp = k1, kd = r, pinning 1."
    );
    let _ = writeln!(md, "- DMPC: horizon 15 × 0.2 s, Clarabel (interior point, 1e-8); weights q_track = q_form = k1², q_vel = r² − 2 k1, effort 1, input change h² — whose unconstrained single-drone LQR is exactly PH's own feedback −k1 e − r ė (a unit test checks the Riccati gain); terminal cost = that LQR's cost-to-go; |u| ≤ a_max as one second-order cone per stage.\n");
    let _ = writeln!(md, "## Tuning procedure (the same for all three)\n");
    let _ = writeln!(md, "Grid over k1 × ζ with r = 2 ζ √k1 (ζ the damping ratio of the slowest mode s² + r s + k1), one run of {} s each on seed {} (not an evaluation seed). Admissible: converged, steady state < {MAX_STEADY_STATE_M} m, commands clipped in ≤ {:.0} % of drone-periods. Winner: smallest t5, ties broken by var(Vc-dot). Cells: t5 in s, or why rejected.\n",
        cmp.tuning_duration_s, cmp.tuning_seed, 100.0 * MAX_SATURATED_FRACTION);
    for t in &cmp.tuning {
        let _ = writeln!(
            md,
            "{}: chosen k1 = {}, r = {:.3}\n",
            t.controller.to_uppercase(),
            t.best.k1,
            t.best.r
        );
        let _ = writeln!(md, "| k1 | ζ | r | t5 | steady state | clipped | verdict |");
        let _ = writeln!(md, "|---|---|---|---|---|---|---|");
        for p in &t.grid {
            let _ = writeln!(
                md,
                "| {} | {} | {:.3} | {} | {:.4} m | {:.2} % | {} |",
                p.gains.k1,
                p.zeta,
                p.gains.r,
                p.t5_s.map_or("—".into(), |t| format!("{t:.2} s")),
                p.steady_state_error_m,
                100.0 * p.saturated_fraction,
                p.rejected.as_deref().unwrap_or("admissible")
            );
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(
        md,
        "## Cost growth with N (one core, fixed-wing discs, 6 nearest neighbours)\n"
    );
    let _ = writeln!(
        md,
        "| controller | N | steps | controller µs/drone/step | whole step µs/drone | wall s |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|");
    for r in &cmp.scaling {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.3} | {:.3} | {:.2} |",
            r.controller.to_uppercase(),
            r.drones,
            r.steps,
            r.controller_us,
            r.step_us,
            r.wall_s
        );
    }
    let _ = writeln!(md, "\n## Where we differ from the seed, and why\n");
    convergence_note(&mut md, cmp);
    let _ = writeln!(md, "- The seed gives no initial conditions, seeds, limits per controller or DMPC weights; ours are stated above and every number here is measured on this run. Qualitative rows of the seed (Low / High, Excellent / Poor) are set beside measured values: read the orderings under each table.");
    if let Some((_, seed_set)) = cmp.gain_sets.first() {
        let us = |c: &str| {
            seed_set
                .iter()
                .find(|r| r.controller == c)
                .map_or(f64::NAN, |r| r.summary.controller_us.median)
        };
        let (ph, dm) = (us("ph"), us("dmpc"));
        let growth = |c: &str| {
            let rows: Vec<&ScalingRow> = cmp.scaling.iter().filter(|r| r.controller == c).collect();
            match (rows.first(), rows.last()) {
                (Some(a), Some(b)) if rows.len() > 1 => format!(
                    "{:.2} µs at N = {} → {:.2} µs at N = {}",
                    a.controller_us, a.drones, b.controller_us, b.drones
                ),
                _ => "—".into(),
            }
        };
        let _ = writeln!(md, "- Computational load: PH's controller costs {ph:.3} µs per drone per step, DMPC's QP (45 variables, 15 cones |u_k| <= a_max; solved in closed form where no cone binds, else by Clarabel) {dm:.1} µs — {:.0}× more. Per drone, DMPC goes {} and PH {}: each drone plans alone, so the cost per drone stays flat with N; what the seed's \"poor scalability\" amounts to here is the factor above, i.e. what one flight computer (or one simulator core) must sustain at 50 Hz.", dm / ph, growth("dmpc"), growth("ph"));
    }
    let _ = writeln!(md, "- Cohesion during transients is the mean over the first {TRANSIENT_S} s of the largest relative error on any edge (its maximum is set at t = 0 by the shared initial conditions).");
    let _ = writeln!(md, "- H_d is the PH law's Lyapunov function; it is reported for CB and DMPC too (computed with the same k1), where nothing promises it.");
    let _ = writeln!(md, "\nPlots: `error.png` (formation error E(t), first seed, both gain sets), `vc.png` (speed commands Vc(t) of every drone, seed gains).");
    md
}

/// Writes `comparison.json` and `comparison.md` into `out` (atomically).
pub fn write(cmp: &Comparison, out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).map_err(|e| crate::Error::io(out, e))?;
    let json = serde_json::to_string_pretty(cmp)?;
    write_atomic(&out.join("comparison.json"), json.as_bytes())?;
    write_atomic(&out.join("comparison.md"), markdown(cmp).as_bytes())?;
    Ok(())
}
