//! The plan against its site (`src/site`): every trajectory inside the geofence and below
//! its ceiling, and at least the audience distance from every audience area — exact on the
//! straight moves the plan is made of (the placement maps straight lines to straight lines).

use super::plan::Plan;
use super::safety::{Item, Report};
use crate::site::Site;
use std::fmt::Write;

/// Where on the plan a worst value was met: drone, segment, parameter along its move.
#[derive(Clone, Copy, Debug)]
struct At {
    value: f64,
    drone: usize,
    segment: usize,
    along: f64,
}

/// At most this many drones are named in a failure's message.
const NAMED: usize = 8;

/// The show time (s) at which drone `i` is `along` its move on segment `k` (0 at its
/// start): bisection on the segment's time scaling, monotone in time.
fn time_at(plan: &Plan, k: usize, i: usize, along: f64) -> f64 {
    let seg = &plan.segments[k];
    if seg.from == seg.to {
        return seg.t0;
    }
    let (mut lo, mut hi) = (seg.t0, seg.t1);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if plan.position_on(seg, i, mid).1 < along {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Per drone, the worst of `f(segment start, end)` (show frame, m) over its moves
/// (`lower` keeps the smallest value, else the largest); `f` also gives the parameter along
/// the move of its worst point.
fn per_drone(
    plan: &Plan,
    lower: bool,
    f: impl Fn(glam::DVec3, glam::DVec3) -> (f64, f64),
) -> Vec<At> {
    let mut out: Vec<At> = (0..plan.n)
        .map(|i| At {
            value: if lower {
                f64::INFINITY
            } else {
                f64::NEG_INFINITY
            },
            drone: i,
            segment: 0,
            along: 0.0,
        })
        .collect();
    for (k, seg) in plan.segments.iter().enumerate() {
        let (a, b) = (plan.keyframe(seg.from), plan.keyframe(seg.to));
        for (i, w) in out.iter_mut().enumerate() {
            let (v, along) = f(a[i], b[i]);
            if (lower && v < w.value) || (!lower && v > w.value) {
                *w = At {
                    value: v,
                    drone: i,
                    segment: k,
                    along,
                };
            }
        }
    }
    out
}

/// One item for `rep` from per-drone worsts, and the message naming the drones that fail.
fn item(plan: &Plan, name: &str, limit: f64, lower: bool, worsts: &[At]) -> (Item, Vec<At>) {
    let fails = |w: &At| {
        if lower {
            w.value + 1e-9 < limit
        } else {
            w.value > limit + 1e-9
        }
    };
    let mut bad: Vec<At> = worsts.iter().copied().filter(fails).collect();
    bad.sort_by(|a, b| {
        let o = a.value.total_cmp(&b.value);
        if lower {
            o
        } else {
            o.reverse()
        }
    });
    let worst = worsts
        .iter()
        .copied()
        .reduce(|a, b| {
            if (lower && b.value < a.value) || (!lower && b.value > a.value) {
                b
            } else {
                a
            }
        })
        .expect("a plan has drones");
    let t = time_at(plan, worst.segment, worst.drone, worst.along);
    (
        Item {
            name: name.into(),
            limit,
            worst: worst.value,
            drones: vec![worst.drone],
            time_s: t,
            ok: bad.is_empty(),
            over_s: None,
            envelope: None,
        },
        bad,
    )
}

/// `" drone 12 at 41.3 m (t = 63.20 s, during ...), ..."` for the first [`NAMED`] of `bad`.
fn named(plan: &Plan, bad: &[At], unit: &str) -> String {
    let mut s = String::new();
    for (k, w) in bad.iter().take(NAMED).enumerate() {
        let t = time_at(plan, w.segment, w.drone, w.along);
        let _ = write!(
            s,
            "{}drone {} at {:.2} {unit} (t = {t:.2} s, {})",
            if k == 0 { "" } else { "; " },
            w.drone,
            w.value,
            super::during(plan, t)
        );
    }
    if bad.len() > NAMED {
        let _ = write!(s, "; and {} more", bad.len() - NAMED);
    }
    s
}

/// Per drone, its least margin inside `fence` over its moves placed on `site`, m (negative
/// outside).
fn fence_worsts(site: &Site, fence: &crate::site::Fence, plan: &Plan) -> Vec<At> {
    per_drone(plan, true, |a, b| {
        fence
            .polygon
            .inside_margin(site.to_site(a), site.to_site(b))
    })
}

/// The plan's least margin inside the site's fence, m (negative outside; +inf without a
/// fence).
pub fn fence_margin(site: &Site, plan: &Plan) -> f64 {
    site.fence.as_ref().map_or(f64::INFINITY, |f| {
        fence_worsts(site, f, plan)
            .iter()
            .map(|w| w.value)
            .fold(f64::INFINITY, f64::min)
    })
}

/// Adds the site's checks to the plan report `rep` (none without a site) and returns, for
/// each that fails, which drones, when and by how much, and what to change.
pub fn check(site: Option<&Site>, plan: &Plan, rep: &mut Report) -> Vec<String> {
    let Some(site) = site else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let place =
        "move the show on the site (placement.origin_m, placement.heading_deg) or make it smaller";
    if let Some(f) = &site.fence {
        let w = fence_worsts(site, f, plan);
        let (it, bad) = item(plan, "inside the site's fence (m)", 0.0, true, &w);
        rep.items.push(it);
        if !bad.is_empty() {
            out.push(format!(
                "site {:?}: {} drone(s) leave the fence (a negative margin is how far outside): {}; {place}",
                site.name,
                bad.len(),
                named(plan, &bad, "m")
            ));
        }
        if let Some(c) = f.ceiling_m {
            // Heights: a straight move is highest at one of its ends.
            let w = per_drone(plan, false, |a, b| {
                if a.z >= b.z {
                    (a.z, 0.0)
                } else {
                    (b.z, 1.0)
                }
            });
            let (it, bad) = item(plan, "below the fence's ceiling (m)", c, false, &w);
            rep.items.push(it);
            if !bad.is_empty() {
                out.push(format!(
                    "site {:?}: {} drone(s) fly above the fence's {c} m ceiling: {}; lower the show",
                    site.name,
                    bad.len(),
                    named(plan, &bad, "m")
                ));
            }
        }
    }
    if !site.audience.is_empty() {
        // Per drone, the nearest approach to any area (and which area, for the message).
        let per_area: Vec<Vec<At>> = site
            .audience
            .iter()
            .map(|a| {
                per_drone(plan, true, |p, q| {
                    a.polygon.segment_distance(site.to_site(p), site.to_site(q))
                })
            })
            .collect();
        let mut w = per_area[0].clone();
        let mut area = vec![0usize; plan.n];
        for (k, pa) in per_area.iter().enumerate().skip(1) {
            for i in 0..plan.n {
                if pa[i].value < w[i].value {
                    (w[i], area[i]) = (pa[i], k);
                }
            }
        }
        let d = site.audience_distance_m;
        let (it, bad) = item(plan, "distance from the audience (m)", d, true, &w);
        rep.items.push(it);
        if !bad.is_empty() {
            let mut areas: Vec<usize> = bad.iter().map(|b| area[b.drone]).collect();
            areas.sort_unstable();
            areas.dedup();
            let names: Vec<String> = areas
                .iter()
                .map(|&k| format!("{:?}", site.audience[k].name))
                .collect();
            out.push(format!(
                "site {:?}: {} drone(s) come within the {d} m audience distance of {}: {}; {place}",
                site.name,
                bad.len(),
                names.join(", "),
                named(plan, &bad, "m")
            ));
        }
    }
    out
}

/// Where a drone that fell came down, on the site.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Impact {
    /// The drone.
    pub drone: usize,
    /// When it failed, s.
    pub time_s: f64,
    /// Where it lies at the end of the flight, site coordinates (x north, y west), m.
    pub site_m: [f64; 2],
    /// Its height then, m (0: on the ground).
    pub z_m: f64,
    /// Horizontal distance to the nearest audience area, m (0 inside one; None without
    /// audience areas).
    pub audience_m: Option<f64>,
    /// That area's name.
    pub area: Option<String>,
}

impl Impact {
    /// Whether it came down inside an audience area.
    pub fn in_audience(&self) -> bool {
        self.audience_m == Some(0.0)
    }
}

/// The impact points of the drones that fell (motors off: collisions, the bubble fence's
/// `disarm`, the hard fence) in `m`, on `site` (the show's frame when there is none).
pub fn impacts(site: Option<&Site>, m: &crate::sim::metrics::Metrics) -> Vec<Impact> {
    m.failed_drones
        .iter()
        .filter(|f| f.mode == "fall")
        .map(|f| {
            let p = glam::DVec3::from_array(f.final_position_m);
            let q = site.map_or(glam::DVec2::new(p.x, p.y), |s| s.to_site(p));
            let near = site.and_then(|s| {
                s.audience
                    .iter()
                    .map(|a| (a.polygon.distance(q), a.name.clone()))
                    .min_by(|a, b| a.0.total_cmp(&b.0))
            });
            Impact {
                drone: f.drone,
                time_s: f.time_s,
                site_m: [q.x, q.y],
                z_m: p.z,
                audience_m: near.as_ref().map(|n| n.0),
                area: near.map(|n| n.1),
            }
        })
        .collect()
}

/// A few lines on what the failsafes did and where the fallen drones lie.
pub fn describe_failsafes(
    site: Option<&Site>,
    m: &crate::sim::metrics::Metrics,
    impacts: &[Impact],
) -> String {
    let mut s = String::new();
    if let Some(f) = &m.failsafe {
        let count = |what: &str, action: &str| {
            f.events
                .iter()
                .filter(|e| e.what == what && e.action == action)
                .count()
        };
        let _ = writeln!(
            s,
            "failsafes: drift flag raised on {} drone(s); {} left their bubble fence ({} still outside at the end; {} reported, {} landed, {} disarmed); hard fence cut {}",
            f.drift_flagged,
            f.left_bubble,
            f.outside_bubble_at_end,
            count("bubble", "report"),
            count("bubble", "land"),
            count("bubble", "disarm"),
            count("hard_fence", "disarm"),
        );
    }
    if !impacts.is_empty() {
        let inside = impacts.iter().filter(|i| i.in_audience()).count();
        let nearest = impacts
            .iter()
            .filter_map(|i| i.audience_m.map(|d| (d, i)))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        let _ = write!(s, "fell: {} drone(s)", impacts.len());
        match (site, nearest) {
            (Some(site), Some((d, i))) => {
                let _ = writeln!(
                    s,
                    "; {inside} inside an audience area of site {:?}; nearest impact {d:.1} m from {:?} (drone {} at [{:.1}, {:.1}] m)",
                    site.name,
                    i.area.as_deref().unwrap_or(""),
                    i.drone,
                    i.site_m[0],
                    i.site_m[1]
                );
            }
            _ => {
                let _ = writeln!(s, " (no site with audience areas to judge them against)");
            }
        }
    }
    s
}
