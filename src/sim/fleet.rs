//! Many flights at once, the machinery of `sweep` and `show --seeds`: each flight goes to the
//! lane its backend asks for ([`Lane::of`]: `cpu`, `gpu`, or `auto` by [`auto_pick`]); CPU
//! flights run on the CPU lane's threads (each serial when there are several, on every core
//! when one), GPU flights one at a time on one more thread, on one device opened for them
//! all. A GPU flight where no adapter exists fails with a message saying so; the rest fly.

use super::select::{auto_pick, BackendChoice};
use super::{Backend, Scenario};
use crate::error::{Error, Result};
use crate::gpu::{AdapterSummary, GpuContext};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock};

/// Where a flight runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lane {
    /// On a CPU thread of the fleet.
    Cpu,
    /// On the GPU, one flight at a time.
    Gpu,
}

impl Lane {
    /// The lane of a flight whose backend is `backend` (a `sim.backend` value; unknown
    /// names take the CPU, and the flight's own parsing reports them), `drones` drones
    /// under `law`, on a machine whose adapter is `adapter`.
    pub fn of(
        backend: &str,
        drones: usize,
        law: crate::control::Law,
        adapter: Option<&AdapterSummary>,
    ) -> Lane {
        match BackendChoice::parse(backend) {
            Some(BackendChoice::Gpu) => Lane::Gpu,
            Some(BackendChoice::Auto)
                if auto_pick(adapter, drones, law).0 == BackendChoice::Gpu =>
            {
                Lane::Gpu
            }
            _ => Lane::Cpu,
        }
    }
}

/// CPU threads and, opened on first use, one GPU device shared by the GPU flights.
pub struct Fleet {
    cpu_threads: usize,
    adapter: OnceLock<Option<AdapterSummary>>,
    gpu: OnceLock<std::result::Result<GpuContext, String>>,
}

/// The message of a GPU flight on a machine with no adapter.
pub const NO_GPU: &str = "sim.backend = \"gpu\", but this machine has no GPU adapter (on Debian, apt-get install mesa-vulkan-drivers for the software one; on a cluster, ask for a GPU node: --gres=gpu:1 or a nvidia.com/gpu limit), or set sim.backend = \"cpu\"";

impl Fleet {
    /// A fleet of `cpu_threads` CPU threads (at least one) and the GPU lane.
    pub fn new(cpu_threads: usize) -> Self {
        Self {
            cpu_threads: cpu_threads.max(1),
            adapter: OnceLock::new(),
            gpu: OnceLock::new(),
        }
    }

    /// The adapter wgpu would pick, probed once.
    pub fn adapter(&self) -> Option<&AdapterSummary> {
        self.adapter.get_or_init(crate::gpu::probe).as_ref()
    }

    /// The lane of a flight (see [`Lane::of`]); the adapter is probed only for `auto`.
    pub fn lane(&self, backend: &str, drones: usize, law: crate::control::Law) -> Lane {
        let adapter = (backend == "auto").then(|| self.adapter()).flatten();
        Lane::of(backend, drones, law, adapter)
    }

    /// The same fleet (its probed adapter kept) with CPU runs `cpu_runs` at most at a time:
    /// fewer CPU runs than threads each get every core.
    pub fn for_cpu_runs(mut self, cpu_runs: usize) -> Self {
        self.cpu_threads = self.cpu_threads.clamp(1, cpu_runs.max(1));
        self
    }

    /// A backend at t = 0 for `sc` in `lane`: the CPU reference (serial when the CPU lane has
    /// several threads), or the GPU backend on the fleet's device.
    pub fn backend(&self, sc: &Scenario, lane: Lane) -> Result<Box<dyn Backend>> {
        match lane {
            Lane::Cpu => Ok(sc.cpu_backend(Some(self.cpu_threads == 1))),
            Lane::Gpu => sc.gpu_backend_on(self.gpu()?),
        }
    }

    /// The fleet's GPU device, opened on first use ([`NO_GPU`] where no adapter exists).
    pub fn gpu(&self) -> Result<GpuContext> {
        self.gpu
            .get_or_init(|| match GpuContext::new() {
                Ok(Some(c)) => Ok(c),
                Ok(None) => Err(NO_GPU.into()),
                Err(e) => Err(e),
            })
            .clone()
            .map_err(Error::Backend)
    }

    /// Runs `job(i, lane)` for every `i` in `0..lanes.len()` in its lane: the CPU flights on
    /// the CPU threads, the GPU flights on one thread of their own, each lane in index
    /// order. Returns the results by index.
    pub fn run<T: Send>(&self, lanes: &[Lane], job: &(dyn Fn(usize, Lane) -> T + Sync)) -> Vec<T> {
        let slots: Vec<Mutex<Option<T>>> = lanes.iter().map(|_| Mutex::new(None)).collect();
        let queue =
            |lane: Lane| -> Vec<usize> { (0..lanes.len()).filter(|&i| lanes[i] == lane).collect() };
        let (cpu, gpu) = (queue(Lane::Cpu), queue(Lane::Gpu));
        let work = |todo: &[usize], next: &AtomicUsize, lane: Lane| loop {
            let Some(&i) = todo.get(next.fetch_add(1, Ordering::Relaxed)) else {
                return;
            };
            let r = job(i, lane);
            *slots[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
        };
        let (next_cpu, next_gpu) = (AtomicUsize::new(0), AtomicUsize::new(0));
        std::thread::scope(|s| {
            if !gpu.is_empty() {
                s.spawn(|| work(&gpu, &next_gpu, Lane::Gpu));
            }
            for _ in 0..self.cpu_threads.min(cpu.len()) {
                s.spawn(|| work(&cpu, &next_cpu, Lane::Cpu));
            }
        });
        slots
            .into_iter()
            .map(|m| {
                m.into_inner()
                    .unwrap_or_else(|e| e.into_inner())
                    .expect("every index is in one lane and every lane runs to its end")
            })
            .collect()
    }
}
