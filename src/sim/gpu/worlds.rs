//! Many worlds of one plan flown as one GPU swarm: `K` seeds of a show are `K n` drones in
//! one dispatch chain per step, where a single small flight would leave the device idle
//! between dispatches. Each world keeps its slots (`shaders/common.wgsl` `world_of`), its
//! seed's draws, wind field, position error and faults, its own grid slots and records, and
//! flies as the single flight of its seed.
//!
//! The host side of each world is the ordinary run loop (`sim/run.rs`: failsafes,
//! collisions, the failure monitor), one thread per world, each on a [`WorldView`]. The
//! views meet at the steps and the samples: the last world to ask advances (or reads) every
//! world at once, and the others wait for it. Between those meetings a world reads its
//! own positions and links and fails its own drones; no world steps meanwhile, because
//! a step waits for every world still flying. A world that stops (its run ended, or failed)
//! leaves the meetings; the others go on without it.

use super::{GpuBackend, GpuParams, GpuVehicle};
use crate::error::{Error, Result};
use crate::sim::{Backend, Kinematics, Sample, StepRecord, Swarm};
use crate::world::faults::FaultMode;
use glam::DVec3;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};

/// Refuses worlds that differ in more than their seed: the vehicle, law, gains, graph,
/// references, period, ground, filter and the world's switches must be world 0's
/// (`params` are world 0's parameters, `origin` the positions' origin), but for whether
/// drones fail (one seed's random failures may fall within the flight, another's not).
/// Returns the world's bits for all: the failures compiled in where any world has them
/// (a drone that never fails steps the same either way).
pub(super) fn same_plan<V: GpuVehicle>(
    swarms: &[Swarm<V>],
    params: &GpuParams,
    origin: DVec3,
) -> Result<u32> {
    let fail = super::world_bits::FAILURES;
    let mut bits = params.world;
    let a = &swarms[0];
    let shape = |sw: &Swarm<V>| {
        let w = &sw.world;
        (
            w.turbulence.as_ref().map(|t| t.modes.len()),
            w.position.as_ref().map(|p| p.members.len()),
            w.mean,
        )
    };
    for (k, b) in swarms.iter().enumerate().skip(1) {
        let mut p = *params;
        b.vehicle.params(&mut p);
        super::world_params(&mut p, b, origin);
        (p.grid_mask, p.seed) = (params.grid_mask, params.seed);
        bits |= p.world & fail;
        p.world = (p.world & !fail) | (params.world & fail);
        let same = b.len() == a.len()
            && b.law == a.law
            && b.gains == a.gains
            && b.dt == a.dt
            && b.ground_z == a.ground_z
            && b.filter == a.filter
            && bytemuck::bytes_of(&p) == bytemuck::bytes_of(params)
            && shape(b) == shape(a)
            && b.graph == a.graph
            && b.reference == a.reference;
        if !same {
            return Err(Error::Backend(format!(
                "world {k} is not world 0's plan: worlds flown as one swarm may differ only in their seed"
            )));
        }
    }
    Ok(bits)
}

/// One backend per world of `be`, each for its own thread.
pub fn views<V: GpuVehicle + Send + 'static>(be: GpuBackend<V>) -> Vec<WorldView<V>> {
    let k = be.worlds();
    let (n, dt) = (be.swarm.len(), be.swarm.dt);
    let vehicle = be.swarm.vehicle.clone();
    let adapter = be.adapter();
    let hub = Arc::new(Hub {
        room: Mutex::new(Room {
            be,
            flying: vec![true; k],
            asked: vec![None; k],
            answers: (0..k).map(|_| None).collect(),
            round: 0,
        }),
        woken: Condvar::new(),
    });
    (0..k)
        .map(|w| WorldView {
            hub: hub.clone(),
            w,
            n,
            dt,
            step: 0,
            vehicle: vehicle.clone(),
            adapter: adapter.clone(),
            sampled: None,
            last_closest: None,
        })
        .collect()
}

/// What a world asks of all at a meeting.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Ask {
    /// This many control steps.
    Advance(usize),
    /// The state read back (with the winds, for kinematics).
    Read(bool),
}

/// Every world's states (and winds) read back at one instant, `n` a world.
struct Read<S> {
    states: Vec<S>,
    winds: Vec<DVec3>,
}

/// What a meeting gave one world.
enum Answer<S> {
    Records(Result<Vec<StepRecord>>),
    Read(Result<Arc<Read<S>>>),
}

struct Room<V: GpuVehicle> {
    be: GpuBackend<V>,
    /// The worlds whose views still fly.
    flying: Vec<bool>,
    /// What each world asks at the meeting under way.
    asked: Vec<Option<Ask>>,
    /// What the last meeting gave each world, until it takes it.
    answers: Vec<Option<Answer<V::State>>>,
    /// Meetings held.
    round: u64,
}

struct Hub<V: GpuVehicle> {
    room: Mutex<Room<V>>,
    woken: Condvar,
}

impl<V: GpuVehicle> Hub<V> {
    fn lock(&self) -> MutexGuard<'_, Room<V>> {
        self.room.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl<V: GpuVehicle> Room<V> {
    /// Holds the meeting when every world still flying has asked; whether it did.
    fn settle(&mut self) -> bool {
        let flying: Vec<usize> = (0..self.flying.len()).filter(|&w| self.flying[w]).collect();
        let Some(&first) = flying.first() else {
            return false;
        };
        if flying.iter().any(|&w| self.asked[w].is_none()) {
            return false;
        }
        let ask = self.asked[first].expect("every flying world asked");
        if let Some(&w) = flying.iter().find(|&&w| self.asked[w] != Some(ask)) {
            let msg = format!(
                "the worlds of one swarm fell out of step: world {first} asked {ask:?}, world {w} {:?}",
                self.asked[w]
            );
            for &w in &flying {
                self.answers[w] = Some(match ask {
                    Ask::Advance(_) => Answer::Records(Err(Error::Backend(msg.clone()))),
                    Ask::Read(_) => Answer::Read(Err(Error::Backend(msg.clone()))),
                });
            }
        } else {
            match ask {
                Ask::Advance(steps) => match self.be.advance_worlds(steps) {
                    Ok(all) => {
                        for (w, r) in all.into_iter().enumerate() {
                            if self.flying[w] {
                                self.answers[w] = Some(Answer::Records(r));
                            }
                        }
                    }
                    Err(e) => {
                        let msg = e.to_string();
                        for &w in &flying {
                            let e = Error::Backend(msg.clone());
                            self.answers[w] = Some(Answer::Records(Err(e)));
                        }
                    }
                },
                Ask::Read(kinematics) => {
                    let read = self.read(kinematics).map(Arc::new);
                    for &w in &flying {
                        self.answers[w] = Some(Answer::Read(match &read {
                            Ok(r) => Ok(r.clone()),
                            Err(e) => Err(Error::Backend(e.to_string())),
                        }));
                    }
                }
            }
        }
        self.asked.iter_mut().for_each(|a| *a = None);
        self.round += 1;
        true
    }

    /// Every world's states, and with `kinematics` their winds, read back once.
    fn read(&mut self, kinematics: bool) -> Result<Read<V::State>> {
        let k = self.be.worlds();
        let origin = self.be.origin;
        let g = self.be.gpu_states(0, k)?;
        let states = g.iter().map(|s| V::from_gpu(s, origin)).collect();
        let winds = if kinematics {
            self.be.gpu_winds(k)?
        } else {
            Vec::new()
        };
        Ok(Read { states, winds })
    }
}

/// One world of a swarm of worlds: a [`Backend`] for its own thread's run loop.
pub struct WorldView<V: GpuVehicle> {
    hub: Arc<Hub<V>>,
    /// Which world.
    w: usize,
    /// Drones per world.
    n: usize,
    /// Control period, s.
    dt: f64,
    /// Steps flown.
    step: u64,
    vehicle: V,
    adapter: String,
    /// The body positions the last sample read and its step.
    sampled: Option<(u64, Vec<DVec3>)>,
    /// The closest pair at the last sample (the next search's first guess).
    last_closest: Option<[usize; 2]>,
}

impl<V: GpuVehicle> WorldView<V> {
    /// Asks `ask` of every world: waits until all still flying have asked.
    fn ask(&self, ask: Ask) -> Answer<V::State> {
        let mut room = self.hub.lock();
        room.asked[self.w] = Some(ask);
        let round = room.round;
        if room.settle() {
            self.hub.woken.notify_all();
        } else {
            while room.round == round {
                room = self.hub.woken.wait(room).unwrap_or_else(|e| e.into_inner());
            }
        }
        room.answers[self.w]
            .take()
            .expect("a meeting answers every world that asked")
    }

    /// The drones of this world in `read` (all worlds' slots).
    fn mine<'a, T>(&self, all: &'a [T]) -> &'a [T] {
        &all[self.w * self.n..(self.w + 1) * self.n]
    }
}

impl<V: GpuVehicle> Drop for WorldView<V> {
    fn drop(&mut self) {
        let mut room = self.hub.lock();
        room.flying[self.w] = false;
        room.asked[self.w] = None;
        if room.settle() {
            self.hub.woken.notify_all();
        }
    }
}

impl<V: GpuVehicle> Backend for WorldView<V> {
    fn name(&self) -> String {
        "gpu".into()
    }

    fn advance(&mut self, steps: usize, out: &mut Vec<StepRecord>) -> Result<()> {
        let Answer::Records(r) = self.ask(Ask::Advance(steps)) else {
            unreachable!("an advance is answered with records")
        };
        self.step += steps as u64;
        out.extend(r?);
        Ok(())
    }

    fn positions(&mut self) -> Result<Vec<DVec3>> {
        if let Some(pos) = super::sampled_at(&self.sampled, self.step) {
            return Ok(pos);
        }
        let mut room = self.hub.lock();
        let origin = room.be.origin;
        let g = room.be.gpu_states(self.w, 1)?;
        Ok(g.iter()
            .map(|s| self.vehicle.body(&V::from_gpu(s, origin)))
            .collect())
    }

    fn time(&self) -> f64 {
        self.step as f64 * self.dt
    }

    fn sample(&mut self, kinematics: bool) -> Result<Sample> {
        let Answer::Read(r) = self.ask(Ask::Read(kinematics)) else {
            unreachable!("a read is answered with states")
        };
        let r = r?;
        let states = self.mine(&r.states);
        let k = if kinematics {
            crate::sim::kinematics_of(&self.vehicle, states, self.mine(&r.winds))
        } else {
            Kinematics {
                pos: states.iter().map(|s| self.vehicle.body(s)).collect(),
                ..Default::default()
            }
        };
        let failed: Vec<bool> = {
            let room = self.hub.lock();
            (0..self.n).map(|i| room.be.failed_in(self.w, i)).collect()
        };
        let s = Sample::of_kinematics(self.time(), &k, |i| !failed[i], self.last_closest);
        self.last_closest = s.closest.map(|(_, i, j)| [i, j]);
        self.sampled = Some((self.step, k.pos));
        Ok(s)
    }

    fn fail(&mut self, drones: &[usize], mode: FaultMode) -> Result<()> {
        self.hub.lock().be.fail_world(self.w, drones, mode)
    }

    fn links_down(&mut self) -> Result<Option<Vec<bool>>> {
        self.hub.lock().be.links_down_world(self.w)
    }

    fn energies(&mut self) -> Result<Option<Vec<f64>>> {
        self.hub.lock().be.energies_world(self.w)
    }

    fn adapter(&self) -> Option<String> {
        Some(self.adapter.clone())
    }
}
