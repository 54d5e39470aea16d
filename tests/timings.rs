//! Set-up timings: `run --timings` and metrics.json's `timings` account for reading the file
//! (reference, graph, initial deviations), lambda_2 — computed on its own thread while the
//! run flies, and still the same value — the backend and the flight, and peak memory.

mod common;
use common::asset;

#[test]
fn run_reports_every_set_up_phase_and_lambda2_from_its_thread() {
    let dir = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlight"))
        .args(["run", asset("scenarios/lattice_10k.toml").to_str().unwrap()])
        .args(["--duration", "0.2", "--quiet", "--timings", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        said.contains("timings: read") && said.contains("on its own thread"),
        "{said}"
    );
    let m = common::json(dir.path().join("metrics.json"));
    let t = &m["timings"];
    for k in ["graph_s", "lambda2_s", "flight_s", "peak_memory_mb"] {
        assert!(t[k].as_f64().unwrap() > 0.0, "{k}: {t}");
    }
    assert_eq!(t["flight_s"], m["wall_s"]);
    // The thread's lambda_2 is the function's.
    let text = std::fs::read_to_string(asset("scenarios/lattice_10k.toml")).unwrap();
    let sc = common::parse(&text).unwrap();
    let want = swarmlight::graph::lambda2(&sc.graph);
    let got = m["lambda2"].as_f64().unwrap();
    assert!(
        (got - want).abs() <= 1e-12 * want.abs().max(1e-300),
        "{got} vs {want}"
    );
    assert_eq!(sc.lambda2(), Some(want));
}
