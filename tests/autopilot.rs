//! The show drone in weather, as a designer reads it: a formation holds its track in 8 m/s
//! of wind, an impossible drone or a plan beyond the drone is refused with file, line and
//! key, a formation too dense for RTK float gets its scale factor, the verdict over seeds
//! writes its distribution, and the exported wind is the world's.

mod common;
use common::{assert_invalid_at, asset, json, parse};
use std::process::Command;
use swarmlight::show::file::Show;

/// 100 drones holding a 4 m hexagonal lattice at 60 m (PH k1 = 0.4, r = 1.5: the shipped
/// lattice's gains) for 40 s in `world`.
fn lattice_in(world: &str) -> String {
    format!(
        r#"
[sim]
duration_s = 40.0
seed = 3
telemetry_every = 5
[vehicle]
kind = "multirotor"
[controller]
kind = "ph"
k1 = 0.4
r = 1.5
r_z = 1.5
[graph]
kind = "k_nearest"
k = 6
[leader]
kind = "hold"
position = [0.0, 0.0, 60.0]
[formation]
kind = "hex_lattice"
count = 100
spacing_m = 4.0
{world}
"#
    )
}

/// (worst RMS, worst max) tracking error after `after` s.
fn tracking_after(text: &str, after: f64) -> (f64, f64) {
    let sc = parse(text).unwrap();
    assert!(sc.warnings.is_empty(), "{:?}", sc.warnings);
    let out = common::fly(&sc, true);
    out.records
        .iter()
        .filter(|r| r.t >= after)
        .fold((0.0f64, 0.0f64), |(a, b), r| {
            (a.max(r.e_rms), b.max(r.e_max))
        })
}

/// The issue's targets: steady 8 m/s with RTK fixed, RMS <= 0.1 m after 5 s; with light
/// turbulence, RMS <= 0.3 m and worst <= 1 m (the drones start trimmed for the wind, as in
/// flight before the run). The old first-order autopilot left 2.8 m RMS in such wind.
/// Measured: steady 0.039 m RMS, 0.098 m worst (RTK fixed's own 2 cm + 1 cm error);
/// light turbulence 0.078 m RMS, 0.128 m worst.
#[test]
fn a_formation_holds_its_track_in_8_mps_wind() {
    let steady =
        lattice_in("[wind]\nmean_mps = [8.0, 3.0, 0.0]\n[position_error]\nkind = \"rtk_fixed\"");
    let (rms, worst) = tracking_after(&steady, 5.0);
    eprintln!("steady 8.5 m/s, RTK fixed: RMS {rms:.4} m, worst {worst:.4} m after 5 s");
    assert!(rms <= 0.1, "{rms}");
    let light = lattice_in(
        "[wind]\nmean_mps = [8.0, 3.0, 0.0]\nturbulence = \"light\"\n[position_error]\nkind = \"rtk_fixed\"",
    );
    let (rms, worst) = tracking_after(&light, 5.0);
    eprintln!(
        "8.5 m/s + light turbulence, RTK fixed: RMS {rms:.4} m, worst {worst:.4} m after 5 s"
    );
    assert!(rms <= 0.3, "{rms}");
    assert!(worst <= 1.0, "{worst}");
}

fn show_with(drones: &str, limits: &str) -> String {
    format!(
        "name = \"e\"\n[drones]\ncount = 10\n{drones}\n[limits]\n{limits}\n[[scene]]\nformation = {{ kind = \"ring\", radius_m = 20.0 }}\ncenter = [0.0, 0.0, 30.0]\n"
    )
}

#[test]
fn an_impossible_drone_or_a_plan_beyond_it_is_refused() {
    let p = std::path::Path::new("e.toml");
    for (drones, key, needle, says) in [
        (
            "tilt_max_deg = 90.0",
            "drones.tilt_max_deg",
            "tilt_max_deg",
            "0 < tilt < 90",
        ),
        (
            "thrust_to_weight = 1.0",
            "drones.thrust_to_weight",
            "thrust_to_weight",
            "> 1",
        ),
        ("mass_kg = -0.3", "drones.mass_kg", "mass_kg", "> 0"),
        ("size_m = 0.0", "drones.size_m", "size_m", "> 0"),
        (
            "thrust_min = 0.6",
            "drones.thrust_min",
            "thrust_min",
            "to hover",
        ),
    ] {
        let text = show_with(drones, "");
        assert_invalid_at(Show::from_toml(&text, p), &text, key, needle, says);
    }
    // The plan's limits above the drone's envelope: which is above which.
    let text = show_with("v_max_h = 10.0", "v_max_h = 11.0");
    assert_invalid_at(
        Show::from_toml(&text, p),
        &text,
        "limits.v_max_h",
        "v_max_h = 11.0",
        "above the drone's envelope drones.v_max_h = 10.000",
    );
    let text = show_with("tilt_max_deg = 15.0", "a_max = 4.0");
    assert_invalid_at(
        Show::from_toml(&text, p),
        &text,
        "limits.a_max",
        "a_max = 4.0",
        "g tan(drones.tilt_max_deg) = 2.629",
    );
    // The scenario's [vehicle] takes the same keys, for multirotors only.
    let sc = "[vehicle]\nkind = \"fixed_wing\"\ntau_s = 0.1\n[controller]\nkind = \"ph\"\n[graph]\nkind = \"ring\"\n[leader]\nkind = \"hold\"\n[formation]\nkind = \"hexagon\"\n";
    assert_invalid_at(parse(sc), sc, "vehicle.tau_s", "tau_s", "multirotor");
}

fn run_cli(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_swarmlight"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn seeds_zero_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let show = asset("shows/demo_100.toml");
    let out = run_cli(&[
        "show".as_ref(),
        show.as_os_str(),
        "--out".as_ref(),
        dir.path().as_os_str(),
        "--seeds".as_ref(),
        "0".as_ref(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("--seeds") && err.contains("at least one seed"),
        "{err}"
    );
}

/// A ring 3.49 m apart under RTK float (σ = 0.3 m): the plan must keep 3 + 3 √2 0.3 = 4.27
/// m in that world; validate exits 3 and names the scene and the scale factor, 1.223.
#[test]
fn a_formation_too_dense_for_rtk_float_gets_its_scale_factor() {
    let dir = tempfile::tempdir().unwrap();
    let text = "name = \"dense\"\n[drones]\ncount = 36\n[takeoff]\nspacing_m = 6.0\n[position_error]\nkind = \"rtk_float\"\n[[scene]]\nname = \"ring\"\nformation = { kind = \"ring\", radius_m = 20.0 }\ncenter = [0.0, 0.0, 40.0]\nplane = \"horizontal\"\n";
    let path = dir.path().join("dense.toml");
    std::fs::write(&path, text).unwrap();
    let out = run_cli(&["validate".as_ref(), path.as_os_str()]);
    let said =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{said}");
    let spacing = 2.0 * 20.0 * (std::f64::consts::PI / 36.0).sin();
    let factor = (3.0 + 3.0 * 2f64.sqrt() * 0.3) / spacing;
    assert!(
        said.contains("scene \"ring\"") && said.contains(&format!("by {factor:.3}")),
        "{said}"
    );
    // Calm positioning: the same plan is green.
    std::fs::write(&path, text.replace("rtk_float", "rtk_fixed")).unwrap();
    let out = run_cli(&["validate".as_ref(), path.as_os_str()]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Three seeds of a small show in wind: verdict.json has every seed and a consistent
/// distribution, verdict.md the table, verdict.png the plot.
#[test]
fn the_verdict_over_seeds_writes_its_distribution() {
    let dir = tempfile::tempdir().unwrap();
    let text = "name = \"v\"\n[drones]\ncount = 16\n[takeoff]\nspacing_m = 5.0\n[wind]\nmean_mps = [6.0, 2.0, 0.0]\nturbulence = \"light\"\n[position_error]\nkind = \"rtk_fixed\"\n[[scene]]\nname = \"ring\"\nformation = { kind = \"ring\", radius_m = 15.0 }\ncenter = [0.0, 0.0, 30.0]\nhold_s = 3.0\n";
    let path = dir.path().join("v.toml");
    std::fs::write(&path, text).unwrap();
    let out_dir = dir.path().join("out");
    let out = run_cli(&[
        "show".as_ref(),
        path.as_os_str(),
        "--out".as_ref(),
        out_dir.as_os_str(),
        "--seeds".as_ref(),
        "3".as_ref(),
        "--quiet".as_ref(),
    ]);
    let said = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "{said}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json(out_dir.join("verdict.json"));
    let flights = v["flights"].as_array().unwrap();
    assert_eq!(v["seeds"], 3);
    assert_eq!(flights.len(), 3);
    let seeds: Vec<u64> = flights
        .iter()
        .map(|f| f["seed"].as_u64().unwrap())
        .collect();
    assert_eq!(seeds, [1, 2, 3]);
    let closest: Vec<f64> = flights
        .iter()
        .map(|f| f["closest_m"].as_f64().unwrap())
        .collect();
    let min = closest.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(v["closest_min_m"].as_f64().unwrap(), min);
    assert!(v["closest_median_m"].as_f64().unwrap() >= min);
    // Different seeds fly different winds.
    assert!(
        closest[0] != closest[1] || closest[1] != closest[2],
        "{closest:?}"
    );
    assert_eq!(v["below_min"], 0);
    assert_eq!(v["collided"], 0);
    assert!(
        said.contains("0 of 3 seeds below 3.00 m") && said.contains("no collision"),
        "{said}"
    );
    let md = std::fs::read_to_string(out_dir.join("verdict.md")).unwrap();
    assert_eq!(md.lines().filter(|l| l.starts_with("| ")).count(), 1 + 3);
    let png = image::open(out_dir.join("verdict.png")).unwrap();
    assert_eq!((png.width(), png.height()), (1200, 520));
}

/// The trajectory export in wind carries the wind each drone flew through: its mean is the
/// mean wind, and its spread that of light turbulence at the show's altitude (Dryden at
/// 30 m: sigma_u 1.2 m/s); in calm the columns are absent.
#[test]
fn the_exported_wind_is_the_worlds() {
    let dir = tempfile::tempdir().unwrap();
    let text = "name = \"w\"\n[drones]\ncount = 16\n[takeoff]\nspacing_m = 5.0\n[wind]\nmean_mps = [6.0, 2.0, 0.0]\nturbulence = \"light\"\n[[scene]]\nname = \"ring\"\nformation = { kind = \"ring\", radius_m = 15.0 }\ncenter = [0.0, 0.0, 30.0]\nhold_s = 60.0\n";
    let path = dir.path().join("w.toml");
    std::fs::write(&path, text).unwrap();
    let out_dir = dir.path().join("out");
    common::cli_ok([
        "show".as_ref(),
        path.as_os_str(),
        "--out".as_ref(),
        out_dir.as_os_str(),
        "--quiet".as_ref(),
    ]);
    let csv = std::fs::read_to_string(out_dir.join("trajectories/drone_00003.csv")).unwrap();
    let mut rows = csv.lines();
    assert_eq!(
        rows.next(),
        Some("t,x,y,z,r,g,b,wind_x,wind_y,wind_z,power_w,energy_wh")
    );
    let w: Vec<[f64; 3]> = rows
        .map(|l| {
            let f: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [f[7], f[8], f[9]]
        })
        .collect();
    let n = w.len() as f64;
    let mean: Vec<f64> = (0..3)
        .map(|k| w.iter().map(|v| v[k]).sum::<f64>() / n)
        .collect();
    let sd_x = (w.iter().map(|v| (v[0] - mean[0]).powi(2)).sum::<f64>() / n).sqrt();
    eprintln!("exported wind: mean {mean:?}, sd_x {sd_x:.3} over {n} rows");
    assert!(
        (mean[0] - 6.0).abs() < 1.0 && (mean[1] - 2.0).abs() < 1.0,
        "{mean:?}"
    );
    assert!((0.2..2.5).contains(&sd_x), "{sd_x}");
    // Calm: no wind columns (the power and energy stay).
    std::fs::write(
        &path,
        text.replace(
            "[wind]\nmean_mps = [6.0, 2.0, 0.0]\nturbulence = \"light\"\n",
            "",
        ),
    )
    .unwrap();
    common::cli_ok([
        "show".as_ref(),
        path.as_os_str(),
        "--out".as_ref(),
        out_dir.as_os_str(),
        "--quiet".as_ref(),
    ]);
    let csv = std::fs::read_to_string(out_dir.join("trajectories/drone_00003.csv")).unwrap();
    assert_eq!(csv.lines().next(), Some("t,x,y,z,r,g,b,power_w,energy_wh"));
}
