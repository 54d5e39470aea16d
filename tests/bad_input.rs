//! Bad input: every case gives its documented error naming file, line and key, the CLI
//! exits non-zero, and nothing panics.

mod common;
use common::{asset, line_of, parse};
use std::process::Command;
use swarmlight::Error;

fn base() -> String {
    std::fs::read_to_string(asset("scenarios/hexagon_line.toml")).unwrap()
}

/// Replaces the first line starting with `key =` by `line`.
fn set(text: &str, key: &str, line: &str) -> String {
    let mut done = false;
    let out: Vec<String> = text
        .lines()
        .map(|l| {
            if !done && l.trim_start().starts_with(&format!("{key} ")) {
                done = true;
                line.to_string()
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(done, "key {key} not in the base scenario");
    out.join("\n")
}

/// Asserts an `Invalid` error on `key`, at the line holding `needle`, whose message
/// contains `says`.
fn assert_invalid(text: &str, key: &str, needle: &str, says: &str) {
    common::assert_invalid_at(parse(text), text, key, needle, says);
}

#[test]
fn malformed_file_names_file_and_line() {
    let text = base().replace("k_v = 0.5", "k_v = = 0.5");
    let e = parse(&text).unwrap_err();
    let Error::Parse { line, .. } = &e else {
        panic!("{e}")
    };
    assert_eq!(*line, Some(line_of(&text, "k_v = = 0.5")));
    assert!(e.to_string().starts_with("test.toml:"), "{e}");
}

#[test]
fn unknown_key_names_the_key_and_line() {
    let text = base().replace("k_v = 0.5 ", "k_vv = 0.5 ");
    let e = parse(&text).unwrap_err();
    let Error::Parse { line, message, .. } = &e else {
        panic!("{e}")
    };
    assert_eq!(*line, Some(line_of(&text, "k_vv")));
    assert!(message.contains("k_vv"), "{message}");
}

#[test]
fn out_of_range_numbers_say_what_is_allowed() {
    let b = base();
    assert_invalid(
        &set(&b, "k_v", "k_v = 0.0"),
        "vehicle.k_v",
        "k_v = 0.0",
        "> 0",
    );
    assert_invalid(
        &set(&b, "k_psi", "k_psi = -1"),
        "vehicle.k_psi",
        "k_psi = -1",
        "> 0",
    );
    assert_invalid(
        &set(&b, "k_omega", "k_omega = nan"),
        "vehicle.k_omega",
        "k_omega = nan",
        "finite",
    );
    assert_invalid(
        &set(&b, "v_min", "v_min = 60.0"),
        "vehicle.v_min",
        "v_min = 60.0",
        "v_min < v_max",
    );
    assert_invalid(
        &set(&b, "control_rate_hz", "control_rate_hz = 0"),
        "sim.control_rate_hz",
        "control_rate_hz = 0",
        "> 0",
    );
    assert_invalid(
        &set(&b, "duration_s", "duration_s = inf"),
        "sim.duration_s",
        "duration_s = inf",
        "finite",
    );
    assert_invalid(
        &set(&b, "k1", "k1 = -0.08"),
        "controller.k1",
        "k1 = -0.08",
        "> 0",
    );
    let offsets = b.replacen(
        "kind = \"hexagon\"",
        "kind = \"offsets\"\noffsets = [[0, 0, 0], [40, 0, 0], [-40, 0, 0]]",
        1,
    );
    let offsets = set(&offsets, "radius_m", "");
    assert_invalid(
        &offsets,
        "formation.count",
        "count = 7",
        "does not match the 3 entries",
    );
    assert_invalid(
        &b.replacen("kind = \"hexagon\"", "kind = \"pentagram\"", 1),
        "formation.kind",
        "pentagram",
        "allowed: hexagon",
    );
}

#[test]
fn graph_errors_and_disconnected_warning() {
    let b = base();
    let knn = b.replace(
        "kind = \"edges\"\nedges = [[0, 1], [0, 2], [0, 3], [0, 4], [0, 5], [0, 6],\n         [1, 2], [2, 3], [3, 4], [4, 5], [5, 6], [6, 1]]",
        "kind = \"k_nearest\"\nk = 0",
    );
    assert_ne!(knn, b, "base graph section changed; update the test");
    assert_invalid(&knn, "graph.k", "k = 0", ">= 1");
    let oob = b.replace("[6, 1]]", "[6, 9]]");
    assert_invalid(&oob, "graph.edges[11]", "edges = [[0, 1]", "0..7"); // the line of the key
    let self_loop = b.replace("[6, 1]]", "[6, 1], [3, 3]]");
    assert_invalid(&self_loop, "graph.kind", "kind = \"edges\"", "self-loop");
    // Only the hexagon's rim between 1..3 and the rest: three components.
    let split = b.replace(
        "edges = [[0, 1], [0, 2], [0, 3], [0, 4], [0, 5], [0, 6],\n         [1, 2], [2, 3], [3, 4], [4, 5], [5, 6], [6, 1]]",
        "edges = [[1, 2], [2, 3], [4, 5], [5, 6]]",
    );
    let sc = parse(&split).expect("a disconnected graph is a warning, not an error");
    assert_eq!(sc.components, 3);
    assert_eq!(sc.lambda2(), Some(0.0));
    assert!(
        sc.warnings.iter().any(|w| w.contains("3 components")),
        "{:?}",
        sc.warnings
    );
}

#[test]
fn keys_of_another_kind_are_refused_not_ignored() {
    let text = base().replace("r_v = 1.0 ", "r = 1.0 ");
    assert_invalid(&text, "controller.r", "r = 1.0 ", "applies to: multirotor");
}

#[test]
fn non_finite_state_is_reported_with_drone_and_time() {
    use swarmlight::sim::cpu::CpuBackend;
    use swarmlight::sim::{Backend, VehicleSpec};
    let sc = parse(&base()).unwrap();
    let VehicleSpec::FixedWing(fw) = sc.vehicle else {
        unreachable!()
    };
    let mut be = CpuBackend::new(sc.swarm(fw), true);
    let mut s = be.states().to_vec();
    s[4].v = f64::NAN;
    be.set_states(s);
    let mut recs = Vec::new();
    match be.advance(3, &mut recs) {
        Err(Error::NonFinite { drone, time_s }) => {
            assert_eq!(drone, 4);
            assert!((time_s - 0.02).abs() < 1e-12);
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
}

fn cli(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_swarmlight"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn cli_exits_non_zero_with_the_message_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, set(&base(), "v_min", "v_min = 60.0")).unwrap();
    let out_dir = dir.path().join("out");
    let o = cli(&[
        "run",
        bad.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad.toml:") && err.contains("vehicle.v_min"),
        "{err}"
    );
    assert!(!out_dir.exists(), "a refused run wrote output");
    let missing = cli(&[
        "run",
        "/nonexistent.toml",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("/nonexistent.toml"));
    let dur = cli(&[
        "run",
        asset("scenarios/hexagon_line.toml").to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--duration",
        "-1",
    ]);
    assert_eq!(dur.status.code(), Some(2));
}

#[test]
fn cli_run_writes_metrics_and_telemetry() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("hex");
    let o = cli(&[
        "run",
        asset("scenarios/hexagon_line.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--duration",
        "10",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    for key in [
        "drones",
        "backend",
        "controller",
        "vehicle",
        "steps",
        "sim_time_s",
        "wall_s",
        "drone_steps_per_s",
        "t5_s",
        "steady_state_error_m",
        "final_max_error_m",
        "var_vc_dot",
        "cohesion_max_m",
        "min_separation_m",
        "hamiltonian_initial",
        "hamiltonian_final",
        "hamiltonian_monotone",
        "lambda2",
        "graph_components",
    ] {
        assert!(m.get(key).is_some(), "metrics.json lacks {key}");
    }
    assert_eq!(m["steps"], 500);
    let csv = std::fs::read_to_string(out.join("telemetry.csv")).unwrap();
    assert!(csv.starts_with("time_s,hamiltonian,max_error_m"));
    assert_eq!(csv.lines().count(), 1 + 100, "a row every 5 steps");
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
}

/// The parallel path (a team of threads, several chunks) stops on the first non-finite
/// state just like the serial one, with the same drone and time, and keeps no later step.
#[test]
fn non_finite_state_stops_the_parallel_path_too() {
    use swarmlight::sim::cpu::CpuBackend;
    use swarmlight::sim::{Backend, VehicleSpec};
    let sc = common::scenario("fixed_wing_1k");
    let VehicleSpec::FixedWing(fw) = sc.vehicle else {
        unreachable!()
    };
    for parallel in [false, true] {
        let mut be = CpuBackend::new(sc.swarm(fw), parallel);
        let mut recs = Vec::new();
        be.advance(4, &mut recs).unwrap();
        let mut s = be.states().to_vec();
        s[733].v = f64::NAN;
        be.set_states(s);
        match be.advance(6, &mut recs) {
            Err(Error::NonFinite { drone, time_s }) => {
                assert_eq!(drone, 733, "parallel {parallel}");
                assert!(
                    (time_s - 0.1).abs() < 1e-12,
                    "parallel {parallel}: t = {time_s}"
                );
            }
            other => panic!("parallel {parallel}: expected NonFinite, got {other:?}"),
        }
        assert_eq!(
            recs.len(),
            4,
            "parallel {parallel}: no record of the failed step"
        );
        assert_eq!(be.time(), 4.0 * 0.02);
    }
}

/// DMPC's keys: out-of-range horizons and negative weights are refused with their line;
/// PH-only keys on a DMPC controller are refused, not ignored; the GPU backend refuses DMPC.
#[test]
fn dmpc_controller_keys() {
    let dmpc = base().replace("kind = \"ph\"", "kind = \"dmpc\"\nhorizon = 0");
    assert_invalid(&dmpc, "controller.horizon", "horizon = 0", "from 1 to 100");
    let neg = base().replace("kind = \"ph\"", "kind = \"dmpc\"\nq_track = -1.0");
    assert_invalid(&neg, "controller.q_track", "q_track = -1.0", ">= 0");
    let kc = base().replace("kind = \"ph\"", "kind = \"dmpc\"\nkc = [0.1, 0.1]");
    assert_invalid(&kc, "controller.kc", "kc = [0.1, 0.1]", "applies to: ph");
    let on_ph = base().replace("kind = \"ph\"", "kind = \"ph\"\nhorizon = 10");
    assert_invalid(
        &on_ph,
        "controller.horizon",
        "horizon = 10",
        "applies to: dmpc",
    );
    let sc = parse(&base().replace("kind = \"ph\"", "kind = \"dmpc\"")).unwrap();
    match sc.backend(swarmlight::sim::BackendChoice::Gpu) {
        Err(Error::Backend(m)) => assert!(m.contains("CPU backend only"), "{m}"),
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("the GPU backend accepted DMPC"),
    }
}

/// A gain of the other vehicle model names the key that chose the model, `vehicle.kind`.
#[test]
fn gain_of_the_other_vehicle_names_vehicle_kind() {
    let text = std::fs::read_to_string(asset("scenarios/lattice_10k.toml"))
        .unwrap()
        .replacen("kind = \"ph\"", "kind = \"ph\"\nr_v = 1.0", 1);
    assert_invalid(
        &text,
        "controller.r_v",
        "r_v = 1.0",
        "is not used by vehicle.kind = \"multirotor\"",
    );
}

/// A start below the ground or with two drones within the drone's size is refused by
/// `check` (and so by `run`), naming the formation's key and the lowest altitude: the
/// 2,000-drone vertical lattice centred at 20 m reaches below it; at 0.3 m spacing the
/// 0.38 m drones touch.
#[test]
fn a_start_underground_or_touching_is_refused() {
    let lattice = std::fs::read_to_string(asset("scenarios/lattice_10k.toml")).unwrap();
    let low = lattice
        .replace("count = 10000", "count = 2000")
        .replace("start = [0.0, 0.0, 120.0]", "start = [0.0, 0.0, 20.0]");
    assert_invalid(
        &low,
        "formation.kind",
        "kind = \"hex_lattice\"",
        "below the ground",
    );
    let e = parse(&low).unwrap_err().to_string();
    assert!(
        e.contains("the lowest, drone") && e.contains("z = -"),
        "{e}"
    );
    let dense = lattice
        .replace("count = 10000", "count = 200")
        .replace("spacing_m = 2.0 ", "spacing_m = 0.3 ")
        .replace("position_error_m = 0.5", "position_error_m = 0.0")
        .replace("altitude_error_m = 0.3", "altitude_error_m = 0.0");
    assert_invalid(
        &dense,
        "formation.kind",
        "kind = \"hex_lattice\"",
        "within the drone's size 0.38 m",
    );
    // The shipped lattice, flat or upright at 120 m, passes.
    assert!(parse(&lattice).is_ok());
}
