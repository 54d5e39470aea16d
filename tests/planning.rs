//! Collision-free planning: where synchronised straight lines break the minimum distance,
//! start delays or spread waypoints keep every pair apart (the plan's closest approach
//! computed exactly), the staggered references fly alike on both backends, the issue's dense
//! 500-drone show turns green, and a transition nothing can save is named with its pair
//! (exit 3), in bounded time.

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
    let (sync, free) = (
        show("collision_free = false"),
        show("method = \"start_delays\""),
    );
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
    let sh = show("method = \"start_delays\"");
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

/// The issue's show (`assets/shows/dense_500.toml`: a 4 m takeoff grid into the logo 240 m
/// wide, a sphere, a dense helix, the landing): red with synchronised lines in all four
/// transitions, green with the planner's defaults, the takeoff and the logo → sphere through
/// spread waypoints (no start delay saves them). Each spread leg's reported closest approach
/// agrees with a dense sampling of the planned curves, and the backends' reference evaluation
/// is the plan's.
#[test]
fn spread_waypoints_turn_the_dense_show_green() {
    let path = asset("shows/dense_500.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let sync = Show::from_toml(
        &text.replace("[drones]", "[planning]\ncollision_free = false\n[drones]"),
        &path,
    )
    .unwrap();
    let free = Show::from_toml(&text, &path).unwrap();
    let (ps, pf) = (plan(&sync).unwrap(), plan(&free).unwrap());
    let (rs, rf) = (check_plan(&ps, &sync.limits), check_plan(&pf, &free.limits));
    eprintln!(
        "synchronised: {:.3} m in {:.1} s; collision-free: {:.3} m in {:.1} s (planned in {:.2} s)",
        min_distance(&rs),
        ps.duration_s,
        min_distance(&rf),
        pf.duration_s,
        pf.seconds
    );
    assert!(
        ps.scenes.iter().all(|sc| sc.capt.pairs_at_risk > 0),
        "every synchronised transition breaks 3 m"
    );
    assert!(!rs.ok() && min_distance(&rs) < 2.6, "{}", rs.table());
    assert!(rf.ok(), "{}", rf.table());
    // Where both work, the shorter: start delays into the helix (+2.0 s against a spread's
    // +4.0 s), a spread grid for the landing (+3.2 s against delays' +4.3 s).
    let scene = |name: &str| pf.scenes.iter().find(|s| s.name == name).unwrap();
    assert!(scene("helix").stagger.0 >= 2 && scene("helix").spread == [1.0, 1.0]);
    assert!(scene("land").stagger.0 == 1 && scene("land").spread[1] > 1.0);
    for name in ["logo", "sphere"] {
        let sc = pf.scenes.iter().find(|s| s.name == name).unwrap();
        assert!(
            sc.spread.iter().any(|&f| f > 1.0),
            "{name}: {:?}",
            sc.collision_free
        );
        assert!(sc.capt.min_distance_m >= 3.0 && sc.capt.pairs_at_risk == 0);
        // Sampled at 2 ms: never below the computed closest approach, within 1 mm of it.
        let [i, j] = sc.capt.pair;
        let mut sampled = f64::INFINITY;
        let mut t = sc.t_start;
        while t <= sc.t_arrive {
            sampled = sampled.min(pf.position(i, t).0.distance(pf.position(j, t).0));
            t += 0.002;
        }
        let exact = sc.capt.min_distance_m;
        assert!(
            sampled >= exact - 1e-6 && sampled - exact < 1e-3,
            "{name}: {exact} {sampled}"
        );
    }
    // The whole takeoff, sampled for every pair at 0.05 s: no pair below 3 m (1 mm slack:
    // the sampling's own resolution does not matter, it can only miss the minimum).
    let logo = &pf.scenes[0];
    let mut t = logo.t_start;
    while t <= logo.t_arrive {
        let pos: Vec<_> = (0..pf.n).map(|i| pf.position(i, t).0).collect();
        let (d, _, _) = swarmlight::spatial::closest_pair(&pos, None).unwrap();
        assert!(d >= 3.0 - 1e-9, "t = {t}: {d}");
        t += 0.05;
    }
    let sc = fly::scenario(&free, &pf).unwrap();
    for k in 0..=60 {
        let t = pf.duration_s * k as f64 / 60.0;
        let f = sc.reference.frame(t);
        for i in (0..pf.n).step_by(7) {
            let d = sc.reference.eval(&f, i).p.distance(pf.position(i, t).0);
            assert!(d < 1e-9, "drone {i} at {t}: {d}");
        }
    }
}

/// A 3 m takeoff grid into a helix 3.01 m dense whose 60 m of height fill the altitude band
/// (ceiling 62 m): no start delay and no spread waypoint separates it (the grid sits at the
/// minimum distance, the helix barely above it and cannot grow). `validate` names the pair
/// and why, exits 3, and returns promptly.
#[test]
fn a_transition_nothing_saves_is_named() {
    let text = r#"
name = "impossible"
[drones]
count = 200
[takeoff]
spacing_m = 3.0
[limits]
ceiling_m = 62.0
[[scene]]
name = "helix"
formation = { kind = "helix", radius_m = 15.9, height_m = 60.0, turns = 6.0 }
center = [0.0, 0.0, 31.0]
transition_s = "auto"
hold_s = 3.0
"#;
    // No relative paths in this show: it may live anywhere.
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("impossible.toml");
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
        text.contains("no start delay")
            && text.contains("separates drones")
            && text.contains("no spread waypoint fits"),
        "{text}"
    );
    assert!(start.elapsed().as_secs_f64() < 60.0);
}
