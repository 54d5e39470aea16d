//! The CPU backend's parallel path is bit-identical to its serial path, and the same seed
//! gives the same metrics.json (wall times and `timings` aside).

mod common;
use common::{fly, multirotor_lattice, parse, scenario};

fn without_timings(mut v: serde_json::Value) -> serde_json::Value {
    let o = v.as_object_mut().unwrap();
    o.remove("wall_s");
    o.remove("drone_steps_per_s");
    o.remove("backend");
    o.remove("timings");
    v
}

#[test]
fn parallel_equals_serial_bit_for_bit() {
    // Several chunks (CHUNK = 512) so the parallel path really splits the work; the
    // filtered lattice (3 m apart, 1 m initial error) rebuilds its neighbour lists on both
    // threads, block by block.
    let filtered = multirotor_lattice(2500, 4.0) + "[safety]\nfilter = \"cbf\"\n";
    for (sc, filter) in [
        (scenario("fixed_wing_1k"), false),
        (parse(&multirotor_lattice(2500, 8.0)).unwrap(), false),
        (parse(&filtered).unwrap(), true),
    ] {
        let a = fly(&sc, false);
        let b = fly(&sc, true);
        assert_eq!(a.records.len(), b.records.len());
        if filter {
            assert!(
                a.metrics.filter_drone_periods > 100,
                "the filter must act: {}",
                a.metrics.filter_drone_periods
            );
        }
        for (x, y) in a.records.iter().zip(&b.records) {
            assert_eq!(x.filtered, y.filtered, "drones filtered at t = {}", x.t);
            assert_eq!(x.barrier_min.to_bits(), y.barrier_min.to_bits());
            assert_eq!(x.h_d.to_bits(), y.h_d.to_bits(), "H_d at t = {}", x.t);
            assert_eq!(x.e_max.to_bits(), y.e_max.to_bits());
            assert_eq!(x.e_rms.to_bits(), y.e_rms.to_bits());
            assert_eq!(x.cmd_rate_sq_sum.to_bits(), y.cmd_rate_sq_sum.to_bits());
        }
        let ja = without_timings(serde_json::to_value(&a.metrics).unwrap());
        let jb = without_timings(serde_json::to_value(&b.metrics).unwrap());
        assert_eq!(ja, jb);
    }
}

#[test]
fn same_seed_same_metrics_other_seed_other_metrics() {
    let text = multirotor_lattice(300, 10.0);
    let a = fly(&parse(&text).unwrap(), true).metrics;
    let b = fly(&parse(&text).unwrap(), true).metrics;
    let ja = without_timings(serde_json::to_value(&a).unwrap());
    assert_eq!(ja, without_timings(serde_json::to_value(&b).unwrap()));
    let c = fly(&parse(&text.replace("seed = 5", "seed = 6")).unwrap(), true).metrics;
    assert_ne!(
        a.initial_max_error_m, c.initial_max_error_m,
        "the seed drives the initial deviations"
    );
}

#[test]
fn the_backends_sample_equals_the_serial_and_the_brute_force_reduction() {
    // 2,500 multirotors (5 chunks, so the team splits them), drone 7 falls at 2 s: by 4 s it
    // is far below the lattice, so an altitude floor that counted it would say so.
    let text = multirotor_lattice(2500, 4.0).replace(
        "[initial]",
        "[faults]\ndrones = [{ id = 7, at_s = 2.0, mode = \"fall\" }]\n[initial]",
    );
    let sc = parse(&text).unwrap();
    let mut par = sc.cpu_backend(Some(true));
    let mut ser = sc.cpu_backend(Some(false));
    let mut recs = Vec::new();
    for be in [&mut par, &mut ser] {
        be.advance(200, &mut recs).unwrap();
    }
    let a = par.sample(true).unwrap();
    let b = ser.sample(true).unwrap();
    assert_eq!(a, b, "parallel and serial samples differ");
    let pos = par.positions().unwrap();
    let brute = swarmlight::spatial::min_separation_brute(&pos).unwrap();
    assert_eq!(a.closest.unwrap().0, brute.0, "closest pair");
    let live = || pos.iter().enumerate().filter(|(i, _)| *i != 7);
    let bottom = live().map(|(_, p)| p.z).fold(f64::INFINITY, f64::min);
    let top = live().map(|(_, p)| p.z).fold(f64::NEG_INFINITY, f64::max);
    assert!(
        pos[7].z < bottom - 5.0,
        "drone 7 fell: {} vs {bottom}",
        pos[7].z
    );
    assert_eq!(
        a.extremes.bottom.value, bottom,
        "the fallen drone is left out"
    );
    assert_eq!(a.extremes.top.value, top);
    assert!(a.extremes.speed_h.value > 0.0 && a.extremes.accel.value > 0.0);
    // A second sample (bounded by the first's pair) finds the same pair again.
    assert_eq!(par.sample(true).unwrap().closest, a.closest);
}

/// Sample after sample (the closest pair kept from one to the next while the lattice
/// converges, and searched afresh as drone 7 falls through it), the CPU backend's sample is
/// the serial one's and the brute force's, its `moved` bounds every drone's move since the
/// previous sample, and it keeps that sample's positions for the collision check.
#[test]
fn the_kept_closest_pair_is_exact_sample_after_sample() {
    let text = multirotor_lattice(1500, 6.0).replace(
        "[initial]",
        "[faults]\ndrones = [{ id = 7, at_s = 1.0, mode = \"fall\" }]\n[initial]",
    );
    let sc = parse(&text).unwrap();
    let mut par = sc.cpu_backend(Some(true));
    let mut ser = sc.cpu_backend(Some(false));
    let (mut recs, mut before): (_, Option<Vec<glam::DVec3>>) = (Vec::new(), None);
    for k in 0..60 {
        let a = par.sample(false).unwrap();
        assert_eq!(
            a,
            ser.sample(false).unwrap(),
            "sample {k}: parallel and serial"
        );
        let pos = par.positions().unwrap();
        let brute = swarmlight::spatial::min_separation_brute(&pos).unwrap();
        let (d, i, j) = a.closest.unwrap();
        assert_eq!(d, brute.0, "sample {k}: the closest distance");
        assert_eq!(pos[i].distance(pos[j]), d, "sample {k}: the pair named");
        let moved = a.moved.expect("the CPU sample bounds the move");
        match &before {
            Some(b) => {
                let most = pos
                    .iter()
                    .zip(b)
                    .map(|(p, q)| p.distance(*q))
                    .fold(0.0, f64::max);
                assert!(
                    most <= moved && moved < most + 1e-6,
                    "sample {k}: {most} vs {moved}"
                );
                assert_eq!(par.previous_sample_positions().unwrap().as_ref(), Some(b));
            }
            None => assert!(
                moved.is_infinite(),
                "nothing to move from at the first sample"
            ),
        }
        before = Some(pos);
        // Five steps between samples early (the kept list), then fifteen.
        let steps = if k < 30 { 5 } else { 15 };
        par.advance(steps, &mut recs).unwrap();
        ser.advance(steps, &mut recs).unwrap();
    }
}
