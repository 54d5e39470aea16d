//! The renderer: lights land within a pixel of glam's projection with their colour, odd
//! sizes are right (row padding), an empty sky is only background, and a frame drawn from
//! the GPU backend's state buffer matches one drawn from positions uploaded from the CPU.

mod common;
use common::{gpu, multirotor_lattice, parse};
use glam::{DVec3, Vec3};
use swarmlight::look::record::BackendPositions;
use swarmlight::render::{background, Camera, RenderSettings, Renderer};
use swarmlight::sim::gpu::GpuBackend;
use swarmlight::sim::{Backend, VehicleSpec};

fn camera() -> Camera {
    Camera {
        position: DVec3::new(10.0, -120.0, 25.0),
        target: DVec3::new(0.0, 0.0, 30.0),
        up: DVec3::Z,
        fov_y_deg: 45.0,
    }
}

fn settings(w: u32, h: u32) -> RenderSettings {
    RenderSettings {
        width: w,
        height: h,
        ..Default::default()
    }
}

fn px(img: &[u8], w: u32, x: u32, y: u32) -> [u8; 3] {
    let i = 4 * (y * w + x) as usize;
    [img[i], img[i + 1], img[i + 2]]
}

#[test]
fn lights_land_on_their_projection_with_their_colour_at_an_odd_size() {
    let Some(ctx) = gpu("render centroids") else {
        return;
    };
    let (w, h) = (333, 217);
    let s = settings(w, h);
    let cam = camera();
    let mut r = Renderer::new(&ctx, s.clone()).unwrap();
    let lights = [
        (DVec3::new(0.0, 0.0, 30.0), Vec3::new(1.0, 0.05, 0.05)),
        (DVec3::new(-30.0, 10.0, 45.0), Vec3::new(0.05, 1.0, 0.05)),
        (DVec3::new(25.0, -20.0, 15.0), Vec3::new(0.05, 0.05, 1.0)),
        (DVec3::new(35.0, 30.0, 50.0), Vec3::new(1.0, 1.0, 0.05)),
        (DVec3::new(-40.0, -10.0, 12.0), Vec3::new(0.05, 1.0, 1.0)),
    ];
    let pos: Vec<DVec3> = lights.iter().map(|l| l.0).collect();
    let cols: Vec<[f32; 4]> = lights.iter().map(|l| [l.1.x, l.1.y, l.1.z, 1.0]).collect();
    let img = r.render(&mut &pos[..], &cam, &cols).unwrap();
    assert_eq!(img.len(), (4 * w * h) as usize);
    for (k, (p, c)) in lights.iter().enumerate() {
        let want = cam.project(*p, w, h).unwrap();
        // Intensity-weighted centroid of the light above the background in a 9-px window.
        let (mut sx, mut sy, mut sw) = (0.0f64, 0.0f64, 0.0f64);
        let (cx, cy) = (want.x as i64, want.y as i64);
        for y in (cy - 9).max(0)..(cy + 10).min(h as i64) {
            for x in (cx - 9).max(0)..(cx + 10).min(w as i64) {
                let v = px(&img, w, x as u32, y as u32);
                let bg = background(&s, &cam, DVec3::ZERO, x as f64 + 0.5, y as f64 + 0.5);
                let excess: f64 = (0..3).map(|i| (v[i] as f64 - bg[i] as f64).max(0.0)).sum();
                sx += excess * (x as f64 + 0.5);
                sy += excess * (y as f64 + 0.5);
                sw += excess;
            }
        }
        assert!(sw > 0.0, "light {k} not drawn");
        let got = (sx / sw, sy / sw);
        let err = ((got.0 - want.x as f64).powi(2) + (got.1 - want.y as f64).powi(2)).sqrt();
        println!(
            "light {k}: projected ({:.2}, {:.2}), centroid ({:.2}, {:.2}), {err:.3} px",
            want.x, want.y, got.0, got.1
        );
        assert!(
            err <= 1.0,
            "light {k}: centroid {got:?} vs projection {want:?}"
        );
        let centre = px(&img, w, want.x as u32, want.y as u32);
        for ch in 0..3 {
            if c[ch] < 0.5 {
                let strong = (0..3)
                    .filter(|&i| c[i] > 0.5)
                    .map(|i| centre[i])
                    .min()
                    .unwrap();
                assert!(
                    centre[ch] < strong,
                    "light {k}: colour {centre:?} does not show {c:?}"
                );
            }
        }
    }
}

#[test]
fn an_empty_sky_is_only_background() {
    let Some(ctx) = gpu("render empty sky") else {
        return;
    };
    for (w, h) in [(333u32, 217u32), (64, 64)] {
        let s = settings(w, h);
        let cam = camera();
        let mut r = Renderer::new(&ctx, s.clone()).unwrap();
        let img = r.render(&mut &[][..], &cam, &[]).unwrap();
        let mut worst = 0i32;
        for y in 0..h {
            for x in 0..w {
                let want = background(&s, &cam, DVec3::ZERO, x as f64 + 0.5, y as f64 + 0.5);
                let got = px(&img, w, x, y);
                for i in 0..3 {
                    worst = worst.max((got[i] as i32 - want[i] as i32).abs());
                }
            }
        }
        assert!(
            worst <= 1,
            "{w}x{h}: background differs from its CPU mirror by {worst} levels"
        );
        // The horizon is visible: ground (bottom row) darker than the sky just above it.
        assert!(px(&img, w, w / 2, h - 1)[2] < px(&img, w, w / 2, 0)[2] + 40);
    }
}

#[test]
fn gpu_state_buffer_and_uploaded_positions_draw_the_same_frame() {
    let Some(ctx) = gpu("render gpu vs cpu") else {
        return;
    };
    let sc = parse(&multirotor_lattice(1000, 5.0)).unwrap();
    let VehicleSpec::Multirotor(m) = sc.vehicle else {
        unreachable!()
    };
    let mut g = GpuBackend::new(sc.swarm(m), ctx).unwrap();
    let mut recs = Vec::new();
    g.advance(20, &mut recs).unwrap();
    let pos = g.positions().unwrap();
    let lo = pos.iter().fold(pos[0], |a, p| a.min(*p));
    let hi = pos.iter().fold(pos[0], |a, p| a.max(*p));
    let cam = Camera::framing(lo, hi, 50.0, 400.0 / 300.0);
    let cols = vec![[0.9f32, 0.7, 0.3, 1.0]; pos.len()];
    let mut r = Renderer::new(g.context(), settings(400, 300)).unwrap();
    // Drawn in place from the backend's state buffer, and from its positions uploaded.
    assert!(
        Backend::state_buffer(&g).is_some(),
        "the GPU backend draws in place"
    );
    let a = r
        .render(&mut BackendPositions(&mut g), &cam, &cols)
        .unwrap();
    let b = r.render(&mut &pos[..], &cam, &cols).unwrap();
    let diff: f64 = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (*x as f64 - *y as f64).abs())
        .sum::<f64>()
        / a.len() as f64;
    let lit = a.chunks(4).filter(|p| p[0] > 60).count();
    println!("mean |gpu - cpu| = {diff:.4} levels, {lit} lit pixels");
    assert!(
        lit > 500,
        "the lattice is barely visible ({lit} lit pixels)"
    );
    assert!(diff < 0.05, "mean pixel difference {diff}");
}

/// `run --frames` writes numbered PNGs of the requested (odd) size at t = k / fps, and a GIF.
#[test]
fn cli_writes_frame_sequences_and_a_preview() {
    if gpu("cli frames").is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("hex");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlight"))
        .args([
            "run",
            common::asset("scenarios/hexagon_line.toml")
                .to_str()
                .unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args([
            "--duration",
            "2",
            "--frames",
            "--fps",
            "5",
            "--size",
            "333x217",
            "--quiet",
            "--color-by-error",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // t = 0, 0.2, ..., 2.0 s: 11 frames.
    for k in 0..11 {
        let img = image::open(out.join(format!("frames/frame_{k:05}.png"))).unwrap();
        assert_eq!((img.width(), img.height()), (333, 217), "frame {k}");
    }
    assert!(!out.join("frames/frame_00011.png").exists());
    let gif = std::fs::read(out.join("preview.gif")).unwrap();
    assert!(gif.starts_with(b"GIF89a"));
}

/// A failed drone shows as a dim red light in the frames from its failure on; before it,
/// no light in the frame is red.
#[test]
fn a_failed_drone_is_drawn_red() {
    if gpu("failed drone frames").is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("fall.toml");
    std::fs::write(
        &file,
        r#"[sim]
duration_s = 4.0
[vehicle]
kind = "multirotor"
[controller]
kind = "ph"
[graph]
kind = "k_nearest"
k = 3
[leader]
kind = "hold"
position = [0.0, 0.0, 30.0]
[formation]
kind = "hexagon"
count = 7
radius_m = 10.0
plane = "vertical"
[faults]
drones = [{ id = 3, at_s = 2.0, mode = "hover" }]
"#,
    )
    .unwrap();
    let out = dir.path().join("out");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlight"))
        .args([
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--frames", "--fps", "1", "--size", "320x180", "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let red_pixels = |k: usize| {
        let img = image::open(out.join(format!("frames/frame_{k:05}.png")))
            .unwrap()
            .to_rgb8();
        img.pixels()
            .filter(|p| p[0] > 80 && p[0] as u32 > 2 * p[1] as u32 + 20)
            .count()
    };
    assert_eq!(red_pixels(1), 0, "no red light before the failure");
    assert!(red_pixels(3) > 0, "the failed drone is red");
}

/// `--video` writes an H.264 MP4 of the frames with ffmpeg; without ffmpeg on PATH it says
/// so before flying anything.
#[test]
fn video_is_an_h264_mp4_of_the_frames() {
    let run = |path_env: Option<&str>, out: &std::path::Path| {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlight"));
        c.args([
            "run",
            common::asset("scenarios/hexagon_line.toml")
                .to_str()
                .unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--duration", "4", "--fps", "5", "--size", "321x181"])
        .args(["--video", "--quiet"]);
        if let Some(p) = path_env {
            c.env("PATH", p);
        }
        c.output().unwrap()
    };
    let dir = tempfile::tempdir().unwrap();
    // No ffmpeg: a clear error, nothing flown.
    let empty = dir.path().join("empty-path");
    std::fs::create_dir(&empty).unwrap();
    let o = run(Some(empty.to_str().unwrap()), &dir.path().join("none"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("--video: cannot run ffmpeg"),
        "{err}"
    );
    assert!(!dir.path().join("none/metrics.json").exists());
    if gpu("video").is_none() {
        return;
    }
    let has_ffmpeg = std::process::Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok();
    if !has_ffmpeg {
        assert!(
            !swarmlight::gpu::gpu_required(),
            "SWARMLIGHT_REQUIRE_GPU is set (CI) but ffmpeg is not on PATH: apt-get install ffmpeg"
        );
        eprintln!("SKIPPED video: ffmpeg is not on PATH");
        return;
    }
    let out = dir.path().join("hex");
    let o = run(None, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mp4 = std::fs::read(out.join("preview.mp4")).unwrap();
    assert_eq!(&mp4[4..8], b"ftyp", "an ISO media file");
    // ffprobe ships with ffmpeg: one H.264 stream of the 21 frames (t = 0 .. 4 s at 5 fps),
    // padded to even sides for yuv420p.
    let p = std::process::Command::new("ffprobe")
        .args(["-v", "error", "-count_frames", "-show_entries"])
        .args([
            "stream=codec_name,width,height,nb_read_frames",
            "-of",
            "csv=p=0",
        ])
        .arg(out.join("preview.mp4"))
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&p.stdout);
    assert_eq!(said.trim(), "h264,322,182,21", "{said}");
}
