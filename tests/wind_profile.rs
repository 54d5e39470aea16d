//! Wind as the operator measures it: 6 m/s on an anemometer at 10 m becomes, by the power
//! law, the wind each drone meets at its own height (about 8.4 m/s at 110 m with exponent
//! 0.14) on both backends, and the planner's tilt check meets the same; a bad reference
//! height, exponent or terrain is refused naming its line.

mod common;
use glam::DVec3;
use swarmlight::show::{file::Show, fly, plan, safety, wind_fit};
use swarmlight::sim::scenario::VehicleSpec;
use swarmlight::sim::Backend;

/// A 16-drone grid held at 110 m in a 6 m/s west wind measured at 10 m; `wind_extra` adds
/// keys to `[wind]`.
fn show_at_110(wind_extra: &str) -> String {
    format!(
        r#"name = "ground_wind"
[drones]
count = 16
[limits]
min_distance_m = 3.0
ceiling_m = 150.0
[[scene]]
name = "grid"
formation = {{ kind = "grid", spacing_m = 6.0 }}
center = [0.0, 0.0, 110.0]
plane = "horizontal"
transition_s = "auto"
hold_s = 20.0
[safety]
filter = "none"
[wind]
mean_mps = [6.0, 0.0, 0.0]
{wind_extra}
"#
    )
}

/// The profile's wind at height `z`: 6 m/s at 10 m, exponent 0.14.
fn expected(z: f64) -> f64 {
    6.0 * (z.max(1.0) / 10.0).powf(0.14)
}

#[test]
fn a_ground_wind_becomes_the_wind_at_each_drone_height_on_both_backends() {
    let text = show_at_110("measured_at_m = 10.0\nexponent = 0.14");
    let sh = Show::from_toml(&text, std::path::Path::new("ground_wind.toml")).unwrap();
    let p = plan::plan(&sh).unwrap();
    let sc = fly::scenario(&sh, &p).unwrap();
    // Fly into the middle of the hold at 110 m.
    let hold = p
        .segments
        .iter()
        .find(|s| s.from == s.to && s.t0 > 0.0)
        .unwrap();
    let steps = ((0.5 * (hold.t0 + hold.t1)) * sc.control_rate) as usize;
    let VehicleSpec::Multirotor(m) = sc.vehicle else {
        unreachable!()
    };
    let mut cpu = swarmlight::sim::cpu::CpuBackend::new(sc.swarm(m), true);
    let mut rc = Vec::new();
    cpu.advance(steps, &mut rc).unwrap();
    let check = |label: &str, pos: &[DVec3], winds: &[DVec3], tol: f64| {
        let mut worst = 0.0f64;
        for (p, w) in pos.iter().zip(winds) {
            assert!(
                (p.z - 110.0).abs() < 1.0,
                "{label}: a drone at {:.2} m",
                p.z
            );
            // The wind was taken at the step's start: a hovering drone moves millimetres.
            worst = worst.max((w.x - expected(p.z)).abs());
            assert!(w.y.abs() < tol && w.z.abs() < tol, "{label}: {w:?}");
        }
        println!("{label}: wind at 110 m {:.3} m/s (6 m/s at 10 m), worst off the profile {worst:.1e} m/s", winds[0].x);
        assert!(
            (winds[0].x - 8.39).abs() < 0.02,
            "{label}: {:.3}",
            winds[0].x
        );
        assert!(worst < tol, "{label}: {worst:.2e} off the power law");
    };
    let pos = cpu.positions().unwrap();
    check("cpu", &pos, &cpu.winds(), 1e-3);
    if let Some(ctx) = common::gpu("ground wind") {
        let mut g = swarmlight::sim::gpu::GpuBackend::new(sc.swarm(m), ctx).unwrap();
        let mut rg = Vec::new();
        g.advance(steps, &mut rg).unwrap();
        let pos = g.positions().unwrap();
        let winds = g.winds().unwrap();
        // f32 on the GPU: a thousandth of a m/s.
        check("gpu", &pos, &winds, 2e-3);
    }
}

#[test]
fn the_planner_meets_the_wind_at_the_show_height_not_the_anemometer_s() {
    let item = |text: &str| {
        let sh = Show::from_toml(text, std::path::Path::new("ground_wind.toml")).unwrap();
        let p = plan::plan(&sh).unwrap();
        let mut rep = safety::check_plan(&p, &sh.limits);
        wind_fit::check(&sh, &p, &mut rep);
        let it = rep
            .items
            .into_iter()
            .find(|i| i.name.starts_with("tilt in this wind"));
        (it.unwrap().worst, sh.wind_plan.unwrap())
    };
    let (profiled, w) = item(&show_at_110("measured_at_m = 10.0\nexponent = 0.14"));
    let (flat, _) = item(&show_at_110(""));
    // Holding at 110 m in the profile's 8.39 m/s is the floor of the profiled plan's tilt.
    let hold = w.tilt_deg(DVec3::ZERO, DVec3::ZERO, 110.0);
    let flat_hold = w.tilt_deg(DVec3::ZERO, DVec3::ZERO, 10.0);
    println!("tilt: profiled plan {profiled:.2}°, holding at 110 m {hold:.2}°; 6 m/s everywhere {flat:.2}°, holding {flat_hold:.2}°");
    assert!(profiled >= hold - 1e-9 && hold > flat_hold + 1.0);
    assert!(profiled > flat + 1.0, "{profiled} vs {flat}");
}

#[test]
fn a_bad_profile_is_refused_with_its_line() {
    let open = |text: &str| Show::from_toml(text, std::path::Path::new("ground_wind.toml"));
    for (extra, key, needle, says) in [
        (
            "measured_at_m = 0.0",
            "wind.measured_at_m",
            "measured_at_m",
            "> 0",
        ),
        (
            "measured_at_m = -10.0",
            "wind.measured_at_m",
            "measured_at_m",
            "> 0",
        ),
        (
            "measured_at_m = 10.0\nexponent = 0.9",
            "wind.exponent",
            "exponent",
            "[0.05, 0.6]",
        ),
        (
            "measured_at_m = 10.0\nexponent = 0.0",
            "wind.exponent",
            "exponent",
            "[0.05, 0.6]",
        ),
        (
            "measured_at_m = 10.0\nterrain = \"moon\"",
            "wind.terrain",
            "terrain",
            "open",
        ),
        (
            "exponent = 0.2",
            "wind.exponent",
            "exponent",
            "needs wind.measured_at_m",
        ),
        (
            "measured_at_m = 10.0\nterrain = \"open\"\nexponent = 0.2",
            "wind.exponent",
            "exponent",
            "not both",
        ),
    ] {
        let text = show_at_110(extra);
        common::assert_invalid_at(open(&text), &text, key, needle, says);
    }
}
