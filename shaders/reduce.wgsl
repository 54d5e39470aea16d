// The `reduce` pass: combines the control pass's per-workgroup partials into the step's
// record and advances the step counter (time moves on the GPU, nothing is uploaded per step).
// Mirrors the fold over chunk partials in src/sim/cpu/mod.rs.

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
    wg[li] = acc;
    workgroupBarrier();
    for (var stride = WG / 2u; stride > 0u; stride = stride >> 1u) {
        if (li < stride) {
            wg[li] = combine(wg[li], wg[li + stride]);
        }
        workgroupBarrier();
    }
    if (li == 0u) {
        records[counter.k] = wg[0];
        counter.k = counter.k + 1u;
    }
}
