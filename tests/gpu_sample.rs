//! A sample reduced on the GPU names the drones the host's reduction of the read-back state
//! names, with the same values (each measured in f64 from the named drone's state): the
//! closest pair, the altitude extremes over the drones still flying, and the speed and
//! acceleration maxima. And a show flown with either reduction gives the same report.

mod common;

use swarmlight::sim::gpu::{GpuBackend, SampleOn};
use swarmlight::sim::{run_monitored, Backend, Extreme, RunOptions, Sample, VehicleSpec};
use swarmlight::world::faults::FaultMode;

/// The closest pairs agree to the f32 rounding of a squared distance (a relative 1e-7 of
/// ~3 m: within 1e-6 m); where both name the same pair, exactly.
fn same_pair(h: &Sample, g: &Sample) {
    let (Some(a), Some(b)) = (h.closest, g.closest) else {
        panic!("closest: host {:?}, gpu {:?}", h.closest, g.closest);
    };
    assert!((a.0 - b.0).abs() <= 1e-6, "closest: host {a:?}, gpu {b:?}");
    if (a.1, a.2) == (b.1, b.2) {
        assert_eq!(a.0.to_bits(), b.0.to_bits(), "{a:?} vs {b:?}");
    }
}

/// Each extreme names the same drone with the same value, or (a tie within the f32 rounding
/// of the GPU's comparison: 1e-6 relative, or 1e-5 in m, m/s, m/s² near zero, where f32
/// loses the f64 rounding of g) another drone with a value as close.
fn same_extreme(what: &str, h: Extreme, g: Extreme) {
    if h.drone == g.drone {
        assert_eq!(
            h.value.to_bits(),
            g.value.to_bits(),
            "{what}: {h:?} vs {g:?}"
        );
    } else {
        let tol = 1e-6 * h.value.abs() + 1e-5;
        assert!(
            h.drone.is_some() && g.drone.is_some() && (h.value - g.value).abs() <= tol,
            "{what}: host {h:?}, gpu {g:?}"
        );
    }
}

fn same_sample(h: &Sample, g: &Sample) {
    same_pair(h, g);
    let (a, b) = (&h.extremes, &g.extremes);
    same_extreme("top", a.top, b.top);
    same_extreme("bottom", a.bottom, b.bottom);
    same_extreme("speed_h", a.speed_h, b.speed_h);
    same_extreme("climb", a.climb, b.climb);
    same_extreme("descent", a.descent, b.descent);
    same_extreme("accel", a.accel, b.accel);
}

#[test]
fn the_gpu_sample_names_the_hosts_drones() {
    let Some(ctx) = common::gpu("the_gpu_sample_names_the_hosts_drones") else {
        return;
    };
    // 2,000 multirotors pulling into a 5 m lattice from 1 m errors, and from up to 2 m
    // above or below it: all moving, no two at one altitude.
    let sc = swarmlight::bench::filter_scenario(2000, false).unwrap();
    let VehicleSpec::Multirotor(mr) = sc.vehicle else {
        unreachable!()
    };
    let swarm = sc.swarm(mr);
    let mut rng = swarmlight::rng::SplitMix64::new(11);
    let mut start = swarm.initial_states();
    for s in &mut start {
        s.p.z += 2.0 * rng.symmetric();
    }
    let mut g = GpuBackend::new(swarm, ctx).unwrap();
    g.set_states(&start);
    let mut recs = Vec::new();
    let mut compared = 0;
    for round in 0..6 {
        g.advance(7, &mut recs).unwrap();
        if round == 3 {
            // The highest drone fails: both reductions must leave it out of the extremes.
            g.set_sample_on(SampleOn::Host);
            let top = g.sample(true).unwrap().extremes.top.drone.unwrap();
            g.fail(&[top], FaultMode::Hover).unwrap();
            g.advance(1, &mut recs).unwrap();
        }
        for kinematics in [true, false] {
            g.set_sample_on(SampleOn::Host);
            let h = g.sample(kinematics).unwrap();
            g.set_sample_on(SampleOn::Gpu);
            let s = g.sample(kinematics).unwrap();
            same_sample(&h, &s);
            if !kinematics {
                assert_eq!(s.extremes.speed_h.drone, None, "no kinematics asked");
            }
            compared += 1;
        }
    }
    assert_eq!(compared, 12);
    assert_eq!(g.gpu_samples(), 12, "every GPU sample had its bound");
}

#[test]
fn a_show_reports_the_same_flight_with_either_sample() {
    let Some(ctx) = common::gpu("a_show_reports_the_same_flight_with_either_sample") else {
        return;
    };
    let path = common::asset("shows/demo_100.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let sh = swarmlight::show::file::Show::from_toml(&text, &path).unwrap();
    let p = swarmlight::show::plan::plan(&sh).unwrap();
    let sc = swarmlight::show::fly::scenario(&sh, &p).unwrap();
    let VehicleSpec::Multirotor(mr) = sc.vehicle else {
        unreachable!()
    };
    let opts = RunOptions {
        kinematics: true,
        duration: Some(40.0),
        ..Default::default()
    };
    let mut flights = Vec::new();
    for on in [SampleOn::Host, SampleOn::Gpu] {
        let mut g = GpuBackend::new(sc.swarm(mr), ctx.clone()).unwrap();
        g.set_sample_on(on);
        let mut samples = Vec::new();
        let out = run_monitored(&sc, &mut g, &opts, &mut |s| samples.push(*s)).unwrap();
        if on == SampleOn::Gpu {
            // All but the first (which gives the bound) on the GPU, and the collision
            // check reads the state back only at the first two (no move known yet).
            assert_eq!(g.gpu_samples() as usize, samples.len() - 1);
            assert!(g.state_reads() <= 2, "{} read-backs", g.state_reads());
        }
        flights.push((out, samples));
    }
    let ((a, sa), (b, sb)) = (&flights[0], &flights[1]);
    assert_eq!(sa.len(), sb.len());
    for (h, g) in sa.iter().zip(sb) {
        assert_eq!(h.t, g.t);
        same_sample(h, g);
    }
    assert_eq!(a.metrics.collisions, b.metrics.collisions);
    assert_eq!(a.records.len(), b.records.len());
    for (x, y) in a.records.iter().zip(&b.records) {
        assert_eq!(
            x.h_d.to_bits(),
            y.h_d.to_bits(),
            "the sample changes no step"
        );
    }
}

/// The GPU's sample reports the largest move since the previous GPU sample (an upper bound
/// within 1e-5 m of the true one) and keeps that sample's positions for the collision check;
/// after a host sample it knows no move.
#[test]
fn the_gpu_sample_bounds_the_moves_and_keeps_the_previous_positions() {
    let Some(ctx) = common::gpu("the_gpu_sample_bounds_the_moves") else {
        return;
    };
    let sc = swarmlight::bench::filter_scenario(2000, false).unwrap();
    let VehicleSpec::Multirotor(mr) = sc.vehicle else {
        unreachable!()
    };
    let mut g = GpuBackend::new(sc.swarm(mr), ctx).unwrap();
    g.set_sample_on(SampleOn::Gpu);
    let mut recs = Vec::new();
    let mut step_and_sample = |g: &mut GpuBackend<_>| {
        g.advance(5, &mut recs).unwrap();
        g.sample(true).unwrap()
    };
    // The first sample is the host's (no bound yet), the second has no GPU sample before.
    assert_eq!(step_and_sample(&mut g).moved, None);
    assert_eq!(step_and_sample(&mut g).moved, None);
    let p1 = g.positions().unwrap();
    let s2 = step_and_sample(&mut g);
    let p2 = g.positions().unwrap();
    let largest = p1
        .iter()
        .zip(&p2)
        .map(|(a, b)| a.distance(*b))
        .fold(0.0, f64::max);
    let moved = s2.moved.unwrap();
    assert!(
        largest > 0.01 && moved >= largest && moved <= largest + 1e-5,
        "moved {moved}, largest {largest}"
    );
    assert_eq!(g.previous_sample_positions().unwrap().unwrap(), p1);
    // A host sample in between: the GPU's next sample cannot know the moves.
    g.set_sample_on(SampleOn::Host);
    step_and_sample(&mut g);
    g.set_sample_on(SampleOn::Gpu);
    assert_eq!(step_and_sample(&mut g).moved, None);
    assert!(step_and_sample(&mut g).moved.is_some());
}
