//! Choosing a backend: `cpu`, `cpu-serial`, `gpu` or `auto`, which takes the backend that
//! flies this swarm faster ([`auto_pick`]: never a software adapter, the CPU for small
//! swarms) and says why.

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
    /// The faster for this swarm ([`auto_pick`]): the GPU on a hardware adapter from
    /// [`AUTO_GPU_MIN_DRONES`] drones, else the CPU (always for DMPC or a software adapter).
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

    /// Its name, as [`BackendChoice::parse`] reads it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Cpu => "cpu",
            Self::CpuSerial => "cpu-serial",
            Self::Gpu => "gpu",
            Self::Auto => "auto",
        }
    }
}

/// Smallest swarm `auto` puts on a hardware GPU. Below it a step is a few microseconds of
/// work on the CPU backend (10k drones: 0.7 ms a step on this machine's two cores) against
/// the GPU's fixed cost per batch (submit, dispatch chain, record read-back). Not yet
/// measured on a hardware GPU here (lavapipe is a CPU and never wins, see
/// [`auto_pick`]); set from that fixed cost, to be replaced by a measured crossover.
pub const AUTO_GPU_MIN_DRONES: usize = 5_000;

/// What `auto` takes for `drones` drones under `law` with `adapter` (None: no adapter),
/// and why, in a sentence: the CPU for DMPC, without an adapter, on a software adapter
/// (`DeviceType::Cpu`: Mesa's lavapipe runs the GPU backend 5–15× slower than the CPU
/// backend at every size measured), and below [`AUTO_GPU_MIN_DRONES`]; else the GPU.
pub fn auto_pick(
    adapter: Option<&crate::gpu::AdapterSummary>,
    drones: usize,
    law: crate::control::Law,
) -> (BackendChoice, String) {
    let cpu = BackendChoice::Cpu;
    match adapter {
        _ if law == crate::control::Law::Dmpc => (cpu, "DMPC plans on the CPU".into()),
        None => (cpu, "no GPU adapter found".into()),
        Some(a) if a.device_type == "Cpu" => (
            cpu,
            format!("{} is a software adapter (it runs on the CPU): the CPU backend is faster", a.name),
        ),
        Some(a) if drones < AUTO_GPU_MIN_DRONES => (
            cpu,
            format!(
                "{drones} drones: below {AUTO_GPU_MIN_DRONES} the CPU backend beats the GPU's per-step overhead ({})",
                a.name
            ),
        ),
        Some(a) => (BackendChoice::Gpu, format!("{drones} drones on {}", a.name)),
    }
}

/// Why a DMPC flight cannot have the GPU.
const DMPC_CPU: &str =
    "controller.kind = \"dmpc\" runs on the CPU backend only (use --backend cpu)";

fn gpu_backend<V: GpuVehicle + 'static>(
    swarm: Swarm<V>,
    ctx: GpuContext,
) -> Result<Box<dyn Backend>> {
    Ok(Box::new(GpuBackend::new(swarm, ctx)?))
}

/// The worlds of `swarms` as one GPU swarm: a backend per world.
fn gpu_worlds<V: GpuVehicle + Send + 'static>(
    swarms: Vec<Swarm<V>>,
    ctx: GpuContext,
) -> Result<Vec<Box<dyn Backend + Send>>> {
    let be = GpuBackend::new_worlds(swarms, ctx)?;
    Ok(super::gpu::worlds::views(be)
        .into_iter()
        .map(|v| Box::new(v) as Box<dyn Backend + Send>)
        .collect())
}

/// One GPU backend per scenario at t = 0, the scenarios (seeds of one plan: they may differ
/// only in their seed) flown as one swarm on the device of `ctx` (`sim/gpu/worlds.rs`).
/// Each backend is for its own thread's run loop: a step waits for every world.
pub fn gpu_worlds_on(
    scenarios: &[Scenario],
    ctx: GpuContext,
) -> Result<Vec<Box<dyn Backend + Send>>> {
    let Some(first) = scenarios.first() else {
        return Ok(Vec::new());
    };
    if first.law == crate::control::Law::Dmpc {
        return Err(Error::Backend(DMPC_CPU.into()));
    }
    let other = || Error::Backend("worlds flown as one swarm fly one vehicle".into());
    match first.vehicle {
        VehicleSpec::FixedWing(_) => {
            let swarms = scenarios.iter().map(|sc| match sc.vehicle {
                VehicleSpec::FixedWing(v) => Ok(sc.swarm(v)),
                _ => Err(other()),
            });
            gpu_worlds(swarms.collect::<Result<_>>()?, ctx)
        }
        VehicleSpec::Multirotor(_) => {
            let swarms = scenarios.iter().map(|sc| match sc.vehicle {
                VehicleSpec::Multirotor(v) => Ok(sc.swarm(v)),
                _ => Err(other()),
            });
            gpu_worlds(swarms.collect::<Result<_>>()?, ctx)
        }
    }
}

/// Opens the GPU: `Ok(None)` when no adapter exists.
fn open_gpu() -> Result<Option<GpuContext>> {
    GpuContext::new().map_err(Error::Backend)
}

impl Scenario {
    /// A backend at t = 0. The second value is a notice for the user (the `auto` fallback).
    pub fn backend(&self, choice: BackendChoice) -> Result<(Box<dyn Backend>, Option<String>)> {
        if choice == BackendChoice::Gpu && self.law == crate::control::Law::Dmpc {
            return Err(Error::Backend(DMPC_CPU.into()));
        }
        let (ctx, note) = match choice {
            BackendChoice::Cpu => return Ok((self.cpu_backend(Some(true)), None)),
            BackendChoice::CpuSerial => return Ok((self.cpu_backend(Some(false)), None)),
            BackendChoice::Gpu => (open_gpu()?.ok_or_else(|| {
                Error::Backend("no GPU adapter found (on Debian: apt-get install mesa-vulkan-drivers), or use --backend cpu".into())
            })?, None),
            BackendChoice::Auto => {
                let (pick, why) = auto_pick(crate::gpu::probe().as_ref(), self.drones(), self.law);
                if pick != BackendChoice::Gpu {
                    return Ok((self.cpu_backend(None), Some(format!("auto: CPU backend ({why})"))));
                }
                let Some(ctx) = open_gpu()? else {
                    let note = "auto: CPU backend (the GPU adapter could not be opened)";
                    return Ok((self.cpu_backend(None), Some(note.into())));
                };
                (ctx, Some(format!("auto: GPU backend ({why})")))
            }
        };
        Ok((self.gpu_backend_on(ctx)?, note))
    }

    /// The GPU backend at t = 0 on the device of `ctx` (flights taking turns share one).
    pub fn gpu_backend_on(&self, ctx: GpuContext) -> Result<Box<dyn Backend>> {
        if self.law == crate::control::Law::Dmpc {
            return Err(Error::Backend(DMPC_CPU.into()));
        }
        match self.vehicle {
            VehicleSpec::FixedWing(fw) => gpu_backend(self.swarm(fw), ctx),
            VehicleSpec::Multirotor(m) => gpu_backend(self.swarm(m), ctx),
        }
    }
}
