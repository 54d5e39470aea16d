//! Kernel timing (`bench --kernels`) measures the GPU step without changing it: a timed run
//! (each dispatch in a pass of its own, with timestamps) gives the same step records and
//! positions as an untimed one, and names every kernel with one dispatch per step.

mod common;

use swarmlight::sim::gpu::GpuBackend;
use swarmlight::sim::{Backend, VehicleSpec};

/// The GPU, when it has timestamp queries (a visible skip otherwise).
fn timing_gpu(label: &str) -> Option<swarmlight::gpu::GpuContext> {
    let ctx = common::gpu(label)?;
    if !ctx
        .device
        .features()
        .contains(wgpu::Features::TIMESTAMP_QUERY)
    {
        eprintln!("SKIPPED {label}: the adapter has no timestamp queries");
        return None;
    }
    Some(ctx)
}

#[test]
fn timed_steps_equal_untimed_ones_and_every_kernel_is_counted() {
    let Some(ctx) = timing_gpu("timed_steps_equal_untimed_ones_and_every_kernel_is_counted") else {
        return;
    };
    let sc = swarmlight::bench::scenario(700, None).unwrap();
    let VehicleSpec::FixedWing(fw) = sc.vehicle else {
        unreachable!()
    };
    let mut plain = GpuBackend::new(sc.swarm(fw), ctx).unwrap();
    let ctx2 = swarmlight::gpu::GpuContext::new().unwrap().unwrap();
    let mut timed = GpuBackend::new(sc.swarm(fw), ctx2).unwrap();
    timed.time_kernels().unwrap();
    // 400 steps: more than one timed batch (341 steps), so the batching is crossed too.
    let (mut a, mut b) = (Vec::new(), Vec::new());
    plain.advance(400, &mut a).unwrap();
    timed.advance(400, &mut b).unwrap();
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.h_d.to_bits(), y.h_d.to_bits(), "H_d at t = {}", x.t);
        assert_eq!(x.e_max.to_bits(), y.e_max.to_bits(), "e_max at t = {}", x.t);
    }
    assert_eq!(plain.positions().unwrap(), timed.positions().unwrap());
    let times = timed.kernel_times();
    let names: Vec<&str> = times.iter().map(|t| t.kernel.as_str()).collect();
    assert_eq!(names, ["errors", "control", "reduce"]);
    for t in &times {
        assert_eq!(t.dispatches, 400, "{}", t.kernel);
        assert!(
            t.seconds > 0.0 && t.seconds.is_finite(),
            "{}: {} s",
            t.kernel,
            t.seconds
        );
    }
}

/// `bench --kernels --filter` times the multirotor step without and with the filter: the
/// filtered one runs the grid's kernels too, every kernel once a step.
#[test]
fn the_filter_kernels_bench_times_both_show_steps() {
    if timing_gpu("the_filter_kernels_bench_times_both_show_steps").is_none() {
        return;
    }
    let groups = swarmlight::bench::kernels(300, 30, true).unwrap();
    let steps: Vec<&str> = groups.iter().map(|g| g.step).collect();
    assert_eq!(steps, ["gpu-mr", "gpu-mr+cbf"]);
    let names =
        |k: usize| -> Vec<String> { groups[k].times.iter().map(|t| t.kernel.clone()).collect() };
    assert_eq!(names(0), ["errors", "control", "reduce"]);
    assert_eq!(
        names(1),
        [
            "errors",
            "control",
            "reduce",
            "grid_clear",
            "grid_scan",
            "grid_scatter"
        ]
    );
    for g in &groups {
        assert!(g.wall > 0.0, "{}: wall {}", g.step, g.wall);
        for t in &g.times {
            assert_eq!(t.dispatches, 30, "{} {}", g.step, t.kernel);
        }
    }
}
