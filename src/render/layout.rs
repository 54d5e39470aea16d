//! Uniforms shared with `shaders/sprites.wgsl` and `shaders/tonemap.wgsl`: `#[repr(C)]` Pod
//! types with size asserts (a test compares them with naga's layout).

use bytemuck::{Pod, Zeroable};

/// The sprite pass's uniform (`View`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct ViewUniform {
    /// Clip-from-world (world relative to the simulation origin), column-major.
    pub view_proj: [[f32; 4]; 4],
    /// (width px, height px, focal length px, 0).
    pub size: [f32; 4],
    /// (light radius m, min radius px, max radius px, intensity).
    pub sprite: [f32; 4],
    /// Drones.
    pub n: u32,
    /// `vec4<f32>`s per position record.
    pub stride: u32,
    /// The record's vec4 of high parts.
    pub hi: u32,
    /// Its vec4 of low parts.
    pub lo: u32,
}

/// The tonemap pass's uniform (`Post`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct PostUniform {
    /// World-from-clip.
    pub inv_view_proj: [[f32; 4]; 4],
    /// Camera position (relative to the origin), exposure in w.
    pub camera: [f32; 4],
    /// (width, height, ground on = 1, 0).
    pub size: [f32; 4],
    /// Sky radiance at the zenith (linear RGB).
    pub sky_top: [f32; 4],
    /// Sky radiance at the horizon.
    pub sky_horizon: [f32; 4],
    /// Ground radiance.
    pub ground: [f32; 4],
}

const _: () = {
    assert!(std::mem::size_of::<ViewUniform>() == 112);
    assert!(std::mem::size_of::<PostUniform>() == 144);
};
