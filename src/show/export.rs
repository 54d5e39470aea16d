//! Trajectories as CSV, one file per drone (`t,x,y,z,r,g,b`: seconds, metres, 0..255 sRGB,
//! and in wind `wind_x,wind_y,wind_z`, m/s: what the drone flew through), the form show
//! tools import; sampled from the plan every `dt` seconds and at every segment boundary.

use super::plan::Plan;
use crate::error::Result;
use crate::io::write_dir_atomic;
use crate::reference::{segment_at, Segment};
use std::fmt::Write as _;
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
fn push_milli(s: &mut String, x: f64) {
    let m = (x * 1000.0).round();
    if !m.is_finite() || m.abs() >= 9e15 {
        let _ = write!(s, "{x:.3}");
        return;
    }
    let m = m as i64;
    if m < 0 {
        s.push('-');
    }
    let a = m.unsigned_abs();
    let _ = write!(s, "{}.{:03}", a / 1000, a % 1000);
}

/// Drone `i`'s planned light at `t` (s) as 8-bit sRGB: the keyframes' colours blended as
/// the drone moves between them (what the renderer and every export show).
pub fn light8(plan: &Plan, i: usize, t: f64) -> [u8; 3] {
    let n = plan.n;
    let Some(seg) = segment_at(&plan.segments, t) else {
        return plan.colors[i].map(srgb8);
    };
    let q = plan.position(i, t).1 as f32;
    let (ca, cb) = (plan.colors[seg.from * n + i], plan.colors[seg.to * n + i]);
    [0, 1, 2].map(|k| srgb8(ca[k] + q * (cb[k] - ca[k])))
}

/// Drone `i`'s CSV at the times `ts`.
fn drone_csv(plan: &Plan, i: usize, ts: &[f64], wind: Option<&WindAlong>) -> String {
    let mut s = String::with_capacity(72 * ts.len() + 40);
    s.push_str(if wind.is_some() {
        "t,x,y,z,r,g,b,wind_x,wind_y,wind_z\n"
    } else {
        "t,x,y,z,r,g,b\n"
    });
    for &t in ts {
        if segment_at(&plan.segments, t).is_none() {
            continue;
        }
        let p = plan.position(i, t).0;
        let c = light8(plan, i, t);
        for x in [t, p.x, p.y, p.z] {
            push_milli(&mut s, x);
            s.push(',');
        }
        let _ = write!(s, "{},{},{}", c[0], c[1], c[2]);
        if let Some(w) = wind {
            for x in w.at(plan, i, t).to_array() {
                s.push(',');
                push_milli(&mut s, x);
            }
        }
        s.push('\n');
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
        (
            format!("drone_{i:05}.csv"),
            drone_csv(plan, i, &ts, wind).into_bytes(),
        )
    })?;
    Ok(plan.n)
}

/// Skybrush's per-drone CSV header.
pub const SKYBRUSH_HEADER: &str = "Time_msec,x_m,y_m,z_m,Red,Green,Blue";

/// Drone `i` in Skybrush's per-drone CSV form at the whole milliseconds `ms`.
fn drone_skybrush(plan: &Plan, i: usize, ms: &[u64]) -> String {
    let mut s = String::with_capacity(40 * ms.len() + 48);
    s.push_str(SKYBRUSH_HEADER);
    s.push('\n');
    for &m in ms {
        let t = m as f64 / 1000.0;
        let p = plan.position(i, t).0;
        let c = light8(plan, i, t);
        let _ = write!(s, "{m}");
        for x in [p.x, p.y, p.z] {
            s.push(',');
            push_milli(&mut s, x);
        }
        let _ = writeln!(s, ",{},{},{}", c[0], c[1], c[2]);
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
        (
            format!("drone_{i:05}.csv"),
            drone_skybrush(plan, i, &ms).into_bytes(),
        )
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
            let mut s = String::new();
            super::push_milli(&mut s, x);
            let want = format!("{x:.3}");
            let same = s == want || (s.parse::<f64>().unwrap() - x).abs() <= 5e-4;
            assert!(same, "{x}: {s} vs {want}");
        }
        let mut s = String::new();
        super::push_milli(&mut s, -0.0004);
        assert_eq!(s, "0.000", "no negative zero");
    }
}
