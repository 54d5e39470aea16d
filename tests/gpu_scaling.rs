//! 10,000 multirotors on the GPU backend (lavapipe in CI): the shipped lattice converges, no
//! NaN, and its metrics agree with the CPU reference run of the same scenario.

mod common;
use common::{gpu, scenario};
use swarmlight::sim::gpu::GpuBackend;
use swarmlight::sim::{run, RunOptions, VehicleSpec};

#[test]
fn lattice_10k_on_the_gpu_converges_and_matches_the_cpu() {
    let Some(ctx) = gpu("lattice_10k on the GPU") else {
        return;
    };
    let sc = scenario("lattice_10k");
    assert_eq!(sc.drones(), 10_000);
    let VehicleSpec::Multirotor(m) = sc.vehicle else {
        panic!("multirotor scenario")
    };
    let opts = RunOptions {
        duration: Some(30.0),
        progress: false,
        ..Default::default()
    };
    let mut g = GpuBackend::new(sc.swarm(m), ctx).unwrap();
    let gm = run(&sc, &mut g, &opts)
        .expect("no NaN: the reduction pass would report it")
        .metrics;
    let mut c = sc.cpu_backend(Some(true));
    let cm = run(&sc, c.as_mut(), &opts).unwrap().metrics;
    println!("gpu: {gm:?}");
    assert!(
        gm.t5_s.is_some(),
        "GPU run did not converge: E {} -> {}",
        gm.initial_max_error_m,
        gm.final_max_error_m
    );
    assert!(gm.final_max_error_m < 0.01 * gm.initial_max_error_m);
    let dt = 1.0 / sc.control_rate;
    assert!(
        (gm.t5_s.unwrap() - cm.t5_s.unwrap()).abs() <= dt + 1e-9,
        "t5 gpu {:?} cpu {:?}",
        gm.t5_s,
        cm.t5_s
    );
    assert!((gm.steady_state_error_m - cm.steady_state_error_m).abs() <= 1e-3);
    assert!(
        (gm.cohesion_max_m - cm.cohesion_max_m).abs() <= 1e-3,
        "cohesion gpu {} cpu {}",
        gm.cohesion_max_m,
        cm.cohesion_max_m
    );
    let (sg, sc_) = (gm.min_separation_m.unwrap(), cm.min_separation_m.unwrap());
    assert!(
        (sg - sc_).abs() <= 1e-3,
        "min separation gpu {sg} cpu {sc_}"
    );
    assert!(
        (gm.hamiltonian_initial - cm.hamiltonian_initial).abs() <= 1e-4 * cm.hamiltonian_initial
    );
    assert_eq!(gm.saturated_drone_steps, cm.saturated_drone_steps);
}
