// A sample on the GPU, step 1 (after `grid_clear` on the sample's grid): each drone counted
// in its slot of a grid whose side is the search radius (src/sim/gpu/sampler.rs).
// Twin: src/sim/cpu/sampling.rs `sample_now` (src/sim/gpu/kernels.rs TWINS).

@group(0) @binding(0) var<uniform> P: Params;
@group(0) @binding(1) var<storage, read> sp: SampleParams;
@group(0) @binding(2) var<storage, read> states: array<State>;
@group(0) @binding(3) var<storage, read_write> grid: array<atomic<u32>>;

@compute @workgroup_size(256)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if (i >= P.n) {
        return;
    }
    let side = sample_side(sample_radius(states[sp.hint_i], states[sp.hint_j], sp.cap));
    atomicAdd(&grid[cbf_slot(sample_cell(states[i], side), 0u)], 1u);
}
