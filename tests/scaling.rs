//! 1,000 multirotors: the swarm converges, and the grid-based minimum separation the
//! metrics report is the true minimum over all N² pairs.

mod common;
use common::{multirotor_lattice, parse};
use swarmlight::sim::{run, RunOptions};
use swarmlight::spatial::{closest_pair, min_separation_brute};

#[test]
fn thousand_multirotors_converge_and_separation_is_exact() {
    let sc = parse(&multirotor_lattice(1000, 40.0)).unwrap();
    let mut be = sc.cpu_backend(Some(true));
    let out = run(&sc, be.as_mut(), &RunOptions::default()).unwrap();
    let m = &out.metrics;
    assert_eq!(m.drones, 1000);
    assert_eq!(m.graph_components, 1);
    assert!(
        m.t5_s.is_some(),
        "not converged: E {} -> {} m",
        m.initial_max_error_m,
        m.final_max_error_m
    );
    assert!(
        m.final_max_error_m < 0.01,
        "final error {} m",
        m.final_max_error_m
    );
    assert!(
        m.hamiltonian_monotone,
        "{} violations",
        m.hamiltonian_violations
    );
    // Separation: the grid search against brute force on the final states, and the
    // reported run minimum equals brute force at the instant it was found (t = 0 here is
    // not assumed: recompute at the reported time by re-flying to it).
    let pos = be.positions().unwrap();
    let grid = closest_pair(&pos, None).unwrap();
    let brute = min_separation_brute(&pos).unwrap();
    assert_eq!(grid.0, brute.0, "grid {grid:?} vs brute force {brute:?}");
    assert!(
        (grid.0 - 3.0).abs() < 0.01,
        "converged lattice spacing is 3 m, got {}",
        grid.0
    );
    let t_min = m.min_separation_time_s;
    let mut again = sc.cpu_backend(Some(true));
    run(
        &sc,
        again.as_mut(),
        &RunOptions {
            duration: Some(t_min),
            progress: false,
            ..Default::default()
        },
    )
    .unwrap();
    let at = min_separation_brute(&again.positions().unwrap()).unwrap();
    assert_eq!(
        Some(at.0),
        m.min_separation_m,
        "reported minimum vs brute force at t = {t_min}"
    );
}
