//! The look of preview frames, above both the simulation and the renderer (neither knows the
//! other): what `[render]`, `[camera]` and `[lights]` say (`parse.rs`), the command line's
//! overrides, and recording a run's frames (`record.rs`).

pub(crate) mod parse;

/// Frames per second of show time of previews (`render.fps`'s default): the PAL rate, which
/// keeps a 2.5-minute show at 3,750 frames.
pub const FPS: f64 = 25.0;
pub mod record;
pub mod rig;

pub use record::{FrameOptions, Recorder};

use crate::error::{Error, Result};
use crate::render::{CameraMode, Lights, RenderSettings};
use crate::show::{file::Show, plan::Plan};
use crate::sim::{run_recorded, Backend, FrameSink, RunOptions, RunOutput, Sample, Scenario};
use std::path::Path;

/// What frames look like.
#[derive(Clone, Debug)]
pub struct Look {
    /// Image size and rendering (`[render]`).
    pub settings: RenderSettings,
    /// Frames per second of show time (`render.fps`, default 25).
    pub fps: f64,
    /// The camera (`[camera]`); None: the default [`rig::Survey::default_mode`] picks.
    pub camera: Option<CameraMode>,
    /// LED colours (`[lights]`).
    pub lights: Lights,
}

impl Look {
    /// The look scenario `sc`'s file text gives (`path` only names it in messages).
    pub fn of_scenario(text: &str, path: &Path, sc: &Scenario) -> Result<Self> {
        parse::look_of_text(text, path, sc.duration, error_scale(sc))
    }

    /// The look of a planned show: its `[render]` and `[camera]`, the plan's lights.
    pub fn of_show(show: &Show, plan: &Plan) -> Self {
        Self {
            settings: show.render.clone(),
            fps: show.fps,
            camera: show.camera,
            lights: Lights::Timeline {
                colors: plan.colors.clone(),
                segments: plan.segments.clone(),
                levels: plan.levels.clone(),
            },
        }
    }

    /// Frame options writing into `dir`, with the command line's overrides: `fps`, `size`
    /// (`WIDTHxHEIGHT`, see [`parse_size`]) and `color_by_error` (lights by position error,
    /// scaled to the largest initial deviation unless `[lights]` already says `error`).
    pub fn frames(
        &self,
        sc: &Scenario,
        dir: &Path,
        fps: Option<f64>,
        size: Option<&str>,
        color_by_error: bool,
    ) -> Result<FrameOptions> {
        let mut look = self.clone();
        if let Some(s) = size {
            (look.settings.width, look.settings.height) = parse_size(s)?;
        }
        look.fps = fps.unwrap_or(self.fps);
        if !(look.fps.is_finite() && look.fps > 0.0 && look.fps <= 1000.0) {
            return Err(cli_error(
                "--fps",
                format!(
                    "= {}: must be a number of frames per second in (0, 1000]",
                    look.fps
                ),
            ));
        }
        if color_by_error && !matches!(look.lights, Lights::Error { .. }) {
            look.lights = Lights::Error {
                max_m: error_scale(sc),
            };
        }
        Ok(FrameOptions {
            dir: dir.to_path_buf(),
            look,
            gif: true,
        })
    }
}

/// Reads a scenario file and its look.
pub fn load_scenario(path: &Path) -> Result<(Scenario, Look)> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let sc = Scenario::from_toml(&text, path)?;
    let look = Look::of_scenario(&text, path, &sc)?;
    Ok((sc, look))
}

/// The default scale of lights by position error, m: the largest initial deviation, at
/// least 1 m.
pub fn error_scale(sc: &Scenario) -> f64 {
    sc.initial
        .iter()
        .map(|d| d.position.length())
        .fold(0.0, f64::max)
        .max(1.0)
}

/// An error in a command-line flag.
pub fn cli_error(flag: &str, message: String) -> Error {
    Error::invalid(flag, None, flag.trim_start_matches('-'), message)
}

/// `--size WIDTHxHEIGHT` (each 1..16384 px), for frames and the renderer benchmark alike.
pub fn parse_size(s: &str) -> Result<(u32, u32)> {
    s.split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?)))
        .filter(|(w, h)| (1..=16384).contains(w) && (1..=16384).contains(h))
        .ok_or_else(|| {
            cli_error(
                "--size",
                format!("= {s:?}: must be WIDTHxHEIGHT, each 1..16384 px, e.g. 1920x1080"),
            )
        })
}

/// Flies `sc` on `backend` (see [`run_recorded`]), recording frames when `frames` is given;
/// returns the run and the number of frames written.
pub fn fly(
    sc: &Scenario,
    backend: &mut dyn Backend,
    opts: &RunOptions,
    frames: Option<FrameOptions>,
    monitor: &mut dyn FnMut(&Sample),
) -> Result<(RunOutput, usize)> {
    let duration = opts.duration.unwrap_or(sc.duration);
    let mut rec = match frames {
        Some(f) => Some(Recorder::new(f, sc, &*backend, duration)?),
        None => None,
    };
    let sink = rec.as_mut().map(|r| r as &mut dyn FrameSink);
    let out = run_recorded(sc, backend, opts, sink, monitor)?;
    let written = match rec {
        Some(r) => r.finish()?,
        None => 0,
    };
    Ok((out, written))
}
