// The `reduce` pass where worlds share workgroups (P.worlds > 1), step 2: one invocation a
// world folds its lanes (`reduce_lanes`) into its record of the step, records[k K + w],
// and the step counter advances once every world has read it. One workgroup (at most WG
// worlds). Mirrors the fold over chunk partials in src/sim/cpu/mod.rs.
// Twin: src/sim/cpu/mod.rs `reduce_step` (src/sim/gpu/kernels.rs TWINS).

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read_write> counter: Counter;
@group(0) @binding(2) var<storage, read> lane_parts: array<Partial>;
@group(0) @binding(3) var<storage, read_write> records: array<Partial>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_index) w: u32) {
    let k = counter.k;
    if (w < P.worlds) {
        var acc = empty_partial();
        for (var l = 0u; l < P.world_groups; l = l + 1u) {
            acc = combine(acc, lane_parts[w * P.world_groups + l]);
        }
        records[k * P.worlds + w] = acc;
    }
    // Every world has read the counter before it moves on.
    storageBarrier();
    if (w == 0u) {
        counter.k = k + 1u;
    }
}
