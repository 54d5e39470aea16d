//! What the world is at one control instant, the same for every drone (the uniform wind,
//! the turbulence shifts, the common position error), and each drone's world state.

use super::position::{CommonTrack, EventStep};
use super::World;
use glam::DVec3;

/// The swarm-wide part of the world at one step (the GPU carries it in its `Frame`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WorldStep {
    /// Step index.
    pub step: u32,
    /// Mean wind plus gusts, m/s.
    pub wind: DVec3,
    /// The frozen turbulence field's shift, m (see [`super::wind::Turbulence::shift`]).
    pub shift: DVec3,
    /// Common position error (offset included), m.
    pub common: DVec3,
    /// The position-error events at this step.
    pub event: EventStep,
    /// Whether the turbulence is sampled anew at this step (every
    /// [`super::wind::Turbulence::every`] steps; held in between).
    pub sample_turbulence: bool,
}

/// Each drone's world state (CPU; the GPU's `WorldState` holds the same).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DroneWorld {
    /// Wind at the drone, held over the period, m/s.
    pub wind: DVec3,
    /// Its turbulent part, held between turbulence samples, m/s.
    pub turb: DVec3,
    /// Its own position error, m.
    pub noise: DVec3,
    /// Integral action's state (see [`crate::control::integral`]).
    pub integ: crate::control::integral::Integrator,
    /// Energy drawn from the battery so far, J (`model/energy.rs`; 0 without a model).
    pub energy_j: f64,
}

impl World {
    /// The swarm-wide world at `step` (period `dt`); `track` follows the common error and
    /// must be asked for the steps in order.
    pub fn at_step(&self, track: &mut CommonTrack, step: u64, dt: f64) -> WorldStep {
        let t = step as f64 * dt;
        let step = step.min(u32::MAX as u64) as u32;
        let (common, event) = self.position.as_ref().map_or_else(Default::default, |pe| {
            let (c, e) = track.at(pe, dt, self.seed, step);
            (c, pe.event_step(dt, step, e))
        });
        WorldStep {
            step,
            wind: self.uniform_wind(t),
            shift: self
                .turbulence
                .as_ref()
                .map_or(DVec3::ZERO, |tb| tb.shift(t)),
            common,
            event,
            sample_turbulence: self
                .turbulence
                .as_ref()
                .is_some_and(|tb| step % tb.every(dt) == 0),
        }
    }

    /// Drone `d`'s wind at its true position `p` (m, relative to the show origin) at `ws`,
    /// `ground_z` the ground's height in the same frame: the uniform part now (its mean
    /// scaled by the profile at the drone's height), the turbulence sampled anew or held.
    #[inline(always)]
    pub fn update_wind(&self, ws: &WorldStep, p: DVec3, ground_z: f64, d: &mut DroneWorld) {
        if let Some(t) = &self.turbulence {
            if ws.sample_turbulence {
                d.turb = t.at(p, ws.shift);
            }
        }
        d.wind = ws.wind + d.turb;
        if let Some(pr) = &self.profile {
            d.wind += (pr.factor(p.z - ground_z) - 1.0) * self.mean;
        }
    }
}
