//! The plan as a Skybrush compiled show (`.skyc`, DESIGN §11), what Skybrush Studio exports
//! and Skybrush Live flies: a zip whose `show.json` holds, per drone, its home, its planned
//! curve as Bézier segments (`bezier.rs`, within [`bezier::FIT_TOL_M`] of the plan) and its
//! lights as bytecode (`lights.rs`); the show's validation settings from `[limits]`; its
//! takeoff / show / landing segments. Our frame is Skybrush's: x north, y west, z up, m.

pub mod bezier;
pub mod lights;
pub mod play;
pub mod read;

use super::file::Show;
use super::plan::Plan;
use crate::error::{Error, Result};
use crate::io::write_atomic;
use base64::Engine as _;
use glam::DVec3;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

/// Most drones Skybrush's own reader takes in one file.
pub const SKYBRUSH_MAX_DRONES: usize = 5000;

/// What [`write()`] wrote.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Written {
    /// Drones in the file.
    pub drones: usize,
    /// Trajectory segments, all drones.
    pub segments: usize,
    /// Most segments of one drone.
    pub segments_max: usize,
    /// Largest distance of a fitted curve from the plan at the fit's check instants, m.
    pub fit_error_m: f64,
    /// Largest difference of the light program from the plan at the ticks checked, levels.
    pub light_error: f64,
    /// Largest light program, bytes (Skybrush's upload limit is 65,535).
    pub light_bytes_max: usize,
    /// Size of the file, bytes.
    pub bytes: usize,
}

/// Appends `x` rounded to the millimetre (or millisecond) as a JSON number.
fn num(s: &mut String, x: f64) {
    let _ = write!(s, "{}", super::rows::thousandths(x));
}

fn vec3(s: &mut String, p: DVec3) {
    s.push('[');
    num(s, p.x);
    s.push(',');
    num(s, p.y);
    s.push(',');
    num(s, p.z);
    s.push(']');
}

/// One drone's entry of `swarm.drones`, with its fit error, light error, segments and
/// light program size.
fn drone_json(plan: &Plan, i: usize, landing: Option<f64>) -> (String, f64, f64, usize, usize) {
    let fit = bezier::fit(plan, i);
    let (program, light_err) = lights::program(plan, i);
    let mut s = String::with_capacity(96 * fit.pieces.len() + 4 * program.len() / 3 + 256);
    let _ = write!(
        s,
        "{{\"type\":\"generic\",\"settings\":{{\"name\":\"drone_{i:05}\",\"home\":"
    );
    vec3(&mut s, fit.start);
    s.push_str(",\"landAt\":");
    vec3(&mut s, fit.pieces.last().map_or(fit.start, |p| p.p));
    s.push_str(",\"trajectory\":{\"version\":1,\"takeoffTime\":0");
    if let Some(t) = landing {
        s.push_str(",\"landingTime\":");
        num(&mut s, t);
    }
    s.push_str(",\"points\":[[0,");
    vec3(&mut s, fit.start);
    s.push_str(",[]]");
    for p in &fit.pieces {
        s.push_str(",[");
        num(&mut s, p.t);
        s.push(',');
        vec3(&mut s, p.p);
        s.push_str(",[");
        for (k, c) in p.controls.iter().enumerate() {
            if k > 0 {
                s.push(',');
            }
            vec3(&mut s, *c);
        }
        s.push_str("]]");
    }
    let data = base64::engine::general_purpose::STANDARD.encode(&program);
    let _ = write!(
        s,
        "]}},\"lights\":{{\"version\":1,\"data\":\"{data}\"}}}}}}"
    );
    (
        s,
        fit.max_error_m,
        light_err,
        fit.pieces.len(),
        program.len(),
    )
}

/// The `show.json` text and what it holds.
pub fn show_json(show: &Show, plan: &Plan) -> (String, Written) {
    let land = show.sim.land.then(|| plan.scenes.last()).flatten();
    let landing = land.map(|s| s.t_start);
    let drones = crate::par::map(plan.n, |i| drone_json(plan, i, landing));
    let l = &show.limits;
    let mut s = String::with_capacity(drones.iter().map(|d| d.0.len() + 1).sum::<usize>() + 1024);
    s.push_str(
        "{\"version\":1,\"environment\":{\"type\":\"outdoor\"},\"settings\":{\"validation\":{",
    );
    for (k, (key, v)) in [
        ("maxAltitude", l.ceiling_m),
        ("maxVelocityXY", l.v_max_h),
        ("maxVelocityZ", l.v_down),
        ("maxVelocityZUp", l.v_up),
        ("maxAccelerationXY", l.a_max),
        ("maxAccelerationZ", l.a_max),
        ("minDistance", l.min_distance_m),
        ("minNavAltitude", l.floor_m),
    ]
    .iter()
    .enumerate()
    {
        let _ = write!(s, "{}\"{key}\":", if k > 0 { "," } else { "" });
        num(&mut s, *v);
    }
    s.push_str("}},\"meta\":{\"title\":");
    s.push_str(&serde_json::Value::String(show.name.clone()).to_string());
    // Takeoff: up to the first formation; landing: the last transition when the show lands.
    let arrive = plan.scenes.first().map_or(0.0, |f| f.t_arrive);
    let show_end = landing.unwrap_or(plan.duration_s);
    s.push_str(",\"segments\":{\"takeoff\":[0,");
    num(&mut s, arrive);
    s.push_str("],\"show\":[");
    num(&mut s, arrive);
    s.push(',');
    num(&mut s, show_end);
    s.push(']');
    if let Some(t) = landing {
        s.push_str(",\"landing\":[");
        num(&mut s, t);
        s.push(',');
        num(&mut s, plan.duration_s);
        s.push(']');
    }
    s.push_str("}},\"swarm\":{\"drones\":[");
    let mut w = Written {
        drones: plan.n,
        segments: 0,
        segments_max: 0,
        fit_error_m: 0.0,
        light_error: 0.0,
        light_bytes_max: 0,
        bytes: 0,
    };
    for (k, (d, fit, light, segs, prog)) in drones.into_iter().enumerate() {
        if k > 0 {
            s.push(',');
        }
        s.push_str(&d);
        w.segments += segs;
        w.segments_max = w.segments_max.max(segs);
        w.fit_error_m = w.fit_error_m.max(fit);
        w.light_error = w.light_error.max(light);
        w.light_bytes_max = w.light_bytes_max.max(prog);
    }
    s.push_str("]}}\n");
    (s, w)
}

/// Writes the plan as `path` (a `.skyc` zip with `show.json`), atomically.
pub fn write(show: &Show, plan: &Plan, path: &Path) -> Result<Written> {
    let (json, mut w) = show_json(show, plan);
    let zip_err = |e: std::io::Error| Error::io(path, e);
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .large_file(json.len() >= u32::MAX as usize);
    zip.start_file("show.json", opts)
        .map_err(|e| zip_err(std::io::Error::other(e)))?;
    zip.write_all(json.as_bytes()).map_err(zip_err)?;
    let bytes = zip
        .finish()
        .map_err(|e| zip_err(std::io::Error::other(e)))?
        .into_inner();
    w.bytes = bytes.len();
    write_atomic(path, &bytes)?;
    Ok(w)
}
