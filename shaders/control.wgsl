// The `control` pass: coupling through the live CSR neighbours, the formation law with its
// integral action, the input map and the RK4 integration of one drone under its wind (or the
// failed drone's own motion), then the workgroup's share of the step's reductions.
// Mirrors src/sim/cpu/control.rs (and src/control, src/model).
// Twin: src/sim/cpu/control.rs `control` (src/sim/gpu/kernels.rs TWINS).

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> counter: Counter;
@group(0) @binding(2) var<storage, read> errs: array<DroneError>;
@group(0) @binding(3) var<storage, read> row_ptr: array<u32>;
@group(0) @binding(4) var<storage, read> col: array<u32>;
@group(0) @binding(5) var<storage, read> weight: array<f32>;
@group(0) @binding(6) var<storage, read> states_in: array<State>;
@group(0) @binding(7) var<storage, read_write> states_out: array<State>;
@group(0) @binding(8) var<storage, read_write> partials: array<Partial>;
@group(0) @binding(9) var<storage, read_write> world: array<WorldState>;
@group(0) @binding(10) var<storage, read> faults: array<u32>;
@group(0) @binding(11) var<storage, read_write> links: array<u32>;
// The safety filter: what each drone senses, the grid (counts, then starts), the drones
// slot by slot.
@group(0) @binding(12) var<storage, read> sense: array<vec4<f32>>;
@group(0) @binding(13) var<storage, read> grid: array<u32>;
@group(0) @binding(14) var<storage, read> sorted: array<vec4<f32>>;
// Each world's seed of the counter-based draws.
@group(0) @binding(15) var<storage, read> seeds: array<u32>;
// Each drone's partial, where worlds share workgroups (P.worlds > 1: `reduce_groups`
// reduces them world by world).
@group(0) @binding(16) var<storage, read_write> drone_parts: array<Partial>;
// The rotor wake's grid (wake_count, grid_scan, wake_scatter; 16 bytes with downwash off).
@group(0) @binding(17) var<storage, read> wake_grid: array<u32>;
@group(0) @binding(18) var<storage, read> wake_sorted: array<vec4<f32>>;

// src/control/cbf.rs CBF_MAX_CONSTRAINTS, CBF_SWEEPS, CBF_SLACK.
const CBF_K: u32 = 16u;
const CBF_SWEEPS: u32 = 10u;
const CBF_SLACK: f32 = 4.0;

var<workgroup> wg: array<Partial, 256>;

fn kp() -> vec3<f32> {
    return vec3<f32>(P.kp_h, P.kp_h, P.kp_v);
}

fn kc() -> vec3<f32> {
    return vec3<f32>(P.kc_h, P.kc_h, P.kc_v);
}

// R_i edot (src/control `damping`); e1 = (cos, sin) of the direction of travel.
fn damping(e1: vec2<f32>, edot: vec3<f32>) -> vec3<f32> {
    let c = e1.x;
    let s = e1.y;
    let along = c * edot.x + s * edot.y;
    let cross = -s * edot.x + c * edot.y;
    return vec3<f32>(
        P.r_along * along * c - P.r_cross * cross * s,
        P.r_along * along * s + P.r_cross * cross * c,
        P.r_z * edot.z,
    );
}

// The desired control-point acceleration (src/control `law`), with the integrator z.
fn law(err: DroneError, de: vec3<f32>, dedot: vec3<f32>, e1: vec2<f32>, z: vec3<f32>) -> vec3<f32> {
    if (LAW == LAW_PH) {
        let b = 1.0 + P.ki * P.ki;
        return err.hddot_d.xyz - b * (kp() * err.e.xyz) - b * (kc() * de) - damping(e1, err.edot.xyz + P.ki * z);
    }
    return err.hddot_d.xyz - kp() * de - P.kd * dedot - P.pinning * (kp() * err.e.xyz + P.kd * err.edot.xyz);
}

fn along(trig: vec2<f32>) -> vec2<f32> {
    if (VEHICLE == VEHICLE_FIXED_WING) {
        return vec2<f32>(trig.y, trig.x);
    }
    return vec2<f32>(1.0, 0.0);
}

// `omegadot` of the autopilot; `dpsi` = psi_c - psi.
fn fw_omega_dot(dpsi: f32, omega: f32, psi_dot_c: f32) -> f32 {
    return P.fw_k_psi * dpsi + P.fw_k_omega * (psi_dot_c - omega);
}

// Control-point acceleration the held commands produce now (`held_accel`): the
// multirotor's actual acceleration in the wind.
fn held_accel(s: State, trig: vec2<f32>, wind: vec3<f32>) -> vec3<f32> {
    if (VEHICLE == VEHICLE_FIXED_WING) {
        let sn = trig.x;
        let cs = trig.y;
        let l = P.fw_hand;
        let v_dot = P.fw_k_v * (s.c.x - s.b.x);
        let om_dot = fw_omega_dot(s.b.w, s.b.y, s.c.y);
        let a1 = v_dot - l * s.b.y * s.b.y;
        let a2 = s.b.x * s.b.y + l * om_dot;
        return vec3<f32>(a1 * cs - a2 * sn, a1 * sn + a2 * cs, P.fw_k_z * (s.c.z - s.b.z));
    }
    return mr_accel(s.b.xyz, s.c.xyz, wind);
}

// The input map's result; `cmd` is the held command the plant integrates under (fixed-wing:
// the state's c; multirotor: the thrust setpoint), `hold` whether the autopilot's setpoints
// hold over the period.
// u_sp: what the multirotor's setpoints take in of u, less its part into the limits that
// clipped (src/model/multirotor.rs off_the_limits).
struct Command { s: State, saturated: bool, change: f32, cmd: vec4<f32>, u_sp: vec3<f32> }

// src/model/multirotor.rs off_the_limits: u less its push along the clipped horizontal
// direction dh (unit or zero) and the clipped vertical side sz (+1, -1 or 0).
fn off_the_limits(u: vec3<f32>, dh: vec2<f32>, sz: f32) -> vec3<f32> {
    let along = u.x * dh.x + u.y * dh.y;
    let cut = select(0.0, along, along > 0.0);
    let uz = select(u.z, 0.0, u.z * sz > 0.0);
    return vec3<f32>(u.x - cut * dh.x, u.y - cut * dh.y, uz);
}

// Sets the held commands so the control point accelerates at u now (`input_map`); the
// multirotor's cascade (src/model/multirotor.rs `cascade`) with the estimate's error
// `noise`, the wind of its measured acceleration and whether its integrator holds.
fn input_map(s: State, trig: vec2<f32>, u: vec3<f32>, noise: vec3<f32>, wind: vec3<f32>, hold: bool) -> Command {
    var out = s;
    var saturated = false;
    var u_sp = u;
    var change = 0.0;
    var cmd = s.c;
    if (VEHICLE == VEHICLE_FIXED_WING) {
        let sn = trig.x;
        let cs = trig.y;
        let l = P.fw_hand;
        var v_dot = cs * u.x + sn * u.y + l * s.b.y * s.b.y;
        if (abs(v_dot) > P.fw_a_max) {
            v_dot = clamp(v_dot, -P.fw_a_max, P.fw_a_max);
            saturated = true;
        }
        var v_c = s.b.x + v_dot / P.fw_k_v;
        if (v_c < P.fw_v_min || v_c > P.fw_v_max) {
            v_c = clamp(v_c, P.fw_v_min, P.fw_v_max);
            saturated = true;
        }
        let om_dot = (-sn * u.x + cs * u.y - s.b.x * s.b.y) / l;
        let psi_dot_c = (om_dot + P.fw_k_omega * s.b.y - P.fw_k_psi * s.b.w) / P.fw_k_omega;
        var w_c = s.b.z + u.z / P.fw_k_z;
        if (abs(w_c) > P.fw_climb_max) {
            w_c = clamp(w_c, -P.fw_climb_max, P.fw_climb_max);
            saturated = true;
        }
        change = v_c - s.c.x;
        out.c = vec4<f32>(v_c, psi_dot_c, w_c, 0.0);
        cmd = out.c;
    } else {
        // Position P on the sensed position, plus the setpoint velocity.
        let k_pos = vec3<f32>(P.mr_xy_p, P.mr_xy_p, P.mr_z_p);
        var v_cmd = s.b.xyz + s.eps_v.xyz + k_pos * (s.eps_p.xyz - noise);
        // The clipped horizontal direction and vertical side (off_the_limits).
        var dh = vec2<f32>(0.0);
        var sz = 0.0;
        let h = length(v_cmd.xy);
        if (h > P.mr_v_max_h) {
            dh = v_cmd.xy / h;
            v_cmd.x = v_cmd.x * (P.mr_v_max_h / h);
            v_cmd.y = v_cmd.y * (P.mr_v_max_h / h);
            saturated = true;
        }
        if (v_cmd.z > P.mr_v_up || v_cmd.z < -P.mr_v_down) {
            sz = select(-1.0, 1.0, v_cmd.z > P.mr_v_up);
            v_cmd.z = clamp(v_cmd.z, -P.mr_v_down, P.mr_v_up);
            saturated = true;
        }
        let ev = v_cmd - s.b.xyz;
        // Velocity PID with the feed-forward; D on the measured acceleration.
        let k_vp = vec3<f32>(P.mr_xy_vel_p, P.mr_xy_vel_p, P.mr_z_vel_p);
        let k_vi = vec3<f32>(P.mr_xy_vel_i, P.mr_xy_vel_i, P.mr_z_vel_i);
        let k_vd = vec3<f32>(P.mr_xy_vel_d, P.mr_xy_vel_d, P.mr_z_vel_d);
        let a_sp = u + k_vp * ev + s.vel_int.xyz - k_vd * mr_accel(s.b.xyz, s.c.xyz, wind);
        // Thrust vector: vertical first, then the tilt and the thrust left.
        var t = a_sp + vec3<f32>(0.0, 0.0, GRAVITY);
        let tz = clamp(t.z, P.mr_t_min, P.mr_t_max);
        if (tz != t.z) {
            sz = select(-1.0, 1.0, t.z > tz);
            saturated = true;
        }
        t.z = tz;
        let h_max = min(tz * P.mr_tan_tilt, sqrt(max(P.mr_t_max * P.mr_t_max - tz * tz, 0.0)));
        let th = length(t.xy);
        if (th > h_max) {
            dh = t.xy / th;
            t.x = t.x * (h_max / th);
            t.y = t.y * (h_max / th);
            saturated = true;
        }
        u_sp = off_the_limits(u, dh, sz);
        if (!(saturated || hold)) {
            out.vel_int = vec4<f32>(s.vel_int.xyz + P.dt * (k_vi * ev), 0.0);
        }
        change = select(length(u) * P.dt, 0.0, saturated);
        cmd = vec4<f32>(t, 0.0);
    }
    return Command(out, saturated, change, cmd, u_sp);
}

// The integrated part of the state: a and b of State. In a stage, a.w stays the heading's
// high part and the stage's angle offset from the step's heading travels separately
// (`dpsi`), turned into sin / cos by rotating the step's `trig` (from the errors pass).
struct Y { a: vec4<f32>, b: vec4<f32>, t: vec4<f32> }

fn deriv(y: Y, c: vec4<f32>, trig0: vec2<f32>, dpsi: f32, wind: vec3<f32>) -> Y {
    if (VEHICLE == VEHICLE_FIXED_WING) {
        let trig = sin_cos_near(trig0, dpsi);
        let sn = trig.x;
        let cs = trig.y;
        return Y(
            vec4<f32>(y.b.x * cs + wind.x, y.b.x * sn + wind.y, y.b.z + wind.z, y.b.y),
            vec4<f32>(P.fw_k_v * (c.x - y.b.x), fw_omega_dot(y.b.w, y.b.y, c.y), P.fw_k_z * (c.z - y.b.z), c.y - y.b.y),
            vec4<f32>(0.0),
        );
    }
    return Y(
        vec4<f32>(y.b.xyz, 0.0),
        vec4<f32>(mr_accel(y.b.xyz, y.t.xyz, wind), 0.0),
        vec4<f32>((c.xyz - y.t.xyz) / P.mr_tau, 0.0),
    );
}

// y + h k, keeping the heading's high part (its increment goes to the stage offset).
fn stage(y: Y, k: Y, h: f32) -> Y {
    return Y(vec4<f32>(y.a.xyz + h * k.a.xyz, y.a.w), y.b + h * k.b, y.t + h * k.t);
}

struct Integrated { s: State, clamped: bool }

// RK4 over one period under the held command `c`, then the state clamps (`integrate`); the
// multirotor's setpoint errors then advance by the setpoints' motion under `u` (the command's
// u_sp: what they take in) less the drone's. `trig` = (sin, cos) of the step's heading.
fn integrate(s: State, c: vec4<f32>, trig: vec2<f32>, wind: vec3<f32>, u: vec3<f32>) -> Integrated {
    let dt = P.dt;
    let y = Y(s.a, s.b, s.c);
    let k1 = deriv(y, c, trig, 0.0, wind);
    let k2 = deriv(stage(y, k1, 0.5 * dt), c, trig, 0.5 * dt * k1.a.w, wind);
    let k3 = deriv(stage(y, k2, 0.5 * dt), c, trig, 0.5 * dt * k2.a.w, wind);
    let k4 = deriv(stage(y, k3, dt), c, trig, dt * k3.a.w, wind);
    let da = dt / 6.0 * (k1.a + 2.0 * (k2.a + k3.a) + k4.a);
    var b = y.b + dt / 6.0 * (k1.b + 2.0 * (k2.b + k3.b) + k4.b);
    // Double-floats: add the increments without losing their low bits.
    let px = two_sum(P, s.a.x, da.x + s.lo.x);
    let py = two_sum(P, s.a.y, da.y + s.lo.y);
    let pz = two_sum(P, s.a.z, da.z + s.lo.z);
    let psi = two_sum(P, s.a.w, da.w + s.lo.w);
    let a = vec4<f32>(px.x, py.x, pz.x, psi.x);
    let lo_new = vec4<f32>(px.y, py.y, pz.y, psi.y);
    var clamped = false;
    var out = State(a, b, s.c, lo_new, s.eps_p, s.eps_v, s.vel_int);
    if (VEHICLE == VEHICLE_FIXED_WING) {
        let v = clamp(b.x, P.fw_v_min, P.fw_v_max);
        let w = clamp(b.z, -P.fw_climb_max, P.fw_climb_max);
        clamped = v != b.x || w != b.z;
        out.b.x = v;
        out.b.z = w;
    } else {
        out.c = y.t + dt / 6.0 * (k1.t + 2.0 * (k2.t + k3.t) + k4.t);
        let v0 = s.b.xyz;
        out.eps_p = vec4<f32>(s.eps_p.xyz + (s.eps_v.xyz + v0) * dt + (0.5 * dt * dt) * u - da.xyz, 0.0);
        out.eps_v = vec4<f32>(s.eps_v.xyz + dt * u - (b.xyz - v0), 0.0);
    }
    return Integrated(out, clamped);
}

// One period of a failed multirotor (src/model/multirotor.rs `failed_step`): in hover the
// autopilot holds a zero velocity, in land it descends at the envelope's descent speed; a
// fall is ballistic with drag, motors off; at the ground a drone stops.
fn failed_step(s0: State, mode: u32, wind: vec3<f32>, trig: vec2<f32>) -> State {
    var s = s0;
    let pz = s.a.z + s.lo.z;
    if (pz <= P.ground_z) {
        s.a.z = P.ground_z;
        s.lo.z = 0.0;
        s.b = vec4<f32>(0.0);
        s.eps_p = vec4<f32>(0.0);
        s.eps_v = vec4<f32>(0.0);
        return s;
    }
    if (mode == MODE_HOVER || mode == MODE_LAND) {
        let v_target = vec3<f32>(0.0, 0.0, select(0.0, -P.mr_v_down, mode == MODE_LAND));
        s.eps_p = vec4<f32>(0.0);
        s.eps_v = vec4<f32>(v_target - s.b.xyz, 0.0);
        let cmd = input_map(s, trig, vec3<f32>(0.0), vec3<f32>(0.0), wind, true);
        s = integrate(cmd.s, cmd.cmd, trig, wind, cmd.u_sp).s;
    } else {
        // RK4 of pdot = v, vdot = c (w - v) - g: the same stages as the CPU's.
        let c = P.fall_drag;
        let g = vec3<f32>(0.0, 0.0, GRAVITY);
        let dt = P.dt;
        let v0 = s.b.xyz;
        let a1 = c * (wind - v0) - g;
        let v2 = v0 + 0.5 * dt * a1;
        let a2 = c * (wind - v2) - g;
        let v3 = v0 + 0.5 * dt * a2;
        let a3 = c * (wind - v3) - g;
        let v4 = v0 + dt * a3;
        let a4 = c * (wind - v4) - g;
        let dp = dt / 6.0 * (v0 + 2.0 * (v2 + v3) + v4);
        let px = two_sum(P, s.a.x, dp.x + s.lo.x);
        let py = two_sum(P, s.a.y, dp.y + s.lo.y);
        let pzz = two_sum(P, s.a.z, dp.z + s.lo.z);
        s.a = vec4<f32>(px.x, py.x, pzz.x, s.a.w);
        s.lo = vec4<f32>(px.y, py.y, pzz.y, s.lo.w);
        s.b = vec4<f32>(v0 + dt / 6.0 * (a1 + 2.0 * (a2 + a3) + a4), 0.0);
        s.c = vec4<f32>(0.0);
    }
    if (s.a.z + s.lo.z <= P.ground_z) {
        s.a.z = P.ground_z;
        s.lo.z = 0.0;
        s.b = vec4<f32>(0.0);
    }
    return s;
}

struct Pair { n: vec3<f32>, c: f32, h: f32 }

// The grid slots a scan has read (cells can share a slot; each slot is read once): a bit per
// slot mod 32 to skip the search, and the slots themselves.
struct Visited { seen: array<u32, 27>, ns: u32, bits: u32 }

// Whether slot s is read for the first time by the scan `v` (and marks it read).
fn first_visit(v: ptr<function, Visited>, s: u32) -> bool {
    let bit = 1u << (s & 31u);
    if (((*v).bits & bit) != 0u) {
        for (var q = 0u; q < (*v).ns; q = q + 1u) {
            if ((*v).seen[q] == s) {
                return false;
            }
        }
    }
    (*v).bits = (*v).bits | bit;
    (*v).seen[(*v).ns] = s;
    (*v).ns = (*v).ns + 1u;
    return true;
}

// The half-space n . a_i >= c neighbour j imposes and the signed barrier value
// (src/control/cbf.rs `cbf_pair`; the caller has checked 0 < |dp| < radius).
fn cbf_pair(dp: vec3<f32>, r: f32, dv: vec3<f32>, other_failed: bool) -> Pair {
    let inv_r = 1.0 / r;
    let n = dp * inv_r;
    let rdot = dot(n, dv);
    let x = max(r - P.cbf_d, 1e-3);
    let sq = sqrt(2.0 * P.cbf_a * x);
    let h = sq + rdot;
    let b = -P.cbf_gamma * h - P.cbf_a * rdot / sq - (dot(dv, dv) - rdot * rdot) * inv_r;
    let gap = r - P.cbf_d;
    var h_signed = h;
    if (gap < 1e-3) {
        h_signed = sign(gap) * sqrt(2.0 * P.cbf_a * abs(gap)) + rdot;
    }
    return Pair(n, select(0.5 * b, b, other_failed), h_signed);
}

struct Filtered { u: vec3<f32>, acted: bool, h_min: f32 }

// Drone i's filtered command (src/control/cbf.rs `cbf` and `project`): the CBF_K most
// violated half-spaces of the neighbours in the 27 cells around it (ties by index), in
// neighbour order, Hildreth sweeps with the acceleration ball.
fn cbf(i: u32, u_in: vec3<f32>, dist: vec3<f32>) -> Filtered {
    let un = length(u_in);
    var u_nom = u_in;
    if (un > P.cbf_a) {
        u_nom = u_in * (P.cbf_a / un);
    }
    u_nom = u_nom + dist; // the acceleration: command + the measured disturbance
    let me_p = sense[2u * i].xyz;
    let me_v = sense[2u * i + 1u].xyz;
    let c = cbf_cell(me_p);
    let w = world_of(i);
    let t = P.grid_mask + 1u;
    var h_min = NO_BARRIER;
    var kn: array<vec4<f32>, 16>; // (n, c)
    var kj: array<u32, 16>;
    var kv: array<f32, 16>;        // violation c - n . u_nom
    var m = 0u;
    // Round 0: the worst barrier and violation only; round 1 (only when some half-space is
    // violated: otherwise the projection returns the command as it is) keeps the CBF_K
    // most violated.
    var worst = -NO_BARRIER;
    // The worst violation of the law's own (unclipped) command (src/control/cbf.rs `finish`).
    let u_free = u_in + dist;
    var worst_free = -NO_BARRIER;
    for (var round = 0u; round < 2u; round = round + 1u) {
    if (round == 1u && worst <= 0.0) {
        break;
    }
    var vis: Visited;
    for (var d = 0; d < 27; d = d + 1) {
        let s = cbf_slot(c + vec3<i32>(d % 3 - 1, (d / 3) % 3 - 1, d / 9 - 1), w);
        if (!first_visit(&vis, s)) {
            continue;
        }
        let st = grid[t + s];
        let end = st + grid[s];
        for (var k = st; k < end; k = k + 1u) {
            let e0 = sorted[2u * k];
            let j = bitcast<u32>(e0.w);
            // Another world's drone in a shared slot is not there.
            if (j == i || world_of(j) != w) {
                continue;
            }
            let dp = me_p - e0.xyz;
            let r2 = dot(dp, dp);
            if (r2 >= P.cbf_r * P.cbf_r || r2 <= 0.0) {
                continue;
            }
            let e1 = sorted[2u * k + 1u];
            let pr = cbf_pair(dp, sqrt(r2), me_v - e1.xyz, e1.w != 0.0);
            let v = pr.c - dot(pr.n, u_nom);
            if (round == 0u) {
                h_min = min(h_min, pr.h);
                worst = max(worst, v);
                worst_free = max(worst_free, pr.c - dot(pr.n, u_free));
                continue;
            }
            if (v <= -CBF_SLACK) {
                continue;
            }
            // Keep the CBF_K most violated, sorted (violation down, index up).
            var at = m;
            for (var q = 0u; q < m; q = q + 1u) {
                if (at == m && (v > kv[q] || (v == kv[q] && j < kj[q]))) {
                    at = q;
                }
            }
            if (at >= CBF_K) {
                continue;
            }
            var q = min(m, CBF_K - 1u);
            while (q > at) {
                kn[q] = kn[q - 1u];
                kj[q] = kj[q - 1u];
                kv[q] = kv[q - 1u];
                q = q - 1u;
            }
            kn[at] = vec4<f32>(pr.n, pr.c);
            kj[at] = j;
            kv[at] = v;
            m = min(m + 1u, CBF_K);
        }
    }
    }
    // No half-space binds the clipped command: the law's own passes where it binds none
    // either, however large (src/control/cbf.rs `finish`).
    if (worst <= 0.0) {
        let free = un <= P.cbf_a || worst_free <= 0.0;
        return Filtered(select(u_nom - dist, u_in, free), false, h_min);
    }
    // Neighbour order (insertion sort by index).
    for (var a = 1u; a < m; a = a + 1u) {
        let n0 = kn[a];
        let j0 = kj[a];
        var b = a;
        while (b > 0u && kj[b - 1u] > j0) {
            kn[b] = kn[b - 1u];
            kj[b] = kj[b - 1u];
            b = b - 1u;
        }
        kn[b] = n0;
        kj[b] = j0;
    }
    var u = u_nom;
    var lambda: array<f32, 16>;
    for (var q = 0u; q < CBF_K; q = q + 1u) {
        lambda[q] = 0.0;
    }
    for (var sweep = 0u; sweep < CBF_SWEEPS; sweep = sweep + 1u) {
        for (var q = 0u; q < m; q = q + 1u) {
            let next = max(lambda[q] + kn[q].w - dot(kn[q].xyz, u), 0.0);
            u = u + (next - lambda[q]) * kn[q].xyz;
            lambda[q] = next;
        }
        let l = length(u - dist);
        if (l > P.cbf_a) {
            u = dist + (u - dist) * (P.cbf_a / l);
        }
    }
    var acted = false;
    for (var q = 0u; q < m; q = q + 1u) {
        acted = acted || lambda[q] > 0.0;
    }
    return Filtered(u - dist, acted, h_min);
}

// Writes drone i's next state. A fixed-wing's eps_p, eps_v and vel_int are zero in both
// state buffers and never change, so only its a, b, c and lo are stored (and the loads of
// the others drop out): on lavapipe each field stored costs a loop over the lanes.
// The wake's downward speed at offset d = p_below - p_source (m) from a drone whose air moves
// at rel = (w - v)_xy (m/s) past it; 0 outside the wake (src/world/wake.rs `Wake::wake_speed`).
fn wake_speed(d: vec3<f32>, rel: vec2<f32>) -> f32 {
    let dz = -d.z;
    if (dz <= 0.0 || dz >= P.wake_z_end) {
        return 0.0;
    }
    // Beyond the lean's bound (half the depth, the skew cut) and three half-widths.
    let b = max(P.wake_r0, P.wake_spread * dz);
    let reach = 0.5 * dz + 3.0 * b;
    if (dot(d.xy, d.xy) >= reach * reach) {
        return 0.0;
    }
    let uc = P.wake_u0 * min(P.wake_zc / dz, 1.0);
    let skew = clamp(2.0 - 4.0 * length(rel) / uc, 0.0, 1.0);
    if (skew <= 0.0) {
        return 0.0;
    }
    var tau = dz / P.wake_u0;
    if (dz > P.wake_zc) {
        tau = (P.wake_zc + (dz * dz - P.wake_zc * P.wake_zc) / (2.0 * P.wake_zc)) / P.wake_u0;
    }
    let off = d.xy - rel * tau;
    let q = dot(off, off) / (b * b);
    if (q >= 9.0) {
        return 0.0;
    }
    let depth = min(4.0 * (1.0 - dz / P.wake_z_end), 1.0);
    return uc * exp(-0.6931472 * q) * skew * depth;
}

// The wakes are summed in fixed point, 2^-20 m/s (1e-6), so that the sum does not depend on
// the order `wake_scatter`'s atomics left the drones of a slot in: a run, and a world of
// many, are the same bits every time (src/world/wake.rs sums in f64, in index order).
const WAKE_FIXED: f32 = 1048576.0;

// The downward wind at drone i (at p) from every other drone of its world above it that has
// not failed, m/s: the slots of the cells that meet the box the wake reaches sideways around
// p and down onto it (at most 2 x 2 x 2 cells), each slot once (src/world/wake.rs
// `Wake::wake_at`, `CellGrid::above`).
fn wake_at(i: u32, p: vec3<f32>) -> f32 {
    let w = world_of(i);
    let reach = 0.5 * P.wake_z_end + 3.0 * max(P.wake_r0, P.wake_spread * P.wake_z_end);
    let lo = wake_cell_of(p - vec3<f32>(reach, reach, 0.0));
    let hi = min(wake_cell_of(p + vec3<f32>(reach, reach, P.wake_z_end)), lo + vec3<i32>(2));
    let t = P.grid_mask + 1u;
    var sum = 0u;
    var vis: Visited;
    for (var cz = lo.z; cz <= hi.z; cz = cz + 1) {
    for (var cy = lo.y; cy <= hi.y; cy = cy + 1) {
    for (var cx = lo.x; cx <= hi.x; cx = cx + 1) {
        let s = cbf_slot(vec3<i32>(cx, cy, cz), w);
        if (!first_visit(&vis, s)) {
            continue;
        }
        let st = wake_grid[t + s];
        let end = st + wake_grid[s];
        for (var k = st; k < end; k = k + 1u) {
            let e0 = wake_sorted[2u * k];
            if (e0.z <= p.z) {
                continue;
            }
            let j = bitcast<u32>(e0.w);
            let e1 = wake_sorted[2u * k + 1u];
            if (j == i || world_of(j) != w || e1.w != 0.0) {
                continue;
            }
            sum = sum + u32(round(wake_speed(p - e0.xyz, -e1.xy) * WAKE_FIXED));
        }
    }
    }
    }
    return f32(sum) / WAKE_FIXED;
}

// The electrical power of multirotor state s in wind `wind`, W; `grounded`: resting on the
// ground, disarmed (src/model/energy.rs `Power::power`).
fn power(s: State, wind: vec3<f32>, grounded: bool) -> f32 {
    if (grounded) {
        return 0.0;
    }
    let t = length(s.c.xyz);
    let air = length(s.b.xyz - wind);
    return P.energy_induced * t * sqrt(t) + P.energy_parasite * air * air * air
        + P.energy_climb * max(s.b.z, 0.0) + P.energy_avionics;
}

// Drone i's energy drawn over the period ending in state s, added in world[i].z_rate.w, J
// (src/sim/cpu/control.rs; `DroneWorld::energy_j`).
fn draw_energy(i: u32, s: State, wind: vec3<f32>) {
    if (VEHICLE == VEHICLE_MULTIROTOR) {
        let grounded = s.a.z + s.lo.z <= P.ground_z;
        world[i].z_rate.w = world[i].z_rate.w + P.dt * power(s, wind, grounded);
    }
}

fn store_state(i: u32, s: State) {
    if (VEHICLE == VEHICLE_FIXED_WING) {
        states_out[i].a = s.a;
        states_out[i].b = s.b;
        states_out[i].c = s.c;
        states_out[i].lo = s.lo;
    } else {
        states_out[i] = s;
    }
}

fn control(i: u32) -> Partial {
    var part = empty_partial();
    let w = world_of(i);
    let base = w * P.n;
    let li = i - base;
    let err = errs[i];
    let step = counter.first + counter.k;
    let failures = (WORLD & WORLD_FAILURES) != 0u;
    let links_on = (WORLD & WORLD_LINKS) != 0u;
    let fault = select(NONE, faults[i], failures);
    let is_failed = has_failed(fault, step);
    // Coupling through the live CSR neighbours.
    var de = vec3<f32>(0.0);
    var dedot = vec3<f32>(0.0);
    var h_edges = 0.0;
    var cohesion_sq = 0.0;
    for (var k = row_ptr[li]; k < row_ptr[li + 1u]; k = k + 1u) {
        let lj = col[k];
        let j = base + lj;
        var down = false;
        if (links_on) {
            let h = hash4(seeds[w] ^ SALT_LINK, min(li, lj), max(li, lj), step);
            let kw = w * P.nnz + k;
            if ((WORLD & WORLD_BURSTS) == 0u || step == 0u) {
                down = h < P.link_p;
            } else if (links[kw] != 0u) {
                down = h >= P.link_bg;
            } else {
                down = h < P.link_gb;
            }
            links[kw] = select(0u, 1u, down);
            part.dropped = part.dropped + select(0u, 1u, down);
        }
        if (down || is_failed || (failures && has_failed(faults[j], step))) {
            continue;
        }
        let a_ij = weight[k];
        // Field loads, not the whole struct: each is a gather across the SIMD lanes.
        let d = err.e.xyz - errs[j].e.xyz;
        de = de + a_ij * d;
        if (LAW == LAW_CB) {
            dedot = dedot + a_ij * (err.edot.xyz - errs[j].edot.xyz);
        }
        h_edges = h_edges + 0.25 * a_ij * dot(d, kc() * d);
        let db = err.eb.xyz - errs[j].eb.xyz;
        cohesion_sq = max(cohesion_sq, dot(db, db));
    }
    let s = states_in[i];
    let trig = vec2<f32>(err.e.w, err.edot.w);
    // The world's fields one by one (see errors.wgsl): the held wind, and the integrator
    // only where there is integral action.
    var wind = world[i].wind.xyz;
    if ((WORLD & WORLD_DOWNWASH) != 0u) {
        // The wakes of the drones above, added to the held wind (src/sim/cpu/control.rs).
        wind.z = wind.z - wake_at(i, wake_position(s));
        world[i].wind = vec4<f32>(wind, world[i].wind.w);
    }
    if (is_failed) {
        let next = failed_step(s, fault >> 30u, wind, trig);
        // A drone that hovers or lands still draws power; one that falls has its motors off.
        if ((fault >> 30u) == MODE_HOVER || (fault >> 30u) == MODE_LAND) {
            draw_energy(i, next, wind);
        }
        store_state(i, next);
        if (state_not_finite(next)) {
            part.nonfinite = li;
        }
        return part;
    }
    part.healthy = 1u;
    // The law, and how far the held commands (and the integrator's held rate) had drifted
    // from it (the ZOH mismatch, see src/control/integral.rs).
    let e1 = along(trig);
    var z = vec3<f32>(0.0);
    if (P.ki > 0.0) {
        z = world[i].z.xyz;
    }
    var u = law(err, de, dedot, e1, z);
    // The safety filter: the law's command where no barrier is threatened.
    var filtered = false;
    let u_law = u;
    // A drone resting on the ground is not filtered (src/sim/cpu/control.rs).
    let grounded = VEHICLE == VEHICLE_MULTIROTOR && s.a.z + s.lo.z <= P.ground_z;
    if ((WORLD & WORLD_FILTER) != 0u && !grounded) {
        // No matched disturbance: the autopilot's integrator cancels the wind.
        // In the filter's coordinates and back (src/control/cbf.rs `cbf`, `to_kept`).
        let zs = vec3<f32>(1.0, 1.0, P.cbf_zs);
        let f = cbf(i, u * zs, vec3<f32>(0.0));
        u = select(f.u / zs, u, all(f.u == u * zs));
        filtered = f.acted;
        part.barrier_min = f.h_min;
    }
    let shift_e = vec3<f32>(P.shift_e_x, P.shift_e_y, P.shift_e_z);
    let shift_s = vec3<f32>(P.shift_s_x, P.shift_s_y, P.shift_s_z);
    let shift_z = vec3<f32>(P.shift_z_x, P.shift_z_y, P.shift_z_z);
    let grad = kp() * (err.e.xyz - shift_e) + kc() * de;
    let m = err.edot.xyz + P.ki * z - shift_s;
    var delta0 = 0.0;
    if (step > 0u) {
        let delta = held_accel(s, trig, wind) - u_law;
        delta0 = length(delta);
        part.edot_delta = sqrt(dot(m, m) * dot(delta, delta));
        if (P.ki > 0.0) {
            let dz = world[i].z_rate.xyz - P.ki * grad;
            let hz = P.ki * m + (z - shift_z);
            part.edot_delta = part.edot_delta + sqrt(dot(hz, hz) * dot(dz, dz));
        }
    }
    // Rounding allowance of H_d: its gradient times the rounding of the errors (round_h in
    // eb.w, round_hdot in hddot_d.w: the control point's, relative to the leader, and the
    // reference's, scaled in the errors pass).
    part.h_round = 4.0 * P.eps * (length(grad) * err.eb.w + length(m) * err.hddot_d.w);
    // Input map, then the integrator: its rate held over the period (z continuous,
    // piecewise linear), and held still (conditional integration, no wind-up) while the
    // command saturates or is filtered, the stiffness demand is beyond the vehicle's integral
    // range (src/model `integral_range`), or the drone rests on the ground.
    // The multirotor's control point is its body: e - eb is the estimate's error.
    let cmd = input_map(s, trig, u, err.e.xyz - err.eb.xyz, wind, grounded || filtered);
    if (P.ki > 0.0) {
        let beyond = length(grad) > P.ki_range;
        let rate = select(P.ki * grad, vec3<f32>(0.0), grounded || cmd.saturated || filtered || beyond);
        world[i].z = vec4<f32>(z + P.dt * rate, world[i].z.w);
        world[i].z_rate = vec4<f32>(rate, world[i].z_rate.w);
        part.h_d = 0.5 * dot(z - shift_z, z - shift_z);
    }
    // The plant over one period under the drone's wind.
    var next = integrate(cmd.s, cmd.cmd, trig, wind, cmd.u_sp);
    // Ground contact (src/model `ground_contact`): a multirotor rests on the ground and its
    // setpoints restart from its estimate.
    if (VEHICLE == VEHICLE_MULTIROTOR && next.s.a.z + next.s.lo.z < P.ground_z) {
        next.s.a.z = P.ground_z;
        next.s.lo.z = 0.0;
        next.s.b = vec4<f32>(0.0);
        next.s.eps_p = vec4<f32>(err.e.xyz - err.eb.xyz, 0.0);
        next.s.eps_v = vec4<f32>(0.0);
        next.clamped = true;
    }
    // The energy drawn over the period, at the power of its end.
    draw_energy(i, next.s, wind);
    // The lagged multirotor's mismatch at the period's end too (src/sim/cpu/control.rs).
    if (VEHICLE == VEHICLE_MULTIROTOR && step > 0u) {
        let delta1 = length(held_accel(next.s, trig, wind) - u_law);
        let dmax = max(delta0, delta1);
        let m_max = length(m) + P.dt * (length(u_law - err.hddot_d.xyz) + dmax);
        part.edot_delta = part.edot_delta + m_max * dmax - length(m) * delta0;
    }
    store_state(i, next.s);
    // Reductions.
    let es = err.e.xyz - shift_e;
    part.h_d = part.h_d + 0.5 * dot(es, kp() * es) + 0.5 * dot(m, m) + h_edges;
    let eb2 = dot(err.eb.xyz, err.eb.xyz);
    part.e_max_sq = eb2;
    part.e_sq_sum = eb2;
    part.cohesion_sq = cohesion_sq;
    let rate = cmd.change / P.dt;
    part.cmd_rate_sum = rate;
    part.cmd_rate_sq_sum = rate * rate;
    part.saturated = select(0u, 1u, cmd.saturated || next.clamped || filtered);
    part.filtered = select(0u, 1u, filtered);
    if (state_not_finite(next.s)) {
        part.nonfinite = li;
    }
    return part;
}

@compute @workgroup_size(256)
fn main(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
) {
    var part = empty_partial();
    if (gid.x < P.n * P.worlds) {
        part = control(gid.x);
    }
    if (P.worlds > 1u) {
        if (gid.x < P.n * P.worlds) {
            drone_parts[gid.x] = part;
        }
        return;
    }
    // Two-level reduction (two barriers: each costs a full pass over the workgroup on
    // CPU implementations such as lavapipe).
    wg[li] = part;
    workgroupBarrier();
    if (li < 32u) {
        var acc = wg[li];
        for (var k = li + 32u; k < WG; k = k + 32u) {
            acc = combine(acc, wg[k]);
        }
        wg[li] = acc;
    }
    workgroupBarrier();
    if (li == 0u) {
        var acc = wg[0];
        for (var k = 1u; k < 32u; k = k + 1u) {
            acc = combine(acc, wg[k]);
        }
        partials[wid.x] = acc;
    }
}
