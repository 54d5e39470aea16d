// The rotor wake's grid, step 4 (after `grid_scan` made its counts slot starts, and after
// `errors` held each drone's wind): every drone's position and its velocity relative to its
// air copied into its slot's run (`sorted`: (p, drone) and (v - w, failed); src/sim/cpu/mod.rs
// `wake_sources`, src/control/cbf.rs `CellGrid::build`).
// Twin: src/sim/cpu/mod.rs `wake_sources` (src/sim/gpu/kernels.rs TWINS).

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> counter: Counter;
@group(0) @binding(2) var<storage, read> states: array<State>;
@group(0) @binding(3) var<storage, read> world: array<WorldState>;
@group(0) @binding(4) var<storage, read_write> grid: array<atomic<u32>>;
@group(0) @binding(5) var<storage, read_write> sorted: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> faults: array<u32>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= P.n * P.worlds) {
        return;
    }
    let s = states[i];
    let p = wake_position(s);
    let slot = cbf_slot(wake_cell_of(p), world_of(i));
    let k = atomicLoad(&grid[P.grid_mask + 1u + slot]) + atomicAdd(&grid[slot], 1u);
    let step = counter.first + counter.k;
    let failed = (WORLD & WORLD_FAILURES) != 0u && has_failed(faults[i], step);
    sorted[2u * k] = vec4<f32>(p, bitcast<f32>(i));
    sorted[2u * k + 1u] = vec4<f32>(s.b.xyz - world[i].wind.xyz, select(0.0, 1.0, failed));
}
