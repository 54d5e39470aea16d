//! The sweep contract end to end: a sweep expands to an indexed manifest; two shards run
//! separately (by --index and by the schedulers' variables) and collected give the same
//! summary as one local run; a killed run is redone when its shard is re-run, the finished
//! ones skipped; unknown parameters and empty lists are refused.

mod common;
use common::{asset, sweep};
use std::path::Path;

/// 3 seeds × 2 winds of the seed's hexagon, 20 s each.
fn sweep_file(dir: &Path) -> std::path::PathBuf {
    let f = dir.join("hex.toml");
    std::fs::write(
        &f,
        format!(
            "name = \"hex\"\nbase = {:?}\n\n[parameters]\nseed = [1, 2, 3]\nwind_mps = [0.0, 3.0]\n\"sim.duration_s\" = 20.0\n",
            asset("scenarios/hexagon_line.toml")
        ),
    )
    .unwrap();
    f
}

fn ok(args: &[&str], env: &[(&str, &str)]) -> String {
    let (out, err, code) = sweep(args, env);
    assert_eq!(code, Some(0), "{out}{err}");
    out
}

#[test]
fn shards_collected_equal_one_local_run_and_a_killed_run_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let file = sweep_file(dir.path());
    let f = file.to_str().unwrap();
    let (local, shards) = (dir.path().join("local"), dir.path().join("shards"));
    let (l, s) = (local.to_str().unwrap(), shards.to_str().unwrap());
    let said = ok(&[f, "--out", l], &[]);
    assert!(said.contains("ran 6, skipped 0"), "{said}");
    let manifest = std::fs::read_to_string(local.join("manifest.jsonl")).unwrap();
    assert_eq!(manifest.lines().count(), 6);
    let e: serde_json::Value = serde_json::from_str(manifest.lines().nth(3).unwrap()).unwrap();
    assert_eq!(e["index"], 3);
    assert_eq!(e["dir"], "runs/00003");
    assert_eq!(e["params"][0], serde_json::json!(["seed", 2]));
    assert_eq!(e["params"][1], serde_json::json!(["wind_mps", 3.0]));
    ok(&["--collect", l], &[]);
    // Shard 0 by --index, shard 1 by Slurm's variable (chunks of 4: runs 0-3, 4-5).
    let said = ok(&[f, "--out", s, "--index", "0", "--chunk", "4"], &[]);
    assert!(
        said.contains("runs 0..=3 of 6 (--index)") && said.contains("ran 4"),
        "{said}"
    );
    let said = ok(
        &[f, "--out", s, "--chunk", "4"],
        &[("SLURM_ARRAY_TASK_ID", "1")],
    );
    assert!(
        said.contains("runs 4..=5 of 6 (SLURM_ARRAY_TASK_ID)"),
        "{said}"
    );
    ok(&["--collect", s], &[]);
    let read = |d: &Path| std::fs::read_to_string(d.join("summary.csv")).unwrap();
    assert_eq!(read(&local), read(&shards));
    assert_eq!(read(&local).lines().count(), 3, "header + two wind points");
    // Run 2 was killed: its folder has no done marker (and a torn result). Re-running its
    // shard (as Kubernetes would, by JOB_COMPLETION_INDEX) redoes it alone.
    std::fs::remove_file(shards.join("runs/00002/done")).unwrap();
    std::fs::write(shards.join("runs/00002/result.json"), "{ torn").unwrap();
    let said = ok(
        &[f, "--out", s, "--chunk", "4"],
        &[("JOB_COMPLETION_INDEX", "0")],
    );
    assert!(said.contains("ran 1, skipped 3"), "{said}");
    ok(&["--collect", s], &[]);
    assert_eq!(read(&local), read(&shards));
    assert!(shards.join("summary.png").is_file() && shards.join("summary.md").is_file());
    // An index past the end is refused.
    let (_, err, code) = sweep(&[f, "--out", s, "--index", "2", "--chunk", "4"], &[]);
    assert!(
        code != Some(0) && err.contains("need indices 0..=1"),
        "{err}"
    );
}

#[test]
fn unknown_parameters_and_empty_lists_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let file = sweep_file(dir.path());
    let text = std::fs::read_to_string(&file).unwrap();
    let out = dir.path().join("o");
    for (edit, key, says) in [
        (
            text.replace("seed = [1, 2, 3]", "sead = [1, 2, 3]"),
            "parameters.sead",
            "is not a parameter; allowed: seed, wind_mps",
        ),
        (
            text.replace("seed = [1, 2, 3]", "seed = []"),
            "parameters.seed",
            "is an empty list",
        ),
        (
            text.replace("\"sim.duration_s\" = 20.0", "\"sim.duration_s\" = -1.0"),
            "parameters.sim.duration_s",
            "the base does not take it",
        ),
    ] {
        std::fs::write(&file, &edit).unwrap();
        let (o, err, code) = sweep(
            &[file.to_str().unwrap(), "--out", out.to_str().unwrap()],
            &[],
        );
        assert_eq!(code, Some(2), "{o}{err}");
        assert!(err.contains(key) && err.contains(says), "{err}");
        assert!(err.contains("hex.toml:"), "names the file and line: {err}");
    }
}
