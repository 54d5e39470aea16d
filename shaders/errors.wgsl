// The `errors` pass: every drone's wind and position estimate, its reference and its
// tracking errors at one control instant. Mirrors src/sim/cpu/errors.rs.
// Twin: src/sim/cpu/errors.rs `errors` (src/sim/gpu/kernels.rs TWINS).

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
// Each drone's position-error event bits (src/world/position.rs PositionError::members).
@group(0) @binding(10) var<storage, read> members: array<u32>;
// Each world's seed of the counter-based draws.
@group(0) @binding(11) var<storage, read> seeds: array<u32>;

// The turbulence at q = p - shift (src/world/wind.rs `Turbulence::at`): the u/v set's
// modes, then the w set's, each `(k, 0)` in cycles/m and its cosine/sine coefficients;
// world w's modes start at `w 2 MODES MODE_F32`.
fn turbulence(q: vec3<f32>, w: u32) -> vec3<f32> {
    var out = vec3<f32>(0.0);
    for (var n = 0u; n < 2u * MODES; n = n + 1u) {
        let m = (w * 2u * MODES + n) * MODE_F32;
        let turns = dot(vec3<f32>(turb[m], turb[m + 1u], turb[m + 2u]), q);
        // The phase's fraction of a turn, centred: sin and cos on [-pi, pi].
        let a = 6.2831853 * (turns - round(turns));
        let cs = cos(a);
        let sn = sin(a);
        if (n < MODES) {
            out.x = out.x + turb[m + 4u] * cs + turb[m + 5u] * sn;
            out.y = out.y + turb[m + 6u] * cs + turb[m + 7u] * sn;
        } else {
            out.z = out.z + turb[m + 4u] * cs + turb[m + 5u] * sn;
        }
    }
    return out;
}

// The mean wind's factor at height z above the ground (src/world/wind.rs
// `WindProfile::factor`).
fn profile_factor(z: f32) -> f32 {
    return pow(max(z, 1.0 /* PROFILE_FLOOR_M */) / P.profile_measured_at_m, P.profile_alpha);
}

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= P.n * P.worlds) {
        return;
    }
    let w = world_of(i);
    let li = i - w * P.n;
    let step = counter.first + counter.k;
    let fk = counter.k * P.worlds + w;
    let f = frames[fk];
    let o = offsets[f.keys.x + li].xyz;
    let goal = offsets[f.keys.y + li];
    let b = frames[fk].blend[u32(goal.w)];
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
            turb = turbulence(p0 - f.shift.xyz, w);
        }
        // With position error noise.w is stored beside the noise below, in one store.
        if ((WORLD & WORLD_POSITION) == 0u) {
            world[i].noise.w = turb.y;
        }
        world[i].z.w = turb.z;
    }
    var wind = f.wind.xyz + turb;
    if (P.profile_measured_at_m > 0.0) {
        let z = s.a.z + s.lo.z - P.ground_z;
        wind = wind + (profile_factor(z) - 1.0) * f.mean.xyz;
    }
    world[i].wind = vec4<f32>(wind, turb.x);
    // The estimate the controller sees: its own error plus the common part.
    var est = vec3<f32>(0.0);
    var own = vec3<f32>(0.0);
    if ((WORLD & WORLD_POSITION) != 0u) {
        // src/world/position.rs PositionError::next: an event's members draw anew at its
        // first step and follow its recursion; at the base law when it ends.
        let xi = gauss3(seeds[w], li, step, STREAM_NOISE);
        var bits = 0u;
        if ((f.keys.z | f.keys.w) != 0u) {
            bits = members[i];
        }
        let in_event = (bits & f.keys.z) != 0u;
        let fix_back = (bits & f.keys.w) != 0u;
        var noise = P.noise_sigma * xi;
        if (in_event) {
            if (f.event.w > 0.5) {
                noise = f.event.z * xi;
            } else {
                noise = f.event.x * world[i].noise.xyz + f.event.y * xi;
            }
        } else if (step > 0u && !fix_back) {
            noise = P.noise_a * world[i].noise.xyz + P.noise_b * xi;
        }
        world[i].noise = vec4<f32>(noise, turb.y);
        own = noise;
        if (in_event) {
            own = noise + f.event_common.xyz;
        }
        est = own + f.common_error.xyz;
    }
    if ((WORLD & WORLD_FILTER) != 0u) {
        // In the filter's coordinates, z scaled (src/control/cbf.rs `to_kept`).
        let zs = vec3<f32>(1.0, 1.0, P.cbf_zs);
        let ps = (s.a.xyz + s.lo.xyz + own) * zs;
        sense[2u * i] = vec4<f32>(ps, 0.0);
        sense[2u * i + 1u] = vec4<f32>(s.b.xyz * zs, 0.0);
        atomicAdd(&grid[cbf_slot(cbf_cell(ps), w)], 1u);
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
