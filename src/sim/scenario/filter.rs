//! The `[safety]` section of scenarios and shows: the in-flight CBF filter
//! (`src/control/cbf.rs`) and its distances, checked with file, line and key.

use crate::config::Check;
use crate::control::cbf::CbfParams;
use crate::error::Result;
use serde::{Deserialize, Serialize};

/// `[safety]` as written.
#[derive(Deserialize, Default, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct FileSafety {
    filter: Option<String>,
    sensing_radius_m: Option<f64>,
    margin_m: Option<f64>,
    gamma_per_s: Option<f64>,
    position_sigmas: Option<f64>,
    min_distance_m: Option<f64>,
}

/// `[safety]`, checked: the CBF filter's keys. Its distance and braking also need the
/// flight's minimum distance, vehicle and position error (`filter`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Safety {
    /// `filter`: `"cbf"` (the filter on) or `"none"`; on by default in a show, off in a
    /// scenario.
    pub filter: &'static str,
    /// `sensing_radius_m`: neighbours considered, m (> the safety distance; default 12).
    pub sensing_radius_m: f64,
    /// `margin_m`: added to the minimum distance, m (≥ 0; default 0.5).
    pub margin_m: f64,
    /// `position_sigmas`: and this many σ of two drones' position-error difference (≥ 0;
    /// default [`POSITION_SIGMAS`]).
    pub position_sigmas: f64,
    /// `gamma_per_s`: class-K gain of the barrier condition, 1/s (> 0; default 3).
    pub gamma_per_s: f64,
    /// `min_distance_m`: the distance the filter keeps, m (scenarios only, default 3;
    /// refused in a show, whose filter keeps `limits.min_distance_m`).
    pub min_distance_m: f64,
}

impl Safety {
    /// The defaults of every key, in one place (`on`: the filter's, a show's `cbf`, a
    /// scenario's `none`).
    pub const fn defaults(on: bool) -> Safety {
        Safety {
            filter: if on { "cbf" } else { "none" },
            sensing_radius_m: 12.0,
            margin_m: 0.5,
            position_sigmas: POSITION_SIGMAS,
            gamma_per_s: 3.0,
            min_distance_m: 3.0,
        }
    }

    /// Parses and checks `[safety]` (`show`: a show's, whose filter is on by default and
    /// which may not set `min_distance_m`).
    pub(crate) fn parse(ck: &Check, file: &Option<FileSafety>, show: bool) -> Result<Safety> {
        let d = Safety::defaults(show);
        let none = FileSafety::default();
        let s = file.as_ref().unwrap_or(&none);
        if show && s.min_distance_m.is_some() {
            return Err(ck.fail(
                "safety.min_distance_m",
                "is for scenarios: a show's filter keeps limits.min_distance_m",
            ));
        }
        let filter = ck.kind(
            "safety.filter",
            s.filter.as_deref().unwrap_or(d.filter),
            &["none", "cbf"],
        )?;
        Ok(Safety {
            filter: if filter == "cbf" { "cbf" } else { "none" },
            margin_m: ck.non_negative("safety.margin_m", s.margin_m, d.margin_m)?,
            sensing_radius_m: ck.positive(
                "safety.sensing_radius_m",
                s.sensing_radius_m,
                d.sensing_radius_m,
            )?,
            gamma_per_s: ck.positive("safety.gamma_per_s", s.gamma_per_s, d.gamma_per_s)?,
            position_sigmas: ck.non_negative(
                "safety.position_sigmas",
                s.position_sigmas,
                d.position_sigmas,
            )?,
            min_distance_m: ck.positive(
                "safety.min_distance_m",
                s.min_distance_m,
                d.min_distance_m,
            )?,
        })
    }
}

/// What the filter must know of the flight.
pub struct FilterFacts {
    /// The minimum distance it keeps, m.
    pub min_distance_m: f64,
    /// The vehicle's acceleration limit, m/s² (None: the vehicle cannot be filtered).
    pub a_max: Option<f64>,
    /// Per-drone position error's standard deviation per axis, m (0 without one).
    pub position_sigma_m: f64,
    /// The vertical minimum, m (`limits.min_vertical_m`; None: the sphere).
    pub min_vertical_m: Option<f64>,
}

/// Default standard deviations of the difference of two drones' position errors along their
/// line (`√2 σ`) that the safety distance adds (`safety.position_sigmas`): 3, so a pair the
/// filter holds at `D_s` by their estimates is at the minimum distance or more in truth
/// but for 0.13 % of the time. Measured on the windy demo (RTK float, σ = 0.3 m): with 1,
/// `D_s` = 3.92 m and the flight came within 2.52 m; with 2, 2.83 m; with 3 (4.77 m), it
/// stays above 3 m, at the cost of formation error where the show's spacing is below `D_s`.
pub const POSITION_SIGMAS: f64 = 3.0;

/// A warning when the formation's own closest pair (`spacing_m`, from `what`) is inside
/// the filter's safety distance: the filter then holds drones off their places (it forbids
/// them to approach inside `D_s`).
pub fn spacing_warning(
    f: &Option<CbfParams>,
    spacing_m: Option<f64>,
    what: &str,
) -> Option<String> {
    let (k, d) = (f.as_ref()?, spacing_m?);
    (d < k.d_s).then(|| {
        format!(
            "{what} has drones {d:.2} m apart, inside the safety filter's distance D_s = {:.2} m: the filter will hold them off their places (space the formation wider, lower safety.margin_m or safety.position_sigmas, or set safety.filter = \"none\")",
            k.d_s
        )
    })
}

/// Headroom a show's filter keeps below its closest formation's spacing, m.
pub const SPACING_HEADROOM_M: f64 = 0.05;

/// The least a fitted `D_s` keeps above the minimum distance, m: the filter's
/// discrete-time hold dips about 1 mm below `D_s` (measured on a 400-drone show), and a
/// centimetre keeps the flight at the minimum while fighting the plan by no more.
pub const FILTER_FLOOR_M: f64 = 0.01;

/// A show's filter fitted to its formations (when `D_s` adds only the margin, no
/// position-error allowance): a safety distance above the closest
/// formation's spacing would fight every arrival there (measured on a 400-drone show, a
/// 3.09 m disc under D_s = 3.5 m: the filter braked the whole crowd's arrival, the law then
/// rushed it in, and two drones came to 0.145 m, against 3.000 m without the filter). `D_s`
/// drops to that spacing less [`SPACING_HEADROOM_M`], never below the minimum distance;
/// the message says so.
pub fn fit_to_spacing(
    f: &mut Option<CbfParams>,
    spacing_m: f64,
    min_distance_m: f64,
    what: &str,
) -> Option<String> {
    let k = f.as_mut()?;
    if spacing_m >= k.d_s {
        return None;
    }
    let was = k.d_s;
    k.d_s = (spacing_m - SPACING_HEADROOM_M).max(min_distance_m + FILTER_FLOOR_M);
    Some(format!(
        "{what} has drones {spacing_m:.2} m apart, inside the safety filter's distance D_s = {was:.2} m: the filter keeps D_s = {:.2} m in this show, so its margin over the {min_distance_m} m minimum shrinks to {:.2} m (space the formation wider to keep it)",
        k.d_s,
        k.d_s - min_distance_m
    ))
}

/// The position-error allowance `k √2 σ` (m) that the filter adds to its distance and the
/// planner to its minimum distance: two drones' estimates may err by `√2 σ` along their
/// line, and `k` of those standard deviations are kept.
pub fn position_allowance(sigmas: f64, sigma_m: f64) -> f64 {
    sigmas * 2f64.sqrt() * sigma_m
}

/// The filter of `file` (None when off): `D_s = min distance + margin + k √2 σ`, the
/// braking acceleration the vehicle's acceleration limit. With a vertical minimum the filter
/// keeps the ellipsoid: it works where z is scaled by `s = min_distance / min_vertical`, and
/// brakes by `a_max · min(s, 1)` there, so that no command it returns asks more than `a_max`
/// in any direction (along z a scaled acceleration `a` is `a / s` in truth).
pub(crate) fn filter(ck: &Check, s: &Safety, f: &FilterFacts) -> Result<Option<CbfParams>> {
    if s.filter == "none" {
        return Ok(None);
    }
    let Some(a_max) = f.a_max else {
        return Err(ck.fail(
            "safety.filter",
            "= \"cbf\" needs vehicle.kind = \"multirotor\" (a fixed-wing cannot brake to a stop); use \"none\"",
        ));
    };
    let (margin, radius) = (s.margin_m, s.sensing_radius_m);
    let d_s = f.min_distance_m + margin + position_allowance(s.position_sigmas, f.position_sigma_m);
    if radius <= d_s {
        return Err(ck.fail(
            "safety.sensing_radius_m",
            format!(
                "= {radius}: must exceed the safety distance {d_s:.2} m (minimum distance {} + margin {margin} + position error allowance {:.2})",
                f.min_distance_m,
                d_s - f.min_distance_m - margin
            ),
        ));
    }
    let z_scale = f.min_vertical_m.map_or(1.0, |v| f.min_distance_m / v);
    Ok(Some(CbfParams {
        d_s,
        radius,
        a_s: a_max * z_scale.min(1.0),
        gamma: s.gamma_per_s,
        z_scale,
    }))
}
