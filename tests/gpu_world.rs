//! CPU-vs-GPU equivalence in a world that pushes back: turbulence, a gust, a steady wind,
//! RTK-float position error, bursty link drops, drone failures (fall, land, hover) and
//! integral action, on the 1k multirotor lattice.
//!
//! The draws are counter-based and the decisions integer comparisons, so the same links
//! drop and the same drones fail at the same steps on both backends: the per-step dropped
//! and healthy counts must be *equal*. The continuous parts differ by f32 rounding: the wind
//! is sampled from the same f32 grid (trilinear weights in f32: relative 1e-6 of 10 m/s),
//! the position error's Box-Muller in f32 (log, cos: about 1e-6 relative of 0.3 m); per step
//! these are below the one-step tolerances of `gpu_equivalence.rs` (rtol 2e-5, atol 2e-4).
//! Over a whole run the closed loop contracts (the formation error decays with time
//! constants of seconds), so rounding differences do not grow: E(t) must agree within 1 mm
//! at every step (measured: see the printout) and the failed drones end within 1 mm (measured 7e-6 m and 3e-6 m).

mod common;
use common::{gpu, multirotor_lattice, parse};
use swarmlight::sim::gpu::GpuBackend;
use swarmlight::sim::{run, Backend, RunOptions, VehicleSpec};
use swarmlight::world::faults::FaultMode;

fn world_lattice() -> String {
    multirotor_lattice(1000, 30.0).replace(
        "[initial]",
        r#"[wind]
mean_mps = [5.0, 2.0, 0.0]
turbulence = "moderate"
gusts = [{ start_s = 10.0, duration_s = 4.0, peak_mps = [4.0, 0.0, 1.0] }]
[position_error]
kind = "rtk_float"
[faults]
drones = [{ id = 17, at_s = 0.0, mode = "fall" }, { id = 400, at_s = 5.0, mode = "land" }, { id = 999, at_s = 7.0, mode = "hover" }]
link_drop = 0.1
link_burst_s = 0.5
[initial]"#,
    )
    .replace("r_z = 1.5", "r_z = 1.5\nki = 0.5")
}

#[test]
fn a_windy_noisy_faulty_run_agrees() {
    let Some(ctx) = gpu("windy run") else { return };
    let sc = parse(&world_lattice()).unwrap();
    let opts = RunOptions::default();
    let mut cpu = sc.cpu_backend(Some(true));
    let c = run(&sc, cpu.as_mut(), &opts).unwrap();
    let VehicleSpec::Multirotor(m) = sc.vehicle else {
        unreachable!()
    };
    let mut g: Box<dyn Backend> = Box::new(GpuBackend::new(sc.swarm(m), ctx).unwrap());
    let gr = run(&sc, g.as_mut(), &opts).unwrap();
    let mut worst_e = 0.0f64;
    for (k, (a, b)) in c.records.iter().zip(&gr.records).enumerate() {
        assert_eq!(a.dropped, b.dropped, "step {k}: links dropped");
        assert_eq!(a.healthy, b.healthy, "step {k}: healthy drones");
        worst_e = worst_e.max((a.e_max - b.e_max).abs());
    }
    let (mc, mg) = (&c.metrics, &gr.metrics);
    let mut worst_fail = 0.0f64;
    assert_eq!(mc.failed_drones.len(), 3);
    for (a, b) in mc.failed_drones.iter().zip(&mg.failed_drones) {
        assert_eq!((a.drone, a.time_s, &a.mode), (b.drone, b.time_s, &b.mode));
        let d: f64 = (0..3)
            .map(|k| (a.final_position_m[k] - b.final_position_m[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        worst_fail = worst_fail.max(d);
    }
    println!(
        "windy run: worst |E_gpu - E_cpu| {worst_e:.2e} m; failed drones' end {worst_fail:.2e} m apart; dropped {:.4} / {:.4}; steady {:.4} / {:.4} m",
        mc.links_dropped_fraction, mg.links_dropped_fraction, mc.steady_state_error_m, mg.steady_state_error_m
    );
    assert_eq!(mc.links_dropped_fraction, mg.links_dropped_fraction);
    assert!(worst_e < 1e-3, "E traces differ by {worst_e} m");
    assert!(worst_fail < 1e-3, "failed drones end {worst_fail} m apart");
    assert_eq!(mc.components_max, mg.components_max);
}

/// The windy demo (show timeline, ground contact, a falling drone at 40 s) for its first
/// 60 s, the safety filter off (it holds drones against the formation here, and where it
/// switches on a step earlier or later the f32 and f64 flights part by millimetres; its
/// own equivalence is tests/gpu_filter.rs): the same per-step counts, E within 1 mm
/// (measured 1.6e-5 m).
#[test]
fn the_windy_demo_show_flies_alike() {
    let Some(ctx) = gpu("windy show") else { return };
    windy_demo_flies_alike(ctx, "windy show", |text| text);
}

/// The same in turbulence alone, without the position error: the errors kernel then keeps
/// the held turbulence by itself (with position error it is stored beside the noise).
#[test]
fn the_windy_demo_in_turbulence_alone_flies_alike() {
    let Some(ctx) = gpu("windy show, turbulence alone") else {
        return;
    };
    windy_demo_flies_alike(ctx, "turbulence alone", |text| {
        let calm = text.replace("[position_error]\nkind = \"rtk_float\"", "#");
        assert_ne!(calm, text, "the demo's position error is RTK float");
        calm
    });
}

/// The same with its wind measured at 10 m: the profile scales the mean by each drone's
/// height (the takeoff from the ground to 60 m meets 0.8 to 1.3 times it).
#[test]
fn the_windy_demo_in_a_ground_measured_wind_flies_alike() {
    let Some(ctx) = gpu("windy show, wind profile") else {
        return;
    };
    windy_demo_flies_alike(ctx, "wind profile", |text| {
        assert!(text.contains("\n[wind]\n"));
        text.replace("\n[wind]\n", "\n[wind]\nmeasured_at_m = 10.0\n")
    });
}

/// The same with 30 % of the drones on plain GNSS from 20 to 40 s (the first 60 s are
/// flown): the same members, their estimates drawn anew at the same steps on both backends.
#[test]
fn the_windy_demo_with_corrections_lost_mid_flight_flies_alike() {
    let Some(ctx) = gpu("windy show, RTK loss") else {
        return;
    };
    windy_demo_flies_alike(ctx, "RTK loss", |text| {
        assert!(text.contains("\n[position_error]\n"));
        text.replace(
            "\n[position_error]\n",
            "\n[position_error]\nevents = [{ start_s = 20.0, duration_s = 20.0, fallback = \"gnss\", fraction = 0.3 }]\n",
        )
    });
}

/// `demo_100_windy.toml`, changed by `edit`, flown 3000 steps on both backends.
fn windy_demo_flies_alike(
    ctx: swarmlight::gpu::GpuContext,
    label: &str,
    edit: impl Fn(String) -> String,
) {
    use swarmlight::show::{file::Show, fly, plan};
    let path = common::asset("shows/demo_100_windy.toml");
    let text = std::fs::read_to_string(&path).unwrap() + "\n[safety]\nfilter = \"none\"\n";
    let sh = Show::from_toml(&edit(text), &path).unwrap();
    let p = plan::plan(&sh).unwrap();
    let sc = fly::scenario(&sh, &p).unwrap();
    let VehicleSpec::Multirotor(m) = sc.vehicle else {
        unreachable!()
    };
    let mut cpu = sc.cpu_backend(Some(true));
    let mut g = GpuBackend::new(sc.swarm(m), ctx).unwrap();
    let (mut rc, mut rg) = (Vec::new(), Vec::new());
    cpu.advance(3000, &mut rc).unwrap();
    g.advance(3000, &mut rg).unwrap();
    let mut worst = (0.0f64, 0usize);
    for (k, (a, b)) in rc.iter().zip(&rg).enumerate() {
        assert_eq!((a.dropped, a.healthy), (b.dropped, b.healthy), "step {k}");
        let d = (a.e_max - b.e_max).abs();
        if d > worst.0 {
            worst = (d, k);
        }
        assert!(d < 1e-3, "step {k}: E cpu {} gpu {}", a.e_max, b.e_max);
    }
    println!(
        "{label}: worst |E_gpu - E_cpu| {:.2e} m at step {}",
        worst.0, worst.1
    );
}

/// A collision fails drones mid-run in a world with no failures scheduled: the GPU's step
/// kernels were compiled without the failure branches (`WORLD`, src/sim/gpu/step.rs) and
/// must be compiled again with them. A drone that falls must fall on the GPU as on the CPU
/// (it drops 13 m in the 2 s after, so a step kernel that still flew it would be
/// metres off), one that hovers must hover, and the rest fly on alike: every position within
/// 1 mm (the tolerance of the faulty run above), and the healthy counts equal.
#[test]
fn drones_failed_mid_run_fly_alike_after_the_kernels_are_compiled_again() {
    let Some(ctx) = gpu("failed mid-run") else {
        return;
    };
    let sc = parse(&multirotor_lattice(300, 4.0)).unwrap();
    let VehicleSpec::Multirotor(m) = sc.vehicle else {
        unreachable!()
    };
    let mut cpu = sc.cpu_backend(Some(true));
    let mut g: Box<dyn Backend> = Box::new(GpuBackend::new(sc.swarm(m), ctx).unwrap());
    let (mut rc, mut rg) = (Vec::new(), Vec::new());
    let mut before = Vec::new();
    for b in [&mut cpu, &mut g] {
        b.advance(100, &mut Vec::new()).unwrap();
        before.push(b.positions().unwrap());
        b.fail(&[7], FaultMode::Fall).unwrap();
        b.fail(&[150], FaultMode::Hover).unwrap();
    }
    cpu.advance(100, &mut rc).unwrap();
    g.advance(100, &mut rg).unwrap();
    for (k, (a, b)) in rc.iter().zip(&rg).enumerate() {
        assert_eq!(a.healthy, b.healthy, "step {k}: healthy drones");
    }
    assert_eq!(rg.last().unwrap().healthy, 298);
    let (pc, pg) = (cpu.positions().unwrap(), g.positions().unwrap());
    let fell = before[1][7].z - pg[7].z;
    assert!(fell > 3.0, "the failed drone fell {fell} m on the GPU");
    let worst = pc
        .iter()
        .zip(&pg)
        .map(|(a, b)| a.distance(*b))
        .fold(0.0f64, f64::max);
    println!("failed mid-run: drone 7 fell {fell:.2} m; worst |p_gpu - p_cpu| {worst:.2e} m");
    assert!(worst < 1e-3, "positions differ by {worst} m");
}
