//! Rotor downwash in the flight (`[drones] downwash`, src/world/wake.rs): a drone 2 m under a
//! hovering one sinks and recovers as a hand-written replica of its vertical cascade says
//! under the wake worked out by hand; a stack of drones flies the same on both backends; a
//! formation with no drone in another's wake flies bit for bit as with the wake off.

mod common;
use swarmlight::model::{Multirotor, MultirotorState};
use swarmlight::sim::cpu::CpuBackend;
use swarmlight::sim::gpu::GpuBackend;
use swarmlight::sim::{Backend, Scenario, VehicleSpec};

/// Drones hovering at `offsets` (m) around a leader at 30 m moving at `velocity` (m/s), each
/// on its own, in `wind` (m/s), for 30 s.
fn hover(offsets: &[[f64; 3]], downwash: bool, velocity: [f64; 3], wind: [f64; 3]) -> Scenario {
    let keys = format!("downwash = {downwash}");
    common::offsets_scenario(&keys, offsets, velocity, wind, 30.0)
}

fn multirotor(sc: &Scenario) -> Multirotor {
    match &sc.vehicle {
        VehicleSpec::Multirotor(m) => *m,
        _ => unreachable!(),
    }
}

/// The wake 2 m straight below a hovering default show drone, by hand: `A = 4 π 0.0762²`,
/// `U0 = 2 sqrt(m g / (2 ρ A))`, `z_c = 5.8 √2 sqrt(A / π)`, `U_c(z) = U0 z_c / z`.
fn wake_by_hand(dz: f64) -> f64 {
    let (m, g, rho) = (0.28, 9.81, 1.225);
    let a = 4.0 * std::f64::consts::PI * 0.0762f64.powi(2);
    let u0 = 2.0 * (m * g / (2.0 * rho * a)).sqrt();
    let zc = 5.8 * std::f64::consts::SQRT_2 * (a / std::f64::consts::PI).sqrt();
    u0 * zc / dz
}

/// The lower drone's vertical flight, written out by hand from the equations of
/// src/model/multirotor.rs (PH law on its own error, PX4's vertical position P and velocity
/// PI, the first-order thrust lag, quadratic drag in the wake's air held over each period,
/// RK4 over the period): `(z(t) - z0` at each step, and the velocity integrator at the end).
fn replica(steps: usize, dt: f64, kp: f64, r_z: f64) -> (Vec<f64>, f64) {
    let (z_p, vel_p, vel_i, tau) = (1.0, 4.0, 2.0, 0.15);
    let k = 0.5 * 1.225 * 0.015 / 0.28;
    let (mut p, mut v, mut f, mut int) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let (mut eps_p, mut eps_v) = (0.0f64, 0.0f64);
    let mut out = Vec::with_capacity(steps);
    for _ in 0..steps {
        let w = -wake_by_hand(2.0 - p);
        let u = -kp * p - r_z * v;
        let v_cmd = v + eps_v + z_p * eps_p;
        let ev = v_cmd - v;
        let f_sp = u + vel_p * ev + int;
        int += dt * vel_i * ev;
        let deriv = |y: [f64; 3]| {
            let rel = y[1] - w;
            [y[1], y[2] - k * rel.abs() * rel, (f_sp - y[2]) / tau]
        };
        let y0 = [p, v, f];
        let add =
            |y: [f64; 3], d: [f64; 3], h: f64| [y[0] + h * d[0], y[1] + h * d[1], y[2] + h * d[2]];
        let k1 = deriv(y0);
        let k2 = deriv(add(y0, k1, 0.5 * dt));
        let k3 = deriv(add(y0, k2, 0.5 * dt));
        let k4 = deriv(add(y0, k3, dt));
        let (p0, v0) = (p, v);
        p += dt / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]);
        v += dt / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]);
        f += dt / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]);
        eps_p += (eps_v + v0) * dt + 0.5 * dt * dt * u - (p - p0);
        eps_v += dt * u - (v - v0);
        out.push(p);
    }
    (out, int)
}

/// Two drones, one 2 m straight below the other, hovering from rest. By hand, the wake at
/// 2 m is `U_c = U0 z_c / 2` = 4.90 m/s, a drag of `k U_c²` = 0.788 m/s² (8 % of g) on the
/// lower drone. The lower drone sinks to the depth the hand-written replica of its cascade
/// gives (measured: 6.45 cm at 0.70 s; within 1 mm and one step), recovers (within 1 mm at
/// 20 s), and its velocity integrator then holds the wake's drag (within 1 %). The upper
/// drone feels nothing (it hovers where it started, bit for bit). A wake of the wrong
/// strength (a planted factor 1.1 in `U0`) fails the hand value; a wake left out, the sink.
#[test]
fn a_drone_two_metres_under_another_sinks_as_its_cascade_predicts() {
    let sc = hover(
        &[[0.0, 0.0, 0.0], [0.0, 0.0, -2.0]],
        true,
        [0.0; 3],
        [0.0; 3],
    );
    let m = multirotor(&sc);
    let wake = m.wake.expect("downwash on");
    assert!((wake.centreline(2.0) - wake_by_hand(2.0)).abs() < 1e-9);
    let (dt, steps) = (sc.swarm(m).dt, 1000);
    let g = sc.swarm(m).gains;
    let mut be = CpuBackend::new(sc.swarm(m), false);
    let z0 = be.states()[1].p.z;
    let top0 = be.states()[0];
    let mut sim = Vec::with_capacity(steps);
    for _ in 0..steps {
        be.advance(1, &mut Vec::new()).unwrap();
        sim.push(be.states()[1].p.z - z0);
    }
    let (hand, int) = replica(steps, dt, g.kp.z, g.r_z);
    let low = |z: &[f64]| {
        z.iter()
            .enumerate()
            .fold((0, 0.0f64), |b, (k, &x)| if x < b.1 { (k, x) } else { b })
    };
    let (ks, sink) = low(&sim);
    let (kh, sink_hand) = low(&hand);
    eprintln!(
        "sink {sink:.5} m at {:.2} s; replica {sink_hand:.5} m at {:.2} s",
        (ks + 1) as f64 * dt,
        (kh + 1) as f64 * dt
    );
    assert!(sink < -0.03, "the lower drone should sink: {sink}");
    assert!((sink - sink_hand).abs() < 1e-3, "{sink} vs {sink_hand}");
    assert!(ks.abs_diff(kh) <= 1, "{ks} vs {kh}");
    assert!(sim[steps - 1].abs() < 1e-3, "recovered: {}", sim[steps - 1]);
    let st: MultirotorState = be.states()[1];
    let drag = m.envelope.drag_k() * wake_by_hand(2.0 - sim[steps - 1]).powi(2);
    assert!(
        (st.vel_int.z - drag).abs() < 0.01 * drag,
        "{} vs {drag}",
        st.vel_int.z
    );
    assert!((int - drag).abs() < 0.01 * drag, "replica {int} vs {drag}");
    // The upper drone: no wake from below, so it hovers as it started.
    assert_eq!(be.states()[0].p, top0.p);
}

/// A stack (three columns of three drones 2.5 m apart, each layer 0.35 m downwind of the one above, where the wake leans) flying
/// across a 2 m/s wind at 1 m/s: both backends within 0.1 mm of each other every 0.2 s over
/// 10 s (the CPU f64, the GPU f32; the wake is a sum of exponentials of offsets that
/// f32 rounds at 1e-6 relative), where the lower layers sink by centimetres against the same
/// flight without the wake (measured: 3.8 cm). A GPU that left the wake out parts from the CPU by that.
#[test]
fn a_stack_flies_the_same_on_both_backends() {
    let Some(ctx) = common::gpu("downwash stack") else {
        return;
    };
    let mut offsets = Vec::new();
    for c in 0..3 {
        for l in 0..3 {
            offsets.push([
                6.0 * c as f64 + 0.35 * l as f64,
                0.05 * l as f64,
                -2.5 * l as f64,
            ]);
        }
    }
    let sc = hover(&offsets, true, [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]);
    let off = hover(&offsets, false, [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]);
    let m = multirotor(&sc);
    let mut cpu = CpuBackend::new(sc.swarm(m), true);
    let mut gpu = GpuBackend::new(sc.swarm(m), ctx).unwrap();
    let mut calm = CpuBackend::new(off.swarm(multirotor(&off)), true);
    let mut serial = CpuBackend::new(sc.swarm(m), false);
    let (mut worst, mut sank) = (0.0f64, 0.0f64);
    for _ in 0..50 {
        for be in [
            &mut cpu as &mut dyn Backend,
            &mut gpu,
            &mut calm,
            &mut serial,
        ] {
            be.advance(10, &mut Vec::new()).unwrap();
        }
        // The CPU's serial and parallel paths build the same wake lists: the same bits.
        assert!(cpu
            .states()
            .iter()
            .zip(serial.states())
            .all(|(x, y)| x == y));
        let (a, b) = (cpu.positions().unwrap(), gpu.positions().unwrap());
        let c = calm.positions().unwrap();
        for ((x, y), z) in a.iter().zip(&b).zip(&c) {
            worst = worst.max(x.distance(*y));
            sank = sank.max(z.z - x.z);
        }
    }
    eprintln!("CPU-GPU worst {worst:.2e} m; the wake's largest sink {sank:.4} m");
    assert!(worst < 1e-4, "{worst}");
    assert!(sank > 0.01, "{sank}");
}

/// Drones side by side at one height (a 4 x 4 grid, 3 m apart) feel no wake: with
/// `downwash = true` their flight is bit for bit the flight with it off, on the serial and
/// the parallel CPU path (the wake's grid and search change nothing where nobody is below).
#[test]
fn no_drone_below_another_flies_as_without_the_wake() {
    let mut offsets = Vec::new();
    for k in 0..16 {
        offsets.push([3.0 * (k % 4) as f64, 3.0 * (k / 4) as f64, 0.0]);
    }
    for parallel in [false, true] {
        let on = hover(&offsets, true, [1.0, 0.5, 0.0], [3.0, 0.0, 0.0]);
        let off = hover(&offsets, false, [1.0, 0.5, 0.0], [3.0, 0.0, 0.0]);
        let mut a = CpuBackend::new(on.swarm(multirotor(&on)), parallel);
        let mut b = CpuBackend::new(off.swarm(multirotor(&off)), parallel);
        let (mut ra, mut rb) = (Vec::new(), Vec::new());
        a.advance(300, &mut ra).unwrap();
        b.advance(300, &mut rb).unwrap();
        let same = a.states().iter().zip(b.states()).all(|(x, y)| x == y);
        assert!(same, "parallel = {parallel}");
        assert_eq!(ra.last().unwrap().h_d, rb.last().unwrap().h_d);
    }
}

/// The shipped stacked show (two layers 3.5 m apart, one straight above the other) with its
/// wake on and off, on the CPU, sampled every 0.1 s: the lower layer sinks below where it
/// flies without the wake, at most by the hand-worked step response — the wake at 3.5 m is
/// `U_c = U0 z_c / 3.5` = 2.80 m/s, a drag of 0.257 m/s², and a step of it sinks a drone
/// 6.45 cm × 0.257 / 0.788 = 2.1 cm (the cascade is linear in it) — where the wake builds up
/// as the layers arrive rather than at once (measured: 7.4 mm, drone 9 at 17.6 s); the upper
/// layer, in no wake, is pulled down by the formation's coupling to the lower, a third as
/// much (2.3 mm).
#[test]
fn the_stacked_shows_lower_layer_sinks_under_the_upper() {
    use swarmlight::show::{file::Show, fly, plan};
    let path = common::asset("shows/stacked.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let fly_it = |downwash: bool| {
        let t = if downwash {
            text.clone()
        } else {
            text.replace("downwash = true", "downwash = false")
        };
        let sh = Show::from_toml(&t, &path).unwrap();
        let p = plan::plan(&sh).unwrap();
        let sc = fly::scenario(&sh, &p).unwrap();
        let mut be = CpuBackend::new(sc.swarm(multirotor(&sc)), true);
        let mut zs = Vec::new();
        for _ in 0..300 {
            be.advance(5, &mut Vec::new()).unwrap();
            zs.push(be.positions().unwrap());
        }
        zs
    };
    let (on, off) = (fly_it(true), fly_it(false));
    // The layers at the hold, about their centre at 30 m: the lower at 28.25 m, the upper
    // at 31.75 m.
    let hold = on.len() - 1;
    let lower: Vec<usize> = (0..32)
        .filter(|&i| (on[hold][i].z - 28.25).abs() < 0.5)
        .collect();
    assert_eq!(lower.len(), 16);
    let (mut sink, mut at, mut upper_sink) = (0.0f64, (0, 0), 0.0f64);
    for (k, (a, b)) in on.iter().zip(&off).enumerate() {
        for i in 0..32 {
            let d = b[i].z - a[i].z;
            if lower.contains(&i) {
                if d > sink {
                    (sink, at) = (d, (i, k));
                }
            } else {
                upper_sink = upper_sink.max(d);
            }
        }
    }
    eprintln!(
        "lower layer sinks {sink:.4} m (drone {} at {:.1} s); upper {upper_sink:.5} m",
        at.0,
        (at.1 + 1) as f64 * 0.1
    );
    let step = 0.0645 * (wake_by_hand(3.5).powi(2) / wake_by_hand(2.0).powi(2));
    assert!(sink > 0.002 && sink < step, "{sink} vs the step's {step}");
    assert!(upper_sink < 0.5 * sink, "{upper_sink}");
}

/// 1,200 drones on a vertical 3 m lattice drifting at 0.3 m/s, each row 2.6 m under the next
/// and 1.5 m aside, so they fly in each other's wakes:
/// the CPU's serial path and its team of threads (three chunks; each thread fills its own
/// drones' wake lists between barriers) fly the same bits, and the wake acts.
#[test]
fn a_crowd_flies_the_same_bits_on_one_thread_and_many() {
    let wall = common::multirotor_lattice(1200, 2.0)
        .replace("spacing_m = 3.0", "spacing_m = 3.0\nplane = \"vertical\"")
        .replace("velocity = [2.0, 1.0, 0.0]", "velocity = [0.3, 0.0, 0.0]");
    let text = wall.replace(
        "kind = \"multirotor\"",
        "kind = \"multirotor\"\ndownwash = true",
    );
    let sc = common::parse(&text).unwrap();
    let off = common::parse(&wall).unwrap();
    let mut serial = CpuBackend::new(sc.swarm(multirotor(&sc)), false);
    let mut team = CpuBackend::new(sc.swarm(multirotor(&sc)), true);
    let mut calm = CpuBackend::new(off.swarm(multirotor(&off)), true);
    for be in [&mut serial as &mut dyn Backend, &mut team, &mut calm] {
        be.advance(100, &mut Vec::new()).unwrap();
    }
    assert!(serial
        .states()
        .iter()
        .zip(team.states())
        .all(|(x, y)| x == y));
    let moved = team
        .positions()
        .unwrap()
        .iter()
        .zip(calm.positions().unwrap())
        .map(|(a, b)| a.distance(b))
        .fold(0.0f64, f64::max);
    assert!(moved > 1e-4, "the wake should act somewhere: {moved}");
}
