//! Shows: the demo plans, validates green, flies within every limit and exports; the CAPT
//! theorem holds for our assignment; the safety report names what breaks a limit; the GPU
//! flies a show like the CPU.

mod common;
use common::asset;
use glam::DVec3;
use swarmlight::rng::SplitMix64;
use swarmlight::show::assign::assign;
use swarmlight::show::file::Show;
use swarmlight::show::plan::{capt, plan};
use swarmlight::show::safety::{check_plan, FlightMonitor};
use swarmlight::show::{export, fly};
use swarmlight::sim::cpu::CpuBackend;
use swarmlight::sim::gpu::GpuBackend;
use swarmlight::sim::{run_monitored, RunOptions, VehicleSpec};

fn demo() -> Show {
    Show::from_file(asset("shows/demo_100.toml")).unwrap()
}

/// The demo with the safety filter off: the PH tracking of the plan alone (the filter,
/// on by default, holds pairs at min distance + 0.5 m where the plan comes closer, which
/// costs tracking: tests/filter.rs judges it).
fn demo_unfiltered() -> Show {
    let text = std::fs::read_to_string(asset("shows/demo_100.toml")).unwrap()
        + "\n[safety]\nfilter = \"none\"\n";
    show_text(&text).unwrap()
}

/// A text show file beside the shipped ones (so `../images/logo.png` resolves).
pub fn show_text(text: &str) -> swarmlight::Result<Show> {
    Show::from_toml(text, &asset("shows/test.toml"))
}

/// Flies the plan `p` of `sh` on the CPU with the flight safety monitor (speeds and
/// accelerations from the state): the run and the flight's report.
fn fly_checked(
    sh: &swarmlight::show::file::Show,
    p: &swarmlight::show::plan::Plan,
) -> (swarmlight::sim::RunOutput, swarmlight::show::safety::Report) {
    let sc = fly::scenario(sh, p).unwrap();
    let mut be = sc.cpu_backend(Some(true));
    let mut mon = FlightMonitor::new(sh.limits);
    let opts = RunOptions {
        kinematics: true,
        ..Default::default()
    };
    let out = run_monitored(&sc, be.as_mut(), &opts, &mut |s| mon.sample(s)).unwrap();
    let rep = mon.report(&out.metrics.collisions);
    (out, rep)
}

#[test]
fn demo_plans_green_and_flies_within_every_limit() {
    let sh = demo_unfiltered();
    let p = plan(&sh).unwrap();
    assert_eq!(p.scenes.len(), 3, "ring, logo, land");
    assert!(p
        .scenes
        .iter()
        .all(|s| s.capt.guaranteed && s.capt.pairs_at_risk == 0));
    let rep = check_plan(&p, &sh.limits);
    assert!(rep.ok(), "{}", rep.table());
    // The planned peaks sit on the S-curves' share of the limits that bound the auto
    // timings (within 0.1 s rounding).
    let climb = &rep.items[2];
    let share = swarmlight::show::plan::SCURVE_HEADROOM;
    assert!(
        climb.worst > 0.99 * share * sh.limits.v_up,
        "{}",
        rep.table()
    );
    let (out, flight) = fly_checked(&sh, &p);
    assert!(flight.ok(), "{}", flight.table());
    // Takeoff and landing touch the ground: those periods are counted like saturations,
    // the rest keep H_d within its zero-order-hold bound.
    assert!(
        out.metrics.hamiltonian_monotone,
        "{} violations",
        out.metrics.hamiltonian_violations
    );
    // PH tracks the S-curve references: the drones are never a decimetre off (measured
    // 0.084 m; quintics, smoother at the start, under 0.05 m).
    let worst = out.records.iter().map(|r| r.e_max).fold(0.0, f64::max);
    assert!(worst < 0.1, "worst tracking error {worst} m");
    // Where the drones are at each arrival is the planned keyframe.
    let dir = tempfile::tempdir().unwrap();
    assert_eq!(
        export::write_csv(&p, dir.path(), 0.25, None, None).unwrap(),
        100
    );
    let csv = std::fs::read_to_string(dir.path().join("drone_00007.csv")).unwrap();
    let mut rows = csv.lines();
    assert_eq!(rows.next(), Some("t,x,y,z,r,g,b"));
    let first: Vec<f64> = rows
        .next()
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    let g = p.keyframe(0)[7];
    assert_eq!(first[0], 0.0);
    assert!((DVec3::new(first[1], first[2], first[3]) - g).length() < 1e-3);
    let arrive = p.scenes[1].t_arrive;
    let row = csv
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|x| x.parse::<f64>().unwrap())
                .collect::<Vec<_>>()
        })
        .find(|r| (r[0] - arrive).abs() < 1e-3)
        .expect("a row at the arrival instant");
    assert!((DVec3::new(row[1], row[2], row[3]) - p.keyframe(2)[7]).length() < 1e-3);
}

/// Turpin, Michael & Kumar's theorem on our assignment: starts and goals spaced at least
/// √2 d apart, optimal assignment, synchronised straight lines → never closer than d.
#[test]
fn capt_theorem_holds_for_the_optimal_assignment() {
    let mut rng = SplitMix64::new(4);
    let d = 3.0;
    let spaced = |rng: &mut SplitMix64, n: usize, z: f64| {
        let mut v: Vec<DVec3> = Vec::new();
        while v.len() < n {
            let p = DVec3::new(
                rng.symmetric() * 120.0,
                rng.symmetric() * 120.0,
                z + rng.symmetric() * 30.0,
            );
            if v.iter()
                .all(|q| q.distance(p) >= std::f64::consts::SQRT_2 * d)
            {
                v.push(p);
            }
        }
        v
    };
    for _ in 0..3 {
        let a = spaced(&mut rng, 400, 0.0);
        let b = spaced(&mut rng, 400, 20.0);
        let asg = assign(&a, &b);
        let goal: Vec<DVec3> = asg.target_of.iter().map(|&j| b[j]).collect();
        let c = capt(&a, &goal, d, 0.0, 10.0);
        assert!(c.guaranteed);
        assert!(
            c.min_distance_m >= d,
            "closest {} m < {d} m",
            c.min_distance_m
        );
        // An arbitrary (identity) assignment of the same sets does come closer.
        let bad = capt(&a, &b, d, 0.0, 10.0);
        assert!(
            bad.pairs_at_risk > 0,
            "identity assignment had no close pair"
        );
    }
}

#[test]
fn safety_report_names_what_breaks_a_limit() {
    let base = std::fs::read_to_string(asset("shows/demo_100.toml")).unwrap();
    // A ring of 100 drones 3.77 m apart: CAPT does not hold and synchronised straight lines
    // (the planner's start delays off) bring pairs within 3 m.
    let tight = base.replace("radius_m = 70.0", "radius_m = 60.0")
        + "\n[planning]\ncollision_free = false\n";
    let sh = show_text(&tight).unwrap();
    let p = plan(&sh).unwrap();
    assert!(!p.scenes[0].capt.guaranteed);
    assert!(p.scenes[0].capt.pairs_at_risk > 0);
    let rep = check_plan(&p, &sh.limits);
    let dist = &rep.items[0];
    assert!(
        !dist.ok && dist.worst < 3.0 && dist.drones.len() == 2,
        "{}",
        rep.table()
    );
    // A ring reaching 168 m: the ceiling check names a drone at the arrival time.
    let high = base.replace("center = [0.0, 0.0, 78.0]", "center = [0.0, 0.0, 98.0]");
    let sh = show_text(&high).unwrap();
    let p = plan(&sh).unwrap();
    let rep = check_plan(&p, &sh.limits);
    let ceiling = &rep.items[5];
    assert!(
        !ceiling.ok && (ceiling.worst - 168.0).abs() < 1e-9,
        "{}",
        rep.table()
    );
    assert!((ceiling.time_s - p.scenes[0].t_arrive).abs() < 1e-9);
    // The CLI exits 3 and says which limit.
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("high.toml");
    std::fs::write(
        &f,
        high.replace(
            "../images/logo.png",
            asset("images/logo.png").to_str().unwrap(),
        ),
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlight"))
        .arg("validate")
        .arg(&f)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("altitude ceiling"));
}

/// The same planned show on both backends: the GPU evaluates the piecewise-quintic
/// references in its errors kernel. Positions agree within 0.1 mm over the whole 268 s show
/// (double-float positions, f32 control math on leader-relative coordinates up to 148 m,
/// whose ulp is 15 µm: the bound is ~7 ulps; measured 9 µm), and the tracking error traces
/// within 0.2 mm (measured 19 µm).
#[test]
fn gpu_flies_a_show_like_the_cpu() {
    let Some(ctx) = common::gpu("gpu_flies_a_show_like_the_cpu") else {
        return;
    };
    let sh = demo();
    let p = plan(&sh).unwrap();
    let sc = fly::scenario(&sh, &p).unwrap();
    let VehicleSpec::Multirotor(m) = sc.vehicle else {
        panic!("shows fly multirotors")
    };
    let mut cpu = CpuBackend::new(sc.swarm(m), false);
    let mut gpu = GpuBackend::new(sc.swarm(m), ctx).unwrap();
    let steps = (sc.duration * sc.control_rate).round() as usize;
    let (rc, rg, worst_pos) = common::lockstep(&mut cpu, &mut gpu, steps, 500);
    let worst_e = rc
        .iter()
        .zip(&rg)
        .map(|(a, b)| (a.e_max - b.e_max).abs())
        .fold(0.0, f64::max);
    eprintln!("show: worst position gap {worst_pos:.3e} m, worst E gap {worst_e:.3e} m");
    assert!(worst_pos < 1e-4, "positions {worst_pos} m apart");
    assert!(worst_e < 2e-4, "tracking error traces {worst_e} m apart");
}

/// The CLI end to end on the demo: plans, validates green, flies, renders, exports; exit 0.
#[test]
fn cli_show_writes_everything_and_exits_zero() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let demo = asset("shows/demo_100.toml");
    let mut args: Vec<std::ffi::OsString> = vec!["show".into(), demo.into()];
    for a in [
        "--frames", "--fps", "0.5", "--size", "160x90", "--quiet", "--out",
    ] {
        args.push(a.into());
    }
    args.push(out.clone().into());
    let run = common::cli_ok(args);
    // What a show designer reads: the worst tracking error, when and in which scene; no
    // t5 or H_d drop (the swarm starts on its plan, E(0) = 0); no false Mesa errors.
    let said = String::from_utf8_lossy(&run.stdout);
    let err = String::from_utf8_lossy(&run.stderr);
    let m = common::json(out.join("metrics.json"));
    let worst = m["worst_error_m"].as_f64().unwrap();
    assert!(worst > 0.0 && worst < 1.0, "{worst}");
    assert!(
        said.contains(&format!("tracking error: worst {worst:.4} m at t = ")),
        "{said}"
    );
    assert!(said.contains("during the transition to \"") || said.contains("while holding \""));
    assert!(!said.contains("t5 =") && !said.contains("% drop"), "{said}");
    assert!(!err.contains("XDG_RUNTIME_DIR"), "{err}");
    let safety = common::json(out.join("safety.json"));
    let reports = safety.as_array().unwrap();
    assert_eq!(reports.len(), 2, "plan and flight");
    for r in reports {
        // The flight adds the collision check (centres within drones.size_m) and the
        // battery at landing.
        let want = if r["source"] == "flight" { 9 } else { 7 };
        assert_eq!(r["items"].as_array().unwrap().len(), want);
        assert!(
            r["items"]
                .as_array()
                .unwrap()
                .iter()
                .all(|i| i["ok"] == true),
            "{r}"
        );
    }
    let plan = common::json(out.join("plan.json"));
    assert_eq!(plan["scenes"].as_array().unwrap().len(), 3);
    // Where the time went: every planning phase is there, none negative, and together they
    // are no more than the whole command.
    let ph = common::json(out.join("phases.json"));
    let f = |k: &str| {
        ph[k]
            .as_f64()
            .unwrap_or_else(|| panic!("phases.json lacks {k}: {ph}"))
    };
    let keys = [
        "formation_s",
        "assignment_s",
        "closest_approach_s",
        "planning_other_s",
        "plan_check_s",
    ];
    assert!(keys.iter().all(|k| f(k) >= 0.0), "{ph}");
    assert!(
        f("assignment_s") > 0.0 && f("closest_approach_s") > 0.0,
        "{ph}"
    );
    let planning: f64 = keys.iter().map(|k| f(k)).sum();
    assert!(planning <= f("total_s"), "{ph}");
    assert!(said.contains("phases: formations "), "{said}");
    assert_eq!(
        std::fs::read_dir(out.join("trajectories")).unwrap().count(),
        100
    );
    // 168.6 s of show at 0.5 fps.
    let frames = std::fs::read_dir(out.join("frames")).unwrap().count();
    assert!(frames > 80, "{frames} frames");
    assert!(out.join("preview.gif").is_file() && out.join("metrics.json").is_file());
}

/// `[planning] profile = "scurve"` (the default): the demo's transitions cruise at 90 % of
/// the limits instead of peaking at them as `"quintic"` does, so the show gets much
/// shorter, and it still plans and flies within every limit, tracking to centimetres with
/// H_d monotone.
#[test]
fn s_curve_transitions_shorten_the_demo_and_stay_within_the_limits() {
    let text = std::fs::read_to_string(common::asset("shows/demo_100.toml")).unwrap();
    let quintic_text = text.replacen(
        "[[scene]]",
        "[planning]\nprofile = \"quintic\"\n\n[[scene]]",
        1,
    );
    let path = common::asset("shows/demo_100_quintic.toml"); // resolves the logo's relative path
    let q_show = swarmlight::show::file::Show::from_toml(&quintic_text, &path).unwrap();
    let sc_show = demo_unfiltered();
    assert_eq!(
        sc_show.planning.profile,
        swarmlight::show::file::Profile::Scurve,
        "S-curves are the default"
    );
    let quintic = plan(&q_show).unwrap();
    let p = plan(&sc_show).unwrap();
    println!(
        "demo: {:.1} s of show with quintics, {:.1} s with S-curves",
        quintic.duration_s, p.duration_s
    );
    assert!(p.duration_s < 0.7 * quintic.duration_s);
    let rep = check_plan(&p, &sc_show.limits);
    assert!(rep.ok(), "{}", rep.table());
    let (out, flight) = fly_checked(&sc_show, &p);
    assert!(flight.ok(), "{}", flight.table());
    // The S-curve's jerk steps cost some lag where the quintic's smooth start does not:
    // measured 0.084 m worst (quintic: under 0.05 m); a decimetre is the bound.
    let worst = out.records.iter().map(|r| r.e_max).fold(0.0, f64::max);
    assert!(worst < 0.1, "worst tracking error {worst} m");
    assert!(out.metrics.hamiltonian_monotone);
}
