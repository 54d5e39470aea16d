//! One writer per output folder: while `run` writes into a folder, a second `run` (or
//! `show`, `validate --out`, `compare`) into it refuses at once with the first's pid and
//! command, and the first finishes untouched; a lock left by a killed process does not block.

mod common;
use common::asset;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_swarmlight"))
}

/// Waits until `path` exists (at most 60 s).
fn wait_for(path: &Path) {
    let t0 = Instant::now();
    while !path.exists() {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "{} never appeared",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_second_writer_refuses_and_names_the_first() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("shared");
    let lattice = asset("scenarios/lattice_10k.toml");
    let mut first = bin()
        .args([
            "run".as_ref(),
            lattice.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
        ])
        .args(["--duration", "20", "--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for(&out.join(swarmlight::lock::LOCK_FILE));
    let hexagon = asset("scenarios/hexagon_line.toml");
    let show = asset("shows/demo_100.toml");
    let seconds: [&[&std::ffi::OsStr]; 3] = [
        &["run".as_ref(), hexagon.as_os_str(), "--quiet".as_ref()],
        &["show".as_ref(), show.as_os_str(), "--quiet".as_ref()],
        &["validate".as_ref(), show.as_os_str()],
    ];
    for args in seconds {
        let o = bin().args(args).arg("--out").arg(&out).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains(&format!("pid {}", first.id())) && err.contains("lattice_10k.toml"),
            "{args:?}: {err}"
        );
    }
    assert!(
        !out.join("plan.json").exists(),
        "the second writer wrote nothing"
    );
    let status = first.wait().unwrap();
    assert!(status.success(), "the first run failed");
    let m = common::json(out.join("metrics.json"));
    assert_eq!(m["scenario"], "lattice_10k");
    assert!(!out.join(swarmlight::lock::LOCK_FILE).exists(), "released");
}

#[test]
fn a_killed_writers_lock_does_not_block() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let lattice = asset("scenarios/lattice_10k.toml");
    let mut victim = bin()
        .args([
            "run".as_ref(),
            lattice.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
        ])
        .args(["--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let lock = out.join(swarmlight::lock::LOCK_FILE);
    wait_for(&lock);
    victim.kill().unwrap();
    victim.wait().unwrap();
    assert!(lock.exists(), "a killed process leaves its lock behind");
    let hexagon = asset("scenarios/hexagon_line.toml");
    let o = bin()
        .args([
            "run".as_ref(),
            hexagon.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
        ])
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        common::json(out.join("metrics.json"))["scenario"],
        "hexagon_line"
    );
}
