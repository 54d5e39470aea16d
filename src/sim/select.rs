//! Choosing a backend: `cpu`, `cpu-serial`, `gpu` or `auto` (GPU when an adapter exists,
//! else the CPU with a one-line notice).

use super::gpu::{GpuBackend, GpuVehicle};
use super::{Backend, Scenario, Swarm, VehicleSpec};
use crate::error::{Error, Result};
use crate::gpu::GpuContext;

/// Which backend flies a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackendChoice {
    /// CPU reference, every core.
    Cpu,
    /// CPU reference, one thread.
    CpuSerial,
    /// GPU (wgpu); an error when no adapter exists.
    Gpu,
    /// GPU when an adapter exists, else CPU.
    Auto,
}

impl BackendChoice {
    /// Parses `cpu`, `cpu-serial`, `gpu`, `auto`.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "cpu" => Self::Cpu,
            "cpu-serial" => Self::CpuSerial,
            "gpu" => Self::Gpu,
            "auto" => Self::Auto,
            _ => return None,
        })
    }
}

fn gpu_backend<V: GpuVehicle + 'static>(
    swarm: Swarm<V>,
    ctx: GpuContext,
) -> Result<Box<dyn Backend>> {
    Ok(Box::new(GpuBackend::new(swarm, ctx)?))
}

/// Opens the GPU: `Ok(None)` when no adapter exists.
fn open_gpu() -> Result<Option<GpuContext>> {
    GpuContext::new().map_err(Error::Backend)
}

impl Scenario {
    /// A backend at t = 0. The second value is a notice for the user (the `auto` fallback).
    pub fn backend(&self, choice: BackendChoice) -> Result<(Box<dyn Backend>, Option<String>)> {
        let choice =
            match (choice, self.law) {
                // DMPC plans on the CPU: `auto` picks the CPU for it, `gpu` is refused.
                (BackendChoice::Auto, crate::control::Law::Dmpc) => BackendChoice::Cpu,
                (BackendChoice::Gpu, crate::control::Law::Dmpc) => return Err(Error::Backend(
                    "controller.kind = \"dmpc\" runs on the CPU backend only (use --backend cpu)"
                        .into(),
                )),
                (c, _) => c,
            };
        let ctx = match choice {
            BackendChoice::Cpu => return Ok((self.cpu_backend(Some(true)), None)),
            BackendChoice::CpuSerial => return Ok((self.cpu_backend(Some(false)), None)),
            BackendChoice::Gpu => Some(open_gpu()?.ok_or_else(|| {
                Error::Backend("no GPU adapter found (on Debian: apt-get install mesa-vulkan-drivers), or use --backend cpu".into())
            })?),
            BackendChoice::Auto => open_gpu()?,
        };
        let Some(ctx) = ctx else {
            let note = "no GPU adapter found: running on the CPU backend".to_string();
            return Ok((self.cpu_backend(None), Some(note)));
        };
        let be = match self.vehicle {
            VehicleSpec::FixedWing(fw) => gpu_backend(self.swarm(fw), ctx)?,
            VehicleSpec::Multirotor(m) => gpu_backend(self.swarm(m), ctx)?,
        };
        Ok((be, None))
    }
}
