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

/// Environment variable: the longest wait for the GPU, seconds (default [`WAIT_DEFAULT_S`]).
pub const WAIT_ENV: &str = "SWARMLIGHT_GPU_TIMEOUT_S";

/// Default longest wait for one submission, s: a batch of 512 steps at a million drones on
/// a software adapter takes minutes; a hung device should not hang the run forever.
pub const WAIT_DEFAULT_S: f64 = 900.0;

/// Waits until the device has finished its work, at most [`WAIT_ENV`] seconds; `what` names
/// the work for the error.
pub fn wait_idle(device: &wgpu::Device, what: &str) -> Result<(), String> {
    let secs = std::env::var(WAIT_ENV)
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s > 0.0)
        .unwrap_or(WAIT_DEFAULT_S);
    device
        .poll(wgpu::PollType::Wait {
            submission_index: None,
            timeout: Some(std::time::Duration::from_secs_f64(secs)),
        })
        .map(|_| ())
        .map_err(|e| match e {
            wgpu::PollError::Timeout => format!(
                "{what}: the GPU did not finish within {secs} s (a hung or overloaded device; set {WAIT_ENV} to wait longer)"
            ),
            e => format!("{what}: {e} (device lost?)"),
        })
}

/// Gives the process a private `XDG_RUNTIME_DIR` when it has none (or a path that is not a
/// directory): Mesa's Vulkan drivers look for a Wayland display through it and print two
/// `error: XDG_RUNTIME_DIR is invalid or not set` lines without one, though a headless run
/// needs no display. The folder is `$TMPDIR/swarmlight-runtime-UID`, mode 0700, as the XDG
/// base-directory specification asks. Call it before any thread starts (it sets an
/// environment variable); a folder that cannot be made leaves the environment as it was.
pub fn ensure_runtime_dir() {
    use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
    const VAR: &str = "XDG_RUNTIME_DIR";
    if std::env::var_os(VAR).is_some_and(|d| std::path::Path::new(&d).is_dir()) {
        return;
    }
    let uid = std::fs::metadata("/proc/self").map_or(0, |m| m.uid());
    let dir = std::env::temp_dir().join(format!("swarmlight-runtime-{uid}"));
    let made = std::fs::DirBuilder::new().mode(0o700).create(&dir);
    let ours = std::fs::metadata(&dir)
        .is_ok_and(|m| m.is_dir() && m.uid() == uid && m.permissions().mode() & 0o777 == 0o700);
    if (made.is_ok() || dir.is_dir()) && ours {
        std::env::set_var(VAR, &dir);
    }
}

/// Whether `SWARMLIGHT_REQUIRE_GPU` is set to something other than empty or `0`.
pub fn gpu_required() -> bool {
    std::env::var(REQUIRE_GPU_ENV).is_ok_and(|v| !v.is_empty() && v != "0")
}

/// The adapter wgpu would pick for compute (high-performance preference), if any.
fn request_adapter() -> Option<(wgpu::Adapter, AdapterSummary)> {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        ..Default::default()
    }))
    .ok()?;
    let info = adapter.get_info();
    let summary = AdapterSummary {
        name: info.name,
        backend: format!("{:?}", info.backend),
        device_type: format!("{:?}", info.device_type),
    };
    Some((adapter, summary))
}

/// What adapter wgpu would pick, if any (no device is opened).
pub fn probe() -> Option<AdapterSummary> {
    request_adapter().map(|(_, s)| s)
}

/// A device and queue on the best adapter, with the adapter's own limits (lavapipe's
/// storage bindings reach 128 MiB, real GPUs more). Uncaptured errors are kept in `errors`.
/// A clone shares the device (flights that take turns on one GPU).
#[derive(Clone)]
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What adapter it is.
    pub adapter: AdapterSummary,
    /// Errors wgpu reported outside an error scope (validation, device loss).
    pub errors: std::sync::Arc<std::sync::Mutex<Vec<String>>>,
}

impl GpuContext {
    /// Opens the adapter wgpu prefers, with timestamp queries and subgroup operations where
    /// it has them; `None` when the machine has none.
    pub fn new() -> Result<Option<Self>, String> {
        Self::with_features(wgpu::Features::TIMESTAMP_QUERY | wgpu::Features::SUBGROUP)
    }

    /// [`GpuContext::new`] asking for no more than `wanted` of the adapter's features (the
    /// kernels take subgroup operations where the device has them).
    pub fn with_features(wanted: wgpu::Features) -> Result<Option<Self>, String> {
        let Some((adapter, summary)) = request_adapter() else {
            return Ok(None);
        };
        let features = adapter.features() & wanted;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("swarmlight"),
            required_features: features,
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| format!("{summary}: cannot open a device: {e}"))?;
        let errors = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let sink = errors.clone();
        device.on_uncaptured_error(std::sync::Arc::new(move |e: wgpu::Error| {
            if let Ok(mut v) = sink.lock() {
                v.push(e.to_string());
            }
        }));
        Ok(Some(Self {
            device,
            queue,
            adapter: summary,
            errors,
        }))
    }

    /// The first error wgpu reported since the last call, if any.
    pub fn take_error(&self) -> Option<String> {
        self.errors
            .lock()
            .ok()
            .and_then(|mut v| (!v.is_empty()).then(|| v.remove(0)))
    }
}
