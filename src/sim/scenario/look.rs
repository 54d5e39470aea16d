//! The look of preview frames: `[render]`, `[camera]` and `[lights]`.

use super::check::Check;
use super::file::{File, FileCamera, FileLights, FileRender};
use crate::error::Result;
use crate::render::{Camera, Lights, RenderSettings};
use glam::{DVec3, Vec3};

/// What `[render]`, `[camera]` and `[lights]` say: settings, frames per second, camera, lights.
/// `duration` (s) is the default end of a fade; `pos_err` (m) the default heat-map scale.
pub(crate) fn look(
    ck: &Check,
    file: &File,
    duration: f64,
    pos_err: f64,
) -> Result<(RenderSettings, f64, Option<Camera>, Lights)> {
    look_of(
        ck,
        &file.render,
        &file.camera,
        &file.lights,
        duration,
        pos_err,
    )
}

/// [`look`] from the three sections themselves (show files have them too).
pub(crate) fn look_of(
    ck: &Check,
    r: &FileRender,
    file_camera: &Option<FileCamera>,
    file_lights: &Option<FileLights>,
    duration: f64,
    pos_err: f64,
) -> Result<(RenderSettings, f64, Option<Camera>, Lights)> {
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
    let fps = ck.positive("render.fps", r.fps, 25.0)?;
    let camera = match file_camera {
        None => None,
        Some(c) => {
            let position = ck.vec3("camera.position", &c.position, None)?;
            let target = ck.vec3("camera.target", &c.target, None)?;
            let up = ck.vec3("camera.up", &c.up, Some(DVec3::Z))?;
            let fov = ck.positive("camera.fov_deg", c.fov_deg, 50.0)?;
            if fov >= 179.0 {
                return Err(ck.fail(
                    "camera.fov_deg",
                    format!("= {fov}: must be below 179 degrees"),
                ));
            }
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
            Some(Camera {
                position,
                target,
                up,
                fov_y_deg: fov,
            })
        }
    };
    let color = |key: &str, v: &Option<Vec<f64>>, def: Vec3| -> Result<Vec3> {
        crate::sim::scenario::check::rgb(v, def).map_err(|m| ck.fail(key, m))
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
    Ok((render, fps, camera, lights))
}
