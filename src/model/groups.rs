//! Each vehicle's [`Vehicle::integrate_many`] in groups of [`LANES`] drones: the state
//! components gathered across the group, the RK4 of [`rk4_lanes`], written back where the
//! drone is live. The same operations in the same order as the scalar `integrate`, so
//! every drone ends bit for bit where it would one by one (`tests/lanes.rs`).

use super::fixed_wing::{sin_cos_near, FixedWing, FixedWingState};
use super::lanes::{rk4_lanes, Lane, Rates, Simd, LANES};
use super::multirotor::{off_the_limits, Multirotor, MultirotorState};
use super::{Command, InputCtx, Vehicle};
use crate::world::GRAVITY;
use glam::DVec3;

/// One component of each state of a group.
#[inline(always)]
fn lane<S>(s: &[S], f: impl Fn(&S) -> f64) -> Lane {
    std::array::from_fn(|l| f(&s[l]))
}

/// The three components of a vector of each state of a group.
#[inline(always)]
fn lane3<S>(s: &[S], f: impl Fn(&S) -> DVec3) -> [Lane; 3] {
    [
        lane(s, |s| f(s).x),
        lane(s, |s| f(s).y),
        lane(s, |s| f(s).z),
    ]
}

/// A vehicle's plant in groups: `group` integrates [`LANES`] drones, `one` a single one
/// (the remainder). Methods, not closures, so that their `#[inline(always)]` bodies are
/// compiled inside the AVX2 entry points.
trait Grouped {
    type S;
    type P;
    fn group(&self, s: &mut [Self::S], p: &[Self::P], w: &[DVec3], live: &[bool], c: &mut [bool]);
    fn one(&self, s: &mut Self::S, p: &Self::P, w: DVec3) -> bool;
}

/// Runs `v.group` on every whole group of `states` and `v.one` on each live drone of the
/// remainder; `live` marks the drones to integrate, `clamped` receives what each returns.
#[inline(always)]
fn in_groups<G: Grouped>(
    v: &G,
    states: &mut [G::S],
    pres: &[G::P],
    winds: &[DVec3],
    live: &[bool],
    clamped: &mut [bool],
) {
    let n = states.len();
    let whole = n - n % LANES;
    for g in (0..whole).step_by(LANES) {
        let r = g..g + LANES;
        v.group(
            &mut states[r.clone()],
            &pres[r.clone()],
            &winds[r.clone()],
            &live[r.clone()],
            &mut clamped[r],
        );
    }
    for k in whole..n {
        if live[k] {
            clamped[k] = v.one(&mut states[k], &pres[k], winds[k]);
        }
    }
}

/// Work on a chunk of drones whose `#[inline(always)]` body is compiled into the caller's
/// code: the baseline's in [`run_in`], AVX2's in its AVX2 entry point.
trait Kernel {
    fn run(self);
}

/// [`Kernel::run`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_avx2<K: Kernel>(k: K) {
    k.run()
}

/// [`Kernel::run`] in `simd`'s code (the baseline where the processor lacks it).
fn run_in<K: Kernel>(simd: Simd, k: K) {
    #[cfg(target_arch = "x86_64")]
    if simd == Simd::Avx2 && simd.available() {
        // SAFETY: the processor has AVX2, checked just now.
        unsafe { run_avx2(k) };
        return;
    }
    let _ = simd;
    k.run()
}

/// [`in_groups`] as a [`Kernel`].
struct Integrate<'a, G: Grouped> {
    v: &'a G,
    states: &'a mut [G::S],
    pres: &'a [G::P],
    winds: &'a [DVec3],
    live: &'a [bool],
    clamped: &'a mut [bool],
}

impl<G: Grouped> Kernel for Integrate<'_, G> {
    #[inline(always)]
    fn run(self) {
        in_groups(
            self.v,
            self.states,
            self.pres,
            self.winds,
            self.live,
            self.clamped,
        )
    }
}

/// The multirotor's `pdot = v`, `vdot = T - g ez - k |v - w| (v - w)`, `Tdot = (T_sp - T) /
/// tau` for a group (`mr_accel`'s operations).
struct MrRates {
    k: f64,
    tau: f64,
    tsp: [Lane; 3],
    wind: [Lane; 3],
}

impl Rates<9> for MrRates {
    #[inline(always)]
    fn rates(&self, y: &[Lane; 9]) -> [Lane; 9] {
        let g = [0.0, 0.0, GRAVITY];
        let mut out = [[0.0; LANES]; 9];
        for l in 0..LANES {
            let air = [
                y[3][l] - self.wind[0][l],
                y[4][l] - self.wind[1][l],
                y[5][l] - self.wind[2][l],
            ];
            let drag = self.k * (air[0] * air[0] + air[1] * air[1] + air[2] * air[2]).sqrt();
            for c in 0..3 {
                out[c][l] = y[3 + c][l];
                out[3 + c][l] = y[6 + c][l] - g[c] - drag * air[c];
                out[6 + c][l] = (self.tsp[c][l] - y[6 + c][l]) / self.tau;
            }
        }
        out
    }
}

/// The multirotor's plant over one period for a group (see `Multirotor::integrate`).
#[inline(always)]
fn mr_group(
    m: &Multirotor,
    s: &mut [MultirotorState],
    dt: f64,
    w: &[DVec3],
    live: &[bool],
    clamped: &mut [bool],
) {
    let (k, tau) = (m.envelope.drag_k(), m.envelope.tau_s);
    let (tsp, wind) = (lane3(s, |s| s.thrust_sp), lane3(w, |w| *w));
    let [p, v, t] = [lane3(s, |s| s.p), lane3(s, |s| s.v), lane3(s, |s| s.thrust)];
    let y = [p[0], p[1], p[2], v[0], v[1], v[2], t[0], t[1], t[2]];
    let y = rk4_lanes(&y, dt, &MrRates { k, tau, tsp, wind });
    for l in 0..LANES {
        if !live[l] {
            continue;
        }
        let s = &mut s[l];
        let (p0, v0) = (s.p, s.v);
        s.p = DVec3::new(y[0][l], y[1][l], y[2][l]);
        s.v = DVec3::new(y[3][l], y[4][l], y[5][l]);
        s.thrust = DVec3::new(y[6][l], y[7][l], y[8][l]);
        let u = s.u_sp;
        s.eps_p += (s.eps_v + v0) * dt + 0.5 * dt * dt * u - (s.p - p0);
        s.eps_v += dt * u - (s.v - v0);
        clamped[l] = false;
    }
}

struct MrGroups<'a> {
    m: &'a Multirotor,
    dt: f64,
}

impl Grouped for MrGroups<'_> {
    type S = MultirotorState;
    type P = ();
    #[inline(always)]
    fn group(
        &self,
        s: &mut [MultirotorState],
        _: &[()],
        w: &[DVec3],
        live: &[bool],
        c: &mut [bool],
    ) {
        mr_group(self.m, s, self.dt, w, live, c)
    }
    #[inline(always)]
    fn one(&self, s: &mut MultirotorState, _: &(), w: DVec3) -> bool {
        self.m.integrate(s, &(), self.dt, w)
    }
}

impl Multirotor {
    /// [`Vehicle::integrate_many`] compiled for `simd` (the baseline where the processor
    /// lacks it).
    pub fn integrate_lanes(
        &self,
        states: &mut [MultirotorState],
        dt: f64,
        winds: &[DVec3],
        live: &[bool],
        clamped: &mut [bool],
        simd: Simd,
    ) {
        let pres = vec![(); states.len()];
        let v = &MrGroups { m: self, dt };
        run_in(
            simd,
            Integrate {
                v,
                states,
                pres: &pres,
                winds,
                live,
                clamped,
            },
        )
    }
}

/// The fixed-wing's kinematics and autopilot for a group, `FixedWing::integrate`'s rates
/// with `sin_cos_near`'s series in every lane; a lane turned by 0.02 rad or more takes the
/// library's (rare: an RK4 stage turns by about 0.01 rad).
struct FwRates<'a> {
    f: &'a FixedWing,
    v_c: Lane,
    psi_dot_c: Lane,
    w_c: Lane,
    psi0: Lane,
    s0: Lane,
    c0: Lane,
    wind: [Lane; 3],
}

impl Rates<8> for FwRates<'_> {
    #[inline(always)]
    fn rates(&self, y: &[Lane; 8]) -> [Lane; 8] {
        let f = self.f;
        let mut sn = [0.0; LANES];
        let mut cs = [0.0; LANES];
        let mut far = false;
        for l in 0..LANES {
            let d = y[3][l] - self.psi0[l];
            far |= d.abs() >= 0.02;
            let d2 = d * d;
            let sd = d * (1.0 + d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0 + d2 * (-1.0 / 5040.0))));
            let cd = 1.0 + d2 * (-0.5 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0)));
            sn[l] = self.s0[l] * cd + self.c0[l] * sd;
            cs[l] = self.c0[l] * cd - self.s0[l] * sd;
        }
        if far {
            for l in 0..LANES {
                let d = y[3][l] - self.psi0[l];
                (sn[l], cs[l]) = sin_cos_near(self.psi0[l], (self.s0[l], self.c0[l]), d);
            }
        }
        let mut out = [[0.0; LANES]; 8];
        for l in 0..LANES {
            out[0][l] = y[4][l] * cs[l] + self.wind[0][l];
            out[1][l] = y[4][l] * sn[l] + self.wind[1][l];
            out[2][l] = y[6][l] + self.wind[2][l];
            out[3][l] = y[5][l];
            out[4][l] = f.k_v * (self.v_c[l] - y[4][l]);
            out[5][l] = f.k_psi * (y[7][l] - y[3][l]) + f.k_omega * (self.psi_dot_c[l] - y[5][l]);
            out[6][l] = f.k_z * (self.w_c[l] - y[6][l]);
            out[7][l] = self.psi_dot_c[l];
        }
        out
    }
}

/// The fixed-wing's kinematics and autopilot over one period for a group (see
/// `FixedWing::integrate`).
#[inline(always)]
fn fw_group(
    f: &FixedWing,
    s: &mut [FixedWingState],
    pres: &[(f64, f64)],
    dt: f64,
    w: &[DVec3],
    live: &[bool],
    clamped: &mut [bool],
) {
    let (v_c, psi_dot_c, w_c) = (
        lane(s, |s| s.v_c),
        lane(s, |s| s.psi_dot_c),
        lane(s, |s| s.w_c),
    );
    let psi0 = lane(s, |s| s.psi);
    let (s0, c0) = (lane(pres, |p| p.0), lane(pres, |p| p.1));
    let wind = lane3(w, |w| *w);
    let y = [
        lane(s, |s| s.x),
        lane(s, |s| s.y),
        lane(s, |s| s.z),
        psi0,
        lane(s, |s| s.v),
        lane(s, |s| s.omega),
        lane(s, |s| s.w),
        lane(s, |s| s.psi_c),
    ];
    let rates = FwRates {
        f,
        v_c,
        psi_dot_c,
        w_c,
        psi0,
        s0,
        c0,
        wind,
    };
    let y = rk4_lanes(&y, dt, &rates);
    for l in 0..LANES {
        if !live[l] {
            continue;
        }
        let v = y[4][l].clamp(f.v_min, f.v_max);
        let w = y[6][l].clamp(-f.climb_max, f.climb_max);
        clamped[l] = v != y[4][l] || w != y[6][l];
        s[l] = FixedWingState {
            x: y[0][l],
            y: y[1][l],
            z: y[2][l],
            psi: y[3][l],
            v,
            omega: y[5][l],
            w,
            psi_c: y[7][l],
            ..s[l]
        };
    }
}

struct FwGroups<'a> {
    f: &'a FixedWing,
    dt: f64,
}

impl Grouped for FwGroups<'_> {
    type S = FixedWingState;
    type P = (f64, f64);
    #[inline(always)]
    fn group(
        &self,
        s: &mut [FixedWingState],
        p: &[(f64, f64)],
        w: &[DVec3],
        live: &[bool],
        c: &mut [bool],
    ) {
        fw_group(self.f, s, p, self.dt, w, live, c)
    }
    #[inline(always)]
    fn one(&self, s: &mut FixedWingState, p: &(f64, f64), w: DVec3) -> bool {
        self.f.integrate(s, p, self.dt, w)
    }
}

impl FixedWing {
    /// [`Vehicle::integrate_many`] compiled for `simd` (the baseline where the processor
    /// lacks it).
    #[allow(clippy::too_many_arguments)]
    pub fn integrate_lanes(
        &self,
        states: &mut [FixedWingState],
        pres: &[(f64, f64)],
        dt: f64,
        winds: &[DVec3],
        live: &[bool],
        clamped: &mut [bool],
        simd: Simd,
    ) {
        let v = &FwGroups { f: self, dt };
        run_in(
            simd,
            Integrate {
                v,
                states,
                pres,
                winds,
                live,
                clamped,
            },
        )
    }
}

/// The multirotor's cascade (`Multirotor::input_map`) for a group of [`LANES`] drones:
/// each limit a select, each operation the scalar one in its order.
#[inline(always)]
fn mr_cascade_group(
    m: &Multirotor,
    s: &mut [MultirotorState],
    us: &[DVec3],
    ctxs: &[InputCtx],
    live: &[bool],
    cmds: &mut [Command],
) {
    let (g, en) = (&m.gains, &m.envelope);
    let pos = [g.xy_p, g.xy_p, g.z_p];
    let vel_p = [g.xy_vel_p, g.xy_vel_p, g.z_vel_p];
    let vel_d = [g.xy_vel_d, g.xy_vel_d, g.z_vel_d];
    let (k, t_max) = (en.drag_k(), en.thrust_max());
    let t_min = en.thrust_min * t_max;
    let grav = [0.0, 0.0, GRAVITY];
    // The group's inputs, component by component across the drones.
    let (v, eps_v, eps_p) = (
        lane3(s, |s| s.v),
        lane3(s, |s| s.eps_v),
        lane3(s, |s| s.eps_p),
    );
    let pe = lane3(ctxs, |c| c.position_error);
    let w = lane3(ctxs, |c| c.wind);
    let (thrust, vel_int) = (lane3(s, |s| s.thrust), lane3(s, |s| s.vel_int));
    let u = lane3(us, |u| *u);
    // Position P on the sensed position, plus the setpoint velocity.
    let mut vc = [[0.0; LANES]; 3];
    for c in 0..3 {
        for l in 0..LANES {
            vc[c][l] = v[c][l] + eps_v[c][l] + pos[c] * (eps_p[c][l] - pe[c][l]);
        }
    }
    let mut clip = [0u8; LANES];
    // The clipped horizontal direction and vertical side (Multirotor::cascade).
    let mut dh = [[0.0; LANES]; 2];
    let mut sz = [0.0; LANES];
    for l in 0..LANES {
        let h = (vc[0][l] * vc[0][l] + vc[1][l] * vc[1][l]).sqrt();
        let over = h > en.v_max_h;
        dh[0][l] = if over { vc[0][l] / h } else { 0.0 };
        dh[1][l] = if over { vc[1][l] / h } else { 0.0 };
        vc[0][l] = if over {
            vc[0][l] * (en.v_max_h / h)
        } else {
            vc[0][l]
        };
        vc[1][l] = if over {
            vc[1][l] * (en.v_max_h / h)
        } else {
            vc[1][l]
        };
        let out_z = vc[2][l] > en.v_up || vc[2][l] < -en.v_down;
        sz[l] = if !out_z {
            0.0
        } else if vc[2][l] > en.v_up {
            1.0
        } else {
            -1.0
        };
        vc[2][l] = if out_z {
            vc[2][l].clamp(-en.v_down, en.v_up)
        } else {
            vc[2][l]
        };
        clip[l] = over as u8 | out_z as u8;
    }
    // The measured acceleration (mr_accel) for the D term, then the velocity PID.
    let mut drag = [0.0; LANES];
    let mut air = [[0.0; LANES]; 3];
    for l in 0..LANES {
        for c in 0..3 {
            air[c][l] = v[c][l] - w[c][l];
        }
        drag[l] =
            k * (air[0][l] * air[0][l] + air[1][l] * air[1][l] + air[2][l] * air[2][l]).sqrt();
    }
    let mut ev = [[0.0; LANES]; 3];
    let mut t = [[0.0; LANES]; 3];
    for c in 0..3 {
        for l in 0..LANES {
            ev[c][l] = vc[c][l] - v[c][l];
            let acc = thrust[c][l] - grav[c] - drag[l] * air[c][l];
            let a_sp = u[c][l] + vel_p[c] * ev[c][l] + vel_int[c][l] - vel_d[c] * acc;
            t[c][l] = a_sp + grav[c];
        }
    }
    // Thrust vector: vertical first, then the tilt and the thrust left.
    for l in 0..LANES {
        let tz = t[2][l].clamp(t_min, t_max);
        let z_clip = tz != t[2][l];
        sz[l] = if !z_clip {
            sz[l]
        } else if t[2][l] > tz {
            1.0
        } else {
            -1.0
        };
        t[2][l] = tz;
        let h_max = (tz * m.tilt_tan).min((t_max * t_max - tz * tz).sqrt());
        let th = (t[0][l] * t[0][l] + t[1][l] * t[1][l]).sqrt();
        let tilt = th > h_max;
        dh[0][l] = if tilt { t[0][l] / th } else { dh[0][l] };
        dh[1][l] = if tilt { t[1][l] / th } else { dh[1][l] };
        t[0][l] = if tilt {
            t[0][l] * (h_max / th)
        } else {
            t[0][l]
        };
        t[1][l] = if tilt {
            t[1][l] * (h_max / th)
        } else {
            t[1][l]
        };
        clip[l] |= z_clip as u8 | tilt as u8;
    }
    let clipped: [bool; LANES] = std::array::from_fn(|l| clip[l] != 0);
    let vel_i = DVec3::new(g.xy_vel_i, g.xy_vel_i, g.z_vel_i);
    for l in 0..LANES {
        if !live[l] {
            continue;
        }
        let (st, ctx, u) = (&mut s[l], &ctxs[l], us[l]);
        let ev = DVec3::new(ev[0][l], ev[1][l], ev[2][l]);
        if !(clipped[l] || ctx.hold) {
            st.vel_int += ctx.dt * vel_i * ev;
        }
        st.thrust_sp = DVec3::new(t[0][l], t[1][l], t[2][l]);
        st.pos_error = ctx.position_error;
        st.u_sp = off_the_limits(u, [dh[0][l], dh[1][l]], sz[l]);
        cmds[l] = Command {
            saturated: clipped[l],
            change: if clipped[l] { 0.0 } else { u.length() * ctx.dt },
        };
    }
}

/// [`mr_cascade_group`] over every whole group, `Multirotor::input_map` for the rest.
struct Cascade<'a> {
    m: &'a Multirotor,
    states: &'a mut [MultirotorState],
    us: &'a [DVec3],
    ctxs: &'a [InputCtx],
    live: &'a [bool],
    cmds: &'a mut [Command],
}

impl Kernel for Cascade<'_> {
    #[inline(always)]
    fn run(self) {
        let Cascade {
            m,
            states,
            us,
            ctxs,
            live,
            cmds,
        } = self;
        let n = states.len();
        let whole = n - n % LANES;
        for g in (0..whole).step_by(LANES) {
            let r = g..g + LANES;
            mr_cascade_group(
                m,
                &mut states[r.clone()],
                &us[r.clone()],
                &ctxs[r.clone()],
                &live[r.clone()],
                &mut cmds[r],
            );
        }
        for k in whole..n {
            if live[k] {
                cmds[k] = m.input_map(&mut states[k], &(), us[k], &ctxs[k]);
            }
        }
    }
}

impl Multirotor {
    /// [`Vehicle::input_map_many`] compiled for `simd` (the baseline where the processor
    /// lacks it).
    pub fn input_map_lanes(
        &self,
        states: &mut [MultirotorState],
        us: &[DVec3],
        ctxs: &[InputCtx],
        live: &[bool],
        cmds: &mut [Command],
        simd: Simd,
    ) {
        let m = self;
        run_in(
            simd,
            Cascade {
                m,
                states,
                us,
                ctxs,
                live,
                cmds,
            },
        )
    }
}
