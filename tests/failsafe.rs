//! The show firmware's failsafes in flight (`sim/failsafe.rs`, Skybrush's defaults): the hard
//! fence cuts the motors of drones that stay 25 m beyond the site's fence for 5 s, the same
//! drones at the same samples on the CPU and the GPU, and they fall to impact points the
//! flight reports against the audience; the Melbourne case (a show planned for calm air,
//! flown in 18 m/s at altitude) is NO-GO.

mod common;
use common::{asset, gpu};
use swarmlight::show::{fly, open, plan, site_fit};
use swarmlight::sim::run::{run, RunOptions};

/// first_show on the lakeside site with its fence's north side moved to x = 17 m (the
/// takeoff grid reaches 15.75 m): the ring (45 m radius, along x) reaches 28 m beyond it, so
/// every ring drone north of x = 42 m is past the hard fence (25 m beyond) and its motors
/// are cut 5 s later.
fn tight_fence() -> std::path::PathBuf {
    let t = std::fs::read_to_string(asset("sites/lakeside.toml")).unwrap();
    let t = t.replace("[48.0, -28.0], [48.0, 28.0]", "[17.0, -28.0], [17.0, 28.0]");
    let dir = std::env::temp_dir().join(format!("swarmlight_failsafe_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("tight.toml");
    std::fs::write(&p, t).unwrap();
    p
}

fn scenario(flags: &open::WorldFlags) -> (swarmlight::show::file::Show, swarmlight::sim::Scenario) {
    let sh = open::open(&asset("shows/first_show.toml"), flags).unwrap();
    let p = plan::plan(&sh).unwrap();
    let sc = fly::scenario(&sh, &p).unwrap();
    (sh, sc)
}

#[test]
fn the_hard_fence_cuts_the_same_drones_on_both_backends() {
    let flags = open::WorldFlags {
        site: Some(tight_fence()),
        ..Default::default()
    };
    let (sh, sc) = scenario(&flags);
    let mut be = sc.cpu_backend(Some(true));
    let cpu = run(&sc, be.as_mut(), &RunOptions::default())
        .unwrap()
        .metrics;
    let fs = cpu.failsafe.as_ref().unwrap();
    let cut: Vec<(usize, f64)> = fs
        .events
        .iter()
        .filter(|e| e.what == "hard_fence")
        .map(|e| (e.drone, e.time_s))
        .collect();
    // The drones cut are those whose ring place lies more than 25 m beyond x = 17: x > 42,
    // i.e. within acos(42 / 45) = 21° of the ring's north end.
    let p = plan::plan(&sh).unwrap();
    let r = p.scenes.iter().find(|s| s.name == "ring").unwrap();
    let ring: Vec<glam::DVec3> = (0..p.n)
        .map(|i| p.motion(i, 0.5 * (r.t_arrive + r.t_end)).0)
        .collect();
    let beyond: Vec<usize> = (0..p.n).filter(|&i| ring[i].x > 42.0 + 0.5).collect();
    let mut ids: Vec<usize> = cut.iter().map(|c| c.0).collect();
    ids.sort_unstable();
    eprintln!(
        "hard fence: {} cut ({ids:?}), {} ring places beyond 42 m; failed {:?}",
        cut.len(),
        beyond.len(),
        cpu.failed_drones
            .iter()
            .map(|f| (f.drone, f.time_s, f.mode.clone()))
            .collect::<Vec<_>>()
    );
    // Every drone cut has its ring place beyond, and most of those places' drones are cut
    // (measured: 6 of 7; the seventh never stayed beyond for 5 s in a row).
    assert!(ids.len() + 2 >= beyond.len(), "{beyond:?} {ids:?}");
    assert!(ids.iter().all(|&i| ring[i].x > 42.0 - 0.5), "{ids:?}");
    // Each fell (a failure of mode fall) and lies on the ground.
    for &(i, _) in &cut {
        let f = cpu.failed_drones.iter().find(|f| f.drone == i).unwrap();
        assert_eq!(f.mode, "fall");
        assert!(f.final_position_m[2] < 0.01, "{f:?}");
    }
    let impacts = site_fit::impacts(sh.site.as_ref(), &cpu);
    assert_eq!(impacts.len(), cut.len());
    assert!(impacts.iter().all(|i| i.audience_m.is_some()));
    let Some(ctx) = gpu("hard fence on the GPU") else {
        return;
    };
    let mut be = sc.gpu_backend_on(ctx).unwrap();
    let g = run(&sc, be.as_mut(), &RunOptions::default())
        .unwrap()
        .metrics;
    let gcut: Vec<(usize, f64)> = g
        .failsafe
        .as_ref()
        .unwrap()
        .events
        .iter()
        .filter(|e| e.what == "hard_fence")
        .map(|e| (e.drone, e.time_s))
        .collect();
    // The same drones at the same samples (the f32 GPU tracks the CPU within millimetres,
    // far below what would move a crossing by a 0.1 s sample).
    assert_eq!(gcut, cut);
    for f in &cpu.failed_drones {
        let o = g.failed_drones.iter().find(|o| o.drone == f.drone).unwrap();
        let d = glam::DVec3::from_array(o.final_position_m)
            .distance(glam::DVec3::from_array(f.final_position_m));
        assert!(d < 0.05, "drone {}: impact {d} m apart", f.drone);
    }
}

/// The Melbourne case: planned for calm air, flown with 13 m/s at 10 m (18 m/s at 100 m by
/// the open-terrain profile) blowing towards the east lawn: drones leave their bubbles,
/// collide or are cut by the hard fence and fall. The flight breaks its limits (exit 3).
#[test]
fn the_melbourne_case_is_no_go() {
    let flags = open::WorldFlags {
        site: Some(asset("sites/lakeside.toml")),
        wind: Some(vec![0.0, -13.0, 0.0]),
        wind_at: Some(10.0),
        turbulence: Some("light".into()),
        keep_plan: true,
        ..Default::default()
    };
    let (sh, sc) = scenario(&flags);
    // The plan is the calm one (its length as in calm air).
    let calm =
        plan::plan(&open::open(&asset("shows/first_show.toml"), &Default::default()).unwrap())
            .unwrap();
    assert!((sc.duration - calm.duration_s).abs() < 1e-9);
    let mut be = sc.cpu_backend(Some(true));
    let m = run(&sc, be.as_mut(), &RunOptions::default())
        .unwrap()
        .metrics;
    let fs = m.failsafe.as_ref().unwrap();
    let impacts = site_fit::impacts(sh.site.as_ref(), &m);
    eprintln!(
        "Melbourne: {} left their bubble, {} fell; {}",
        fs.left_bubble,
        impacts.len(),
        site_fit::describe_failsafes(sh.site.as_ref(), &m, &impacts)
    );
    assert!(fs.left_bubble > 0 && !impacts.is_empty());
    assert!(fs
        .events
        .iter()
        .any(|e| e.what == "bubble" && e.action == "report"));
}
