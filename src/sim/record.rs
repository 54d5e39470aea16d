//! Recording preview frames during a run: a frame at every show time `t = k / fps`,
//! rendered on the backend's device (or a device of its own for the CPU backend) and
//! written by the frame writer thread.

use super::{Backend, Scenario};
use crate::error::{Error, Result};
use crate::gpu::GpuContext;
use crate::render::frames::FrameWriter;
use crate::render::lights::body_errors;
use crate::render::{legend, Camera, Lights, RenderSettings, Renderer};
use std::path::PathBuf;

/// Colour of a failed drone in previews (linear RGBA): a dim red.
pub const FAILED_COLOR: [f32; 4] = [0.6, 0.04, 0.02, 1.0];

/// What frames to record.
#[derive(Clone, Debug)]
pub struct FrameOptions {
    /// Output folder (frames go to `dir/frames/`, the preview to `dir/preview.gif`).
    pub dir: PathBuf,
    /// Frames per second of show time.
    pub fps: f64,
    /// Image size and look.
    pub settings: RenderSettings,
    /// Camera; None frames the swarm's reference bounds.
    pub camera: Option<Camera>,
    /// LED colours.
    pub lights: Lights,
    /// Also write `preview.gif`.
    pub gif: bool,
}

/// A recorder bound to one run.
pub struct Recorder {
    opts: FrameOptions,
    renderer: Renderer,
    camera: Camera,
    writer: FrameWriter,
    colors: Option<Vec<[f32; 4]>>,
    /// Frames recorded so far.
    pub frames: usize,
    /// The device of a CPU run's renderer, kept open for the run.
    _own_ctx: Option<GpuContext>,
}

/// The box the references fill over the run (sampled at 64 instants).
pub fn reference_bounds(sc: &Scenario, duration: f64) -> (glam::DVec3, glam::DVec3) {
    let r = &sc.reference;
    let mut lo = glam::DVec3::splat(f64::INFINITY);
    let mut hi = glam::DVec3::splat(f64::NEG_INFINITY);
    let stride = (r.offsets.len() / 4096).max(1);
    for k in 0..=64 {
        let f = r.frame(duration * k as f64 / 64.0);
        for i in (0..r.offsets.len()).step_by(stride) {
            let p = r.eval(&f, i).p;
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    (lo, hi)
}

impl Recorder {
    /// Prepares recording `expected` frames of `sc` flown by `backend`.
    pub fn new(
        opts: FrameOptions,
        sc: &Scenario,
        backend: &dyn Backend,
        duration: f64,
        expected: usize,
    ) -> Result<Self> {
        let mut own_ctx = None;
        let ctx = match backend.gpu_context() {
            Some(c) => c,
            None => {
                let c = GpuContext::new()
                    .map_err(Error::Backend)?
                    .ok_or_else(|| Error::Backend("rendering frames needs a GPU adapter (on Debian: apt-get install mesa-vulkan-drivers)".into()))?;
                own_ctx.insert(c)
            }
        };
        let renderer = Renderer::new(ctx, opts.settings.clone())?;
        let (w, h) = (opts.settings.width, opts.settings.height);
        let camera = opts.camera.unwrap_or_else(|| {
            let (lo, hi) = reference_bounds(sc, duration);
            Camera::framing(lo, hi, 50.0, w as f64 / h as f64)
        });
        let writer = FrameWriter::start(&opts.dir, w, h, opts.fps, expected, opts.gif)?;
        Ok(Self {
            opts,
            renderer,
            camera,
            writer,
            colors: None,
            frames: 0,
            _own_ctx: own_ctx,
        })
    }

    /// Renders and queues the frame of show time `t`.
    pub fn frame(&mut self, sc: &Scenario, backend: &mut dyn Backend, t: f64) -> Result<()> {
        let n = sc.drones();
        let lights = &self.opts.lights;
        let faults = &sc.world.faults;
        let step = (t * sc.control_rate).round() as u32;
        let any_failed = (0..faults.fault.len())
            .any(|i| crate::world::faults::failed(faults.word(i), step).is_some());
        let colors = match self.colors.take() {
            Some(c) if !lights.varies() && !any_failed => c,
            _ => {
                let errors = match lights {
                    Lights::Error { .. } => {
                        Some(body_errors(&sc.reference, &backend.positions()?, t))
                    }
                    _ => None,
                };
                lights.colors(n, t, errors.as_deref())
            }
        };
        let mut colors = colors;
        // A failed drone shows in the preview as a dim red light (the user should see it).
        for (i, c) in colors.iter_mut().enumerate().take(faults.fault.len()) {
            if crate::world::faults::failed(faults.word(i), step).is_some() {
                *c = FAILED_COLOR;
            }
        }
        let colors = self.colors.insert(colors);
        let mut img = backend.draw(&mut self.renderer, &self.camera, colors)?;
        if let Lights::Error { max_m } = lights {
            legend::draw(
                &mut img,
                self.opts.settings.width,
                self.opts.settings.height,
                *max_m,
            );
        }
        self.writer.push(self.frames, img)?;
        self.frames += 1;
        Ok(())
    }

    /// Waits for the writer; returns the number of frames written.
    pub fn finish(mut self) -> Result<usize> {
        self.writer.finish()
    }
}
