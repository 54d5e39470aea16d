//! Kernel timing (`bench --kernels`) measures the GPU step without changing it: a timed run
//! (each dispatch in a pass of its own, with timestamps) gives the same step records and
//! positions as an untimed one, and names every kernel with one dispatch per step.

mod common;

use swarmlight::sim::gpu::GpuBackend;
use swarmlight::sim::{Backend, VehicleSpec};

#[test]
fn timed_steps_equal_untimed_ones_and_every_kernel_is_counted() {
    let Some(ctx) = common::gpu("timed_steps_equal_untimed_ones_and_every_kernel_is_counted")
    else {
        return;
    };
    if !ctx
        .device
        .features()
        .contains(wgpu::Features::TIMESTAMP_QUERY)
    {
        eprintln!("SKIPPED kernel timing: the adapter has no timestamp queries");
        return;
    }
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
