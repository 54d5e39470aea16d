//! The `swarmlight` command line: `run` a scenario, `check` one, `bench` the backends.

use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;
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
    },
    /// Validate a scenario and print what it holds, without flying it.
    Check {
        /// Scenario file (TOML).
        scenario: PathBuf,
    },
    /// Print the GPU adapter wgpu finds (or that there is none).
    Adapters,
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
    },
}

fn main() -> ExitCode {
    match real_main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            match e {
                Error::Parse { .. } | Error::Invalid { .. } | Error::Graph(_) => ExitCode::from(2),
                _ => ExitCode::FAILURE,
            }
        }
    }
}

fn real_main() -> swarmlight::Result<()> {
    match Cli::parse().cmd {
        Cmd::Run {
            scenario,
            out,
            backend,
            duration,
            quiet,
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
            let choice = match backend {
                Some(b) => b.choice(),
                None => BackendChoice::parse(&sc.backend).unwrap_or(BackendChoice::Cpu),
            };
            let (mut be, notice) = sc.backend(choice)?;
            if let Some(n) = notice {
                eprintln!("notice: {n}");
            }
            if let Some(a) = be.adapter() {
                eprintln!("adapter: {a}");
            }
            let output = run(
                &sc,
                be.as_mut(),
                &RunOptions {
                    duration,
                    progress: !quiet,
                },
            )?;
            report::write_outputs(&out, &output)?;
            println!("{}", report::summary(&output.metrics));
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
        } => {
            println!(
                "fixed-wing PH step, hexagonal lattice, 6-nearest graph; {} CPU threads",
                rayon::current_num_threads()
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
            let rows = bench::run(&choices, &drones, work, min_steps, reps.max(1))?;
            print!("{}", bench::table(&rows));
            if let Some(p) = json {
                swarmlight::io::write_atomic(&p, serde_json::to_string_pretty(&rows)?.as_bytes())?;
            }
            Ok(())
        }
    }
}
