//! `auto` takes the faster backend and says why: never a software adapter (lavapipe runs the
//! GPU backend slower than the CPU backend at every size), the CPU for swarms too small to
//! repay a GPU's per-step overhead and for DMPC, the GPU for large swarms on hardware.

mod common;
use common::asset;
use swarmlight::control::Law;
use swarmlight::gpu::AdapterSummary;
use swarmlight::sim::{auto_pick, BackendChoice, AUTO_GPU_MIN_DRONES};

fn adapter(device_type: &str) -> AdapterSummary {
    AdapterSummary {
        name: format!("test {device_type}"),
        backend: "Vulkan".into(),
        device_type: device_type.into(),
    }
}

#[test]
fn the_rule() {
    let (sw, hw) = (adapter("Cpu"), adapter("DiscreteGpu"));
    let big = 100_000;
    let pick = |a: Option<&AdapterSummary>, n: usize, law: Law| auto_pick(a, n, law);
    // A software adapter: the CPU at every size.
    for n in [7, 100, 10_000, 1_000_000] {
        let (c, why) = pick(Some(&sw), n, Law::Ph);
        assert_eq!(c, BackendChoice::Cpu, "{n}");
        assert!(why.contains("software adapter"), "{why}");
    }
    // A hardware GPU: the CPU below the threshold, the GPU from it on.
    let (c, why) = pick(Some(&hw), AUTO_GPU_MIN_DRONES - 1, Law::Ph);
    assert_eq!(c, BackendChoice::Cpu);
    assert!(why.contains("per-step overhead"), "{why}");
    assert_eq!(
        pick(Some(&hw), AUTO_GPU_MIN_DRONES, Law::Ph).0,
        BackendChoice::Gpu
    );
    for t in ["IntegratedGpu", "VirtualGpu"] {
        assert_eq!(
            pick(Some(&adapter(t)), big, Law::Cb).0,
            BackendChoice::Gpu,
            "{t}"
        );
    }
    // DMPC and no adapter: the CPU.
    assert_eq!(pick(Some(&hw), big, Law::Dmpc).0, BackendChoice::Cpu);
    let (c, why) = pick(None, big, Law::Ph);
    assert!(
        c == BackendChoice::Cpu && why.contains("no GPU adapter"),
        "{why}"
    );
}

/// On this machine's adapter (lavapipe in CI) `run --backend auto` flies on the CPU and the
/// notice says why.
#[test]
fn auto_on_a_software_adapter_flies_on_the_cpu_and_says_why() {
    let Some(a) = swarmlight::gpu::probe() else {
        eprintln!("SKIPPED auto on a software adapter: no adapter");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_swarmlight"))
        .args([
            "run",
            asset("scenarios/hexagon_line.toml").to_str().unwrap(),
        ])
        .args(["--backend", "auto", "--duration", "2", "--quiet", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    let m = common::json(dir.path().join("metrics.json"));
    if a.device_type == "Cpu" {
        assert_eq!(m["backend"], "cpu", "{m}");
        assert!(
            err.contains("auto: CPU backend") && err.contains("software adapter"),
            "{err}"
        );
    } else {
        // 7 drones: below the threshold on any GPU.
        assert_eq!(m["backend"], "cpu", "{m}");
        assert!(err.contains("per-step overhead"), "{err}");
    }
}
