//! The `gpu-plain` baseline of `swarmlight bench` is a real step: it flies the bench's
//! fixed-wing lattice as the f64 CPU reference does, within f32 rounding.

mod common;

use swarmlight::sim::gpu::plain::PlainStep;

/// 2 s (100 steps at 50 Hz) of 500 drones from 10 m position and 0.1 rad heading errors:
/// every drone moves about 40 m and corrects metres of error through its neighbours. f32
/// positions near 120 m carry about 1e-5 m of rounding per operation; over 100 RK4 steps
/// that stays under a millimetre, so 0.01 m separates rounding from a wrong term (a
/// flipped coupling sign in the shader put a drone 17 m off: checked by planting it).
#[test]
fn the_plain_step_flies_like_the_cpu_reference() {
    if common::gpu("the_plain_step_flies_like_the_cpu_reference").is_none() {
        return;
    }
    let sc = swarmlight::bench::scenario(500, None).unwrap();
    let mut plain = PlainStep::new_for(&sc).expect("a plain scenario").unwrap();
    let mut cpu = sc.cpu_backend(Some(false));
    let start = cpu.positions().unwrap();
    plain.advance(100).unwrap();
    cpu.advance(100, &mut Vec::new()).unwrap();
    let (a, b) = (plain.positions().unwrap(), cpu.positions().unwrap());
    let worst = a
        .iter()
        .zip(&b)
        .map(|(p, q)| p.distance(*q))
        .fold(0.0, f64::max);
    let moved = b
        .iter()
        .zip(&start)
        .map(|(p, q)| p.distance(*q))
        .fold(f64::INFINITY, f64::min);
    eprintln!("gpu-plain vs cpu after 2 s: worst {worst:.2e} m; least distance flown {moved:.1} m");
    assert!(moved > 30.0, "the drones flew {moved} m");
    assert!(worst < 0.01, "gpu-plain is {worst} m off the CPU reference");
}
