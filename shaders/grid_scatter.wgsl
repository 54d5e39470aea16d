// The safety filter's grid, step 4: every drone's sensed position and velocity copied into
// its slot's run (`sorted`: (p, drone) and (v, failed)), so the filter's gathers read
// neighbours contiguously. The order within a slot varies; the filter does not depend on it.
// Twin: src/control/cbf.rs `build` (src/sim/gpu/kernels.rs TWINS).

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> counter: Counter;
@group(0) @binding(2) var<storage, read> sense: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> grid: array<atomic<u32>>;
@group(0) @binding(4) var<storage, read_write> sorted: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> faults: array<u32>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= P.n * P.worlds) {
        return;
    }
    let p = sense[2u * i];
    let s = cbf_slot(cbf_cell(p.xyz), world_of(i));
    let k = atomicLoad(&grid[P.grid_mask + 1u + s]) + atomicAdd(&grid[s], 1u);
    let step = counter.first + counter.k;
    let failed = (WORLD & WORLD_FAILURES) != 0u && has_failed(faults[i], step);
    sorted[2u * k] = vec4<f32>(p.xyz, bitcast<f32>(i));
    sorted[2u * k + 1u] = vec4<f32>(sense[2u * i + 1u].xyz, select(0.0, 1.0, failed));
}
