//! Trajectories as CSV, one file per drone (`t,x,y,z,r,g,b`: seconds, metres, 0..255 sRGB,
//! and in wind `wind_x,wind_y,wind_z`, m/s: what the drone flew through), the form show
//! tools import; sampled from the plan every `dt` seconds and at every segment boundary.

use super::plan::Plan;
use crate::error::Result;
use crate::io::write_dir_atomic;
use crate::reference::{segment_at, Segment};
use std::path::Path;

/// A linear light level in 0..1 as an 8-bit sRGB value.
pub fn srgb8(x: f32) -> u8 {
    let x = x.clamp(0.0, 1.0);
    let s = if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0).round() as u8
}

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

/// Appends `x` with three decimals (what `{:.3}` writes, without its exact-decimal
/// slow path: the value is rounded to an integer of thousandths first).
fn push_milli(s: &mut Vec<u8>, x: f64) {
    let m = (x * 1000.0).round();
    if !m.is_finite() || m.abs() >= 9e15 {
        s.extend_from_slice(format!("{x:.3}").as_bytes());
        return;
    }
    let m = m as i64;
    if m < 0 {
        s.push(b'-');
    }
    let a = m.unsigned_abs();
    push_uint(s, a / 1000);
    let f = a % 1000;
    let digit = |d: u64| b'0' + d as u8;
    let digits = [b'.', digit(f / 100), digit(f / 10 % 10), digit(f % 10)];
    s.extend_from_slice(&digits);
}

/// Appends `x` in decimal (what `{}` writes, without the formatter's machinery: the
/// export's rows are most of its time).
fn push_uint(s: &mut Vec<u8>, mut x: u64) {
    let mut buf = [0u8; 20];
    let mut k = buf.len();
    loop {
        k -= 1;
        buf[k] = b'0' + (x % 10) as u8;
        x /= 10;
        if x == 0 {
            break;
        }
    }
    s.extend_from_slice(&buf[k..]);
}

/// Appends the 8-bit colour `c` as `r,g,b`.
fn push_rgb(s: &mut Vec<u8>, c: [u8; 3]) {
    for (k, x) in c.into_iter().enumerate() {
        if k > 0 {
            s.push(b',');
        }
        push_uint(s, x as u64);
    }
}

/// Drone `i`'s planned position and light along its track, one segment lookup and one time
/// scaling per instant (as `plan.position` and [`light8`] give them, bit for bit); a hold's
/// light is converted to sRGB once, not at every row.
struct Track<'a> {
    plan: &'a Plan,
    i: usize,
    /// The last light: its segment, its blend's bits and the 8-bit colour.
    last: Option<(usize, u32, [u8; 3])>,
}

impl<'a> Track<'a> {
    fn new(plan: &'a Plan, i: usize) -> Self {
        Self {
            plan,
            i,
            last: None,
        }
    }

    /// Position (m) and 8-bit sRGB light at `t` (s); None where the plan has no segment.
    fn at(&mut self, t: f64) -> Option<(glam::DVec3, [u8; 3])> {
        let (plan, i) = (self.plan, self.i);
        let segs = &plan.segments;
        if segs.is_empty() {
            return None;
        }
        let k = segs.partition_point(|s| s.t0 <= t).saturating_sub(1);
        let seg = &segs[k];
        let (p, s) = plan.position_on(seg, i, t);
        let q = s as f32;
        let c = match self.last {
            Some((k0, bits, c)) if k0 == k && bits == q.to_bits() => c,
            _ => {
                let c = blend8(plan, seg, i, q);
                self.last = Some((k, q.to_bits(), c));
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

/// Drone `i`'s CSV at the times `ts`.
fn drone_csv(plan: &Plan, i: usize, ts: &[f64], wind: Option<&WindAlong>) -> Vec<u8> {
    let mut s = Vec::with_capacity(72 * ts.len() + 40);
    s.extend_from_slice(if wind.is_some() {
        b"t,x,y,z,r,g,b,wind_x,wind_y,wind_z\n"
    } else {
        b"t,x,y,z,r,g,b\n"
    });
    let mut track = Track::new(plan, i);
    for &t in ts {
        let Some((p, c)) = track.at(t) else {
            continue;
        };
        for x in [t, p.x, p.y, p.z] {
            push_milli(&mut s, x);
            s.push(b',');
        }
        push_rgb(&mut s, c);
        if let Some(w) = wind {
            for x in w.at(plan, i, t).to_array() {
                s.push(b',');
                push_milli(&mut s, x);
            }
        }
        s.push(b'\n');
    }
    s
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
}

impl WindAlong<'_> {
    /// Drone `i`'s wind at show time `t`, m/s.
    pub fn at(&self, plan: &Plan, i: usize, t: f64) -> glam::DVec3 {
        let step = (t / self.dt + 1e-9).floor().max(0.0) as u64;
        let uniform = self.world.uniform_wind(step as f64 * self.dt);
        let turb = self
            .world
            .turbulence
            .as_ref()
            .map_or(glam::DVec3::ZERO, |tb| {
                let every = tb.every(self.dt).max(1) as u64;
                let t0 = (step - step % every) as f64 * self.dt;
                tb.at(plan.position(i, t0).0 - self.origin, &tb.shifts(t0))
            });
        uniform + turb
    }
}

/// Writes the folder `dir` of `drone_00000.csv`, ... for every drone, replacing it whole;
/// returns how many files.
pub fn write_csv(plan: &Plan, dir: &Path, dt: f64, wind: Option<&WindAlong>) -> Result<usize> {
    let ts = times(&plan.segments, plan.duration_s, dt);
    write_dir_atomic(dir, plan.n, |i| {
        (format!("drone_{i:05}.csv"), drone_csv(plan, i, &ts, wind))
    })?;
    Ok(plan.n)
}

/// Skybrush's per-drone CSV header.
pub const SKYBRUSH_HEADER: &str = "Time_msec,x_m,y_m,z_m,Red,Green,Blue";

/// Drone `i` in Skybrush's per-drone CSV form at the whole milliseconds `ms`.
fn drone_skybrush(plan: &Plan, i: usize, ms: &[u64]) -> Vec<u8> {
    let mut s = Vec::with_capacity(40 * ms.len() + 48);
    s.extend_from_slice(SKYBRUSH_HEADER.as_bytes());
    s.push(b'\n');
    let mut track = Track::new(plan, i);
    for &m in ms {
        let t = m as f64 / 1000.0;
        let (p, c) = track
            .at(t)
            .unwrap_or_else(|| (plan.keyframes[i], plan.colors[i].map(srgb8)));
        push_uint(&mut s, m);
        for x in [p.x, p.y, p.z] {
            s.push(b',');
            push_milli(&mut s, x);
        }
        s.push(b',');
        push_rgb(&mut s, c);
        s.push(b'\n');
    }
    s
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
    write_dir_atomic(dir, plan.n, |i| {
        (format!("drone_{i:05}.csv"), drone_skybrush(plan, i, &ms))
    })?;
    Ok(plan.n)
}

#[cfg(test)]
mod tests {
    #[test]
    fn thousandths_read_as_the_formatter_writes_them() {
        for x in [
            0.0,
            1.0,
            -1.0,
            0.0004,
            -0.0004,
            12.3456,
            -987.654321,
            1e6 + 0.25,
            150.0,
        ] {
            let mut s = Vec::new();
            super::push_milli(&mut s, x);
            let want = format!("{x:.3}");
            let s = String::from_utf8(s).unwrap();
            let same = s == want || (s.parse::<f64>().unwrap() - x).abs() <= 5e-4;
            assert!(same, "{x}: {s} vs {want}");
        }
        let mut s = Vec::new();
        super::push_milli(&mut s, -0.0004);
        assert_eq!(s, b"0.000", "no negative zero");
    }

    #[test]
    fn integers_and_colours_read_as_the_formatter_writes_them() {
        for x in [0u64, 7, 10, 99, 100, 255, 1000, 123_456_789, u64::MAX] {
            let mut s = Vec::new();
            super::push_uint(&mut s, x);
            assert_eq!(s, x.to_string().as_bytes());
        }
        let mut s = Vec::new();
        super::push_rgb(&mut s, [0, 128, 255]);
        assert_eq!(s, b"0,128,255");
    }

    #[test]
    fn a_track_reads_as_position_and_light8_bit_for_bit() {
        // The demo show: start delays, S-curves, colour blends and holds.
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/shows/demo_100.toml");
        let sh = crate::show::file::Show::from_file(path).unwrap();
        let plan = crate::show::plan::plan(&sh).unwrap();
        let ts = super::times(&plan.segments, plan.duration_s, 0.1);
        for i in [0, 17, 42, 99] {
            let mut track = super::Track::new(&plan, i);
            for &t in &ts {
                let (p, c) = track.at(t).unwrap();
                assert_eq!(p, plan.position(i, t).0, "drone {i} at {t}");
                assert_eq!(c, super::light8(&plan, i, t), "drone {i} at {t}");
            }
        }
    }
}
