// Shared structs and functions of the simulation kernels, prepended to each kernel file.
// Keep in sync with src/sim/gpu/layout.rs (a test compares the layouts with naga's).
// Names and order follow the CPU reference backend (src/sim/cpu, src/model, src/control).
// The constants shared with Rust (vehicle, law, world bits, workgroup, lane, gravity) come
// before it, generated from Rust's (src/sim/gpu/kernels.rs `shared_header`).

const NONE: u32 = 0xffffffffu;
// Fault words (src/world/faults.rs).
const STEP_MASK: u32 = 0x3fffffffu;
const MODE_HOVER: u32 = 0u;
const MODE_LAND: u32 = 1u;
// Streams of the counter-based draws (src/world/hash.rs).
const STREAM_NOISE: u32 = 0x1000u;
const SALT_LINK: u32 = 0x9e3779b9u;
// Random Fourier modes per turbulence set (src/world/wind.rs MODES), MODE_F32 f32 each.
const MODES: u32 = 64u;
const MODE_F32: u32 = 8u;

// The vehicle and the law, fixed per pipeline (set as pipeline-overridable constants when
// the GPU backend builds its pipelines, from the same values as Params.vehicle and
// Params.law): the branches on them are resolved when the kernels are compiled.
override VEHICLE: u32 = 0u;
override LAW: u32 = 0u;
// The world's bits (WORLD_*), fixed per pipeline the same way, so a world, fault or filter
// branch the run does not take is compiled out of the kernels rather than tested per drone
// (on a CPU implementation such as lavapipe a dead branch still costs its registers).
override WORLD: u32 = 0u;

// Everything the kernels read that is the same for every drone (a uniform).
struct Params {
    n: u32, vehicle: u32, law: u32, n_groups: u32,
    dt: f32, kp_h: f32, kp_v: f32, kc_h: f32,
    kc_v: f32, r_along: f32, r_cross: f32, r_z: f32,
    kd: f32, pinning: f32, fw_k_v: f32, fw_k_psi: f32,
    fw_k_omega: f32, fw_k_z: f32, fw_v_min: f32, fw_v_max: f32,
    fw_a_max: f32, fw_climb_max: f32, fw_hand: f32, mr_tau: f32,
    mr_v_max_h: f32, mr_v_up: f32, mr_v_down: f32, mr_t_max: f32,
    eps: f32, one: f32, ki: f32, mr_drag: f32,
    seed: u32, world: u32, noise_a: f32, noise_b: f32,
    noise_sigma: f32, link_p: u32, link_gb: u32, link_bg: u32,
    profile_alpha: f32, profile_measured_at_m: f32, ground_z: f32, fall_drag: f32,
    shift_e_x: f32, shift_e_y: f32, shift_e_z: f32, shift_s_x: f32,
    shift_s_y: f32, shift_s_z: f32, shift_z_x: f32, shift_z_y: f32,
    shift_z_z: f32, turb_every: u32, cbf_d: f32, cbf_r: f32,
    cbf_a: f32, cbf_gamma: f32, grid_mask: u32, mr_tan_tilt: f32,
    mr_t_min: f32, mr_xy_p: f32, mr_z_p: f32, mr_xy_vel_p: f32,
    mr_xy_vel_i: f32, mr_xy_vel_d: f32, mr_z_vel_p: f32, mr_z_vel_i: f32,
    mr_z_vel_d: f32, ki_range: f32, worlds: u32, nnz: u32,
    world_groups: u32, wake_cell: f32, wake_u0: f32, wake_zc: f32,
    wake_r0: f32, wake_z_end: f32, wake_spread: f32, cbf_zs: f32,
    energy_induced: f32, energy_parasite: f32, energy_climb: f32, energy_avionics: f32,
}

// K = P.worlds worlds of one plan fly as one swarm (src/sim/gpu/worlds.rs): slot i is drone
// `i - w P.n` of world `w = i / P.n`, the worlds packed one after another (a workgroup may
// hold several). A drone's hashes, offsets and graph rows use its index within its world,
// and its world's records are reduced in the single flight's order (`reduce_groups`,
// `reduce_worlds`), so each world flies as the single flight of its seed, bit for bit.
fn world_of(i: u32) -> u32 {
    return i / P.n;
}

// The leader's state and the offset rotation at one control instant (src/reference Frame).
// The leader position relative to the origin is the double-float p + p_lo; rot = (cos, sin, rate, t).
// blend[l] = (s, s', s'', s''') of the timeline segment for start-delay level l, keys = (first keyframe k n, last
// keyframe k n) in `offsets` (src/reference Frame).
// wind = mean + gusts, shift the frozen turbulence field's shift, mean the mean wind as
// measured (scaled by the wind profile at each drone's height), common the common position
// error (src/world/step.rs WorldStep); keys.z / keys.w the bits of the position-error event
// under way and of the one that ended now, event its (a, b, sigma, first step), event_common
// its common part (src/world/position.rs EventStep).
struct Frame { p: vec4<f32>, p_lo: vec4<f32>, v: vec4<f32>, a: vec4<f32>, j: vec4<f32>, rot: vec4<f32>, blend: array<vec4<f32>, 8 /* STAGGER_LEVELS */>, keys: vec4<u32>,
    wind: vec4<f32>, shift: vec4<f32>, mean: vec4<f32>, common_error: vec4<f32>,
    event: vec4<f32>, event_common: vec4<f32> }

// One drone's world state (src/world/step.rs DroneWorld): wind held over the period, own
// position error, integrator z and its held rate; the held turbulence is packed in
// (wind.w, noise.w, z.w).
struct WorldState { wind: vec4<f32>, noise: vec4<f32>, z: vec4<f32>, z_rate: vec4<f32> }

// Counter-based hash, the same bits as src/world/hash.rs.
fn pcg(v: u32) -> u32 {
    let s = v * 747796405u + 2891336453u;
    let w = ((s >> ((s >> 28u) + 4u)) ^ s) * 277803737u;
    return (w >> 22u) ^ w;
}

fn hash4(a: u32, b: u32, c: u32, d: u32) -> u32 {
    return pcg(d ^ pcg(c ^ pcg(b ^ pcg(a))));
}

fn uniform01(h: u32) -> f32 {
    return (f32(h >> 8u) + 0.5) * (1.0 / 16777216.0);
}

// Three unit-variance near-normal draws (Irwin-Hall sums of four 16-bit uniforms), the
// same integers as `gauss3` on the CPU (src/world/hash.rs).
fn gauss3(seed: u32, drone: u32, step: u32, stream: u32) -> vec3<f32> {
    var h = hash4(seed, drone, step, stream);
    var out = vec3<f32>(0.0);
    for (var k = 0; k < 3; k = k + 1) {
        let h2 = pcg(h);
        let s = (h & 0xffffu) + (h >> 16u) + (h2 & 0xffffu) + (h2 >> 16u);
        out[k] = 1.7320508075688772 * ((f32(s) + 2.0) * (1.0 / 65536.0) - 2.0);
        h = select(h2, pcg(h2), k < 2);
    }
    return out;
}

// The safety filter's grid cell of p and its table slot in world w (src/control/cbf.rs
// `cell_of`, `slot_of`; world 0's slots are the CPU's).
fn cbf_cell(p: vec3<f32>) -> vec3<i32> {
    return vec3<i32>(floor(p / P.cbf_r));
}

fn cbf_slot(c: vec3<i32>, w: u32) -> u32 {
    return ((u32(c.x) * 73856093u) ^ (u32(c.y) * 19349663u) ^ (u32(c.z) * 83492791u)
        ^ (w * 2654435761u)) & P.grid_mask;
}

// Where drone state s is, for the rotor wake (relative to the origin, m), and its cell of the
// wake's grid (src/world/wake.rs; the CPU's grid is of the absolute position, f64).
fn wake_position(s: State) -> vec3<f32> {
    return s.a.xyz + s.lo.xyz;
}

fn wake_cell_of(p: vec3<f32>) -> vec3<i32> {
    return vec3<i32>(floor(p / P.wake_cell));
}

// Whether fault word f has failed at step (src/world/faults.rs `failed`).
fn has_failed(f: u32, step: u32) -> bool {
    return f != NONE && step >= (f & STEP_MASK);
}

// Step index within the current submit (advanced by `reduce`) and of the submit's first step.
struct Counter { k: u32, first: u32, _pad0: u32, _pad1: u32 }

// Fixed-wing: a = (x, y, z, psi), b = (V, omega, w, psi_c - psi), c = (V_c, psidot_c, w_c, 0).
// Multirotor: a = (p, 0), b = (v, 0), c = (thrust, 0), and the autopilot's setpoint errors
// eps_p = p_sp - p, eps_v = v_sp - v and velocity integrator vel_int (zero for fixed-wings).
// The thrust setpoint is held only within a step (src/model/multirotor.rs `thrust_sp`).
// Positions (relative to the origin) and the heading are double-floats, a + lo: in plain
// f32 a swarm kilometres from the origin loses millimetres, and a heading of a few radians
// advancing by the same ~1e-3 rad every step is rounded the same way every step, a
// systematic turn-rate bias. The commanded heading is carried as the small difference
// psi_c - psi (the CPU keeps psi_c itself; f64 does not need the trick).
struct State { a: vec4<f32>, b: vec4<f32>, c: vec4<f32>, lo: vec4<f32>, eps_p: vec4<f32>, eps_v: vec4<f32>, vel_int: vec4<f32> }

// One drone's errors (src/control DroneError) and, in e.w / edot.w, sin / cos psi (the
// prepared trig the control pass reuses); eb.w and hddot_d.w hold round_h and round_hdot:
// |h| and |hdot| (leader-relative control point) plus the reference's rounding scales.
struct DroneError { e: vec4<f32>, edot: vec4<f32>, eb: vec4<f32>, hddot_d: vec4<f32> }

// A share of a step's reductions (src/sim StepPartial).
struct Partial {
    h_d: f32, edot_delta: f32, e_max_sq: f32, e_sq_sum: f32,
    cohesion_sq: f32, cmd_rate_sum: f32, cmd_rate_sq_sum: f32, h_round: f32,
    saturated: u32, nonfinite: u32, dropped: u32, healthy: u32,
    filtered: u32, barrier_min: f32, _pad0: u32, _pad1: u32,
}

const NO_BARRIER: f32 = 3.4028235e38;

fn empty_partial() -> Partial {
    return Partial(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0u, NONE, 0u, 0u, 0u, NO_BARRIER, 0u, 0u);
}

fn combine(a: Partial, b: Partial) -> Partial {
    return Partial(a.h_d + b.h_d, a.edot_delta + b.edot_delta, max(a.e_max_sq, b.e_max_sq),
        a.e_sq_sum + b.e_sq_sum, max(a.cohesion_sq, b.cohesion_sq), a.cmd_rate_sum + b.cmd_rate_sum,
        a.cmd_rate_sq_sum + b.cmd_rate_sq_sum, a.h_round + b.h_round, a.saturated + b.saturated,
        min(a.nonfinite, b.nonfinite), a.dropped + b.dropped, a.healthy + b.healthy,
        a.filtered + b.filtered, min(a.barrier_min, b.barrier_min), 0u, 0u);
}

struct RefState { p: vec3<f32>, v: vec3<f32>, a: vec3<f32>, j: vec3<f32> }
struct ControlRef { h: vec3<f32>, hdot: vec3<f32>, hddot: vec3<f32> }

// r_i = leader + Rz(theta) o_i and its derivatives (src/reference `reference`). Positions
// here are relative to the leader; its absolute position enters only through the
// double-float difference taken in `errors`.
fn reference(f: Frame, o: vec3<f32>, d: vec3<f32>, b: vec4<f32>) -> RefState {
    let q = o + b.x * d;
    let rx = f.rot.x * q.x - f.rot.y * q.y;
    let ry = f.rot.y * q.x + f.rot.x * q.y;
    let w = f.rot.z;
    let w2 = w * w;
    var r = RefState(
        vec3<f32>(rx, ry, q.z),
        f.v.xyz + vec3<f32>(-ry * w, rx * w, 0.0),
        f.a.xyz + vec3<f32>(-rx * w2, -ry * w2, 0.0),
        f.j.xyz + vec3<f32>(ry * w2 * w, -rx * w2 * w, 0.0),
    );
    // The moving offset: product rule over the rotation and the time scaling.
    let dx = f.rot.x * d.x - f.rot.y * d.y;
    let dy = f.rot.y * d.x + f.rot.x * d.y;
    let e0 = vec3<f32>(dx, dy, d.z);
    let e1 = vec3<f32>(-dy * w, dx * w, 0.0);
    let e2 = vec3<f32>(-dx * w2, -dy * w2, 0.0);
    r.v = r.v + b.y * e0;
    r.a = r.a + 2.0 * b.y * e1 + b.z * e0;
    r.j = r.j + 3.0 * b.y * e2 + 3.0 * b.z * e1 + b.w * e0;
    return r;
}

// Scales of the rounding of a drone's reference (src/reference `rounding`), m and m/s. Here
// the time scaling b comes from the host in f64, rounded once to f32, and the time is not
// rounded in f32 at all, so the scaling's rounding is 2 (the cast and the product b.x d)
// where the CPU's f64 polynomials carry SCALING_ROUNDING = 32, and there is no time term.
const BLEND_ROUNDING: f32 = 2.0;
fn rounding(o: vec3<f32>, d: vec3<f32>, b: vec4<f32>) -> vec2<f32> {
    let dl = length(d);
    return vec2<f32>(length(o) + BLEND_ROUNDING * dl, BLEND_ROUNDING * dl * abs(b.y));
}

// The hand-point reference (src/model/fixed_wing.rs `control_reference`).
fn fw_control_reference(P: Params, r: RefState) -> ControlRef {
    let l = P.fw_hand;
    let inv_s2 = 1.0 / max(r.v.x * r.v.x + r.v.y * r.v.y, 1e-12);
    let inv_s = sqrt(inv_s2);
    let hx = r.v.x * inv_s;
    let hy = r.v.y * inv_s;
    let cross_va = r.v.x * r.a.y - r.v.y * r.a.x;
    let dot_va = r.v.x * r.a.x + r.v.y * r.a.y;
    let cross_vj = r.v.x * r.j.y - r.v.y * r.j.x;
    let psid_dot = cross_va * inv_s2;
    let psid_ddot = (cross_vj - 2.0 * cross_va * dot_va * inv_s2) * inv_s2;
    return ControlRef(
        r.p + vec3<f32>(l * hx, l * hy, 0.0),
        r.v + vec3<f32>(-l * psid_dot * hy, l * psid_dot * hx, 0.0),
        r.a + vec3<f32>(l * (-psid_ddot * hy - psid_dot * psid_dot * hx), l * (psid_ddot * hx - psid_dot * psid_dot * hy), 0.0),
    );
}

fn control_reference(P: Params, r: RefState) -> ControlRef {
    if (VEHICLE == VEHICLE_FIXED_WING) {
        return fw_control_reference(P, r);
    }
    return ControlRef(r.p, r.v, r.a);
}

// Control point (at body position `p`) and its velocity; `trig` = (sin psi, cos psi).
fn control_point(P: Params, p: vec3<f32>, s: State, trig: vec2<f32>) -> array<vec3<f32>, 2> {
    if (VEHICLE == VEHICLE_FIXED_WING) {
        let l = P.fw_hand;
        let sn = trig.x;
        let cs = trig.y;
        return array<vec3<f32>, 2>(
            vec3<f32>(p.x + l * cs, p.y + l * sn, p.z),
            vec3<f32>(s.b.x * cs - l * s.b.y * sn, s.b.x * sn + l * s.b.y * cs, s.b.z),
        );
    }
    return array<vec3<f32>, 2>(p, s.b.xyz);
}

// sin and cos of x + dx, (sin, cos), to about an ulp for |x| < 6000, |dx| < 0.1, once per
// drone and step (the `errors` pass; the control pass's RK4 stages rotate from it): Cody-Waite reduction by
// pi/2 in three parts (k A and k B exact in f32 for k < 4096), Taylor polynomials on
// [-pi/4, pi/4] (truncation < 3e-9). The built-ins may be off by 2^-11 absolute (Vulkan's
// bound), and on a circle such an error biases the heading every step: the steady error
// then differs from the CPU reference by a few tenths of a millimetre.
// The angle is the sum x + dx (a double-float heading, or a stage offset from it).
fn sin_cos(P: Params, x: f32, dx: f32) -> vec2<f32> {
    let k = round(x * 0.63661977236758134);
    let r = (((x - k * 1.5703125) * P.one - k * 4.838705062866211e-4) * P.one - k * -4.371138828673793e-8) + dx;
    let r2 = r * r;
    let sn = r * (1.0 + r2 * (-1.0 / 6.0 + r2 * (1.0 / 120.0 + r2 * (-1.0 / 5040.0 + r2 * (1.0 / 362880.0)))));
    let cs = 1.0 + r2 * (-0.5 + r2 * (1.0 / 24.0 + r2 * (-1.0 / 720.0 + r2 * (1.0 / 40320.0 + r2 * (-1.0 / 3628800.0)))));
    switch (i32(k) & 3) {
        case 0: {
            return vec2<f32>(sn, cs);
        }
        case 1: {
            return vec2<f32>(cs, -sn);
        }
        case 2: {
            return vec2<f32>(-sn, -cs);
        }
        default: {
            return vec2<f32>(-cs, sn);
        }
    }
}

// sin and cos of psi0 + d from (sin psi0, cos psi0) = sc0, for small |d| (an RK4 stage
// turns by omega dt / 2): angle addition with the Taylor series of sin d and cos d
// (truncation below 2e-9 for |d| < 0.1). Mirrors `sin_cos_near` on the CPU.
fn sin_cos_near(sc0: vec2<f32>, d: f32) -> vec2<f32> {
    let d2 = d * d;
    let sd = d * (1.0 + d2 * (-1.0 / 6.0 + d2 * (1.0 / 120.0)));
    let cd = 1.0 + d2 * (-0.5 + d2 * (1.0 / 24.0 + d2 * (-1.0 / 720.0)));
    return vec2<f32>(sc0.x * cd + sc0.y * sd, sc0.y * cd - sc0.x * sd);
}

// Error-free sum: (s, e) with s = fl(a + b) and a + b = s + e exactly (Knuth's TwoSum).
// `one` is the uniform 1.0: multiplying by a value the compiler cannot see stops it from
// "simplifying" (a + b) - a to b, which shader compilers do (SPIR-V from naga carries no
// NoContraction/exact marks).
fn two_sum(P: Params, a: f32, b: f32) -> vec2<f32> {
    let s = (a + b) * P.one;
    let bb = s - a;
    return vec2<f32>(s, (a - (s - bb)) + (b - bb));
}

// True when the bits of x are a NaN or an infinity (WGSL may assume floats are finite, so
// the test looks at the exponent bits).
fn not_finite(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) == 0x7f800000u;
}

fn state_not_finite(s: State) -> bool {
    return not_finite(s.a.x) || not_finite(s.a.y) || not_finite(s.a.z) || not_finite(s.a.w)
        || not_finite(s.b.x) || not_finite(s.b.y) || not_finite(s.b.z) || not_finite(s.b.w)
        || not_finite(s.c.x) || not_finite(s.c.y) || not_finite(s.c.z)
        || not_finite(s.lo.x) || not_finite(s.lo.y) || not_finite(s.lo.z) || not_finite(s.lo.w);
}

// `T - g ez - k |v - w| (v - w)` (src/model/multirotor.rs `mr_accel`).
fn mr_accel(v: vec3<f32>, t: vec3<f32>, w: vec3<f32>) -> vec3<f32> {
    let air = v - w;
    return t - vec3<f32>(0.0, 0.0, GRAVITY) - P.mr_drag * length(air) * air;
}

// What a sample asks (src/sim/gpu/sampler.rs): the previous sample's closest pair, whose
// distance now bounds the search; the most the search radius may be, m; whether the speed
// and acceleration maxima are wanted (multirotors); the step (failed drones are left out
// of the extremes).
struct SampleParams {
    hint_i: u32, hint_j: u32, cap: f32, kinematics: u32,
    step: u32, _pad0: u32, _pad1: u32, _pad2: u32,
}

// One pick of a sample: a value as the double-float hi + lo, its drone i (NONE: none) and,
// for the closest pair (hi: the squared distance), the second drone j > i.
struct Pick { hi: f32, lo: f32, i: u32, j: u32 }

// A share of a sample (src/sim/sample.rs Sample): the closest pair, the extremes over the
// drones still flying, and the largest move since the previous sample (squared).
struct SamplePartial {
    pair: Pick, top: Pick, bottom: Pick, speed_h: Pick, climb: Pick, descent: Pick, accel: Pick,
    moved: Pick,
}

fn no_pick() -> Pick {
    return Pick(0.0, 0.0, NONE, NONE);
}

fn empty_sample() -> SamplePartial {
    let e = no_pick();
    return SamplePartial(e, e, e, e, e, e, e, e);
}

// The larger pick (ties: the lower drone, as src/sim/sample.rs keeps the earlier one).
fn pick_max(a: Pick, b: Pick) -> Pick {
    if (b.i == NONE) {
        return a;
    }
    if (a.i == NONE || b.hi > a.hi || (b.hi == a.hi && (b.lo > a.lo || (b.lo == a.lo && b.i < a.i)))) {
        return b;
    }
    return a;
}

// The smaller pick (ties: the lower drones).
fn pick_min(a: Pick, b: Pick) -> Pick {
    if (b.i == NONE) {
        return a;
    }
    if (a.i == NONE || b.hi < a.hi || (b.hi == a.hi && (b.lo < a.lo
        || (b.lo == a.lo && (b.i < a.i || (b.i == a.i && b.j < a.j)))))) {
        return b;
    }
    return a;
}

fn combine_sample(a: SamplePartial, b: SamplePartial) -> SamplePartial {
    return SamplePartial(pick_min(a.pair, b.pair), pick_max(a.top, b.top),
        pick_min(a.bottom, b.bottom), pick_max(a.speed_h, b.speed_h), pick_max(a.climb, b.climb),
        pick_max(a.descent, b.descent), pick_max(a.accel, b.accel), pick_max(a.moved, b.moved));
}

// The search radius of a sample, m: the previous closest pair's distance now (an actual
// pair, so the closest is at most that), widened by its f32 rounding, at most `cap`.
fn sample_radius(a: State, b: State, cap: f32) -> f32 {
    let dp = (a.a.xyz - b.a.xyz) + (a.lo.xyz - b.lo.xyz);
    return min(length(dp) * (1.0 + 1e-5) + 1e-6, cap);
}

// The sample grid's side for search radius r, m: every pair closer than r lies in the same
// or adjacent cells, though cells are taken of the f32 sum a + lo (its rounding is below
// 1e-3 m within 16 km of the origin); 1 cm at least (cell indices stay in i32).
fn sample_side(r: f32) -> f32 {
    return max(r * (1.0 + 1e-5) + 2e-3, 0.01);
}

fn sample_cell(s: State, side: f32) -> vec3<i32> {
    return vec3<i32>(floor((s.a.xyz + s.lo.xyz) / side));
}
