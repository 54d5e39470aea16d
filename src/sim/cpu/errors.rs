//! The `errors` pass: every drone's reference and tracking errors at one control instant.
//! Mirrors `shaders/errors.wgsl` (same names, same order).

use crate::control::DroneError;
use crate::model::Vehicle;
use crate::reference::{reference, Frame};
use glam::DVec3;

/// Fills `errs[k]` (and the prepared quantities `pres[k]` the control pass reuses) for the
/// drones `states[k]` whose formation offsets are `offsets[k]`.
#[inline(always)]
pub fn errors<V: Vehicle>(
    vehicle: &V,
    frame: &Frame,
    offsets: &[DVec3],
    states: &[V::State],
    errs: &mut [DroneError],
    pres: &mut [V::Pre],
) {
    for (((err, pre), s), o) in errs
        .iter_mut()
        .zip(pres.iter_mut())
        .zip(states)
        .zip(offsets)
    {
        let r = reference(frame, *o);
        let cr = vehicle.control_reference(&r);
        *pre = vehicle.prepare(s);
        let (h, hdot) = vehicle.control_point(s, pre);
        *err = DroneError {
            e: h - cr.h,
            edot: hdot - cr.hdot,
            eb: vehicle.body(s) - r.p,
            hddot_d: cr.hddot,
        };
    }
}
