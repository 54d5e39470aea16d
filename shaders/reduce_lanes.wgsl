// The `reduce` pass where worlds share workgroups (P.worlds > 1), step 1: each lane of
// LANE drones of one world folds their partials, in drone order, into lane_parts[w L + l]
// (L = P.world_groups lanes a world). Mirrors the fold over chunk partials in
// src/sim/cpu/mod.rs; `reduce_worlds` folds the lanes.
// Twin: src/sim/cpu/mod.rs `reduce_step` (src/sim/gpu/kernels.rs TWINS).

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> drone_parts: array<Partial>;
@group(0) @binding(2) var<storage, read_write> lane_parts: array<Partial>;


@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let t = gid.x;
    if (t >= P.world_groups * P.worlds) {
        return;
    }
    let w = t / P.world_groups;
    let first = (t - w * P.world_groups) * LANE;
    let last = min(first + LANE, P.n);
    var acc = empty_partial();
    for (var i = first; i < last; i = i + 1u) {
        acc = combine(acc, drone_parts[w * P.n + i]);
    }
    lane_parts[t] = acc;
}
