//! The `swarmlight` command line: `run` a scenario, `check` one, `bench` the backends.

use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;
use swarmlight::render::Lights;
use swarmlight::sim::record::FrameOptions;
use swarmlight::sim::{run, BackendChoice, RunOptions, Scenario};
use swarmlight::{bench, report, Error};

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
    /// GPU when an adapter exists, else the CPU.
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
}

#[derive(Subcommand)]
enum Cmd {
    /// Fly a scenario; write DIR/metrics.json and DIR/telemetry.csv.
    Run {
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
    },
    /// Validate a scenario and print what it holds, without flying it.
    Check {
        /// Scenario file (TOML).
        scenario: PathBuf,
    },
    /// Print the GPU adapter wgpu finds (or that there is none).
    Adapters,
    /// Plan a show file and check the plan against the safety limits; exit code 3 when a
    /// limit is broken. With --out, writes DIR/plan.json and DIR/safety.json.
    Validate {
        /// Show file (TOML), e.g. assets/shows/demo_100.toml.
        show: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Plan, validate, fly and (with --frames) render a show; writes DIR/plan.json,
    /// safety.json (plan and flight), metrics.json, telemetry.csv, trajectories/*.csv and
    /// frames; exit code 3 when the plan or the flight breaks a limit.
    Show {
        /// Show file (TOML).
        show: PathBuf,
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
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// The seed's comparison: PH vs consensus (CB) vs distributed MPC on the straight-line
    /// hexagon, over several seeds, seed and tuned gains, cost growth with N; writes
    /// DIR/comparison.md, DIR/comparison.json, DIR/error.png, DIR/vc.png.
    Compare {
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
    },
    /// Drone-steps per second of the backends on the fixed-wing PH step.
    Bench {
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
        /// Instead, time the exact show assignment (takeoff grid → sphere) at --drones.
        #[arg(long)]
        assign: bool,
        /// Instead, the multirotor show step without and with the CBF safety filter (rows
        /// BACKEND and BACKEND+cbf).
        #[arg(long)]
        filter: bool,
    },
}

fn main() -> ExitCode {
    match real_main() {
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

fn cli_error(flag: &str, message: String) -> Error {
    Error::Invalid {
        path: flag.into(),
        line: None,
        key: flag.trim_start_matches('-').into(),
        message,
    }
}

/// Frame options when the command line asks for frames (any of its frame flags), else None.
fn frames_for(
    sc: &Scenario,
    out: &std::path::Path,
    look: &FrameArgs,
    color_by_error: bool,
) -> swarmlight::Result<Option<FrameOptions>> {
    if !(look.frames || look.fps.is_some() || look.size.is_some() || color_by_error) {
        return Ok(None);
    }
    frame_options(sc, out, look.fps, look.size.as_deref(), color_by_error).map(Some)
}

/// Frame options from the scenario, overridden by the command line.
/// `--size WIDTHxHEIGHT` (each 1..16384 px), for frames and the renderer benchmark alike.
fn parse_size(s: &str) -> swarmlight::Result<(u32, u32)> {
    s.split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?)))
        .filter(|(w, h)| (1..=16384).contains(w) && (1..=16384).contains(h))
        .ok_or_else(|| {
            cli_error(
                "--size",
                format!("= {s:?}: must be WIDTHxHEIGHT, each 1..16384 px, e.g. 1920x1080"),
            )
        })
}

fn frame_options(
    sc: &Scenario,
    out: &std::path::Path,
    fps: Option<f64>,
    size: Option<&str>,
    color_by_error: bool,
) -> swarmlight::Result<FrameOptions> {
    let mut settings = sc.render.clone();
    if let Some(s) = size {
        let (w, h) = parse_size(s)?;
        settings.width = w;
        settings.height = h;
    }
    let fps = fps.unwrap_or(sc.fps);
    if !(fps.is_finite() && fps > 0.0 && fps <= 1000.0) {
        return Err(cli_error(
            "--fps",
            format!("= {fps}: must be a number of frames per second in (0, 1000]"),
        ));
    }
    let lights = if color_by_error {
        match sc.lights {
            Lights::Error { .. } => sc.lights.clone(),
            _ => Lights::Error {
                max_m: sc
                    .initial
                    .iter()
                    .map(|d| d.position.length())
                    .fold(0.0, f64::max)
                    .max(1.0),
            },
        }
    } else {
        sc.lights.clone()
    };
    Ok(FrameOptions {
        dir: out.to_path_buf(),
        fps,
        settings,
        camera: sc.camera,
        lights,
        gif: true,
    })
}

/// The backend the command line (else the file, else `default`) asks for, with the `auto`
/// fallback notice and the adapter printed.
fn open_backend(
    sc: &Scenario,
    arg: Option<BackendArg>,
    default: BackendChoice,
) -> swarmlight::Result<Box<dyn swarmlight::sim::Backend>> {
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

/// `Error::Safety` naming every broken limit of the reports, or Ok.
fn safety_verdict(reports: &[&swarmlight::show::safety::Report]) -> swarmlight::Result<()> {
    let broken: Vec<String> = reports
        .iter()
        .flat_map(|r| {
            r.items.iter().filter(|i| !i.ok).map(move |i| {
                format!(
                    "{} {}: {:.3} (limit {}) by drone(s) {:?} at t = {:.2} s",
                    r.source, i.name, i.worst, i.limit, i.drones, i.time_s
                )
            })
        })
        .collect();
    if broken.is_empty() {
        Ok(())
    } else {
        Err(Error::Safety(broken.join("; ")))
    }
}

fn real_main() -> swarmlight::Result<()> {
    use swarmlight::show;
    match Cli::parse().cmd {
        Cmd::Validate { show: path, out } => {
            let start = Instant::now();
            let sh = show::file::Show::from_file(&path)?;
            let plan = show::plan::plan(&sh)?;
            // The world sections depend on the plan's duration: check them too.
            let sc = show::fly::scenario(&sh, &plan)?;
            for w in &sc.warnings {
                eprintln!("warning: {}: {w}", path.display());
            }
            if !sc.world.is_calm() || sh.ki > 0.0 {
                println!("world: {}", sc.world.summary());
            }
            let t0 = Instant::now();
            let rep = show::safety::check_plan(&plan, &sh.limits);
            let mut phases = show::phases::Phases::of_plan(&plan, t0.elapsed().as_secs_f64());
            print!("{}", show::describe(&plan));
            print!("{}", rep.table());
            if let Some(dir) = out {
                show::write_reports(&dir, &sh, &plan, &[&rep])?;
                phases.total_s = start.elapsed().as_secs_f64();
                phases.write(&dir)?;
                println!(
                    "wrote {0}/plan.json, {0}/safety.json and {0}/phases.json",
                    dir.display()
                );
            }
            phases.total_s = start.elapsed().as_secs_f64();
            println!("{}", phases.line());
            safety_verdict(&[&rep])
        }
        Cmd::Show {
            show: path,
            out,
            backend,
            look,
            export_dt,
            quiet,
        } => {
            if !(export_dt.is_finite() && export_dt >= 0.0) {
                return Err(cli_error(
                    "--export-dt",
                    format!("= {export_dt}: must be a number of seconds >= 0"),
                ));
            }
            let start = Instant::now();
            let sh = show::file::Show::from_file(&path)?;
            let plan = show::plan::plan(&sh)?;
            let t0 = Instant::now();
            let plan_rep = show::safety::check_plan(&plan, &sh.limits);
            let mut phases = show::phases::Phases::of_plan(&plan, t0.elapsed().as_secs_f64());
            print!("{}", show::describe(&plan));
            print!("{}", plan_rep.table());
            let t0 = Instant::now();
            let sc = show::fly::scenario(&sh, &plan)?;
            for w in &sc.warnings {
                eprintln!("warning: {}: {w}", path.display());
            }
            let mut be = open_backend(&sc, backend, BackendChoice::Auto)?;
            let frames = frames_for(&sc, &out, &look, false)?;
            let mut monitor = show::safety::FlightMonitor::new(sh.limits);
            phases.setup_s = Some(t0.elapsed().as_secs_f64());
            let t0 = Instant::now();
            let output = swarmlight::sim::run_monitored(
                &sc,
                be.as_mut(),
                &RunOptions {
                    duration: None,
                    progress: !quiet,
                    frames,
                    kinematics: true,
                },
                &mut |s| monitor.sample(s),
            )?;
            phases.flight_s = Some(t0.elapsed().as_secs_f64());
            let t0 = Instant::now();
            let flight_rep = monitor.report();
            print!("{}", flight_rep.table());
            let (planned, flown) = (&plan_rep.items[0], &flight_rep.items[0]);
            if sc.filter.is_some() && !flown.ok && planned.ok {
                eprintln!(
                    "warning: {}: the plan keeps {:.3} m but the flight with the safety filter came to {:.3} m: the filter pushed drones together (README, \"The filter against the plan\"); fly it with [safety] filter = \"none\" to compare",
                    path.display(),
                    planned.worst,
                    flown.worst
                );
            }
            report::write_outputs(&out, &output)?;
            println!("{}", report::summary(&output.metrics));
            show::write_reports(&out, &sh, &plan, &[&plan_rep, &flight_rep])?;
            if export_dt > 0.0 {
                let k = show::export::write_csv(&plan, &out.join("trajectories"), export_dt)?;
                println!("wrote {k} trajectories to {}/trajectories", out.display());
            }
            if output.frames > 0 {
                println!("wrote {} frames to {}/frames", output.frames, out.display());
            }
            phases.export_s = Some(t0.elapsed().as_secs_f64());
            phases.total_s = start.elapsed().as_secs_f64();
            phases.write(&out)?;
            println!("{}", phases.line());
            safety_verdict(&[&plan_rep, &flight_rep])
        }
        Cmd::Compare {
            out,
            seeds,
            sizes,
            quick,
        } => {
            let mut opts = if quick {
                swarmlight::compare::Options::quick()
            } else {
                swarmlight::compare::Options::full()
            };
            if let Some(s) = seeds {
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
            if let Some(n) = sizes {
                if n.is_empty() || n.iter().any(|&k| !(2..=100_000).contains(&k)) {
                    return Err(cli_error(
                        "--sizes",
                        format!("= {n:?}: give swarm sizes from 2 to 100000"),
                    ));
                }
                opts.scaling_sizes = n;
            }
            let cmp = swarmlight::compare::compare(&opts, &out, &mut |line| eprintln!("{line}"))?;
            println!(
                "wrote {0}/comparison.md, {0}/comparison.json, {0}/error.png, {0}/vc.png in {1:.0} s",
                out.display(),
                cmp.wall_s
            );
            Ok(())
        }
        Cmd::Run {
            scenario,
            out,
            backend,
            duration,
            quiet,
            look,
            color_by_error,
        } => {
            if let Some(d) = duration {
                if !(d.is_finite() && d > 0.0) {
                    return Err(Error::Invalid {
                        path: "--duration".into(),
                        line: None,
                        key: "duration".into(),
                        message: format!("= {d}: must be a finite number of seconds > 0"),
                    });
                }
            }
            let sc = Scenario::from_file(&scenario)?;
            for w in &sc.warnings {
                eprintln!("warning: {}: {w}", scenario.display());
            }
            let mut be = open_backend(&sc, backend, BackendChoice::Cpu)?;
            let frames = frames_for(&sc, &out, &look, color_by_error)?;
            let output = run(
                &sc,
                be.as_mut(),
                &RunOptions {
                    duration,
                    progress: !quiet,
                    frames,
                    kinematics: false,
                },
            )?;
            report::write_outputs(&out, &output)?;
            println!("{}", report::summary(&output.metrics));
            if output.frames > 0 {
                println!(
                    "wrote {} frames to {} and {}",
                    output.frames,
                    out.join("frames").display(),
                    out.join("preview.gif").display()
                );
            }
            println!(
                "wrote {} and {}",
                out.join("metrics.json").display(),
                out.join("telemetry.csv").display()
            );
            Ok(())
        }
        Cmd::Check { scenario } => {
            let sc = Scenario::from_file(&scenario)?;
            for w in &sc.warnings {
                eprintln!("warning: {}: {w}", scenario.display());
            }
            println!(
                "{}: {} {} drones, controller {}, {} s at {} Hz, graph {} edges / {} component(s), lambda2 {}",
                sc.name,
                sc.drones(),
                sc.vehicle.name(),
                sc.law.name(),
                sc.duration,
                sc.control_rate,
                sc.graph.edges(),
                sc.components,
                sc.lambda2.map_or("not computed".into(), |l| format!("{l:.4e}"))
            );
            let ki = if sc.gains.ki > 0.0 {
                format!("; integral action ki = {}", sc.gains.ki)
            } else {
                String::new()
            };
            println!("world: {}{ki}", sc.world.summary());
            Ok(())
        }
        Cmd::Adapters => {
            match swarmlight::gpu::probe() {
                Some(a) => println!("{a}"),
                None => println!(
                    "no GPU adapter found (on Debian: apt-get install mesa-vulkan-drivers)"
                ),
            }
            Ok(())
        }
        Cmd::Bench {
            backend,
            drones,
            work,
            reps,
            min_steps,
            json,
            world,
            world_toml,
            render,
            size,
            frames,
            assign,
            filter,
        } => {
            if assign {
                println!(
                    "exact assignment, takeoff grid (4.5 m) -> sphere 100 m up, squared distances"
                );
                println!("| drones | seconds | pricing rounds | candidate pairs | sum d² (m²) |\n|---:|---:|---:|---:|---:|");
                for r in bench::assign(&drones) {
                    println!(
                        "| {} | {:.3} | {} | {} | {:.6e} |",
                        r.drones, r.seconds, r.rounds, r.pairs, r.cost_m2
                    );
                }
                return Ok(());
            }
            if render {
                let n = drones.first().copied().unwrap_or(10_000);
                let (w, h) = parse_size(&size)?;
                match swarmlight::gpu::probe() {
                    Some(a) => println!("GPU adapter: {a}"),
                    None => println!("GPU adapter: none"),
                }
                let (alone, png) = bench::render(n, w, h, frames.max(1))?;
                println!("| drones | size | frames | render fps | render + PNG fps |\n|---:|---|---:|---:|---:|\n| {n} | {w}x{h} | {frames} | {alone:.2} | {png:.2} |");
                return Ok(());
            }
            let world_text = match (&world_toml, world) {
                (Some(p), _) => {
                    Some(std::fs::read_to_string(p).map_err(|e| swarmlight::Error::io(p, e))?)
                }
                (None, true) => Some(bench::BENCH_WORLD.to_string()),
                (None, false) => None,
            };
            println!(
                "fixed-wing PH step, hexagonal lattice, 6-nearest graph; {} CPU threads",
                std::thread::available_parallelism().map_or(1, |n| n.get())
            );
            if backend
                .iter()
                .any(|b| matches!(b, BackendArg::Gpu | BackendArg::Auto))
            {
                match swarmlight::gpu::probe() {
                    Some(a) => println!("GPU adapter: {a}"),
                    None => println!("GPU adapter: none"),
                }
            }
            let choices: Vec<BackendChoice> = backend.iter().map(|b| b.choice()).collect();
            if filter {
                println!("(the rows below: the multirotor show step, 5 m hexagonal lattice, without and with the CBF filter)");
                let rows = bench::run_filter(&choices, &drones, work, min_steps, reps.max(1))?;
                print!("{}", bench::table(&rows));
                if let Some(p) = json {
                    swarmlight::io::write_atomic(
                        &p,
                        serde_json::to_string_pretty(&rows)?.as_bytes(),
                    )?;
                }
                return Ok(());
            }
            let rows = bench::run(
                &choices,
                &drones,
                work,
                min_steps,
                reps.max(1),
                world_text.as_deref(),
            )?;
            print!("{}", bench::table(&rows));
            if let Some(p) = json {
                swarmlight::io::write_atomic(&p, serde_json::to_string_pretty(&rows)?.as_bytes())?;
            }
            Ok(())
        }
    }
}
