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

/// A newcomer without `XDG_RUNTIME_DIR` (a container, a CI job, `sudo`) sees no false
/// errors: the command gives itself a private runtime folder before Mesa looks for one.
#[test]
fn no_runtime_dir_errors_without_xdg_runtime_dir() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlight"))
        .arg("adapters")
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("XDG_RUNTIME_DIR"), "{err}");
    let dir = std::env::temp_dir().join(format!(
        "swarmlight-runtime-{}",
        std::fs::metadata("/proc/self").map_or(0, |m| std::os::unix::fs::MetadataExt::uid(&m))
    ));
    if probe().is_some() {
        assert!(dir.is_dir(), "{} was not made", dir.display());
    }
}
