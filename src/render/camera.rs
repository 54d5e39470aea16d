//! The perspective camera: from the scenario, or framing the swarm's reference bounds as an
//! audience on the ground would see it.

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
        let half = (fov_y_deg.to_radians() / 2.0)
            .min((fov_y_deg.to_radians() / 2.0 * aspect).atan().max(0.1));
        let d = 1.15 * r / half.sin();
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
