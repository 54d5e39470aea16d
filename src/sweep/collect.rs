//! `sweep --collect DIR`: the finished runs' `result.json`s grouped by parameter point (every
//! parameter but `seed`, whose runs are the point's samples) into `summary.csv`,
//! `summary.md` and `summary.png`: runs, the backend that flew them, P(min distance < limit), the distance's median and
//! worst, the tracking error's median and worst, t5's median. Wall times stay out, so two
//! collections of the same runs are the same bytes however they were sharded.

use super::run::{RunResult, DONE};
use super::Entry;
use crate::compare::Summary;
use crate::error::{Error, Result};
use crate::io::write_atomic;
use crate::plot::{err, png};
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

/// One parameter point.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Point {
    /// Its parameters but the seed, `name=value, ...`.
    pub label: String,
    /// Runs in the manifest.
    pub runs: usize,
    /// Runs finished.
    pub done: usize,
    /// Runs that failed (their folder has `error.txt`, no `done`).
    pub failed: usize,
    /// The backends that flew them: `cpu`, `gpu`, or `cpu+gpu` (serial and parallel CPU
    /// runs are the same flight, so both read `cpu`).
    pub backend: String,
    /// Fraction of finished runs whose closest pair came below the limit.
    pub p_too_close: f64,
    /// Median of the runs' smallest distance, m.
    pub min_distance_median_m: f64,
    /// The smallest over the runs, m.
    pub min_distance_worst_m: f64,
    /// Median of the runs' worst tracking error, m.
    pub error_median_m: f64,
    /// The largest over the runs, m.
    pub error_worst_m: f64,
    /// Median t5 over the runs that reached it, s.
    pub t5_median_s: Option<f64>,
    /// Fraction of runs whose flight kept every limit (shows).
    pub flight_ok: Option<f64>,
}

/// Reads `dir`'s manifest and finished runs into points, in manifest order.
pub fn points(dir: &Path) -> Result<(Vec<Point>, f64)> {
    let path = dir.join("manifest.jsonl");
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    let mut order: Vec<String> = Vec::new();
    // Per point: runs in the manifest, finished results, failed runs.
    type Group = (usize, Vec<RunResult>, usize);
    let mut groups: std::collections::HashMap<String, Group> = Default::default();
    let mut limit = f64::NAN;
    for (k, line) in text.lines().enumerate() {
        let e: Entry = serde_json::from_str(line).map_err(|er| Error::Parse {
            path: path.clone(),
            line: Some(k + 1),
            message: er.to_string(),
        })?;
        let label: Vec<String> = e
            .params
            .iter()
            .filter(|(n, _)| n != "seed")
            .map(|(n, v)| format!("{n}={v}"))
            .collect();
        let label = if label.is_empty() {
            "all".into()
        } else {
            label.join(", ")
        };
        let g = groups.entry(label.clone()).or_insert_with(|| {
            order.push(label.clone());
            (0, Vec::new(), 0)
        });
        g.0 += 1;
        let run = dir.join(&e.dir);
        if !run.join(DONE).is_file() && run.join("error.txt").is_file() {
            g.2 += 1;
        }
        if run.join(DONE).is_file() {
            let rp = run.join("result.json");
            let t = std::fs::read_to_string(&rp).map_err(|er| Error::io(&rp, er))?;
            let r: RunResult = serde_json::from_str(&t).map_err(|er| Error::Parse {
                path: rp.clone(),
                line: None,
                message: er.to_string(),
            })?;
            limit = r.min_distance_limit_m;
            g.1.push(r);
        }
    }
    let pts = order
        .into_iter()
        .map(|label| {
            let (runs, rs, failed) = &groups[&label];
            let done = rs.len();
            let d = Summary::of(rs.iter().filter_map(|r| r.min_distance_m).collect());
            let close = rs
                .iter()
                .filter(|r| r.min_distance_m.is_some_and(|m| m < r.min_distance_limit_m))
                .count();
            let e = Summary::of(rs.iter().map(|r| r.worst_error_m).collect());
            let t5 = Summary::of(rs.iter().filter_map(|r| r.t5_s).collect());
            let ok: Vec<bool> = rs.iter().filter_map(|r| r.flight_ok).collect();
            Point {
                label,
                runs: *runs,
                done,
                failed: *failed,
                backend: backends(rs),
                p_too_close: close as f64 / done.max(1) as f64,
                min_distance_median_m: d.median,
                min_distance_worst_m: d.min,
                error_median_m: e.median,
                error_worst_m: e.max,
                t5_median_s: (t5.count > 0).then_some(t5.median),
                flight_ok: (!ok.is_empty())
                    .then(|| ok.iter().filter(|&&o| o).count() as f64 / ok.len() as f64),
            }
        })
        .collect();
    Ok((pts, limit))
}

/// The backend kinds of `rs`, in the order `cpu`, `gpu`, joined by `+`.
fn backends(rs: &[RunResult]) -> String {
    let kind = |r: &RunResult| {
        if r.backend.starts_with("gpu") {
            "gpu"
        } else {
            "cpu"
        }
    };
    let kinds: Vec<&str> = ["cpu", "gpu"]
        .into_iter()
        .filter(|k| rs.iter().any(|r| kind(r) == *k))
        .collect();
    kinds.join("+")
}

/// Writes `summary.csv`, `summary.md` and `summary.png` into `dir`; returns the points.
pub fn collect(dir: &Path) -> Result<Vec<Point>> {
    let (pts, limit) = points(dir)?;
    let opt = |x: Option<f64>, p: usize| x.map_or(String::new(), |v| format!("{v:.p$}"));
    let mut csv = String::from("point,runs,done,failed,backend,p_min_distance_below_limit,min_distance_median_m,min_distance_worst_m,worst_error_median_m,worst_error_worst_m,t5_median_s,flight_ok_fraction\n");
    let mut md = format!("| point | runs done | backend | P(min distance < {limit} m) | min distance median / worst (m) | worst tracking error median / worst (m) | t5 median (s) | flights within every limit |\n|---|---:|:-:|---:|---:|---:|---:|---:|\n");
    for p in &pts {
        let _ = writeln!(
            csv,
            "\"{}\",{},{},{},{},{:.4},{:.4},{:.4},{:.4},{:.4},{},{}",
            p.label.replace('"', "\"\""),
            p.runs,
            p.done,
            p.failed,
            p.backend,
            p.p_too_close,
            p.min_distance_median_m,
            p.min_distance_worst_m,
            p.error_median_m,
            p.error_worst_m,
            opt(p.t5_median_s, 2),
            opt(p.flight_ok, 3)
        );
        let _ = writeln!(
            md,
            "| {} | {} / {}{} | {} | {:.2} | {:.2} / {:.2} | {:.3} / {:.3} | {} | {} |",
            p.label,
            p.done,
            p.runs,
            if p.failed > 0 {
                format!(", {} failed (runs/*/error.txt)", p.failed)
            } else {
                String::new()
            },
            if p.backend.is_empty() {
                "—"
            } else {
                &p.backend
            },
            p.p_too_close,
            p.min_distance_median_m,
            p.min_distance_worst_m,
            p.error_median_m,
            p.error_worst_m,
            p.t5_median_s.map_or("—".into(), |t| format!("{t:.2}")),
            p.flight_ok
                .map_or("—".into(), |f| format!("{:.0} %", 100.0 * f))
        );
    }
    write_atomic(&dir.join("summary.csv"), csv.as_bytes())?;
    write_atomic(&dir.join("summary.md"), md.as_bytes())?;
    plot(&dir.join("summary.png"), &pts, limit)?;
    Ok(pts)
}

/// Two panels over the points: P(min distance < limit) as bars, and the worst tracking
/// error's median (bar) and worst (whisker).
fn plot(path: &Path, pts: &[Point], limit: f64) -> Result<()> {
    let n = pts.len().max(1);
    png(path, (160 * n as u32).clamp(640, 1600), 720, |root| {
        let panels = root.split_evenly((2, 1));
        let x = 0.0..n as f64;
        let label = |v: &f64| {
            let k = v.floor() as usize;
            if (v - k as f64 - 0.5).abs() < 1e-6 {
                pts.get(k).map_or(String::new(), |p| p.label.clone())
            } else {
                String::new()
            }
        };
        let e_max = pts
            .iter()
            .map(|p| p.error_worst_m)
            .filter(|e| e.is_finite())
            .fold(0.0, f64::max)
            .max(1e-3)
            * 1.15;
        for (k, area) in panels.iter().enumerate() {
            let (title, y_max, desc) = if k == 0 {
                (
                    format!("P(min distance < {limit} m) per point"),
                    1.05,
                    "probability",
                )
            } else {
                (
                    "Worst tracking error per run: median (bar), worst (whisker)".to_string(),
                    e_max,
                    "error (m)",
                )
            };
            let mut chart = ChartBuilder::on(area)
                .caption(title, ("sans-serif", 20))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(x.clone(), 0.0..y_max)
                .map_err(err)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(2 * n + 1)
                .x_label_formatter(&label)
                .y_desc(desc)
                .y_label_formatter(&|y| crate::plot::tidy(*y))
                .draw()
                .map_err(err)?;
            let c = if k == 0 {
                RGBColor(214, 39, 40)
            } else {
                RGBColor(31, 119, 180)
            };
            for (i, p) in pts.iter().enumerate() {
                let (x0, x1) = (i as f64 + 0.2, i as f64 + 0.8);
                let v = if k == 0 {
                    p.p_too_close
                } else {
                    p.error_median_m
                };
                if v.is_finite() {
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(x0, 0.0), (x1, v)],
                            c.filled(),
                        )))
                        .map_err(err)?;
                }
                if k == 1 && p.error_worst_m.is_finite() {
                    let xm = i as f64 + 0.5;
                    chart
                        .draw_series(std::iter::once(PathElement::new(
                            vec![(xm, p.error_median_m), (xm, p.error_worst_m)],
                            BLACK.stroke_width(2),
                        )))
                        .map_err(err)?;
                }
            }
        }
        Ok(())
    })
}
