//! The machine has a GPU adapter when CI says it must (lavapipe on the CI machines): the
//! GPU tests of the next issue can never skip silently there.

use swarmlight::gpu::{gpu_required, probe, REQUIRE_GPU_ENV};

#[test]
fn adapter_present_when_required() {
    match probe() {
        Some(a) => println!("GPU adapter: {a}"),
        None if gpu_required() => panic!(
            "{REQUIRE_GPU_ENV} is set but wgpu finds no adapter (install mesa-vulkan-drivers)"
        ),
        None => eprintln!("SKIPPED: no GPU adapter and {REQUIRE_GPU_ENV} unset"),
    }
}
