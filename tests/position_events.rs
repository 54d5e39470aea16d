//! Corrections lost mid-show: a position-error event moves its members' estimates to the
//! fallback's error at once (the formation follows the estimates, so the true positions go
//! off by about that much), the rest keep their fix, and the fix's return brings them back;
//! a bad event is refused naming its line.

mod common;
use swarmlight::sim::StepRecord;

/// 19 multirotors in a lattice on RTK fixed, 60 s, with `events` in `[position_error]`.
fn lattice(events: &str) -> String {
    common::multirotor_lattice(19, 60.0)
        + &format!("\n[position_error]\nkind = \"rtk_fixed\"\nevents = {events}\n")
}

/// The records of a CPU flight of `text`.
fn fly(text: &str) -> Vec<StepRecord> {
    let sc = common::parse(text).unwrap();
    let mut be = sc.cpu_backend(Some(false));
    let mut rec = Vec::new();
    be.advance((60.0 * sc.control_rate) as usize, &mut rec)
        .unwrap();
    rec
}

/// The mean of `f` over the records with `t` in `[t0, t1)`.
fn mean(rec: &[StepRecord], t0: f64, t1: f64, f: impl Fn(&StepRecord) -> f64) -> f64 {
    let v: Vec<f64> = rec
        .iter()
        .filter(|r| r.t >= t0 && r.t < t1)
        .map(f)
        .collect();
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn a_fleet_that_loses_its_corrections_drifts_by_the_fallback_s_error_and_comes_back() {
    // Plain GNSS from 20 to 40 s: 1.5 m per drone and axis (tau 60 s) plus 2.5 m common.
    let rec = fly(&lattice(
        r#"[{ start_s = 20.0, duration_s = 20.0, fallback = "gnss" }]"#,
    ));
    let before = mean(&rec, 12.0, 20.0, |r| r.e_rms);
    let during = mean(&rec, 30.0, 40.0, |r| r.e_rms);
    let after = mean(&rec, 52.0, 60.0, |r| r.e_rms);
    println!("RMS error: before {before:.3} m, during (30-40 s) {during:.3} m, 12-20 s after {after:.3} m");
    // On the fix the error is the lattice's settling and 2 cm of noise; under the plain fix
    // the formation follows estimates metres off (sqrt(3 (1.5² + 2.5²)) = 5 m at full
    // tracking: at least 1 m once it has followed for 10 s); the fix's return brings it back.
    assert!(before < 0.3, "{before}");
    assert!(during > 1.0, "{during}");
    assert!(after < 0.3, "{after}");
}

#[test]
fn only_the_listed_drones_lose_their_fix() {
    let rec = fly(&lattice(
        r#"[{ start_s = 20.0, duration_s = 20.0, fallback = "gnss", ids = [4] }]"#,
    ));
    let max = mean(&rec, 30.0, 40.0, |r| r.e_max);
    let rms = mean(&rec, 30.0, 40.0, |r| r.e_rms);
    println!("drone 4 alone on GNSS: worst {max:.3} m, RMS {rms:.3} m (one of 19 drones: RMS = worst / 4.36)");
    // One drone carries the error: its neighbours follow it through the graph only a little.
    assert!(max > 1.0, "{max}");
    assert!(rms * 19f64.sqrt() < 1.3 * max, "{rms} {max}");
    // The same event for a fraction of 0.3 (6 of 19 drones, drawn from the seed).
    let rec = fly(&lattice(
        r#"[{ start_s = 20.0, duration_s = 20.0, fallback = "gnss", fraction = 0.3 }]"#,
    ));
    let (max6, rms6) = (
        mean(&rec, 30.0, 40.0, |r| r.e_max),
        mean(&rec, 30.0, 40.0, |r| r.e_rms),
    );
    println!("6 of 19 on GNSS: worst {max6:.3} m, RMS {rms6:.3} m");
    assert!(rms6 > 1.5 * rms && rms6 * 19f64.sqrt() < max6 * 6f64.sqrt() * 1.3);
}

#[test]
fn a_bad_event_is_refused_with_its_line() {
    for (events, key, says) in [
        (
            r#"[{ start_s = 75.0, duration_s = 20.0, fallback = "gnss" }]"#,
            "position_error.events[0].start_s",
            "after the end",
        ),
        (
            r#"[{ start_s = 10.0, duration_s = -5.0, fallback = "gnss" }]"#,
            "position_error.events[0].duration_s",
            "> 0",
        ),
        (
            r#"[{ start_s = 10.0, duration_s = 5.0, fallback = "gnss", ids = [3, 19] }]"#,
            "position_error.events[0].ids",
            "no such drone",
        ),
        (
            r#"[{ start_s = 10.0, duration_s = 5.0, fallback = "rtk_flaot" }]"#,
            "position_error.events[0].fallback",
            "rtk_float",
        ),
        (
            r#"[{ start_s = 10.0, duration_s = 20.0, fallback = "gnss" }, { start_s = 25.0, duration_s = 5.0, fallback = "rtk_float" }]"#,
            "position_error.events[1].start_s",
            "overlap",
        ),
        (
            r#"[{ start_s = 10.0, duration_s = 5.0, fallback = "gnss", fraction = 1.5 }]"#,
            "position_error.events[0].fraction",
            "(0, 1]",
        ),
    ] {
        let text = lattice(events);
        common::assert_invalid_at(common::parse(&text), &text, key, "events = ", says);
    }
}

#[test]
fn the_shipped_rtk_loss_verdict_finds_its_closest_approach_in_the_event() {
    // assets/shows/rtk_loss.toml: first_show on RTK fixed, every drone on RTK float from 50
    // to 70 s. Without the event 0 of 20 seeds came below 3 m (closest 3.003 m); with it
    // every seed does, and its closest approach falls in the event's window.
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlight"))
        .args([
            "show",
            "assets/shows/rtk_loss.toml",
            "--quiet",
            "--seeds",
            "4",
            "--out",
        ])
        .arg(dir.path())
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    // Exit 3: the verdict fails (drones below the minimum distance).
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = common::json(dir.path().join("verdict.json"));
    let ev = &v["events"][0];
    assert_eq!(ev["window_s"], serde_json::json!([50.0, 80.0]), "{ev}");
    assert_eq!(ev["below_min"], 4);
    for f in v["flights"].as_array().unwrap() {
        let (all, during) = (
            f["closest_m"].as_f64().unwrap(),
            f["events"][0]["closest_m"].as_f64().unwrap(),
        );
        println!(
            "seed {}: closest {all:.3} m, in the event {during:.3} m at {} s",
            f["seed"], f["events"][0]["at_s"]
        );
        assert_eq!(all, during);
        assert!(during < 3.0);
    }
    let md = std::fs::read_to_string(dir.path().join("verdict.md")).unwrap();
    assert!(
        md.contains("| rtk_float from 50 s for 20 s, drones: all | 50.0–80.0 |"),
        "{md}"
    );
}
