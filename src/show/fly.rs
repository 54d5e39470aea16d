//! A planned show as a scenario the simulator flies: multirotors under PH-IDA-PBC tracking
//! the per-drone piecewise-quintic references (on the CPU or the GPU backend), the
//! communication graph of the k nearest drones on the takeoff grid. The lights are the
//! look's (`crate::look::Look::of_show`).

use super::file::Show;
use super::plan::Plan;
use crate::control::{Gains, Law};
use crate::error::Result;
use crate::graph::{Csr, Topology};
use crate::model::InitialDeviation;
use crate::reference::{Leader, Motion, Reference};
use crate::sim::{Scenario, VehicleSpec};
use glam::DVec3;

/// The scenario of `show` as planned by `plan`.
pub fn scenario(show: &Show, plan: &Plan) -> Result<Scenario> {
    let n = plan.n;
    let l = &show.limits;
    let grid = plan.keyframe(0).to_vec();
    let topology = Topology::KNearest(show.controller.graph_k.min(n.saturating_sub(1)).max(1));
    let graph = Csr::build(&topology, &grid, 1.0)?;
    let (_, components) = graph.components();
    let rate = show.sim.control_rate_hz;
    // The same run-length check as a scenario file's, on the planned duration.
    crate::sim::scenario::sections::run_length(&show.sim.rate_at, plan.duration_s, rate)?;
    let zs: Vec<f64> = plan.keyframes.iter().map(|p| p.z).collect();
    let world = show.world.resolve(&crate::world::resolve::RunFacts {
        n,
        duration: plan.duration_s,
        dt: 1.0 / rate,
        seed: show.sim.seed,
        altitude_m: zs.iter().sum::<f64>() / zs.len().max(1) as f64,
    })?;
    let mut filter = show.filter;
    // D_s never sits above what the plan keeps (its closest formation or transition): a
    // filter distance above it would fight the plan there. Under a position error the plan
    // check asks the world's distance of the plan (world_fit.rs), so the allowance is kept
    // where the plan can keep it.
    let mut warnings: Vec<String> = super::world_fit::plan_keeps(plan)
        .and_then(|(keeps, scene, _, _)| {
            let what = format!("the plan (scene {scene:?})");
            crate::sim::scenario::filter::fit_to_spacing(
                &mut filter,
                keeps,
                l.min_distance_m,
                &what,
            )
        })
        .into_iter()
        .collect();
    let gains = gains(show, &graph, &mut warnings);
    let failsafe = failsafe(show, plan);
    Ok(Scenario {
        failsafe: Some(failsafe),
        filter,
        name: show.name.clone(),
        description: show.description.clone(),
        path: show.path.clone(),
        duration: plan.duration_s,
        control_rate: rate,
        seed: show.sim.seed,
        // The flight's safety report samples at least every 0.1 s of show time.
        telemetry_every: show
            .sim
            .telemetry_every
            .min(((0.1 * rate + 1e-9).floor() as usize).max(1)),
        backend: show.sim.backend.clone(),
        parallel: true,
        vehicle: VehicleSpec::Multirotor(show.drone),
        law: Law::Ph,
        gains,
        topology,
        graph,
        lambda2_job: None,
        setup: Default::default(),
        components,
        reference: Reference {
            leader: Leader::Hold {
                position: DVec3::ZERO,
                heading: 0.0,
            },
            offsets: grid,
            spin: 0.0,
            motion: Some(Motion {
                keyframes: plan.keyframes.clone(),
                segments: plan.segments.clone(),
                levels: plan.levels.clone(),
            }),
        },
        initial: vec![InitialDeviation::default(); n],
        dmpc: None,
        world: std::sync::Arc::new(world),
        ground_z: 0.0,
        warnings,
    })
}

/// The PH gains of `[controller]`: the coupling, unless the show sets it, fitted so that
/// the formation layer does not ask what the drone's attitude lag cannot follow (a coupling
/// the user chose is only checked); the notes go to `warnings`.
fn gains(show: &Show, graph: &Csr, warnings: &mut Vec<String>) -> Gains {
    let c = &show.controller;
    let gains = Gains {
        kp: DVec3::splat(c.k1),
        kc: DVec3::splat(c.kc.unwrap_or(c.k1)),
        r_along: c.r,
        r_cross: c.r,
        r_z: c.r,
        kd: c.r,
        pinning: 1.0,
        ki: c.ki,
    };
    match c.kc {
        None => {
            let (g, note) = crate::control::stability::fit(&show.drone, &gains, graph);
            warnings.extend(note);
            g
        }
        Some(_) => {
            warnings.extend(crate::control::stability::check(&show.drone, &gains, graph));
            gains
        }
    }
}

/// The show firmware's failsafes, with the hard fence: the site's fence in the show's
/// frame, when both are there.
fn failsafe(show: &Show, plan: &Plan) -> crate::sim::failsafe::Failsafe {
    let mut failsafe = show.failsafe.clone();
    if let (Some(site), Some((distance_m, timeout_s))) = (&show.site, show.hard_fence) {
        if let Some(f) = &site.fence {
            failsafe.hard_fence = Some(crate::sim::failsafe::HardFence {
                polygon: crate::site::polygon::Polygon {
                    vertices: f
                        .polygon
                        .vertices
                        .iter()
                        .map(|&q| site.to_show(q))
                        .collect(),
                },
                distance_m,
                timeout_s,
                clearance_m: super::site_fit::fence_margin(site, plan) + distance_m,
            });
        }
    }
    failsafe
}
