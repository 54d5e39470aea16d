//! The `[render]`, `[camera]` and `[lights]` sections of scenario and show files: their TOML
//! schema (unknown keys refused) and their checks.

use super::Look;
use crate::config::{parse_error, Check};
use crate::error::Result;
use crate::render::{Camera, CameraMode, Lights, Orbit, RenderSettings};
use glam::{DVec3, Vec3};
use serde::Deserialize;
use std::path::Path;

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileRender {
    pub(crate) width: Option<i64>,
    pub(crate) height: Option<i64>,
    pub(crate) fps: Option<f64>,
    pub(crate) light_radius_m: Option<f64>,
    pub(crate) intensity: Option<f64>,
    pub(crate) exposure: Option<f64>,
    pub(crate) ground: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileCamera {
    pub(crate) mode: Option<String>,
    pub(crate) elevation_deg: Option<f64>,
    pub(crate) azimuth_deg: Option<f64>,
    pub(crate) position: Option<Vec<f64>>,
    pub(crate) target: Option<Vec<f64>>,
    pub(crate) up: Option<Vec<f64>>,
    pub(crate) fov_deg: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileLights {
    pub(crate) kind: String,
    pub(crate) color: Option<Vec<f64>>,
    pub(crate) from: Option<Vec<f64>>,
    pub(crate) to: Option<Vec<f64>>,
    pub(crate) start_s: Option<f64>,
    pub(crate) end_s: Option<f64>,
    pub(crate) max_m: Option<f64>,
}

/// The look's sections of a whole file; the rest of the file is another module's.
#[derive(Deserialize)]
struct LookFile {
    #[serde(default)]
    render: FileRender,
    camera: Option<FileCamera>,
    lights: Option<FileLights>,
    #[serde(flatten)]
    _rest: toml::Table,
}

/// The look a scenario file's text gives: `duration` (s) is the default end of a fade,
/// `error_scale` (m) the default heat-map scale.
pub(crate) fn look_of_text(
    text: &str,
    path: &Path,
    duration: f64,
    error_scale: f64,
) -> Result<Look> {
    let file: LookFile = toml::from_str(text).map_err(|e| parse_error(text, path, &e))?;
    let ck = Check { path, text };
    look_of(
        &ck,
        &file.render,
        &file.camera,
        &file.lights,
        duration,
        error_scale,
    )
}

/// `[camera]`: `mode = "fixed"` (the default when `position` is given) with `position`,
/// `target`, `up`, `fov_deg`; `"follow"` and `"overhead"` with `fov_deg`, `elevation_deg`,
/// `azimuth_deg`; `"audience"` with `fov_deg`.
fn camera_mode(ck: &Check, c: &FileCamera) -> Result<CameraMode> {
    let given = c.mode.clone().unwrap_or_else(|| {
        if c.position.is_some() || c.target.is_some() {
            "fixed".into()
        } else {
            "".into()
        }
    });
    if given.is_empty() {
        return Err(ck.fail(
            "camera.mode",
            "is required without camera.position: give mode = \"follow\", \"overhead\" or \"audience\", or position and target for a fixed camera",
        ));
    }
    let mode = ck.kind(
        "camera.mode",
        &given,
        &["fixed", "follow", "overhead", "audience"],
    )?;
    ck.only_for(
        "camera",
        "camera.mode",
        mode,
        &[
            ("position", c.position.is_some(), "fixed"),
            ("target", c.target.is_some(), "fixed"),
            ("up", c.up.is_some(), "fixed"),
            (
                "elevation_deg",
                c.elevation_deg.is_some(),
                "follow|overhead",
            ),
            ("azimuth_deg", c.azimuth_deg.is_some(), "follow|overhead"),
        ],
    )?;
    let fov = ck.positive("camera.fov_deg", c.fov_deg, 50.0)?;
    if fov >= 179.0 {
        return Err(ck.fail(
            "camera.fov_deg",
            format!("= {fov}: must be below 179 degrees"),
        ));
    }
    let orbit = || -> Result<Orbit> {
        let d = Orbit::default();
        let elevation = ck.positive("camera.elevation_deg", c.elevation_deg, d.elevation_deg)?;
        if elevation > 90.0 {
            return Err(ck.fail(
                "camera.elevation_deg",
                format!("= {elevation}: must be in (0, 90] degrees (90 looks straight down)"),
            ));
        }
        let azimuth = c.azimuth_deg.unwrap_or(d.azimuth_deg);
        if !azimuth.is_finite() {
            return Err(ck.fail("camera.azimuth_deg", "must be a finite number of degrees"));
        }
        Ok(Orbit {
            fov_y_deg: fov,
            elevation_deg: elevation,
            azimuth_deg: azimuth,
        })
    };
    Ok(match mode {
        "follow" => CameraMode::Follow(orbit()?),
        "overhead" => CameraMode::Overhead(orbit()?),
        "audience" => CameraMode::Audience { fov_y_deg: fov },
        _ => {
            let position = ck.vec3("camera.position", &c.position, None)?;
            let target = ck.vec3("camera.target", &c.target, None)?;
            let up = ck.vec3("camera.up", &c.up, Some(DVec3::Z))?;
            if position.distance(target) < 1e-6 {
                return Err(ck.fail(
                    "camera.target",
                    "is the camera position: the camera must look somewhere",
                ));
            }
            if (target - position)
                .normalize()
                .cross(up.normalize_or_zero())
                .length()
                < 1e-6
            {
                return Err(ck.fail(
                    "camera.up",
                    "is parallel to the viewing direction (or zero)",
                ));
            }
            CameraMode::Fixed(Camera {
                position,
                target,
                up,
                fov_y_deg: fov,
            })
        }
    })
}

/// [`look`] from the three sections themselves (show files have them too).
pub(crate) fn look_of(
    ck: &Check,
    r: &FileRender,
    file_camera: &Option<FileCamera>,
    file_lights: &Option<FileLights>,
    duration: f64,
    pos_err: f64,
) -> Result<Look> {
    let d = RenderSettings::default();
    let side = |key: &str, v: Option<i64>, def: u32| -> Result<u32> {
        match v {
            None => Ok(def),
            Some(x) if (1..=16384).contains(&x) => Ok(x as u32),
            Some(x) => Err(ck.fail(
                key,
                format!("= {x}: must be an integer between 1 and 16384 (px)"),
            )),
        }
    };
    let render = RenderSettings {
        width: side("render.width", r.width, d.width)?,
        height: side("render.height", r.height, d.height)?,
        light_radius_m: ck.positive("render.light_radius_m", r.light_radius_m, d.light_radius_m)?,
        intensity: ck.positive("render.intensity", r.intensity, d.intensity)?,
        exposure: ck.positive("render.exposure", r.exposure, d.exposure)?,
        ground: r.ground.unwrap_or(d.ground),
        ..d
    };
    let fps = ck.positive("render.fps", r.fps, super::FPS)?;
    let camera = match file_camera {
        None => None,
        Some(c) => Some(camera_mode(ck, c)?),
    };
    let color = |key: &str, v: &Option<Vec<f64>>, def: Vec3| -> Result<Vec3> {
        crate::config::rgb(v, def).map_err(|m| ck.fail(key, m))
    };
    let lights = match file_lights {
        None => Lights::default(),
        Some(l) => {
            let lk = ck.kind(
                "lights.kind",
                &l.kind,
                &["constant", "gradient", "fade", "error"],
            )?;
            ck.only_for(
                "lights",
                "lights.kind",
                lk,
                &[
                    ("color", l.color.is_some(), "constant"),
                    ("from", l.from.is_some(), "gradient|fade"),
                    ("to", l.to.is_some(), "gradient|fade"),
                    ("start_s", l.start_s.is_some(), "fade"),
                    ("end_s", l.end_s.is_some(), "fade"),
                    ("max_m", l.max_m.is_some(), "error"),
                ],
            )?;
            let warm = Vec3::new(1.0, 0.85, 0.6);
            match lk {
                "constant" => Lights::Constant(color("lights.color", &l.color, warm)?),
                "gradient" => Lights::Gradient {
                    from: color("lights.from", &l.from, Vec3::new(0.1, 0.4, 1.0))?,
                    to: color("lights.to", &l.to, Vec3::new(1.0, 0.2, 0.6))?,
                },
                "fade" => {
                    let start_s = ck.non_negative("lights.start_s", l.start_s, 0.0)?;
                    let end_s = ck.non_negative("lights.end_s", l.end_s, duration)?;
                    if end_s < start_s {
                        return Err(ck.fail(
                            "lights.end_s",
                            format!("= {end_s} is before lights.start_s = {start_s}"),
                        ));
                    }
                    Lights::Fade {
                        from: color("lights.from", &l.from, warm)?,
                        to: color("lights.to", &l.to, Vec3::new(0.2, 0.5, 1.0))?,
                        start_s,
                        end_s,
                    }
                }
                _ => Lights::Error {
                    max_m: ck.positive("lights.max_m", l.max_m, pos_err.max(1.0))?,
                },
            }
        }
    };
    Ok(Look {
        settings: render,
        fps,
        camera,
        lights,
    })
}
