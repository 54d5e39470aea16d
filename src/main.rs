//! The `swarmlight` command line: its flags, and one function per subcommand that calls the
//! library and prints what it did (no simulation, planning or rendering logic here).

use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;
use swarmlight::look::{cli_error, parse_size, FrameOptions, Look};
use swarmlight::sim::{BackendChoice, RunOptions, Scenario};
use swarmlight::{bench, report, show, Error, Result};

#[derive(Parser)]
#[command(
    name = "swarmlight",
    version,
    about = "Formation drone light show simulator (PH-IDA-PBC)"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Clone, Copy, ValueEnum)]
enum BackendArg {
    /// CPU reference backend, every core.
    Cpu,
    /// CPU reference backend, one thread (bit-identical to `cpu`).
    CpuSerial,
    /// GPU backend (wgpu); fails when no adapter exists.
    Gpu,
    /// The faster for this swarm: the GPU on a hardware adapter from 5,000 drones, else
    /// the CPU (always for DMPC or a software adapter such as llvmpipe); says which and why.
    Auto,
}

impl BackendArg {
    fn choice(self) -> BackendChoice {
        match self {
            BackendArg::Cpu => BackendChoice::Cpu,
            BackendArg::CpuSerial => BackendChoice::CpuSerial,
            BackendArg::Gpu => BackendChoice::Gpu,
            BackendArg::Auto => BackendChoice::Auto,
        }
    }
}

/// Preview frames, for `run` and `show`.
#[derive(clap::Args)]
struct FrameArgs {
    /// Render preview frames to DIR/frames/frame_00000.png, ... and DIR/preview.gif.
    #[arg(long)]
    frames: bool,
    /// Frames per second of show time (default: the file's, else 25).
    #[arg(long)]
    fps: Option<f64>,
    /// Frame size WIDTHxHEIGHT in pixels (default: the file's, else 1280x720).
    #[arg(long)]
    size: Option<String>,
    /// Also encode the frames as DIR/preview.mp4 (H.264, by ffmpeg on PATH; implies --frames).
    #[arg(long)]
    video: bool,
}

#[derive(Subcommand)]
enum Cmd {
    /// Fly a scenario; write DIR/metrics.json and DIR/telemetry.csv.
    Run(RunArgs),
    /// Validate a scenario and print what it holds, without flying it.
    Check(CheckArgs),
    /// Print the GPU adapter wgpu finds (or that there is none).
    Adapters,
    /// Plan a show file and check the plan against the safety limits; exit code 3 when a
    /// limit is broken. With --out, writes DIR/plan.json and DIR/safety.json.
    Validate(ValidateArgs),
    /// Plan, validate, fly and (with --frames) render a show; writes DIR/plan.json,
    /// safety.json (plan and flight), metrics.json, telemetry.csv, trajectories/*.csv and
    /// frames; exit code 3 when the plan or the flight breaks a limit.
    Show(ShowArgs),
    /// The seed's comparison: PH vs consensus (CB) vs distributed MPC on the straight-line
    /// hexagon, over several seeds, seed and tuned gains, cost growth with N; writes
    /// DIR/comparison.md, DIR/comparison.json, DIR/error.png, DIR/vc.png.
    Compare(CompareArgs),
    /// Drone-steps per second of the backends on the fixed-wing PH step.
    Bench(BenchArgs),
    /// A sweep: expand SWEEP.toml into DIR/manifest.jsonl and fly its runs (all on every
    /// core, or one slice with --index / SLURM_ARRAY_TASK_ID / JOB_COMPLETION_INDEX), or
    /// --collect DIR into summary.csv, summary.md and summary.png.
    Sweep(SweepArgs),
    /// The wind envelope: plan once for the file's wind, then fly a grid of mean winds
    /// (directions x speeds, at the reference height) over seeds; per direction the highest
    /// wind that holds. Writes DIR/envelope.json, envelope.md, envelope.png (with a site,
    /// site.png) and each cell in DIR/cells/ (a rerun resumes; on a cluster --index slices
    /// the directions and --collect DIR assembles them); exit code 3 when no speed holds from
    /// some direction. --wind is refused (the envelope varies it) and the plan is always
    /// the file's (--keep-plan).
    Envelope(EnvelopeArgs),
}

#[derive(clap::Args)]
struct EnvelopeArgs {
    /// Show file (TOML), or a Skybrush show straight in.
    show: Option<PathBuf>,
    #[command(flatten)]
    world: WorldArgs,
    /// Output folder (its cells/ keep each cell flown: a killed run resumes there).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Seeds a cell flies at most (a cell stops at its first failing seed).
    #[arg(long, default_value_t = 20)]
    seeds: usize,
    /// One direction the wind comes from, degrees clockwise from north (default: 8, every 45°).
    #[arg(long)]
    from: Option<f64>,
    /// Mean wind speeds LO:HI:STEP at the reference height (--wind-at, else the same at
    /// every height), m/s.
    #[arg(long, default_value = "0:16:1")]
    speeds: String,
    /// Backend (default: the show's, else auto).
    #[arg(long, value_enum)]
    backend: Option<BackendArg>,
    /// No per-cell lines.
    #[arg(long)]
    quiet: bool,
    /// On a cluster: fly only directions I*K .. I*K+K-1 (K = --chunk) into --out's cells/
    /// (default: $SLURM_ARRAY_TASK_ID or $JOB_COMPLETION_INDEX when set, else every
    /// direction); then --collect DIR.
    #[arg(long)]
    index: Option<usize>,
    /// Directions per task K (default 1).
    #[arg(long, default_value_t = 1)]
    chunk: usize,
    /// Assemble DIR's cells (every task's) into DIR/envelope.json, envelope.md,
    /// envelope.png and site.png.
    #[arg(long, value_name = "DIR")]
    collect: Option<PathBuf>,
}

#[derive(clap::Args)]
struct RunArgs {
    /// Scenario file (TOML), e.g. assets/scenarios/hexagon_line.toml.
    scenario: PathBuf,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Backend (default: the scenario's, else cpu).
    #[arg(long, value_enum)]
    backend: Option<BackendArg>,
    /// Override the scenario's duration, s.
    #[arg(long)]
    duration: Option<f64>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    #[command(flatten)]
    look: FrameArgs,
    /// Colour each drone by its formation error (heat map with a legend).
    #[arg(long)]
    color_by_error: bool,
    /// Print where the time went: reading, graph, lambda_2 (on its own thread), backend,
    /// flight, peak memory (metrics.json `timings` has them always).
    #[arg(long)]
    timings: bool,
}

#[derive(clap::Args)]
struct CheckArgs {
    /// Scenario file (TOML).
    scenario: PathBuf,
}

#[derive(clap::Args)]
struct ValidateArgs {
    /// Show file (TOML), e.g. assets/shows/demo_100.toml, or a Skybrush show straight in: a
    /// .skyc, a zip or a folder of per-drone CSVs (flown with a show's defaults).
    show: PathBuf,
    #[command(flatten)]
    world: WorldArgs,
    /// Output folder.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also write the plan as a Skybrush show, DIR/show.skyc (needs --out).
    #[arg(long)]
    skyc: bool,
}

/// The world of a show from the command line (written into the file's [wind] and
/// [position_error], replacing what it says there).
#[derive(clap::Args)]
struct WorldArgs {
    /// Mean wind, m/s, as x,y,z (x north, y west, z up), e.g. --wind 8,3,0.
    #[arg(
        long,
        value_delimiter = ',',
        num_args = 1,
        allow_negative_numbers = true
    )]
    wind: Option<Vec<f64>>,
    /// Height the --wind (or the file's wind.mean_mps) is measured at, m above the ground
    /// (an anemometer at 10 m: --wind-at 10); the mean then grows with height by the power
    /// law of wind.terrain (default open: exponent 1/7).
    #[arg(long)]
    wind_at: Option<f64>,
    /// Dryden turbulence (MIL-F-8785C): none, light, moderate or severe.
    #[arg(long)]
    turbulence: Option<String>,
    /// Position error of the drones' navigation: rtk_fixed, rtk_float or gnss.
    #[arg(long)]
    position_error: Option<String>,
    /// The venue (TOML): the show's placement, the geofence and the audience areas, checked
    /// against the plan; replaces the file's [site].
    #[arg(long)]
    site: Option<PathBuf>,
    /// Plan for the file's own wind and position error; the flags above change only the
    /// world flown (tonight's weather against the plan loaded in the drones).
    #[arg(long)]
    keep_plan: bool,
}

impl WorldArgs {
    fn flags(&self) -> show::open::WorldFlags {
        show::open::WorldFlags {
            wind: self.wind.clone(),
            wind_at: self.wind_at,
            turbulence: self.turbulence.clone(),
            position_error: self.position_error.clone(),
            site: self.site.clone(),
            keep_plan: self.keep_plan,
        }
    }
}

#[derive(clap::Args)]
struct ShowArgs {
    /// Show file (TOML), or a Skybrush show straight in: a .skyc, a zip or a folder of
    /// per-drone CSVs (flown with a show's defaults).
    show: PathBuf,
    #[command(flatten)]
    world: WorldArgs,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Backend (default: the show's, else auto).
    #[arg(long, value_enum)]
    backend: Option<BackendArg>,
    #[command(flatten)]
    look: FrameArgs,
    /// Seconds between CSV trajectory samples (default 0.25; 0 skips the export).
    #[arg(long, default_value_t = 0.25)]
    export_dt: f64,
    /// Also write the plan as a Skybrush show, DIR/show.skyc.
    #[arg(long)]
    skyc: bool,
    /// Also write the plan as Skybrush Studio's per-drone CSVs, DIR/skybrush/drone_00000.csv
    /// ... (Time_msec,x_m,y_m,z_m,Red,Green,Blue every --export-dt s; [timeline] csv reads them).
    #[arg(long)]
    skybrush_csv: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// The verdict over seeds: fly N seeds of the world (the show's seed and the next N - 1)
    /// instead of one flight, on --backend (on the CPU one seed per core, on the GPU many
    /// seeds as one swarm, see --worlds); writes DIR/verdict.json, verdict.md, verdict.png.
    #[arg(long)]
    seeds: Option<usize>,
    /// With --seeds on the GPU: seeds flown as one swarm (each its own world); 1 flies them
    /// one after another [default: as many as fit, at most 32 worlds and 100000 drones].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=32))]
    worlds: Option<u64>,
}

#[derive(clap::Args)]
struct SweepArgs {
    /// Sweep file (TOML): name, base, [parameters].
    sweep: Option<PathBuf>,
    /// Output folder (the manifest, runs/00000 ..., and the summary).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Run only slice I (runs I*K .. I*K+K-1); default: $SLURM_ARRAY_TASK_ID or
    /// $JOB_COMPLETION_INDEX when set, else every run.
    #[arg(long)]
    index: Option<usize>,
    /// Runs per slice K (default 1).
    #[arg(long, default_value_t = 1)]
    chunk: usize,
    /// CPU runs at a time (default: one per core); GPU runs fly one at a time beside them.
    #[arg(long)]
    jobs: Option<usize>,
    /// Sets the base's sim.backend for every run (a "sim.backend" parameter still sets its
    /// own runs'); without it each run flies on the backend its file names.
    #[arg(long, value_enum)]
    backend: Option<BackendArg>,
    /// Collect DIR's finished runs into DIR/summary.csv, summary.md and summary.png.
    #[arg(long, value_name = "DIR")]
    collect: Option<PathBuf>,
}

#[derive(clap::Args)]
struct CompareArgs {
    /// Output folder.
    #[arg(long, default_value = "out/compare")]
    out: PathBuf,
    /// Evaluation seeds, comma-separated (default 1,2,3,4,5).
    #[arg(long, value_delimiter = ',')]
    seeds: Option<Vec<u64>>,
    /// Swarm sizes of the cost-growth table, comma-separated (default 7,100,1000,10000).
    #[arg(long, value_delimiter = ',')]
    sizes: Option<Vec<usize>>,
    /// A small version (2 seeds, 2 × 2 tuning grid, sizes 7 and 100) for a quick look.
    #[arg(long)]
    quick: bool,
}

#[derive(clap::Args)]
struct BenchArgs {
    /// Backends, comma-separated: cpu-serial, cpu, gpu, auto.
    #[arg(long, value_delimiter = ',', default_value = "cpu-serial,cpu")]
    backend: Vec<BackendArg>,
    /// Swarm sizes, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1000,10000,100000")]
    drones: Vec<usize>,
    /// Drone-steps per repetition.
    #[arg(long, default_value_t = 2e7)]
    work: f64,
    /// Repetitions (the median is reported).
    #[arg(long, default_value_t = 3)]
    reps: usize,
    /// At least this many control steps per repetition.
    #[arg(long, default_value_t = 10)]
    min_steps: usize,
    /// Also write the table as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Also measure each backend with 6 m/s wind, light turbulence and RTK-float position
    /// error (rows BACKEND+world).
    #[arg(long)]
    world: bool,
    /// With --world: the world's sections ([wind], [position_error], [faults]) from this
    /// TOML file instead.
    #[arg(long)]
    world_toml: Option<PathBuf>,
    /// Instead, measure the renderer: frames per second at --size for the first --drones.
    #[arg(long)]
    render: bool,
    /// Frame size for --render.
    #[arg(long, default_value = "1920x1080")]
    size: String,
    /// Frames per measurement for --render.
    #[arg(long, default_value_t = 30)]
    frames: usize,
    /// Instead, time each kernel of the GPU step on the device (timestamp queries) at each
    /// --drones (with --filter: the multirotor lattice's step with the CBF filter on).
    #[arg(long)]
    kernels: bool,
    /// Instead, time the exact show assignment (takeoff grid → sphere) at --drones.
    #[arg(long)]
    assign: bool,
    /// Instead, time a GPU flight's sample (closest pair, altitude, speed and acceleration
    /// extremes) reduced on the host and on the GPU at --drones, --reps samples each.
    #[arg(long)]
    sample: bool,
    /// Instead, time each stage of the serial CPU step (errors, filter lists, coupling, law,
    /// filter scan, cascade, plant, reductions, and a flight's sample) on the multirotor
    /// lattice without and with the CBF filter, at each --drones, in ns per drone-step.
    #[arg(long)]
    stages: bool,
    /// Instead, the multirotor show step without and with the CBF safety filter (rows
    /// BACKEND and BACKEND+cbf).
    #[arg(long)]
    filter: bool,
    /// With --filter: the drones' rotor wakes on (`[drones] downwash`; the lattice is flat,
    /// so this times the wake's search where no drone is in another's wake).
    #[arg(long)]
    downwash: bool,
    /// Instead, plan this show and time its trajectory export (`show --export-dt`: one CSV
    /// per drone) into a temporary folder, --reps times.
    #[arg(long)]
    export: Option<PathBuf>,
    /// With --export: the export's sampling interval, s.
    #[arg(long, default_value_t = 0.25)]
    export_dt: f64,
}

fn main() -> ExitCode {
    swarmlight::gpu::ensure_runtime_dir();
    let result = match Cli::parse().cmd {
        Cmd::Run(a) => cmd_run(a),
        Cmd::Check(a) => cmd_check(a),
        Cmd::Adapters => cmd_adapters(),
        Cmd::Validate(a) => cmd_validate(a),
        Cmd::Show(a) => cmd_show(a),
        Cmd::Compare(a) => cmd_compare(a),
        Cmd::Bench(a) => cmd_bench(a),
        Cmd::Sweep(a) => cmd_sweep(a),
        Cmd::Envelope(a) => cmd_envelope(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            match e {
                Error::Parse { .. } | Error::Invalid { .. } | Error::Graph(_) => ExitCode::from(2),
                Error::Safety(_) => ExitCode::from(3),
                _ => ExitCode::FAILURE,
            }
        }
    }
}

/// Frame options when the command line asks for frames (any of its frame flags), else None.
fn frames_for(
    sc: &Scenario,
    look: &Look,
    out: &std::path::Path,
    args: &FrameArgs,
    color_by_error: bool,
) -> Result<Option<FrameOptions>> {
    if !(args.frames || args.video || args.fps.is_some() || args.size.is_some() || color_by_error) {
        return Ok(None);
    }
    if args.video {
        swarmlight::render::video::check_ffmpeg()?;
    }
    look.frames(sc, out, args.fps, args.size.as_deref(), color_by_error)
        .map(Some)
}

/// `--skyc`: writes the plan as `out/show.skyc` and says what it holds; a plan that breaks
/// a limit is written all the same (the verdict's exit code 3 follows).
fn write_skyc(
    path: &std::path::Path,
    sh: &show::file::Show,
    plan: &show::plan::Plan,
    plan_rep: &show::safety::Report,
    out: &std::path::Path,
) -> Result<()> {
    let file = out.join("show.skyc");
    let w = show::skyc::write(sh, plan, &file)?;
    println!(
        "wrote {}: {} drones, {} Bézier segments (at most {} a drone), within {:.1} mm of the plan, lights within {:.0} level(s), {:.1} MB",
        file.display(),
        w.drones,
        w.segments,
        w.segments_max,
        1000.0 * w.fit_error_m,
        w.light_error,
        w.bytes as f64 / 1e6
    );
    if w.drones > show::skyc::SKYBRUSH_MAX_DRONES {
        eprintln!(
            "warning: {}: {} drones in one .skyc; Skybrush's reader takes at most {} a file (written whole: splitting it would hide the pairs across files from minDistance)",
            path.display(),
            w.drones,
            show::skyc::SKYBRUSH_MAX_DRONES
        );
    }
    if !plan_rep.ok() {
        eprintln!(
            "warning: {}: the plan breaks a safety limit (see above); {} was written anyway, the exit code is 3",
            path.display(),
            file.display()
        );
    }
    Ok(())
}

/// `--video`: encodes the frames written (at `fps`) into `out/preview.mp4`.
fn write_video(
    args: &FrameArgs,
    out: &std::path::Path,
    fps: Option<f64>,
    written: usize,
) -> Result<()> {
    if let (true, Some(fps), true) = (args.video, fps, written > 0) {
        let path = swarmlight::render::video::write_mp4(out, fps)?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// The backend the command line (else the file, else `default`) asks for, with the `auto`
/// fallback notice and the adapter printed.
fn open_backend(
    sc: &Scenario,
    arg: Option<BackendArg>,
    default: BackendChoice,
) -> Result<Box<dyn swarmlight::sim::Backend>> {
    let choice = match arg {
        Some(b) => b.choice(),
        None => BackendChoice::parse(&sc.backend).unwrap_or(default),
    };
    let (be, notice) = sc.backend(choice)?;
    if let Some(n) = notice {
        eprintln!("notice: {n}");
    }
    if let Some(a) = be.adapter() {
        eprintln!("adapter: {a}");
    }
    Ok(be)
}

fn print_warnings(path: &std::path::Path, warnings: &[String]) {
    for w in warnings {
        // A note on what a default chose (not something to act on) reads as a notice.
        match w.strip_prefix(swarmlight::control::stability::NOTE) {
            Some(n) => eprintln!("notice: {}: {n}", path.display()),
            None => eprintln!("warning: {}: {w}", path.display()),
        }
    }
}

/// `run`: fly a scenario, write its metrics, telemetry and frames.
fn cmd_run(a: RunArgs) -> Result<()> {
    if let Some(d) = a.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(cli_error(
                "--duration",
                format!("= {d}: must be a finite number of seconds > 0"),
            ));
        }
    }
    let t_read = Instant::now();
    let (sc, look) = swarmlight::look::load_scenario(&a.scenario)?;
    let read_s = t_read.elapsed().as_secs_f64();
    // Taken once the file is checked: a refused file leaves no folder behind.
    let _lock = swarmlight::lock::lock_dir(&a.out)?;
    print_warnings(&a.scenario, &sc.warnings);
    let t_backend = Instant::now();
    let mut be = open_backend(&sc, a.backend, BackendChoice::Cpu)?;
    let backend_s = t_backend.elapsed().as_secs_f64();
    let frames = frames_for(&sc, &look, &a.out, &a.look, a.color_by_error)?;
    let fps = frames.as_ref().map(|f| f.look.fps);
    let opts = RunOptions {
        duration: a.duration,
        progress: !a.quiet,
        kinematics: false,
        sample_every: None,
    };
    let (mut output, written) =
        swarmlight::look::fly(&sc, be.as_mut(), &opts, frames, &mut |_| {})?;
    output.metrics.timings.backend_s = backend_s;
    report::write_outputs(&a.out, &output)?;
    println!("{}", report::summary(&output.metrics));
    if a.timings {
        println!("{}", report::timings(&output.metrics, read_s));
    }
    if written > 0 {
        println!(
            "wrote {written} frames to {} and {}",
            a.out.join("frames").display(),
            a.out.join("preview.gif").display()
        );
    }
    write_video(&a.look, &a.out, fps, written)?;
    println!(
        "wrote {} and {}",
        a.out.join("metrics.json").display(),
        a.out.join("telemetry.csv").display()
    );
    Ok(())
}

/// `check`: validate a scenario and say what it holds.
fn cmd_check(a: CheckArgs) -> Result<()> {
    // The look's sections are checked too.
    let (sc, _) = swarmlight::look::load_scenario(&a.scenario).map_err(|e| {
        // A show file is not a scenario: say which command reads it.
        let text = std::fs::read_to_string(&a.scenario).unwrap_or_default();
        let show = text.lines().any(|l| {
            let l = l.trim();
            l == "[[scene]]" || l == "[drones]" || l == "[timeline]"
        });
        match e {
            Error::Parse {
                path,
                line,
                message,
            } if show => Error::Parse {
                path,
                line,
                message: format!(
                    "{message}\n  this is a show file ([drones], [[scene]]): `check` reads scenario files; plan and check a show with `swarmlight validate {}`",
                    a.scenario.display()
                ),
            },
            e => e,
        }
    })?;
    print_warnings(&a.scenario, &sc.warnings);
    println!("{}", sc.describe());
    Ok(())
}

/// `adapters`: the GPU adapter wgpu finds.
fn cmd_adapters() -> Result<()> {
    match swarmlight::gpu::probe() {
        Some(a) => println!("{a}"),
        None => println!("no GPU adapter found (on Debian: apt-get install mesa-vulkan-drivers)"),
    }
    Ok(())
}

/// Prints what the plan check found: the plan, its report, and what to do about each
/// world or site check that fails.
fn print_checked(path: &std::path::Path, c: &show::pipeline::Checked) {
    print!("{}", show::describe(&c.plan));
    print!("{}", c.report.table());
    print_warnings(path, &c.advice);
}

/// `validate`: plan a show and check the plan.
fn cmd_validate(a: ValidateArgs) -> Result<()> {
    let start = Instant::now();
    let c = show::pipeline::check_path(&a.show, &a.world.flags())?;
    let _lock = a
        .out
        .as_deref()
        .map(swarmlight::lock::lock_dir)
        .transpose()?;
    print_warnings(&a.show, &c.scenario.warnings);
    if !c.scenario.world.is_calm() || c.show.controller.ki > 0.0 {
        println!("world: {}", c.scenario.world.summary());
    }
    print_checked(&a.show, &c);
    if a.skyc && a.out.is_none() {
        return Err(cli_error(
            "--skyc",
            "needs --out DIR (it writes DIR/show.skyc)".into(),
        ));
    }
    let mut phases = c.phases.clone();
    phases.setup_s = None;
    if let Some(dir) = &a.out {
        show::write_reports(dir, &c.show, &c.plan, &[&c.report])?;
        if a.skyc {
            write_skyc(&a.show, &c.show, &c.plan, &c.report, dir)?;
        }
        phases.total_s = start.elapsed().as_secs_f64();
        phases.write(dir)?;
        println!(
            "wrote {0}/plan.json, {0}/safety.json and {0}/phases.json",
            dir.display()
        );
    }
    phases.total_s = start.elapsed().as_secs_f64();
    println!("{}", phases.line());
    c.verdict_of(None)
}

/// `envelope`: the highest wind that holds per direction.
fn cmd_envelope(a: EnvelopeArgs) -> Result<()> {
    let start = Instant::now();
    if let Some(dir) = &a.collect {
        let (e, picture) = show::envelope::store::collect(dir)?;
        return envelope_written(&e, picture.as_ref(), dir);
    }
    let (Some(path), Some(out)) = (&a.show, &a.out) else {
        return Err(cli_error(
            "envelope",
            "needs SHOW --out DIR (or --collect DIR)".into(),
        ));
    };
    let parts: Vec<&str> = a.speeds.split(':').collect();
    let num = |s: &str| s.trim().parse::<f64>().ok();
    let (lo, hi, step) = match parts.as_slice() {
        [l, h, s] => match (num(l), num(h), num(s)) {
            (Some(l), Some(h), Some(s)) => (l, h, s),
            _ => (f64::NAN, 0.0, 0.0),
        },
        _ => (f64::NAN, 0.0, 0.0),
    };
    let grid = show::envelope::Grid::new(a.from, lo, hi, step, a.seeds)?;
    let dirs = grid.from_deg.len();
    let slice = swarmlight::sweep::slice(a.index, a.chunk, dirs)?;
    let source = show::open::Source::read(path)?;
    let c = show::envelope::prepare(source, &a.world.flags())?;
    // Tasks of one envelope share the folder: only a whole envelope takes the lock.
    let _lock = match slice {
        None => Some(swarmlight::lock::lock_dir(out)?),
        Some(_) => None,
    };
    let threads = swarmlight::par::cores();
    let backend = a
        .backend
        .map_or(c.show.sim.backend.as_str(), |b| b.choice().name())
        .to_string();
    let quiet = a.quiet;
    let log = |line: &str| {
        if !quiet {
            eprintln!("{line}");
        }
    };
    let range = match &slice {
        Some((r, what)) => {
            println!(
                "{}: directions {}..={} of {dirs} ({what})",
                c.show.name,
                r.start,
                r.end - 1
            );
            r.clone()
        }
        None => 0..dirs,
    };
    let (mut e, info, resumed) =
        show::envelope::run(&c, &grid, range, threads, &backend, out, &log)?;
    let cells: usize = e
        .directions
        .iter()
        .map(|d| d.cells.iter().filter(|c| c.holds.is_some()).count())
        .sum();
    if resumed > 0 {
        println!(
            "{resumed} of {cells} cells read back from {}/cells (an earlier run's), {} flown now",
            out.display(),
            cells - resumed
        );
    }
    if slice.is_some() {
        print!("{}", show::envelope::markdown(&e));
        println!(
            "{cells} cells, {} flights, in {:.1} s into {}/cells (collect with: swarmlight envelope --collect {})",
            e.flights,
            start.elapsed().as_secs_f64(),
            out.display(),
            out.display()
        );
        return Ok(());
    }
    e.wall_s = start.elapsed().as_secs_f64();
    envelope_written(&e, info.picture.as_ref(), out)
}

/// Writes the envelope's files into `out`, prints it, and fails (exit code 3) when no
/// speed holds from some direction.
fn envelope_written(
    e: &show::envelope::Envelope,
    picture: Option<&show::envelope::SitePicture>,
    out: &std::path::Path,
) -> Result<()> {
    show::envelope::write(e, picture, out)?;
    print!("{}", show::envelope::markdown(e));
    println!(
        "wrote {0}/envelope.json, {0}/envelope.md and {0}/envelope.png{1}",
        out.display(),
        if picture.is_some() {
            " and site.png"
        } else {
            ""
        }
    );
    if let Some(d) = e
        .directions
        .iter()
        .find(|d| d.highest_holding_mps.is_none())
    {
        return Err(swarmlight::error::Error::Safety(format!(
            "no speed holds with the wind from {:.0}°: {}",
            d.from_deg,
            d.failed_because.as_deref().unwrap_or("")
        )));
    }
    Ok(())
}

/// `show`: plan, check, fly, certify and export a show.
fn cmd_show(a: ShowArgs) -> Result<()> {
    if !(a.export_dt.is_finite() && a.export_dt >= 0.0) {
        return Err(cli_error(
            "--export-dt",
            format!("= {}: must be a number of seconds >= 0", a.export_dt),
        ));
    }
    let start = Instant::now();
    let c = show::pipeline::check_path(&a.show, &a.world.flags())?;
    let _lock = swarmlight::lock::lock_dir(&a.out)?;
    print_checked(&a.show, &c);
    print_warnings(&a.show, &c.scenario.warnings);
    if let Some(n) = a.seeds {
        return show_seeds(&a, &c, n);
    }
    let (sh, plan, sc) = (&c.show, &c.plan, &c.scenario);
    let mut phases = c.phases.clone();
    let t0 = Instant::now();
    let mut be = open_backend(sc, a.backend, BackendChoice::Auto)?;
    let look = Look::of_show(sh, plan);
    let frames = frames_for(sc, &look, &a.out, &a.look, false)?;
    let fps = frames.as_ref().map(|f| f.look.fps);
    let mut rec = frames
        .map(|f| swarmlight::look::record::Recorder::new(f, sc, &*be, sc.duration))
        .transpose()?;
    *phases.setup_s.get_or_insert(0.0) += t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let sink = rec
        .as_mut()
        .map(|r| r as &mut dyn swarmlight::sim::FrameSink);
    let flight = c.fly(be.as_mut(), !a.quiet, sink)?;
    let written = rec.map_or(Ok(0), |r| r.finish())?;
    phases.flight_s = Some(t0.elapsed().as_secs_f64());
    let t0 = Instant::now();
    let output = &flight.output;
    print!("{}", flight.report.table());
    if let Some(w) = show::safety::filter_warning(sc, &c.report, &flight.report) {
        eprintln!("warning: {}: {w}", a.show.display());
    }
    report::write_outputs(&a.out, output)?;
    let during = show::during(plan, output.metrics.worst_error_time_s);
    println!("{}", report::summary_at(&output.metrics, Some(&during)));
    print!(
        "{}",
        show::site_fit::describe_failsafes(sh.site.as_ref(), &output.metrics, &flight.impacts)
    );
    if !flight.impacts.is_empty() {
        let json = serde_json::to_vec_pretty(&flight.impacts)
            .map_err(|e| swarmlight::Error::Backend(format!("impacts.json: {e}")))?;
        swarmlight::io::write_atomic(&a.out.join("impacts.json"), &json)?;
        println!("wrote {}/impacts.json", a.out.display());
    }
    show::write_reports(&a.out, sh, plan, &[&c.report, &flight.report])?;
    if a.skyc {
        write_skyc(&a.show, sh, plan, &c.report, &a.out)?;
    }
    if a.skybrush_csv {
        let dt = if a.export_dt > 0.0 { a.export_dt } else { 0.25 };
        let k = show::export::write_skybrush_csv(plan, &a.out.join("skybrush"), dt)?;
        println!("wrote {k} Skybrush CSVs to {}/skybrush", a.out.display());
    }
    if a.export_dt > 0.0 {
        let wind = show::export::WindAlong {
            world: &sc.world,
            dt: 1.0 / sc.control_rate,
            origin: sc.reference.frame(0.0).leader.p,
            ground_z: sc.ground_z,
        };
        let wind = sc.world.windy().then_some(&wind);
        let power = sh.drone.power.map(|power| show::export::PlanPower {
            power,
            drag_k: sh.drone.envelope.drag_k(),
        });
        let k = show::export::write_csv(
            plan,
            &a.out.join("trajectories"),
            a.export_dt,
            wind,
            power.as_ref(),
        )?;
        println!("wrote {k} trajectories to {}/trajectories", a.out.display());
    }
    if written > 0 {
        println!("wrote {written} frames to {}/frames", a.out.display());
    }
    write_video(&a.look, &a.out, fps, written)?;
    phases.export_s = Some(t0.elapsed().as_secs_f64());
    phases.total_s = start.elapsed().as_secs_f64();
    phases.write(&a.out)?;
    println!("{}", phases.line());
    c.verdict_of(Some(&flight))
}

/// `show --seeds N`: the verdict over N seeds of the world, every core busy.
fn show_seeds(a: &ShowArgs, c: &show::pipeline::Checked, n: usize) -> Result<()> {
    let threads = swarmlight::par::cores();
    let backend = a
        .backend
        .map_or(c.show.sim.backend.as_str(), |b| b.choice().name());
    let t0 = Instant::now();
    let quiet = a.quiet;
    let worlds = a.worlds.unwrap_or(0) as usize;
    let v = c.verdict(n, threads, backend, worlds, &|line| {
        if !quiet {
            eprintln!("{line}");
        }
    })?;
    show::verdict::write(&v, &a.out)?;
    show::write_reports(&a.out, &c.show, &c.plan, &[&c.report])?;
    println!("{}", v.line());
    let on = match &v.adapter {
        Some(ad) => {
            let k = show::verdict::worlds_per_swarm(worlds, n, c.show.drones);
            match k {
                1 => format!("the GPU backend ({ad}), one at a time"),
                k => format!("the GPU backend ({ad}), {k} seeds as one swarm"),
            }
        }
        None => format!("the CPU backend, {} at a time", threads.min(n)),
    };
    println!(
        "{n} seeds in {:.1} s on {on}; wrote {1}/verdict.json, {1}/verdict.md and {1}/verdict.png",
        t0.elapsed().as_secs_f64(),
        a.out.display()
    );
    c.verdict_of(None)?;
    if v.failed > 0 {
        return Err(swarmlight::error::Error::Safety(format!(
            "{} of {n} seeds fail the verdict (see {}/verdict.md)",
            v.failed,
            a.out.display()
        )));
    }
    Ok(())
}

/// `sweep`: expand, fly a slice (or all), or collect.
fn cmd_sweep(a: SweepArgs) -> Result<()> {
    if let Some(dir) = &a.collect {
        let pts = swarmlight::sweep::collect::collect(dir)?;
        print!(
            "{}",
            std::fs::read_to_string(dir.join("summary.md")).unwrap_or_default()
        );
        println!(
            "wrote {0}/summary.csv, {0}/summary.md and {0}/summary.png ({1} points)",
            dir.display(),
            pts.len()
        );
        return Ok(());
    }
    let (Some(file), Some(out)) = (&a.sweep, &a.out) else {
        return Err(cli_error(
            "sweep",
            "needs SWEEP.toml --out DIR (or --collect DIR)".into(),
        ));
    };
    let start = Instant::now();
    let mut sw = swarmlight::sweep::Sweep::from_file(file)?;
    if let Some(b) = a.backend {
        sw.with_backend(b.choice().name())?;
    }
    sw.write_manifest(out)?;
    let runs = sw.runs();
    let (range, threads) = match swarmlight::sweep::slice(a.index, a.chunk, runs)? {
        Some((r, what)) => {
            println!(
                "{}: runs {}..={} of {runs} ({what})",
                sw.name,
                r.start,
                r.end - 1
            );
            (r, a.jobs.unwrap_or(1))
        }
        None => {
            let cores = swarmlight::par::cores();
            println!(
                "{}: {runs} runs, {} at a time",
                sw.name,
                a.jobs.unwrap_or(cores)
            );
            (0..runs, a.jobs.unwrap_or(cores))
        }
    };
    let rep = swarmlight::sweep::run::run_slice(&sw, out, range, threads, &|l| println!("{l}"))?;
    println!(
        "ran {}, skipped {} already done, {} failed in {:.1} s; wrote {}/manifest.jsonl and runs/ (collect with: swarmlight sweep --collect {})",
        rep.ran,
        rep.skipped,
        rep.failed.len(),
        start.elapsed().as_secs_f64(),
        out.display(),
        out.display()
    );
    if let Some((i, why)) = rep.failed.first() {
        return Err(Error::Backend(format!(
            "{} run(s) failed, the first ({i}): {why}",
            rep.failed.len()
        )));
    }
    Ok(())
}

/// `compare`: PH vs consensus vs DMPC.
fn cmd_compare(a: CompareArgs) -> Result<()> {
    let mut opts = if a.quick {
        swarmlight::compare::Options::quick()
    } else {
        swarmlight::compare::Options::full()
    };
    if let Some(s) = a.seeds {
        if s.is_empty() || s.contains(&opts.tuning_seed) {
            return Err(cli_error(
                "--seeds",
                format!(
                    "= {s:?}: give one or more seeds other than the tuning seed {}",
                    opts.tuning_seed
                ),
            ));
        }
        opts.seeds = s;
    }
    if let Some(n) = a.sizes {
        if n.is_empty() || n.iter().any(|&k| !(2..=100_000).contains(&k)) {
            return Err(cli_error(
                "--sizes",
                format!("= {n:?}: give swarm sizes from 2 to 100000"),
            ));
        }
        opts.scaling_sizes = n;
    }
    let _lock = swarmlight::lock::lock_dir(&a.out)?;
    let cmp = swarmlight::compare::compare(&opts, &a.out, &mut |line| eprintln!("{line}"))?;
    println!(
        "wrote {0}/comparison.md, {0}/comparison.json, {0}/error.png, {0}/vc.png in {1:.0} s",
        a.out.display(),
        cmp.wall_s
    );
    Ok(())
}

fn print_adapter() {
    match swarmlight::gpu::probe() {
        Some(a) => println!("GPU adapter: {a}"),
        None => println!("GPU adapter: none"),
    }
}

fn write_rows(json: Option<&std::path::Path>, rows: &[bench::BenchRow]) -> Result<()> {
    if let Some(p) = json {
        swarmlight::io::write_atomic(p, serde_json::to_string_pretty(rows)?.as_bytes())?;
    }
    Ok(())
}

/// `bench --export`: plans `path` and times writing its trajectories `reps` times.
fn bench_export(path: &std::path::Path, dt: f64, reps: usize) -> Result<()> {
    let sh = show::file::Show::from_file(path)?;
    let t0 = Instant::now();
    let plan = show::plan::plan(&sh)?;
    println!(
        "{}: {} drones, {:.1} s of show, planned in {:.2} s; export every {dt} s",
        sh.name,
        plan.n,
        plan.duration_s,
        t0.elapsed().as_secs_f64()
    );
    let dir = std::env::temp_dir().join(format!("swarmlight-bench-export-{}", std::process::id()));
    let mut secs = Vec::new();
    let mut bytes = 0u64;
    for _ in 0..reps.max(1) {
        let t0 = Instant::now();
        show::export::write_csv(&plan, &dir, dt, None, None)?;
        secs.push(t0.elapsed().as_secs_f64());
        bytes = std::fs::read_dir(&dir)
            .map_err(|e| swarmlight::Error::io(&dir, e))?
            .filter_map(|e| e.ok()?.metadata().ok())
            .map(|m| m.len())
            .sum();
    }
    let _ = std::fs::remove_dir_all(&dir);
    secs.sort_by(f64::total_cmp);
    println!(
        "| files | MB | seconds (median of {}) | all |\n|---:|---:|---:|---|\n| {} | {:.1} | {:.3} | {:?} |",
        secs.len(),
        plan.n,
        bytes as f64 / 1e6,
        secs[secs.len() / 2],
        secs.iter().map(|x| (x * 1000.0).round() / 1000.0).collect::<Vec<_>>()
    );
    Ok(())
}

/// `bench`: step rates of the backends (or the renderer, the assignment, the filter).
fn cmd_bench(a: BenchArgs) -> Result<()> {
    if let Some(path) = &a.export {
        return bench_export(path, a.export_dt, a.reps);
    }
    if a.assign {
        println!("exact assignment, takeoff grid (4.5 m) -> sphere 100 m up, squared distances");
        println!("| drones | seconds | pricing rounds | candidate pairs | sum d² (m²) |\n|---:|---:|---:|---:|---:|");
        for r in bench::assign(&a.drones) {
            println!(
                "| {} | {:.3} | {} | {} | {:.6e} |",
                r.drones, r.seconds, r.rounds, r.pairs, r.cost_m2
            );
        }
        return Ok(());
    }
    if a.stages {
        return bench_stages(&a);
    }
    if a.sample {
        print_adapter();
        println!("| drones | host ms | gpu ms | closest (host) m | closest (gpu) m |\n|---:|---:|---:|---:|---:|");
        for r in bench::sample(&a.drones, a.reps)? {
            println!(
                "| {} | {:.3} | {:.3} | {:.6} | {:.6} |",
                r.drones, r.host_ms, r.gpu_ms, r.closest_m[0], r.closest_m[1]
            );
        }
        return Ok(());
    }
    if a.kernels {
        print_adapter();
        println!("| drones | kernel | dispatches | device s | µs per step | share |\n|---:|---|---:|---:|---:|---:|");
        for &n in &a.drones {
            let steps = ((a.work / n as f64).ceil() as usize).max(a.min_steps);
            // Each step's kernels, then its sum.
            for g in bench::kernels(n, steps, a.filter)? {
                let total: f64 = g.times.iter().map(|t| t.seconds).sum();
                for t in &g.times {
                    println!(
                        "| {n} | {} | {} | {:.4} | {:.1} | {:.1} % |",
                        t.kernel,
                        t.dispatches,
                        t.seconds,
                        t.seconds / steps as f64 * 1e6,
                        100.0 * t.seconds / total.max(1e-300)
                    );
                }
                println!(
                    "| {n} | **{} step** ({steps} steps) | | {total:.4} | {:.1} | 100 % |",
                    g.step,
                    total / steps as f64 * 1e6
                );
                println!(
                    "({} at {n}: wall of the timed steps {:.1} µs/step; a pass per dispatch)",
                    g.step,
                    g.wall / steps as f64 * 1e6
                );
            }
        }
        return Ok(());
    }
    if a.render {
        let n = a.drones.first().copied().unwrap_or(10_000);
        let (w, h) = parse_size(&a.size)?;
        print_adapter();
        let (alone, png) = bench::render(n, w, h, a.frames.max(1))?;
        println!("| drones | size | frames | render fps | render + PNG fps |\n|---:|---|---:|---:|---:|\n| {n} | {w}x{h} | {} | {alone:.2} | {png:.2} |", a.frames);
        return Ok(());
    }
    let world_text = match (&a.world_toml, a.world) {
        (Some(p), _) => Some(std::fs::read_to_string(p).map_err(|e| Error::io(p, e))?),
        (None, true) => Some(bench::BENCH_WORLD.to_string()),
        (None, false) => None,
    };
    println!(
        "fixed-wing PH step, hexagonal lattice, 6-nearest graph; {} CPU threads",
        swarmlight::par::cores()
    );
    if a.backend
        .iter()
        .any(|b| matches!(b, BackendArg::Gpu | BackendArg::Auto))
    {
        print_adapter();
    }
    let choices: Vec<BackendChoice> = a.backend.iter().map(|b| b.choice()).collect();
    let rows = if a.filter {
        println!("(the rows below: the multirotor show step, 5 m hexagonal lattice, without and with the CBF filter)");
        bench::run_filter(
            &choices,
            &a.drones,
            a.work,
            a.min_steps,
            a.reps.max(1),
            a.downwash,
        )?
    } else {
        bench::run(
            &choices,
            &a.drones,
            a.work,
            a.min_steps,
            a.reps.max(1),
            world_text.as_deref(),
        )?
    };
    print!("{}", bench::table(&rows));
    write_rows(a.json.as_deref(), &rows)
}

/// `bench --stages`: the serial CPU step's time per stage, in ns per drone-step.
fn bench_stages(a: &BenchArgs) -> Result<()> {
    println!("| drones | step | stage | ns per drone-step | share |\n|---:|---|---|---:|---:|");
    for &n in &a.drones {
        let steps = ((a.work / n as f64).ceil() as usize).max(a.min_steps);
        for g in bench::stages(n, steps, a.reps)? {
            let per = |s: f64| s / (g.steps * g.drones) as f64 * 1e9;
            for (stage, s) in &g.times {
                println!(
                    "| {n} | {} | {} | {:.1} | {:.1} % |",
                    g.step,
                    stage.name(),
                    per(*s),
                    100.0 * s / g.wall.max(1e-300)
                );
            }
            let between = g.wall - g.times.iter().map(|t| t.1).sum::<f64>();
            println!(
                "| {n} | {} | between the stages | {:.1} | {:.1} % |",
                g.step,
                per(between),
                100.0 * between / g.wall.max(1e-300)
            );
            println!(
                "| {n} | **{}** ({} steps, {:.1} µs/step) | **step** | **{:.1}** | 100 % |",
                g.step,
                g.steps,
                g.wall / g.steps as f64 * 1e6,
                per(g.wall)
            );
            println!(
                "| {n} | {} | sample ({:.3} ms each; a sample every 5 steps, the default telemetry_every) | {:.1} | |",
                g.step,
                g.sample * 1e3,
                g.sample / (5 * g.drones) as f64 * 1e9
            );
        }
    }
    Ok(())
}
