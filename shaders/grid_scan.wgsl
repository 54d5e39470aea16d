// The safety filter's grid, step 3 (after `errors` counted the drones per slot): the
// exclusive prefix sum of the counts into the slot starts (grid[T + s]), counts zeroed for
// `grid_scatter` to count again. One workgroup: each thread scans a contiguous run.
// Twin: src/control/cbf.rs `build` (src/sim/gpu/kernels.rs TWINS).

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read_write> grid: array<u32>;

var<workgroup> sums: array<u32, 256>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_index) li: u32) {
    let t = P.grid_mask + 1u;
    let per = (t + WG - 1u) / WG;
    let a = min(li * per, t);
    let b = min(a + per, t);
    var sum = 0u;
    for (var s = a; s < b; s = s + 1u) {
        sum = sum + grid[s];
    }
    sums[li] = sum;
    workgroupBarrier();
    if (li == 0u) {
        var acc = 0u;
        for (var k = 0u; k < WG; k = k + 1u) {
            let v = sums[k];
            sums[k] = acc;
            acc = acc + v;
        }
    }
    workgroupBarrier();
    var acc = sums[li];
    for (var s = a; s < b; s = s + 1u) {
        let c = grid[s];
        grid[t + s] = acc;
        acc = acc + c;
        grid[s] = 0u;
    }
}
