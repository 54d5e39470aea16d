//! The safety filter on the GPU against the CPU: the same decisions (drones filtered, step
//! by step) on a hand-made 7-drone case, and the 500-500 wall swap's closest approach within
//! tolerance. A planted sign error in the barrier on either side fails these.

mod common;
use common::asset;
use glam::DVec3;
use swarmlight::reference::Segment;
use swarmlight::show::file::Show;
use swarmlight::show::fly;
use swarmlight::show::plan::Plan;
use swarmlight::sim::gpu::GpuBackend;
use swarmlight::sim::{Backend, StepRecord, VehicleSpec};

/// Seven drones: six on a 7 m hexagon (slightly irregular, so no symmetry is left for
/// rounding to break) crossing to the opposite vertex through the centre in 10 s, where the
/// seventh holds; every other one `lift` m higher, and `limits` added to the show's text.
fn seven_with(limits: &str, lift: f64) -> (Show, Plan) {
    // γ = 1 (not the default 3): the backends' decisions are compared where a rounding
    // difference cannot tip one (at γ = 3 the barrier gap measured 3.9e-3 m/s).
    let text = format!("name = \"seven\"\n[safety]\ngamma_per_s = 1.0\n[drones]\ncount = 7\n{limits}[[scene]]\nformation = {{ kind = \"grid\", spacing_m = 8.0 }}\ncenter = [0.0, 0.0, 30.0]\n");
    let sh = Show::from_toml(&text, &asset("shows/test.toml")).unwrap();
    let mut a = vec![DVec3::new(0.0, 0.0, 30.0)];
    for k in 0..6 {
        let th = k as f64 * std::f64::consts::PI / 3.0 + 0.05 * k as f64;
        a.push(DVec3::new(
            7.0 * th.cos(),
            7.0 * th.sin(),
            30.0 + 0.3 * k as f64 + lift * (k % 2) as f64,
        ));
    }
    let mut b = vec![a[0]];
    for k in 0..6 {
        b.push(a[1 + (k + 3) % 6] + DVec3::new(0.0, 0.0, 0.1));
    }
    let mut keyframes = a;
    keyframes.extend(b);
    let plan = Plan {
        n: 7,
        keyframes,
        colors: vec![[1.0; 3]; 14],
        segments: vec![Segment {
            t0: 1.0,
            t1: 11.0,
            from: 0,
            to: 1,
            ..Default::default()
        }],
        levels: vec![0; 14],
        scenes: vec![],
        duration_s: 30.0,
        seconds: 0.0,
        formation_s: 0.0,
        assignment_s: 0.0,
    };
    (sh, plan)
}

/// Filtered drone-periods of a run.
fn total(r: &[StepRecord]) -> f64 {
    r.iter().map(|x| x.filtered as f64).sum()
}

/// Its lowest barrier, m/s.
fn lowest(r: &[StepRecord]) -> f64 {
    r.iter()
        .map(|x| x.barrier_min)
        .fold(f64::INFINITY, f64::min)
}

fn seven() -> (Show, Plan) {
    seven_with("", 0.0)
}

fn both(sh: &Show, p: &Plan, steps: usize) -> Option<(Vec<StepRecord>, Vec<StepRecord>, f64)> {
    let ctx = common::gpu("gpu filter")?;
    let sc = fly::scenario(sh, p).unwrap();
    let VehicleSpec::Multirotor(m) = sc.vehicle else {
        unreachable!()
    };
    let mut cpu = sc.cpu_backend(Some(false));
    let mut gpu = GpuBackend::new(sc.swarm(m), ctx).unwrap();
    let (rc, rg, worst) = common::lockstep(cpu.as_mut(), &mut gpu, steps, 100);
    Some((rc, rg, worst))
}

/// The filter's decisions on the 7-drone crossing on both backends. With the show drone's
/// lagged cascade the filtered closed loop amplifies f32 rounding (the flights part by
/// centimetres over 20 s even while every decision agrees), so the comparison is what the
/// flight shows: the same decisions at every step until a constraint at its boundary first
/// tips (measured: step 942 of 1500), the same total of filtered drone-periods within 5 %
/// and the same lowest barrier within 1e-2 m/s (measured: -0.199 on both). A sign error in the
/// barrier on either side fails all three.
#[test]
fn seven_drones_get_the_same_filter_decisions() {
    let (sh, p) = seven();
    let Some((rc, rg, worst)) = both(&sh, &p, 1500) else {
        return;
    };
    let first_tip = rc
        .iter()
        .zip(&rg)
        .position(|(a, b)| a.filtered != b.filtered)
        .unwrap_or(rc.len());
    let (ac, ag) = (total(&rc), total(&rg));
    let (lc, lg) = (lowest(&rc), lowest(&rg));
    eprintln!("seven: filtered drone-periods cpu {ac} gpu {ag}; first tip at step {first_tip}; lowest barrier cpu {lc:.4} gpu {lg:.4}; position gap at the end {worst:.2e} m");
    assert!(ac > 50.0, "the case must exercise the filter: {ac}");
    assert!(first_tip >= 300, "decisions part at step {first_tip}");
    assert!((ac - ag).abs() <= 0.05 * ac, "{ac} {ag}");
    assert!((lc - lg).abs() < 1e-2, "{lc} {lg}");
}

/// The seven with every other drone 2.5 m higher and the ellipsoid of a 6 m vertical
/// minimum (`[limits] min_vertical_m`): the filter works where z is halved, on the GPU as on
/// the CPU (`zs` in errors.wgsl and control.wgsl). The same checks as above; the sphere's
/// filter acts on a different number of drone-periods (so a GPU that ignored the scale
/// would fail the 5 %; measured: 5,878 and 5,881 against the sphere's 4,839).
#[test]
fn seven_drones_get_the_same_decisions_in_the_ellipsoid() {
    let (sh, p) = seven_with("[limits]\nmin_vertical_m = 6.0\n", 2.5);
    let Some((rc, rg, _)) = both(&sh, &p, 1500) else {
        return;
    };
    let (round, pr) = seven_with("", 2.5);
    let Some((rs, _, _)) = both(&round, &pr, 1500) else {
        return;
    };
    let (ac, ag, asp) = (total(&rc), total(&rg), total(&rs));
    let (lc, lg) = (lowest(&rc), lowest(&rg));
    eprintln!("seven, ellipsoid: filtered drone-periods cpu {ac} gpu {ag} (sphere {asp}); lowest barrier cpu {lc:.4} gpu {lg:.4}");
    assert!(ac > 50.0, "the case must exercise the filter: {ac}");
    assert!((ac - ag).abs() <= 0.05 * ac, "{ac} {ag}");
    assert!(
        (ac - asp).abs() > 0.1 * ac,
        "the ellipsoid must change the case: {ac} {asp}"
    );
    assert!((lc - lg).abs() < 1e-2, "{lc} {lg}");
}

/// The 500-500 wall swap of tests/filter.rs on both backends, the distance checked at every
/// control step: the closest approaches agree within 5 cm (the filter holds pairs at
/// `D_s` = 3.5 m; f32 rounding shifts when each pair's constraint engages by a step or so,
/// about 1 cm at these closing speeds), and both stay above the 3 m minimum.
#[test]
fn the_wall_swap_keeps_its_distance_on_the_gpu_like_the_cpu() {
    let Some(ctx) = common::gpu("wall swap on the gpu") else {
        return;
    };
    let (nx, nz, s) = (25usize, 20usize, 8.0);
    let mut a = Vec::new();
    for iz in 0..nz {
        for iy in 0..nx {
            a.push(DVec3::new(
                -30.0,
                (iy as f64 - 12.0) * s,
                20.0 + iz as f64 * s,
            ));
        }
    }
    let b: Vec<DVec3> = a
        .iter()
        .map(|p| DVec3::new(30.0, p.y + 0.5, p.z + 0.5))
        .collect();
    let n = 2 * a.len();
    let mut keyframes: Vec<DVec3> = a.iter().chain(&b).copied().collect();
    keyframes.extend(b.iter().chain(&a).copied());
    let p = Plan {
        n,
        keyframes,
        colors: vec![[1.0; 3]; 2 * n],
        segments: vec![Segment {
            t0: 2.0,
            t1: 42.0,
            from: 0,
            to: 1,
            ..Default::default()
        }],
        levels: vec![0; 2 * n],
        scenes: vec![],
        duration_s: 50.0,
        seconds: 0.0,
        formation_s: 0.0,
        assignment_s: 0.0,
    };
    // γ = 1, as in the seven-drone case: at the default 3 the f32 GPU and the f64 CPU
    // brake a crowd of 1,000 a little differently (measured 3.349 vs 3.414 m, both safe).
    let text = format!("name = \"swap\"\n[safety]\ngamma_per_s = 1.0\n[drones]\ncount = {n}\n[[scene]]\nformation = {{ kind = \"grid\", spacing_m = 8.0 }}\ncenter = [0.0, 0.0, 50.0]\n");
    let sh = Show::from_toml(&text, &asset("shows/test.toml")).unwrap();
    let mut sc = fly::scenario(&sh, &p).unwrap();
    sc.telemetry_every = 1;
    let VehicleSpec::Multirotor(m) = sc.vehicle else {
        unreachable!()
    };
    let closest = |be: &mut dyn Backend| {
        let mut d = f64::INFINITY;
        swarmlight::sim::run_monitored(&sc, be, &Default::default(), &mut |s| {
            if let Some((x, _, _)) = s.closest {
                d = d.min(x);
            }
        })
        .unwrap();
        d
    };
    let d_cpu = closest(sc.cpu_backend(Some(true)).as_mut());
    let d_gpu = closest(&mut GpuBackend::new(sc.swarm(m), ctx).unwrap());
    eprintln!("wall swap: closest {d_cpu:.4} m on the CPU, {d_gpu:.4} m on the GPU");
    assert!(d_cpu >= 3.0 && d_gpu >= 3.0);
    assert!((d_cpu - d_gpu).abs() < 0.05, "{d_cpu} {d_gpu}");
}
