//! The camera of each frame: the file's `[camera]` mode, or the default picked from the
//! reference — follow a formation that travels, look from above at an angle on one that is
//! flat, stand with the audience in front of one that stands up (a show's wall of lights);
//! the still ones framed on the whole flight's box, filling 80 % of the frame's width or
//! height.

use crate::render::{Camera, CameraMode, Orbit};
use crate::sim::Scenario;
use glam::DVec3;

/// Instants of the run sampled to survey it.
const INSTANTS: usize = 64;
/// Most drones sampled per instant.
const SAMPLED: usize = 4096;

/// What the survey of the reference over the run found.
#[derive(Clone, Debug, PartialEq)]
pub struct Survey {
    /// The box the references fill over the run, m.
    pub lo: DVec3,
    /// Its upper corner, m.
    pub hi: DVec3,
    /// Largest distance of a drone from the formation's centroid, over the run and over the
    /// initial positions (reference + initial deviation), m.
    pub radius: f64,
    /// Farthest the centroid gets from where it starts, m.
    pub travel: f64,
}

/// The drones sampled: every `stride`-th.
fn sampled(n: usize) -> impl Iterator<Item = usize> + Clone {
    (0..n).step_by((n / SAMPLED).max(1))
}

/// The reference centroid of the sampled drones at `t`.
fn centroid(sc: &Scenario, t: f64) -> DVec3 {
    let r = &sc.reference;
    let f = r.frame(t);
    let (sum, k) = sampled(r.offsets.len()).fold((DVec3::ZERO, 0usize), |(s, k), i| {
        (s + r.eval(&f, i).p, k + 1)
    });
    sum / k.max(1) as f64
}

/// Surveys `duration` s of `sc`'s reference.
pub fn survey(sc: &Scenario, duration: f64) -> Survey {
    let r = &sc.reference;
    let n = r.offsets.len();
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    let c0 = centroid(sc, 0.0);
    let (mut radius, mut travel) = (0.0f64, 0.0f64);
    for k in 0..=INSTANTS {
        let t = duration * k as f64 / INSTANTS as f64;
        let f = r.frame(t);
        let c = centroid(sc, t);
        travel = travel.max(c.distance(c0));
        for i in sampled(n) {
            let p = r.eval(&f, i).p;
            lo = lo.min(p);
            hi = hi.max(p);
            radius = radius.max(p.distance(c));
        }
    }
    let f0 = r.frame(0.0);
    for i in sampled(n.min(sc.initial.len())) {
        radius = radius.max((r.eval(&f0, i).p + sc.initial[i].position).distance(c0));
    }
    if n == 0 {
        (lo, hi) = (DVec3::ZERO, DVec3::ZERO);
    }
    Survey {
        lo,
        hi,
        radius,
        travel,
    }
}

impl Survey {
    /// The default mode: `follow` when the formation travels more than twice its radius,
    /// else `overhead` when the flight is flat (its height under a third of its horizontal
    /// extent), else `audience`.
    pub fn default_mode(&self) -> CameraMode {
        let ext = self.hi - self.lo;
        if self.travel > 2.0 * self.radius {
            CameraMode::Follow(Orbit::default())
        } else if ext.z < ext.x.max(ext.y) / 3.0 {
            CameraMode::Overhead(Orbit::default())
        } else {
            CameraMode::Audience { fov_y_deg: 50.0 }
        }
    }
}

/// A camera that stays, or one that follows.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Place {
    Still(Camera),
    Follow(Orbit),
}

/// Places the camera at each frame.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraRig {
    /// The mode flown (the file's, or the default).
    pub mode: CameraMode,
    place: Place,
    radius: f64,
    aspect: f64,
}

impl CameraRig {
    /// The rig of `mode` (None: [`Survey::default_mode`]) for `duration` s of `sc` in
    /// frames of `aspect` (width / height).
    pub fn new(mode: Option<CameraMode>, sc: &Scenario, duration: f64, aspect: f64) -> Self {
        let s = survey(sc, duration);
        let mode = mode.unwrap_or_else(|| s.default_mode());
        let place = match mode {
            CameraMode::Fixed(c) => Place::Still(c),
            CameraMode::Audience { fov_y_deg } => Place::Still(
                Camera::framing(s.lo, s.hi, fov_y_deg, aspect).fit_box(s.lo, s.hi, aspect, true),
            ),
            CameraMode::Overhead(o) => {
                let c = (s.lo + s.hi) / 2.0;
                let r = ((s.hi - s.lo).length() / 2.0).max(s.radius);
                let cam = o.camera(c, o.direction(DVec3::NEG_Y), r, aspect);
                Place::Still(cam.fit_box(s.lo, s.hi, aspect, false))
            }
            CameraMode::Follow(o) => Place::Follow(o),
        };
        Self {
            mode,
            place,
            radius: s.radius,
            aspect,
        }
    }

    /// The camera at show time `t` (s).
    pub fn at(&self, sc: &Scenario, t: f64) -> Camera {
        let o = match self.place {
            Place::Still(c) => return c,
            Place::Follow(o) => o,
        };
        let v = sc.reference.frame(t).leader.v;
        let back = if v.x.abs() + v.y.abs() > 1e-6 {
            -v
        } else {
            DVec3::NEG_Y
        };
        o.camera(centroid(sc, t), o.direction(back), self.radius, self.aspect)
    }
}
