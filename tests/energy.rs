//! The energy model (src/model/energy.rs) and the reserve failsafe (src/sim/battery.rs): a
//! hovering drone draws the hover power worked out by hand, on both backends; a small
//! battery runs down to its reserve when the hand calculation says and the drone lands
//! where it is; a published drone's endurance comes out of its published parameters; an
//! impossible power train names file, line and key.

mod common;
use swarmlight::model::energy::J_PER_WH;
use swarmlight::show::file::Show;
use swarmlight::sim::cpu::CpuBackend;
use swarmlight::sim::gpu::GpuBackend;
use swarmlight::sim::{run, Backend, RunOptions, Scenario, VehicleSpec};

/// A lone multirotor flying a straight line at `speed` m/s at 30 m for `duration` s, with
/// `vehicle` keys added to its `[vehicle]`.
fn lone(vehicle: &str, speed: f64, duration: f64) -> Scenario {
    common::offsets_scenario(vehicle, &[[0.0; 3]], [speed, 0.0, 0.0], [0.0; 3], duration)
}

/// The show drone's hover power by hand: `T = 0.28 · 9.81 N` on `A = 4 π 0.0762² m²`,
/// `T^{3/2} / sqrt(2 ρ A)` = 10.77 W ideal, over FM 0.55 and η 0.70, plus 4 W avionics.
fn hover_w_by_hand() -> f64 {
    let t: f64 = 0.28 * 9.81;
    let a = 4.0 * std::f64::consts::PI * 0.0762f64.powi(2);
    t.powf(1.5) / (2.0 * 1.225 * a).sqrt() / (0.55 * 0.70) + 4.0
}

/// A drone hovering in calm air for 60 s draws 60 s of the hand-worked hover power (31.97
/// W: 1,918 J) to 1e-9 on the CPU (its thrust is its weight to rounding) and to 1e-4 on the
/// GPU (measured 2.4e-5: an f32 sum of 3,000 periods of 0.64 J rounds each by at most half
/// an ulp of 1,918 J, 6e-5 J, 0.18 J or 9.4e-5 in all); a planted factor 0.9 in the figure
/// of merit misses by 10 %.
#[test]
fn a_hovering_drone_draws_the_hover_power() {
    let sc = lone("", 0.0, 60.0);
    let VehicleSpec::Multirotor(m) = sc.vehicle else {
        unreachable!()
    };
    let expect = hover_w_by_hand() * 60.0;
    let mut cpu = CpuBackend::new(sc.swarm(m), false);
    cpu.advance(3000, &mut Vec::new()).unwrap();
    let e = cpu.energies().unwrap().unwrap()[0];
    assert!((e - expect).abs() < 1e-9 * expect, "{e} vs {expect}");
    if let Some(ctx) = common::gpu("energy on the GPU") {
        let mut gpu = GpuBackend::new(sc.swarm(m), ctx).unwrap();
        gpu.advance(3000, &mut Vec::new()).unwrap();
        let g = gpu.energies().unwrap().unwrap()[0];
        assert!((g - expect).abs() < 1e-4 * expect, "{g} vs {expect}");
    }
}

/// A 2 Wh battery with a 20 % reserve: 1.6 Wh (5,760 J) usable, at the hover power gone
/// after 5,760 / 31.97 = 180.2 s. The reserve failsafe lands the drone at the first battery
/// read past it (once a second: by 181 s); it comes down 30 m at 3 m/s (about 10 s, 320 J
/// or 4.4 % of the battery) and rests there, disarmed, with 15-16 % left (measured: 15.2
/// %): the battery item fails. A failsafe that never fires leaves the drone in the air.
#[test]
fn a_drone_that_reaches_its_reserve_lands_where_it_is() {
    let sc = lone("battery_wh = 2.0\nreserve_pct = 20.0", 0.0, 200.0);
    let VehicleSpec::Multirotor(m) = sc.vehicle else {
        unreachable!()
    };
    let at = 1.6 * J_PER_WH / hover_w_by_hand();
    assert!((at - 180.2).abs() < 0.05, "{at}");
    let mut be = CpuBackend::new(sc.swarm(m), true);
    let out = run(&sc, &mut be, &RunOptions::default()).unwrap();
    let b = out.metrics.battery.expect("a battery report");
    assert_eq!(b.reserve_landings.len(), 1, "{b:?}");
    let t = b.reserve_landings[0].t_s;
    assert!(
        t >= at && t <= at + 1.0 + 1e-9,
        "landed at {t}, reserve at {at}"
    );
    let z = be.positions().unwrap()[0].z;
    assert!(z.abs() < 0.01, "on the ground at the end: z = {z}");
    eprintln!(
        "reserve at {at:.2} s, landed from {t:.1} s with {:.2} % left",
        b.lowest_left_pct
    );
    assert!(
        b.lowest_left_pct < 16.5 && b.lowest_left_pct > 14.5,
        "{b:?}"
    );
    assert!(!swarmlight::show::safety::battery_item(&b).ok);
}

/// The DJI Mini 2 as DJI publishes it (dji.com/mini-2/specs: 249 g, 4726F propellers of 4.7
/// inches, a 2,250 mAh 7.7 V battery of 17.32 Wh, "max flight time 31 minutes, measured
/// while flying at 17 kph in windless conditions"), with our default figure of merit, drive
/// efficiency and avionics: flown at 17 km/h for 60 s, its mean power spends the battery
/// in 29.3 min (measured: 35.47 W), 5 % short of the published 31 min. By hand: `T^{3/2}/sqrt(2 ρ A)`
/// = 11.53 W ideal over 0.385 = 29.95 W, parasite ½ ρ 0.015 4.72³ / 0.7 = 1.38 W, 4 W
/// avionics: 35.3 W, 29.4 min. Within 15 % of the published figure: the model's constants
/// are estimates (the figure of merit alone spans 0.5-0.65).
#[test]
fn a_published_drone_flies_about_as_long_as_its_maker_says() {
    let sc = lone(
        "mass_kg = 0.249\nrotor_diameter_m = 0.1194\nbattery_wh = 17.32\nreserve_pct = 0.0",
        17.0 / 3.6,
        60.0,
    );
    let VehicleSpec::Multirotor(m) = sc.vehicle else {
        unreachable!()
    };
    let mut be = CpuBackend::new(sc.swarm(m), false);
    // From cruise: the first 10 s accelerate to the line's speed.
    be.advance(500, &mut Vec::new()).unwrap();
    let e0 = be.energies().unwrap().unwrap()[0];
    be.advance(2500, &mut Vec::new()).unwrap();
    let e1 = be.energies().unwrap().unwrap()[0];
    let p = (e1 - e0) / 50.0;
    let minutes = 17.32 * J_PER_WH / p / 60.0;
    eprintln!("DJI Mini 2 at 17 km/h: {p:.2} W, {minutes:.1} min (published 31)");
    assert!((minutes - 31.0).abs() < 0.15 * 31.0, "{minutes}");
}

/// An impossible power train, or a vertical minimum below the drone's size, is refused with
/// its file, line and key.
#[test]
fn an_impossible_battery_names_its_key() {
    let base = "name = \"b\"\n[drones]\ncount = 4\nbattery_wh = 11.1\n[[scene]]\nformation = { kind = \"grid\", spacing_m = 4.0 }\ncenter = [0.0, 0.0, 20.0]\n";
    let path = common::asset("shows/test.toml");
    for (from, to, key, says) in [
        (
            "battery_wh = 11.1",
            "battery_wh = 0.0",
            "drones.battery_wh",
            "",
        ),
        (
            "battery_wh = 11.1",
            "battery_wh = -2.0",
            "drones.battery_wh",
            "",
        ),
        (
            "battery_wh = 11.1",
            "reserve_pct = 100.0",
            "drones.reserve_pct",
            "0 <= reserve < 100",
        ),
        (
            "battery_wh = 11.1",
            "reserve_pct = -1.0",
            "drones.reserve_pct",
            "",
        ),
        (
            "battery_wh = 11.1",
            "figure_of_merit = 1.5",
            "drones.figure_of_merit",
            "(0, 1]",
        ),
        (
            "battery_wh = 11.1",
            "figure_of_merit = 0.0",
            "drones.figure_of_merit",
            "",
        ),
        (
            "battery_wh = 11.1",
            "drive_efficiency = 2.0",
            "drones.drive_efficiency",
            "(0, 1]",
        ),
        (
            "battery_wh = 11.1",
            "rotor_diameter_m = 0.5",
            "drones.rotor_diameter_m",
            "size_m",
        ),
    ] {
        let text = base.replace(from, to);
        let needle = to.split(" =").next().unwrap();
        common::assert_invalid_at(Show::from_toml(&text, &path), &text, key, needle, says);
    }
    // A vertical minimum below the drone's size (0.38 m): drones that far apart touch.
    let text = format!("{base}[limits]\nmin_vertical_m = 0.2\n");
    common::assert_invalid_at(
        Show::from_toml(&text, &path),
        &text,
        "limits.min_vertical_m",
        "min_vertical_m",
        "below the drone's size",
    );
}

/// `show` writes each drone's planned power and energy (`power_w,energy_wh`) beside its
/// trajectory: on `first_show` the planned energy of the fleet is within 3 % of what the
/// flight drew (measured: 1.181 against 1.194 Wh a drone, the flight's tracking and its
/// cascade's own motion costing the rest), every hold draws the hover power (to the
/// export's 1 mW), the energy never falls, and a drone on the ground draws nothing.
#[test]
fn the_export_has_each_drones_power_and_energy() {
    let dir = tempfile::tempdir().unwrap();
    let show = common::asset("shows/first_show.toml");
    common::cli_ok([
        "show".as_ref(),
        show.as_os_str(),
        "--out".as_ref(),
        dir.path().as_os_str(),
        "--backend".as_ref(),
        "cpu".as_ref(),
        "--export-dt".as_ref(),
        "0.5".as_ref(),
    ]);
    let m = common::json(dir.path().join("metrics.json"));
    let flown = m["battery"]["used_mean_wh"].as_f64().unwrap();
    let hover = hover_w_by_hand();
    let mut planned = 0.0;
    let mut holds = 0;
    for i in 0..64 {
        let text =
            std::fs::read_to_string(dir.path().join(format!("trajectories/drone_{i:05}.csv")))
                .unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("t,x,y,z,r,g,b,power_w,energy_wh"));
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect();
        for w in rows.windows(3) {
            assert!(
                w[1][8] >= w[0][8],
                "drone {i}: energy falls at t = {}",
                w[1][0]
            );
            if w[1][3] == 0.0 {
                assert_eq!(w[1][7], 0.0, "drone {i} on the ground at t = {}", w[1][0]);
            }
            // A hold: the same position three rows running, in the air.
            if w[0][1..4] == w[1][1..4] && w[1][1..4] == w[2][1..4] && w[1][3] > 0.0 {
                assert!((w[1][7] - hover).abs() < 2e-3, "drone {i}: {} W", w[1][7]);
                holds += 1;
            }
        }
        planned += rows.last().unwrap()[8] / 64.0;
    }
    assert!(holds > 64, "{holds}");
    assert!(
        (planned - flown).abs() < 0.03 * flown,
        "{planned} vs {flown}"
    );
}
