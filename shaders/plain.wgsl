// The `gpu-plain` baseline of `swarmlight bench` (src/sim/gpu/plain.rs): the fixed-wing PH
// step at its plainest, to measure what the full step (errors.wgsl, control.wgsl, reduce.wgsl)
// costs beyond it. Two kernels per step, f32 throughout (no double-floats), a line leader,
// no world, faults, integral action, filter or reductions: `plain_errors` (reference, hand
// point, errors), then `plain_control` (CSR coupling, the PH law, the input map, RK4).
// Self-contained: it does not include common.wgsl.
// Twin: none: bench's GPU baseline, the plainest fixed-wing step; what it is measured against is the full step, not a CPU function (src/sim/gpu/kernels.rs TWINS).

struct Plain {
    // drones, steps in the batch (unused), 0, 0
    n: u32, _pad0: u32, _pad1: u32, _pad2: u32,
    // (t s, dt s, hand distance L m, 0)
    clock: vec4<f32>,
    // leader start (m), and velocity (m/s)
    start: vec4<f32>,
    vel: vec4<f32>,
    // gains: kp (xyz), kc (xyz), (r_along, r_cross, r_z, 0)
    kp: vec4<f32>,
    kc: vec4<f32>,
    r: vec4<f32>,
    // vehicle: (k_v, k_psi, k_omega, k_z), (v_min, v_max, a_max, climb_max)
    fw: vec4<f32>,
    lim: vec4<f32>,
}

// a = (x, y, z, psi), b = (V, omega, w, psi_c), c = (V_c, psidot_c, w_c, 0)
struct PlainState { a: vec4<f32>, b: vec4<f32>, c: vec4<f32> }
// e (xyz) with sin psi in w, edot (xyz) with cos psi in w
struct PlainError { e: vec4<f32>, edot: vec4<f32> }

@group(0) @binding(0) var<uniform> P: Plain;
@group(0) @binding(1) var<storage, read> offsets: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> row_ptr: array<u32>;
@group(0) @binding(3) var<storage, read> col: array<u32>;
@group(0) @binding(4) var<storage, read> weight: array<f32>;
@group(0) @binding(5) var<storage, read> states_in: array<PlainState>;
@group(0) @binding(6) var<storage, read_write> states_out: array<PlainState>;
@group(0) @binding(7) var<storage, read_write> errs: array<PlainError>;

@compute @workgroup_size(256)
fn plain_errors(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= P.n) { return; }
    let s = states_in[i];
    let l = P.clock.z;
    // Reference of a straight-line leader; the desired hand point leads by L along it.
    let rp = P.start.xyz + P.clock.x * P.vel.xyz + offsets[i].xyz;
    let hhat = normalize(vec3<f32>(P.vel.x, P.vel.y, 0.0));
    let sn = sin(s.a.w);
    let cs = cos(s.a.w);
    let h = s.a.xyz + vec3<f32>(l * cs, l * sn, 0.0);
    let hdot = vec3<f32>(s.b.x * cs - l * s.b.y * sn, s.b.x * sn + l * s.b.y * cs, s.b.z);
    errs[i] = PlainError(vec4<f32>(h - (rp + l * hhat), sn), vec4<f32>(hdot - P.vel.xyz, cs));
}

fn plain_deriv(a: vec4<f32>, b: vec4<f32>, c: vec4<f32>) -> array<vec4<f32>, 2> {
    let sn = sin(a.w);
    let cs = cos(a.w);
    let om_dot = P.fw.y * (b.w - a.w) + P.fw.z * (c.y - b.y);
    return array<vec4<f32>, 2>(
        vec4<f32>(b.x * cs, b.x * sn, b.z, b.y),
        vec4<f32>(P.fw.x * (c.x - b.x), om_dot, P.fw.w * (c.z - b.z), c.y),
    );
}

@compute @workgroup_size(256)
fn plain_control(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= P.n) { return; }
    let err = errs[i];
    var de = vec3<f32>(0.0);
    for (var k = row_ptr[i]; k < row_ptr[i + 1u]; k = k + 1u) {
        de = de + weight[k] * (err.e.xyz - errs[col[k]].e.xyz);
    }
    var s = states_in[i];
    let sn = err.e.w;
    let cs = err.edot.w;
    let l = P.clock.z;
    // The PH law (no feed-forward on a straight line) with the along / cross damping.
    let ed = err.edot.xyz;
    let along = cs * ed.x + sn * ed.y;
    let cross = -sn * ed.x + cs * ed.y;
    let damp = vec3<f32>(
        P.r.x * along * cs - P.r.y * cross * sn,
        P.r.x * along * sn + P.r.y * cross * cs,
        P.r.z * ed.z,
    );
    let u = -P.kp.xyz * err.e.xyz - P.kc.xyz * de - damp;
    // The input map (src/model/fixed_wing.rs `input_map`).
    let v_dot = clamp(cs * u.x + sn * u.y + l * s.b.y * s.b.y, -P.lim.z, P.lim.z);
    let v_c = clamp(s.b.x + v_dot / P.fw.x, P.lim.x, P.lim.y);
    let om_dot = (-sn * u.x + cs * u.y - s.b.x * s.b.y) / l;
    let psi_dot_c = (om_dot + P.fw.z * s.b.y - P.fw.y * (s.b.w - s.a.w)) / P.fw.z;
    let w_c = clamp(s.b.z + u.z / P.fw.w, -P.lim.w, P.lim.w);
    s.c = vec4<f32>(v_c, psi_dot_c, w_c, 0.0);
    // RK4 over one period.
    let dt = P.clock.y;
    let k1 = plain_deriv(s.a, s.b, s.c);
    let k2 = plain_deriv(s.a + 0.5 * dt * k1[0], s.b + 0.5 * dt * k1[1], s.c);
    let k3 = plain_deriv(s.a + 0.5 * dt * k2[0], s.b + 0.5 * dt * k2[1], s.c);
    let k4 = plain_deriv(s.a + dt * k3[0], s.b + dt * k3[1], s.c);
    s.a = s.a + dt / 6.0 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]);
    var b = s.b + dt / 6.0 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1]);
    b.x = clamp(b.x, P.lim.x, P.lim.y);
    b.z = clamp(b.z, -P.lim.w, P.lim.w);
    s.b = b;
    states_out[i] = s;
}
