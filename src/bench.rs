//! `swarmlight bench`: drone-steps per second of a backend on the fixed-wing PH step
//! (hexagonal lattice, 6-nearest graph), serial and parallel. A command, never a test.

use crate::error::Result;
use crate::sim::Scenario;
use std::path::Path;
use std::time::Instant;

/// One measured configuration.
#[derive(Clone, Debug, serde::Serialize)]
pub struct BenchRow {
    /// Backend label (`cpu-serial`, `cpu`).
    pub backend: String,
    /// Drones.
    pub drones: usize,
    /// Control steps per repetition.
    pub steps: usize,
    /// Median over repetitions, drone-steps/s.
    pub drone_steps_per_s: f64,
    /// Median wall time of one step, µs.
    pub step_us: f64,
}

/// The benchmark scenario at `n` drones: the seed's fixed-wing and gains in a moving lattice.
pub fn scenario(n: usize) -> Result<Scenario> {
    let text = format!(
        r#"
name = "bench_fixed_wing_{n}"
[sim]
duration_s = 1.0
seed = 7
[vehicle]
kind = "fixed_wing"
[controller]
kind = "ph"
[graph]
kind = "k_nearest"
k = 6
lambda2 = false
[leader]
kind = "line"
start = [0.0, 0.0, 120.0]
velocity = [20.0, 0.0, 0.0]
[formation]
kind = "hex_lattice"
count = {n}
spacing_m = 30.0
[initial]
position_error_m = 10.0
heading_error_rad = 0.1
"#
    );
    Scenario::from_toml(&text, Path::new("<bench>"))
}

/// Measures `drones` sizes on the CPU backend, serial then parallel, `reps` repetitions of
/// about `target_drone_steps` each (after one warm-up), reporting medians.
pub fn run_cpu(drones: &[usize], target_drone_steps: f64, reps: usize) -> Result<Vec<BenchRow>> {
    let mut rows = Vec::new();
    for &n in drones {
        let sc = scenario(n)?;
        let steps = ((target_drone_steps / n as f64).ceil() as usize).max(10);
        for parallel in [false, true] {
            let mut backend = sc.cpu_backend(Some(parallel));
            let mut recs = Vec::with_capacity(steps);
            backend.advance(steps.min(50), &mut recs)?;
            let mut times = Vec::with_capacity(reps);
            for _ in 0..reps {
                recs.clear();
                let t0 = Instant::now();
                backend.advance(steps, &mut recs)?;
                times.push(t0.elapsed().as_secs_f64());
            }
            times.sort_by(f64::total_cmp);
            let med = times[times.len() / 2];
            rows.push(BenchRow {
                backend: backend.name(),
                drones: n,
                steps,
                drone_steps_per_s: (n * steps) as f64 / med,
                step_us: med / steps as f64 * 1e6,
            });
        }
    }
    Ok(rows)
}

/// The table as Markdown, with the parallel/serial speed-up per size.
pub fn table(rows: &[BenchRow]) -> String {
    let mut s = String::from("| backend | drones | steps | drone-steps/s | µs/step | speed-up vs serial |\n|---|---:|---:|---:|---:|---:|\n");
    for r in rows {
        let serial = rows
            .iter()
            .find(|o| o.drones == r.drones && o.backend == "cpu-serial")
            .map_or(f64::NAN, |o| r.drone_steps_per_s / o.drone_steps_per_s);
        s.push_str(&format!(
            "| {} | {} | {} | {:.3e} | {:.1} | {:.2} |\n",
            r.backend, r.drones, r.steps, r.drone_steps_per_s, r.step_us, serial
        ));
    }
    s
}
