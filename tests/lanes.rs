//! The plant in lanes (`model/lanes.rs`, `model/groups.rs`) lands every drone bit for bit
//! where the scalar `integrate` does, in AVX2 code and in the baseline, for every drone of
//! a group and of the remainder; drones not live are left alone; non-finite states stay
//! non-finite, as the scalar path leaves them (the backend's check then names the drone).

use glam::DVec3;
use swarmlight::model::fixed_wing::{FixedWing, FixedWingState};
use swarmlight::model::lanes::Simd;
use swarmlight::model::multirotor::{Multirotor, MultirotorState};
use swarmlight::model::Vehicle;
use swarmlight::rng::SplitMix64;

/// The drones of these tests: 4k + 3, so the last three take the scalar remainder.
const N: usize = 403;
/// Control period, s (the shows' default).
const DT: f64 = 0.02;

fn v3(r: &mut SplitMix64, scale: f64) -> DVec3 {
    DVec3::new(r.symmetric(), r.symmetric(), r.symmetric()) * scale
}

/// Every bit of a state (Debug prints each f64 to its shortest round-trip form, signed
/// zeros and NaN included).
fn bits<S: std::fmt::Debug>(s: &S) -> String {
    format!("{s:?}")
}

fn simds() -> Vec<Simd> {
    let mut v = vec![Simd::Baseline];
    if Simd::Avx2.available() {
        v.push(Simd::Avx2);
    } else {
        println!("lanes: this processor has no AVX2; the baseline alone is checked");
    }
    v
}

/// A live mask with every seventh drone failed (not integrated).
fn live_mask() -> Vec<bool> {
    (0..N).map(|k| k % 7 != 3).collect()
}

fn multirotor_states(r: &mut SplitMix64) -> (Vec<MultirotorState>, Vec<DVec3>) {
    let states = (0..N)
        .map(|_| MultirotorState {
            p: v3(r, 200.0) + DVec3::new(0.0, 0.0, 100.0),
            v: v3(r, 6.0),
            thrust: v3(r, 4.0) + DVec3::new(0.0, 0.0, 9.8),
            eps_p: v3(r, 0.5),
            eps_v: v3(r, 0.5),
            vel_int: v3(r, 1.0),
            thrust_sp: v3(r, 5.0) + DVec3::new(0.0, 0.0, 9.8),
            u_sp: v3(r, 3.0),
            pos_error: v3(r, 0.3),
        })
        .collect();
    let winds = (0..N).map(|_| v3(r, 10.0)).collect();
    (states, winds)
}

#[test]
fn multirotor_lanes_equal_the_scalar_step_bit_for_bit() {
    let m = Multirotor::default();
    let mut r = SplitMix64::new(7);
    let (mut states, mut winds) = multirotor_states(&mut r);
    // Non-finite inputs: a NaN velocity in a group, an infinite wind in the remainder.
    states[10].v.y = f64::NAN;
    winds[N - 2].x = f64::INFINITY;
    let live = live_mask();
    let mut want = states.clone();
    for k in 0..N {
        if live[k] {
            assert!(!m.integrate(&mut want[k], &(), DT, winds[k]));
        }
    }
    for simd in simds() {
        let mut got = states.clone();
        let mut clamped = vec![true; N];
        m.integrate_lanes(&mut got, DT, &winds, &live, &mut clamped, simd);
        for k in 0..N {
            assert_eq!(bits(&got[k]), bits(&want[k]), "{simd:?}, drone {k}");
            assert_eq!(clamped[k], !live[k], "{simd:?}, drone {k}");
        }
        assert!(!m.is_finite(&got[10]) && !m.is_finite(&got[N - 2]));
        assert!(m.is_finite(&got[11]));
    }
}

#[test]
fn fixed_wing_lanes_equal_the_scalar_step_bit_for_bit() {
    let f = FixedWing::default();
    let mut r = SplitMix64::new(11);
    let mut states: Vec<FixedWingState> = (0..N)
        .map(|k| FixedWingState {
            x: 300.0 * r.symmetric(),
            y: 300.0 * r.symmetric(),
            z: 100.0 + 20.0 * r.symmetric(),
            psi: 20.0 * r.symmetric(),
            // Every ninth drone turns fast enough (0.05 rad an RK4 stage) for the library's
            // sine; the rest within the series' 0.02 rad.
            v: 10.0 + 45.0 * r.uniform(),
            omega: if k % 9 == 0 { 5.0 } else { 0.6 * r.symmetric() },
            w: 6.0 * r.symmetric(),
            psi_c: 20.0 * r.symmetric(),
            v_c: 10.0 + 45.0 * r.uniform(),
            psi_dot_c: 0.5 * r.symmetric(),
            w_c: 6.0 * r.symmetric(),
        })
        .collect();
    states[22].w = f64::NAN;
    let winds: Vec<DVec3> = (0..N).map(|_| v3(&mut r, 8.0)).collect();
    let pres: Vec<(f64, f64)> = states.iter().map(|s| f.prepare(s)).collect();
    let live = live_mask();
    let mut want = states.clone();
    let mut want_clamped = vec![true; N];
    for k in 0..N {
        if live[k] {
            want_clamped[k] = f.integrate(&mut want[k], &pres[k], DT, winds[k]);
        }
    }
    // The speed and climb clamps act on some drones and not on others.
    let acted = want_clamped
        .iter()
        .zip(&live)
        .filter(|(c, l)| **c && **l)
        .count();
    assert!(acted > 10 && acted < N / 2, "{acted} clamped");
    for simd in simds() {
        let mut got = states.clone();
        let mut clamped = vec![true; N];
        f.integrate_lanes(&mut got, &pres, DT, &winds, &live, &mut clamped, simd);
        for k in 0..N {
            assert_eq!(bits(&got[k]), bits(&want[k]), "{simd:?}, drone {k}");
            assert_eq!(clamped[k], want_clamped[k], "{simd:?}, drone {k}");
        }
        assert!(!f.is_finite(&got[22]));
    }
}

/// The trait's entry point (what the CPU backend calls) is the lanes' too.
#[test]
fn integrate_many_is_the_scalar_step() {
    let m = Multirotor::default();
    let mut r = SplitMix64::new(3);
    let (states, winds) = multirotor_states(&mut r);
    let live = live_mask();
    let mut want = states.clone();
    for k in 0..N {
        if live[k] {
            m.integrate(&mut want[k], &(), DT, winds[k]);
        }
    }
    let mut got = states;
    let mut clamped = vec![false; N];
    m.integrate_many(&mut got, &[(); N], DT, &winds, &live, &mut clamped);
    assert_eq!(bits(&got), bits(&want));
}

/// The cascade in lanes (`Multirotor::input_map_lanes`) is `input_map` bit for bit, with
/// setpoint errors and commands from well within the limits to far beyond them (speed,
/// climb, thrust, tilt), and the integrator held on some drones.
#[test]
fn multirotor_cascade_lanes_equal_the_scalar_input_map() {
    use swarmlight::model::{Command, InputCtx};
    let m = Multirotor::default();
    let mut r = SplitMix64::new(5);
    let (mut states, winds) = multirotor_states(&mut r);
    for (k, s) in states.iter_mut().enumerate() {
        // Setpoint errors from small (within every limit) to large (beyond them).
        let scale = [0.05, 1.0, 6.0][k % 3];
        s.eps_p *= scale;
        s.eps_v *= scale;
    }
    states[30].eps_v.x = f64::NAN;
    let us: Vec<DVec3> = (0..N)
        .map(|k| v3(&mut r, [0.5, 4.0, 15.0][k % 3]))
        .collect();
    let ctxs: Vec<InputCtx> = (0..N)
        .map(|k| InputCtx {
            position_error: v3(&mut r, 0.4),
            wind: winds[k],
            hold: k % 4 == 1,
            dt: DT,
        })
        .collect();
    let live = live_mask();
    let mut want = states.clone();
    let mut want_cmds = vec![Command::default(); N];
    for k in 0..N {
        if live[k] {
            want_cmds[k] = m.input_map(&mut want[k], &(), us[k], &ctxs[k]);
        }
    }
    // Some drones clip and some do not (each limit is a select in the lanes: both sides).
    let n_live = live.iter().filter(|l| **l).count();
    let saturated = (0..N)
        .filter(|&k| live[k] && want_cmds[k].saturated)
        .count();
    assert!(
        saturated > 20 && saturated + 20 < n_live,
        "{saturated} of {n_live} saturated"
    );
    for simd in simds() {
        let mut got = states.clone();
        let mut cmds = vec![Command::default(); N];
        m.input_map_lanes(&mut got, &us, &ctxs, &live, &mut cmds, simd);
        for k in 0..N {
            assert_eq!(bits(&got[k]), bits(&want[k]), "{simd:?}, drone {k}");
            assert_eq!(bits(&cmds[k]), bits(&want_cmds[k]), "{simd:?}, drone {k}");
        }
    }
}
