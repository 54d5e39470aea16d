//! The show firmware's own failsafes, as Skybrush's ArduPilot fork has them
//! (`skybrush-io/ardupilot`, `libraries/AC_DroneShowManager/AC_DroneShowManager_Parameters.cpp`
//! and `DroneShow_Constants.h`, read at commit 05282a7): a drift flag, the bubble fence around
//! each drone's own trajectory (a timeout, then an action) and the hard geofence beyond the
//! site's fence (a timeout, then the motors off). Checked at every sample on the drones'
//! true positions against their planned ones; the actions go through `Backend::fail`, the
//! mechanism collisions use, so they fly alike on both backends.

use crate::reference::Reference;
use crate::site::polygon::Polygon;
use crate::world::faults::FaultMode;
use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};

/// What the bubble fence does once breached beyond its timeout (`BFENCE_ACT`: 0 none,
/// 1 report only (the firmware's default), 2 flash lights, 3 RTL, 4 land, 5 disarm).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BubbleAction {
    /// Nothing (`0`).
    None,
    /// Counted in the report (`1`, and `2`: lights do not change the flight).
    Report,
    /// Lands where it is (`4`).
    Land,
    /// Motors off: falls (`5`).
    Disarm,
}

impl BubbleAction {
    /// Its name in files: `none | report | land | disarm`.
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Report => "report",
            Self::Land => "land",
            Self::Disarm => "disarm",
        }
    }

    /// Parses `none | report | land | disarm`.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "none" => Self::None,
            "report" => Self::Report,
            "land" => Self::Land,
            "disarm" => Self::Disarm,
            _ => return None,
        })
    }
}

/// The hard geofence: a drone outside the site's fence by more than `distance_m` for
/// `timeout_s` has its motors cut (`HFENCE_DIST` 25 m, `HFENCE_TO` 5 s).
#[derive(Clone, Debug)]
pub struct HardFence {
    /// The site's fence, in the show's frame (the placement undone), m.
    pub polygon: Polygon,
    /// How far beyond it, m.
    pub distance_m: f64,
    /// How long outside, s.
    pub timeout_s: f64,
    /// A lower bound of how far the plan stays from the hard fence's boundary, m (the
    /// plan's least margin inside the site's fence, plus `distance_m`): a drone nearer its
    /// planned place than this cannot be beyond it.
    pub clearance_m: f64,
}

/// The failsafe settings (`[failsafe]`).
#[derive(Clone, Debug)]
pub struct Failsafe {
    /// Horizontal drift that raises the drift flag, m (`MAX_XY_ERR`, default 3).
    pub drift_xy_m: f64,
    /// Vertical drift that raises it, m (`MAX_Z_ERR`, default 3).
    pub drift_z_m: f64,
    /// Horizontal size of the bubble fence, m (`BFENCE_DXY`, default 10).
    pub bubble_xy_m: f64,
    /// Its vertical size, m (`BFENCE_DZ`, default 10).
    pub bubble_z_m: f64,
    /// Time outside it before its action, s (`BFENCE_TO`, default 5).
    pub bubble_timeout_s: f64,
    /// Its action (`BFENCE_ACT`, default report).
    pub bubble_action: BubbleAction,
    /// The hard fence, when the site has a fence and it is on.
    pub hard_fence: Option<HardFence>,
}

impl Failsafe {
    /// The defaults of every key, in one place: the show firmware's (Skybrush's ArduPilot
    /// fork: `MAX_XY_ERR`, `MAX_Z_ERR`, `BFENCE_*`); the hard fence comes from the site.
    pub const DEFAULT: Failsafe = Failsafe {
        drift_xy_m: 3.0,
        drift_z_m: 3.0,
        bubble_xy_m: 10.0,
        bubble_z_m: 10.0,
        bubble_timeout_s: 5.0,
        bubble_action: BubbleAction::Report,
        hard_fence: None,
    };

    /// The hard fence's default distance beyond the site's fence and timeout (m, s:
    /// `HFENCE_DIST` 25, `HFENCE_TO` 5); on by default (the firmware's `HFENCE_EN` is 0
    /// because it ships with no fence; here it acts only where the site has one).
    pub const HARD_FENCE: (f64, f64) = (25.0, 5.0);
}

/// One failsafe that acted.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct FailsafeEvent {
    /// The drone.
    pub drone: usize,
    /// When, s.
    pub time_s: f64,
    /// `bubble` or `hard_fence`.
    pub what: String,
    /// What it did: `report`, `land` or `disarm`.
    pub action: String,
}

/// What the failsafes saw over a flight (`metrics.json` `failsafe`).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct FailsafeReport {
    /// Drones whose drift flag was raised at some sample.
    pub drift_flagged: usize,
    /// Drones that left their bubble at some sample.
    pub left_bubble: usize,
    /// Drones outside their bubble at the end of the flight (failed ones excluded).
    pub outside_bubble_at_end: usize,
    /// Every action taken, in time order.
    pub events: Vec<FailsafeEvent>,
}

/// The monitor of one flight.
#[derive(Clone, Debug)]
pub struct Monitor {
    p: Failsafe,
    flagged: Vec<bool>,
    left: Vec<bool>,
    outside: Vec<bool>,
    bubble_since: Vec<Option<f64>>,
    bubble_acted: Vec<bool>,
    fence_since: Vec<Option<f64>>,
    /// Every action taken so far, in time order.
    events: Vec<FailsafeEvent>,
}

impl Monitor {
    /// A monitor of `n` drones.
    pub fn new(p: &Failsafe, n: usize) -> Self {
        Monitor {
            p: p.clone(),
            flagged: vec![false; n],
            left: vec![false; n],
            outside: vec![false; n],
            bubble_since: vec![None; n],
            bubble_acted: vec![false; n],
            fence_since: vec![None; n],
            events: Vec::new(),
        }
    }

    /// Whether a sample whose largest tracking error is at most `e_max` (m) can be skipped:
    /// every drone then lies within every threshold, which the monitor records as such
    /// (the timers restart), exactly as a sample of the positions would.
    pub fn quiet(&mut self, e_max: f64) -> bool {
        let p = &self.p;
        let least = p
            .drift_xy_m
            .min(p.drift_z_m)
            .min(p.bubble_xy_m)
            .min(p.bubble_z_m)
            .min(
                p.hard_fence
                    .as_ref()
                    .map_or(f64::INFINITY, |h| h.clearance_m),
            );
        // A NaN error is not quiet.
        if e_max.is_nan() || e_max >= least {
            return false;
        }
        self.outside.iter_mut().for_each(|o| *o = false);
        self.bubble_since.iter_mut().for_each(|s| *s = None);
        self.fence_since.iter_mut().for_each(|s| *s = None);
        true
    }

    /// The sample at `t` (s) of the positions `pos` (m) with `failed(i)` for the drones no
    /// longer flying: the drones to fail now, and how.
    pub fn sample(
        &mut self,
        t: f64,
        pos: &[DVec3],
        reference: &Reference,
        failed: impl Fn(usize) -> bool,
    ) -> Vec<(usize, FaultMode)> {
        let f = reference.frame(t);
        let mut out = Vec::new();
        for (i, p) in pos.iter().enumerate() {
            if failed(i) {
                self.outside[i] = false;
                continue;
            }
            let d = *p - reference.eval(&f, i).p;
            let (xy, z) = (DVec2::new(d.x, d.y).length(), d.z.abs());
            if xy > self.p.drift_xy_m || z > self.p.drift_z_m {
                self.flagged[i] = true;
            }
            let out_bubble = xy > self.p.bubble_xy_m || z > self.p.bubble_z_m;
            self.outside[i] = out_bubble;
            if out_bubble {
                self.left[i] = true;
                let since = *self.bubble_since[i].get_or_insert(t);
                if !self.bubble_acted[i] && t - since >= self.p.bubble_timeout_s {
                    self.bubble_acted[i] = true;
                    let mode = match self.p.bubble_action {
                        BubbleAction::None => None,
                        BubbleAction::Report => Some(None),
                        BubbleAction::Land => Some(Some(FaultMode::Land)),
                        BubbleAction::Disarm => Some(Some(FaultMode::Fall)),
                    };
                    if let Some(m) = mode {
                        self.event(i, t, "bubble", m);
                        if let Some(m) = m {
                            out.push((i, m));
                            continue;
                        }
                    }
                }
            } else {
                self.bubble_since[i] = None;
            }
            if let Some(h) = &self.p.hard_fence {
                if h.polygon.distance(DVec2::new(p.x, p.y)) > h.distance_m {
                    let since = *self.fence_since[i].get_or_insert(t);
                    if t - since >= h.timeout_s {
                        self.event(i, t, "hard_fence", Some(FaultMode::Fall));
                        out.push((i, FaultMode::Fall));
                    }
                } else {
                    self.fence_since[i] = None;
                }
            }
        }
        out
    }

    fn event(&mut self, i: usize, t: f64, what: &str, mode: Option<FaultMode>) {
        self.events.push(FailsafeEvent {
            drone: i,
            time_s: t,
            what: what.into(),
            action: match mode {
                None => "report",
                Some(FaultMode::Land) => "land",
                Some(_) => "disarm",
            }
            .into(),
        });
    }

    /// The report, with its counts.
    pub fn finish(&self) -> FailsafeReport {
        let count = |v: &[bool]| v.iter().filter(|&&b| b).count();
        FailsafeReport {
            drift_flagged: count(&self.flagged),
            left_bubble: count(&self.left),
            outside_bubble_at_end: count(&self.outside),
            events: self.events.clone(),
        }
    }
}

/// `[failsafe]` as written (each key the firmware parameter named beside it).
#[derive(Deserialize, Default, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct FileFailsafe {
    drift_xy_m: Option<f64>,
    drift_z_m: Option<f64>,
    bubble_xy_m: Option<f64>,
    bubble_z_m: Option<f64>,
    bubble_timeout_s: Option<f64>,
    bubble_action: Option<String>,
    hard_fence: Option<bool>,
    hard_fence_distance_m: Option<f64>,
    hard_fence_timeout_s: Option<f64>,
}

/// The hard fence's settings before a site gives it a polygon: (distance m, timeout s),
/// None when off.
pub type HardFenceKeys = Option<(f64, f64)>;

/// `[failsafe]` checked (defaults the firmware's; the hard fence on by default, acting only
/// where the site has a fence: the firmware's `HFENCE_EN` is 0 because it ships with no fence).
pub(crate) fn parse(
    ck: &crate::config::Check,
    f: &Option<FileFailsafe>,
) -> crate::error::Result<(Failsafe, HardFenceKeys)> {
    let none = FileFailsafe::default();
    let f = f.as_ref().unwrap_or(&none);
    let d = Failsafe::DEFAULT;
    let action = ck.kind(
        "failsafe.bubble_action",
        f.bubble_action.as_deref().unwrap_or(d.bubble_action.name()),
        &["none", "report", "land", "disarm"],
    )?;
    let fs = Failsafe {
        drift_xy_m: ck.positive("failsafe.drift_xy_m", f.drift_xy_m, d.drift_xy_m)?,
        drift_z_m: ck.positive("failsafe.drift_z_m", f.drift_z_m, d.drift_z_m)?,
        bubble_xy_m: ck.positive("failsafe.bubble_xy_m", f.bubble_xy_m, d.bubble_xy_m)?,
        bubble_z_m: ck.positive("failsafe.bubble_z_m", f.bubble_z_m, d.bubble_z_m)?,
        bubble_timeout_s: ck.non_negative(
            "failsafe.bubble_timeout_s",
            f.bubble_timeout_s,
            d.bubble_timeout_s,
        )?,
        bubble_action: BubbleAction::parse(action).unwrap_or(d.bubble_action),
        hard_fence: None,
    };
    let (distance, timeout) = Failsafe::HARD_FENCE;
    let hard = f.hard_fence.unwrap_or(true).then_some((
        ck.positive(
            "failsafe.hard_fence_distance_m",
            f.hard_fence_distance_m,
            distance,
        )?,
        ck.non_negative(
            "failsafe.hard_fence_timeout_s",
            f.hard_fence_timeout_s,
            timeout,
        )?,
    ));
    Ok((fs, hard))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::{Leader, Reference};

    fn still(n: usize) -> Reference {
        Reference {
            leader: Leader::Hold {
                position: DVec3::ZERO,
                heading: 0.0,
            },
            offsets: vec![DVec3::ZERO; n],
            spin: 0.0,
            motion: None,
        }
    }

    fn params(action: BubbleAction) -> Failsafe {
        Failsafe {
            drift_xy_m: 3.0,
            drift_z_m: 3.0,
            bubble_xy_m: 10.0,
            bubble_z_m: 10.0,
            bubble_timeout_s: 5.0,
            bubble_action: action,
            hard_fence: Some(HardFence {
                polygon: Polygon::new(vec![
                    DVec2::new(-20.0, -20.0),
                    DVec2::new(20.0, -20.0),
                    DVec2::new(20.0, 20.0),
                    DVec2::new(-20.0, 20.0),
                ])
                .unwrap(),
                distance_m: 25.0,
                timeout_s: 5.0,
                clearance_m: 25.0,
            }),
        }
    }

    /// Drone 0 drifts 4 m (flag only), drone 1 sits 12 m off its place (its bubble's action
    /// after 5 s), drone 2 is 30 m beyond the fence (motors off after 5 s), drone 3 goes in
    /// and out of its bubble every 2 s (the timeout restarts: nothing happens).
    #[test]
    fn each_failsafe_acts_after_its_timeout_and_not_before() {
        let r = still(4);
        for (action, mode) in [
            (BubbleAction::Report, None),
            (BubbleAction::Land, Some(FaultMode::Land)),
            (BubbleAction::Disarm, Some(FaultMode::Fall)),
        ] {
            let mut m = Monitor::new(&params(action), 4);
            let mut got = Vec::new();
            for k in 0..=100 {
                let t = k as f64 * 0.1;
                let out3 = (k / 20) % 2 == 0;
                let pos = [
                    DVec3::new(4.0, 0.0, 0.0),
                    DVec3::new(0.0, 12.0, 0.0),
                    DVec3::new(-50.0, 0.0, 0.0),
                    DVec3::new(0.0, 0.0, if out3 { 11.0 } else { 0.0 }),
                ];
                let down = |i: usize| got.iter().any(|g: &(usize, FaultMode, f64)| g.0 == i);
                let hits = m.sample(t, &pos, &r, down);
                got.extend(hits.into_iter().map(|(i, md)| (i, md, t)));
            }
            let rep = m.finish();
            assert_eq!(rep.drift_flagged, 4, "{action:?}");
            assert_eq!(rep.left_bubble, 3, "{action:?}: drone 2 is 50 m off too");
            let when = |i: usize| got.iter().find(|g| g.0 == i).map(|g| (g.1, g.2));
            assert_eq!(when(0), None);
            assert_eq!(when(3), None, "{action:?}: in and out restarts the timeout");
            match mode {
                None => assert_eq!(when(1), None),
                Some(md) => {
                    let (m1, t1) = when(1).unwrap();
                    assert!(m1 == md && (t1 - 5.0).abs() < 1e-9, "{action:?}: {t1}");
                }
            }
            // Drone 2 is outside its bubble too: with disarm the bubble acts first (same
            // sample); otherwise the hard fence cuts it at 5 s.
            let (m2, t2) = when(2).unwrap();
            assert!((t2 - 5.0).abs() < 1e-9, "{t2}");
            assert!(m2 == mode.unwrap_or(FaultMode::Fall) || m2 == FaultMode::Fall);
            assert!(rep
                .events
                .iter()
                .any(|e| e.drone == 1 && e.what == "bubble"));
        }
    }
}
