//! Position error: what the controller sees is `p_hat = p + n_i + c`, `n_i` a first-order
//! Gauss-Markov process per drone and axis (sigma, tau) and `c` a part common to every drone
//! (an RTK base's drift: its own Gauss-Markov process plus a constant offset). The safety
//! report and the metrics always use the true positions.
//!
//! Discrete form at the control period dt: `n_k = a n_(k-1) + b xi_k`, `a = exp(-dt/tau)`,
//! `b = sigma sqrt(1 - a²)`, `n_0 = sigma xi_0` (stationary from the start), `xi` standard
//! normals from the counter-based hash of (seed, drone, step).
//!
//! # Events: corrections lost mid-show
//! A [`PositionEvent`] is a loss of the RTK corrections (the base station's link, about 1 Hz
//! of RTCM; Verge Aero's RTK documentation: fixed <= 2 cm, float 3 cm to 1.5 m, a plain 3D
//! fix about 3 m): from its start, for its duration, its member drones' estimates fall back
//! to the `fallback` preset. A receiver that loses its fix jumps to the fallback solution at
//! once, so at the event's first step a member's own error is drawn anew from the
//! fallback's stationary law (`sigma_e xi`), follows the fallback's recursion while the event
//! lasts, and is drawn anew from the base law when the fix returns. The fallback's common
//! part (most of a plain GNSS error is shared by nearby receivers) is a second common track,
//! started stationary at the event's start and added to the members' estimates only, so a
//! fleet of which some drones lost corrections is displaced against the rest. Members are
//! every drone, a fraction of them (drawn from the seed) or a list; events do not overlap
//! (at most [`MAX_EVENTS`]), and the member sets are a bit per event per drone.

use super::hash::{gauss3, STREAM_COMMON, STREAM_NOISE};
use glam::DVec3;

/// A position-error model (per axis, m and s).
#[derive(Clone, Debug, PartialEq)]
pub struct PositionError {
    /// Preset name (`rtk_fixed`, `rtk_float`, `gnss`) or `custom`.
    pub kind: String,
    /// Per-drone standard deviation per axis, m.
    pub sigma_m: f64,
    /// Its correlation time, s.
    pub tau_s: f64,
    /// Common part's standard deviation per axis, m.
    pub common_sigma_m: f64,
    /// Its correlation time, s.
    pub common_tau_s: f64,
    /// Constant common offset, m.
    pub offset_m: DVec3,
    /// Losses of corrections, in time order, not overlapping.
    pub events: Vec<PositionEvent>,
    /// Per drone, bit `e` set when it is a member of event `e` (empty without events).
    pub members: Vec<u32>,
}

/// Events a flight may hold (a bit each in [`PositionError::members`]).
pub const MAX_EVENTS: usize = 32;

/// A loss of corrections (see the module doc).
#[derive(Clone, Debug, PartialEq)]
pub struct PositionEvent {
    /// Start, s.
    pub start_s: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// What the members fall back to (`rtk_float` or `gnss`).
    pub fallback: Box<PositionError>,
    /// Which drones, as written (`all`, `30 %`, `12 drones`), for outputs.
    pub drones: String,
}

impl PositionEvent {
    /// Its first step and the first step after it, at period `dt`.
    pub fn steps(&self, dt: f64) -> (u32, u32) {
        let at = |t: f64| (t / dt).round().min(u32::MAX as f64) as u32;
        (at(self.start_s), at(self.start_s + self.duration_s))
    }
}

/// The events' swarm-wide part at one step (the GPU's `Frame.keys.zw`, `event`,
/// `event_common`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EventStep {
    /// Bit of the event under way (0: none).
    pub active: u32,
    /// Bit of the event that ended at this step (0: none): its members draw anew from the
    /// base law.
    pub ended: u32,
    /// Whether this is the active event's first step (members draw anew from `sigma`).
    pub start: bool,
    /// The fallback's recursion `(a, b)` at the control period.
    pub ab: (f64, f64),
    /// The fallback's per-drone standard deviation, m.
    pub sigma: f64,
    /// The fallback's common part now, m (added to the members' estimates).
    pub common: DVec3,
}

impl PositionError {
    /// The presets (our reading of typical receivers, DESIGN §9): RTK fixed 2 cm per drone
    /// (tau 5 s) + 1 cm common; RTK float 0.3 m (20 s) + 0.2 m common; plain GNSS 1.5 m
    /// (60 s) + 2.5 m common (about 3 m in all per axis; most of a GNSS error is shared by
    /// nearby receivers). Common parts drift with tau = 300 s.
    pub fn preset(kind: &str) -> Option<Self> {
        let (s, t, c) = match kind {
            "rtk_fixed" => (0.02, 5.0, 0.01),
            "rtk_float" => (0.3, 20.0, 0.2),
            "gnss" => (1.5, 60.0, 2.5),
            _ => return None,
        };
        Some(Self {
            kind: kind.into(),
            sigma_m: s,
            tau_s: t,
            common_sigma_m: c,
            common_tau_s: 300.0,
            offset_m: DVec3::ZERO,
            events: Vec::new(),
            members: Vec::new(),
        })
    }

    /// `kind = "custom"` before its keys: no error (σ 0), its correlation time 10 s, the
    /// common part's 300 s (as the presets'), no offset.
    pub fn custom() -> Self {
        Self {
            kind: "custom".into(),
            sigma_m: 0.0,
            tau_s: 10.0,
            common_sigma_m: 0.0,
            common_tau_s: 300.0,
            offset_m: DVec3::ZERO,
            events: Vec::new(),
            members: Vec::new(),
        }
    }

    /// `(a, b)` of the recursion at period `dt` for (sigma, tau).
    pub fn coeffs(sigma: f64, tau: f64, dt: f64) -> (f64, f64) {
        let a = (-dt / tau).exp();
        (a, sigma * (1.0 - a * a).sqrt())
    }

    /// Drone `drone`'s own error at `step` from the previous one (`prev` ignored at step 0
    /// and where an event starts or ends for it), `ab` the base recursion, `ev` the events'
    /// step; and whether it is a member of the event under way.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn next(
        &self,
        ab: (f64, f64),
        ev: &EventStep,
        prev: DVec3,
        seed: u32,
        drone: u32,
        step: u32,
    ) -> (DVec3, bool) {
        let xi = DVec3::from_array(gauss3(seed, drone, step, STREAM_NOISE));
        let bits = if ev.active | ev.ended != 0 {
            self.members[drone as usize]
        } else {
            0
        };
        let in_event = bits & ev.active != 0;
        let fix_back = bits & ev.ended != 0;
        let noise = if in_event {
            if ev.start {
                ev.sigma * xi
            } else {
                ev.ab.0 * prev + ev.ab.1 * xi
            }
        } else if step == 0 || fix_back {
            self.sigma_m * xi
        } else {
            ab.0 * prev + ab.1 * xi
        };
        (noise, in_event)
    }

    /// The events' swarm-wide part at `step` (period `dt`), `event_common` the fallback's
    /// common part (from [`CommonTrack`]).
    pub fn event_step(&self, dt: f64, step: u32, event_common: DVec3) -> EventStep {
        let mut out = EventStep::default();
        for (e, ev) in self.events.iter().enumerate() {
            let (first, end) = ev.steps(dt);
            if (first..end).contains(&step) {
                out.active = 1 << e;
                out.start = step == first;
                out.ab = Self::coeffs(ev.fallback.sigma_m, ev.fallback.tau_s, dt);
                out.sigma = ev.fallback.sigma_m;
                out.common = event_common;
            }
            if step == end && end > first {
                out.ended = 1 << e;
            }
        }
        out
    }

    /// The active event's common part at `step` from the previous one (drawn stationary at
    /// the event's first step; zero outside events).
    fn next_event_common(&self, dt: f64, prev: DVec3, seed: u32, step: u32) -> DVec3 {
        for (e, ev) in self.events.iter().enumerate() {
            let (first, end) = ev.steps(dt);
            if !(first..end).contains(&step) {
                continue;
            }
            let f = &ev.fallback;
            let stream = STREAM_COMMON + 1 + e as u32;
            let xi = DVec3::from_array(gauss3(seed, u32::MAX, step, stream));
            if step == first {
                return f.common_sigma_m * xi;
            }
            let (a, b) = Self::coeffs(f.common_sigma_m, f.common_tau_s, dt);
            return a * prev + b * xi;
        }
        DVec3::ZERO
    }

    /// The common part's Gauss-Markov state at `step` from the previous one.
    pub fn next_common(&self, dt: f64, prev: DVec3, seed: u32, step: u32) -> DVec3 {
        let xi = DVec3::from_array(gauss3(seed, u32::MAX, step, STREAM_COMMON));
        if step == 0 {
            return self.common_sigma_m * xi;
        }
        let (a, b) = Self::coeffs(self.common_sigma_m, self.common_tau_s, dt);
        a * prev + b * xi
    }
}

/// The common part followed step by step (both backends hold one; it is a pure function
/// of the step, computed in order).
#[derive(Clone, Debug, Default)]
pub struct CommonTrack {
    next_step: u32,
    state: DVec3,
    event: DVec3,
}

impl CommonTrack {
    /// The common error (offset included) at `step`, and the active event's common part;
    /// steps must be asked in order.
    pub fn at(&mut self, pe: &PositionError, dt: f64, seed: u32, step: u32) -> (DVec3, DVec3) {
        while self.next_step <= step {
            self.state = pe.next_common(dt, self.state, seed, self.next_step);
            if !pe.events.is_empty() {
                self.event = pe.next_event_common(dt, self.event, seed, self.next_step);
            }
            self.next_step += 1;
        }
        (pe.offset_m + self.state, self.event)
    }
}
