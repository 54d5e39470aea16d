//! GPU faults a user can meet: a swarm too large for the device's buffers is refused before
//! anything is allocated, and a non-finite state is found by the reduction pass and
//! reported with the drone and the time.

mod common;
use common::{gpu, scenario};
use swarmlight::graph::Csr;
use swarmlight::model::{InitialDeviation, Multirotor};
use swarmlight::reference::{Leader, Reference};
use swarmlight::sim::gpu::GpuBackend;
use swarmlight::sim::{Backend, Swarm, VehicleSpec};
use swarmlight::Error;

#[test]
fn too_large_for_the_device_is_refused_before_allocation() {
    let Some(ctx) = gpu("too large") else { return };
    let limits = ctx.device.limits();
    let max = limits
        .max_storage_buffer_binding_size
        .min(limits.max_buffer_size);
    // One drone's errors take 64 bytes: one drone more than the largest binding holds.
    let n = (max / 64 + 1) as usize;
    let n = n.min(limits.max_compute_workgroups_per_dimension as usize * 256 + 1);
    let swarm = Swarm {
        vehicle: Multirotor::default(),
        law: swarmlight::control::Law::Ph,
        gains: Default::default(),
        graph: Csr::from_edges(n, &[]).unwrap(),
        reference: Reference {
            leader: Leader::Hold {
                position: glam::DVec3::ZERO,
                heading: 0.0,
            },
            offsets: vec![glam::DVec3::ZERO; n],
            spin: 0.0,
            motion: None,
        },
        initial: vec![InitialDeviation::default(); n],
        dt: 0.02,
        dmpc: None,
        world: Default::default(),
        filter: None,
        ground_z: 0.0,
    };
    match GpuBackend::new(swarm, ctx) {
        Err(Error::Backend(msg)) => {
            println!("{msg}");
            assert!(msg.contains(&n.to_string()), "{msg}");
            assert!(
                msg.contains("bytes per binding") || msg.contains("workgroups"),
                "{msg}"
            );
        }
        Err(e) => panic!("wrong error: {e}"),
        Ok(_) => panic!("{n} drones accepted on a device with {max}-byte bindings"),
    }
}

#[test]
fn non_finite_state_is_reported_with_drone_and_time() {
    let Some(ctx) = gpu("non-finite") else { return };
    let sc = scenario("fixed_wing_1k");
    let VehicleSpec::FixedWing(fw) = sc.vehicle else {
        unreachable!()
    };
    let mut g = GpuBackend::new(sc.swarm(fw), ctx).unwrap();
    let mut recs = Vec::new();
    g.advance(10, &mut recs).unwrap();
    let mut states = g.states().unwrap();
    states[733].v = f64::INFINITY;
    g.set_states(&states);
    match g.advance(5, &mut recs) {
        Err(Error::NonFinite { drone, time_s }) => {
            assert_eq!(drone, 733);
            assert!((time_s - 0.22).abs() < 1e-9, "time {time_s}");
        }
        other => panic!("expected NonFinite, got {other:?}"),
    }
    // The backend stays consistent: its clock is where the GPU's state is (the whole batch
    // ran), so the state read back and the time agree, and it can still be read.
    assert!(
        (g.time() - 15.0 * sc.swarm(fw).dt).abs() < 1e-12,
        "time {}",
        g.time()
    );
    assert_eq!(
        recs.len(),
        10,
        "the records before the failing step are kept"
    );
    assert_eq!(g.states().unwrap().len(), sc.drones());
}
