//! Sweeps honour `sim.backend`: a sweep over `"sim.backend" = ["cpu", "gpu"]` flies each
//! run on the backend its `run.toml` names (its `metrics.json` says so) and the summary
//! names each point's backend; where no adapter exists the GPU runs fail with a message
//! saying so in their folder and the summary, and the CPU runs fly.

mod common;
use common::asset;
use std::path::Path;
use std::process::Command;

/// 2 seeds × {cpu, gpu} of the seed's hexagon, 10 s each.
fn sweep_file(dir: &Path) -> std::path::PathBuf {
    let f = dir.join("hexb.toml");
    std::fs::write(
        &f,
        format!(
            "name = \"hexb\"\nbase = {:?}\n\n[parameters]\nseed = [1, 2]\n\"sim.backend\" = [\"cpu\", \"gpu\"]\n\"sim.duration_s\" = 10.0\n",
            asset("scenarios/hexagon_line.toml")
        ),
    )
    .unwrap();
    f
}

/// `swarmlight sweep ARGS`: (stdout and stderr, exit code).
fn sweep(args: &[&str], env: &[(&str, &str)]) -> (String, Option<i32>) {
    let (out, err, code) = common::sweep(args, env);
    (out + &err, code)
}

fn summary_rows(dir: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
    // RFC 4180: a quoted field holds commas, and its quotes doubled.
    let split = |l: &str| {
        let (mut row, mut cell, mut quoted) = (Vec::new(), String::new(), false);
        let mut chars = l.chars().peekable();
        while let Some(c) = chars.next() {
            match (c, quoted) {
                ('"', true) if chars.peek() == Some(&'"') => {
                    cell.push('"');
                    chars.next();
                }
                ('"', _) => quoted = !quoted,
                (',', false) => row.push(std::mem::take(&mut cell)),
                _ => cell.push(c),
            }
        }
        row.push(cell);
        row
    };
    text.lines().skip(1).map(split).collect()
}

#[test]
fn each_run_flies_on_the_backend_it_names() {
    if common::gpu("each_run_flies_on_the_backend_it_names").is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let file = sweep_file(dir.path());
    let out = dir.path().join("out");
    let (said, code) = sweep(
        &[file.to_str().unwrap(), "--out", out.to_str().unwrap()],
        &[],
    );
    assert_eq!(code, Some(0), "{said}");
    assert!(
        said.contains("on gpu:") && said.contains("on cpu-serial:"),
        "{said}"
    );
    let mut worst = std::collections::HashMap::new();
    for i in 0..4 {
        let run = out.join(format!("runs/{i:05}"));
        let toml = std::fs::read_to_string(run.join("run.toml")).unwrap();
        let m = common::json(run.join("metrics.json"));
        let asked = if toml.contains("backend = \"gpu\"") {
            "gpu"
        } else {
            "cpu"
        };
        let flew = m["backend"].as_str().unwrap();
        assert!(
            flew.starts_with(asked),
            "run {i}: asked {asked}, flew {flew}"
        );
        assert_eq!(m["adapter"].is_string(), asked == "gpu", "run {i}");
        let r = common::json(run.join("result.json"));
        assert_eq!(r["backend"], flew, "run {i}");
        worst.insert(
            (m["seed"].as_u64().unwrap(), asked),
            m["worst_error_m"].as_f64().unwrap(),
        );
    }
    // The calm hexagon flies alike on both (tests/gpu_equivalence.rs has the tolerances).
    for seed in [1, 2] {
        let (c, g) = (worst[&(seed, "cpu")], worst[&(seed, "gpu")]);
        assert!((c - g).abs() < 0.01, "seed {seed}: cpu {c}, gpu {g}");
    }
    let (said, code) = sweep(&["--collect", out.to_str().unwrap()], &[]);
    assert_eq!(code, Some(0), "{said}");
    let rows = summary_rows(&out);
    assert_eq!(rows.len(), 2);
    for r in &rows {
        let want = if r[0].contains("\"gpu\"") {
            "gpu"
        } else {
            "cpu"
        };
        assert_eq!(r[4], want, "{r:?}");
        assert_eq!((r[2].as_str(), r[3].as_str()), ("2", "0"), "{r:?}");
    }
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("| backend |") && md.contains("| gpu |"), "{md}");
}

#[test]
fn without_an_adapter_the_gpu_runs_fail_and_say_why() {
    // WGPU_BACKEND = dx12 on Linux: wgpu finds no adapter, as on a machine without one.
    let dir = tempfile::tempdir().unwrap();
    let file = sweep_file(dir.path());
    let out = dir.path().join("out");
    let env = [("WGPU_BACKEND", "dx12")];
    let (said, code) = sweep(
        &[file.to_str().unwrap(), "--out", out.to_str().unwrap()],
        &env,
    );
    assert_eq!(code, Some(1), "{said}");
    assert!(
        said.contains("ran 2, skipped 0 already done, 2 failed"),
        "{said}"
    );
    assert!(said.contains("no GPU adapter"), "{said}");
    for i in 0..4 {
        let run = out.join(format!("runs/{i:05}"));
        let toml = std::fs::read_to_string(run.join("run.toml")).unwrap();
        if toml.contains("backend = \"gpu\"") {
            let e = std::fs::read_to_string(run.join("error.txt")).unwrap();
            assert!(
                e.contains("sim.backend = \"gpu\", but this machine has no GPU adapter"),
                "{e}"
            );
            assert!(!run.join("done").exists());
        } else {
            let m = common::json(run.join("metrics.json"));
            assert_eq!(m["backend"], "cpu-serial", "run {i}");
        }
    }
    sweep(&["--collect", out.to_str().unwrap()], &env);
    let rows = summary_rows(&out);
    let gpu = rows.iter().find(|r| r[0].contains("\"gpu\"")).unwrap();
    assert_eq!(
        (gpu[2].as_str(), gpu[3].as_str(), gpu[4].as_str()),
        ("0", "2", ""),
        "{gpu:?}"
    );
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("0 / 2, 2 failed"), "{md}");
    // Re-run where a GPU exists (or still none): the CPU runs are done and skipped.
    let (said, _) = sweep(
        &[file.to_str().unwrap(), "--out", out.to_str().unwrap()],
        &env,
    );
    assert!(said.contains("skipped 2 already done"), "{said}");
}

#[test]
fn the_gpu_cluster_files_ask_for_a_gpu_and_fly_on_it() {
    let sbatch = asset("deploy/slurm/sweep-gpu.sbatch");
    let text = std::fs::read_to_string(&sbatch).unwrap();
    assert!(text.contains("\n#SBATCH --gres=gpu:1\n"), "{text}");
    let k8s = std::fs::read_to_string(asset("deploy/k8s/sweep-job-gpu.yaml")).unwrap();
    assert!(
        k8s.contains("limits:\n              nvidia.com/gpu: 1"),
        "{k8s}"
    );
    assert!(k8s.contains("- --backend\n            - gpu\n"), "{k8s}");
    if common::gpu("the_gpu_cluster_files_ask_for_a_gpu_and_fly_on_it").is_none() {
        return;
    }
    // The script's body as array task 1 of CHUNK = 2 (the #SBATCH lines are comments to bash).
    // Its sweep names no backend: the hexagon's file says cpu, --backend gpu sets gpu.
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("hex4.toml");
    std::fs::write(
        &file,
        format!(
            "name = \"hex4\"\nbase = {:?}\n\n[parameters]\nseed = [1, 2, 3, 4]\n\"sim.duration_s\" = 5.0\n",
            asset("scenarios/hexagon_line.toml")
        ),
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = Command::new("bash")
        .arg(&sbatch)
        .env("SWEEP", &file)
        .env("OUT", &out)
        .env("CHUNK", "2")
        .env("SWARMLIGHT", env!("CARGO_BIN_EXE_swarmlight"))
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env_remove("JOB_COMPLETION_INDEX")
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{said}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(said.contains("runs 2..=3 of 4"), "{said}");
    for i in 0..4 {
        let m = out.join(format!("runs/{i:05}/metrics.json"));
        // Task 1 flies runs 2 and 3, both on the GPU.
        assert_eq!(m.exists(), i >= 2, "run {i}");
        if i >= 2 {
            assert_eq!(common::json(&m)["backend"], "gpu", "run {i}");
        }
    }
}
