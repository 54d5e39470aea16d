//! The camera a newcomer gets without a `[camera]` section: the seed's hexagon, rendered by
//! the README's command, shows its seven lights apart in every frame; the 10k lattice stays
//! in frame; and `[camera] mode` is checked like every other key.

mod common;
use common::{asset, blobs, gpu, parse};
use swarmlight::look::rig::CameraRig;
use swarmlight::render::CameraMode;

/// The README's `run assets/scenarios/hexagon_line.toml --frames` (at 1 frame per second of
/// its 120 s, 640×360): every frame holds seven separate lights, and the formation spans a
/// legible part of the frame (not three dots on the horizon, as the audience view gave:
/// the hexagon flies 2.4 km along its line).
#[test]
fn the_seed_hexagon_shows_seven_separate_lights_in_every_frame() {
    if gpu("hexagon frames").is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("hex");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlight"))
        .args([
            "run",
            asset("scenarios/hexagon_line.toml").to_str().unwrap(),
        ])
        .args(["--out", out.to_str().unwrap(), "--frames", "--fps", "1"])
        .args(["--size", "640x360", "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for k in 0..=120 {
        let img = image::open(out.join(format!("frames/frame_{k:05}.png")))
            .unwrap()
            .to_rgb8();
        // A light's core is near white; sky and ground stay below 60 in every channel.
        let b = blobs(&img, 120);
        assert_eq!(
            b.len(),
            7,
            "frame {k} (t = {k} s): {} lights: {b:?}",
            b.len()
        );
        let span = |f: fn(&(f64, f64)) -> f64| {
            let v: Vec<f64> = b.iter().map(f).collect();
            v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
        };
        assert!(
            span(|p| p.0) > 0.2 * 640.0 && span(|p| p.1) > 0.2 * 360.0,
            "frame {k}: the hexagon spans {:.0} × {:.0} px of 640 × 360",
            span(|p| p.0),
            span(|p| p.1)
        );
    }
}

/// Every drone of the 10k lattice (its reference, and its start with the initial error)
/// projects inside the frame at every second of its run, and the wall fills a good part of
/// the frame.
#[test]
fn the_10k_lattice_stays_framed() {
    let text = std::fs::read_to_string(asset("scenarios/lattice_10k.toml")).unwrap();
    let sc = parse(&text).unwrap();
    let (w, h) = (1280u32, 720u32);
    let rig = CameraRig::new(None, &sc, sc.duration, w as f64 / h as f64);
    assert!(
        matches!(rig.mode, CameraMode::Audience { .. }),
        "{:?}",
        rig.mode
    );
    let r = &sc.reference;
    for k in 0..=sc.duration as usize {
        let t = k as f64;
        let cam = rig.at(&sc, t);
        let f = r.frame(t);
        let (mut lo, mut hi) = (glam::Vec2::splat(f32::MAX), glam::Vec2::splat(f32::MIN));
        for i in 0..r.offsets.len() {
            let mut p = r.eval(&f, i).p;
            if k == 0 {
                p += sc.initial[i].position;
            }
            let q = cam.project(p, w, h).expect("in front of the camera");
            assert!(
                q.x >= 0.0 && q.y >= 0.0 && q.x < w as f32 && q.y < h as f32,
                "drone {i} at t = {t} s projects to {q} outside {w}x{h}"
            );
            (lo, hi) = (lo.min(q), hi.max(q));
        }
        let size = hi - lo;
        assert!(
            size.x > 0.35 * w as f32 || size.y > 0.35 * h as f32,
            "t = {t} s: the lattice fills only {size} px"
        );
    }
}

/// The default picks follow for a travelling formation, overhead for a flat one that stays,
/// audience for one that stands up.
#[test]
fn the_default_mode_follows_the_shape_of_the_flight() {
    let mode = |file: &str, edit: &dyn Fn(String) -> String| {
        let text = edit(std::fs::read_to_string(asset(file)).unwrap());
        let sc = parse(&text).unwrap();
        CameraRig::new(None, &sc, sc.duration, 16.0 / 9.0).mode
    };
    assert!(matches!(
        mode("scenarios/hexagon_line.toml", &|t| t),
        CameraMode::Follow(_)
    ));
    // The lattice laid flat and slowed: a flat formation that stays, seen from above.
    let flat = |t: String| {
        t.replace("plane = \"vertical\"", "plane = \"horizontal\"")
            .replace("velocity = [1.5, 0.0, 0.0]", "velocity = [0.2, 0.0, 0.0]")
    };
    assert!(matches!(
        mode("scenarios/lattice_10k.toml", &flat),
        CameraMode::Overhead(_)
    ));
    assert!(matches!(
        mode("scenarios/lattice_10k.toml", &|t| t),
        CameraMode::Audience { .. }
    ));
}

/// The look of a scenario file's text.
fn look_of(text: &str) -> swarmlight::Result<swarmlight::look::Look> {
    let sc = parse(text)?;
    swarmlight::look::Look::of_scenario(text, std::path::Path::new("test.toml"), &sc)
}

/// `[camera] mode` and its keys are checked: an unknown mode, a fixed camera's key on a
/// following one, an elevation outside (0, 90].
#[test]
fn camera_mode_keys_are_checked() {
    let base = std::fs::read_to_string(asset("scenarios/hexagon_line.toml")).unwrap();
    let with = |section: &str| format!("{base}\n[camera]\n{section}\n");
    let text = with("mode = \"drone\"");
    common::assert_invalid_at(
        look_of(&text),
        &text,
        "camera.mode",
        "mode = \"drone\"",
        "allowed: fixed, follow, overhead, audience",
    );
    let text = with("mode = \"follow\"\nposition = [0.0, 0.0, 1.0]");
    common::assert_invalid_at(
        look_of(&text),
        &text,
        "camera.position",
        "position = [0.0, 0.0, 1.0]",
        "is not used by camera.mode = \"follow\"",
    );
    let text = with("mode = \"overhead\"\nelevation_deg = 120.0");
    common::assert_invalid_at(
        look_of(&text),
        &text,
        "camera.elevation_deg",
        "elevation_deg = 120.0",
        "(0, 90]",
    );
    let text = with("mode = \"follow\"\nelevation_deg = 30.0\nazimuth_deg = -20.0");
    let look = look_of(&text).unwrap();
    match look.camera {
        Some(CameraMode::Follow(o)) => {
            assert_eq!((o.elevation_deg, o.azimuth_deg), (30.0, -20.0))
        }
        other => panic!("{other:?}"),
    }
}
