// The `errors` pass: every drone's wind and position estimate, its reference and its
// tracking errors at one control instant. Mirrors src/sim/cpu/errors.rs.

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> counter: Counter;
@group(0) @binding(2) var<storage, read> frames: array<Frame>;
@group(0) @binding(3) var<storage, read> offsets: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> states: array<State>;
@group(0) @binding(5) var<storage, read_write> errs: array<DroneError>;
@group(0) @binding(6) var<storage, read_write> world: array<WorldState>;
@group(0) @binding(7) var<storage, read> turb: array<f32>;
// What the safety filter senses (p + own position error, v), and the grid's slot counts.
@group(0) @binding(8) var<storage, read_write> sense: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read_write> grid: array<atomic<u32>>;

fn wrap(v: f32) -> i32 {
    return ((i32(v) % GRID) + GRID) % GRID;
}

fn node(x: i32, y: i32, z: i32) -> u32 {
    return u32((z * GRID + y) * GRID + x);
}

// Trilinear interpolation of the periodic turbulence grids (src/world/wind.rs `trilinear`):
// the (u, v) grid of spacing dx_uv at q_uv, the w grid of spacing dx_w at q_w.
fn turbulence(q_uv: vec3<f32>, q_w: vec3<f32>) -> vec3<f32> {
    let n3 = u32(GRID * GRID * GRID);
    var out = vec3<f32>(0.0);
    for (var g = 0u; g < 2u; g = g + 1u) {
        var q = q_uv / P.turb_dx_uv;
        if (g == 1u) {
            q = q_w / P.turb_dx_w;
        }
        let f = floor(q);
        let t = q - f;
        let x0 = wrap(f.x);
        let y0 = wrap(f.y);
        let z0 = wrap(f.z);
        let x1 = (x0 + 1) % GRID;
        let y1 = (y0 + 1) % GRID;
        let z1 = (z0 + 1) % GRID;
        var acc = vec2<f32>(0.0);
        for (var c = 0; c < 4; c = c + 1) {
            let z = select(z0, z1, (c & 2) != 0);
            let y = select(y0, y1, (c & 1) != 0);
            let wz = select(1.0 - t.z, t.z, (c & 2) != 0);
            let wy = select(1.0 - t.y, t.y, (c & 1) != 0);
            let a = node(x0, y, z);
            let b = node(x1, y, z);
            if (g == 0u) {
                let va = vec2<f32>(turb[2u * a], turb[2u * a + 1u]);
                let vb = vec2<f32>(turb[2u * b], turb[2u * b + 1u]);
                acc = acc + wz * wy * ((1.0 - t.x) * va + t.x * vb);
            } else {
                acc.x = acc.x + wz * wy * ((1.0 - t.x) * turb[2u * n3 + a] + t.x * turb[2u * n3 + b]);
            }
        }
        if (g == 0u) {
            out.x = acc.x;
            out.y = acc.y;
        } else {
            out.z = acc.x;
        }
    }
    return out;
}

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= P.n) {
        return;
    }
    let step = counter.first + counter.k;
    let f = frames[counter.k];
    let o = offsets[f.keys.x + i].xyz;
    let goal = offsets[f.keys.y + i];
    let b = frames[counter.k].blend[u32(goal.w)];
    let r = reference(f, o, goal.xyz - o, b);
    let cr = control_reference(P, r);
    let s = states[i];
    // prepare: the fixed-wing's sin / cos psi
    let trig = sin_cos(P, s.a.w, s.lo.w);
    // Body position relative to the leader: the double-float difference, nearly exact.
    let p = (s.a.xyz - f.p.xyz) + (s.lo.xyz - f.p_lo.xyz);
    // The wind at the true position (relative to the origin), held over the period (the
    // turbulence sampled every turb_every steps, held in between in wind.w, noise.w and
    // z.w). The world's fields are loaded and stored one by one, only where this world
    // has them: on lavapipe each field a drone loads or stores costs a loop over the lanes.
    var turb = vec3<f32>(0.0);
    if ((WORLD & WORLD_TURBULENCE) != 0u) {
        turb = vec3<f32>(world[i].wind.w, world[i].noise.w, world[i].z.w);
        if (step % P.turb_every == 0u) {
            let p0 = s.a.xyz + s.lo.xyz;
            turb = turbulence(p0 - f.shift_uv.xyz, p0 - f.shift_w.xyz);
        }
        // With position error noise.w is stored beside the noise below, in one store.
        if ((WORLD & WORLD_POSITION) == 0u) {
            world[i].noise.w = turb.y;
        }
        world[i].z.w = turb.z;
    }
    let wind = f.wind.xyz + turb;
    world[i].wind = vec4<f32>(wind, turb.x);
    // The estimate the controller sees: its own error plus the common part.
    var est = vec3<f32>(0.0);
    var own = vec3<f32>(0.0);
    if ((WORLD & WORLD_POSITION) != 0u) {
        let xi = gauss3(P.seed, i, step, STREAM_NOISE);
        var noise = P.noise_sigma * xi;
        if (step > 0u) {
            noise = P.noise_a * world[i].noise.xyz + P.noise_b * xi;
        }
        world[i].noise = vec4<f32>(noise, turb.y);
        own = noise;
        est = noise + f.common_error.xyz;
    }
    if ((WORLD & WORLD_FILTER) != 0u) {
        let ps = s.a.xyz + s.lo.xyz + own;
        sense[2u * i] = vec4<f32>(ps, 0.0);
        sense[2u * i + 1u] = vec4<f32>(s.b.xyz, 0.0);
        atomicAdd(&grid[cbf_slot(cbf_cell(ps))], 1u);
    }
    var hp = control_point(P, p, s, trig);
    if (VEHICLE == VEHICLE_FIXED_WING) {
        hp[1] = hp[1] + wind;
    }
    let ref_round = rounding(o, goal.xyz - o, b);
    errs[i] = DroneError(
        vec4<f32>(hp[0] + est - cr.h, trig.x),
        vec4<f32>(hp[1] - cr.hdot, trig.y),
        vec4<f32>(p - r.p, length(hp[0]) + ref_round.x),
        vec4<f32>(cr.hddot, length(hp[1]) + ref_round.y),
    );
}
