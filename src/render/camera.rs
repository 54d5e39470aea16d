//! The perspective camera, and its modes: fixed (the file's position and target), an
//! audience on the ground, a view from above at an angle, or following the formation.

use glam::{DMat4, DVec3, Mat4, Vec2};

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

    /// `view_proj` in f32 for the shaders.
    pub fn view_proj_f32(&self, origin: DVec3, aspect: f64) -> Mat4 {
        self.view_proj(origin, aspect).as_mat4()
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
