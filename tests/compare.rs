//! The seed's comparison: PH, CB and DMPC all converge on the straight-line hexagon; DMPC
//! never commands more than a_max; `compare` writes both files with every metric.

mod common;
use swarmlight::compare::{fly, variant, GainPair, HEXAGON_LINE};
use swarmlight::control::Law;

/// With the seed's gains each controller converges (t5 exists) and settles within the
/// seed's own steady-state figures: 0.1 m for PH and DMPC, 0.15 m for CB.
#[test]
fn all_three_converge_on_the_seed_scenario() {
    for (law, bound) in [(Law::Ph, 0.1), (Law::Cb, 0.15), (Law::Dmpc, 0.1)] {
        let sc = variant(HEXAGON_LINE, law, GainPair::SEED, 1, 120.0, |_| {}).unwrap();
        let m = fly(&sc, usize::MAX).unwrap().metrics;
        let t5 = m
            .t5_s
            .unwrap_or_else(|| panic!("{} never converged", law.name()));
        assert!(t5 < 60.0, "{}: t5 = {t5} s", law.name());
        assert!(
            m.steady_state_error_m < bound,
            "{}: steady state {} m >= {bound} m",
            law.name(),
            m.steady_state_error_m
        );
        assert!(m.final_max_error_m < 0.05 * m.initial_max_error_m);
    }
}

/// Aggressive gains (k1 = 0.64: the unconstrained law would ask ~13 m/s² at 20 m) make the
/// constraint bind; every command stays within a_max = 8 m/s² (1e-12 relative: rounding of
/// the projection), and Clarabel's raw solutions were within 1e-6 of the ball (an interior
/// point method keeps its iterates inside the cone; its feasibility tolerance is 1e-8, so a
/// cone of the wrong radius, even 1 % too wide, fails here).
#[test]
fn dmpc_never_commands_more_than_a_max() {
    let g = GainPair { k1: 0.64, r: 1.6 };
    let sc = variant(HEXAGON_LINE, Law::Dmpc, g, 3, 30.0, |_| {}).unwrap();
    let f = fly(&sc, usize::MAX).unwrap();
    let d = f.metrics.dmpc.expect("DMPC stats");
    assert!(
        d.max_command <= 8.0 * (1.0 + 1e-12),
        "|u| = {}",
        d.max_command
    );
    assert!(
        d.max_command > 7.5,
        "the constraint never bound (|u| <= {}): the test would not see a violation",
        d.max_command
    );
    assert!(d.max_violation < 1e-6, "raw violation {}", d.max_violation);
    assert_eq!(d.failures, 0, "Clarabel failed on {} QPs", d.failures);
    assert_eq!(d.solves, 7 * 1500);
}

/// `compare --quick` writes comparison.json with every metric for every controller under
/// both gain sets, comparison.md with the seed's table, and two decodable PNG plots.
#[test]
fn compare_writes_both_files_with_every_metric() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("cmp");
    let mut args: Vec<std::ffi::OsString> = ["compare", "--quick", "--sizes", "7,100", "--out"]
        .iter()
        .map(|a| a.into())
        .collect();
    args.push(out.clone().into());
    common::cli_ok(args);
    let json = common::json(out.join("comparison.json"));
    let sets = json["gain_sets"].as_array().unwrap();
    assert_eq!(sets.len(), 2);
    for set in sets {
        let results = set[1].as_array().unwrap();
        let names: Vec<&str> = results
            .iter()
            .map(|r| r["controller"].as_str().unwrap())
            .collect();
        assert_eq!(names, ["ph", "cb", "dmpc"]);
        for r in results {
            for key in [
                "steady_state_error_m",
                "t5_s",
                "var_vc_dot",
                "controller_us",
                "transient_cohesion_m",
            ] {
                let s = &r["summary"][key];
                assert_eq!(s["count"], 2, "{} {key}: {s}", r["controller"]);
                for f in ["median", "min", "max"] {
                    assert!(s[f].as_f64().unwrap().is_finite(), "{key}.{f}");
                }
            }
        }
    }
    let rows = json["scaling"].as_array().unwrap();
    assert_eq!(rows.len(), 6, "3 controllers × 2 sizes");
    let md = std::fs::read_to_string(out.join("comparison.md")).unwrap();
    for needle in [
        "Steady-state position error",
        "Convergence time",
        "var(Vc-dot)",
        "Computational load",
        "Cohesion during transients",
        "~12 s",
        "Tuning procedure",
        "Cost growth with N",
    ] {
        assert!(md.contains(needle), "comparison.md lacks {needle:?}");
    }
    // The damping sweep: at rV = 1, t5 grows with the cross-track damping rω (the
    // over-damped cross-track mode holds it), and the note names that mode.
    let sweep: Vec<(f64, f64, f64)> = json["damping"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["r_v"].as_f64().unwrap(),
                r["r_omega"].as_f64().unwrap(),
                r["t5_median_s"].as_f64().unwrap(),
            )
        })
        .collect();
    let by_omega: Vec<f64> = sweep.iter().filter(|r| r.0 == 1.0).map(|r| r.2).collect();
    assert_eq!(by_omega.len(), 5, "{sweep:?}");
    assert!(
        by_omega.windows(2).all(|w| w[1] > w[0] + 1.0),
        "t5 over rω = 1, 1.5, 2, 3, 4: {by_omega:?}"
    );
    assert!(md.contains("the **cross-track** mode holds t5"), "{md}");
    for png in ["error.png", "vc.png"] {
        let img = image::open(out.join(png)).unwrap();
        assert!(img.width() >= 800 && img.height() >= 400, "{png}");
    }
}
