//! Multirotor show drone: a point mass under the cascade a real flight stack runs (PX4's
//! multicopter position controller): position P → velocity PID with integral, anti-windup
//! and the formation's acceleration feed-forward → a thrust vector under a tilt and a thrust
//! limit → a first-order attitude/thrust response → quadratic drag on the air-relative
//! velocity (DESIGN §1.3).
//!
//! # What the formation layer hands the autopilot
//! PH-IDA-PBC computes an acceleration setpoint `u` (m/s², the reference's feed-forward plus
//! the formation feedback). The autopilot integrates it into its own position and velocity
//! setpoints, `p_sp`, `v_sp` (`v_sp' = u`, `p_sp' = v_sp`): the trajectory setpoint with
//! position, velocity and acceleration that PX4 takes in offboard mode. The state keeps the
//! setpoint errors `eps_p = p_sp - p`, `eps_v = v_sp - v`; at every step
//!
//! `v_cmd = v_sp + K_p (p_sp - p_hat)`   (clamped to the envelope's speeds)
//! `a_sp  = u + K_vp (v_cmd - v) + I - K_vd a`,  `I' = K_vi (v_cmd - v)`
//! `T_sp  = a_sp + g ez`, its tilt and magnitude limited; `T' = (T_sp - T) / tau`
//! `a     = T - g ez - k |v - w| (v - w)`,  `k = rho Cd A / (2 m)`.
//!
//! Where the drone does what the formation asks (`a = u`) the setpoint errors stay zero and
//! the cascade is transparent; a steady wind is integrated away by `I` within seconds.
//! The velocity integrator `I` holds while the thrust saturates, while the safety filter
//! overrides the formation, and on the ground; the setpoints hold while the thrust
//! saturates (they are the model of the command, the filtered one included: holding them
//! while the filter acts set the autopilot against the filter, and a 300-drone show
//! diverged, E 72 m against 0.26 m).
//!
//! # What the H_d check judges with the autopilot in the loop
//! `dH_d/dt = -edot' R edot + m'(a - u)` holds along any trajectory (the identity of
//! `control/hamiltonian.rs`, with the *actual* control-point acceleration `a`). The run
//! checks `H_d` against that bound with the measured mismatch `|m| |a - u|` as allowance
//! ([`Vehicle::held_accel`] is the actual acceleration, wind drag included); the formation
//! law's own dissipation is guaranteed only where the autopilot tracks (`a = u`), and the
//! share of the allowance says how far it does not.

use super::{rk4, Command, ControlRef, InitialDeviation, InputCtx, Vehicle};
use crate::reference::RefState;
use crate::world::GRAVITY;
use glam::DVec3;

/// Air density of the ISA sea-level atmosphere, kg/m³.
pub const RHO_AIR: f64 = 1.225;

/// Rotors of the show drone (a quadrotor, as the Intel Shooting Star).
pub const DEFAULT_ROTORS: f64 = 4.0;

/// The show drone's rotor diameter, m (the Shooting Star's 6-inch propellers).
pub const DEFAULT_ROTOR_D_M: f64 = 0.1524;

/// The drone's physical envelope. Defaults: the Intel Shooting Star show drone (280 g,
/// 6-inch propellers, flies in 10 m/s wind: Intel's 2016 announcement) with PX4's
/// multicopter defaults where the maker publishes nothing; see docs/theory.md, "The show drone".
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Envelope {
    /// Take-off mass, kg (default 0.28, Intel Shooting Star).
    pub mass_kg: f64,
    /// Drag area `Cd A`, m² (default 0.015: a 6-inch frame seen edge-on, about 0.38 m ×
    /// 0.04 m at Cd ≈ 1 — our estimate, the maker publishes none; the rated 10 m/s wind then
    /// takes 18° of tilt and the top airspeed at the tilt limit is 17 m/s).
    pub drag_area_m2: f64,
    /// Collision diameter: centres closer than this collide, m (default 0.38: four 6-inch
    /// propellers on their guards).
    pub size_m: f64,
    /// Horizontal speed limit of the velocity command, m/s (default 12, PX4 `MPC_XY_VEL_MAX`).
    pub v_max_h: f64,
    /// Climb speed limit, m/s (default 4: above Skybrush's planned 3 m/s, within PX4's
    /// `MPC_Z_VEL_MAX_UP` range of 0.5–8).
    pub v_up: f64,
    /// Descent speed limit, m/s (default 3: above Skybrush's planned 2 m/s, within PX4's
    /// `MPC_Z_VEL_MAX_DN` range of 0.5–4).
    pub v_down: f64,
    /// Tilt limit, degrees (default 45, PX4 `MPC_TILTMAX_AIR`).
    pub tilt_max_deg: f64,
    /// Maximum thrust over weight (default 2.0 = 1 / PX4's `MPC_THR_HOVER` 0.5).
    pub thrust_to_weight: f64,
    /// Minimum thrust as a share of the maximum (default 0.12, PX4 `MPC_THR_MIN`).
    pub thrust_min: f64,
    /// Time constant of the attitude/thrust response, s (default 0.15 ≈ 1 / PX4's
    /// attitude gain `MC_ROLL_P` 6.5).
    pub tau_s: f64,
}

impl Default for Envelope {
    fn default() -> Self {
        Self {
            mass_kg: 0.28,
            drag_area_m2: 0.015,
            size_m: 0.38,
            v_max_h: 12.0,
            v_up: 4.0,
            v_down: 3.0,
            tilt_max_deg: 45.0,
            thrust_to_weight: 2.0,
            thrust_min: 0.12,
            tau_s: 0.15,
        }
    }
}

impl Envelope {
    /// Quadratic drag coefficient per unit mass `rho Cd A / (2 m)`, 1/m.
    pub fn drag_k(&self) -> f64 {
        0.5 * RHO_AIR * self.drag_area_m2 / self.mass_kg
    }

    /// Largest specific thrust, m/s².
    pub fn thrust_max(&self) -> f64 {
        self.thrust_to_weight * GRAVITY
    }

    /// Horizontal acceleration at the tilt limit in level flight, m/s².
    pub fn a_max_h(&self) -> f64 {
        GRAVITY * self.tilt_max_deg.to_radians().tan()
    }

    /// Climb acceleration at full thrust, m/s².
    pub fn a_max_up(&self) -> f64 {
        (self.thrust_to_weight - 1.0) * GRAVITY
    }

    /// Top airspeed in level flight at the tilt limit (drag = tilt's horizontal thrust), m/s.
    pub fn top_airspeed(&self) -> f64 {
        let k = self.drag_k();
        if k > 0.0 {
            (self.a_max_h() / k).sqrt()
        } else {
            f64::INFINITY
        }
    }
}

/// The cascade's gains, PX4's multicopter position-controller defaults (v1.16).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutopilotGains {
    /// Horizontal position P, 1/s (default 0.95, `MPC_XY_P`).
    pub xy_p: f64,
    /// Vertical position P, 1/s (default 1.0, `MPC_Z_P`).
    pub z_p: f64,
    /// Horizontal velocity P, 1/s (default 1.8, `MPC_XY_VEL_P_ACC`).
    pub xy_vel_p: f64,
    /// Horizontal velocity I, 1/s² (default 0.4, `MPC_XY_VEL_I_ACC`).
    pub xy_vel_i: f64,
    /// Horizontal velocity D, on the measured acceleration, s (default 0.2, `MPC_XY_VEL_D_ACC`).
    pub xy_vel_d: f64,
    /// Vertical velocity P, 1/s (default 4.0, `MPC_Z_VEL_P_ACC`).
    pub z_vel_p: f64,
    /// Vertical velocity I, 1/s² (default 2.0, `MPC_Z_VEL_I_ACC`).
    pub z_vel_i: f64,
    /// Vertical velocity D, s (default 0.0, `MPC_Z_VEL_D_ACC`).
    pub z_vel_d: f64,
}

impl Default for AutopilotGains {
    fn default() -> Self {
        Self {
            xy_p: 0.95,
            z_p: 1.0,
            xy_vel_p: 1.8,
            xy_vel_i: 0.4,
            xy_vel_d: 0.2,
            z_vel_p: 4.0,
            z_vel_i: 2.0,
            z_vel_d: 0.0,
        }
    }
}

impl AutopilotGains {
    fn pos(&self) -> DVec3 {
        DVec3::new(self.xy_p, self.xy_p, self.z_p)
    }
    fn vel_p(&self) -> DVec3 {
        DVec3::new(self.xy_vel_p, self.xy_vel_p, self.z_vel_p)
    }
    fn vel_i(&self) -> DVec3 {
        DVec3::new(self.xy_vel_i, self.xy_vel_i, self.z_vel_i)
    }
    fn vel_d(&self) -> DVec3 {
        DVec3::new(self.xy_vel_d, self.xy_vel_d, self.z_vel_d)
    }
}

/// Multirotor parameters: the physical envelope, the autopilot's gains and the planning
/// acceleration the formation layer's helpers assume.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Multirotor {
    /// The physical envelope.
    pub envelope: Envelope,
    /// The cascade's gains.
    pub gains: AutopilotGains,
    /// Planning acceleration, m/s² (default 4, Skybrush's): the safety filter's braking
    /// assumption and DMPC's box. Not a physical limit: the envelope is.
    pub a_max: f64,
    /// `tan(envelope.tilt_max_deg)`, taken once by [`Multirotor::new`] (the cascade needs
    /// it for every drone and step; build a new `Multirotor` to change the envelope).
    pub(super) tilt_tan: f64,
    /// Its rotor wake, felt by the drones below it (None: `[drones] downwash = false`,
    /// the default).
    pub wake: Option<crate::world::wake::Wake>,
    /// Its power train and battery (the show drone's by default).
    pub power: Option<super::energy::Power>,
}

impl Default for Multirotor {
    fn default() -> Self {
        Self::new(
            Envelope::default(),
            AutopilotGains::default(),
            Self::default_a_max(),
        )
    }
}

impl Multirotor {
    /// A multirotor with this envelope, these autopilot gains and this planning
    /// acceleration (m/s²).
    pub fn new(envelope: Envelope, gains: AutopilotGains, a_max: f64) -> Self {
        Self {
            envelope,
            gains,
            a_max,
            tilt_tan: envelope.tilt_max_deg.to_radians().tan(),
            wake: None,
            power: Some(super::energy::Power::of(
                &envelope,
                4.0,
                DEFAULT_ROTOR_D_M,
                Default::default(),
            )),
        }
    }

    /// The default planning acceleration, m/s² (Skybrush's 4).
    pub const fn default_a_max() -> f64 {
        4.0
    }

    /// The actual acceleration `T - g ez - k |v - w| (v - w)` of `s` in wind `wind`, m/s².
    #[inline(always)]
    pub fn accel(&self, s: &MultirotorState, wind: DVec3) -> DVec3 {
        mr_accel(s.v, s.thrust, wind, self.envelope.drag_k())
    }

    /// The thrust setpoint of the cascade for the acceleration setpoint `u` and the sensed
    /// position error `position_error`, and whether a limit clipped it; `wind` only enters
    /// through the measured acceleration of the D term. Returns `(T_sp, v_cmd - v, clipped,
    /// u_sp)`, `u_sp` the part of `u` the setpoints take in ([`off_the_limits`]).
    #[inline(always)]
    fn cascade(
        &self,
        s: &MultirotorState,
        u: DVec3,
        position_error: DVec3,
        wind: DVec3,
    ) -> (DVec3, DVec3, bool, DVec3) {
        let (g, en) = (&self.gains, &self.envelope);
        // Position P on the sensed position, plus the setpoint velocity.
        let mut v_cmd = s.v + s.eps_v + g.pos() * (s.eps_p - position_error);
        let mut clipped = false;
        // The clipped horizontal direction and vertical side (see off_the_limits).
        let (mut dh, mut sz) = ([0.0; 2], 0.0);
        let h = (v_cmd.x * v_cmd.x + v_cmd.y * v_cmd.y).sqrt();
        if h > en.v_max_h {
            dh = [v_cmd.x / h, v_cmd.y / h];
            v_cmd.x *= en.v_max_h / h;
            v_cmd.y *= en.v_max_h / h;
            clipped = true;
        }
        if v_cmd.z > en.v_up || v_cmd.z < -en.v_down {
            sz = if v_cmd.z > en.v_up { 1.0 } else { -1.0 };
            v_cmd.z = v_cmd.z.clamp(-en.v_down, en.v_up);
            clipped = true;
        }
        let ev = v_cmd - s.v;
        // Velocity PID with the feed-forward; D on the measured acceleration (PX4's).
        let a_sp = u + g.vel_p() * ev + s.vel_int - g.vel_d() * self.accel(s, wind);
        // Thrust vector: vertical first, then the tilt and the thrust left.
        let t_max = en.thrust_max();
        let mut t = a_sp + DVec3::new(0.0, 0.0, GRAVITY);
        let tz = t.z.clamp(en.thrust_min * t_max, t_max);
        if tz != t.z {
            sz = if t.z > tz { 1.0 } else { -1.0 };
            clipped = true;
        }
        t.z = tz;
        debug_assert_eq!(self.tilt_tan, en.tilt_max_deg.to_radians().tan());
        let h_max = (tz * self.tilt_tan).min((t_max * t_max - tz * tz).sqrt());
        let th = (t.x * t.x + t.y * t.y).sqrt();
        if th > h_max {
            dh = [t.x / th, t.y / th];
            t.x *= h_max / th;
            t.y *= h_max / th;
            clipped = true;
        }
        (t, ev, clipped, off_the_limits(u, dh, sz))
    }
}

/// `u` less its part that pushes further into the limits that clipped the cascade: along
/// `dh` (the clipped horizontal direction, unit, or zero) and along `sz` (+1 clipped above,
/// -1 below, 0 not). The setpoints take in the rest (conditional integration, direction by
/// direction): they stop running ahead of a drone that cannot follow, and still move back
/// when `u` turns. (Holding them whole on a clip froze their errors, so a clip they caused
/// never cleared: after a 5 m jump of the estimate the drone flew on at its limit for ever.)
#[inline(always)]
pub fn off_the_limits(u: DVec3, dh: [f64; 2], sz: f64) -> DVec3 {
    let along = u.x * dh[0] + u.y * dh[1];
    let cut = if along > 0.0 { along } else { 0.0 };
    let uz = if u.z * sz > 0.0 { 0.0 } else { u.z };
    DVec3::new(u.x - cut * dh[0], u.y - cut * dh[1], uz)
}

/// `T - g ez - k |v - w| (v - w)`: the acceleration of a multirotor with velocity `v` and
/// specific thrust `t` in wind `w` (drag coefficient `k`, 1/m).
#[inline(always)]
pub fn mr_accel(v: DVec3, t: DVec3, w: DVec3, k: f64) -> DVec3 {
    let air = v - w;
    t - DVec3::new(0.0, 0.0, GRAVITY) - k * air.length() * air
}

/// Position, velocity, the rotors' thrust and the autopilot's states.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MultirotorState {
    /// Position, m.
    pub p: DVec3,
    /// Velocity, m/s.
    pub v: DVec3,
    /// Specific thrust the rotors produce (world frame), m/s².
    pub thrust: DVec3,
    /// Setpoint position error `p_sp - p`, m.
    pub eps_p: DVec3,
    /// Setpoint velocity error `v_sp - v`, m/s.
    pub eps_v: DVec3,
    /// Velocity integrator `I`, m/s².
    pub vel_int: DVec3,
    /// Held over the period: the thrust setpoint, m/s².
    pub thrust_sp: DVec3,
    /// Held over the period: the acceleration the setpoints advance by (`u` less its part
    /// into the limits that clipped the cascade, [`off_the_limits`]), m/s².
    pub u_sp: DVec3,
    /// The position estimate's error the autopilot saw last, m: where its setpoint restarts
    /// (`p_sp = p_hat`, the drone knows no better), so `eps_p` restarts at it.
    pub pos_error: DVec3,
}

impl Vehicle for Multirotor {
    type State = MultirotorState;
    type Pre = ();
    const NAME: &'static str = "multirotor";

    /// On the reference, trimmed for its acceleration in still air.
    fn initial(&self, r: &RefState, dev: &InitialDeviation) -> MultirotorState {
        let k = self.envelope.drag_k();
        let trim = r.a + DVec3::new(0.0, 0.0, GRAVITY) + k * r.v.length() * r.v;
        MultirotorState {
            p: r.p + dev.position,
            v: r.v,
            thrust: trim,
            thrust_sp: trim,
            ..Default::default()
        }
    }

    /// The integrator and the thrust carry the wind's share of the drag.
    fn trim(&self, s: &mut MultirotorState, wind: DVec3) {
        let k = self.envelope.drag_k();
        let air = s.v - wind;
        let extra = k * (air.length() * air - s.v.length() * s.v);
        s.thrust += extra;
        s.thrust_sp += extra;
        s.vel_int += extra;
    }

    #[inline(always)]
    fn prepare(&self, _s: &MultirotorState) {}

    #[inline(always)]
    fn body(&self, s: &MultirotorState) -> DVec3 {
        s.p
    }

    #[inline(always)]
    fn control_point(&self, s: &MultirotorState, _pre: &()) -> (DVec3, DVec3) {
        (s.p, s.v)
    }

    #[inline(always)]
    fn along(&self, _s: &MultirotorState, _pre: &()) -> (f64, f64) {
        (1.0, 0.0)
    }

    #[inline(always)]
    fn control_reference(&self, r: &RefState) -> ControlRef {
        ControlRef {
            h: r.p,
            hdot: r.v,
            hddot: r.a,
        }
    }

    /// The actual acceleration now (thrust, gravity and the wind's drag).
    #[inline(always)]
    fn held_accel(&self, s: &MultirotorState, _pre: &(), wind: DVec3) -> DVec3 {
        self.accel(s, wind)
    }

    /// over the period (in [`Vehicle::integrate`]) unless the thrust saturated (they hold).
    /// the velocity integrator advanced unless clipped or held; the setpoints advance by `u`
    /// over the period (in [`Vehicle::integrate`]) unless they hold (then by none).
    #[inline(always)]
    fn input_map(&self, s: &mut MultirotorState, _pre: &(), u: DVec3, ctx: &InputCtx) -> Command {
        let (t, ev, clipped, u_sp) = self.cascade(s, u, ctx.position_error, ctx.wind);
        let hold = clipped || ctx.hold;
        if !hold {
            s.vel_int += ctx.dt * self.gains.vel_i() * ev;
        }
        s.thrust_sp = t;
        s.pos_error = ctx.position_error;
        s.u_sp = u_sp;
        // The velocity setpoint moves by u dt: its rate is the command's "Vc-dot".
        Command {
            saturated: clipped,
            change: if clipped { 0.0 } else { u.length() * ctx.dt },
        }
    }

    /// RK4 of `pdot = v`, `vdot = T - g ez - k |v - w| (v - w)`, `Tdot = (T_sp - T) / tau`;
    /// then the setpoint errors advance by the setpoints' motion less the drone's.
    #[inline(always)]
    fn integrate(&self, s: &mut MultirotorState, _pre: &(), dt: f64, wind: DVec3) -> bool {
        let (k, tau, tsp) = (self.envelope.drag_k(), self.envelope.tau_s, s.thrust_sp);
        let y = [
            s.p.x, s.p.y, s.p.z, s.v.x, s.v.y, s.v.z, s.thrust.x, s.thrust.y, s.thrust.z,
        ];
        let y = rk4(&y, dt, |y| {
            let v = DVec3::new(y[3], y[4], y[5]);
            let t = DVec3::new(y[6], y[7], y[8]);
            let a = mr_accel(v, t, wind, k);
            let td = (tsp - t) / tau;
            [y[3], y[4], y[5], a.x, a.y, a.z, td.x, td.y, td.z]
        });
        let (p0, v0) = (s.p, s.v);
        s.p = DVec3::new(y[0], y[1], y[2]);
        s.v = DVec3::new(y[3], y[4], y[5]);
        s.thrust = DVec3::new(y[6], y[7], y[8]);
        let u = s.u_sp;
        s.eps_p += (s.eps_v + v0) * dt + 0.5 * dt * dt * u - (s.p - p0);
        s.eps_v += dt * u - (s.v - v0);
        false
    }

    /// In groups of [`super::lanes::LANES`] (`model/groups.rs`), bit for bit `input_map`'s.
    fn input_map_many(
        &self,
        states: &mut [MultirotorState],
        _pres: &[()],
        us: &[DVec3],
        ctxs: &[InputCtx],
        live: &[bool],
        cmds: &mut [Command],
    ) {
        self.input_map_lanes(states, us, ctxs, live, cmds, super::lanes::Simd::detect());
    }

    /// In groups of [`super::lanes::LANES`] (`model/groups.rs`), bit for bit `integrate`'s.
    fn integrate_many(
        &self,
        states: &mut [MultirotorState],
        _pres: &[()],
        dt: f64,
        winds: &[DVec3],
        live: &[bool],
        clamped: &mut [bool],
    ) {
        self.integrate_lanes(
            states,
            dt,
            winds,
            live,
            clamped,
            super::lanes::Simd::detect(),
        );
    }

    const WIND_IN_VELOCITY: bool = false;
    const LAGGED: bool = true;

    /// None at equilibrium: the velocity integrator cancels a steady wind, so the formation
    /// layer sees no matched disturbance (the mismatch while it settles is in the H_d
    /// allowance through [`Vehicle::held_accel`]).
    #[inline(always)]
    fn disturbance(&self, _wind: DVec3) -> DVec3 {
        DVec3::ZERO
    }

    /// hover: the autopilot holds a zero velocity; land: it descends at the envelope's
    /// descent speed; fall: motors off, `vdot = -g ez + c_fall (w - v)`, `c_fall = GRAVITY /
    /// FALL_TERMINAL_MPS`. At the ground a drone stops.
    #[inline(always)]
    fn failed_step(
        &self,
        s: &mut MultirotorState,
        mode: crate::world::faults::FaultMode,
        wind: DVec3,
        ground_z: f64,
        dt: f64,
    ) {
        use crate::world::faults::FaultMode;
        if s.p.z <= ground_z {
            s.p.z = ground_z;
            s.v = DVec3::ZERO;
            s.eps_p = DVec3::ZERO;
            s.eps_v = DVec3::ZERO;
            return;
        }
        match mode {
            FaultMode::Hover | FaultMode::Land => {
                let target = if mode == FaultMode::Hover {
                    DVec3::ZERO
                } else {
                    DVec3::new(0.0, 0.0, -self.envelope.v_down)
                };
                s.eps_p = DVec3::ZERO;
                s.eps_v = target - s.v;
                let ctx = InputCtx {
                    position_error: DVec3::ZERO,
                    wind,
                    hold: true,
                    dt,
                };
                self.input_map(s, &(), DVec3::ZERO, &ctx);
                self.integrate(s, &(), dt, wind);
            }
            FaultMode::Fall => {
                let c = GRAVITY / crate::world::FALL_TERMINAL_MPS;
                let y = [s.p.x, s.p.y, s.p.z, s.v.x, s.v.y, s.v.z];
                let y = rk4(&y, dt, |y| {
                    [
                        y[3],
                        y[4],
                        y[5],
                        c * (wind.x - y[3]),
                        c * (wind.y - y[4]),
                        c * (wind.z - y[5]) - GRAVITY,
                    ]
                });
                s.p = DVec3::new(y[0], y[1], y[2]);
                s.v = DVec3::new(y[3], y[4], y[5]);
                s.thrust = DVec3::ZERO;
                s.thrust_sp = DVec3::ZERO;
            }
        }
        if s.p.z <= ground_z {
            s.p.z = ground_z;
            s.v = DVec3::ZERO;
        }
    }

    #[inline(always)]
    /// The horizontal acceleration at the tilt limit (`a_max_h`, 9.81 m/s² at the default
    /// 45°): an error that asks for more is one the drone closes at its limit.
    fn integral_range(&self) -> f64 {
        GRAVITY * self.tilt_tan
    }

    fn on_ground(&self, s: &MultirotorState, ground_z: f64) -> bool {
        s.p.z <= ground_z
    }

    /// Below the ground: rests on it, and the setpoints restart from where the drone thinks
    /// it is (its estimate).
    #[inline(always)]
    fn ground_contact(&self, s: &mut MultirotorState, ground_z: f64) -> bool {
        if s.p.z < ground_z {
            s.p.z = ground_z;
            s.v = DVec3::ZERO;
            s.eps_p = s.pos_error;
            s.eps_v = DVec3::ZERO;
            return true;
        }
        false
    }

    #[inline(always)]
    fn velocity(&self, s: &MultirotorState, _pre: &(), _wind: DVec3) -> DVec3 {
        s.v
    }

    fn wake(&self) -> Option<crate::world::wake::Wake> {
        self.wake
    }

    fn power(&self) -> Option<super::energy::Power> {
        self.power
    }

    #[inline(always)]
    fn power_w(&self, s: &MultirotorState, wind: DVec3, ground_z: f64) -> f64 {
        self.power.map_or(0.0, |p| {
            p.power(s.thrust, s.v, wind, self.on_ground(s, ground_z))
        })
    }

    #[inline(always)]
    fn acceleration(&self, s: &MultirotorState, _pre: &(), wind: DVec3) -> DVec3 {
        self.accel(s, wind)
    }

    fn is_finite(&self, s: &MultirotorState) -> bool {
        s.p.is_finite()
            && s.v.is_finite()
            && s.thrust.is_finite()
            && s.eps_p.is_finite()
            && s.eps_v.is_finite()
            && s.vel_int.is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ctx(dt: f64, wind: DVec3) -> InputCtx {
        InputCtx {
            position_error: DVec3::ZERO,
            wind,
            hold: false,
            dt,
        }
    }

    /// Flies the autopilot alone (u = 0, hover) for `secs`; returns the state.
    fn hover(m: &Multirotor, wind: DVec3, secs: f64) -> MultirotorState {
        let dt = 0.02;
        let mut s = m.initial(&RefState::default(), &InitialDeviation::default());
        s.p.z = 50.0;
        for _ in 0..(secs / dt) as usize {
            m.input_map(&mut s, &(), DVec3::ZERO, &ctx(dt, wind));
            m.integrate(&mut s, &(), dt, wind);
        }
        s
    }

    #[test]
    fn steady_wind_is_integrated_away() {
        let m = Multirotor::default();
        let w = DVec3::new(8.0, 0.0, 0.0);
        let s = hover(&m, w, 40.0);
        // Held within a centimetre of where it started, the integrator carrying the drag.
        assert!(
            (s.p - DVec3::new(0.0, 0.0, 50.0)).length() < 0.01,
            "{:?}",
            s.p
        );
        let drag = m.envelope.drag_k() * 64.0;
        assert!(
            (s.vel_int.x + drag).abs() < 0.01 * drag,
            "{:?} vs {drag}",
            s.vel_int
        );
        // Without the integrator the wind leaves an offset.
        let mut no_i = m;
        no_i.gains.xy_vel_i = 0.0;
        let s = hover(&no_i, w, 40.0);
        assert!(s.p.x > 0.5, "{:?}", s.p);
    }

    #[test]
    fn thrust_respects_tilt_and_thrust_limits() {
        let m = Multirotor::default();
        let mut s = m.initial(&RefState::default(), &InitialDeviation::default());
        let c = m.input_map(
            &mut s,
            &(),
            DVec3::new(100.0, 0.0, 100.0),
            &ctx(0.02, DVec3::ZERO),
        );
        assert!(c.saturated);
        let t = s.thrust_sp;
        assert!(t.length() <= m.envelope.thrust_max() + 1e-9);
        let tilt = (t.x.hypot(t.y)).atan2(t.z).to_degrees();
        assert!(tilt <= m.envelope.tilt_max_deg + 1e-9, "{tilt}");
        // A clipped period holds the integrator, and the setpoints take in none of u's push
        // into the limits (up, and along the tilt).
        assert_eq!(s.vel_int, DVec3::ZERO);
        assert!(s.u_sp.z == 0.0 && s.u_sp.x.abs() < 1e-9, "{:?}", s.u_sp);
    }

    #[test]
    fn tracks_the_acceleration_setpoint_in_still_air() {
        // A 2 m/s² push for 1 s: the setpoints follow u and the drone follows them.
        let m = Multirotor::default();
        let dt = 0.02;
        let mut s = m.initial(&RefState::default(), &InitialDeviation::default());
        for k in 0..250 {
            let u = if k < 50 {
                DVec3::new(2.0, 0.0, 0.0)
            } else {
                DVec3::ZERO
            };
            m.input_map(&mut s, &(), u, &ctx(dt, DVec3::ZERO));
            m.integrate(&mut s, &(), dt, DVec3::ZERO);
        }
        // The double integrator would be at x = 1 + 2 * 4 = 9 m with v = 2 m/s.
        let p_sp = s.p + s.eps_p;
        assert!((p_sp.x - 9.0).abs() < 1e-9, "{p_sp:?}");
        assert!(s.eps_p.length() < 0.3, "{:?}", s.eps_p);
    }

    #[test]
    fn a_clip_the_setpoints_caused_clears_as_the_drone_closes_on_them() {
        // A setpoint 20 m away (an estimate that jumped, e.g. corrections lost): the position
        // P asks 19 m/s, above the 8 m/s limit, so the velocity command is clipped (and the
        // tilt, while it accelerates). Holding the setpoints on a clip froze their errors,
        // so the clip never cleared: the drone flew on at 8 m/s for ever, the setpoint moving
        // with it. Now the drone flies to the setpoint at its limit and the clip clears.
        let m = Multirotor::default();
        let dt = 0.02;
        let mut s = m.initial(&RefState::default(), &InitialDeviation::default());
        s.eps_p = DVec3::new(20.0, 0.0, 0.0);
        let mut clipped = 0;
        for _ in 0..1000 {
            clipped += m
                .input_map(&mut s, &(), DVec3::ZERO, &ctx(dt, DVec3::ZERO))
                .saturated as usize;
            m.integrate(&mut s, &(), dt, DVec3::ZERO);
        }
        assert!(clipped > 50, "{clipped}");
        assert!(s.eps_p.length() < 0.05, "{:?} {:?}", s.eps_p, s.p);
        assert!((s.p.x - 20.0).abs() < 0.05, "{:?}", s.p);
    }
}
