//! Vehicle models. Each exposes a *control point* that the formation law treats as a double
//! integrator, and an *input map* that turns a desired control-point acceleration `u` into
//! the vehicle's own commands (DESIGN §1).

pub mod energy;
pub mod fixed_wing;
mod groups;
pub mod lanes;
pub mod multirotor;

pub use fixed_wing::{FixedWing, FixedWingState};
pub use multirotor::{AutopilotGains, Envelope, Multirotor, MultirotorState};

use crate::reference::RefState;
use glam::DVec3;

/// A control-point reference: position, velocity and acceleration of the point the
/// controller steers (the hand point for fixed-wings, the body for multirotors).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlRef {
    /// Desired control-point position, m.
    pub h: DVec3,
    /// Its velocity, m/s.
    pub hdot: DVec3,
    /// Its acceleration, m/s² (the law's feed-forward).
    pub hddot: DVec3,
}

/// Random initial deviation of a drone from its reference.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InitialDeviation {
    /// Position offset, m.
    pub position: DVec3,
    /// Heading offset (fixed-wing), rad.
    pub heading: f64,
    /// Speed offset (fixed-wing), m/s.
    pub speed: f64,
}

/// What one input map did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Command {
    /// A limit clipped the command: the closed loop is not the designed one this period.
    pub saturated: bool,
    /// Change of the smoothness command since the last period (fixed-wing: `Vc[k] - Vc[k-1]`,
    /// m/s; multirotor: `|vc[k] - vc[k-1]|`, m/s). Divided by the period it is "Vc-dot".
    pub change: f64,
}

/// What an input map knows besides the state and the command.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InputCtx {
    /// The position estimate's error `p_hat - p` (own and common), m.
    pub position_error: DVec3,
    /// The wind at the drone, m/s (the multirotor's measured acceleration includes its drag).
    pub wind: DVec3,
    /// Whether the vehicle's integrators hold this period (the safety filter changed the
    /// command, or the drone rests on the ground).
    pub hold: bool,
    /// Control period, s.
    pub dt: f64,
}

/// A vehicle model: dynamics, control point and input map.
pub trait Vehicle: Send + Sync {
    /// Per-drone state, including the held commands of the zero-order hold.
    type State: Copy + Send + Sync + std::fmt::Debug;
    /// Per-step quantities of a state that several methods need (the fixed-wing's
    /// `sin psi`, `cos psi`), computed once by [`Vehicle::prepare`].
    type Pre: Copy + Send + Sync;
    /// Short name used in outputs (`fixed_wing`, `multirotor`).
    const NAME: &'static str;

    /// The shared per-step quantities of `s`.
    fn prepare(&self, s: &Self::State) -> Self::Pre;
    /// Initial state: the reference plus a deviation, commands equal to the state.
    fn initial(&self, r: &RefState, dev: &InitialDeviation) -> Self::State;
    /// Trims a state made by [`Vehicle::initial`] for flight in the steady wind `wind` (m/s):
    /// the multirotor's integrator carries the wind's drag (default: nothing to trim).
    fn trim(&self, _s: &mut Self::State, _wind: DVec3) {}
    /// Body position, m (what metrics and the renderer see).
    fn body(&self, s: &Self::State) -> DVec3;
    /// Control point and its velocity.
    fn control_point(&self, s: &Self::State, pre: &Self::Pre) -> (DVec3, DVec3);
    /// Unit horizontal direction of travel `e1` (along-track damping axis).
    fn along(&self, s: &Self::State, pre: &Self::Pre) -> (f64, f64);
    /// Reference of the control point from the body reference.
    fn control_reference(&self, r: &RefState) -> ControlRef;
    /// Control-point acceleration the held commands produce in the current state (the
    /// multirotor's: its actual acceleration in the wind `wind`, m/s).
    fn held_accel(&self, s: &Self::State, pre: &Self::Pre, wind: DVec3) -> DVec3;
    /// Sets the held commands so the control point accelerates at `u` now (saturated where
    /// a limit forbids it; the multirotor's autopilot tracks `u` through its cascade).
    fn input_map(&self, s: &mut Self::State, pre: &Self::Pre, u: DVec3, ctx: &InputCtx) -> Command;
    /// [`Vehicle::input_map`] for each drone `k` of `states` with `live[k]` (command
    /// `us[k]`, context `ctxs[k]`), its result in `cmds[k]`; the others are left as they
    /// are. Bit for bit `input_map`'s; this default is that loop, the multirotor runs its
    /// cascade in lanes ([`lanes`]).
    fn input_map_many(
        &self,
        states: &mut [Self::State],
        pres: &[Self::Pre],
        us: &[DVec3],
        ctxs: &[InputCtx],
        live: &[bool],
        cmds: &mut [Command],
    ) {
        for k in 0..states.len() {
            if live[k] {
                cmds[k] = self.input_map(&mut states[k], &pres[k], us[k], &ctxs[k]);
            }
        }
    }
    /// Integrates one period `dt` (s) with RK4 under the held commands and the wind `wind`
    /// (m/s, held over the period), then applies the state clamps; returns whether a clamp
    /// was active.
    fn integrate(&self, s: &mut Self::State, pre: &Self::Pre, dt: f64, wind: DVec3) -> bool;
    /// [`Vehicle::integrate`] for each drone `k` of `states` with `live[k]` (under
    /// `winds[k]`), its result in `clamped[k]`; the others are left as they are. Every drone
    /// ends bit for bit where `integrate` would take it. This default is that loop; the
    /// vehicles run groups of drones in lanes ([`lanes`]).
    fn integrate_many(
        &self,
        states: &mut [Self::State],
        pres: &[Self::Pre],
        dt: f64,
        winds: &[DVec3],
        live: &[bool],
        clamped: &mut [bool],
    ) {
        for k in 0..states.len() {
            if live[k] {
                clamped[k] = self.integrate(&mut states[k], &pres[k], dt, winds[k]);
            }
        }
    }
    /// Whether the wind adds to the control point's ground velocity (fixed-wing: the
    /// kinematics carry it, `pdot = V e1 + w`); multirotors measure their ground velocity
    /// in the state itself.
    const WIND_IN_VELOCITY: bool;
    /// Whether the vehicle's actual acceleration lags its command (the multirotor's attitude
    /// response): the H_d check's mismatch is then taken at both ends of each period.
    const LAGGED: bool = false;
    /// The control-point acceleration a steady wind `wind` adds (the matched disturbance
    /// the formation law sees): multirotor `c_d w`, fixed-wing zero (a constant wind only
    /// needs a crab angle).
    fn disturbance(&self, wind: DVec3) -> DVec3;
    /// One period of a failed drone in `mode` (see [`crate::world::faults::FaultMode`]),
    /// above the ground at height `ground_z` (m, same frame as the state).
    fn failed_step(
        &self,
        s: &mut Self::State,
        mode: crate::world::faults::FaultMode,
        wind: DVec3,
        ground_z: f64,
        dt: f64,
    );
    /// A drone that reached the ground (height `ground_z`, m) rests there: it cannot sink
    /// into it, and friction holds it against the wind (multirotors; a fixed-wing flies).
    /// Returns whether the ground acted (a constraint force: the period is not the designed
    /// closed loop, counted like a saturation).
    fn ground_contact(&self, _s: &mut Self::State, _ground_z: f64) -> bool {
        false
    }
    /// The largest formation stiffness demand `|[K e]_i|` (m/s²) at which the integral
    /// action integrates (default: any). Beyond it the error is a transient the vehicle
    /// cannot close faster, not a steady offset for the integrator to remove, and an
    /// integrator that kept integrating would wind up (see control/integral.rs).
    fn integral_range(&self) -> f64 {
        f64::INFINITY
    }
    /// The rotor wake the drone leaves below it (None: none modelled).
    fn wake(&self) -> Option<crate::world::wake::Wake> {
        None
    }
    /// Its power train and battery (None: no energy model for this vehicle).
    fn power(&self) -> Option<energy::Power> {
        None
    }
    /// The electrical power it draws in state `s` in wind `wind` (m/s) over ground at
    /// `ground_z` (m), W (0 without an energy model).
    fn power_w(&self, _s: &Self::State, _wind: DVec3, _ground_z: f64) -> f64 {
        0.0
    }
    /// Whether the drone rests on the ground (the integral action holds still there: no
    /// wind-up while a drone waits for its takeoff).
    fn on_ground(&self, _s: &Self::State, _ground_z: f64) -> bool {
        false
    }
    /// Ground velocity, m/s (what the safety report checks against the speed limits).
    fn velocity(&self, s: &Self::State, pre: &Self::Pre, wind: DVec3) -> DVec3;
    /// Acceleration now under the held commands and `wind`, m/s² (the safety report's).
    fn acceleration(&self, s: &Self::State, pre: &Self::Pre, wind: DVec3) -> DVec3;
    /// Whether every state component is finite.
    fn is_finite(&self, s: &Self::State) -> bool;
}

/// Classic RK4 step of `y' = f(y)` over `dt`.
#[inline(always)]
pub fn rk4<const N: usize>(y: &[f64; N], dt: f64, f: impl Fn(&[f64; N]) -> [f64; N]) -> [f64; N] {
    let axpy = |a: &[f64; N], k: &[f64; N], h: f64| std::array::from_fn(|i| a[i] + h * k[i]);
    let k1 = f(y);
    let k2 = f(&axpy(y, &k1, 0.5 * dt));
    let k3 = f(&axpy(y, &k2, 0.5 * dt));
    let k4 = f(&axpy(y, &k3, dt));
    std::array::from_fn(|i| y[i] + dt / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]))
}
