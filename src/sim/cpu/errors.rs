//! The `errors` pass: every drone's wind and position estimate, its reference and its
//! tracking errors at one control instant. Mirrors `shaders/errors.wgsl` (same names, same
//! order).

use crate::control::cbf::{to_kept, Sensed};
use crate::control::DroneError;
use crate::model::Vehicle;
use crate::reference::{reference, rounding, Frame, Reference};
use crate::world::step::{DroneWorld, WorldStep};
use crate::world::World;
use glam::DVec3;

/// The world of one step as the `errors` pass reads it.
pub struct ErrorsWorld<'a> {
    /// The world.
    pub world: &'a World,
    /// Its swarm-wide part now.
    pub ws: WorldStep,
    /// Show origin (turbulence is sampled relative to it, as on the GPU), m.
    pub origin: DVec3,
    /// The ground's height relative to the origin, m (the wind profile's zero).
    pub ground_z: f64,
    /// The position error's recursion coefficients `(a, b)` at the control period.
    pub noise_ab: (f64, f64),
    /// The safety filter's vertical scale (`CbfParams::z_scale`; 1 without a filter): what
    /// it senses is in its coordinates.
    pub sense_z_scale: f64,
}

/// Fills `errs[k]` (and the prepared quantities `pres[k]` the control pass reuses, and the
/// drone's wind and position error in `dw[k]`, and what the safety filter senses in
/// `sense[k]` when it is on: `sense` is empty otherwise) for the drones `first + k` whose
/// states are `states[k]`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn errors<V: Vehicle>(
    vehicle: &V,
    frame: &Frame,
    refs: &Reference,
    wd: &ErrorsWorld,
    first: usize,
    states: &[V::State],
    errs: &mut [DroneError],
    pres: &mut [V::Pre],
    dw: &mut [DroneWorld],
    sense: &mut [Sensed],
) {
    let w = wd.world;
    for (k, (((err, pre), s), d)) in errs
        .iter_mut()
        .zip(pres.iter_mut())
        .zip(states)
        .zip(dw.iter_mut())
        .enumerate()
    {
        let i = first + k;
        let (o, dd) = refs.offset_pair(frame, i);
        let b = &frame.blend[refs.level(frame, i)];
        let r = reference(frame, o, dd, b);
        let cr = vehicle.control_reference(&r);
        *pre = vehicle.prepare(s);
        let p = vehicle.body(s);
        // The wind at the true position, held over the period.
        w.update_wind(&wd.ws, p - wd.origin, wd.ground_z, d);
        // The estimate the controller sees: its own error plus the common part.
        let mut est = DVec3::ZERO;
        let mut own = DVec3::ZERO;
        if let Some(pe) = &w.position {
            let ev = &wd.ws.event;
            let (noise, member) = pe.next(wd.noise_ab, ev, d.noise, w.seed, i as u32, wd.ws.step);
            d.noise = noise;
            own = if member { noise + ev.common } else { noise };
            est = own + wd.ws.common;
        }
        // What the safety filter broadcasts: the position estimate (the common part cancels
        // in differences; an event's does not, it moves its members alone) and the velocity.
        if let Some(out) = sense.get_mut(k) {
            let zs = wd.sense_z_scale;
            *out = Sensed {
                p: to_kept(p + own, zs),
                v: to_kept(vehicle.velocity(s, pre, d.wind), zs),
            };
        }
        let (h, mut hdot) = vehicle.control_point(s, pre);
        if V::WIND_IN_VELOCITY {
            hdot += d.wind;
        }
        let (ref_h, ref_hdot) = rounding(frame, o, dd, b, &r);
        *err = DroneError {
            e: h + est - cr.h,
            edot: hdot - cr.hdot,
            eb: p - r.p,
            hddot_d: cr.hddot,
            round_h: h.length() + ref_h,
            round_hdot: hdot.length() + ref_hdot,
        };
    }
}
