// The `errors` pass: every drone's reference and tracking errors at one control instant.
// Mirrors src/sim/cpu/errors.rs.

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> counter: Counter;
@group(0) @binding(2) var<storage, read> frames: array<Frame>;
@group(0) @binding(3) var<storage, read> offsets: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> states: array<State>;
@group(0) @binding(5) var<storage, read_write> errs: array<DroneError>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= P.n) {
        return;
    }
    let f = frames[counter.k];
    let o = offsets[f.keys.x + i].xyz;
    let r = reference(f, o, offsets[f.keys.y + i].xyz - o);
    let cr = control_reference(P, r);
    let s = states[i];
    // prepare: the fixed-wing's sin / cos psi
    let trig = sin_cos(P, s.a.w, s.lo.w);
    // Body position relative to the leader: the double-float difference, nearly exact.
    let p = (s.a.xyz - f.p.xyz) + (s.lo.xyz - f.p_lo.xyz);
    let hp = control_point(P, p, s, trig);
    errs[i] = DroneError(
        vec4<f32>(hp[0] - cr.h, trig.x),
        vec4<f32>(hp[1] - cr.hdot, trig.y),
        vec4<f32>(p - r.p, length(hp[0])),
        vec4<f32>(cr.hddot, length(hp[1])),
    );
}
