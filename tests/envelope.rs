//! `swarmlight envelope`: per direction, the highest wind that holds holds when its seeds are
//! flown again as a verdict at that wind, and the next speed fails; the CLI writes its three
//! files and refuses bad grids.

mod common;
use common::asset;
use swarmlight::show::{envelope, open, plan, verdict};

#[test]
fn the_highest_holding_wind_holds_and_the_next_fails() {
    let out = std::env::temp_dir().join(format!("swarmlight_envelope_{}", std::process::id()));
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlight"))
        .args(["envelope", asset("shows/first_show.toml").to_str().unwrap()])
        .args(["--site", asset("sites/lakeside.toml").to_str().unwrap()])
        .args(["--wind-at", "10", "--turbulence", "light", "--seeds", "3"])
        .args(["--from", "90", "--speeds", "6:14:2", "--quiet", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{text}");
    for f in ["envelope.json", "envelope.md", "envelope.png"] {
        assert!(out.join(f).exists(), "{f}: {text}");
    }
    let e = common::json(out.join("envelope.json"));
    let d = &e["directions"][0];
    let high = d["highest_holding_mps"].as_f64().expect("some speed holds");
    let next = d["first_failing_mps"]
        .as_f64()
        .expect("some speed fails by 14 m/s");
    eprintln!(
        "from 90°: holds {high} m/s, fails {next} m/s: {}",
        d["failed_because"]
    );
    assert!((next - high - 2.0).abs() < 1e-9);
    // Flown again as a verdict (the same plan, the same seeds).
    let fly = |speed: f64| {
        let base = open::open(&asset("shows/first_show.toml"), &Default::default()).unwrap();
        let flags = open::WorldFlags {
            site: Some(asset("sites/lakeside.toml")),
            wind: Some(envelope::wind_vector(&base, 90.0, speed).to_vec()),
            wind_at: Some(10.0),
            turbulence: Some("light".into()),
            keep_plan: true,
            ..Default::default()
        };
        let sh = open::open(&asset("shows/first_show.toml"), &flags).unwrap();
        let p = plan::plan(&sh).unwrap();
        let seeds: Vec<u64> = (0..3).map(|k| sh.seed + k).collect();
        let (fl, _, _) = verdict::fly_list(&sh, &p, &seeds, 2, "cpu", &|_| {}).unwrap();
        fl.iter()
            .filter_map(|f| envelope::fails(f, sh.limits.min_distance_m))
            .collect::<Vec<_>>()
    };
    assert!(fly(high).is_empty(), "{:?}", fly(high));
    assert!(!fly(next).is_empty());
    // A bad grid: nothing written, exit 2.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlight"))
        .args(["envelope", asset("shows/first_show.toml").to_str().unwrap()])
        .args(["--speeds", "8:4:1", "--out"])
        .arg(out.join("bad"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--speeds"));
    assert!(!out.join("bad").exists());
}
