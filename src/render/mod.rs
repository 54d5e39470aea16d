//! The offscreen light-show renderer: instanced camera-facing glow sprites pulled from a
//! position source (a device buffer in place, or host positions uploaded) into an HDR target, then sky, ground and tonemapping into an
//! 8-bit sRGB image read back with 256-byte row padding. No window, no surface, no MSAA
//! (lavapipe's MSAA has had bugs; Gaussian sprites are smooth by construction).

pub mod camera;
pub mod frames;
pub mod layout;
pub mod legend;
pub mod lights;
pub mod video;

pub use camera::{Camera, CameraMode, Orbit};
pub use lights::Lights;

use crate::error::{Error, Result};
use crate::gpu::GpuContext;
use glam::{DVec3, Vec3};
use layout::{PostUniform, ViewUniform};
use std::borrow::Cow;

/// HDR light target format.
const HDR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// Output format: the hardware encodes sRGB.
const LDR: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

/// What a frame looks like. Colours are linear RGB.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    /// Image width, px (default 1280).
    pub width: u32,
    /// Image height, px (default 720).
    pub height: u32,
    /// Radius of a light's glow, m (default 0.6).
    pub light_radius_m: f64,
    /// Smallest glow radius, px, so distant drones stay visible (default 2.0).
    pub min_radius_px: f64,
    /// Largest glow radius, px (default 24).
    pub max_radius_px: f64,
    /// Peak radiance of a light (default 3.0).
    pub intensity: f64,
    /// Exposure of the tonemap `1 - exp(-exposure c)` (default 1.0).
    pub exposure: f64,
    /// Draw the ground below the horizon (default true).
    pub ground: bool,
    /// Sky at the zenith (default deep blue-black).
    pub sky_top: Vec3,
    /// Sky at the horizon (default dark blue, city glow).
    pub sky_horizon: Vec3,
    /// Ground (default near black).
    pub ground_color: Vec3,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            width: 1280,
            height: 720,
            light_radius_m: 0.6,
            min_radius_px: 2.0,
            max_radius_px: 24.0,
            intensity: 3.0,
            exposure: 1.0,
            ground: true,
            sky_top: Vec3::new(0.002, 0.003, 0.010),
            sky_horizon: Vec3::new(0.018, 0.025, 0.055),
            ground_color: Vec3::new(0.004, 0.004, 0.005),
        }
    }
}

/// Drone positions already on the renderer's device, read in place: record `i` of `buffer`
/// is `stride` `vec4<f32>`s from `i * stride`, and its position relative to `origin` is the
/// double-float `rec[hi].xyz + rec[lo].xyz` (m). Whoever owns the buffer says its layout.
#[derive(Clone, Copy, Debug)]
pub struct DevicePositions<'a> {
    /// The storage buffer.
    pub buffer: &'a wgpu::Buffer,
    /// Drones in it.
    pub n: usize,
    /// The origin the positions are relative to, m.
    pub origin: DVec3,
    /// `vec4<f32>`s per record.
    pub stride: u32,
    /// Which of them holds the high parts of the position.
    pub hi: u32,
    /// Which holds the low parts.
    pub lo: u32,
}

/// Where one frame's drone positions are.
pub enum Source<'a> {
    /// On the device, read in place (no CPU copy).
    Device(DevicePositions<'a>),
    /// On the host, uploaded for the frame, m.
    Host(Cow<'a, [DVec3]>),
}

/// Anything that can give the renderer a frame's positions: the renderer owns this trait and
/// knows nothing of who implements it (a simulation backend, a trajectory, a test).
pub trait PositionSource {
    /// The positions now.
    fn source(&mut self) -> Result<Source<'_>>;
}

impl PositionSource for &[DVec3] {
    fn source(&mut self) -> Result<Source<'_>> {
        Ok(Source::Host(Cow::Borrowed(self)))
    }
}

impl PositionSource for DevicePositions<'_> {
    fn source(&mut self) -> Result<Source<'_>> {
        Ok(Source::Device(*self))
    }
}

/// A position relative to the origin as double-float high and low parts (`vec4`s, w = 0).
fn split3(v: DVec3) -> ([f32; 4], [f32; 4]) {
    let hi = v.as_vec3();
    let lo = (v - hi.as_dvec3()).as_vec3();
    (hi.extend(0.0).to_array(), lo.extend(0.0).to_array())
}

/// The renderer, on one device.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    /// Settings it was built with.
    pub settings: RenderSettings,
    hdr_view: wgpu::TextureView,
    ldr: wgpu::Texture,
    ldr_view: wgpu::TextureView,
    sprites: wgpu::RenderPipeline,
    post: wgpu::RenderPipeline,
    view_buf: wgpu::Buffer,
    post_buf: wgpu::Buffer,
    post_group: wgpu::BindGroup,
    readback: wgpu::Buffer,
    padded_row: u32,
    upload: Option<(wgpu::Buffer, usize)>,
    colors: Option<(wgpu::Buffer, usize)>,
}

fn shader(device: &wgpu::Device, name: &str, src: &str) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(name),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    })
}

/// WGSL of the sprite pass.
pub const SPRITES_WGSL: &str = include_str!("../../shaders/sprites.wgsl");
/// WGSL of the sky + tonemap pass.
pub const TONEMAP_WGSL: &str = include_str!("../../shaders/tonemap.wgsl");

impl Renderer {
    /// A renderer of `settings.width × settings.height` frames on the context's device.
    pub fn new(ctx: &GpuContext, settings: RenderSettings) -> Result<Self> {
        let (w, h) = (settings.width, settings.height);
        let max = ctx.device.limits().max_texture_dimension_2d;
        if w == 0 || h == 0 || w > max || h > max {
            return Err(Error::Backend(format!(
                "frame size {w}x{h}: each side must be 1..={max} px on {}",
                ctx.adapter
            )));
        }
        let device = ctx.device.clone();
        let tex = |label: &str, format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: w,
                    height: h,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let hdr = tex(
            "hdr",
            HDR,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let ldr = tex(
            "ldr",
            LDR,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let hdr_view = hdr.create_view(&Default::default());
        let ldr_view = ldr.create_view(&Default::default());
        let sm = shader(&device, "sprites", SPRITES_WGSL);
        let additive = wgpu::BlendState {
            color: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::One,
                dst_factor: wgpu::BlendFactor::One,
                operation: wgpu::BlendOperation::Add,
            },
            alpha: wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::One,
                dst_factor: wgpu::BlendFactor::One,
                operation: wgpu::BlendOperation::Add,
            },
        };
        let pipeline = |module: &wgpu::ShaderModule, label: &str, format, blend| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: None,
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: wgpu::PrimitiveState::default(),
                depth_stencil: None,
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let sprites = pipeline(&sm, "sprites", HDR, Some(additive));
        let pm = shader(&device, "tonemap", TONEMAP_WGSL);
        let post = pipeline(&pm, "tonemap", LDR, None);
        let uniform = |label: &str, size: usize| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let view_buf = uniform("view", std::mem::size_of::<ViewUniform>());
        let post_buf = uniform("post", std::mem::size_of::<PostUniform>());
        let post_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("tonemap"),
            layout: &post.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: post_buf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&hdr_view),
                },
            ],
        });
        let padded_row = (4 * w).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame readback"),
            size: (padded_row * h) as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Self {
            device,
            queue: ctx.queue.clone(),
            settings,
            hdr_view,
            ldr,
            ldr_view,
            sprites,
            post,
            view_buf,
            post_buf,
            post_group,
            readback,
            padded_row,
            upload: None,
            colors: None,
        })
    }

    /// A storage buffer of at least `bytes` (reused while large enough).
    fn ensure(
        device: &wgpu::Device,
        slot: &mut Option<(wgpu::Buffer, usize)>,
        label: &str,
        bytes: usize,
    ) {
        if slot.as_ref().is_none_or(|(_, cap)| *cap < bytes) {
            let cap = bytes.max(64);
            let buf = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: cap as u64,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            *slot = Some((buf, cap));
        }
    }

    /// Renders one frame and returns it as tightly packed RGBA8 (sRGB), row 0 at the top.
    /// `colors` holds one linear RGB(A) colour per drone.
    pub fn render(
        &mut self,
        source: &mut dyn PositionSource,
        camera: &Camera,
        colors: &[[f32; 4]],
    ) -> Result<Vec<u8>> {
        let source = source.source()?;
        let (n, origin) = match &source {
            Source::Device(d) => (d.n, d.origin),
            Source::Host(p) => (p.len(), p.first().copied().unwrap_or(DVec3::ZERO)),
        };
        if colors.len() < n {
            return Err(Error::Backend(format!(
                "{} colours for {n} drones",
                colors.len()
            )));
        }
        self.upload(&source, origin, &colors[..n]);
        // Uploaded positions are records of two vec4s: high parts, low parts.
        let (stride, hi, lo) = match &source {
            Source::Device(d) => (d.stride, d.hi, d.lo),
            Source::Host(_) => (2, 0, 1),
        };
        self.write_uniforms(camera, origin, n, [stride, hi, lo]);
        let states = match &source {
            Source::Device(d) => d.buffer,
            Source::Host(_) => &self.upload.as_ref().unwrap().0,
        };
        let group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sprites"),
            layout: &self.sprites.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: self.view_buf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: states.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: self.colors.as_ref().unwrap().0.as_entire_binding(),
                },
            ],
        });
        let frame = self.encode(&group, n);
        self.queue.submit([frame]);
        self.read_frame()
    }

    /// Host positions (relative to `origin`, as high and low parts) and the lights'
    /// colours to their buffers.
    fn upload(&mut self, source: &Source, origin: DVec3, colors: &[[f32; 4]]) {
        if let Source::Host(p) = source {
            let recs: Vec<[f32; 4]> = p
                .iter()
                .flat_map(|x| {
                    let (a, lo) = split3(*x - origin);
                    [a, lo]
                })
                .collect();
            Self::ensure(
                &self.device,
                &mut self.upload,
                "uploaded positions",
                recs.len() * 16,
            );
            if !recs.is_empty() {
                self.queue.write_buffer(
                    &self.upload.as_ref().unwrap().0,
                    0,
                    bytemuck::cast_slice(&recs),
                );
            }
        }
        Self::ensure(&self.device, &mut self.colors, "colors", colors.len() * 16);
        if !colors.is_empty() {
            self.queue.write_buffer(
                &self.colors.as_ref().unwrap().0,
                0,
                bytemuck::cast_slice(colors),
            );
        }
    }

    /// The sprites' and the sky's uniforms for `camera` (positions relative to `origin`;
    /// `layout` the position records' stride and where their high and low parts sit).
    fn write_uniforms(&self, camera: &Camera, origin: DVec3, n: usize, layout: [u32; 3]) {
        let (w, h) = (self.settings.width, self.settings.height);
        let vp = camera.view_proj(origin, w as f64 / h as f64);
        let s = &self.settings;
        let view = ViewUniform {
            view_proj: vp.as_mat4().to_cols_array_2d(),
            size: [w as f32, h as f32, camera.focal_px(h) as f32, 0.0],
            sprite: [
                s.light_radius_m as f32,
                s.min_radius_px as f32,
                s.max_radius_px as f32,
                s.intensity as f32,
            ],
            n: n as u32,
            stride: layout[0],
            hi: layout[1],
            lo: layout[2],
        };
        let eye = camera.position - origin;
        let post = PostUniform {
            inv_view_proj: vp.inverse().as_mat4().to_cols_array_2d(),
            camera: [eye.x as f32, eye.y as f32, eye.z as f32, s.exposure as f32],
            size: [w as f32, h as f32, if s.ground { 1.0 } else { 0.0 }, 0.0],
            sky_top: s.sky_top.extend(0.0).to_array(),
            sky_horizon: s.sky_horizon.extend(0.0).to_array(),
            ground: s.ground_color.extend(0.0).to_array(),
        };
        self.queue
            .write_buffer(&self.view_buf, 0, bytemuck::bytes_of(&view));
        self.queue
            .write_buffer(&self.post_buf, 0, bytemuck::bytes_of(&post));
    }

    /// The frame's commands: the lights' pass (`n` sprites, `group` their inputs) into the
    /// HDR target, the sky and tonemap pass into the 8-bit one, its copy to the read-back.
    fn encode(&self, group: &wgpu::BindGroup, n: usize) -> wgpu::CommandBuffer {
        let (w, h) = (self.settings.width, self.settings.height);
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("lights"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &self.hdr_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                ..Default::default()
            });
            if n > 0 {
                pass.set_pipeline(&self.sprites);
                pass.set_bind_group(0, group, &[]);
                pass.draw(0..6, 0..n as u32);
            }
        }
        {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("sky + tonemap"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &self.ldr_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                ..Default::default()
            });
            pass.set_pipeline(&self.post);
            pass.set_bind_group(0, &self.post_group, &[]);
            pass.draw(0..3, 0..1);
        }
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &self.ldr,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        enc.finish()
    }

    /// The submitted frame's RGBA8 bytes, row by row without the copy's padding.
    fn read_frame(&self) -> Result<Vec<u8>> {
        let (w, h) = (self.settings.width, self.settings.height);
        let slice = self.readback.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        crate::gpu::wait_idle(&self.device, "rendering").map_err(Error::Backend)?;
        rx.recv()
            .map_err(|_| Error::Backend("frame map callback never ran".into()))?
            .map_err(|e| Error::Backend(format!("frame readback: {e}")))?;
        let mut out = Vec::with_capacity((4 * w * h) as usize);
        {
            let view = slice
                .get_mapped_range()
                .map_err(|e| Error::Backend(format!("frame readback: {e}")))?;
            for row in view.chunks(self.padded_row as usize) {
                out.extend_from_slice(&row[..(4 * w) as usize]);
            }
        }
        self.readback.unmap();
        Ok(out)
    }
}

/// IEC 61966-2-1's transfer curve, one text for both precisions.
macro_rules! srgb_curve {
    ($(#[$doc:meta])* $name:ident, $t:ty) => {
        $(#[$doc])*
        pub fn $name(x: $t) -> $t {
            let x = x.clamp(0.0, 1.0);
            if x <= 0.003_130_8 {
                12.92 * x
            } else {
                1.055 * x.powf(1.0 / 2.4) - 0.055
            }
        }
    };
}

srgb_curve!(
    /// sRGB encoding of a linear value in [0, 1] (what the Rgba8UnormSrgb target does).
    srgb_encode,
    f64
);
srgb_curve!(
    /// [`srgb_encode`] in f32 (the export's colour bytes, `show::srgb::srgb8`).
    srgb_encode_f32,
    f32
);

/// The CPU mirror of `tonemap.wgsl`'s empty-sky pixel at pixel centre `(px, py)`: sky or
/// ground, tonemapped and sRGB-encoded to 8 bits.
pub fn background(
    settings: &RenderSettings,
    camera: &Camera,
    origin: DVec3,
    px: f64,
    py: f64,
) -> [u8; 3] {
    let (w, h) = (settings.width as f64, settings.height as f64);
    let vp = camera.view_proj(origin, w / h);
    let ndc = glam::DVec4::new(px / w * 2.0 - 1.0, 1.0 - py / h * 2.0, 1.0, 1.0);
    let far = vp.inverse() * ndc;
    let dir = (far.truncate() / far.w - (camera.position - origin)).normalize();
    let c = if settings.ground && dir.z < 0.0 {
        settings.ground_color.as_dvec3()
    } else {
        let t = dir.z.clamp(0.0, 1.0).sqrt();
        settings
            .sky_horizon
            .as_dvec3()
            .lerp(settings.sky_top.as_dvec3(), t)
    };
    let m = |x: f64| (srgb_encode(1.0 - (-x * settings.exposure).exp()) * 255.0).round() as u8;
    [m(c.x), m(c.y), m(c.z)]
}
