// The rotor wake's grid, step 2 (after `grid_clear` on the wake's grid): each drone counted
// in its slot (src/control/cbf.rs `CellGrid::build` of src/sim/cpu/mod.rs `wake_sources`).
// Twin: src/sim/cpu/mod.rs `wake_sources` (src/sim/gpu/kernels.rs TWINS).

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> states: array<State>;
@group(0) @binding(2) var<storage, read_write> grid: array<atomic<u32>>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= P.n * P.worlds) {
        return;
    }
    atomicAdd(&grid[cbf_slot(wake_cell_of(wake_position(states[i])), world_of(i))], 1u);
}
