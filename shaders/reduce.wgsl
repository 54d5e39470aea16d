// The `reduce` pass: combines the control pass's per-workgroup partials into the step's
// record and advances the step counter (time moves on the GPU, nothing is uploaded per step).
// Mirrors the fold over chunk partials in src/sim/cpu/mod.rs.
// Twin: src/sim/cpu/mod.rs `reduce_step` (src/sim/gpu/kernels.rs TWINS).

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read_write> counter: Counter;
@group(0) @binding(2) var<storage, read> partials: array<Partial>;
@group(0) @binding(3) var<storage, read_write> records: array<Partial>;

var<workgroup> wg: array<Partial, 256>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_index) li: u32) {
    var acc = empty_partial();
    for (var g = li; g < P.n_groups; g = g + WG) {
        acc = combine(acc, partials[g]);
    }
    // Two levels, as in `control`: two barriers, not a tree's eight (each barrier costs a
    // full pass over the workgroup on CPU implementations such as lavapipe).
    wg[li] = acc;
    workgroupBarrier();
    if (li < 32u) {
        var a = wg[li];
        for (var k = li + 32u; k < WG; k = k + 32u) {
            a = combine(a, wg[k]);
        }
        wg[li] = a;
    }
    workgroupBarrier();
    if (li == 0u) {
        var a = wg[0];
        for (var k = 1u; k < 32u; k = k + 1u) {
            a = combine(a, wg[k]);
        }
        records[counter.k] = a;
        counter.k = counter.k + 1u;
    }
}
