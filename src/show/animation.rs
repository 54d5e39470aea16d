//! Skybrush Studio's CSV (DESIGN §11): a whole show as one CSV per drone —
//! `Time_msec,x_m,y_m,z_m[,Red,Green,Blue]`, header optional, colours 0..255, files in the
//! natural order of their names — from a folder or a zip; and the same form written from
//! a plan. Every bad row is an error naming the file (and zip entry) and the line.

use crate::error::{Error, Result};
use glam::DVec3;
use std::io::Read as _;
use std::path::{Path, PathBuf};

/// Most samples of the merged time grid (every drone's sample times together).
pub const MAX_SAMPLES: usize = 200_000;

/// An imported animation on one time grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Animation {
    /// Where it came from.
    pub source: PathBuf,
    /// Drone names (the file names without `.csv`), in natural order.
    pub names: Vec<String>,
    /// Sample times, s, strictly increasing: every drone's own times together.
    pub times: Vec<f64>,
    /// `positions[k * n + i]`: drone `i` at `times[k]`, m (each drone's straight lines
    /// between its own samples, so the merge changes no curve).
    pub positions: Vec<DVec3>,
    /// `colors[k * n + i]`, linear RGB in 0..1 (white where the files have no colours).
    pub colors: Vec<[f32; 3]>,
    /// Whether the files had colour columns.
    pub has_colors: bool,
}

impl Animation {
    /// Drones.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether it holds no drone.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
}

/// Compares names as people do: runs of digits by value (`drone_2` before `drone_10`).
pub fn natural_cmp(a: &str, b: &str) -> std::cmp::Ordering {
    let chunks = |s: &str| -> Vec<(bool, String)> {
        let mut out: Vec<(bool, String)> = Vec::new();
        for c in s.chars() {
            let d = c.is_ascii_digit();
            match out.last_mut() {
                Some((kind, run)) if *kind == d => run.push(c),
                _ => out.push((d, c.to_string())),
            }
        }
        out
    };
    let (ca, cb) = (chunks(a), chunks(b));
    for (x, y) in ca.iter().zip(&cb) {
        let o = match (x.0, y.0) {
            (true, true) => {
                let (tx, ty) = (x.1.trim_start_matches('0'), y.1.trim_start_matches('0'));
                tx.len().cmp(&ty.len()).then_with(|| tx.cmp(ty))
            }
            _ => x.1.to_lowercase().cmp(&y.1.to_lowercase()),
        };
        if o != std::cmp::Ordering::Equal {
            return o;
        }
    }
    ca.len().cmp(&cb.len()).then_with(|| a.cmp(b))
}

/// One drone's file: times (s), positions, colours (0..255).
struct Track {
    name: String,
    times: Vec<f64>,
    points: Vec<DVec3>,
    colors: Option<Vec<[f64; 3]>>,
}

fn invalid(at: String, message: String) -> Error {
    Error::invalid(at, None, "timeline.csv", message)
}

/// Parses one drone's CSV text; `at` names it in errors (`file` or `archive.zip:entry`).
fn track(at: &str, name: String, text: &str) -> Result<Track> {
    let err = |line: usize, m: String| invalid(format!("{at}:{line}"), m);
    let mut t = Track {
        name,
        times: Vec::new(),
        points: Vec::new(),
        colors: None,
    };
    let mut cols: Vec<[f64; 3]> = Vec::new();
    let mut width = None;
    for (k, l) in text.lines().enumerate() {
        let line = k + 1;
        let l = l.trim();
        if l.is_empty() {
            continue;
        }
        let f: Vec<&str> = l.split(',').map(str::trim).collect();
        if t.times.is_empty() && width.is_none() && f[0].parse::<f64>().is_err() {
            // A header: it must name the columns Skybrush writes.
            let want = ["Time_msec", "x_m", "y_m", "z_m", "Red", "Green", "Blue"];
            if !(f.len() == 4 || f.len() == 7)
                || f.iter().zip(want).any(|(a, b)| !a.eq_ignore_ascii_case(b))
            {
                return Err(err(
                    line,
                    format!("header {l:?}: expected Time_msec,x_m,y_m,z_m[,Red,Green,Blue]"),
                ));
            }
            width = Some(f.len());
            continue;
        }
        if f.len() != 4 && f.len() != 7 {
            return Err(err(
                line,
                format!(
                    "{} columns; rows are Time_msec,x_m,y_m,z_m[,Red,Green,Blue]",
                    f.len()
                ),
            ));
        }
        match width {
            Some(w) if w != f.len() => {
                return Err(err(
                    line,
                    format!("{} columns where the file has {w}", f.len()),
                ))
            }
            _ => width = Some(f.len()),
        }
        let mut v = [0.0; 7];
        for (j, s) in f.iter().enumerate() {
            v[j] = s
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    err(
                        line,
                        format!("column {} = {s:?} is not a finite number", j + 1),
                    )
                })?;
        }
        let time = v[0] / 1000.0;
        if time < 0.0 {
            return Err(err(line, format!("Time_msec = {} is negative", v[0])));
        }
        if let Some(&prev) = t.times.last() {
            if time <= prev {
                return Err(err(
                    line,
                    format!(
                        "Time_msec = {} does not increase (the row before has {})",
                        v[0],
                        prev * 1000.0
                    ),
                ));
            }
        }
        if f.len() == 7 {
            if v[4..7].iter().any(|c| !(0.0..=255.0).contains(c)) {
                return Err(err(
                    line,
                    format!("colour {:?} is outside 0..255", &v[4..7]),
                ));
            }
            cols.push([v[4], v[5], v[6]]);
        }
        t.times.push(time);
        t.points.push(DVec3::new(v[1], v[2], v[3]));
    }
    if t.times.is_empty() {
        return Err(invalid(at.into(), "has no rows".into()));
    }
    t.colors = (!cols.is_empty()).then_some(cols);
    Ok(t)
}

/// The `.csv` files of a folder, or the `.csv` entries of a zip, with their texts, in
/// natural order of their names.
fn files(path: &Path) -> Result<Vec<(String, String, String)>> {
    let io = |e: std::io::Error| Error::io(path, e);
    let mut out = Vec::new();
    let stem = |n: &str| {
        Path::new(n)
            .file_stem()
            .map_or(n.to_string(), |s| s.to_string_lossy().into_owned())
    };
    if path.is_dir() {
        for e in std::fs::read_dir(path).map_err(io)? {
            let p = e.map_err(io)?.path();
            if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("csv")) {
                let text = std::fs::read_to_string(&p).map_err(|e| Error::io(&p, e))?;
                let name = p
                    .file_name()
                    .map_or(String::new(), |s| s.to_string_lossy().into_owned());
                out.push((p.display().to_string(), stem(&name), text));
            }
        }
    } else {
        let f = std::fs::File::open(path).map_err(io)?;
        let mut zip = zip::ZipArchive::new(f).map_err(|e| {
            invalid(
                path.display().to_string(),
                format!("is neither a folder nor a readable zip ({e})"),
            )
        })?;
        for k in 0..zip.len() {
            let mut e = zip
                .by_index(k)
                .map_err(|e| invalid(path.display().to_string(), e.to_string()))?;
            let name = e.name().to_string();
            if e.is_dir()
                || !name.to_ascii_lowercase().ends_with(".csv")
                || name.starts_with("__MACOSX")
            {
                continue;
            }
            let mut text = String::new();
            e.read_to_string(&mut text).map_err(|er| {
                invalid(
                    format!("{}:{name}", path.display()),
                    format!("cannot be read as text: {er}"),
                )
            })?;
            let base = name.rsplit('/').next().unwrap_or(&name).to_string();
            out.push((format!("{}:{name}", path.display()), stem(&base), text));
        }
    }
    if out.is_empty() {
        return Err(invalid(
            path.display().to_string(),
            "holds no .csv files (one per drone: Time_msec,x_m,y_m,z_m[,Red,Green,Blue])".into(),
        ));
    }
    out.sort_by(|a, b| natural_cmp(&a.1, &b.1));
    Ok(out)
}

/// Reads an animation from a folder or zip of per-drone CSVs. Every drone must start and
/// end at the same times (within 1 ms) and all have colours or none.
pub fn read(path: &Path) -> Result<Animation> {
    let tracks: Vec<Track> = files(path)?
        .into_iter()
        .map(|(at, name, text)| track(&at, name, &text))
        .collect::<Result<_>>()?;
    let first = &tracks[0];
    let (t0, t1) = (first.times[0], *first.times.last().unwrap_or(&0.0));
    for tr in &tracks[1..] {
        let (a, b) = (tr.times[0], *tr.times.last().unwrap_or(&0.0));
        if (a - t0).abs() > 1e-3 || (b - t1).abs() > 1e-3 {
            return Err(invalid(
                path.display().to_string(),
                format!("drone {:?} spans {:.3} .. {:.3} s but {:?} spans {t0:.3} .. {t1:.3} s: every drone's animation must cover the same time", tr.name, a, b, first.name),
            ));
        }
        if tr.colors.is_some() != first.colors.is_some() {
            return Err(invalid(
                path.display().to_string(),
                format!(
                    "drone {:?} {} colour columns and {:?} {}: all or none must",
                    tr.name,
                    if tr.colors.is_some() { "has" } else { "has no" },
                    first.name,
                    if first.colors.is_some() {
                        "has"
                    } else {
                        "has no"
                    }
                ),
            ));
        }
    }
    if t1 <= t0 {
        return Err(invalid(
            path.display().to_string(),
            "the animation lasts no time (one row per drone)".into(),
        ));
    }
    let mut times: Vec<f64> = tracks
        .iter()
        .flat_map(|t| t.times.iter().copied())
        .collect();
    times.sort_by(f64::total_cmp);
    times.dedup_by(|a, b| (*a - *b).abs() < 5e-4);
    if times.len() > MAX_SAMPLES {
        return Err(invalid(path.display().to_string(), format!("{} distinct sample times across the drones; at most {MAX_SAMPLES} (export every drone at the same frame rate)", times.len())));
    }
    let n = tracks.len();
    let has_colors = first.colors.is_some();
    let mut positions = vec![DVec3::ZERO; times.len() * n];
    let mut colors = vec![[1.0f32; 3]; times.len() * n];
    for (i, tr) in tracks.iter().enumerate() {
        let mut j = 0usize;
        for (k, &t) in times.iter().enumerate() {
            while j + 1 < tr.times.len() && tr.times[j + 1] <= t + 5e-4 {
                j += 1;
            }
            let (p, c) = if j + 1 < tr.times.len() && t > tr.times[j] + 5e-4 {
                let u = (t - tr.times[j]) / (tr.times[j + 1] - tr.times[j]);
                let p = tr.points[j] + u * (tr.points[j + 1] - tr.points[j]);
                let c = tr
                    .colors
                    .as_ref()
                    .map(|c| [0, 1, 2].map(|ch| c[j][ch] + u * (c[j + 1][ch] - c[j][ch])));
                (p, c)
            } else {
                (tr.points[j], tr.colors.as_ref().map(|c| c[j]))
            };
            positions[k * n + i] = p;
            if let Some(c) = c {
                colors[k * n + i] = c.map(|x| super::formation::srgb_to_linear(x as f32));
            }
        }
    }
    Ok(Animation {
        source: path.to_path_buf(),
        names: tracks.into_iter().map(|t| t.name).collect(),
        times,
        positions,
        colors,
        has_colors,
    })
}

#[cfg(test)]
mod tests {
    use super::natural_cmp;

    #[test]
    fn natural_order_reads_numbers_by_value() {
        let mut v = vec!["Drone 10", "Drone 2", "drone 1", "Drone 02b", "a"];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(v, ["a", "drone 1", "Drone 2", "Drone 02b", "Drone 10"]);
    }
}
