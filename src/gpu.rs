//! GPU adapter discovery (wgpu). The GPU backend builds on this; today it tells the user and
//! the tests which adapter a run would get, and whether GPU tests must run.

/// Environment variable that makes a missing adapter a failure instead of a skip.
pub const REQUIRE_GPU_ENV: &str = "SWARMLIGHT_REQUIRE_GPU";

/// What we know of an adapter.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AdapterSummary {
    /// Adapter name, e.g. `llvmpipe (LLVM 15.0.6, 256 bits)`.
    pub name: String,
    /// API backend, e.g. `Vulkan`.
    pub backend: String,
    /// Device type, e.g. `Cpu`, `DiscreteGpu`.
    pub device_type: String,
}

impl std::fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({} / {})", self.name, self.backend, self.device_type)
    }
}

/// Whether `SWARMLIGHT_REQUIRE_GPU` is set to something other than empty or `0`.
pub fn gpu_required() -> bool {
    std::env::var(REQUIRE_GPU_ENV).is_ok_and(|v| !v.is_empty() && v != "0")
}

/// The adapter wgpu would pick for compute (high-performance preference), if any.
pub fn probe() -> Option<AdapterSummary> {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        ..Default::default()
    }))
    .ok()?;
    let info = adapter.get_info();
    Some(AdapterSummary {
        name: info.name,
        backend: format!("{:?}", info.backend),
        device_type: format!("{:?}", info.device_type),
    })
}
