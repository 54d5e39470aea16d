//! The perspective camera, and its modes: fixed (the file's position and target), an
//! audience on the ground, a view from above at an angle, or following the formation.

use glam::{DMat4, DVec3, Vec2};

/// A perspective camera in world coordinates (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position, m.
    pub position: DVec3,
    /// Point looked at, m.
    pub target: DVec3,
    /// Up direction (default +z).
    pub up: DVec3,
    /// Vertical field of view, degrees (default 50).
    pub fov_y_deg: f64,
}

/// Near and far clip distances, m.
const NEAR: f64 = 0.5;
const FAR: f64 = 50_000.0;

/// How the camera is placed (`[camera] mode`); the geometry of each is here, the choice of
/// the default and the following itself are `look::rig`'s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CameraMode {
    /// `fixed`: the file's `position`, `target`, `up` and field of view.
    Fixed(Camera),
    /// `audience`: standing on the ground in front of the widest face of the whole flight.
    Audience {
        /// Vertical field of view, degrees (default 50).
        fov_y_deg: f64,
    },
    /// `overhead`: the whole flight seen from above at an angle.
    Overhead(Orbit),
    /// `follow`: the formation seen from above at an angle, from behind and to the side of
    /// its direction of travel, the camera moving with it.
    Follow(Orbit),
}

/// Where an overhead or following camera looks from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orbit {
    /// Vertical field of view, degrees (default 50).
    pub fov_y_deg: f64,
    /// Angle of the line of sight below the horizon, degrees (default 45; 90 looks straight
    /// down).
    pub elevation_deg: f64,
    /// Horizontal angle of the camera from straight behind the direction of travel
    /// (`follow`) or from the -y side (`overhead`), degrees, counter-clockwise (default 35).
    pub azimuth_deg: f64,
}

impl Default for Orbit {
    fn default() -> Self {
        Self {
            fov_y_deg: 50.0,
            elevation_deg: 45.0,
            azimuth_deg: 35.0,
        }
    }
}

impl Orbit {
    /// The unit vector from the target to the eye, `back` the horizontal direction the
    /// camera stands in at azimuth 0.
    pub fn direction(&self, back: DVec3) -> DVec3 {
        let b = DVec3::new(back.x, back.y, 0.0).normalize_or(DVec3::NEG_Y);
        let (sa, ca) = self.azimuth_deg.to_radians().sin_cos();
        let h = DVec3::new(b.x * ca - b.y * sa, b.x * sa + b.y * ca, 0.0);
        let (se, ce) = self.elevation_deg.to_radians().sin_cos();
        h * ce + DVec3::Z * se
    }

    /// Looking at `target` from direction `dir` (unit, target to eye), far enough that a
    /// sphere of `radius` m around the target fits the field of view with a margin.
    pub fn camera(&self, target: DVec3, dir: DVec3, radius: f64, aspect: f64) -> Camera {
        let d = fit_distance(radius, self.fov_y_deg, aspect);
        // Straight down: up is the horizontal direction behind the camera.
        let up = if dir.z > 0.999 {
            DVec3::new(-dir.x, -dir.y, 0.0).normalize_or(DVec3::Y)
        } else {
            DVec3::Z
        };
        Camera {
            position: target + dir * d,
            target,
            up,
            fov_y_deg: self.fov_y_deg,
        }
    }
}

/// Distance at which a sphere of `radius` m fits a field of view of `fov_y_deg` (vertical)
/// at `aspect` (width / height), with 15 % to spare.
pub fn fit_distance(radius: f64, fov_y_deg: f64, aspect: f64) -> f64 {
    let half_v = fov_y_deg.to_radians() / 2.0;
    let half = half_v.min((half_v.tan() * aspect).atan()).max(0.05);
    1.15 * radius.max(1.0) / half.sin()
}

impl Camera {
    /// Clip-from-world with world positions taken relative to `origin` (what the GPU holds).
    pub fn view_proj(&self, origin: DVec3, aspect: f64) -> DMat4 {
        let view = DMat4::look_at_rh(self.position - origin, self.target - origin, self.up);
        let proj = DMat4::perspective_rh(self.fov_y_deg.to_radians(), aspect, NEAR, FAR);
        proj * view
    }

    /// Focal length in pixels for an image `height` pixels tall.
    pub fn focal_px(&self, height: u32) -> f64 {
        height as f64 / 2.0 / (self.fov_y_deg.to_radians() / 2.0).tan()
    }

    /// Pixel coordinates (x right, y down, pixel centres at +0.5) of world point `p`, or
    /// None behind the camera.
    pub fn project(&self, p: DVec3, width: u32, height: u32) -> Option<Vec2> {
        let vp = self.view_proj(DVec3::ZERO, width as f64 / height as f64);
        let c = vp * p.extend(1.0);
        if c.w <= 1e-9 {
            return None;
        }
        let (x, y) = (c.x / c.w, c.y / c.w);
        Some(Vec2::new(
            ((x + 1.0) / 2.0 * width as f64) as f32,
            ((1.0 - y) / 2.0 * height as f64) as f32,
        ))
    }

    /// An audience's view of the box `lo..hi`: standing 1.7 m above the ground, in front of
    /// the box's widest horizontal face, far enough back that its bounding sphere fits the
    /// vertical field of view, looking at its centre.
    pub fn framing(lo: DVec3, hi: DVec3, fov_y_deg: f64, aspect: f64) -> Self {
        let c = (lo + hi) / 2.0;
        let r = ((hi - lo).length() / 2.0).max(1.0);
        let d = fit_distance(r, fov_y_deg, aspect);
        // Look across the thinner horizontal extent, so the widest face is seen.
        let ext = hi - lo;
        let dir = if ext.x < ext.y { DVec3::X } else { DVec3::Y };
        let mut eye = c - dir * d;
        eye.z = 1.7;
        Self {
            position: eye,
            target: c,
            up: DVec3::Z,
            fov_y_deg,
        }
    }
}

/// Share of the frame's larger side the box `fit_box` frames fills (the rest keeps the
/// lights' glow inside the frame).
pub const FILL: f64 = 0.8;

impl Camera {
    /// The box `lo..hi` seen along this camera's line of sight, moved so that the box's
    /// projected corners are centred and fill [`FILL`] of the frame's width or height
    /// (whichever binds); `keep_eye_z` keeps the eye at its height (an audience on the
    /// ground), moving it horizontally only.
    pub fn fit_box(mut self, lo: DVec3, hi: DVec3, aspect: f64, keep_eye_z: bool) -> Self {
        let corners: Vec<DVec3> = (0..8)
            .map(|k| {
                DVec3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                )
            })
            .collect();
        let tan_v = (self.fov_y_deg.to_radians() / 2.0).tan();
        let eye_z = self.position.z;
        for _ in 0..8 {
            let f = (self.target - self.position).normalize();
            let r = f.cross(self.up).normalize_or(DVec3::X);
            let u = r.cross(f);
            let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            let mut behind = false;
            for p in &corners {
                let q = *p - self.position;
                let z = q.dot(f);
                if z <= 2.0 * NEAR {
                    behind = true;
                    break;
                }
                let (x, y) = (q.dot(r) / (z * tan_v * aspect), q.dot(u) / (z * tan_v));
                (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
            }
            let back = self.position - self.target;
            let dist = back.length();
            if behind {
                self.position = self.target + 2.0 * back;
                continue;
            }
            let shift = r * ((x0 + x1) / 2.0 * dist * tan_v * aspect)
                + u * ((y0 + y1) / 2.0 * dist * tan_v);
            let s = ((x1 - x0) / 2.0).max((y1 - y0) / 2.0) / FILL;
            self.target += shift;
            self.position = self.target + back * s.max(1e-3);
            if keep_eye_z {
                self.position.z = eye_z;
            }
        }
        self
    }
}
