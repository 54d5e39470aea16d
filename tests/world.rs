//! The world in flight: steady wind and integral action, link drops on the 10k lattice,
//! failures, position error — measured as a user would read them from metrics.json.

mod common;

use common::{fly, multirotor_lattice, parse};

/// Seven multirotors in a horizontal hexagon holding station (default PH gains: k1 = 0.08,
/// r = 1) in a steady wind along x.
fn hexagon_in_wind(ki: f64, wind: f64, duration: f64) -> String {
    format!(
        r#"
[sim]
duration_s = {duration}
telemetry_every = 25
[vehicle]
kind = "multirotor"
[controller]
kind = "ph"
ki = {ki}
[graph]
kind = "k_nearest"
k = 3
[leader]
kind = "hold"
position = [0.0, 0.0, 60.0]
[formation]
kind = "hexagon"
count = 7
radius_m = 10.0
plane = "horizontal"
[wind]
mean_mps = [{wind}, 0.0, 0.0]
"#
    )
}

/// The show drone's autopilot (PX4's cascade) integrates a steady wind away: the hexagon
/// holds station in 6 m/s with or without the formation's own integral action, and the
/// checked Hamiltonian (with the autopilot's mismatch as its allowance) never rises beyond
/// it. (The old first-order autopilot left the formation law an offset of
/// `Kp⁻¹ c_d w` = 22.5 m here: the wind was the law's to remove.)
#[test]
fn the_autopilot_removes_the_steady_wind_offset_and_h_never_rises() {
    let off = fly(&parse(&hexagon_in_wind(0.0, 6.0, 300.0)).unwrap(), false).metrics;
    let with = fly(&parse(&hexagon_in_wind(1.0, 6.0, 300.0)).unwrap(), false).metrics;
    println!(
        "steady offset: {:.6} m without ki, {:.6} m with ki = 1; H kind '{}', violations {} / {}, saturated {} / {}",
        off.steady_state_error_m, with.steady_state_error_m, with.hamiltonian_kind,
        off.hamiltonian_violations, with.hamiltonian_violations,
        off.hamiltonian_saturated_steps, with.hamiltonian_saturated_steps
    );
    // A centimetre: what RTK fixed resolves; the wind's 1.2 m/s² of drag is carried by the
    // autopilot's integrator.
    for m in [&off, &with] {
        assert!(m.steady_state_error_m < 0.01, "{}", m.steady_state_error_m);
        assert!(m.hamiltonian_judged, "{:?}", m.hamiltonian_note);
        assert!(
            m.hamiltonian_monotone,
            "{}: {} violations, worst excess {}",
            m.hamiltonian_kind, m.hamiltonian_violations, m.hamiltonian_max_excess
        );
        // most periods judged: a check that skips everything proves nothing
        assert!(m.hamiltonian_saturated_steps * 10 < m.steps);
    }
    assert!(with.hamiltonian_kind.starts_with("extended"));
}

#[test]
fn link_drops_up_to_30_percent_on_the_10k_lattice_still_converge() {
    let text = multirotor_lattice(10_000, 30.0)
        .replace("[initial]", "[faults]\nlink_drop = 0.3\n[initial]");
    let sc = parse(&text).unwrap();
    assert_eq!(sc.components, 1, "the union graph is connected");
    let m = fly(&sc, true).metrics;
    println!(
        "30 % drops: t5 {:?} s, final E {:.4} m (E0 {:.3}), dropped {:.4}, lambda2_min {:?}, components_max {:?}, samples {:?}",
        m.t5_s, m.final_max_error_m, m.initial_max_error_m, m.links_dropped_fraction,
        m.lambda2_min, m.components_max, m.live_graph_samples
    );
    assert!(m.t5_s.is_some(), "the formation converged");
    assert!((m.links_dropped_fraction - 0.3).abs() < 0.01);
    assert!(m.lambda2_min.is_some() && m.components_max.is_some());
    assert!(!m.hamiltonian_judged);
}

#[test]
fn a_failed_drone_falls_to_the_ground_and_its_neighbours_let_it_go() {
    let text = hexagon_in_wind(0.0, 0.0, 45.0).replace(
        "[wind]",
        "[faults]\ndrones = [{ id = 3, at_s = 5.0, mode = \"fall\" }, { id = 5, at_s = 8.0, mode = \"land\" }]\n[wind]",
    );
    let m = fly(&parse(&text).unwrap(), false).metrics;
    assert_eq!(m.failed_drones.len(), 2);
    let fall = &m.failed_drones[0];
    assert_eq!((fall.drone, fall.mode.as_str()), (3, "fall"));
    assert!((fall.time_s - 5.0).abs() < 1e-9);
    assert!(
        fall.final_position_m[2].abs() < 1e-9,
        "on the ground: {:?}",
        fall.final_position_m
    );
    let land = &m.failed_drones[1];
    assert!(land.final_position_m[2].abs() < 1e-9);
    // Landing from 60 m at 2 m/s takes 30 s (8 s -> 38 s): down before the end at 45 s.
    assert!(m.closest_to_failed_m.is_some());
    // the healthy five stay in formation (the failed ones are not in E)
    assert!(
        m.final_max_error_m < 0.01,
        "healthy drones' error {}",
        m.final_max_error_m
    );
}

#[test]
fn the_windy_demo_show_names_its_failed_drone_and_time() {
    use swarmlight::show::{file::Show, fly, plan};
    let sh = Show::from_file(common::asset("shows/demo_100_windy.toml")).unwrap();
    let p = plan::plan(&sh).unwrap();
    let sc = fly::scenario(&sh, &p).unwrap();
    let m = fly(&sc, true).metrics;
    assert_eq!(m.failed_drones.len(), 1);
    let f = &m.failed_drones[0];
    assert_eq!((f.drone, f.mode.as_str()), (42, "fall"));
    assert!((f.time_s - 40.0).abs() < 1e-9);
    assert!(f.final_position_m[2].abs() < 1e-9, "it fell to the ground");
    let summary = swarmlight::report::summary(&m);
    assert!(
        summary.contains("failure: drone 42 at 40.00 s (fall)"),
        "{summary}"
    );
    assert!(summary.contains("wind 6.0 m/s") && summary.contains("rtk_float"));
    assert!(!m.hamiltonian_judged);
    // The filter acts all show long here (its distance, kept at 3.25 m, under the logo's
    // 3.30 m spacing, with RTK float's 0.3 m of error) and pushes drones off their places;
    // the law's integrator holds beyond the drone's integral range, so none winds up.
    // Measured 8.3 m worst (drone 99's climb off the takeoff grid at t = 4.7 s). Planted
    // (no hold beyond the range): one drone swings through the wall's plane with a growing
    // amplitude, 150 m.
    assert!(m.filter_periods > 100, "{}", m.filter_periods);
    assert!(m.worst_error_m < 15.0, "worst error {} m", m.worst_error_m);
    assert!(
        m.final_max_error_m < 5.0,
        "final error {} m",
        m.final_max_error_m
    );
}

/// A show of 300 drones (sphere, then HELLO) in a 5 m/s wind with integral action, flown by
/// a weak drone (25° of tilt, thrust 1.5 × its weight) so its transitions saturate the
/// thrust hundreds of times (762 periods measured). Every integrator (the law's, the
/// autopilot's and its setpoints) holds while the thrust saturates: E ends at 0.25 m.
/// Planted: the autopilot's integrators running on through saturation, E ends at 422 m.
#[test]
fn integral_action_does_not_wind_up_when_commands_saturate() {
    use swarmlight::show::{file::Show, fly, plan};
    let text = r#"
name = "windup"
[drones]
count = 300
tilt_max_deg = 25.0
thrust_to_weight = 1.5
[limits]
a_max = 3.0
[controller]
ki = 0.8
[wind]
mean_mps = [4.0, -3.0, 0.0]
[[scene]]
formation = { kind = "sphere", radius_m = 30.0 }
center = [0.0, 0.0, 70.0]
hold_s = 5.0
[[scene]]
formation = { kind = "text", text = "HELLO", height_m = 60.0 }
center = [0.0, 0.0, 80.0]
plane = "vertical"
hold_s = 5.0
"#;
    let sh = Show::from_toml(text, std::path::Path::new("windup.toml")).unwrap();
    let p = plan::plan(&sh).unwrap();
    let m = fly(&fly::scenario(&sh, &p).unwrap(), true).metrics;
    println!(
        "windup show: E final {:.4} m, saturated periods {}, H {:.3e} -> {:.3e}",
        m.final_max_error_m,
        m.hamiltonian_saturated_steps,
        m.hamiltonian_initial,
        m.hamiltonian_final
    );
    assert!(
        m.hamiltonian_saturated_steps > 100,
        "the test must saturate"
    );
    assert!(
        m.final_max_error_m < 0.5,
        "E ends at {} m",
        m.final_max_error_m
    );
}
