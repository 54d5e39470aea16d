//! H_d at its rounding floor: a show whose transitions run 1.4 km tracks its plan so closely
//! that H_d decays to ~1e-22, where the rounding of the references (not of the control
//! points) is what moves it; the ZOH bound's rounding allowance must cover it, or a
//! designer's show reads "H_d monotone: NO" for the arithmetic alone.

mod common;
use common::asset;
use swarmlight::show::file::Show;
use swarmlight::show::{fly, plan::plan};
use swarmlight::sim::{run, RunOptions};

/// 64 drones out to a 1.4 km ring and back to a 40 m one, calm, the filter on (its default).
const KM_SHOW: &str = r#"
name = "km"
[drones]
count = 64
[limits]
min_distance_m = 3.0
ceiling_m = 150.0
[[scene]]
name = "wide"
formation = { kind = "ring", radius_m = 1400.0 }
center = [0.0, 0.0, 90.0]
plane = "horizontal"
transition_s = "auto"
hold_s = 10.0
[[scene]]
name = "small"
formation = { kind = "ring", radius_m = 40.0 }
center = [0.0, 0.0, 60.0]
plane = "horizontal"
transition_s = "auto"
hold_s = 10.0
"#;

#[test]
fn km_transitions_at_the_rounding_floor_keep_h_d_within_its_bound() {
    let sh = Show::from_toml(KM_SHOW, &asset("shows/km.toml")).unwrap();
    let p = plan(&sh).unwrap();
    let sc = fly::scenario(&sh, &p).unwrap();
    let mut be = sc.cpu_backend(Some(true));
    let out = run(&sc, be.as_mut(), &RunOptions::default()).unwrap();
    let m = &out.metrics;
    // The regime this test is about: mid-transition H_d reaches the rounding floor
    // (1e-22 here; 1e-18 leaves room), so rounding, not the dynamics, moves it.
    let floor = out
        .telemetry
        .iter()
        .filter(|s| s.rec.t > 100.0 && s.rec.t < 190.0)
        .map(|s| s.rec.h_d)
        .fold(f64::INFINITY, f64::min);
    assert!(
        floor < 1e-18,
        "H_d never reached the rounding floor: {floor:e}"
    );
    // Without the references' rounding in the allowance this run had 45 violations,
    // the largest 4.5e-23 over the bound.
    assert!(
        m.hamiltonian_monotone,
        "{} violations, largest excess {:e}",
        m.hamiltonian_violations, m.hamiltonian_max_excess
    );
}
