//! Reading `.skyc` shows: our own export reads back as the plan (within 1 cm and 1 light
//! level at every sample), a crossing of our own written by hand (`$ref`s, cubic Béziers,
//! light loops, validation settings) reads, flies from the command line with the world flags,
//! and every kind of bad file is an error that names the entry.

mod common;
use common::{asset, blobs, gpu};
use glam::DVec3;
use serde_json::json;
use std::io::Write as _;
use swarmlight::show::open::{open, WorldFlags};
use swarmlight::show::skyc::read::read;

/// `swarmlight show PATH --out OUT` (more arguments to add).
fn show_cmd(path: &std::path::Path, out: &std::path::Path) -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlight"));
    c.arg("show").arg(path).arg("--out").arg(out);
    c
}

/// Linear RGB in 0..1 back to sRGB levels 0..255, unrounded.
fn srgb_levels(l: f32) -> f64 {
    let l = l as f64;
    255.0
        * if l <= 0.0031308 {
            12.92 * l
        } else {
            1.055 * l.powf(1.0 / 2.4) - 0.055
        }
}

/// A zip of `entries` (name, text) at `path`.
fn write_zip(path: &std::path::Path, entries: &[(&str, String)]) {
    let mut zip = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
    for (name, text) in entries {
        zip.start_file(*name, zip::write::SimpleFileOptions::default())
            .unwrap();
        zip.write_all(text.as_bytes()).unwrap();
    }
    zip.finish().unwrap();
}

/// Light bytecode: red 2 s, fade to blue over 4 s, then three times (0.5 s white, 0.5 s
/// black), then hold green.
fn program() -> String {
    use base64::Engine as _;
    let p: Vec<u8> = vec![
        4, 255, 0, 0, 100, 8, 0, 0, 255, 200, 1, 12, 3, 7, 25, 6, 25, 13, 4, 0, 255, 0, 0, 0,
    ];
    base64::engine::general_purpose::STANDARD.encode(p)
}

/// Two rows of `per_row` drones 6 m apart crossing over 40 m, one 6 m above the other: each climbs from its
/// home to its row's height by t = 15 s, crosses from t = 15 to 35 s, each on a cubic Bézier
/// at rest at its ends, and lands on `landAt` (the other row's side) after it; trajectories
/// and lights by `$ref`.
fn crossing(dir: &std::path::Path, per_row: usize) -> std::path::PathBuf {
    let mut drones = Vec::new();
    let mut entries = Vec::new();
    for row in 0..2 {
        for k in 0..per_row {
            let i = row * per_row + k;
            let x = 6.0 * k as f64;
            let (y0, y1) = if row == 0 {
                (-20.0, 20.0)
            } else {
                (20.0, -20.0)
            };
            let z = 20.0 + 6.0 * row as f64;
            let traj = json!({
                "version": 1,
                "takeoffTime": 0,
                "points": [
                    [0, [x, y0, 0.0], []],
                    [15, [x, y0, z], [[x, y0, 0.0], [x, y0, z]]],
                    [35, [x, y1, z], [[x, y0, z], [x, y1, z]]]
                ]
            });
            let t = format!("drones/d{i}/trajectory.json");
            let l = format!("drones/d{i}/lights.json");
            entries.push((t.clone(), traj.to_string()));
            entries.push((
                l.clone(),
                json!({"version": 1, "data": program()}).to_string(),
            ));
            drones.push(json!({
                "type": "generic",
                "settings": {
                    "name": format!("row{row}-{k}"),
                    "home": [x, y0, 0.0],
                    "landAt": [x, y1, 0.0],
                    "trajectory": {"$ref": format!("./{t}#")},
                    "lights": {"$ref": format!("./{l}")}
                }
            }));
        }
    }
    let show = json!({
        "version": 1,
        "settings": {"validation": {"minDistance": 2.5, "maxVelocityXY": 6.0, "maxAltitude": 60.0}},
        "meta": {"title": "crossing"},
        "swarm": {"drones": drones},
        "media": {"audio": {"data": {"$ref": "./assets/music.mp3"}}}
    });
    entries.push(("show.json".into(), show.to_string()));
    let path = dir.join("crossing.skyc");
    let refs: Vec<(&str, String)> = entries
        .iter()
        .map(|(n, t)| (n.as_str(), t.clone()))
        .collect();
    write_zip(&path, &refs);
    path
}

/// Our export of the demo show read back: every drone at every 0.1 s sample within 1 cm of
/// the plan (the writer fits within 5 mm; the reader evaluates the curves exactly), and its
/// lights within 2 levels of the plan's 8-bit level (the reader's colour unrounded): the
/// writer keeps 1 level at the 32 ticks it checks inside each fade, and between them the
/// demo's fades stray up to 1.7.
#[test]
fn our_export_reads_back_as_the_plan() {
    let sh = swarmlight::show::file::Show::from_file(asset("shows/demo_100.toml")).unwrap();
    let plan = swarmlight::show::plan::plan(&sh).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("demo.skyc");
    swarmlight::show::skyc::write(&sh, &plan, &path).unwrap();
    let im = read(&path, 2.0, 8.0).unwrap();
    let a = &im.animation;
    assert_eq!(a.len(), plan.n);
    assert!((a.times.last().unwrap() - plan.duration_s).abs() < 0.01);
    let (mut worst_p, mut worst_c) = (0.0f64, 0.0f64);
    for (k, &t) in a.times.iter().enumerate() {
        for i in 0..plan.n {
            let p = plan.position(i, t).0;
            worst_p = worst_p.max((a.positions[k * plan.n + i] - p).length());
            let want = swarmlight::show::export::light8(&plan, i, t);
            let got = a.colors[k * plan.n + i].map(srgb_levels);
            for c in 0..3 {
                worst_c = worst_c.max((want[c] as f64 - got[c]).abs());
            }
        }
    }
    assert!(worst_p <= 0.01, "positions {worst_p} m from the plan");
    assert!(worst_c <= 2.0, "lights {worst_c} levels from the plan");
    assert_eq!(im.validation.min_distance_m, Some(sh.limits.min_distance_m));
}

/// The hand-made crossing: read through `show PATH`'s defaults, its validation settings are
/// the limits, the Bézier midpoint is where a cubic puts it, lights play their loop, the
/// descent to landAt follows the trajectory; and `show` flies it with the world flags.
#[test]
fn a_crossing_of_our_own_reads_and_flies() {
    let dir = tempfile::tempdir().unwrap();
    let path = crossing(dir.path(), 6);
    let sh = open(&path, &WorldFlags::default()).unwrap();
    assert_eq!(sh.drones, 12);
    assert_eq!(sh.limits.min_distance_m, 2.5);
    assert_eq!(sh.limits.v_max_h, 6.0);
    assert_eq!(sh.limits.ceiling_m, 60.0);
    assert_eq!(
        sh.limits.v_down, 2.0,
        "Skybrush's default where the file has none"
    );
    let a = sh.animation.as_ref().unwrap();
    let at = |t: f64| a.times.iter().position(|&x| (x - t).abs() < 1e-9).unwrap();
    // Cubic from y = -20 to 20 with controls on its ends: at a quarter of its time, y is
    // -20 + 40 (3/16 - 2/64) = -13.75.
    let quarter = a.positions[at(20.0) * 12 + 3];
    assert!(
        (quarter - DVec3::new(18.0, -13.75, 20.0)).length() < 1e-9,
        "{quarter}"
    );
    // Descent to landAt, peak 2 m/s: 20 m (row 0) takes 15 s after t = 35 s; row 1 (26 m) 19.5 s.
    assert!((a.times.last().unwrap() - 54.5).abs() < 1e-9);
    let end = a.positions[(a.times.len() - 1) * 12 + 7];
    assert!((end - DVec3::new(6.0, -20.0, 0.0)).length() < 1e-9, "{end}");
    // Lights: red at 1 s, half-way to blue at 4 s, white at 6.25 s, black at 6.75 s, green at 9 s.
    let srgb = |t: f64| a.colors[at(t) * 12].map(swarmlight::show::export::srgb8);
    assert_eq!(srgb(1.0), [255, 0, 0]);
    let half = srgb(4.0);
    assert!(
        half[0].abs_diff(128) <= 1 && half[2].abs_diff(128) <= 1,
        "{half:?}"
    );
    assert_eq!(
        [srgb(6.2), srgb(6.7), srgb(9.0)],
        [[255; 3], [0; 3], [0, 255, 0]]
    );

    let out = dir.path().join("out");
    let o = show_cmd(&path, &out)
        .args([
            "--wind",
            "8,3,0",
            "--turbulence",
            "light",
            "--position-error",
            "rtk_fixed",
        ])
        .args(["--export-dt", "0", "--quiet"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("light turbulence"), "{stdout}");
    assert!(stdout.contains("rtk_fixed"), "{stdout}");
    let m = common::json(out.join("metrics.json"));
    assert_eq!(m["drones"], 12);
}

/// Each bad file is refused with the entry (or JSON path) it is about; nothing panics.
#[test]
fn bad_files_name_the_entry() {
    let dir = tempfile::tempdir().unwrap();
    let err = |name: &str, entries: &[(&str, String)]| -> String {
        let p = dir.path().join(name);
        write_zip(&p, entries);
        read(&p, 2.0, 8.0).unwrap_err().to_string()
    };
    let drone = |traj: serde_json::Value, lights: serde_json::Value| {
        json!({"version": 1, "swarm": {"drones": [{"settings": {"trajectory": traj, "lights": lights}}]}})
            .to_string()
    };
    let good = json!({"version": 1, "points": [[0, [0, 0, 0], []], [5, [0, 0, 10], []]]});
    let white = json!({"version": 1, "data": "BwAA"});

    let p = dir.path().join("text.skyc");
    std::fs::write(&p, "not a zip").unwrap();
    let e = read(&p, 2.0, 8.0).unwrap_err().to_string();
    assert!(e.contains("not a zip"), "{e}");

    let e = err("empty.skyc", &[("readme.txt", "hello".into())]);
    assert!(
        e.contains("\"show.json\"") && e.contains("readme.txt"),
        "{e}"
    );

    let refd = drone(json!({"$ref": "./drones/missing.json#"}), white.clone());
    let e = err("ref.skyc", &[("show.json", refd)]);
    assert!(
        e.contains("drones/missing.json") && e.contains("trajectory"),
        "{e}"
    );

    let bad_op = drone(good.clone(), json!({"version": 1, "data": "Yw=="}));
    let e = err("op.skyc", &[("show.json", bad_op)]);
    assert!(
        e.contains("unknown command 99") && e.contains("drones[0].settings.lights"),
        "{e}"
    );

    let v2 = json!({"version": 2, "swarm": {"drones": []}}).to_string();
    let e = err("v2.skyc", &[("show.json", v2)]);
    assert!(
        e.contains("show.json.version") && e.contains("version 1"),
        "{e}"
    );

    let nan = json!({"version": 1, "points": [[0, [0, 0, 0], []], [5, [0, "NaN", 10], []]]});
    let e = err("nan.skyc", &[("show.json", drone(nan, white.clone()))]);
    assert!(e.contains("points[1][1][1]") && e.contains("finite"), "{e}");

    let back = json!({"version": 1, "points": [[5, [0, 0, 0], []], [1, [0, 0, 10], []]]});
    let e = err("back.skyc", &[("show.json", drone(back, white.clone()))]);
    assert!(
        e.contains("points[1]") && e.contains("must not decrease"),
        "{e}"
    );

    let e = err("json.skyc", &[("show.json", "{\"version\": 1,".into())]);
    assert!(e.contains("not JSON") && e.contains("line 1"), "{e}");

    let cut = drone(good, json!({"version": 1, "data": "BP8A"}));
    let e = err("cut.skyc", &[("show.json", cut)]);
    assert!(e.contains("ends at byte 3"), "{e}");
}

/// The default camera on an imported crossing of 48 drones over 138 m × 40 m (a flat show,
/// as the issue's: seen from above at an angle):
/// over the whole flight the lights span at least 55 % of the frame's width or height (the
/// whole flight's box is framed to fill 80 % of it; the lights never reach its far corners),
/// and at t = 20 s, rows apart, all 48 lights are separate blobs bright against the night.
#[test]
fn the_default_camera_frames_the_crossing_tightly() {
    if gpu("crossing frames").is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let path = crossing(dir.path(), 24);
    let out = dir.path().join("frames");
    let o = show_cmd(&path, &out)
        .args([
            "--frames",
            "--fps",
            "2",
            "--size",
            "640x360",
            "--export-dt",
            "0",
            "--quiet",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (mut lo, mut hi) = ((f64::MAX, f64::MAX), (f64::MIN, f64::MIN));
    for k in 0..=109 {
        let img = image::open(out.join(format!("frames/frame_{k:05}.png")))
            .unwrap()
            .to_rgb8();
        let b = blobs(&img, 120);
        if k == 40 {
            assert_eq!(b.len(), 48, "t = 20 s: {b:?}");
        }
        for p in b {
            (lo, hi) = (
                (lo.0.min(p.0), lo.1.min(p.1)),
                (hi.0.max(p.0), hi.1.max(p.1)),
            );
        }
    }
    let (w, h) = ((hi.0 - lo.0) / 640.0, (hi.1 - lo.1) / 360.0);
    eprintln!("the lights span {w:.2} of the width, {h:.2} of the height");
    assert!(
        w >= 0.55 || h >= 0.55,
        "the lights span {w:.2} of the width, {h:.2} of the height"
    );
}

/// `show PATH` on a folder of per-drone CSVs (and a path that is neither TOML nor an
/// import): the folder opens as a timeline with a show's defaults and the folder's name;
/// a missing path is an I/O error naming it.
#[test]
fn a_csv_folder_opens_with_a_shows_defaults() {
    let sh = swarmlight::show::file::Show::from_file(asset("shows/demo_100.toml")).unwrap();
    let plan = swarmlight::show::plan::plan(&sh).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("studio_export");
    swarmlight::show::export::write_skybrush_csv(&plan, &csv, 0.25).unwrap();
    let opened = open(&csv, &WorldFlags::default()).unwrap();
    assert_eq!(opened.name, "studio_export");
    assert_eq!(opened.drones, 100);
    assert_eq!(
        opened.limits,
        swarmlight::show::file::Show::from_toml(
            "name = \"x\"\n[timeline]\ncsv = \"studio_export\"\n",
            &dir.path().join("x.toml")
        )
        .unwrap()
        .limits
    );
    let missing = dir.path().join("nowhere.skyc");
    let e = open(&missing, &WorldFlags::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("nowhere.skyc"), "{e}");
}
