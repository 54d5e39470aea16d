//! The CPU reference backend (f64). Plain loops over drones in fixed chunks; the parallel
//! path runs the same chunks on rayon's pool and combines their reductions in chunk order,
//! so it is bit-identical to the serial path.

mod control;
mod errors;

pub use control::{control, ControlParams};
pub use errors::errors;

use super::{Backend, StepPartial, StepRecord, Swarm};
use crate::control::DroneError;
use crate::error::{Error, Result};
use crate::model::Vehicle;
use glam::DVec3;
use rayon::prelude::*;

/// Drones per work item. Fixed (not derived from the thread count) so reductions are the
/// same whatever the parallelism.
pub const CHUNK: usize = 512;

/// CPU backend over vehicle model `V`.
pub struct CpuBackend<V: Vehicle> {
    swarm: Swarm<V>,
    states: Vec<V::State>,
    errs: Vec<DroneError>,
    pres: Vec<V::Pre>,
    step: u64,
    parallel: bool,
    h_prev: f64,
}

impl<V: Vehicle> CpuBackend<V> {
    /// A backend at t = 0 with the swarm's initial states; `parallel` uses every core.
    pub fn new(swarm: Swarm<V>, parallel: bool) -> Self {
        let states = swarm.initial_states();
        let n = states.len();
        let pres = states.iter().map(|s| swarm.vehicle.prepare(s)).collect();
        Self {
            swarm,
            states,
            errs: vec![DroneError::default(); n],
            pres,
            step: 0,
            parallel,
            h_prev: 0.0,
        }
    }

    /// The current states (for tests and the renderer's upload).
    pub fn states(&self) -> &[V::State] {
        &self.states
    }

    /// Replaces the states (tests start both backends from the same random states).
    pub fn set_states(&mut self, states: Vec<V::State>) {
        assert_eq!(states.len(), self.states.len());
        self.states = states;
    }

    /// Simulation time, s.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.swarm.dt
    }

    /// One control step: the `errors` pass, then the `control` pass, then the reductions.
    fn one_step(&mut self) -> Result<StepRecord> {
        let sw = &self.swarm;
        let t = self.time();
        let frame = sw.reference.frame(t);
        let offsets = &sw.reference.offsets;
        if self.parallel {
            self.errs
                .par_chunks_mut(CHUNK)
                .zip(self.pres.par_chunks_mut(CHUNK))
                .zip(self.states.par_chunks(CHUNK))
                .zip(offsets.par_chunks(CHUNK))
                .for_each(|(((e, p), s), o)| errors(&sw.vehicle, &frame, o, s, e, p));
        } else {
            for (((e, p), s), o) in self
                .errs
                .chunks_mut(CHUNK)
                .zip(self.pres.chunks_mut(CHUNK))
                .zip(self.states.chunks(CHUNK))
                .zip(offsets.chunks(CHUNK))
            {
                errors(&sw.vehicle, &frame, o, s, e, p);
            }
        }
        let params = ControlParams {
            vehicle: &sw.vehicle,
            law: sw.law,
            gains: &sw.gains,
            graph: &sw.graph,
            errs: &self.errs,
            pres: &self.pres,
            dt: sw.dt,
            eps: f64::EPSILON / 2.0,
            judged: self.step > 0,
        };
        let parts: Vec<StepPartial> = if self.parallel {
            self.states
                .par_chunks_mut(CHUNK)
                .enumerate()
                .map(|(c, s)| control(&params, c * CHUNK, s))
                .collect()
        } else {
            self.states
                .chunks_mut(CHUNK)
                .enumerate()
                .map(|(c, s)| control(&params, c * CHUNK, s))
                .collect()
        };
        let total = parts
            .iter()
            .fold(StepPartial::default(), |a, b| a.combine(b));
        if let Some(drone) = total.nonfinite {
            return Err(Error::NonFinite {
                drone,
                time_s: t + sw.dt,
            });
        }
        let rec = total.record(
            t,
            sw.dt,
            self.states.len(),
            self.h_prev,
            self.step > 0,
            f64::EPSILON / 2.0,
        );
        self.h_prev = rec.h_d;
        self.step += 1;
        Ok(rec)
    }
}

impl<V: Vehicle> Backend for CpuBackend<V> {
    fn name(&self) -> String {
        if self.parallel {
            "cpu".into()
        } else {
            "cpu-serial".into()
        }
    }

    fn advance(&mut self, steps: usize, out: &mut Vec<StepRecord>) -> Result<()> {
        for _ in 0..steps {
            out.push(self.one_step()?);
        }
        Ok(())
    }

    fn positions(&mut self) -> Result<Vec<DVec3>> {
        Ok(self
            .states
            .iter()
            .map(|s| self.swarm.vehicle.body(s))
            .collect())
    }

    fn time(&self) -> f64 {
        CpuBackend::time(self)
    }
}
