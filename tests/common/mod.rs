//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use swarmlight::sim::{run, RunOptions, RunOutput, Scenario};

/// Path of a shipped asset.
pub fn asset(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets")
        .join(rel)
}

/// Loads a shipped scenario.
pub fn scenario(name: &str) -> Scenario {
    Scenario::from_file(asset(&format!("scenarios/{name}.toml")))
        .expect("shipped scenario is valid")
}

/// Parses scenario text (as if from `test.toml`).
pub fn parse(text: &str) -> swarmlight::Result<Scenario> {
    Scenario::from_toml(text, Path::new("test.toml"))
}

/// Flies a scenario on the CPU backend.
pub fn fly(sc: &Scenario, parallel: bool) -> RunOutput {
    let mut be = sc.cpu_backend(Some(parallel));
    run(sc, be.as_mut(), &RunOptions::default()).expect("run succeeds")
}

/// A multirotor lattice scenario of `n` drones (the 1k scaling case).
pub fn multirotor_lattice(n: usize, duration: f64) -> String {
    format!(
        r#"
[sim]
duration_s = {duration}
seed = 5
telemetry_every = 10
[vehicle]
kind = "multirotor"
[controller]
kind = "ph"
k1 = 0.4
r = 1.5
r_z = 1.5
[graph]
kind = "k_nearest"
k = 6
[leader]
kind = "line"
start = [0.0, 0.0, 60.0]
velocity = [2.0, 1.0, 0.0]
[formation]
kind = "hex_lattice"
count = {n}
spacing_m = 3.0
[initial]
position_error_m = 1.0
altitude_error_m = 0.5
"#
    )
}

/// Multirotors each on their own (no edges) at `offsets` (m) around a leader at 30 m moving at
/// `velocity` (m/s), in `wind` (m/s), for `duration` s, with `vehicle` keys added to their
/// `[vehicle]`, starting on their references.
#[allow(dead_code)]
pub fn offsets_scenario(
    vehicle: &str,
    offsets: &[[f64; 3]],
    velocity: [f64; 3],
    wind: [f64; 3],
    duration: f64,
) -> Scenario {
    let v3 = |v: [f64; 3]| format!("[{:?}, {:?}, {:?}]", v[0], v[1], v[2]);
    let offs: Vec<String> = offsets.iter().map(|&o| v3(o)).collect();
    let text = format!(
        r#"
name = "offsets"
[sim]
duration_s = {duration:?}
seed = 1
[vehicle]
kind = "multirotor"
{vehicle}
[controller]
kind = "ph"
k1 = 0.4
r = 1.5
r_z = 1.5
[graph]
kind = "edges"
edges = []
[leader]
kind = "line"
start = [0.0, 0.0, 30.0]
velocity = {}
[formation]
kind = "offsets"
offsets = [{}]
[initial]
position_error_m = 0.0
altitude_error_m = 0.0
[wind]
mean_mps = {}
"#,
        v3(velocity),
        offs.join(", "),
        v3(wind),
    );
    parse(&text).unwrap()
}

/// The GPU, or `None` with a visible skip message; a failure when `SWARMLIGHT_REQUIRE_GPU`
/// is set (CI sets it, so GPU tests never skip silently there).
pub fn gpu(test: &str) -> Option<swarmlight::gpu::GpuContext> {
    match swarmlight::gpu::GpuContext::new() {
        Ok(Some(ctx)) => Some(ctx),
        Ok(None) if swarmlight::gpu::gpu_required() => {
            panic!("{test}: SWARMLIGHT_REQUIRE_GPU is set but no GPU adapter exists")
        }
        Ok(None) => {
            eprintln!("SKIPPED {test}: no GPU adapter (set SWARMLIGHT_REQUIRE_GPU=1 to make this a failure)");
            None
        }
        Err(e) => panic!("{test}: the GPU adapter exists but cannot be opened: {e}"),
    }
}

/// Runs the `swarmlight` binary with `args` and asserts it succeeded (printing its stderr).
#[allow(dead_code)]
pub fn cli_ok<I, S>(args: I) -> std::process::Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlight"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Asserts a show command gave its verdict: exit 0 (every limit holds) or 3 (one breaks),
/// not an error (printing its stdout and stderr).
#[allow(dead_code)]
pub fn assert_verdict(o: &std::process::Output) {
    assert!(
        matches!(o.status.code(), Some(0) | Some(3)),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Runs `swarmlight sweep ARGS` with `env` set and the schedulers' index variables unset:
/// (stdout, stderr, exit code).
#[allow(dead_code)]
pub fn sweep(args: &[&str], env: &[(&str, &str)]) -> (String, String, Option<i32>) {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlight"));
    c.arg("sweep").args(args);
    c.env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX");
    for (k, v) in env {
        c.env(k, v);
    }
    let o = c.output().unwrap();
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        o.status.code(),
    )
}

/// A JSON file's value.
#[allow(dead_code)]
pub fn json(path: impl AsRef<std::path::Path>) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// The 1-based line of the first line of `text` containing `needle`.
pub fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

/// Asserts that `r` is an `Invalid` error on `key`, at the line of `text` holding `needle`,
/// whose message contains `says`.
pub fn assert_invalid_at<T>(
    r: swarmlight::Result<T>,
    text: &str,
    key: &str,
    needle: &str,
    says: &str,
) {
    match r {
        Err(swarmlight::Error::Invalid {
            key: k,
            line,
            message,
            ..
        }) => {
            assert_eq!(k, key, "{message}");
            assert_eq!(
                line,
                Some(line_of(text, needle)),
                "line of {key}: {message}"
            );
            assert!(message.contains(says), "{key}: {message:?} lacks {says:?}");
        }
        Err(e) => panic!("{key}: wrong error kind: {e}"),
        Ok(_) => panic!("{key}: accepted"),
    }
}

/// Advances `cpu` and `gpu` by `steps` control steps in chunks of `chunk`: both backends'
/// step records, and the largest distance between their drones at the chunk ends, m.
pub fn lockstep(
    cpu: &mut dyn swarmlight::sim::Backend,
    gpu: &mut dyn swarmlight::sim::Backend,
    steps: usize,
    chunk: usize,
) -> (
    Vec<swarmlight::sim::StepRecord>,
    Vec<swarmlight::sim::StepRecord>,
    f64,
) {
    let (mut rc, mut rg) = (Vec::new(), Vec::new());
    let mut worst: f64 = 0.0;
    for done in (0..steps).step_by(chunk) {
        let k = chunk.min(steps - done);
        cpu.advance(k, &mut rc).unwrap();
        gpu.advance(k, &mut rg).unwrap();
        let (a, b) = (cpu.positions().unwrap(), gpu.positions().unwrap());
        for (x, y) in a.iter().zip(&b) {
            worst = worst.max(x.distance(*y));
        }
    }
    (rc, rg, worst)
}

/// Bright connected regions (8-neighbour) of an RGB(A) image: lights, not sky or ground.
/// Returns each blob's centre in pixels.
#[allow(dead_code)]
pub fn blobs(img: &image::RgbImage, threshold: u8) -> Vec<(f64, f64)> {
    let (w, h) = img.dimensions();
    let bright = |x: u32, y: u32| img.get_pixel(x, y).0.iter().any(|&c| c > threshold);
    let mut seen = vec![false; (w * h) as usize];
    let mut out = Vec::new();
    for y in 0..h {
        for x in 0..w {
            if seen[(y * w + x) as usize] || !bright(x, y) {
                continue;
            }
            let (mut sx, mut sy, mut k) = (0.0, 0.0, 0.0);
            let mut stack = vec![(x, y)];
            seen[(y * w + x) as usize] = true;
            while let Some((px, py)) = stack.pop() {
                (sx, sy, k) = (sx + px as f64, sy + py as f64, k + 1.0);
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let (nx, ny) = (px as i64 + dx, py as i64 + dy);
                        if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                            continue;
                        }
                        let (nx, ny) = (nx as u32, ny as u32);
                        if !seen[(ny * w + nx) as usize] && bright(nx, ny) {
                            seen[(ny * w + nx) as usize] = true;
                            stack.push((nx, ny));
                        }
                    }
                }
            }
            out.push((sx / k, sy / k));
        }
    }
    out
}
