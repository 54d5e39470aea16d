// The safety filter's grid, step 1: empty the slot counts (src/control/cbf.rs CellGrid).
// Twin: src/control/cbf.rs `build` (src/sim/gpu/kernels.rs TWINS).

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read_write> grid: array<u32>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x <= P.grid_mask) {
        grid[gid.x] = 0u;
    }
}
