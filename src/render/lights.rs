//! LED colours: constant, a gradient across the formation, a fade over time, or (debug) a
//! heat map of each drone's formation error with its legend.

use glam::{DVec3, Vec3};

/// How drones are coloured. Colours are linear RGB in [0, 1].
#[derive(Clone, Debug, PartialEq)]
pub enum Lights {
    /// Every drone the same colour.
    Constant(Vec3),
    /// From `from` to `to` across the formation (by drone index).
    Gradient {
        /// Colour of drone 0.
        from: Vec3,
        /// Colour of the last drone.
        to: Vec3,
    },
    /// From `from` to `to` between `start_s` and `end_s` (linear in time).
    Fade {
        /// Colour before `start_s`.
        from: Vec3,
        /// Colour after `end_s`.
        to: Vec3,
        /// Start of the fade, s.
        start_s: f64,
        /// End of the fade, s.
        end_s: f64,
    },
    /// Debug: colour by formation error |p - r|, blue at 0 to red at `max_m` and above.
    Error {
        /// Error at the top of the scale, m.
        max_m: f64,
    },
    /// A show's lights: each drone's colour in each keyframe (`colors[k n + i]`), blended
    /// along the timeline's segments with their time scaling.
    Timeline {
        /// Colours per keyframe and drone (linear RGB).
        colors: Vec<[f32; 3]>,
        /// The timeline.
        segments: Vec<crate::reference::Segment>,
        /// Start-delay levels per keyframe and drone (empty: all 0).
        levels: Vec<u8>,
    },
}

impl Default for Lights {
    /// Warm white, the show default.
    fn default() -> Self {
        Lights::Constant(Vec3::new(1.0, 0.85, 0.6))
    }
}

/// The heat map: blue → cyan → green → yellow → red over `x` in [0, 1].
pub fn heat(x: f32) -> Vec3 {
    let x = x.clamp(0.0, 1.0);
    let stops = [
        Vec3::new(0.1, 0.2, 1.0),
        Vec3::new(0.0, 0.9, 1.0),
        Vec3::new(0.1, 1.0, 0.2),
        Vec3::new(1.0, 0.9, 0.0),
        Vec3::new(1.0, 0.1, 0.05),
    ];
    let f = x * (stops.len() - 1) as f32;
    let k = (f as usize).min(stops.len() - 2);
    stops[k].lerp(stops[k + 1], f - k as f32)
}

impl Lights {
    /// Whether colours change from frame to frame (so they are uploaded per frame).
    pub fn varies(&self) -> bool {
        matches!(
            self,
            Lights::Fade { .. } | Lights::Error { .. } | Lights::Timeline { .. }
        )
    }

    /// Each drone's colour at time `t` (s); `errors` are the body errors |p - r| (m), needed
    /// only by the heat map.
    pub fn colors(&self, n: usize, t: f64, errors: Option<&[f64]>) -> Vec<[f32; 4]> {
        let c4 = |c: Vec3| [c.x, c.y, c.z, 1.0];
        match *self {
            Lights::Timeline {
                ref colors,
                ref segments,
                ref levels,
            } => {
                let Some(seg) = crate::reference::segment_at(segments, t) else {
                    return vec![[1.0; 4]; n];
                };
                let level = |i: usize| levels.get(seg.to * n + i).map_or(0, |&l| l as usize);
                (0..n)
                    .map(|i| {
                        let s = crate::reference::blend_level(seg, t, level(i))[0] as f32;
                        let a = Vec3::from(colors[seg.from * n + i]);
                        let b = Vec3::from(colors[seg.to * n + i]);
                        c4(a.lerp(b, s))
                    })
                    .collect()
            }
            Lights::Constant(c) => vec![c4(c); n],
            Lights::Gradient { from, to } => (0..n)
                .map(|i| c4(from.lerp(to, i as f32 / (n.max(2) - 1) as f32)))
                .collect(),
            Lights::Fade {
                from,
                to,
                start_s,
                end_s,
            } => {
                let a = if end_s > start_s {
                    ((t - start_s) / (end_s - start_s)).clamp(0.0, 1.0)
                } else {
                    (t >= start_s) as u8 as f64
                };
                vec![c4(from.lerp(to, a as f32)); n]
            }
            Lights::Error { max_m } => {
                let e = errors.unwrap_or(&[]);
                (0..n)
                    .map(|i| c4(heat((e.get(i).copied().unwrap_or(0.0) / max_m) as f32)))
                    .collect()
            }
        }
    }
}

/// Body errors |p_i - r_i| of the positions against the reference at time `t`.
pub fn body_errors(
    reference: &crate::reference::Reference,
    positions: &[DVec3],
    t: f64,
) -> Vec<f64> {
    let f = reference.frame(t);
    positions
        .iter()
        .enumerate()
        .map(|(i, p)| p.distance(reference.eval(&f, i).p))
        .collect()
}
