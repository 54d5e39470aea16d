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
        let seeds: Vec<u64> = (0..3).map(|k| sh.sim.seed + k).collect();
        let (fl, _, _) = verdict::fly_list(
            &sh,
            &p,
            &seeds,
            verdict::FlyOn {
                threads: 2,
                backend: "cpu",
                worlds: 0,
            },
            &|_| {},
        )
        .unwrap();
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

/// The envelope on a cluster: directions in slices (`--index`, or the scheduler's
/// variable), each cell kept as it ends; a slice killed part-way flies only its missing
/// cells when run again; `--collect` refuses while cells are missing and then gives the
/// envelope of one local run, cell for cell; a task with other flags refuses the folder.
#[test]
fn an_envelope_in_slices_resumes_and_collects_to_the_local_one() {
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_swarmlight");
    let show = asset("shows/first_show.toml");
    let site = asset("sites/lakeside.toml");
    let envelope = |out: &std::path::Path, extra: &[&str], env: Option<(&str, &str)>| {
        let mut c = std::process::Command::new(bin);
        c.arg("envelope").arg(&show).arg("--site").arg(&site);
        c.args(["--wind-at", "10", "--turbulence", "light", "--seeds", "2"]);
        c.args(["--speeds", "8:12:2", "--backend", "cpu", "--quiet", "--out"]);
        c.arg(out).args(extra);
        c.env_remove("SLURM_ARRAY_TASK_ID")
            .env_remove("JOB_COMPLETION_INDEX");
        if let Some((k, v)) = env {
            c.env(k, v);
        }
        let o = c.output().unwrap();
        let text =
            String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
        (o.status.code(), text)
    };
    let collect = |out: &std::path::Path| {
        let o = std::process::Command::new(bin)
            .args(["envelope", "--collect"])
            .arg(out)
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).to_string(),
        )
    };
    let (local, sliced) = (dir.path().join("local"), dir.path().join("sliced"));
    let (code, text) = envelope(&local, &[], None);
    assert!(matches!(code, Some(0) | Some(3)), "{text}");
    let (code, text) = envelope(&sliced, &["--index", "0", "--chunk", "3"], None);
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("directions 0..=2 of 8 (--index)"), "{text}");
    let (code, text) = envelope(
        &sliced,
        &["--chunk", "3"],
        Some(("JOB_COMPLETION_INDEX", "1")),
    );
    assert_eq!(code, Some(0), "{text}");
    assert!(
        text.contains("directions 3..=5 of 8 (JOB_COMPLETION_INDEX)"),
        "{text}"
    );
    // Slice 2 not run yet: collect names a missing cell, writes nothing.
    let (code, err) = collect(&sliced);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("not flown yet") && err.contains("from 270°"),
        "{err}"
    );
    assert!(!sliced.join("envelope.json").exists());
    let (code, text) = envelope(
        &sliced,
        &["--chunk", "3"],
        Some(("SLURM_ARRAY_TASK_ID", "2")),
    );
    assert_eq!(code, Some(0), "{text}");
    // Killed part-way: slice 0 lost its last cell; run again, it flies that one only.
    let mut cells: Vec<_> = std::fs::read_dir(sliced.join("cells"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("from_045")
        })
        .collect();
    cells.sort();
    let lost = cells.pop().unwrap();
    std::fs::remove_file(&lost).unwrap();
    let (code, text) = envelope(&sliced, &["--index", "0", "--chunk", "3"], None);
    assert_eq!(code, Some(0), "{text}");
    let n: usize = (0..3)
        .map(|k| {
            let d = &common::json(local.join("envelope.json"))["directions"][k];
            d["cells"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|c| !c["holds"].is_null())
                .count()
        })
        .sum();
    assert!(
        text.contains(&format!("{} of {n} cells read back", n - 1)) && text.contains("1 flown now"),
        "{} lost; {text}",
        lost.display()
    );
    let (code, err) = collect(&sliced);
    assert!(matches!(code, Some(0) | Some(3)), "{err}");
    let (a, b) = (
        common::json(local.join("envelope.json")),
        common::json(sliced.join("envelope.json")),
    );
    assert_eq!(a["directions"], b["directions"]);
    assert_eq!(a["flights"], b["flights"]);
    for f in ["envelope.md", "envelope.png", "site.png"] {
        assert!(sliced.join(f).exists(), "{f}");
    }
    // Another envelope's task (another grid) refuses the folder.
    let (code, text) = envelope(&sliced, &["--index", "0", "--from", "45"], None);
    assert_eq!(code, Some(2), "{text}");
    assert!(text.contains("cells of another envelope"), "{text}");
}
