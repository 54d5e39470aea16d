//! The sweep through a real scheduler: the shipped `assets/deploy/slurm/sweep.sbatch` as a
//! job array on a single-node Slurm (`assets/scripts/slurm-single-node.sh`, which `.ci/run`
//! starts), collected, equals the same sweep run locally. Skips with a message when no
//! Slurm answers, and fails then when `SWARMLIGHT_REQUIRE_SLURM` is set.

mod common;
use common::asset;
use std::process::Command;
use std::time::Instant;

fn slurm_up() -> bool {
    Command::new("sinfo")
        .args(["-h", "-o", "%T"])
        .output()
        .is_ok_and(|o| o.status.success() && String::from_utf8_lossy(&o.stdout).contains("idle"))
}

/// Submits the shipped `assets/deploy/slurm/{what}.sbatch` as array tasks 0..=2 from `dir`
/// with `export` (VAR=value,...) and waits for them: `--wait` returns when every task has
/// ended (its status is the tasks'); `--time=5` has Slurm end a hung task after 5 min.
/// Returns the job id and each task's log; fails when a task failed.
fn submit(dir: &std::path::Path, what: &str, export: &str) -> (String, Vec<String>) {
    let o = Command::new("sbatch")
        .args([
            "--parsable",
            "--wait",
            "--time=5",
            "--array=0-2",
            "--cpus-per-task=1",
            "--mem=1G",
        ])
        .arg(format!("--chdir={}", dir.display()))
        .arg(format!("--export=ALL,{export}"))
        .arg(asset(&format!("deploy/slurm/{what}.sbatch")))
        .output()
        .unwrap();
    let job = String::from_utf8_lossy(&o.stdout).trim().to_string();
    let logs: Vec<String> = (0..3)
        .map(|k| {
            std::fs::read_to_string(dir.join(format!("swarmlight-{what}-{job}_{k}.out")))
                .unwrap_or_default()
        })
        .collect();
    assert!(
        o.status.success(),
        "sbatch job {job}: {} {logs:?}",
        String::from_utf8_lossy(&o.stderr)
    );
    (job, logs)
}

/// Whether the test of `what` skips: no Slurm answers (a failure instead when
/// `SWARMLIGHT_REQUIRE_SLURM` is set).
fn skipped(what: &str) -> bool {
    if slurm_up() {
        return false;
    }
    let required =
        std::env::var("SWARMLIGHT_REQUIRE_SLURM").is_ok_and(|v| !v.is_empty() && v != "0");
    assert!(
        !required,
        "SWARMLIGHT_REQUIRE_SLURM is set but no Slurm answers (sinfo)"
    );
    eprintln!("SKIPPED slurm {what}: no Slurm cluster answers (start one: assets/scripts/slurm-single-node.sh)");
    true
}

#[test]
fn a_slurm_job_array_runs_the_sweep_like_a_local_run() {
    if skipped("sweep") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let sweep = dir.path().join("hex.toml");
    std::fs::write(
        &sweep,
        format!(
            "name = \"hex\"\nbase = {:?}\n\n[parameters]\nseed = [1, 2, 3]\nwind_mps = [0.0, 3.0]\n\"sim.duration_s\" = 20.0\n",
            asset("scenarios/hexagon_line.toml")
        ),
    )
    .unwrap();
    let bin = env!("CARGO_BIN_EXE_swarmlight");
    let (local, array) = (dir.path().join("local"), dir.path().join("array"));
    for args in [
        vec![
            "sweep".into(),
            sweep.clone().into_os_string(),
            "--out".into(),
            local.clone().into_os_string(),
        ],
        vec![
            "sweep".into(),
            "--collect".into(),
            local.clone().into_os_string(),
        ],
    ] {
        let o = Command::new(bin).args(&args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    // Six runs in chunks of two: array tasks 0..=2.
    let start = Instant::now();
    let (job, logs) = submit(
        dir.path(),
        "sweep",
        &format!(
            "SWEEP={},OUT={},CHUNK=2,SWARMLIGHT={bin}",
            sweep.display(),
            array.display()
        ),
    );
    for (k, l) in logs.iter().enumerate() {
        assert!(
            l.contains("(SLURM_ARRAY_TASK_ID)") && l.contains("ran 2"),
            "task {k}: {l}"
        );
    }
    let o = Command::new(bin)
        .args(["sweep", "--collect"])
        .arg(&array)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let read = |d: &std::path::Path| std::fs::read_to_string(d.join("summary.csv")).unwrap();
    assert_eq!(read(&local), read(&array));
    println!(
        "slurm job {job}: 3 array tasks, 6 runs, in {:.1} s",
        start.elapsed().as_secs_f64()
    );
}

/// The envelope through the scheduler: the shipped `assets/deploy/slurm/envelope.sbatch` as
/// a job array of three tasks (directions in chunks of 3), collected, equals the same
/// envelope run locally.
#[test]
fn a_slurm_job_array_runs_the_envelope_like_a_local_run() {
    if skipped("envelope") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_swarmlight");
    let (show, site) = (asset("shows/first_show.toml"), asset("sites/lakeside.toml"));
    let (local, array) = (dir.path().join("local"), dir.path().join("array"));
    // The sbatch file's defaults: measured at 10 m, light turbulence.
    let o = Command::new(bin)
        .arg("envelope")
        .arg(&show)
        .arg("--site")
        .arg(&site)
        .args(["--wind-at", "10", "--turbulence", "light", "--seeds", "2"])
        .args(["--speeds", "8:12:2", "--quiet", "--out"])
        .arg(&local)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    common::assert_verdict(&o);
    let start = Instant::now();
    let (job, logs) = submit(
        dir.path(),
        "envelope",
        &format!(
            "SHOW={},SITE={},OUT={},CHUNK=3,SEEDS=2,SPEEDS=8:12:2,SWARMLIGHT={bin}",
            show.display(),
            site.display(),
            array.display()
        ),
    );
    for (k, l) in logs.iter().enumerate() {
        assert!(l.contains("(SLURM_ARRAY_TASK_ID)"), "task {k}: {l}");
    }
    let o = Command::new(bin)
        .args(["envelope", "--collect"])
        .arg(&array)
        .output()
        .unwrap();
    common::assert_verdict(&o);
    let read = |d: &std::path::Path| common::json(d.join("envelope.json"));
    assert_eq!(read(&local)["directions"], read(&array)["directions"]);
    println!(
        "slurm job {job}: 3 array tasks, 8 directions, in {:.1} s",
        start.elapsed().as_secs_f64()
    );
}
