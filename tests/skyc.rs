//! `.skyc` export, read back by a reader of our own (zip, JSON, Bézier segments, light
//! bytecode — written from DESIGN §11, not from the writer's code) and compared with the
//! plan at every 0.1 s: positions within 5 cm, colours within 2 levels.

mod common;
use common::asset;
use glam::DVec3;
use std::io::Read as _;
use swarmlight::show::file::Show;
use swarmlight::show::plan::{plan, Plan};

/// The parsed `show.json` of a `.skyc` file.
fn read_skyc(path: &std::path::Path) -> serde_json::Value {
    let f = std::fs::File::open(path).unwrap();
    let mut zip = zip::ZipArchive::new(f).unwrap();
    let mut text = String::new();
    zip.by_name("show.json")
        .unwrap()
        .read_to_string(&mut text)
        .unwrap();
    serde_json::from_str(&text).unwrap()
}

fn v3(v: &serde_json::Value) -> DVec3 {
    let a: Vec<f64> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(a.len(), 3, "{v}");
    DVec3::new(a[0], a[1], a[2])
}

/// A trajectory as Skybrush plays it: `(t, end point, controls)`, t relative to
/// `takeoffTime`, each point ending a Bézier from the previous one.
struct Trajectory {
    takeoff: f64,
    points: Vec<(f64, DVec3, Vec<DVec3>)>,
}

impl Trajectory {
    fn of(v: &serde_json::Value) -> Self {
        assert_eq!(v["version"], 1);
        let points: Vec<(f64, DVec3, Vec<DVec3>)> = v["points"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| {
                let c = p[2]
                    .as_array()
                    .map_or(Vec::new(), |c| c.iter().map(v3).collect());
                (p[0].as_f64().unwrap(), v3(&p[1]), c)
            })
            .collect();
        assert!(points[0].2.is_empty(), "the first point has no controls");
        for w in points.windows(2) {
            assert!(
                w[1].0 >= w[0].0 + 0.001 - 1e-9,
                "times {} then {}",
                w[0].0,
                w[1].0
            );
            assert!(w[1].2.len() <= 2, "at most cubic");
        }
        Self {
            takeoff: v["takeoffTime"].as_f64().unwrap_or(0.0),
            points,
        }
    }

    /// Position at show time `t` (before the first point: there; after the last: there).
    fn at(&self, t: f64) -> DVec3 {
        let t = t - self.takeoff;
        let p = &self.points;
        if t <= p[0].0 {
            return p[0].1;
        }
        let k = p.partition_point(|q| q.0 <= t);
        if k >= p.len() {
            return p[p.len() - 1].1;
        }
        let (t0, a, _) = &p[k - 1];
        let (t1, b, c) = &p[k];
        let u = (t - t0) / (t1 - t0);
        let w = 1.0 - u;
        match c.as_slice() {
            [] => *a * w + *b * u,
            [c1] => *a * (w * w) + *c1 * (2.0 * w * u) + *b * (u * u),
            [c1, c2] => {
                *a * (w * w * w)
                    + *c1 * (3.0 * w * w * u)
                    + *c2 * (3.0 * w * u * u)
                    + *b * (u * u * u)
            }
            _ => unreachable!("checked in of()"),
        }
    }
}

/// A light program as Skybrush's players run it: each command covers `[t0, t1)` s with a
/// constant colour or a linear fade from the colour before it.
fn play(code: &[u8]) -> Vec<(f64, f64, [f64; 3], [f64; 3])> {
    let mut k = 0usize;
    let byte = |k: &mut usize| {
        let b = code[*k];
        *k += 1;
        b
    };
    let varuint = |k: &mut usize| {
        let (mut v, mut shift) = (0u64, 0);
        loop {
            let b = code[*k];
            *k += 1;
            v |= ((b & 0x7f) as u64) << shift;
            shift += 7;
            if b < 0x80 {
                return v as f64 * 0.02;
            }
        }
    };
    let (mut t, mut cur) = (0.0, [0.0; 3]);
    let mut out = Vec::new();
    let mut loops: Vec<(usize, u8)> = Vec::new();
    loop {
        let op = byte(&mut k);
        let rgb = |k: &mut usize| [0, 1, 2].map(|_| byte(k) as f64);
        let (to, d, fade) = match op {
            0 => break,
            1 => continue,
            2 => (cur, varuint(&mut k), false),
            3 => {
                let until = varuint(&mut k);
                ((cur), (until - t).max(0.0), false)
            }
            4 => (rgb(&mut k), varuint(&mut k), false),
            5 => {
                let g = byte(&mut k) as f64;
                ([g; 3], varuint(&mut k), false)
            }
            6 => ([0.0; 3], varuint(&mut k), false),
            7 => ([255.0; 3], varuint(&mut k), false),
            8 => (rgb(&mut k), varuint(&mut k), true),
            9 => {
                let g = byte(&mut k) as f64;
                ([g; 3], varuint(&mut k), true)
            }
            10 => ([0.0; 3], varuint(&mut k), true),
            11 => ([255.0; 3], varuint(&mut k), true),
            12 => {
                let n = byte(&mut k);
                loops.push((k, n));
                continue;
            }
            13 => {
                if let Some((start, n)) = loops.pop() {
                    if n > 1 {
                        loops.push((start, n - 1));
                        k = start;
                    }
                }
                continue;
            }
            other => panic!("opcode {other} is not one players accept"),
        };
        let from = if fade { cur } else { to };
        out.push((t, t + d, from, to));
        t += d;
        cur = to;
    }
    out
}

/// The colour the played program shows at `t` (the last command's end colour after it).
fn colour_at(prog: &[(f64, f64, [f64; 3], [f64; 3])], t: f64) -> [f64; 3] {
    for &(t0, t1, a, b) in prog {
        if t >= t0 && t < t1 {
            let u = (t - t0) / (t1 - t0);
            return [0, 1, 2].map(|c| a[c] + u * (b[c] - a[c]));
        }
    }
    prog.last().map_or([0.0; 3], |p| p.3)
}

/// Every drone's curve and lights against the plan, every 0.1 s: the worst position
/// difference (m) and colour difference (levels).
fn compare(json: &serde_json::Value, p: &Plan) -> (f64, f64) {
    let drones = json["swarm"]["drones"].as_array().unwrap();
    assert_eq!(drones.len(), p.n);
    let (mut dp, mut dc) = (0.0f64, 0.0f64);
    for (i, d) in drones.iter().enumerate() {
        assert_eq!(d["type"], "generic");
        let s = &d["settings"];
        let traj = Trajectory::of(&s["trajectory"]);
        assert!(
            v3(&s["home"]).distance(p.motion(i, 0.0).0) < 1e-3,
            "home of {i}"
        );
        assert_eq!(s["lights"]["version"], 1);
        let code = base64::Engine::decode(
            &base64::engine::general_purpose::STANDARD,
            s["lights"]["data"].as_str().unwrap(),
        )
        .unwrap();
        assert_eq!(code.last(), Some(&0), "ends with END");
        let prog = play(&code);
        let steps = (p.duration_s / 0.1).floor() as usize;
        for k in 0..=steps {
            let t = k as f64 * 0.1;
            dp = dp.max(traj.at(t).distance(p.motion(i, t).0));
            let want = swarmlight::show::export::light8(p, i, t);
            let got = colour_at(&prog, t);
            for c in 0..3 {
                dc = dc.max((got[c] - want[c] as f64).abs());
            }
        }
    }
    (dp, dc)
}

/// `validate --skyc` on the demo: version 1, every drone's home, curve and lights replay the
/// plan (5 cm, 2 levels at every 0.1 s), the limits become the validation settings, the
/// segments are takeoff / show / landing.
#[test]
fn the_demo_exported_as_skyc_replays_its_plan() {
    let dir = tempfile::tempdir().unwrap();
    let demo = asset("shows/demo_100.toml");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlight"))
        .args(["validate", demo.to_str().unwrap(), "--skyc", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json = read_skyc(&dir.path().join("show.skyc"));
    assert_eq!(json["version"], 1);
    let sh = Show::from_file(&demo).unwrap();
    let p = plan(&sh).unwrap();
    let v = &json["settings"]["validation"];
    assert_eq!(v["maxAltitude"].as_f64(), Some(sh.limits.ceiling_m));
    assert_eq!(v["maxVelocityXY"].as_f64(), Some(sh.limits.v_max_h));
    assert_eq!(v["maxVelocityZUp"].as_f64(), Some(sh.limits.v_up));
    assert_eq!(v["minDistance"].as_f64(), Some(sh.limits.min_distance_m));
    let seg = &json["meta"]["segments"];
    let span = |k: &str| (seg[k][0].as_f64().unwrap(), seg[k][1].as_f64().unwrap());
    let (take, show, land) = (span("takeoff"), span("show"), span("landing"));
    assert!(
        take.0 == 0.0 && take.1 == show.0 && show.1 == land.0,
        "{seg}"
    );
    assert!((land.1 - p.duration_s).abs() < 1e-3, "{seg}");
    let (dp, dc) = compare(&json, &p);
    println!(
        "demo .skyc: worst position {:.2} mm, worst colour {dc:.2} levels",
        1000.0 * dp
    );
    assert!(dp <= 0.05, "a curve strays {dp:.4} m from the plan");
    assert!(dc <= 2.0, "a light is {dc} levels off the plan");
}

/// A plan that breaks a limit still gets its `.skyc`, and the command says so and exits 3.
#[test]
fn a_plan_that_breaks_a_limit_is_exported_and_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    // The demo with a 60 m ceiling, in a folder of its own beside its logo.
    let text = std::fs::read_to_string(asset("shows/demo_100.toml"))
        .unwrap()
        .replacen("ceiling_m = 150.0", "ceiling_m = 60.0", 1);
    for sub in ["shows", "images"] {
        std::fs::create_dir(dir.path().join(sub)).unwrap();
    }
    std::fs::copy(asset("images/logo.png"), dir.path().join("images/logo.png")).unwrap();
    let file = dir.path().join("shows/low_ceiling.toml");
    std::fs::write(&file, text).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlight"))
        .args(["validate", file.to_str().unwrap(), "--skyc", "--out"])
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("was written anyway"), "{err}");
    let json = read_skyc(&dir.path().join("out/show.skyc"));
    assert_eq!(
        json["settings"]["validation"]["maxAltitude"].as_f64(),
        Some(60.0)
    );
}
