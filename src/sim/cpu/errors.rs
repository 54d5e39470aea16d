//! The `errors` pass: every drone's reference and tracking errors at one control instant.
//! Mirrors `shaders/errors.wgsl` (same names, same order).

use crate::control::DroneError;
use crate::model::Vehicle;
use crate::reference::{reference, Frame, Reference};

/// Fills `errs[k]` (and the prepared quantities `pres[k]` the control pass reuses) for the
/// drones `first + k` whose states are `states[k]`.
#[inline(always)]
pub fn errors<V: Vehicle>(
    vehicle: &V,
    frame: &Frame,
    refs: &Reference,
    first: usize,
    states: &[V::State],
    errs: &mut [DroneError],
    pres: &mut [V::Pre],
) {
    for (k, ((err, pre), s)) in errs.iter_mut().zip(pres.iter_mut()).zip(states).enumerate() {
        let (o, d) = refs.offset_pair(frame, first + k);
        let r = reference(frame, o, d);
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
