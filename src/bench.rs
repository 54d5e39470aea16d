//! `swarmlight bench`: drone-steps per second of a backend on the fixed-wing PH step
//! (hexagonal lattice, 6-nearest graph), serial and parallel; with `--filter`, the
//! multirotor show step without and with the CBF safety filter. A command, never a test.

use crate::error::Result;
use crate::sim::gpu::plain;
use crate::sim::{Backend, BackendChoice, Scenario};
use glam::DVec3;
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

/// What `--world` switches on: 6 m/s wind with light turbulence and RTK-float position
/// error (the per-drone costs: a turbulence sample, a Gauss-Markov draw per step).
pub const BENCH_WORLD: &str = r#"
[wind]
mean_mps = [6.0, 0.0, 0.0]
turbulence = "light"
[position_error]
kind = "rtk_float"
"#;

/// The benchmark scenario at `n` drones: the seed's fixed-wing and gains in a moving
/// lattice, in calm air or (`world`) in [`BENCH_WORLD`].
pub fn scenario(n: usize, world: Option<&str>) -> Result<Scenario> {
    let mut text = format!(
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
    if let Some(w) = world {
        text.push_str(w);
    }
    Scenario::from_toml(&text, Path::new("<bench>"))
}

/// The filter benchmark at `n` drones: multirotors holding a horizontal hexagonal lattice
/// 5 m apart (a show's density: about 20 neighbours within the 12 m sensing radius), 1 m
/// initial position error, without or with the CBF filter.
pub fn filter_scenario(n: usize, cbf: bool) -> Result<Scenario> {
    filter_scenario_with(n, cbf, false)
}

/// [`filter_scenario`] with the drones' rotor wakes on or off (`downwash`).
pub fn filter_scenario_with(n: usize, cbf: bool, downwash: bool) -> Result<Scenario> {
    let text = format!(
        r#"
name = "bench_filter_{n}"
[sim]
duration_s = 1.0
seed = 7
[vehicle]
kind = "multirotor"
downwash = {downwash}
[controller]
kind = "ph"
[graph]
kind = "k_nearest"
k = 6
lambda2 = false
[leader]
kind = "hold"
position = [0.0, 0.0, 60.0]
[formation]
kind = "hex_lattice"
count = {n}
spacing_m = 5.0
plane = "horizontal"
[initial]
position_error_m = 1.0
[safety]
filter = "{}"
"#,
        if cbf { "cbf" } else { "none" }
    );
    Scenario::from_toml(&text, Path::new("<bench-filter>"))
}

/// Measures the filter's cost: each size on each backend without (`BACKEND`) and with the
/// filter (`BACKEND+cbf`), like [`run`]; `downwash`: with the rotor wakes on.
pub fn run_filter(
    backends: &[BackendChoice],
    drones: &[usize],
    target_drone_steps: f64,
    min_steps: usize,
    reps: usize,
    downwash: bool,
) -> Result<Vec<BenchRow>> {
    let mut rows = Vec::new();
    for &n in drones {
        let steps = ((target_drone_steps / n as f64).ceil() as usize).max(min_steps);
        for cbf in [false, true] {
            let sc = filter_scenario_with(n, cbf, downwash)?;
            measure(
                &mut rows,
                &sc,
                backends,
                if cbf { "+cbf" } else { "" },
                steps,
                reps,
            )?;
        }
    }
    Ok(rows)
}

/// Times `reps` repetitions of `steps` control steps on `backend` (after a warm-up) and
/// returns the median wall time. `advance` ends with a synchronised read-back of the step
/// records on every backend, so wall time covers the GPU's work too.
fn time_backend(backend: &mut dyn Backend, steps: usize, reps: usize) -> Result<f64> {
    let mut recs = Vec::with_capacity(steps);
    median_time(steps, reps, &mut |k| {
        recs.clear();
        backend.advance(k, &mut recs)
    })
}

/// The median wall time of `reps` calls of `advance(steps)`, after a warm-up of
/// `advance(min(steps, 50))`.
fn median_time(
    steps: usize,
    reps: usize,
    advance: &mut dyn FnMut(usize) -> Result<()>,
) -> Result<f64> {
    advance(steps.min(50))?;
    median_secs(reps, &mut || advance(steps))
}

/// The median wall time of `reps` calls of `f` (one at least), s.
fn median_secs(reps: usize, f: &mut dyn FnMut() -> Result<()>) -> Result<f64> {
    let mut times = Vec::with_capacity(reps.max(1));
    for _ in 0..reps.max(1) {
        let t0 = Instant::now();
        f()?;
        times.push(t0.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    Ok(times[times.len() / 2])
}

/// Times `sc` on each of `backends` and appends a row each (`BACKEND{suffix}`).
fn measure(
    rows: &mut Vec<BenchRow>,
    sc: &Scenario,
    backends: &[BackendChoice],
    suffix: &str,
    steps: usize,
    reps: usize,
) -> Result<()> {
    let n = sc.drones();
    for &b in backends {
        let (mut backend, _) = sc.backend(b)?;
        let med = time_backend(backend.as_mut(), steps, reps)?;
        let gpu = backend.state_buffer().is_some();
        rows.push(row(format!("{}{suffix}", backend.name()), n, steps, med));
        drop(backend);
        // Beside the full GPU step, the plain one on the same drones (`gpu-plain`).
        let plain = gpu.then(|| plain::PlainStep::new_for(sc)).flatten();
        if let Some(p) = plain {
            let mut p = p?;
            let med = median_time(steps, reps, &mut |k| p.advance(k))?;
            rows.push(row("gpu-plain".into(), n, steps, med));
        }
    }
    Ok(())
}

/// A row of `steps` steps of `n` drones in `med` seconds.
fn row(backend: String, n: usize, steps: usize, med: f64) -> BenchRow {
    BenchRow {
        backend,
        drones: n,
        steps,
        drone_steps_per_s: (n * steps) as f64 / med,
        step_us: med / steps as f64 * 1e6,
    }
}

/// Measures each size on each backend (`cpu-serial`, `cpu`, `gpu`), `reps` repetitions of
/// about `target_drone_steps` drone-steps each (at least `min_steps` steps), reporting medians;
/// with `world` (TOML sections such as [`BENCH_WORLD`]), each backend also in that world
/// (rows `BACKEND+world`).
pub fn run(
    backends: &[BackendChoice],
    drones: &[usize],
    target_drone_steps: f64,
    min_steps: usize,
    reps: usize,
    world: Option<&str>,
) -> Result<Vec<BenchRow>> {
    let mut rows = Vec::new();
    for &n in drones {
        let steps = ((target_drone_steps / n as f64).ceil() as usize).max(min_steps);
        let calm = scenario(n, None)?;
        let windy = world.map(|t| scenario(n, Some(t))).transpose()?;
        for (w, sc) in [(false, calm)].into_iter().chain(windy.map(|s| (true, s))) {
            measure(
                &mut rows,
                &sc,
                backends,
                if w { "+world" } else { "" },
                steps,
                reps,
            )?;
        }
    }
    Ok(rows)
}

/// The table as Markdown, with each row's speed relative to the CPU backend (`cpu`, both
/// cores) at the same size, measured in the same run.
pub fn table(rows: &[BenchRow]) -> String {
    let mut s = String::from("| backend | drones | steps | drone-steps/s | µs/step | ratio to cpu |\n|---|---:|---:|---:|---:|---:|\n");
    for r in rows {
        let ratio = rows
            .iter()
            .find(|o| o.drones == r.drones && o.backend == "cpu")
            .map_or("-".to_string(), |o| {
                format!("{:.2}", r.drone_steps_per_s / o.drone_steps_per_s)
            });
        s.push_str(&format!(
            "| {} | {} | {} | {:.3e} | {:.1} | {} |\n",
            r.backend, r.drones, r.steps, r.drone_steps_per_s, r.step_us, ratio
        ));
    }
    s
}

/// Frames per second of the renderer: `frames` frames of `n` drones (a vertical lattice on
/// the GPU backend, drawn from its state buffer) at `w × h`, rendering alone (including the
/// read-back) and with PNG encoding on the writer thread. Returns (render fps, with-PNG fps).
pub fn render(n: usize, w: u32, h: u32, frames: usize) -> Result<(f64, f64)> {
    use crate::look::record::BackendPositions;
    use crate::render::frames::FrameWriter;
    use crate::render::{Camera, Lights, RenderSettings, Renderer};
    let text = format!(
        "[vehicle]\nkind = \"multirotor\"\n[controller]\nkind = \"ph\"\n[graph]\nkind = \"k_nearest\"\nk = 6\nlambda2 = false\n\
         [leader]\nkind = \"hold\"\nposition = [0.0, 0.0, 120.0]\n[formation]\nkind = \"hex_lattice\"\ncount = {n}\nspacing_m = 2.0\nplane = \"vertical\"\n"
    );
    let sc = Scenario::from_toml(&text, Path::new("<bench-render>"))?;
    let (mut backend, _) = sc.backend(BackendChoice::Gpu)?;
    let ctx = backend
        .state_buffer()
        .ok_or_else(|| crate::Error::Backend("no GPU backend".into()))?
        .ctx;
    let settings = RenderSettings {
        width: w,
        height: h,
        ..Default::default()
    };
    let mut renderer = Renderer::new(ctx, settings)?;
    let (lo, hi) = crate::look::record::reference_bounds(&sc, 1.0);
    let camera = Camera::framing(lo, hi, 50.0, w as f64 / h as f64);
    let colors = Lights::default().colors(n, 0.0, None);
    renderer.render(&mut BackendPositions(backend.as_mut()), &camera, &colors)?;
    let t0 = Instant::now();
    for _ in 0..frames {
        renderer.render(&mut BackendPositions(backend.as_mut()), &camera, &colors)?;
    }
    let alone = frames as f64 / t0.elapsed().as_secs_f64();
    let dir = std::env::temp_dir().join(format!("swarmlight-bench-{}", std::process::id()));
    let mut writer = FrameWriter::start(&dir, w, h, 25.0, frames, false)?;
    let t1 = Instant::now();
    for k in 0..frames {
        let img = renderer.render(&mut BackendPositions(backend.as_mut()), &camera, &colors)?;
        writer.push(k, img)?;
    }
    writer.finish()?;
    let with_png = frames as f64 / t1.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&dir);
    Ok((alone, with_png))
}

/// One row of the assignment benchmark.
#[derive(Clone, Debug, serde::Serialize)]
pub struct AssignRow {
    /// Drones.
    pub drones: usize,
    /// Wall time, s.
    pub seconds: f64,
    /// Pricing rounds until the N² dual check passed.
    pub rounds: usize,
    /// Candidate pairs at the end.
    pub pairs: usize,
    /// Sum of squared distances, m².
    pub cost_m2: f64,
}

/// The exact assignment on the transition the usual solvers find hard: a takeoff grid (4.5 m)
/// on the ground to a Fibonacci sphere (about 4.5 m spacing) centred 100 m up.
pub fn assign(sizes: &[usize]) -> Vec<AssignRow> {
    use crate::reference::shapes::{grid, sphere, Plane};
    sizes
        .iter()
        .map(|&n| {
            let from = grid(n, 4.5, Plane::Horizontal);
            let r = 4.5 * (n as f64 / (4.0 * std::f64::consts::PI)).sqrt() / 0.95;
            let to: Vec<DVec3> = sphere(n, r)
                .into_iter()
                .map(|p| p + DVec3::new(0.0, 0.0, 100.0 + r))
                .collect();
            let a = crate::show::assign::assign(&from, &to);
            AssignRow {
                drones: n,
                seconds: a.seconds,
                rounds: a.rounds,
                pairs: a.pairs,
                cost_m2: a.cost_m2,
            }
        })
        .collect()
}

/// The GPU the benches that need one open (an error when there is none).
fn gpu_context() -> Result<crate::gpu::GpuContext> {
    crate::gpu::GpuContext::new()
        .map_err(crate::Error::Backend)?
        .ok_or_else(|| crate::Error::Backend("no GPU adapter".into()))
}

/// One step's kernels as timed: which step (`gpu`, `gpu-plain`, `gpu-mr`, `gpu-mr+cbf`), each
/// kernel's device time, and the wall time of the timed steps, s.
pub struct KernelGroup {
    /// The step's name in the table.
    pub step: &'static str,
    /// Device time per kernel.
    pub times: Vec<crate::sim::gpu::timing::KernelTime>,
    /// Wall time of the timed steps (a pass per dispatch), s.
    pub wall: f64,
}

/// Device time per kernel of the full GPU step (timestamp queries) and of nothing else: `n`
/// drones, `steps` control steps after a short warm-up. Without `filter`: the fixed-wing
/// bench scenario's step, then the plain step on the same drones; with it, the multirotor
/// lattice of [`filter_scenario`] without and with the CBF filter.
pub fn kernels(n: usize, steps: usize, filter: bool) -> Result<Vec<KernelGroup>> {
    use crate::sim::gpu::{GpuBackend, GpuVehicle};
    fn timed<V: GpuVehicle>(
        step: &'static str,
        mut be: GpuBackend<V>,
        steps: usize,
    ) -> Result<KernelGroup> {
        let mut recs = Vec::new();
        be.advance(steps.min(20), &mut recs)?;
        be.time_kernels()?;
        recs.clear();
        let t0 = Instant::now();
        be.advance(steps, &mut recs)?;
        let wall = t0.elapsed().as_secs_f64();
        Ok(KernelGroup {
            step,
            times: be.kernel_times(),
            wall,
        })
    }
    if filter {
        let mut out = Vec::new();
        for (cbf, step) in [(false, "gpu-mr"), (true, "gpu-mr+cbf")] {
            let sc = filter_scenario(n, cbf)?;
            let crate::sim::VehicleSpec::Multirotor(mr) = sc.vehicle else {
                unreachable!("the filter bench flies multirotors")
            };
            out.push(timed(
                step,
                GpuBackend::new(sc.swarm(mr), gpu_context()?)?,
                steps,
            )?);
        }
        return Ok(out);
    }
    let sc = scenario(n, None)?;
    let crate::sim::VehicleSpec::FixedWing(fw) = sc.vehicle else {
        unreachable!("the bench flies fixed-wings")
    };
    let mut out = vec![timed(
        "gpu",
        GpuBackend::new(sc.swarm(fw), gpu_context()?)?,
        steps,
    )?];
    // The plain step on the same drones, for the comparison.
    if let Some(p) = plain::PlainStep::new_for(&sc) {
        let mut p = p?;
        p.advance(steps.min(20))?;
        p.time_kernels()?;
        let t0 = Instant::now();
        p.advance(steps)?;
        let wall = t0.elapsed().as_secs_f64();
        out.push(KernelGroup {
            step: "gpu-plain",
            times: p.kernel_times(),
            wall,
        });
    }
    Ok(out)
}

/// One row of `bench --sample`.
pub struct SampleRow {
    /// Drones.
    pub drones: usize,
    /// Median ms of a sample reduced on the host (every state read back).
    pub host_ms: f64,
    /// Median ms of a sample reduced on the GPU.
    pub gpu_ms: f64,
    /// The closest pair each found, m.
    pub closest_m: [f64; 2],
}

/// A sample's cost on the GPU backend, reduced on the host and on the GPU: `n` drones of the
/// filter bench's lattice (multirotors, without the filter; speeds and accelerations too,
/// as a show's flight asks) after 20 steps, the median of `reps` samples each way.
pub fn sample(sizes: &[usize], reps: usize) -> Result<Vec<SampleRow>> {
    use crate::sim::gpu::{GpuBackend, SampleOn};
    use crate::sim::Backend;
    let mut rows = Vec::new();
    for &n in sizes {
        let sc = filter_scenario(n, false)?;
        let crate::sim::VehicleSpec::Multirotor(mr) = sc.vehicle else {
            unreachable!("the filter bench flies multirotors")
        };
        let mut be = GpuBackend::new(sc.swarm(mr), gpu_context()?)?;
        be.advance(20, &mut Vec::new())?;
        let mut ms = [0.0; 2];
        let mut closest = [f64::NAN; 2];
        for (k, on) in [SampleOn::Host, SampleOn::Gpu].into_iter().enumerate() {
            be.set_sample_on(on);
            // The first sample of each way also gives the next one its bound.
            be.sample(true)?;
            let secs = median_secs(reps, &mut || {
                closest[k] = be.sample(true)?.closest.map_or(f64::NAN, |c| c.0);
                Ok(())
            })?;
            ms[k] = secs * 1e3;
        }
        rows.push(SampleRow {
            drones: n,
            host_ms: ms[0],
            gpu_ms: ms[1],
            closest_m: closest,
        });
    }
    Ok(rows)
}

/// One configuration of `bench --stages`: the CPU step's time per stage.
pub struct StageGroup {
    /// `cpu-serial` or `cpu-serial+cbf`.
    pub step: &'static str,
    /// Drones.
    pub drones: usize,
    /// Control steps timed.
    pub steps: usize,
    /// Seconds per stage over the timed steps.
    pub times: Vec<(crate::sim::cpu::Stage, f64)>,
    /// Wall time of the timed steps, s (the stages' sum plus what lies between them).
    pub wall: f64,
    /// The median seconds of one sample of the flight (closest pair, altitude, speed and
    /// acceleration extremes), over `reps`.
    pub sample: f64,
}

/// The serial CPU step of the filter bench's lattice at `n` drones, without and with the
/// CBF filter, timed stage by stage over `steps` steps after a warm-up, and a flight's
/// sample timed `reps` times.
pub fn stages(n: usize, steps: usize, reps: usize) -> Result<Vec<StageGroup>> {
    use crate::sim::cpu::CpuBackend;
    let mut out = Vec::new();
    for (cbf, step) in [(false, "cpu-serial"), (true, "cpu-serial+cbf")] {
        let sc = filter_scenario(n, cbf)?;
        let crate::sim::VehicleSpec::Multirotor(mr) = sc.vehicle else {
            unreachable!("the filter bench flies multirotors")
        };
        let mut be = CpuBackend::new(sc.swarm(mr), false);
        let mut recs = Vec::new();
        be.advance(steps.min(50), &mut recs)?;
        be.time_stages();
        recs.clear();
        let t0 = Instant::now();
        be.advance(steps, &mut recs)?;
        let wall = t0.elapsed().as_secs_f64();
        be.sample(true)?;
        let sample = median_secs(reps, &mut || be.sample(true).map(|_| ()))?;
        out.push(StageGroup {
            step,
            drones: n,
            steps,
            times: be.stage_times(),
            wall,
            sample,
        });
    }
    Ok(out)
}
