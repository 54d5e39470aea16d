// Night sky and tonemapping: a full-screen pass that adds the sky gradient (and the ground
// below the horizon) to the HDR light and maps it to [0, 1] (exponential tonemap); the
// target is sRGB, so the hardware encodes. Mirrors `render::background` on the CPU.
// Twin: src/render/mod.rs `background` (src/sim/gpu/kernels.rs TWINS).

// Keep in sync with src/render/layout.rs.
struct Post {
    inv_view_proj: mat4x4<f32>,
    // camera position (xyz), exposure (w)
    camera: vec4<f32>,
    // (width, height, ground on = 1, 0)
    size: vec4<f32>,
    sky_top: vec4<f32>,
    sky_horizon: vec4<f32>,
    ground: vec4<f32>,
}

@group(0) @binding(0) var<uniform> T: Post;
@group(0) @binding(1) var hdr: texture_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) vi: u32) -> @builtin(position) vec4<f32> {
    // One triangle covering the screen.
    let x = f32((vi << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(vi & 2u) * 2.0 - 1.0;
    return vec4<f32>(x, y, 0.0, 1.0);
}

// Sky (and ground) radiance seen along the pixel's ray.
fn background(frag: vec2<f32>) -> vec3<f32> {
    let ndc = vec2<f32>(frag.x / T.size.x * 2.0 - 1.0, 1.0 - frag.y / T.size.y * 2.0);
    let far = T.inv_view_proj * vec4<f32>(ndc, 1.0, 1.0);
    let dir = normalize(far.xyz / far.w - T.camera.xyz);
    if (T.size.z > 0.5 && dir.z < 0.0) {
        return T.ground.rgb;
    }
    let h = sqrt(clamp(dir.z, 0.0, 1.0));
    return mix(T.sky_horizon.rgb, T.sky_top.rgb, h);
}

@fragment
fn fs_main(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let light = textureLoad(hdr, vec2<i32>(pos.xy), 0).rgb;
    let c = background(pos.xy) + light;
    return vec4<f32>(vec3<f32>(1.0) - exp(-c * T.camera.w), 1.0);
}
