//! Trajectories as CSV, one file per drone (`t,x,y,z,r,g,b`: seconds, metres, 0..255 sRGB,
//! and in wind `wind_x,wind_y,wind_z`, m/s: what the drone flew through; with an energy
//! model `power_w,energy_wh`: the electrical power of the planned motion and the energy
//! since takeoff), the form show tools import; sampled from the plan every `dt` seconds and
//! at every segment boundary.

use super::plan::Plan;
use super::rows::{push_milli, push_rgb, push_uint, Rows, TimeColumn};
pub use super::srgb::srgb8;
use super::srgb::{LastByte, Srgb8Steps};
use crate::error::Result;
use crate::io::write_dir_atomic;
use crate::reference::{blend_level, segment_at, Segment};
use std::path::Path;

/// Sample times: every `dt` s and every segment start and end, sorted.
fn times(segments: &[Segment], end: f64, dt: f64) -> Vec<f64> {
    let mut t: Vec<f64> = (0..=((end / dt).floor() as usize))
        .map(|k| k as f64 * dt)
        .collect();
    for s in segments {
        for l in 0..s.levels.max(1) {
            let m = s.level(l);
            t.extend([m.t0, m.t1]);
        }
    }
    t.push(end);
    t.sort_by(|a, b| a.total_cmp(b));
    t.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    t
}

/// The time scaling of every sample instant at every start-delay level of its segment:
/// the same for all the drones of a level, so computed once for the whole export (by
/// `blend_level`, as `plan.position` computes it).
struct Scalings {
    /// Each instant's segment (empty where the plan has none).
    seg: Vec<u32>,
    /// `s[start[k]..start[k + 1]]`: instant `k`'s scaling at each level of its segment.
    start: Vec<u32>,
    s: Vec<f64>,
}

impl Scalings {
    fn new(plan: &Plan, ts: &[f64]) -> Self {
        let segs = &plan.segments;
        let mut sc = Scalings {
            seg: Vec::new(),
            start: vec![0],
            s: Vec::new(),
        };
        if segs.is_empty() {
            return sc;
        }
        for &t in ts {
            let k = segs.partition_point(|s| s.t0 <= t).saturating_sub(1);
            let seg = &segs[k];
            sc.seg.push(k as u32);
            sc.s.extend((0..seg.levels.max(1)).map(|l| blend_level(seg, t, l)[0]));
            sc.start.push(sc.s.len() as u32);
        }
        sc
    }
}

/// Drone `i`'s planned position and light along its track, from the instants' shared
/// scalings (as `plan.position` and [`light8`] give them, bit for bit); a hold's light is
/// converted to sRGB once, a blend's by the table of sRGB steps.
struct Track<'a> {
    plan: &'a Plan,
    scalings: &'a Scalings,
    steps: &'static Srgb8Steps,
    i: usize,
    /// The segment of the last instant, as this drone flies it.
    on: Option<OnSegment>,
    /// The last light: its segment, its blend's bits and the 8-bit colour.
    last: Option<(usize, u32, [u8; 3])>,
    /// Each channel's last byte and its range.
    last_bytes: [LastByte; 3],
}

/// One drone on one segment: what its rows there share.
#[derive(Clone, Copy)]
struct OnSegment {
    /// The segment.
    segk: usize,
    /// The drone's start-delay level on it.
    level: usize,
    /// Its keyframe at the start and the move to the end, m.
    from: glam::DVec3,
    d: glam::DVec3,
    /// Its lights at the start and the end (linear).
    ca: [f32; 3],
    cb: [f32; 3],
}

impl<'a> Track<'a> {
    fn new(plan: &'a Plan, scalings: &'a Scalings, i: usize) -> Self {
        Self {
            plan,
            scalings,
            steps: Srgb8Steps::get(),
            i,
            on: None,
            last: None,
            last_bytes: [LastByte::default(); 3],
        }
    }

    /// Position (m) and 8-bit sRGB light at instant `k`, time `t` (s); None where the plan
    /// has no segment.
    fn at(&mut self, k: usize, t: f64) -> Option<(glam::DVec3, [u8; 3])> {
        let (plan, sc, i, n) = (self.plan, self.scalings, self.i, self.plan.n);
        let segk = *sc.seg.get(k)? as usize;
        let on = match self.on {
            Some(on) if on.segk == segk => on,
            _ => {
                let seg = &plan.segments[segk];
                let from = plan.keyframes[seg.from * n + i];
                let on = OnSegment {
                    segk,
                    level: plan.level(seg, i),
                    from,
                    d: plan.keyframes[seg.to * n + i] - from,
                    ca: plan.colors[seg.from * n + i],
                    cb: plan.colors[seg.to * n + i],
                };
                self.on = Some(on);
                on
            }
        };
        let (a, b) = (sc.start[k] as usize, sc.start[k + 1] as usize);
        let s = if on.level < b - a {
            sc.s[a + on.level]
        } else {
            blend_level(&plan.segments[segk], t, on.level)[0]
        };
        let p = on.from + s * on.d;
        let q = s as f32;
        let c = match self.last {
            Some((k0, bits, c)) if k0 == segk && bits == q.to_bits() => c,
            _ => {
                let (ca, cb) = (on.ca, on.cb);
                let (steps, [l0, l1, l2]) = (self.steps, &mut self.last_bytes);
                let c = [
                    steps.byte(ca[0] + q * (cb[0] - ca[0]), l0),
                    steps.byte(ca[1] + q * (cb[1] - ca[1]), l1),
                    steps.byte(ca[2] + q * (cb[2] - ca[2]), l2),
                ];
                self.last = Some((segk, q.to_bits(), c));
                c
            }
        };
        Some((p, c))
    }
}

/// Drone `i`'s planned light at `t` (s) as 8-bit sRGB: the keyframes' colours blended as
/// the drone moves between them (what the renderer and every export show).
pub fn light8(plan: &Plan, i: usize, t: f64) -> [u8; 3] {
    let Some(seg) = segment_at(&plan.segments, t) else {
        return plan.colors[i].map(srgb8);
    };
    blend8(plan, seg, i, plan.position_on(seg, i, t).1 as f32)
}

/// Drone `i`'s light on `seg` at time scaling `q`, as 8-bit sRGB.
fn blend8(plan: &Plan, seg: &Segment, i: usize, q: f32) -> [u8; 3] {
    let n = plan.n;
    let (ca, cb) = (plan.colors[seg.from * n + i], plan.colors[seg.to * n + i]);
    [0, 1, 2].map(|k| srgb8(ca[k] + q * (cb[k] - ca[k])))
}

/// Drone `i`'s CSV at the times `ts` (their text in `tcol`, None where a time is too large
/// for a row).
#[allow(clippy::too_many_arguments)]
fn drone_csv(
    plan: &Plan,
    i: usize,
    ts: &[f64],
    tcol: Option<&TimeColumn>,
    scalings: &Scalings,
    wind: Option<&WindAlong>,
    power: Option<&PlanPower>,
    s: &mut Vec<u8>,
) {
    s.reserve(80 * ts.len() + 60);
    s.extend_from_slice(if wind.is_some() {
        b"t,x,y,z,r,g,b,wind_x,wind_y,wind_z"
    } else {
        b"t,x,y,z,r,g,b"
    });
    s.extend_from_slice(if power.is_some() {
        b",power_w,energy_wh\n"
    } else {
        b"\n"
    });
    let mut track = Track::new(plan, scalings, i);
    let mut rows = Rows::default();
    // The energy since the start (trapezoids between the rows), J, and the last row's power.
    let (mut energy, mut last) = (0.0f64, None::<(f64, f64)>);
    for (k, &t) in ts.iter().enumerate() {
        let Some((p, c)) = track.at(k, t) else {
            continue;
        };
        let w = wind.map(|w| w.at(plan, i, t));
        let row_end = s.len();
        match tcol {
            Some(tcol) if rows.push(s, tcol.padded(k), p, c, w) => {}
            _ => {
                for x in [t, p.x, p.y, p.z] {
                    push_milli(s, x);
                    s.push(b',');
                }
                push_rgb(s, c);
                for x in w.iter().flat_map(|w| w.to_array()) {
                    s.push(b',');
                    push_milli(s, x);
                }
                s.push(b'\n');
            }
        }
        if let Some(pp) = power {
            let watts = pp.at(plan, i, t, w.unwrap_or_default());
            if let Some((t0, w0)) = last {
                energy += 0.5 * (w0 + watts) * (t - t0);
            }
            last = Some((t, watts));
            debug_assert!(s.len() > row_end && s.last() == Some(&b'\n'));
            s.pop();
            for x in [watts, energy / crate::model::energy::J_PER_WH] {
                s.push(b',');
                push_milli(s, x);
            }
            s.push(b'\n');
        }
    }
}

/// The electrical power of each drone's planned motion, for the export: the thrust that
/// flies the plan's acceleration against gravity and the drag of the air it flies in,
/// through the drone's energy model (`model/energy.rs`); a drone on the ground draws none.
pub struct PlanPower {
    /// The energy model.
    pub power: crate::model::energy::Power,
    /// The drone's drag per unit mass `k`, 1/m.
    pub drag_k: f64,
}

impl PlanPower {
    /// Drone `i`'s power at show time `t` in wind `w` (m/s), W.
    pub fn at(&self, plan: &Plan, i: usize, t: f64, w: glam::DVec3) -> f64 {
        const H: f64 = 1e-3;
        let (p, v) = plan.motion(i, t);
        let a = (plan.motion(i, t + H).1 - plan.motion(i, (t - H).max(0.0)).1)
            / (t + H - (t - H).max(0.0));
        let air = v - w;
        let thrust = a
            + glam::DVec3::new(0.0, 0.0, crate::world::GRAVITY)
            + self.drag_k * air.length() * air;
        self.power.power(thrust, v, w, p.z <= 1e-9)
    }
}

/// The wind each drone flies through, for the export: the world's own field as the flight
/// applies it (the uniform part now; the turbulence as last sampled, held between samples,
/// at the drone's position then), evaluated on the planned position, m/s. The flown
/// position is within the tracking error of it, and the field's scales are tens to
/// hundreds of metres (Dryden's L_u, L_w), so the drone felt this to within that.
pub struct WindAlong<'a> {
    /// The world.
    pub world: &'a crate::world::World,
    /// Control period, s.
    pub dt: f64,
    /// The show origin (turbulence is sampled relative to it), m.
    pub origin: glam::DVec3,
    /// The ground's height, m (world z: the wind profile's zero).
    pub ground_z: f64,
}

impl WindAlong<'_> {
    /// Drone `i`'s wind at show time `t`, m/s.
    pub fn at(&self, plan: &Plan, i: usize, t: f64) -> glam::DVec3 {
        let step = (t / self.dt + 1e-9).floor().max(0.0) as u64;
        let uniform = self.world.uniform_wind(step as f64 * self.dt);
        let p = plan.position(i, t).0;
        let profile = self.world.mean_at(p.z - self.ground_z) - self.world.mean;
        let turb = self
            .world
            .turbulence
            .as_ref()
            .map_or(glam::DVec3::ZERO, |tb| {
                let every = tb.every(self.dt).max(1) as u64;
                let t0 = (step - step % every) as f64 * self.dt;
                tb.at(plan.position(i, t0).0 - self.origin, tb.shift(t0))
            });
        uniform + profile + turb
    }
}

/// Writes the folder `dir` of `drone_00000.csv`, ... for every drone, replacing it whole;
/// returns how many files.
pub fn write_csv(
    plan: &Plan,
    dir: &Path,
    dt: f64,
    wind: Option<&WindAlong>,
    power: Option<&PlanPower>,
) -> Result<usize> {
    let ts = times(&plan.segments, plan.duration_s, dt);
    let (tcol, scalings) = (TimeColumn::seconds(&ts), Scalings::new(plan, &ts));
    write_dir_atomic(dir, plan.n, |i, s| {
        drone_csv(plan, i, &ts, tcol.as_ref(), &scalings, wind, power, s);
        format!("drone_{i:05}.csv")
    })?;
    Ok(plan.n)
}

/// Skybrush's per-drone CSV header.
pub const SKYBRUSH_HEADER: &str = "Time_msec,x_m,y_m,z_m,Red,Green,Blue";

/// Drone `i` in Skybrush's per-drone CSV form at the whole milliseconds `ms` (their text
/// in `tcol`).
fn drone_skybrush(
    plan: &Plan,
    i: usize,
    ms: &[u64],
    tcol: &TimeColumn,
    sc: &Scalings,
    s: &mut Vec<u8>,
) {
    s.reserve(56 * ms.len() + 48);
    s.extend_from_slice(SKYBRUSH_HEADER.as_bytes());
    s.push(b'\n');
    let mut track = Track::new(plan, sc, i);
    let mut rows = Rows::default();
    for (k, &m) in ms.iter().enumerate() {
        let t = m as f64 / 1000.0;
        let (p, c) = track
            .at(k, t)
            .unwrap_or_else(|| (plan.keyframes[i], plan.colors[i].map(srgb8)));
        if rows.push(s, tcol.padded(k), p, c, None) {
            continue;
        }
        push_uint(s, m);
        for x in [p.x, p.y, p.z] {
            s.push(b',');
            push_milli(s, x);
        }
        s.push(b',');
        push_rgb(s, c);
        s.push(b'\n');
    }
}

/// Writes the folder `dir` of `drone_00000.csv`, ... in Skybrush Studio's CSV form
/// (`Time_msec,x_m,y_m,z_m,Red,Green,Blue`, the same times for every drone: every `dt` s
/// and every segment boundary, at whole milliseconds), replacing it whole; returns how
/// many files. `[timeline] csv` reads it back.
pub fn write_skybrush_csv(plan: &Plan, dir: &Path, dt: f64) -> Result<usize> {
    let mut ms: Vec<u64> = times(&plan.segments, plan.duration_s, dt)
        .into_iter()
        .map(|t| (t * 1000.0).round().max(0.0) as u64)
        .collect();
    ms.dedup();
    let tcol = TimeColumn::millis(&ms);
    let secs: Vec<f64> = ms.iter().map(|&m| m as f64 / 1000.0).collect();
    let sc = Scalings::new(plan, &secs);
    write_dir_atomic(dir, plan.n, |i, s| {
        drone_skybrush(plan, i, &ms, &tcol, &sc, s);
        format!("drone_{i:05}.csv")
    })?;
    Ok(plan.n)
}

#[cfg(test)]
mod tests {
    /// 200 drones into a helix too dense to enter in step: the landing starts its drones
    /// on several start-delay levels; the lights blend between two gradients.
    const STAGGERED: &str = r#"
name = "staggered"
[drones]
count = 200
[takeoff]
spacing_m = 4.5
[planning]
profile = "scurve"
method = "start_delays"
[[scene]]
name = "disc"
formation = { kind = "disc", radius_m = 42.0 }
center = [0.0, 0.0, 50.0]
transition_s = "auto"
hold_s = 3.0
lights = { kind = "gradient", from = [0.1, 0.4, 1.0], to = [1.0, 0.2, 0.6], axis = "x" }
[[scene]]
name = "helix"
formation = { kind = "helix", radius_m = 20.0, height_m = 60.0, turns = 6.0 }
center = [0.0, 0.0, 60.0]
transition_s = "auto"
hold_s = 3.0
lights = { kind = "gradient", from = [1.0, 0.9, 0.1], to = [0.0, 0.3, 0.2], axis = "z" }
"#;

    /// The demo show (start delays, S-curves, colour blends and holds) and the staggered
    /// one: every drone's track at every instant is `plan.position` and `light8`.
    #[test]
    fn a_track_reads_as_position_and_light8_bit_for_bit() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/shows/demo_100.toml");
        let demo = crate::show::file::Show::from_file(path).unwrap();
        let staggered = crate::show::file::Show::from_toml(STAGGERED, path.as_ref()).unwrap();
        for sh in [demo, staggered] {
            let plan = crate::show::plan::plan(&sh).unwrap();
            let ts = super::times(&plan.segments, plan.duration_s, 0.1);
            let sc = super::Scalings::new(&plan, &ts);
            let levels = plan.segments.iter().map(|s| s.levels).max().unwrap();
            for i in 0..plan.n {
                let mut track = super::Track::new(&plan, &sc, i);
                for (k, &t) in ts.iter().enumerate() {
                    let (p, c) = track.at(k, t).unwrap();
                    assert_eq!(p, plan.position(i, t).0, "drone {i} at {t}");
                    assert_eq!(c, super::light8(&plan, i, t), "drone {i} at {t}");
                }
            }
            if sh.name == "staggered" {
                assert!(levels >= 2, "the landing is staggered");
            }
        }
    }
}
