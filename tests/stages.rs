//! `bench --stages`: every stage of the CPU step is timed, the stages add up to no more than
//! the step, and timing them changes nothing in the flight.

use swarmlight::sim::cpu::{CpuBackend, Stage};
use swarmlight::sim::{Backend, VehicleSpec};

/// Each stage that runs on the filter bench's lattice gets time (the filter's lists only
/// with the filter on; the scan's stage also builds the autopilot's inputs, so it runs
/// without); the stages' sum is within the step's wall time. A lap left out
/// (its time falls into the next stage) leaves a stage at zero and fails here.
#[test]
fn every_stage_is_timed_and_they_add_up_to_the_step() {
    let groups = swarmlight::bench::stages(600, 30, 1).unwrap();
    assert_eq!(groups.len(), 2);
    for g in &groups {
        let cbf = g.step.ends_with("+cbf");
        for (stage, s) in &g.times {
            eprintln!(
                "{} {:?}: {:.1} ns/drone-step",
                g.step,
                stage,
                s / (g.steps * g.drones) as f64 * 1e9
            );
            // Without the filter the lists' stage is two clock reads apart.
            if *stage != Stage::Lists || cbf {
                assert!(*s > 0.0, "{} {:?}: {s} s", g.step, stage);
            }
        }
        let sum: f64 = g.times.iter().map(|t| t.1).sum();
        assert!(
            sum <= g.wall,
            "{}: stages {sum} s > step {} s",
            g.step,
            g.wall
        );
        assert!(g.sample > 0.0);
    }
}

/// The same flight with the stage clock on and off: the same records and states, bit for
/// bit.
#[test]
fn timing_the_stages_changes_nothing() {
    let fly = |timed: bool| {
        let sc = swarmlight::bench::filter_scenario(300, true).unwrap();
        let VehicleSpec::Multirotor(mr) = sc.vehicle else {
            unreachable!("the filter bench flies multirotors")
        };
        let mut be = CpuBackend::new(sc.swarm(mr), false);
        if timed {
            be.time_stages();
        }
        let mut recs = Vec::new();
        be.advance(40, &mut recs).unwrap();
        (format!("{recs:?}"), format!("{:?}", be.states()))
    };
    assert_eq!(fly(false), fly(true));
}
