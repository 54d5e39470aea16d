//! What a run watches at each sample: the live graph and the failures (`Live`), the
//! collisions between samples, the show firmware's failsafes, the batteries, and the
//! closest pair; the metrics they add at the end.

use super::collide::Collisions;
use super::metrics::Metrics;
use super::{Backend, Scenario};
use crate::error::Result;
use crate::world::faults::FaultMode;

/// The watchers of one run, fed at every sample.
pub(super) struct Watch<'a> {
    sc: &'a Scenario,
    /// Control period, s.
    dt: f64,
    /// The largest move of the tracking error in one control period, m.
    e_step: f64,
    /// Whether the monitor gets velocities and accelerations too.
    kinematics: bool,
    live: Live,
    collisions: Option<Collisions>,
    failsafe: Option<super::failsafe::Monitor>,
    battery: Option<super::battery::Watch>,
    closest: Closest,
    dmpc: Option<crate::control::dmpc::DmpcStats>,
}

impl<'a> Watch<'a> {
    /// The watchers of `sc` flown `steps` steps, sampled every `every`.
    pub(super) fn new(sc: &'a Scenario, steps: usize, every: usize, kinematics: bool) -> Self {
        let dt = 1.0 / sc.control_rate;
        Self {
            sc,
            dt,
            // Both the drone and its planned place move at most 30 m/s (a show drone's
            // envelope is far below).
            e_step: 2.0 * 30.0 * dt,
            kinematics,
            live: Live::new(sc, steps, every),
            collisions: collision_size(sc).map(|size| Collisions::new(size, sc.drones())),
            failsafe: (sc.failsafe.as_ref()).map(|p| super::failsafe::Monitor::new(p, sc.drones())),
            battery: (sc.power()).map(|p| super::battery::Watch::new(p, sc.drones(), dt)),
            closest: Closest {
                d: f64::INFINITY,
                pair: [0, 0],
                t: 0.0,
            },
            dmpc: None,
        }
    }

    /// One sample (`e_max` the last step's largest tracking error, m) handed to `monitor`
    /// and watched; its closest pair's distance, m (infinite when it has none).
    pub(super) fn sample(
        &mut self,
        backend: &mut dyn Backend,
        e_max: Option<f64>,
        monitor: &mut dyn FnMut(&super::Sample),
    ) -> Result<f64> {
        let sc = self.sc;
        if let Some(b) = self.battery.as_mut() {
            let t = backend.time();
            let step = (t / self.dt).round() as usize;
            let hit = b.check(backend, step, t)?;
            if !hit.is_empty() {
                self.live.on = true;
                let at = step as u64;
                (self.live.faults).extend(hit.iter().map(|&i| (i, at, FaultMode::Land)));
            }
        }
        let s = backend.sample(self.kinematics)?;
        monitor(&s);
        self.dmpc = s.dmpc;
        let live = &mut self.live;
        // A collision check that can end on the sample's closest pair and largest move
        // needs no positions (the live graph always does).
        let quiet = match (self.collisions.as_mut(), s.moved) {
            (Some(c), Some(moved)) if !live.on => c.quiet(s.t, s.closest.map(|c| c.0), moved),
            _ => false,
        };
        // The failsafes need positions only where some drone may be past a threshold.
        let failsafe_quiet = match (self.failsafe.as_mut(), e_max) {
            (Some(m), Some(e)) if !live.on => m.quiet(e + self.e_step),
            (None, _) => true,
            _ => false,
        };
        if live.on || !failsafe_quiet || (self.collisions.is_some() && !quiet) {
            let pos = backend.positions()?;
            if let Some(c) = self.collisions.as_mut().filter(|_| !quiet) {
                let closest = s.closest.map(|c| c.0);
                collide(sc, backend, c, live, s.t, &pos, closest)?;
            }
            if let Some(m) = self.failsafe.as_mut().filter(|_| !failsafe_quiet) {
                act(sc, backend, m, live, s.t, &pos)?;
            }
            if live.on {
                live.sample(sc, backend, &pos)?;
            }
        }
        Ok(s.closest.map_or(f64::INFINITY, |(d, i, j)| {
            if d < self.closest.d {
                self.closest = Closest {
                    d,
                    pair: [i, j],
                    t: s.t,
                };
            }
            d
        }))
    }

    /// The positions the failure report needs at the end (none without failures).
    pub(super) fn end_positions(&self, backend: &mut dyn Backend) -> Result<Vec<glam::DVec3>> {
        if self.live.on {
            backend.positions()
        } else {
            Ok(Vec::new())
        }
    }

    /// What the watchers add to the run's metrics `m` (`end` from [`Watch::end_positions`]).
    pub(super) fn finish(
        mut self,
        backend: &mut dyn Backend,
        m: &mut Metrics,
        end: &[glam::DVec3],
    ) -> Result<()> {
        m.min_separation_m = self.closest.d.is_finite().then_some(self.closest.d);
        m.min_separation_pair = self.closest.pair;
        m.min_separation_time_s = self.closest.t;
        m.dmpc = self.dmpc;
        m.collisions = self.collisions.map_or(Vec::new(), |c| c.events);
        self.live.finish(self.sc, m, end);
        m.failsafe = self.failsafe.map(|f| f.finish());
        m.battery = match self.battery {
            Some(b) => b.finish(backend)?,
            None => None,
        };
        Ok(())
    }
}

/// Most instants at which the live graph's lambda_2 is computed (each costs a sparse
/// eigen-solve: about 1.6 s at 10k drones here when the live graph is connected).
pub const LIVE_LAMBDA2_SAMPLES: usize = 6;

/// The live graph and failure monitor, fed at every sample.
struct Live {
    on: bool,
    faults: Vec<(usize, u64, crate::world::faults::FaultMode)>,
    stride: usize,
    samples: usize,
    /// The live graph's lambda_2 at the samples that asked for it (some still solving).
    lambda2: Vec<super::live::LiveLambda2>,
    components_max: usize,
    closest: f64,
}

impl Live {
    fn new(sc: &Scenario, steps: usize, every: usize) -> Self {
        let f = &sc.world.faults;
        let total = steps / every + 2;
        Self {
            on: f.any(),
            faults: f.events(steps as u64),
            stride: total.div_ceil(LIVE_LAMBDA2_SAMPLES).max(1),
            samples: 0,
            lambda2: Vec::new(),
            components_max: 0,
            closest: f64::INFINITY,
        }
    }

    /// Which of the `n` drones still fly at `step` (the faults and failsafes due by then).
    fn healthy(&self, step: u64, n: usize) -> Vec<bool> {
        let mut healthy = vec![true; n];
        for &(i, at, _) in &self.faults {
            if at <= step {
                healthy[i] = false;
            }
        }
        healthy
    }

    fn sample(
        &mut self,
        sc: &Scenario,
        backend: &mut dyn Backend,
        pos: &[glam::DVec3],
    ) -> Result<()> {
        if !self.on {
            return Ok(());
        }
        let step = (backend.time() * sc.control_rate).round() as u64;
        let healthy = self.healthy(step, pos.len());
        let all_fly = healthy.iter().all(|&h| h);
        // The closest healthy drone to a failed one: a 3-d tree over the healthy, one query
        // a failed drone, pruned by the closest so far (O(N log N), not failures x N).
        let (closest, _) = crate::spatial::nearest::closest_to_failed(pos, &healthy, self.closest);
        self.closest = closest;
        let down = backend.links_down()?.unwrap_or_default();
        let with_l2 = self.samples % self.stride == 0;
        // While every drone flies and every link is up the live graph is the graph: its
        // lambda_2 is the one computed at the start (on its own thread), not solved again.
        let whole = all_fly && !down.contains(&true) && sc.lambda2_job.is_some();
        let (comps, l2) = super::live::live_graph(&sc.graph, &down, &healthy, with_l2 && !whole);
        self.components_max = self.components_max.max(comps);
        if let Some(l) = l2 {
            self.lambda2.push(l);
        } else if with_l2 && whole {
            self.lambda2.push(super::live::LiveLambda2::Start);
        }
        self.samples += 1;
        Ok(())
    }

    fn finish(&mut self, sc: &Scenario, m: &mut Metrics, end: &[glam::DVec3]) {
        if !self.on {
            return;
        }
        let dt = 1.0 / sc.control_rate;
        m.failed_drones = self
            .faults
            .iter()
            .map(|&(i, step, mode)| super::metrics::FailureEvent {
                drone: i,
                time_s: step as f64 * dt,
                mode: mode.name().into(),
                final_position_m: end.get(i).map_or([f64::NAN; 3], |p| p.to_array()),
            })
            .collect();
        m.closest_to_failed_m = self.closest.is_finite().then_some(self.closest);
        let start = sc.lambda2();
        let l2: Vec<f64> = self
            .lambda2
            .drain(..)
            .filter_map(|l| l.wait(start))
            .collect();
        m.lambda2_min = l2.iter().copied().reduce(f64::min);
        m.components_max = Some(self.components_max);
        m.live_graph_samples = [self.samples, l2.len()];
    }
}

/// The collision distance of `sc`'s drones (the multirotor's size), m; None for vehicles
/// whose collisions are not modelled (the fixed-wing).
pub fn collision_size(sc: &Scenario) -> Option<f64> {
    match &sc.vehicle {
        super::VehicleSpec::Multirotor(m) => Some(m.envelope.size_m),
        super::VehicleSpec::FixedWing(_) => None,
    }
}

/// The collisions since the previous sample, at time `t` with positions `pos` (closest
/// pair `closest` m apart): both drones of each fall from the next step on, and the failure
/// monitor learns of them.
fn collide(
    sc: &Scenario,
    backend: &mut dyn Backend,
    c: &mut Collisions,
    live: &mut Live,
    t: f64,
    pos: &[glam::DVec3],
    closest: Option<f64>,
) -> Result<()> {
    let step = (t * sc.control_rate).round() as u64;
    for &(i, at, mode) in &live.faults {
        if at <= step && mode == FaultMode::Fall {
            c.fell(i);
        }
    }
    let before = if c.needs_before() {
        let p = backend.previous_sample_positions()?.ok_or_else(|| {
            crate::error::Error::Backend(format!(
                "the {} backend skipped a collision check but kept no positions of that sample",
                backend.name()
            ))
        })?;
        Some(p)
    } else {
        None
    };
    let hit = c.check_near(t, pos, closest, before);
    if !hit.is_empty() {
        backend.fail(&hit, FaultMode::Fall)?;
        live.on = true;
        live.faults
            .extend(hit.iter().map(|&i| (i, step, FaultMode::Fall)));
    }
    Ok(())
}

/// The failsafes' sample at `t` with positions `pos`: the drones they take down fail from
/// the next step on (like collisions), and the failure monitor learns of them.
fn act(
    sc: &Scenario,
    backend: &mut dyn Backend,
    m: &mut super::failsafe::Monitor,
    live: &mut Live,
    t: f64,
    pos: &[glam::DVec3],
) -> Result<()> {
    let step = (t * sc.control_rate).round() as u64;
    let healthy = live.healthy(step, pos.len());
    let hits = m.sample(t, pos, &sc.reference, |i| !healthy[i]);
    for mode in [FaultMode::Land, FaultMode::Fall] {
        let drones: Vec<usize> = hits.iter().filter(|h| h.1 == mode).map(|h| h.0).collect();
        if !drones.is_empty() {
            backend.fail(&drones, mode)?;
            live.on = true;
            live.faults.extend(drones.iter().map(|&i| (i, step, mode)));
        }
    }
    Ok(())
}

/// The closest pair a run has seen.
#[derive(Clone, Copy, Debug)]
struct Closest {
    /// Their distance, m.
    d: f64,
    /// The drones.
    pair: [usize; 2],
    /// When, s.
    t: f64,
}
