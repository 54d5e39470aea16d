//! Show files with bad input: each a clear error naming what and where (file, line, key),
//! nothing silently dropped or clipped; point files of every supported type read right.

mod common;
use common::asset;
use swarmlight::show::file::Show;
use swarmlight::show::formation::read_points;
use swarmlight::show::plan::plan;

fn base() -> String {
    std::fs::read_to_string(asset("shows/demo_100.toml")).unwrap()
}

fn with_scene(formation: &str, extra: &str) -> String {
    let b = base();
    let start = b.find("[[scene]]").unwrap();
    format!(
        "{}[[scene]]\nname = \"x\"\nformation = {formation}\ncenter = [0.0, 0.0, 60.0]\n{extra}\n",
        &b[..start]
    )
}

/// Planning `text` fails with `Invalid` on `key` at the line holding `needle`, saying `says`.
fn fails(text: &str, key: &str, needle: &str, says: &str) {
    let path = asset("shows/test.toml");
    let r = Show::from_toml(text, &path).and_then(|s| plan(&s).map(|_| ()));
    common::assert_invalid_at(r, text, key, needle, says);
}

#[test]
fn image_with_fewer_lit_pixels_than_drones() {
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("five.png");
    let mut img = image::RgbaImage::new(8, 8);
    for k in 0..5 {
        img.put_pixel(k, k, image::Rgba([255, 255, 255, 255]));
    }
    img.save(&png).unwrap();
    let f = format!(
        "{{ kind = \"image\", path = {:?}, width_m = 100.0 }}",
        png.to_str().unwrap()
    );
    let t = with_scene(&f, "");
    fails(
        &t,
        "scene[0].formation",
        "formation = {",
        "5 lit pixels (luminance >= 0.2), fewer than the 100 drones",
    );
}

#[test]
fn overlapping_targets() {
    let t = with_scene("{ kind = \"grid\", spacing_m = 1.0 }", "");
    fails(
        &t,
        "scene[0].formation",
        "formation = {",
        "1.000 m apart, below limits.min_distance_m = 3 m",
    );
}

#[test]
fn impossible_timing() {
    let t = with_scene("{ kind = \"grid\", spacing_m = 5.0 }", "transition_s = 2.0");
    fails(
        &t,
        "scene[0].transition_s",
        "transition_s = 2.0",
        "needs at least",
    );
    let t = with_scene(
        "{ kind = \"grid\", spacing_m = 5.0 }",
        "transition_s = \"soon\"",
    );
    fails(
        &t,
        "scene[0].transition_s",
        "transition_s = \"soon\"",
        "\"auto\" or a number",
    );
}

#[test]
fn unknown_formation_kind_and_misplaced_keys() {
    let t = with_scene("{ kind = \"cube\", spacing_m = 5.0 }", "");
    fails(
        &t,
        "scene[0].kind",
        "kind = \"cube\"",
        "allowed: grid, disc, ring",
    );
    let t = with_scene("{ kind = \"ring\", spacing_m = 5.0 }", "");
    fails(
        &t,
        "scene[0].spacing_m",
        "kind = \"ring\"",
        "applies to: grid, hex_lattice",
    );
    let t = with_scene("{ kind = \"text\", text = \"HÉLLO\", height_m = 60.0 }", "");
    fails(
        &t,
        "scene[0].formation",
        "formation = {",
        "the built-in font has no 'É'",
    );
}

#[test]
fn point_file_with_bad_rows() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("pts.csv");
    std::fs::write(&csv, "x,y,z\n0,0,0\n5,0,x\n").unwrap();
    let f = format!(
        "{{ kind = \"points\", path = {:?} }}",
        csv.to_str().unwrap()
    );
    let t = with_scene(&f, "");
    fails(
        &t,
        "scene[0].formation",
        "formation = {",
        "pts.csv:3: \"x\" is not a finite number",
    );
    std::fs::write(&csv, "0,0,0\n5,0\n").unwrap();
    fails(
        &t,
        "scene[0].formation",
        "formation = {",
        "pts.csv:2: 2 fields",
    );
    std::fs::write(&csv, "0,0,0,300,0,0\n").unwrap();
    fails(&t, "scene[0].formation", "formation = {", "outside 0..255");
    let missing = with_scene("{ kind = \"points\", path = \"nope.csv\" }", "");
    fails(&missing, "scene[0].path", "nope.csv", "no such file");
}

#[test]
fn point_files_of_every_type_read_right() {
    let dir = tempfile::tempdir().unwrap();
    let w = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let (p, c) = read_points(&w(
        "a.csv",
        "# comment\nx,y,z,r,g,b\n1,2,3,255,0,0\n4,5,6,0,255,0\n",
    ))
    .unwrap();
    assert_eq!(p.len(), 2);
    assert_eq!(p[1], glam::DVec3::new(4.0, 5.0, 6.0));
    assert_eq!(c.unwrap()[0], [1.0, 0.0, 0.0]);
    let (p, c) = read_points(&w("a.obj", "o thing\nv 1 2 3\nv 4 5 6\nf 1 2 2\n")).unwrap();
    assert_eq!((p.len(), c.is_none()), (2, true));
    let ply = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n0 0 0 255 255 255\n1 0 0 0 0 255\n0 1 0 255 0 0\n";
    let (p, c) = read_points(&w("a.ply", ply)).unwrap();
    assert_eq!(p.len(), 3);
    assert_eq!(c.unwrap()[1], [0.0, 0.0, 1.0]);
    let e = read_points(&w(
        "b.ply",
        "ply\nformat binary_little_endian 1.0\nend_header\n",
    ))
    .unwrap_err();
    assert!(e.contains("only ascii"), "{e}");
    let e = read_points(&w("a.stl", "solid\n")).unwrap_err();
    assert!(e.contains("allowed: csv, obj, ply"), "{e}");
}

/// An unknown planning method or profile names the key, its line and what is allowed.
#[test]
fn unknown_planning_method_and_profile() {
    let b = base();
    let start = b.find("[[scene]]").unwrap();
    for (key, line, allowed) in [
        (
            "planning.method",
            "method = \"detour\"",
            "least_time, start_delays, spread",
        ),
        ("planning.profile", "profile = \"cubic\"", "quintic, scurve"),
    ] {
        let t = format!("{}[planning]\n{line}\n\n{}", &b[..start], &b[start..]);
        fails(&t, key, line, allowed);
    }
}

/// A show's control rate has the scenario file's limit (before, any rate was taken and a
/// long show at a high rate tried to hold more step records than memory).
#[test]
fn control_rate_above_the_scenario_limit() {
    let t = base().replace("control_rate_hz = 50.0", "control_rate_hz = 20000.0");
    fails(
        &t,
        "sim.control_rate_hz",
        "control_rate_hz = 20000.0",
        "allowed up to 10000 Hz",
    );
}
