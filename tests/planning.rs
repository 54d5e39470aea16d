//! Collision-free planning: where synchronised straight lines break the minimum distance,
//! start delays keep every pair apart (the plan's closest approach computed exactly), the
//! staggered references fly alike on both backends, and a transition no delay can save is
//! named with its pair (exit 3), in bounded time.

mod common;
use common::asset;
use swarmlight::show::file::Show;
use swarmlight::show::fly;
use swarmlight::show::plan::plan;
use swarmlight::show::safety::check_plan;
use swarmlight::sim::cpu::CpuBackend;
use swarmlight::sim::gpu::GpuBackend;
use swarmlight::sim::VehicleSpec;

/// 200 drones: a 4.5 m takeoff grid, a disc (CAPT holds), a helix 3.78 m dense (CAPT
/// does not hold: 0.7 m below the limit in the landing when synchronised), landing.
const STAGGERED: &str = r#"
name = "staggered"
[drones]
count = 200
[takeoff]
spacing_m = 4.5
[planning]
profile = "scurve"
COLLISION
[[scene]]
name = "disc"
formation = { kind = "disc", radius_m = 42.0 }
center = [0.0, 0.0, 50.0]
transition_s = "auto"
hold_s = 3.0
[[scene]]
name = "helix"
formation = { kind = "helix", radius_m = 20.0, height_m = 60.0, turns = 6.0 }
center = [0.0, 0.0, 60.0]
transition_s = "auto"
hold_s = 3.0
"#;

fn show(collision_free: &str) -> Show {
    let text = STAGGERED.replace("COLLISION", collision_free);
    Show::from_toml(&text, &asset("shows/test.toml")).unwrap()
}

fn min_distance(rep: &swarmlight::show::safety::Report) -> f64 {
    rep.items[0].worst
}

#[test]
fn start_delays_turn_a_red_plan_green() {
    let (sync, free) = (show("collision_free = false"), show(""));
    let (ps, pf) = (plan(&sync).unwrap(), plan(&free).unwrap());
    let (rs, rf) = (check_plan(&ps, &sync.limits), check_plan(&pf, &free.limits));
    eprintln!(
        "synchronised: {:.3} m in {:.1} s; staggered: {:.3} m in {:.1} s",
        min_distance(&rs),
        ps.duration_s,
        min_distance(&rf),
        pf.duration_s
    );
    assert!(!rs.ok() && min_distance(&rs) < 2.95, "{}", rs.table());
    assert!(rf.ok(), "{}", rf.table());
    let land = pf.scenes.last().unwrap();
    assert!(land.stagger.0 >= 2, "{:?}", land.collision_free);
    assert!(land.collision_free.as_ref().unwrap().contains("start late"));
    // Only the transition that needed it got longer, by whole delays.
    let extra = pf.duration_s - ps.duration_s;
    assert!(
        (extra - (land.stagger.0 - 1) as f64 * land.stagger.1).abs() < 1e-9,
        "{extra}"
    );
    // The exact closest approach agrees with a dense sampling of the planned curves
    // (never below it; within 1 mm of it at 2 ms steps).
    let (t0, t1) = (land.t_start, land.t_arrive);
    let [i, j] = land.capt.pair;
    let mut sampled = f64::INFINITY;
    let mut t = t0;
    while t <= t1 {
        sampled = sampled.min(pf.position(i, t).0.distance(pf.position(j, t).0));
        t += 0.002;
    }
    let exact = land.capt.min_distance_m;
    assert!(
        sampled >= exact - 1e-6 && sampled - exact < 1e-3,
        "{exact} {sampled}"
    );
}

/// The staggered references: the backends' reference evaluation is the plan's (CPU, to
/// 1e-9 m), and the GPU flies the staggered landing like the CPU (positions within 0.1 mm,
/// the bound of the demo's CPU-vs-GPU test in tests/show.rs).
#[test]
fn staggered_references_fly_alike_on_both_backends() {
    let sh = show("");
    let p = plan(&sh).unwrap();
    let sc = fly::scenario(&sh, &p).unwrap();
    let land = p.scenes.last().unwrap();
    for k in 0..=40 {
        let t = land.t_start + (land.t_arrive - land.t_start) * k as f64 / 40.0;
        let f = sc.reference.frame(t);
        for i in 0..p.n {
            let d = sc.reference.eval(&f, i).p.distance(p.position(i, t).0);
            assert!(d < 1e-9, "drone {i} at {t}: {d}");
        }
    }
    let Some(ctx) = common::gpu("staggered_references_fly_alike_on_both_backends") else {
        return;
    };
    let VehicleSpec::Multirotor(m) = sc.vehicle else {
        panic!("shows fly multirotors")
    };
    let mut cpu = CpuBackend::new(sc.swarm(m), false);
    let mut gpu = GpuBackend::new(sc.swarm(m), ctx).unwrap();
    let steps = (sc.duration * sc.control_rate).round() as usize;
    let (_, _, worst) = common::lockstep(&mut cpu, &mut gpu, steps, 500);
    eprintln!("staggered show: worst CPU-GPU position gap {worst:.3e} m");
    assert!(worst < 1e-4, "{worst}");
}

/// A takeoff into a dense disc (4 m grid, 3.3 m disc): no start delay saves it; `validate`
/// names the pair and why, exits 3, and returns promptly.
#[test]
fn a_transition_no_delay_saves_is_named() {
    let text = STAGGERED
        .replace("COLLISION", "")
        .replace("spacing_m = 4.5", "spacing_m = 4.0")
        .replace("radius_m = 42.0", "radius_m = 30.0");
    // No relative paths in this show: it may live anywhere.
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("dense_takeoff.toml");
    std::fs::write(&path, text).unwrap();
    let start = std::time::Instant::now();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlight"))
        .args(["validate", path.to_str().unwrap()])
        .output()
        .unwrap();
    let text =
        String::from_utf8_lossy(&out.stdout).to_string() + &String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{text}");
    assert!(
        text.contains("no start delay") && text.contains("separates drones"),
        "{text}"
    );
    assert!(start.elapsed().as_secs_f64() < 60.0);
}
