//! Collisions are physics: a drone that fails in `fall` mode above two others falls through
//! them, each hit drone loses its motors too, the metrics list every collision and both
//! backends agree on who hit whom and when.

mod common;
use common::{fly, gpu, parse};
use swarmlight::sim::gpu::{GpuBackend, SampleOn};
use swarmlight::sim::{run, Backend, RunOptions, VehicleSpec};

/// Three show drones stacked 6 m apart (z = 72, 66, 60 m) and a fourth 20 m to the side;
/// the top one's motors stop at 2 s.
fn stack() -> String {
    r#"
[sim]
duration_s = 12.0
telemetry_every = 5
[vehicle]
kind = "multirotor"
[controller]
kind = "ph"
[graph]
kind = "k_nearest"
k = 2
[leader]
kind = "hold"
position = [0.0, 0.0, 60.0]
[formation]
kind = "offsets"
offsets = [[0, 0, 12], [0, 0, 6], [0, 0, 0], [20, 0, 6]]
[faults]
drones = [{ id = 0, at_s = 2.0, mode = "fall" }]
"#
    .into()
}

#[test]
fn a_falling_drone_takes_down_the_drones_below_it() {
    let sc = parse(&stack()).unwrap();
    let m = fly(&sc, false).metrics;
    let pairs: Vec<[usize; 2]> = m.collisions.iter().map(|c| c.drones).collect();
    println!("collisions: {:?}", m.collisions);
    // Drone 0 meets drone 1 (6 m below), then the two falling meet drone 2: [0, 1] first,
    // then drone 2 with one of them; the drone to the side flies on.
    assert_eq!(pairs.len(), 2, "{pairs:?}");
    assert_eq!(pairs[0], [0, 1]);
    assert_eq!(pairs[1][1], 2);
    // A free fall of 6 m takes about sqrt(2 * 6 / 9.81) = 1.1 s (drag adds a little).
    let t1 = m.collisions[0].time_s;
    assert!((3.0..3.5).contains(&t1), "first collision at {t1} s");
    assert!(m.collisions.iter().all(|c| c.distance_m < 0.38));
    // Everyone but drone 3 ends on the ground; the failures list the hit drones.
    let falls: Vec<usize> = m.failed_drones.iter().map(|f| f.drone).collect();
    assert_eq!(falls, vec![0, 1, 2]);
    for f in &m.failed_drones {
        assert_eq!(f.mode, "fall");
        assert!(f.final_position_m[2].abs() < 1e-6, "{f:?} on the ground");
    }
    let summary = swarmlight::report::summary(&m);
    assert!(summary.contains("COLLISION: drones 0 and 1"), "{summary}");
}

#[test]
fn drones_that_keep_their_distance_never_collide() {
    // The same stack with no failure: nobody is hit and the list is empty.
    let text = stack().replace(
        "[faults]\ndrones = [{ id = 0, at_s = 2.0, mode = \"fall\" }]\n",
        "",
    );
    let m = fly(&parse(&text).unwrap(), true).metrics;
    assert!(m.collisions.is_empty() && m.failed_drones.is_empty());
}

#[test]
fn the_gpu_backend_sees_the_same_collisions() {
    let Some(ctx) = gpu("collisions") else { return };
    let sc = parse(&stack()).unwrap();
    let c = fly(&sc, false).metrics;
    let VehicleSpec::Multirotor(mr) = sc.vehicle else {
        unreachable!()
    };
    for on in [SampleOn::Host, SampleOn::Gpu] {
        let mut g = GpuBackend::new(sc.swarm(mr), ctx.clone()).unwrap();
        g.set_sample_on(on);
        let gm = run(&sc, &mut g, &RunOptions::default()).unwrap().metrics;
        same_collisions(&c, &gm);
    }
}

fn same_collisions(c: &swarmlight::sim::Metrics, gm: &swarmlight::sim::Metrics) {
    assert_eq!(
        c.collisions.len(),
        gm.collisions.len(),
        "{:?}",
        gm.collisions
    );
    for (a, b) in c.collisions.iter().zip(&gm.collisions) {
        assert_eq!(a.drones, b.drones);
        // Same sample interval; the f32 fall parts by micrometres, the instant on the
        // segment by far less than a step (20 ms).
        assert!((a.time_s - b.time_s).abs() < 1e-3, "{a:?} vs {b:?}");
    }
    let (fc, fg): (Vec<_>, Vec<_>) = (
        c.failed_drones
            .iter()
            .map(|f| (f.drone, f.time_s))
            .collect(),
        gm.failed_drones
            .iter()
            .map(|f| (f.drone, f.time_s))
            .collect(),
    );
    assert_eq!(fc, fg);
}

/// The collision check takes the positions its sample has just read (no second read-back);
/// once the backend has stepped on, `positions` reads the state again (the stack's top drone
/// has fallen by then).
#[test]
fn the_gpu_backend_positions_follow_the_state_after_a_sample() {
    let Some(ctx) = gpu("positions after a sample") else {
        return;
    };
    let sc = parse(&stack()).unwrap();
    let VehicleSpec::Multirotor(mr) = sc.vehicle else {
        unreachable!()
    };
    let mut g = GpuBackend::new(sc.swarm(mr), ctx).unwrap();
    let mut recs = Vec::new();
    g.advance(3, &mut recs).unwrap();
    g.sample(false).unwrap();
    let body = |g: &mut GpuBackend<swarmlight::model::Multirotor>| -> Vec<glam::DVec3> {
        g.states().unwrap().iter().map(|s| s.p).collect()
    };
    let at_sample = g.positions().unwrap();
    assert_eq!(at_sample, body(&mut g));
    g.advance(150, &mut recs).unwrap();
    let later = g.positions().unwrap();
    assert_eq!(later, body(&mut g));
    assert!(
        later[0].z < at_sample[0].z - 1.0,
        "drone 0 fell from {} to {}",
        at_sample[0].z,
        later[0].z
    );
}
