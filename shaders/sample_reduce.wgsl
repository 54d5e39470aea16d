// A sample on the GPU, step 5: the workgroups' shares folded into the sample, and the state
// (and wind) of each drone it names copied beside it, so the host measures each value in
// f64 from those few drones and reads nothing else back.
// Twin: src/sim/cpu/sampling.rs `sample_now` (src/sim/gpu/kernels.rs TWINS).

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> partials: array<SamplePartial>;
@group(0) @binding(2) var<storage, read> states: array<State>;
@group(0) @binding(3) var<storage, read> world: array<WorldState>;
@group(0) @binding(4) var<storage, read_write> result: SampleResult;

struct SampleResult {
    part: SamplePartial,
    states: array<State, 8>,
    winds: array<vec4<f32>, 8>,
}

var<workgroup> wg: array<SamplePartial, 256>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_index) li: u32) {
    var acc = empty_sample();
    for (var g = li; g < P.n_groups; g = g + WG) {
        acc = combine_sample(acc, partials[g]);
    }
    wg[li] = acc;
    workgroupBarrier();
    if (li < 32u) {
        var a = wg[li];
        for (var k = li + 32u; k < WG; k = k + 32u) {
            a = combine_sample(a, wg[k]);
        }
        wg[li] = a;
    }
    workgroupBarrier();
    if (li == 0u) {
        var a = wg[0];
        for (var k = 1u; k < 32u; k = k + 1u) {
            a = combine_sample(a, wg[k]);
        }
        result.part = a;
        let named = array<u32, 8>(a.pair.i, a.pair.j, a.top.i, a.bottom.i, a.speed_h.i,
            a.climb.i, a.descent.i, a.accel.i);
        for (var k = 0u; k < 8u; k = k + 1u) {
            let d = min(named[k], P.n - 1u);
            result.states[k] = states[d];
            result.winds[k] = world[d].wind;
        }
    }
}
