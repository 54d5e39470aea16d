//! Skybrush CSV in and out: a static formation (`Name,x_m,y_m,z_m,Red,Green,Blue`) as a
//! `points` source; a whole show as per-drone CSVs (folder or zip) imported as a timeline,
//! validated and flown in wind with faults and the filter; the round trip export → import
//! gives the same plan within 1 mm; bad files name the file and line.

mod common;
use common::asset;
use std::io::Write as _;
use std::path::Path;
use swarmlight::show::file::Show;
use swarmlight::show::formation::read_points;
use swarmlight::show::plan::{plan, Plan};
use swarmlight::show::{export, safety};

/// A show file in `dir` that imports `csv` (relative to it), with `extra` sections.
fn timeline_show(dir: &Path, csv: &str, extra: &str) -> swarmlight::Result<Show> {
    let text = format!("name = \"imported\"\n\n[timeline]\ncsv = {csv:?}\n{extra}\n");
    Show::from_toml(&text, &dir.join("imported.toml"))
}

/// The demo's plan exported as Skybrush CSVs into `dir/skybrush`.
fn exported_demo(dir: &Path) -> Plan {
    let sh = Show::from_file(asset("shows/demo_100.toml")).unwrap();
    let p = plan(&sh).unwrap();
    export::write_skybrush_csv(&p, &dir.join("skybrush"), 0.25).unwrap();
    p
}

/// Export → import: the same drones, duration and plan (positions within 1 mm at every
/// sample, colours equal), and exporting the import gives the same files byte for byte.
/// From a zip of the same files, the same plan again.
#[test]
fn round_trip_gives_the_same_plan() {
    let dir = tempfile::tempdir().unwrap();
    let original = exported_demo(dir.path());
    let sh = timeline_show(dir.path(), "skybrush", "").unwrap();
    assert_eq!(sh.drones, original.n);
    let imported = plan(&sh).unwrap();
    assert!((imported.duration_s - original.duration_s).abs() < 1e-3);
    let anim = sh.animation.as_ref().unwrap();
    assert!(anim.times.len() > 600, "{} samples", anim.times.len());
    let mut worst = 0.0f64;
    for &t in &anim.times {
        for i in 0..original.n {
            let d = imported
                .position(i, t)
                .0
                .distance(original.position(i, t).0);
            worst = worst.max(d);
            assert_eq!(
                export::light8(&imported, i, t),
                export::light8(&original, i, t),
                "drone {i} at {t} s"
            );
        }
    }
    println!(
        "round trip: worst position difference {:.3} mm",
        1000.0 * worst
    );
    assert!(worst <= 1e-3, "{worst} m");
    // Again, out of the import: the same bytes.
    export::write_skybrush_csv(&imported, &dir.path().join("again"), 0.25).unwrap();
    for i in [0usize, 42, 99] {
        let name = format!("drone_{i:05}.csv");
        let a = std::fs::read(dir.path().join("skybrush").join(&name)).unwrap();
        let b = std::fs::read(dir.path().join("again").join(&name)).unwrap();
        assert!(a == b, "{name} differs after a second round trip");
    }
    // The same files zipped (in reverse order: the natural order of names decides).
    let zip_path = dir.path().join("show.zip");
    let mut z = zip::ZipWriter::new(std::fs::File::create(&zip_path).unwrap());
    let mut names: Vec<_> = std::fs::read_dir(dir.path().join("skybrush"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    names.sort();
    for p in names.iter().rev() {
        let n = format!("show/{}", p.file_name().unwrap().to_str().unwrap());
        z.start_file(n, zip::write::SimpleFileOptions::default())
            .unwrap();
        z.write_all(&std::fs::read(p).unwrap()).unwrap();
    }
    z.finish().unwrap();
    let zipped = plan(&timeline_show(dir.path(), "show.zip", "").unwrap()).unwrap();
    assert_eq!(zipped.keyframes, imported.keyframes);
}

/// An imported show is validated and flown like a planned one: in 6 m/s wind with RTK-float
/// error, a falling drone and the safety filter, it writes both reports and its metrics.
#[test]
fn an_imported_show_is_validated_and_flown_in_wind() {
    let dir = tempfile::tempdir().unwrap();
    exported_demo(dir.path());
    let windy = std::fs::read_to_string(asset("shows/demo_100_windy.toml")).unwrap();
    let world: String = windy
        .split("[[scene]]")
        .next()
        .unwrap()
        .split("\n[")
        .filter(|s| {
            ["wind]", "position_error]", "faults]"]
                .iter()
                .any(|k| s.starts_with(k))
        })
        .map(|s| format!("\n[{s}"))
        .collect();
    assert!(
        world.contains("mean_mps") && world.contains("fall"),
        "{world}"
    );
    let file = dir.path().join("imported.toml");
    std::fs::write(
        &file,
        format!("name = \"imported_windy\"\n\n[timeline]\ncsv = \"skybrush\"\n{world}\n"),
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlight"))
        .args([
            "show",
            file.to_str().unwrap(),
            "--backend",
            "cpu",
            "--quiet",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    common::assert_verdict(&o);
    let said = String::from_utf8_lossy(&o.stdout);
    let reports = common::json(out.join("safety.json"));
    assert_eq!(reports.as_array().unwrap().len(), 2, "plan and flight");
    let m = common::json(out.join("metrics.json"));
    assert_eq!(m["drones"], 100);
    assert!(m["world_summary"].as_str().unwrap().contains("wind"), "{m}");
    assert_eq!(m["failed_drones"].as_array().unwrap().len(), 1);
    assert!(m["filter"].as_str().unwrap().starts_with("cbf"));
    assert!(said.contains("in the imported animation"), "{said}");
}

/// Bad per-drone files: each error names the file and line, or what differs.
#[test]
fn bad_animations_name_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let case = |files: &[(&str, &str)], extra: &str| -> String {
        let d = dir.path().join("case");
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir(&d).unwrap();
        for (n, text) in files {
            std::fs::write(d.join(n), text).unwrap();
        }
        match timeline_show(dir.path(), "case", extra) {
            Ok(_) => panic!("{files:?} was accepted"),
            Err(e) => e.to_string(),
        }
    };
    let ok = "Time_msec,x_m,y_m,z_m\n0,0,0,0\n1000,0,0,5\n";
    let e = case(
        &[
            ("a.csv", ok),
            ("b.csv", "Time_msec,x_m,y_m,z_m\n0,5,0,0\n1000,5,0\n"),
        ],
        "",
    );
    assert!(e.contains("b.csv:3") && e.contains("3 columns"), "{e}");
    let e = case(
        &[
            ("a.csv", ok),
            ("b.csv", "0,5,0,0\n1000,5,0,2\n1000,5,0,4\n"),
        ],
        "",
    );
    assert!(
        e.contains("b.csv:3") && e.contains("does not increase"),
        "{e}"
    );
    let e = case(&[("a.csv", ok), ("b.csv", "0,5,0,0\n1000,NaN,0,2\n")], "");
    assert!(
        e.contains("b.csv:2") && e.contains("not a finite number"),
        "{e}"
    );
    let e = case(&[("a.csv", ok), ("b.csv", "0,5,0,0\n2000,5,0,2\n")], "");
    assert!(e.contains("spans") && e.contains("the same time"), "{e}");
    let e = case(&[("a.csv", ok), ("b.csv", ok)], "[drones]\ncount = 3\n");
    assert!(
        e.contains("drones.count") && e.contains("holds 2 drones"),
        "{e}"
    );
    let e = case(
        &[
            ("a.csv", ok),
            ("b.csv", "0,5,0,0,255,0,0\n1000,5,0,2,0,0,300\n"),
        ],
        "",
    );
    assert!(e.contains("b.csv:2") && e.contains("outside 0..255"), "{e}");
    let e = case(&[("a.csv", "Time,x,y\n0,0,0\n")], "");
    assert!(e.contains("a.csv:1") && e.contains("header"), "{e}");
    let e = case(&[("notes.txt", "hello")], "");
    assert!(e.contains("no .csv files"), "{e}");
}

/// A static formation in Skybrush's form, with or without its header, as a `points`
/// source: positions and 0..255 colours, in file order.
#[test]
fn skybrush_static_formation_reads_as_points() {
    let dir = tempfile::tempdir().unwrap();
    for header in ["Name,x_m,y_m,z_m,Red,Green,Blue\n", ""] {
        let p = dir.path().join("formation.csv");
        std::fs::write(
            &p,
            format!("{header}Drone 1,0,0,10,255,0,0\nDrone 2,4.5,0,10,0,255,0\nDrone 3,9,0,12.5,0,0,255\n"),
        )
        .unwrap();
        let (pts, cols) = read_points(&p).unwrap();
        assert_eq!(pts.len(), 3, "header {header:?}");
        assert_eq!(pts[2], glam::DVec3::new(9.0, 0.0, 12.5));
        assert_eq!(cols.unwrap()[1], [0.0, 1.0, 0.0]);
    }
}

/// The check reads an imported animation's limits off its lines: a drone that jumps 10 m
/// in one 0.25 s sample breaks the horizontal speed and acceleration limits.
#[test]
fn an_imported_jump_breaks_the_speed_limit() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().join("jump");
    std::fs::create_dir(&d).unwrap();
    std::fs::write(
        d.join("a.csv"),
        "0,0,0,0\n1000,0,0,0\n1250,10,0,0\n5000,10,0,0\n",
    )
    .unwrap();
    std::fs::write(d.join("b.csv"), "0,0,20,0\n5000,0,20,0\n").unwrap();
    let sh = timeline_show(dir.path(), "jump", "").unwrap();
    let rep = safety::check_plan(&plan(&sh).unwrap(), &sh.limits);
    let item = |name: &str| rep.items.iter().find(|i| i.name.starts_with(name)).unwrap();
    assert!(!item("horizontal speed").ok && (item("horizontal speed").worst - 40.0).abs() < 1e-6);
    assert!(!item("acceleration").ok, "{:?}", item("acceleration"));
}
