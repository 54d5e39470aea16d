//! Many worlds in one GPU swarm (`sim/gpu/worlds.rs`): each world of a batch flies as the
//! single GPU flight of its seed. The states are the same bits (each world's drones hash,
//! index and sum over their own world's neighbours in the same order as alone), so the
//! positions at every sample, the links that drop, the drones that fail and the safety
//! filter's decisions are *equal*; so are the records that are maxima or counts. Only the
//! records that are sums over the drones (`H_d`, the RMS error, the command-rate sums, the
//! ZOH allowance) may differ: the batch folds each world's drones in index order, a single
//! flight in its workgroup tree (subgroup operations where the device has them), and f32
//! sums of the same `n` terms in two orders differ by at most `2 (n - 1) u sum |x_i|`
//! (`u` = 2^-24; Higham, "Accuracy and Stability of Numerical Algorithms", 2nd ed., §4.2).
//! Worlds that saw each other's drones through the filter's shared grid, or shared a seed,
//! would part from their single flights within steps.

mod common;
use common::{gpu, multirotor_lattice, parse};
use glam::DVec3;
use swarmlight::sim::gpu::GpuBackend;
use swarmlight::sim::{gpu_worlds_on, run, Backend, RunOptions, RunOutput, Scenario, VehicleSpec};
use swarmlight::world::faults::FaultMode;

/// Drones per world.
const N: usize = 300;

/// A crowded, windy, noisy, faulty lattice under the safety filter: 300 drones 3 m apart
/// (the filter's distance is above it, so it acts), turbulence, RTK float, bursty link
/// drops, a scheduled fall and random failures (a different set per seed: about 10 of 300
/// in 12 s at 10 per drone-hour).
fn world_text(seed: u64) -> String {
    multirotor_lattice(N, 12.0)
        .replace("seed = 5", &format!("seed = {seed}"))
        .replace(
            "[initial]",
            r#"[wind]
mean_mps = [6.0, 2.0, 0.0]
turbulence = "light"
[position_error]
kind = "rtk_float"
[faults]
drones = [{ id = 17, at_s = 2.0, mode = "fall" }]
failure_rate_per_hour = 10.0
link_drop = 0.1
link_burst_s = 0.5
[safety]
filter = "cbf"
min_distance_m = 2.5
[initial]"#,
        )
        .replace("r_z = 1.5", "r_z = 1.5\nki = 0.5")
        .replace(
            "kind = \"multirotor\"",
            "kind = \"multirotor\"\ndownwash = true",
        )
}

/// A flight's records, metrics and end positions.
struct Flown {
    out: RunOutput,
    end: Vec<DVec3>,
}

fn fly(sc: &Scenario, be: &mut dyn Backend) -> Flown {
    let out = run(sc, be, &RunOptions::default()).expect("the flight runs");
    let end = be.positions().expect("positions at the end");
    Flown { out, end }
}

/// Each seed alone on the GPU, then all as one swarm (each world's run loop on a thread).
fn both(seeds: &[u64]) -> Option<(Vec<Flown>, Vec<Flown>)> {
    let ctx = gpu("many worlds in one swarm")?;
    let scs: Vec<Scenario> = seeds
        .iter()
        .map(|&s| parse(&world_text(s)).unwrap())
        .collect();
    let single: Vec<Flown> = scs
        .iter()
        .map(|sc| {
            let VehicleSpec::Multirotor(m) = sc.vehicle else {
                unreachable!()
            };
            let mut be = GpuBackend::new(sc.swarm(m), ctx.clone()).unwrap();
            fly(sc, &mut be)
        })
        .collect();
    let views = gpu_worlds_on(&scs, ctx).unwrap();
    let batched = std::thread::scope(|s| {
        let runs: Vec<_> = views
            .into_iter()
            .zip(&scs)
            .map(|(mut be, sc)| s.spawn(move || fly(sc, be.as_mut())))
            .collect();
        runs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    Some((single, batched))
}

/// Asserts two flights' positions are the same bits, naming the first drone that differs.
fn assert_same(a: &[DVec3], b: &[DVec3], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: drones");
    if let Some(i) = (0..a.len()).find(|&i| a[i] != b[i]) {
        let apart = a
            .iter()
            .zip(b)
            .map(|(p, q)| p.distance(*q))
            .fold(0.0, f64::max);
        panic!(
            "{what}: drone {i} at {} alone, {} in the swarm ({} drones differ, up to {apart:.3e} m)",
            a[i],
            b[i],
            a.iter().zip(b).filter(|(p, q)| p != q).count()
        );
    }
}

/// The f32 bound on a sum of `n` terms folded in two orders, given `sum |x_i|`.
fn sum_bound(n: usize, abs_sum: f64) -> f64 {
    2.0 * (n as f64 - 1.0) * (f32::EPSILON as f64 / 2.0) * abs_sum + 1e-30
}

#[test]
fn each_world_flies_as_its_single_flight() {
    let seeds = [5, 6, 7];
    let Some((single, batched)) = both(&seeds) else {
        return;
    };
    for (k, (a, b)) in single.iter().zip(&batched).enumerate() {
        let (ma, mb) = (&a.out.metrics, &b.out.metrics);
        let seed = seeds[k];
        assert_same(&a.end, &b.end, &format!("seed {seed}: end positions"));
        assert_eq!(a.out.records.len(), b.out.records.len());
        let mut worst = 0.0f64;
        for (step, (ra, rb)) in a.out.records.iter().zip(&b.out.records).enumerate() {
            let at = format!("seed {seed}, step {step}");
            assert_eq!(ra.e_max, rb.e_max, "{at}: E");
            assert_eq!(ra.cohesion, rb.cohesion, "{at}: cohesion");
            assert_eq!(
                (ra.saturated, ra.dropped, ra.healthy, ra.filtered),
                (rb.saturated, rb.dropped, rb.healthy, rb.filtered),
                "{at}: counts"
            );
            assert_eq!(ra.barrier_min, rb.barrier_min, "{at}: barrier");
            // Sums of non-negative terms: sum |x| is the sum itself. The RMS error's sum of
            // squares is e_rms^2 n; the rate sum is bounded through its squares
            // (Cauchy-Schwarz: sum |x| <= sqrt(n sum x^2)).
            let n = ra.healthy as usize;
            let e_sq = |r: &swarmlight::sim::StepRecord| r.e_rms * r.e_rms * n.max(1) as f64;
            let checks = [
                ("H_d", ra.h_d, rb.h_d, ra.h_d.abs()),
                ("e_rms^2 n", e_sq(ra), e_sq(rb), e_sq(ra)),
                (
                    "rate^2 sum",
                    ra.cmd_rate_sq_sum,
                    rb.cmd_rate_sq_sum,
                    ra.cmd_rate_sq_sum,
                ),
                (
                    "rate sum",
                    ra.cmd_rate_sum,
                    rb.cmd_rate_sum,
                    (N as f64 * ra.cmd_rate_sq_sum).sqrt(),
                ),
            ];
            for (what, x, y, abs_sum) in checks {
                let d = (x - y).abs();
                // The f64 square roots and products around the f32 sums add a few f64 ulps.
                let bound = 2.0 * sum_bound(N, abs_sum) + 1e-12 * abs_sum;
                assert!(
                    d <= bound,
                    "{at}: {what} {x} against {y} (bound {bound:.3e})"
                );
                if abs_sum > 0.0 {
                    worst = worst.max(d / abs_sum);
                }
            }
        }
        assert_eq!(ma.min_separation_m, mb.min_separation_m, "seed {seed}");
        assert_eq!(ma.min_separation_pair, mb.min_separation_pair);
        assert_eq!(ma.min_separation_time_s, mb.min_separation_time_s);
        assert_eq!(ma.worst_error_m, mb.worst_error_m);
        assert_eq!(ma.links_dropped_fraction, mb.links_dropped_fraction);
        assert_eq!(ma.closest_to_failed_m, mb.closest_to_failed_m);
        assert_eq!(ma.components_max, mb.components_max);
        assert_eq!(ma.filter_periods, mb.filter_periods);
        let fails = |m: &swarmlight::sim::Metrics| -> Vec<(usize, f64, String, [f64; 3])> {
            m.failed_drones
                .iter()
                .map(|f| (f.drone, f.time_s, f.mode.clone(), f.final_position_m))
                .collect()
        };
        assert_eq!(fails(ma), fails(mb), "seed {seed}: failed drones");
        assert_eq!(ma.collisions.len(), mb.collisions.len());
        assert_eq!(ma.battery, mb.battery, "seed {seed}: batteries");
        println!(
            "seed {seed}: {} failed, {} collisions, filter acted in {} periods, links down {:.4}, closest {:.3} m; sums' worst relative difference {worst:.1e}",
            ma.failed_drones.len(),
            ma.collisions.len(),
            ma.filter_periods,
            ma.links_dropped_fraction,
            ma.min_separation_m.unwrap_or(f64::NAN)
        );
    }
    // The seeds gave different worlds (else the test could not tell worlds apart).
    assert_ne!(single[0].end, single[1].end);
    let failed = |k: usize| single[k].out.metrics.failed_drones.len();
    assert!(
        failed(0) > 1 && failed(1) > 1 && failed(0) < N / 2,
        "random failures in each world, and most drones flying"
    );
    assert!(single[0].out.metrics.filter_periods > 0, "the filter acted");
}

/// One world's drones failed by its run loop mid-flight (as a collision or a failsafe
/// does): with no failure scheduled the kernels were compiled without failures, and the
/// whole swarm's are compiled again with them, while the other worlds fly on as alone.
#[test]
fn failing_one_world_mid_flight_leaves_the_others_alone() {
    let Some(ctx) = gpu("failing one world") else {
        return;
    };
    let calm = |seed: u64| {
        let t = world_text(seed);
        let a = t.find("[faults]").unwrap();
        let b = t.find("[safety]").unwrap();
        parse(&format!("{}{}", &t[..a], &t[b..])).unwrap()
    };
    let scs: Vec<Scenario> = [5, 6].map(calm).to_vec();
    // 100 steps; world 1 fails drones 3 (fall) and 4 (land) after the 50th.
    let fly = |be: &mut dyn Backend, w: usize| -> Vec<DVec3> {
        let mut recs = Vec::new();
        be.advance(50, &mut recs).unwrap();
        if w == 1 {
            be.fail(&[3], FaultMode::Fall).unwrap();
            be.fail(&[4], FaultMode::Land).unwrap();
        }
        be.advance(50, &mut recs).unwrap();
        be.positions().unwrap()
    };
    let single: Vec<Vec<DVec3>> = scs
        .iter()
        .enumerate()
        .map(|(w, sc)| {
            let VehicleSpec::Multirotor(m) = sc.vehicle else {
                unreachable!()
            };
            fly(&mut GpuBackend::new(sc.swarm(m), ctx.clone()).unwrap(), w)
        })
        .collect();
    let views = gpu_worlds_on(&scs, ctx).unwrap();
    let batched: Vec<Vec<DVec3>> = std::thread::scope(|s| {
        let runs: Vec<_> = views
            .into_iter()
            .enumerate()
            .map(|(w, mut be)| s.spawn(move || fly(be.as_mut(), w)))
            .collect();
        runs.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_same(&single[0], &batched[0], "world 0");
    assert_same(&single[1], &batched[1], "world 1");
    // The failed drones fell and landed: they are below the others.
    let mean_z = single[1].iter().map(|p| p.z).sum::<f64>() / N as f64;
    assert!(single[1][3].z < mean_z - 1.0 && single[1][4].z < mean_z);
}

#[test]
fn worlds_of_different_plans_are_refused() {
    let Some(ctx) = gpu("worlds of different plans") else {
        return;
    };
    let a = parse(&world_text(5)).unwrap();
    let b = parse(&world_text(6).replace("spacing_m = 3.0", "spacing_m = 3.5")).unwrap();
    let err = gpu_worlds_on(&[a, b], ctx).err().expect("refused");
    assert!(
        err.to_string().contains("may differ only in their seed"),
        "{err}"
    );
}
