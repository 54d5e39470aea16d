// The `control` pass's entry point where the device has subgroup operations (wgpu's
// SUBGROUP feature): each subgroup folds its invocations' partials with subgroup
// arithmetic, its first invocation writes one slot, and one barrier later the workgroup's
// first invocation folds those slots: one barrier, not two (src/sim/gpu/kernels.rs).
// Twin: src/sim/cpu/control.rs `control` (src/sim/gpu/kernels.rs TWINS).

fn subgroup_partial(p: Partial) -> Partial {
    return Partial(subgroupAdd(p.h_d), subgroupAdd(p.edot_delta), subgroupMax(p.e_max_sq),
        subgroupAdd(p.e_sq_sum), subgroupMax(p.cohesion_sq), subgroupAdd(p.cmd_rate_sum),
        subgroupAdd(p.cmd_rate_sq_sum), subgroupAdd(p.h_round), subgroupAdd(p.saturated),
        subgroupMin(p.nonfinite), subgroupAdd(p.dropped), subgroupAdd(p.healthy),
        subgroupAdd(p.filtered), subgroupMin(p.barrier_min), 0u, 0u);
}

@compute @workgroup_size(256)
fn main(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(subgroup_invocation_id) sli: u32,
    @builtin(subgroup_id) sid: u32,
    @builtin(num_subgroups) nsg: u32,
) {
    var part = empty_partial();
    if (gid.x < P.n * P.worlds) {
        part = control(gid.x);
    }
    if (P.worlds > 1u) {
        if (gid.x < P.n * P.worlds) {
            drone_parts[gid.x] = part;
        }
        return;
    }
    let s = subgroup_partial(part);
    if (sli == 0u) {
        wg[sid] = s;
    }
    workgroupBarrier();
    if (li == 0u) {
        var acc = wg[0];
        for (var k = 1u; k < nsg; k = k + 1u) {
            acc = combine(acc, wg[k]);
        }
        partials[wid.x] = acc;
    }
}
