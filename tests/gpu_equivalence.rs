//! CPU-vs-GPU equivalence. (a) One step from identical random states: every state component
//! within `atol + rtol |cpu|`. (b) Whole runs: the metrics a user reads agree.
//!
//! Tolerances, from f32 rounding (unit roundoff u = 6e-8). One step evaluates ~100 f32
//! operations per drone on values whose magnitudes are those of the state itself, so a
//! component carries a relative error of a few hundred u: rtol = 2e-5 (~330 u). Components
//! that pass through zero (turn rate, climb rate, psi_c - psi, command changes) have
//! absolute errors set by the largest term that produced them: the errors e (tens of m)
//! and speeds (tens of m/s) times a few hundred u, and the law's outputs divided by the
//! autopilot gains (k_omega = 0.3 amplifies 3x): atol = 2e-4 in the state's units (m, rad,
//! m/s). Positions are double-floats on the GPU, so their error is that of the one-step
//! increment, far below atol.

mod common;
use common::{gpu, multirotor_lattice, parse, scenario};
use swarmlight::model::Multirotor;
use swarmlight::rng::SplitMix64;
use swarmlight::sim::cpu::CpuBackend;
use swarmlight::sim::gpu::{GpuBackend, GpuVehicle};
use swarmlight::sim::{run, Backend, RunOptions, Scenario, VehicleSpec};

const RTOL: f64 = 2e-5;
const ATOL: f64 = 2e-4;

fn with_law(sc: &Scenario, cb: bool) -> Scenario {
    let mut s = sc.clone();
    if cb {
        s.law = swarmlight::control::Law::Cb;
        s.gains.kc = s.gains.kp;
    }
    s
}

/// Perturbs states with seeded noise (positions ±5 m, speeds ±2 m/s, angles ±0.2 rad,
/// rates ±0.05), then rounds them through the f32 layout so both backends start equal.
fn random_states<V: GpuVehicle>(
    states: &[V::State],
    seed: u64,
    perturb: impl Fn(&mut V::State, &mut SplitMix64),
) -> Vec<V::State> {
    let mut rng = SplitMix64::new(seed);
    let o = glam::DVec3::ZERO;
    states
        .iter()
        .map(|s| {
            let mut s = *s;
            perturb(&mut s, &mut rng);
            V::from_gpu(&V::to_gpu(&s, o), o)
        })
        .collect()
}

fn fw_components(s: &swarmlight::model::FixedWingState) -> [f64; 11] {
    [
        s.x,
        s.y,
        s.z,
        s.psi,
        s.v,
        s.omega,
        s.w,
        s.psi_c,
        s.v_c,
        s.psi_dot_c,
        s.w_c,
    ]
}

/// Position, velocity, thrust, the autopilot's setpoint errors and its integrator.
fn mr_components(s: &swarmlight::model::MultirotorState) -> [f64; 18] {
    let mut out = [0.0; 18];
    for (k, v) in [s.p, s.v, s.thrust, s.eps_p, s.eps_v, s.vel_int]
        .iter()
        .enumerate()
    {
        out[3 * k..3 * k + 3].copy_from_slice(&v.to_array());
    }
    out
}

fn compare<const K: usize>(label: &str, cpu: &[[f64; K]], gpu: &[[f64; K]]) {
    let mut worst = (0.0f64, 0usize, 0usize);
    for (i, (c, g)) in cpu.iter().zip(gpu).enumerate() {
        for k in 0..K {
            let ratio = (g[k] - c[k]).abs() / (ATOL + RTOL * c[k].abs());
            if ratio > worst.0 {
                worst = (ratio, i, k);
            }
        }
    }
    let (r, i, k) = worst;
    println!(
        "{label}: worst |gpu - cpu| / (atol + rtol |cpu|) = {r:.3} (drone {i}, component {k})"
    );
    assert!(
        r <= 1.0,
        "{label}: drone {i} component {k}: cpu {} gpu {}",
        cpu[i][k],
        gpu[i][k]
    );
}

fn one_step<V: GpuVehicle + 'static, const K: usize>(
    label: &str,
    sc: &Scenario,
    vehicle: V,
    perturb: impl Fn(&mut V::State, &mut SplitMix64),
    comps: impl Fn(&V::State) -> [f64; K],
) {
    let Some(ctx) = gpu(label) else { return };
    let mut cpu = CpuBackend::new(sc.swarm(vehicle.clone()), true);
    let start = random_states::<V>(cpu.states(), 99, perturb);
    cpu.set_states(start.clone());
    let mut g = GpuBackend::new(sc.swarm(vehicle), ctx).unwrap();
    g.set_states(&start);
    let (mut rc, mut rg) = (Vec::new(), Vec::new());
    cpu.advance(1, &mut rc).unwrap();
    g.advance(1, &mut rg).unwrap();
    let c: Vec<[f64; K]> = cpu.states().iter().map(&comps).collect();
    let gs: Vec<[f64; K]> = g.states().unwrap().iter().map(&comps).collect();
    compare(label, &c, &gs);
    let (hc, hg) = (rc[0].h_d, rg[0].h_d);
    assert!(
        (hc - hg).abs() <= 1e-4 * hc,
        "{label}: H_d cpu {hc} gpu {hg}"
    );
}

fn fw_perturb(s: &mut swarmlight::model::FixedWingState, r: &mut SplitMix64) {
    s.x += 5.0 * r.symmetric();
    s.y += 5.0 * r.symmetric();
    s.z += 2.0 * r.symmetric();
    s.psi += 0.2 * r.symmetric();
    s.v = (s.v + 2.0 * r.symmetric()).clamp(11.0, 49.0);
    s.omega = 0.05 * r.symmetric();
    s.w = 0.5 * r.symmetric();
    s.psi_c = s.psi + 0.05 * r.symmetric();
    s.v_c = s.v + r.symmetric();
    s.psi_dot_c = 0.05 * r.symmetric();
}

fn mr_perturb(s: &mut swarmlight::model::MultirotorState, r: &mut SplitMix64) {
    s.p += glam::DVec3::new(r.symmetric(), r.symmetric(), 0.5 * r.symmetric());
    s.v += glam::DVec3::new(r.symmetric(), r.symmetric(), 0.3 * r.symmetric());
    let mut d3 = |a: f64| a * glam::DVec3::new(r.symmetric(), r.symmetric(), r.symmetric());
    // Thrust off trim, setpoints off the drone and a wound-up integrator: every term of
    // the cascade is exercised, some drones against the tilt limit.
    s.thrust += d3(3.0);
    s.eps_p = d3(1.0);
    s.eps_v = d3(0.5);
    s.vel_int = d3(1.0);
}

#[test]
fn one_step_from_random_states_agrees() {
    let lat1k = parse(&multirotor_lattice(1000, 10.0)).unwrap();
    let lat10k = scenario("lattice_10k");
    let fw1k = scenario("fixed_wing_1k");
    for cb in [false, true] {
        let law = if cb { "cb" } else { "ph" };
        for name in ["hexagon_line", "hexagon_circle"] {
            let sc = with_law(&scenario(name), cb);
            let VehicleSpec::FixedWing(fw) = sc.vehicle else {
                unreachable!()
            };
            one_step(&format!("{name}/{law}"), &sc, fw, fw_perturb, fw_components);
        }
        let sc = with_law(&fw1k, cb);
        let VehicleSpec::FixedWing(fw) = sc.vehicle else {
            unreachable!()
        };
        one_step(
            &format!("fixed_wing_1k/{law}"),
            &sc,
            fw,
            fw_perturb,
            fw_components,
        );
        for (name, sc) in [("lattice_1k", &lat1k), ("lattice_10k", &lat10k)] {
            let sc = with_law(sc, cb);
            let VehicleSpec::Multirotor(m) = sc.vehicle else {
                unreachable!()
            };
            one_step::<Multirotor, 18>(&format!("{name}/{law}"), &sc, m, mr_perturb, mr_components);
        }
    }
}

/// Whole runs: t5 within one control period, steady-state error within 1e-3 m, and the
/// H_d traces within a relative `1e-4 + 32 u S / (E0 sqrt(H/H0))` while H_d is above 1e-6
/// of its initial value. The second term is the f32 floor: the GPU resolves quantities of
/// the size of a control point `S` metres from the leader (S = formation radius + hand
/// distance) to `u S`; about 16 such roundings a step feed the errors (hand point,
/// reference, law), and since H_d grows as |e|², with |e| ~ E0 sqrt(H/H0), the relative
/// floor in H_d is `2 · 16 u S / |e|`. For the hexagon (S = 50 m, E0 = 18 m) the bound is
/// within 5 % of 1e-4 down to H = 1e-2 H0 and reaches 5.3e-3 at 1e-6 H0; the measured gaps
/// there are 3.7e-4 (PH, line), 4.4e-4 (PH, circle) and 2.9e-3 (CB, line).
pub fn whole_run_agrees(label: &str, sc: &Scenario, duration: Option<f64>) {
    let Some(ctx) = gpu(label) else { return };
    let opts = RunOptions {
        duration,
        progress: false,
        ..Default::default()
    };
    let mut cpu = sc.cpu_backend(Some(true));
    let c = run(sc, cpu.as_mut(), &opts).unwrap();
    let mut g: Box<dyn Backend> = match sc.vehicle {
        VehicleSpec::FixedWing(fw) => Box::new(GpuBackend::new(sc.swarm(fw), ctx).unwrap()),
        VehicleSpec::Multirotor(m) => Box::new(GpuBackend::new(sc.swarm(m), ctx).unwrap()),
    };
    let gr = run(sc, g.as_mut(), &opts).unwrap();
    let (mc, mg) = (&c.metrics, &gr.metrics);
    let dt = 1.0 / sc.control_rate;
    println!(
        "{label}: t5 cpu {:?} gpu {:?}; steady cpu {:.6} gpu {:.6}; H final cpu {:.4e} gpu {:.4e}",
        mc.t5_s,
        mg.t5_s,
        mc.steady_state_error_m,
        mg.steady_state_error_m,
        mc.hamiltonian_final,
        mg.hamiltonian_final
    );
    match (mc.t5_s, mg.t5_s) {
        (Some(a), Some(b)) => assert!((a - b).abs() <= dt + 1e-9, "{label}: t5 cpu {a} gpu {b}"),
        (a, b) => assert_eq!(a, b, "{label}: t5"),
    }
    assert!(
        (mc.steady_state_error_m - mg.steady_state_error_m).abs() <= 1e-3,
        "{label}: steady state"
    );
    assert!(mg.adapter.is_some() && mg.backend == "gpu");
    let h0 = c.records[0].h_d;
    let e0 = c.records[0].e_max;
    let hand = match sc.vehicle {
        VehicleSpec::FixedWing(fw) => fw.hand,
        VehicleSpec::Multirotor(_) => 0.0,
    };
    let s = sc
        .reference
        .offsets
        .iter()
        .map(|o| o.length())
        .fold(0.0, f64::max)
        + hand;
    let u = f32::EPSILON as f64 / 2.0;
    let (mut worst, mut worst_ratio) = (0.0f64, 0.0f64);
    for (a, b) in c.records.iter().zip(&gr.records) {
        if a.h_d > 1e-6 * h0 {
            let rel = (a.h_d - b.h_d).abs() / a.h_d;
            let tol = 1e-4 + 32.0 * u * s / (e0 * (a.h_d / h0).sqrt());
            worst = worst.max(rel);
            worst_ratio = worst_ratio.max(rel / tol);
        }
    }
    println!(
        "{label}: worst relative H_d difference {worst:.3e}, worst / tolerance {worst_ratio:.3}"
    );
    assert!(
        worst_ratio <= 1.0,
        "{label}: H_d traces differ beyond f32 resolution ({worst_ratio:.3} of the tolerance)"
    );
}

#[test]
fn whole_runs_agree_hexagons_and_fixed_wing_1k() {
    whole_run_agrees("hexagon_line", &scenario("hexagon_line"), None);
    whole_run_agrees("hexagon_circle", &scenario("hexagon_circle"), None);
    whole_run_agrees(
        "hexagon_line/cb",
        &with_law(&scenario("hexagon_line"), true),
        None,
    );
    whole_run_agrees("fixed_wing_1k", &scenario("fixed_wing_1k"), Some(60.0));
}

#[test]
fn whole_runs_agree_lattice_1k() {
    whole_run_agrees(
        "lattice_1k",
        &parse(&multirotor_lattice(1000, 40.0)).unwrap(),
        None,
    );
}

/// The `control` kernel's workgroup fold with subgroup operations (where the device has
/// them) and without gives the same step: states bit for bit (the fold touches only the
/// records), maxima, minima and counts exactly, and sums to f32 summation order (1e-5
/// relative).
#[test]
fn the_subgroup_fold_gives_the_same_records() {
    let Some(ctx) = gpu("the_subgroup_fold_gives_the_same_records") else {
        return;
    };
    if !ctx.device.features().contains(wgpu::Features::SUBGROUP) {
        eprintln!("SKIPPED the subgroup fold: the adapter has no subgroup operations");
        return;
    }
    let plain_ctx = swarmlight::gpu::GpuContext::with_features(wgpu::Features::empty())
        .unwrap()
        .unwrap();
    assert!(!plain_ctx
        .device
        .features()
        .contains(wgpu::Features::SUBGROUP));
    let sc = swarmlight::bench::filter_scenario(1500, true).unwrap();
    let VehicleSpec::Multirotor(mr) = sc.vehicle else {
        unreachable!()
    };
    let (mut a, mut b) = (
        GpuBackend::new(sc.swarm(mr), ctx).unwrap(),
        GpuBackend::new(sc.swarm(mr), plain_ctx).unwrap(),
    );
    let (mut ra, mut rb) = (Vec::new(), Vec::new());
    a.advance(60, &mut ra).unwrap();
    b.advance(60, &mut rb).unwrap();
    assert_eq!(a.positions().unwrap(), b.positions().unwrap());
    let rel = |x: f64, y: f64| (x - y).abs() <= 1e-5 * x.abs().max(y.abs()) + 1e-30;
    for (x, y) in ra.iter().zip(&rb) {
        assert!(
            rel(x.h_d, y.h_d),
            "H_d at t = {}: {} vs {}",
            x.t,
            x.h_d,
            y.h_d
        );
        assert!(rel(x.e_rms, y.e_rms), "e_rms at t = {}", x.t);
        assert_eq!(x.e_max, y.e_max, "e_max at t = {}", x.t);
        assert_eq!(x.cohesion, y.cohesion, "cohesion at t = {}", x.t);
        assert_eq!(x.saturated, y.saturated, "saturated at t = {}", x.t);
        assert_eq!(x.filtered, y.filtered, "filtered at t = {}", x.t);
        assert_eq!(x.barrier_min, y.barrier_min, "barrier at t = {}", x.t);
    }
    // The drones were pulling in from their 1 m errors, with the filter's barriers taken.
    assert!(ra[0].e_max > 0.1 && ra.iter().all(|r| r.barrier_min < 1e30));
}
