//! Reading a Skybrush compiled show (`.skyc`, DESIGN §11) as an imported animation: the zip's
//! `show.json` (with `$ref`s to other entries resolved), every drone's Bézier trajectory and
//! light program sampled on one time grid, `home` before the trajectory and a descent to
//! `landAt` after it (each a cubic at rest at both ends), and `settings.validation` as the show's default limits. Every problem
//! is an error naming the file, the entry and the JSON path.

use super::play::{decode, Lights, Piece, Trajectory};
use crate::error::{Error, Result};
use crate::show::animation::Animation;
use base64::Engine as _;
use glam::DVec3;
use serde_json::Value;
use std::io::Read as _;
use std::path::Path;

/// Default sample period of the grid, s: a chord of a curve at Skybrush's default 4 m/s²
/// strays at most a dt²/8 = 5 mm from it.
pub const SAMPLE_S: f64 = 0.1;
/// Most samples (drones × instants) an import holds before its period is coarsened.
pub const MAX_POINTS: usize = 40_000_000;
/// Deepest chain of `$ref`s followed.
const MAX_REF_DEPTH: usize = 16;
/// Largest `.skyc` file read, bytes (1 GiB; the record show's 15,947 drones write 160 MB).
pub const MAX_FILE_BYTES: u64 = 1 << 30;
/// Largest JSON entry inflated, bytes (2 GiB would be a zip bomb's: refused before inflating).
pub const MAX_ENTRY_BYTES: u64 = 1 << 30;
/// Largest inflation ratio of an entry (size / compressed size) that is read: Skybrush's
/// JSON of numbers deflates 3–10×; a zip bomb's zeros deflate ~1000×.
pub const MAX_INFLATION: u64 = 100;
/// Longest imported show, s (6 h: longer than any battery flies; checked before sampling).
pub const MAX_IMPORT_S: f64 = 6.0 * 3600.0;

/// `settings.validation` as written (Skybrush's names in the comments).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Validation {
    /// `minDistance`, m.
    pub min_distance_m: Option<f64>,
    /// `maxVelocityXY`, m/s.
    pub v_max_h: Option<f64>,
    /// `maxVelocityZUp` (else `maxVelocityZ`), m/s.
    pub v_up: Option<f64>,
    /// `maxVelocityZ`, m/s.
    pub v_down: Option<f64>,
    /// The smaller of `maxAccelerationXY` and `maxAccelerationZ`, m/s².
    pub a_max: Option<f64>,
    /// `maxAltitude`, m.
    pub ceiling_m: Option<f64>,
    /// `minNavAltitude`, m.
    pub floor_m: Option<f64>,
}

/// What a `.skyc` holds, ready to fly.
#[derive(Clone, Debug)]
pub struct Imported {
    /// The drones' curves and lights on one grid.
    pub animation: Animation,
    /// Its validation settings.
    pub validation: Validation,
    /// `meta.title`, when it has one.
    pub title: Option<String>,
    /// The grid's period, s ([`SAMPLE_S`] unless the show is too large for it).
    pub sample_s: f64,
}

/// The zip and where messages point.
struct Archive<'a> {
    path: &'a Path,
    zip: zip::ZipArchive<std::io::Cursor<Vec<u8>>>,
}

impl Archive<'_> {
    fn fail(&self, key: &str, message: impl Into<String>) -> Error {
        Error::invalid(self.path, None, key, message)
    }

    /// Entry `name` parsed as JSON.
    fn json(&mut self, name: &str, key: &str) -> Result<Value> {
        let text = self.text(name, key)?;
        self.parse(&text, name, key)
    }

    /// `text`, entry `name`'s, parsed as JSON.
    fn parse(&self, text: &str, name: &str, key: &str) -> Result<Value> {
        serde_json::from_str(text).map_err(|e| {
            self.fail(
                key,
                format!(
                    "entry {name:?} is not JSON: {e} (line {}, column {})",
                    e.line(),
                    e.column()
                ),
            )
        })
    }

    /// Entry `name`'s text.
    fn text(&mut self, name: &str, key: &str) -> Result<String> {
        let mut text = String::new();
        let read = match self.zip.by_name(name) {
            Ok(f) => {
                // Sizes from the archive's directory, checked before inflating a byte; the
                // read stops past the declared size, should the directory lie.
                let (size, packed) = (f.size(), f.compressed_size().max(1));
                if size > MAX_ENTRY_BYTES {
                    Some(Err(format!("it inflates to {size} bytes, more than {MAX_ENTRY_BYTES} (1 GiB): refused before inflating")))
                } else if size / packed > MAX_INFLATION {
                    Some(Err(format!("it inflates {}x ({packed} to {size} bytes), more than {MAX_INFLATION}x: a zip bomb, refused before inflating", size / packed)))
                } else {
                    let mut f = f.take(size + 1);
                    Some(
                        f.read_to_string(&mut text)
                            .map_err(|e| e.to_string())
                            .and_then(|k| {
                                if k as u64 > size {
                                    Err(format!(
                                        "it holds more than the {size} bytes its directory says"
                                    ))
                                } else {
                                    Ok(k)
                                }
                            }),
                    )
                }
            }
            Err(_) => None,
        };
        match read {
            Some(Ok(_)) => {}
            Some(Err(e)) => {
                return Err(self.fail(key, format!("entry {name:?} cannot be read: {e}")))
            }
            None => {
                let names: Vec<&str> = self.zip.file_names().take(8).collect();
                return Err(self.fail(
                    key,
                    format!("names entry {name:?}, which the archive lacks (it holds {names:?})"),
                ));
            }
        }
        Ok(text)
    }

    /// `v` with every `{"$ref": "entry[#/pointer]"}` replaced by what it points to;
    /// `chain` holds the references being followed (each with the key it was met at), so a
    /// cycle is named once, by its references, at the key where it was entered.
    fn resolve(&mut self, v: Value, key: &str, chain: &mut Vec<(String, String)>) -> Result<Value> {
        match v {
            Value::Object(map) => {
                if let Some(r) = map.get("$ref") {
                    let r = r
                        .as_str()
                        .ok_or_else(|| self.fail(key, "has a $ref that is not a string"))?
                        .to_string();
                    if let Some(k) = chain.iter().position(|c| c.0 == r) {
                        let refs: Vec<&str> = chain[k..].iter().map(|c| c.0.as_str()).collect();
                        return Err(self.fail(
                            &chain[k].1,
                            format!("$ref {r:?} leads back to itself: {} -> {r:?} (a cycle of {} reference(s))", refs.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(" -> "), refs.len()),
                        ));
                    }
                    if chain.len() >= MAX_REF_DEPTH {
                        return Err(self.fail(
                            &chain[0].1,
                            format!(
                                "$ref {:?}: more than {MAX_REF_DEPTH} nested references",
                                chain[0].0
                            ),
                        ));
                    }
                    let (entry, pointer) = r.split_once('#').unwrap_or((&r, ""));
                    let entry = entry.trim_start_matches("./");
                    if !entry.to_ascii_lowercase().ends_with(".json") {
                        // A binary asset (music, images): not part of the flight, kept as
                        // the reference, as Skybrush's own loader does.
                        return Ok(Value::Object(map));
                    }
                    let doc = self.json(entry, key)?;
                    let target = if pointer.is_empty() {
                        doc
                    } else {
                        doc.pointer(pointer).cloned().ok_or_else(|| {
                            self.fail(
                                key,
                                format!("$ref {r:?}: entry {entry:?} has nothing at {pointer:?}"),
                            )
                        })?
                    };
                    chain.push((r, key.to_string()));
                    let out = self.resolve(target, key, chain);
                    chain.pop();
                    return out;
                }
                let mut out = serde_json::Map::new();
                for (k, x) in map {
                    let sub = format!("{key}.{k}");
                    out.insert(k, self.resolve(x, &sub, chain)?);
                }
                Ok(Value::Object(out))
            }
            Value::Array(a) => a
                .into_iter()
                .enumerate()
                .map(|(i, x)| self.resolve(x, &format!("{key}[{i}]"), chain))
                .collect::<Result<Vec<_>>>()
                .map(Value::Array),
            v => Ok(v),
        }
    }
}

/// Refuses `n` drones above the show's limit, saying what was not done yet (`before`).
fn at_most_max_drones(a: &Archive, n: usize, before: &str) -> Result<()> {
    let max = crate::show::file::MAX_SHOW_DRONES;
    if n > max {
        return Err(a.fail(
            "swarm.drones",
            format!("holds {n} drones; a show flies from 1 to {max} (refused before {before})"),
        ));
    }
    Ok(())
}

/// A finite number at `v`, or an error at `key`.
fn number(a: &Archive, v: &Value, key: &str) -> Result<f64> {
    v.as_f64()
        .filter(|x| x.is_finite())
        .ok_or_else(|| a.fail(key, format!("= {v}: must be a finite number")))
}

/// A point `[x, y, z]` at `v`.
fn point(a: &Archive, v: &Value, key: &str) -> Result<DVec3> {
    match v.as_array().map(Vec::as_slice) {
        Some([x, y, z]) => Ok(DVec3::new(
            number(a, x, &format!("{key}[0]"))?,
            number(a, y, &format!("{key}[1]"))?,
            number(a, z, &format!("{key}[2]"))?,
        )),
        _ => Err(a.fail(key, format!("= {v}: must be a point [x, y, z] in metres"))),
    }
}

/// Checks a `version` field: absent or 1.
fn version_one(a: &Archive, v: &Value, key: &str) -> Result<()> {
    match v.get("version") {
        None => Ok(()),
        Some(x) if x.as_f64() == Some(1.0) => Ok(()),
        Some(x) => Err(a.fail(
            &format!("{key}.version"),
            format!("= {x}: only version 1 of Skybrush's format is read"),
        )),
    }
}

/// Drone `i`'s trajectory from its `settings`, its home and landing spot.
fn trajectory(a: &Archive, s: &Value, key: &str) -> Result<(Trajectory, Option<DVec3>)> {
    let home = match s.get("home") {
        Some(h) => Some(point(a, h, &format!("{key}.home"))?),
        None => None,
    };
    let land_at = match s.get("landAt") {
        Some(h) => Some(point(a, h, &format!("{key}.landAt"))?),
        None => None,
    };
    let key = format!("{key}.trajectory");
    let Some(tr) = s.get("trajectory") else {
        let p0 = home.ok_or_else(|| a.fail(&key, "is missing, and so is home"))?;
        return Ok((
            Trajectory {
                t0: 0.0,
                p0,
                pieces: Vec::new(),
            },
            land_at,
        ));
    };
    version_one(a, tr, &key)?;
    let shift = match tr.get("takeoffTime") {
        Some(t) => number(a, t, &format!("{key}.takeoffTime"))?,
        None => 0.0,
    };
    let points = tr
        .get("points")
        .and_then(Value::as_array)
        .ok_or_else(|| a.fail(&format!("{key}.points"), "is missing or not an array"))?;
    let mut pieces = Vec::with_capacity(points.len());
    let mut start: Option<(f64, DVec3)> = None;
    let mut last_t = f64::NEG_INFINITY;
    for (k, p) in points.iter().enumerate() {
        let pk = format!("{key}.points[{k}]");
        let items = p
            .as_array()
            .filter(|v| v.len() >= 2)
            .ok_or_else(|| a.fail(&pk, format!("= {p}: must be [t, [x, y, z], [controls...]]")))?;
        let t = shift + number(a, &items[0], &format!("{pk}[0]"))?;
        if t < last_t {
            return Err(a.fail(&pk, format!("is at {t:.3} s, before the point ahead of it ({last_t:.3} s): times must not decrease")));
        }
        last_t = t;
        let p1 = point(a, &items[1], &format!("{pk}[1]"))?;
        let controls = match items.get(2) {
            None | Some(Value::Null) => Vec::new(),
            Some(Value::Array(c)) => c
                .iter()
                .enumerate()
                .map(|(j, x)| point(a, x, &format!("{pk}[2][{j}]")))
                .collect::<Result<_>>()?,
            Some(x) => {
                return Err(a.fail(
                    &format!("{pk}[2]"),
                    format!("= {x}: must be a list of control points"),
                ))
            }
        };
        if start.is_none() {
            start = Some((t, p1));
        } else {
            pieces.push(Piece {
                t1: t,
                p1,
                controls,
            });
        }
    }
    let (t0, p0) = match (start, home) {
        (Some(s), _) => s,
        (None, Some(h)) => (0.0, h),
        (None, None) => {
            return Err(a.fail(&format!("{key}.points"), "is empty, and there is no home"))
        }
    };
    let mut tr = Trajectory { t0, p0, pieces };
    if let Some(h) = home.filter(|h| t0 > 0.0 && (*h - p0).length() > 0.01) {
        // Waiting on its home spot until the trajectory starts, then a line to it.
        tr.pieces.insert(
            0,
            Piece {
                t1: t0,
                p1: p0,
                controls: vec![h, p0],
            },
        );
        tr.t0 = 0.0;
        tr.p0 = h;
    }
    Ok((tr, land_at))
}

/// Drone `i`'s lights from its `settings` (white without a program, as Skybrush plays it).
fn lights(a: &Archive, s: &Value, key: &str, horizon_s: f64) -> Result<Lights> {
    let Some(l) = s.get("lights") else {
        return Ok(Lights::white());
    };
    let key = format!("{key}.lights");
    version_one(a, l, &key)?;
    let data = l
        .get("data")
        .and_then(Value::as_str)
        .ok_or_else(|| a.fail(&format!("{key}.data"), "is missing or not a base64 string"))?;
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(data.trim())
        .map_err(|e| a.fail(&format!("{key}.data"), format!("is not base64: {e}")))?;
    decode(&bytes, horizon_s).map_err(|m| a.fail(&format!("{key}.data"), m))
}

/// The validation settings of `show.json`.
fn validation(a: &Archive, v: &Value) -> Result<Validation> {
    let Some(val) = v.pointer("/settings/validation") else {
        return Ok(Validation::default());
    };
    let get = |name: &str| -> Result<Option<f64>> {
        match val.get(name) {
            None | Some(Value::Null) => Ok(None),
            Some(x) => {
                let key = format!("settings.validation.{name}");
                let x = number(a, x, &key)?;
                Ok(Some(x))
            }
        }
    };
    let (xy, z) = (get("maxAccelerationXY")?, get("maxAccelerationZ")?);
    Ok(Validation {
        min_distance_m: get("minDistance")?,
        v_max_h: get("maxVelocityXY")?,
        v_up: get("maxVelocityZUp")?.or(get("maxVelocityZ")?),
        v_down: get("maxVelocityZ")?,
        a_max: match (xy, z) {
            (Some(x), Some(z)) => Some(x.min(z)),
            (x, z) => x.or(z),
        },
        ceiling_m: get("maxAltitude")?,
        floor_m: get("minNavAltitude")?,
    })
}

/// Reads the `.skyc` at `path`; `v_down` and `v_h` (m/s) time the descent to a `landAt`
/// spot that the trajectory does not end on.
pub fn read(path: &Path, v_down: f64, v_h: f64) -> Result<Imported> {
    let (a, root) = document(path)?;
    let validation = validation(&a, &root)?;
    let drones = root
        .pointer("/swarm/drones")
        .and_then(Value::as_array)
        .filter(|d| !d.is_empty())
        .ok_or_else(|| a.fail("swarm.drones", "is missing or empty"))?;
    at_most_max_drones(&a, drones.len(), "its trajectories are read")?;
    let (tracks, names) = tracks(&a, drones, v_down, v_h)?;
    let t_end = show_end(&a, &tracks)?;
    let n = tracks.len();
    let (times, sample_s) = sample_times(n, t_end);
    let mut programs = Vec::with_capacity(n);
    for (i, d) in drones.iter().enumerate() {
        programs.push(lights(&a, &d["settings"], &tracks[i].1, t_end)?);
    }
    let has_colors = drones.iter().any(|d| d["settings"].get("lights").is_some());
    let (positions, colors) = sampled(&tracks, &programs, &times);
    Ok(Imported {
        animation: Animation {
            source: path.to_path_buf(),
            names,
            times,
            positions,
            colors,
            has_colors,
        },
        validation,
        title: root
            .pointer("/meta/title")
            .and_then(Value::as_str)
            .map(String::from),
        sample_s,
    })
}

/// The archive at `path` and its `show.json`, references resolved, of format version 1;
/// a file over [`MAX_FILE_BYTES`] or with too many drones is refused before it is built.
fn document(path: &Path) -> Result<(Archive<'_>, Value)> {
    let len = std::fs::metadata(path)
        .map_err(|e| Error::io(path, e))?
        .len();
    if len > MAX_FILE_BYTES {
        return Err(Error::invalid(
            path,
            None,
            "timeline.skyc",
            format!("is {len} bytes, more than {MAX_FILE_BYTES} (1 GiB)"),
        ));
    }
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let zip = zip::ZipArchive::new(std::io::Cursor::new(bytes)).map_err(|e| {
        Error::invalid(
            path,
            None,
            "timeline.skyc",
            format!("is not a zip archive ({e}): a .skyc is a zip holding show.json"),
        )
    })?;
    let mut a = Archive { path, zip };
    let text = a.text("show.json", "show.json")?;
    // The drones counted without building them (a show of 200,000 would take gigabytes
    // as JSON values): refused before the document is built.
    #[derive(serde::Deserialize)]
    struct Count {
        swarm: Option<Swarm>,
    }
    #[derive(serde::Deserialize)]
    struct Swarm {
        drones: Option<Vec<serde::de::IgnoredAny>>,
    }
    if let Ok(Count {
        swarm: Some(Swarm { drones: Some(d) }),
    }) = serde_json::from_str::<Count>(&text)
    {
        at_most_max_drones(&a, d.len(), "the document is read")?;
    }
    let root = a.parse(&text, "show.json", "show.json")?;
    drop(text);
    let root = a.resolve(root, "show.json", &mut Vec::new())?;
    version_one(&a, &root, "show.json")?;
    if root.get("version").is_none() {
        return Err(a.fail(
            "show.json.version",
            "is missing (Skybrush's format version, 1)",
        ));
    }
    Ok((a, root))
}

/// Each drone's trajectory with the key of its settings (a `landAt` spot the trajectory
/// does not end on reached by a descent timed at `v_down` and `v_h`, m/s), and its name.
#[allow(clippy::type_complexity)]
fn tracks(
    a: &Archive,
    drones: &[Value],
    v_down: f64,
    v_h: f64,
) -> Result<(Vec<(Trajectory, String)>, Vec<String>)> {
    let mut tracks = Vec::with_capacity(drones.len());
    let mut names = Vec::with_capacity(drones.len());
    for (i, d) in drones.iter().enumerate() {
        let key = format!("swarm.drones[{i}].settings");
        let s = d
            .get("settings")
            .ok_or_else(|| a.fail(&key, "is missing"))?;
        let (mut tr, land_at) = trajectory(a, s, &key)?;
        if let Some(l) = land_at.filter(|l| (*l - tr.p_end()).length() > 0.01) {
            // A cubic at rest at both ends (controls on the ends), whose peak speed, 1.5
            // times its mean, is the descent (or horizontal) limit.
            let (p, d) = (tr.p_end(), l - tr.p_end());
            let dur = 1.5
                * (d.z.abs() / v_down)
                    .max(d.truncate().length() / v_h)
                    .max(0.02);
            tr.pieces.push(Piece {
                t1: tr.t_end() + dur,
                p1: l,
                controls: vec![p, l],
            });
        }
        names.push(match s.get("name").and_then(Value::as_str) {
            Some(n) => n.to_string(),
            None => format!("drone {i}"),
        });
        tracks.push((tr, key));
    }
    Ok((tracks, names))
}

/// When the last drone's trajectory ends, s: after 0, at most [`MAX_IMPORT_S`].
fn show_end(a: &Archive, tracks: &[(Trajectory, String)]) -> Result<f64> {
    let t_end = tracks.iter().map(|t| t.0.t_end()).fold(0.0, f64::max);
    if t_end <= 0.0 {
        return Err(a.fail(
            "swarm.drones",
            "no drone moves: every trajectory ends at 0 s",
        ));
    }
    if t_end > MAX_IMPORT_S {
        let (i, (_, key)) = tracks
            .iter()
            .enumerate()
            .max_by(|a, b| a.1 .0.t_end().total_cmp(&b.1 .0.t_end()))
            .expect("drones is not empty");
        return Err(a.fail(
            &format!("{key}.trajectory"),
            format!(
                "ends at {t_end:.4e} s (drone {i}), longer than {MAX_IMPORT_S} s (6 h): refused before sampling"
            ),
        ));
    }
    Ok(t_end)
}

/// The sample times of `n` drones up to `t_end` and their period: [`SAMPLE_S`], doubled
/// until at most [`MAX_POINTS`] points; whole periods, the last one stretched to end at
/// `t_end` (between 1 and 1.5 periods), so that no sliver of an interval at the end
/// inflates the chords' accelerations.
fn sample_times(n: usize, t_end: f64) -> (Vec<f64>, f64) {
    let mut sample_s = SAMPLE_S;
    while n * ((t_end / sample_s).ceil() as usize + 1) > MAX_POINTS {
        sample_s *= 2.0;
    }
    let steps = ((t_end / sample_s).round() as usize).max(1);
    let times: Vec<f64> = (0..=steps)
        .map(|k| {
            if k == steps {
                t_end
            } else {
                k as f64 * sample_s
            }
        })
        .collect();
    (times, sample_s)
}

/// Every drone's positions (m) and linear colours at `times`, time-major.
#[allow(clippy::type_complexity)]
fn sampled(
    tracks: &[(Trajectory, String)],
    programs: &[Lights],
    times: &[f64],
) -> (Vec<DVec3>, Vec<[f32; 3]>) {
    let n = tracks.len();
    let per_drone = crate::par::map(n, |i| {
        let (mut p, mut c) = (
            Vec::with_capacity(times.len()),
            Vec::with_capacity(times.len()),
        );
        tracks[i].0.positions(times, &mut p);
        programs[i].colors(times, &mut c);
        (p, c)
    });
    let mut positions = vec![DVec3::ZERO; times.len() * n];
    let mut colors = vec![[0.0f32; 3]; times.len() * n];
    for (i, (p, c)) in per_drone.into_iter().enumerate() {
        for k in 0..times.len() {
            positions[k * n + i] = p[k];
            colors[k * n + i] =
                c[k].map(|x| crate::show::formation::srgb_to_linear(x.clamp(0.0, 255.0) as f32));
        }
    }
    (positions, colors)
}
