// Light-show sprites: one camera-facing quad per drone, its position pulled from a buffer
// of records (a simulation's state read in place, or positions uploaded from the host), a Gaussian glow added into an HDR target (driven by src/render/mod.rs).
// Twin: none: the glow is drawn on the GPU only; src/render/mod.rs is its host driver, and the frames tests check the sprites where they land (src/sim/gpu/kernels.rs TWINS).

// Keep in sync with src/render/layout.rs.
struct View {
    view_proj: mat4x4<f32>,
    // (width px, height px, focal length px, 0)
    size: vec4<f32>,
    // (light radius m, min radius px, max radius px, intensity)
    sprite: vec4<f32>,
    // drones; vec4s per record; the record's vec4 of high parts; of low parts
    n: u32, stride: u32, hi: u32, lo: u32,
}

@group(0) @binding(0) var<uniform> V: View;
@group(0) @binding(1) var<storage, read> records: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> colors: array<vec4<f32>>;

struct VsOut {
    @builtin(position) pos: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) color: vec3<f32>,
}

@vertex
fn vs_main(@builtin(vertex_index) vi: u32, @builtin(instance_index) ii: u32) -> VsOut {
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    let uv = corners[vi];
    let base = ii * V.stride;
    let p = records[base + V.hi].xyz + records[base + V.lo].xyz;
    var clip = V.view_proj * vec4<f32>(p, 1.0);
    var out: VsOut;
    out.uv = uv;
    out.color = colors[ii].rgb * V.sprite.w;
    if (clip.w <= 1e-3) {
        // Behind the camera: outside the clip volume.
        out.pos = vec4<f32>(2.0, 2.0, 2.0, 1.0);
        return out;
    }
    // Apparent radius in pixels (perspective), kept between the min and max.
    let r_px = clamp(V.size.z * V.sprite.x / clip.w, V.sprite.y, V.sprite.z);
    // Offset the corner in NDC by r_px pixels, times w to undo the perspective divide.
    out.pos = vec4<f32>(clip.xy + uv * (2.0 * r_px / V.size.xy) * clip.w, clip.z, clip.w);
    return out;
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    // Gaussian with sigma = radius / 3: exp(-(d r)² / (2 (r/3)²)) = exp(-4.5 d²).
    let d2 = dot(in.uv, in.uv);
    let g = select(0.0, exp(-4.5 * d2), d2 < 1.0);
    return vec4<f32>(in.color * g, g);
}
