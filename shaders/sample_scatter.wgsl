// A sample on the GPU, step 3 (after `grid_scan` made the counts slot starts): every
// drone's position, as the double-float (a, lo), copied into its slot's run (`sorted`:
// (a, drone) and (lo, 0)).
// Twin: src/sim/cpu/sampling.rs `sample_now` (src/sim/gpu/kernels.rs TWINS).

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> sp: SampleParams;
@group(0) @binding(2) var<storage, read> states: array<State>;
@group(0) @binding(3) var<storage, read_write> grid: array<atomic<u32>>;
@group(0) @binding(4) var<storage, read_write> sorted: array<vec4<f32>>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= P.n) {
        return;
    }
    let side = sample_side(sample_radius(states[sp.hint_i], states[sp.hint_j], sp.cap));
    let s = states[i];
    let slot = cbf_slot(sample_cell(s, side), 0u);
    let k = atomicLoad(&grid[P.grid_mask + 1u + slot]) + atomicAdd(&grid[slot], 1u);
    sorted[2u * k] = vec4<f32>(s.a.xyz, bitcast<f32>(i));
    sorted[2u * k + 1u] = vec4<f32>(s.lo.xyz, 0.0);
}
