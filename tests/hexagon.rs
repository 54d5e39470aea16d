//! The seed's 7-drone hexagon: convergence, steady-state error and the Lyapunov property
//! of the desired Hamiltonian, as a user reads them from metrics.json.

mod common;
use common::{fly, scenario};
use swarmlight::sim::{run, RunOptions};

/// Straight line, seed parameters. E must fall below 5 % of E(0) and stay (t5 exists),
/// the steady-state error must be under the seed's 0.1 m, H_d must lose more than 99 % of
/// its initial value and never rise between unsaturated control steps by more than the
/// zero-order-hold bound derived in `control::hamiltonian`.
#[test]
fn hexagon_line_converges_and_h_d_is_a_lyapunov_function() {
    let sc = scenario("hexagon_line");
    let m = fly(&sc, true).metrics;
    assert_eq!(m.drones, 7);
    let t5 = m
        .t5_s
        .expect("formation error falls below 5 % of its start and stays there");
    assert!(
        t5 < sc.duration - 20.0,
        "t5 = {t5} s leaves no steady state"
    );
    assert!(
        m.steady_state_error_m < 0.1,
        "steady state {} m",
        m.steady_state_error_m
    );
    assert!(
        m.hamiltonian_final < 0.01 * m.hamiltonian_initial,
        "H_d fell only from {} to {}",
        m.hamiltonian_initial,
        m.hamiltonian_final
    );
    assert!(
        m.hamiltonian_monotone,
        "{} unsaturated steps raised H_d beyond the ZOH bound (worst excess {})",
        m.hamiltonian_violations, m.hamiltonian_max_excess
    );
    // The check must have judged nearly every step: saturation is confined to the start.
    assert!(
        m.hamiltonian_saturated_steps < m.steps / 10,
        "{} saturated",
        m.hamiltonian_saturated_steps
    );
}

/// Circle with rotating offsets: converges, steady-state error under 0.5 m.
#[test]
fn hexagon_circle_with_rotating_offsets_converges() {
    let sc = scenario("hexagon_circle");
    assert!(
        sc.reference.spin != 0.0,
        "the shipped circle scenario rotates its offsets"
    );
    let m = fly(&sc, true).metrics;
    assert!(
        m.t5_s.is_some(),
        "not converged: E ends at {} m",
        m.final_max_error_m
    );
    assert!(
        m.steady_state_error_m < 0.5,
        "steady state {} m",
        m.steady_state_error_m
    );
    assert!(
        m.hamiltonian_monotone,
        "{} violations",
        m.hamiltonian_violations
    );
}

/// Negative relative stiffness (Kc = -k1, what a flipped coupling sign amounts to)
/// makes the hexagon's higher Laplacian modes unstable: the user must see it fail to
/// converge rather than a green summary.
#[test]
fn a_destabilising_coupling_is_reported_as_not_converged() {
    use swarmlight::sim::cpu::CpuBackend;
    use swarmlight::sim::VehicleSpec;
    let sc = scenario("hexagon_line");
    let VehicleSpec::FixedWing(fw) = sc.vehicle else {
        panic!("fixed-wing scenario")
    };
    let mut swarm = sc.swarm(fw);
    swarm.gains.kc = -swarm.gains.kc;
    let mut be = CpuBackend::new(swarm, false);
    let m = run(
        &sc,
        &mut be,
        &RunOptions {
            duration: Some(120.0),
            progress: false,
            ..Default::default()
        },
    )
    .unwrap()
    .metrics;
    assert!(
        m.t5_s.is_none(),
        "t5 = {:?} with a destabilising coupling",
        m.t5_s
    );
    assert!(
        m.steady_state_error_m > 1.0,
        "steady state {} m",
        m.steady_state_error_m
    );
}
