//! What the world is at one control instant, the same for every drone (the uniform wind,
//! the turbulence shifts, the common position error), and each drone's world state.

use super::position::CommonTrack;
use super::World;
use glam::DVec3;

/// The swarm-wide part of the world at one step (the GPU carries it in its `Frame`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WorldStep {
    /// Step index.
    pub step: u32,
    /// Mean wind plus gusts, m/s.
    pub wind: DVec3,
    /// Turbulence shifts of the u/v and w grids, m.
    pub shifts: [DVec3; 2],
    /// Common position error (offset included), m.
    pub common: DVec3,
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
}

impl World {
    /// The swarm-wide world at `step` (period `dt`); `track` follows the common error and
    /// must be asked for the steps in order.
    pub fn at_step(&self, track: &mut CommonTrack, step: u64, dt: f64) -> WorldStep {
        let t = step as f64 * dt;
        let step = step.min(u32::MAX as u64) as u32;
        WorldStep {
            step,
            wind: self.uniform_wind(t),
            shifts: self
                .turbulence
                .as_ref()
                .map_or([DVec3::ZERO; 2], |tb| tb.shifts(t)),
            common: self
                .position
                .as_ref()
                .map_or(DVec3::ZERO, |pe| track.at(pe, dt, self.seed, step)),
            sample_turbulence: self
                .turbulence
                .as_ref()
                .is_some_and(|tb| step % tb.every(dt) == 0),
        }
    }

    /// Drone `d`'s wind at its true position `p` (m, relative to the show origin) at `ws`:
    /// the uniform part now, the turbulence sampled anew or held.
    #[inline(always)]
    pub fn update_wind(&self, ws: &WorldStep, p: DVec3, d: &mut DroneWorld) {
        if let Some(t) = &self.turbulence {
            if ws.sample_turbulence {
                d.turb = t.at(p, &ws.shifts);
            }
        }
        d.wind = ws.wind + d.turb;
    }
}
