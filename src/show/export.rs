//! Trajectories as CSV, one file per drone (`t,x,y,z,r,g,b`: seconds, metres, 0..255 sRGB),
//! the form show tools import; sampled from the plan every `dt` seconds and at every
//! segment boundary.

use super::plan::Plan;
use crate::error::{Error, Result};
use crate::io::write_atomic;
use crate::reference::{segment_at, Segment};
use std::fmt::Write as _;
use std::path::Path;

fn srgb8(x: f32) -> u8 {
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

/// Writes `dir/drone_00000.csv`, ... for every drone; returns how many files.
pub fn write_csv(plan: &Plan, dir: &Path, dt: f64) -> Result<usize> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let n = plan.n;
    let ts = times(&plan.segments, plan.duration_s, dt);
    for i in 0..n {
        let mut s = String::from("t,x,y,z,r,g,b\n");
        for &t in &ts {
            let Some(seg) = segment_at(&plan.segments, t) else {
                continue;
            };
            let (p, q) = plan.position(i, t);
            let (ca, cb) = (plan.colors[seg.from * n + i], plan.colors[seg.to * n + i]);
            let c: Vec<u8> = (0..3)
                .map(|k| srgb8(ca[k] + q as f32 * (cb[k] - ca[k])))
                .collect();
            let _ = writeln!(
                s,
                "{t:.3},{:.3},{:.3},{:.3},{},{},{}",
                p.x, p.y, p.z, c[0], c[1], c[2]
            );
        }
        write_atomic(&dir.join(format!("drone_{i:05}.csv")), s.as_bytes())?;
    }
    Ok(n)
}
