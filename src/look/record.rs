//! Recording preview frames during a run: a frame at every show time `t = k / fps`,
//! rendered on the backend's device straight from its state buffer (or, for the CPU backend,
//! on a device of its own from uploaded positions) and written by the frame writer thread.

use super::Look;
use crate::error::{Error, Result};
use crate::gpu::GpuContext;
use crate::render::frames::FrameWriter;
use crate::render::lights::body_errors;
use crate::render::{legend, DevicePositions, Lights, PositionSource, Renderer, Source};
use crate::sim::run::frame_count;
use crate::sim::{Backend, FrameSink, Scenario};
use std::borrow::Cow;
use std::path::PathBuf;

/// Colour of a failed drone in previews (linear RGBA): a dim red.
pub const FAILED_COLOR: [f32; 4] = [0.6, 0.04, 0.02, 1.0];

/// What frames to record.
#[derive(Clone, Debug)]
pub struct FrameOptions {
    /// Output folder (frames go to `dir/frames/`, the preview to `dir/preview.gif`).
    pub dir: PathBuf,
    /// Size, frame rate, camera and lights.
    pub look: Look,
    /// Also write `preview.gif`.
    pub gif: bool,
}

/// A recorder bound to one run.
pub struct Recorder {
    opts: FrameOptions,
    renderer: Renderer,
    rig: super::rig::CameraRig,
    writer: FrameWriter,
    colors: Option<Vec<[f32; 4]>>,
    /// Frames recorded so far.
    pub frames: usize,
    /// The device of a CPU run's renderer, kept open for the run.
    _own_ctx: Option<GpuContext>,
}

/// The box the references fill over the run (sampled at 64 instants).
pub fn reference_bounds(sc: &Scenario, duration: f64) -> (glam::DVec3, glam::DVec3) {
    let s = super::rig::survey(sc, duration);
    (s.lo, s.hi)
}

impl Recorder {
    /// Prepares recording the frames of `duration` s of `sc` flown by `backend`.
    pub fn new(
        opts: FrameOptions,
        sc: &Scenario,
        backend: &dyn Backend,
        duration: f64,
    ) -> Result<Self> {
        let expected = frame_count(duration, opts.look.fps);
        let mut own_ctx = None;
        let ctx = match backend.state_buffer() {
            Some(b) => b.ctx,
            None => {
                let c = GpuContext::new()
                    .map_err(Error::Backend)?
                    .ok_or_else(|| Error::Backend("rendering frames needs a GPU adapter (on Debian: apt-get install mesa-vulkan-drivers)".into()))?;
                own_ctx.insert(c)
            }
        };
        let renderer = Renderer::new(ctx, opts.look.settings.clone())?;
        let (w, h) = (opts.look.settings.width, opts.look.settings.height);
        let rig = super::rig::CameraRig::new(opts.look.camera, sc, duration, w as f64 / h as f64);
        let writer = FrameWriter::start(&opts.dir, w, h, opts.look.fps, expected, opts.gif)?;
        Ok(Self {
            opts,
            renderer,
            rig,
            writer,
            colors: None,
            frames: 0,
            _own_ctx: own_ctx,
        })
    }

    /// Waits for the writer; returns the number of frames written.
    pub fn finish(mut self) -> Result<usize> {
        self.writer.finish()
    }
}

/// A backend as the renderer's position source: its state buffer in place when it has one,
/// else its positions uploaded.
pub struct BackendPositions<'a>(pub &'a mut dyn Backend);

impl PositionSource for BackendPositions<'_> {
    fn source(&mut self) -> Result<Source<'_>> {
        if self.0.state_buffer().is_none() {
            return Ok(Source::Host(Cow::Owned(self.0.positions()?)));
        }
        let b = self.0.state_buffer().expect("checked above");
        Ok(Source::Device(DevicePositions {
            buffer: b.buffer,
            n: b.n,
            origin: b.origin,
            stride: b.stride,
            hi: b.hi,
            lo: b.lo,
        }))
    }
}

impl FrameSink for Recorder {
    fn fps(&self) -> f64 {
        self.opts.look.fps
    }

    /// Renders and queues the frame of show time `t`.
    fn frame(&mut self, sc: &Scenario, backend: &mut dyn Backend, t: f64) -> Result<()> {
        let n = sc.drones();
        let lights = &self.opts.look.lights;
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
        let mut img =
            self.renderer
                .render(&mut BackendPositions(backend), &self.rig.at(sc, t), colors)?;
        if let Lights::Error { max_m } = lights {
            legend::draw(
                &mut img,
                self.opts.look.settings.width,
                self.opts.look.settings.height,
                *max_m,
            );
        }
        self.writer.push(self.frames, img)?;
        self.frames += 1;
        Ok(())
    }
}
