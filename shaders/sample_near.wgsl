// A sample on the GPU, step 4: each drone's closest partner of higher index within the
// search radius (the 27 cells around it), its altitude and (multirotors, when asked) its
// speeds and acceleration, and its move since the previous sample's position (`prev_in`;
// this sample's goes to `prev_out`), folded into the workgroup's share (src/sim/sample.rs).
// Twin: src/sim/cpu/sampling.rs `sample_now` (src/sim/gpu/kernels.rs TWINS).

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> sp: SampleParams;
@group(0) @binding(2) var<storage, read> states: array<State>;
@group(0) @binding(3) var<storage, read> grid: array<u32>;
@group(0) @binding(4) var<storage, read> sorted: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> faults: array<u32>;
@group(0) @binding(6) var<storage, read> world: array<WorldState>;
@group(0) @binding(7) var<storage, read_write> partials: array<SamplePartial>;
// Positions at the previous sample and at this one, as (a, 0), (lo, 0).
@group(0) @binding(8) var<storage, read> prev_in: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read_write> prev_out: array<vec4<f32>>;

var<workgroup> wg: array<SamplePartial, 256>;

fn near(i: u32) -> SamplePartial {
    var part = empty_sample();
    let s = states[i];
    let r = sample_radius(states[sp.hint_i], states[sp.hint_j], sp.cap);
    let c = sample_cell(s, sample_side(r));
    let t = P.grid_mask + 1u;
    // Strictly closer than r; ties by the partner's index.
    var best_d2 = r * r;
    // Each slot once (27 cells may hash to fewer slots); the bit mask makes the check of
    // those seen rare.
    var seen: array<u32, 27>;
    var ns = 0u;
    var bits = 0u;
    for (var d = 0; d < 27; d = d + 1) {
        let slot = cbf_slot(c + vec3<i32>(d % 3 - 1, (d / 3) % 3 - 1, d / 9 - 1), 0u);
        let bit = 1u << (slot & 31u);
        var dup = false;
        if ((bits & bit) != 0u) {
            for (var q = 0u; q < ns; q = q + 1u) {
                dup = dup || seen[q] == slot;
            }
        }
        if (dup) {
            continue;
        }
        bits = bits | bit;
        seen[ns] = slot;
        ns = ns + 1u;
        let st = grid[t + slot];
        let end = st + grid[slot];
        for (var k = st; k < end; k = k + 1u) {
            let e0 = sorted[2u * k];
            let j = bitcast<u32>(e0.w);
            if (j <= i) {
                continue;
            }
            // The double-float difference: exact to the f32 rounding of the difference.
            let dp = (s.a.xyz - e0.xyz) + (s.lo.xyz - sorted[2u * k + 1u].xyz);
            let d2 = dot(dp, dp);
            if (d2 < best_d2 || (d2 == best_d2 && part.pair.i != NONE && j < part.pair.j)) {
                best_d2 = d2;
                part.pair = Pick(d2, 0.0, i, j);
            }
        }
    }
    // Every drone's move (failed ones too: they collide), the double-float difference.
    let dm = (s.a.xyz - prev_in[2u * i].xyz) + (s.lo.xyz - prev_in[2u * i + 1u].xyz);
    part.moved = Pick(dot(dm, dm), 0.0, i, NONE);
    prev_out[2u * i] = vec4<f32>(s.a.xyz, 0.0);
    prev_out[2u * i + 1u] = vec4<f32>(s.lo.xyz, 0.0);
    // The uniform's bit, not WORLD: a sample runs once per many steps, so its kernels are
    // not compiled again when a collision switches the failures on (src/sim/gpu/step.rs).
    let failures = (P.world & WORLD_FAILURES) != 0u;
    if (failures && has_failed(faults[i], sp.step)) {
        return part;
    }
    // Altitudes as double-floats: (a.z, lo.z) orders as the f64 altitude does.
    if (s.a.z == s.a.z) {
        part.top = Pick(s.a.z, s.lo.z, i, NONE);
        part.bottom = part.top;
    }
    if (sp.kinematics != 0u) {
        let v = s.b.xyz;
        let a = mr_accel(v, s.c.xyz, world[i].wind.xyz);
        // Only values above the maxima's start (0), as src/sim/sample.rs offers them; the
        // acceleration always (in f32 a drone at rest has none, in f64 the rounding of g),
        // the host keeping it only where its value is above 0.
        let vals = vec4<f32>(v.x * v.x + v.y * v.y, v.z, -v.z, dot(a, a));
        if (vals.x > 0.0) {
            part.speed_h = Pick(vals.x, 0.0, i, NONE);
        }
        if (vals.y > 0.0) {
            part.climb = Pick(vals.y, 0.0, i, NONE);
        }
        if (vals.z > 0.0) {
            part.descent = Pick(vals.z, 0.0, i, NONE);
        }
        if (vals.w == vals.w) {
            part.accel = Pick(vals.w, 0.0, i, NONE);
        }
    }
    return part;
}

@compute @workgroup_size(256)
fn main(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
) {
    var part = empty_sample();
    if (gid.x < P.n) {
        part = near(gid.x);
    }
    // Two levels, as in `control`.
    wg[li] = part;
    workgroupBarrier();
    if (li < 32u) {
        var acc = wg[li];
        for (var k = li + 32u; k < WG; k = k + 32u) {
            acc = combine_sample(acc, wg[k]);
        }
        wg[li] = acc;
    }
    workgroupBarrier();
    if (li == 0u) {
        var acc = wg[0];
        for (var k = 1u; k < 32u; k = k + 1u) {
            acc = combine_sample(acc, wg[k]);
        }
        partials[wid.x] = acc;
    }
}
