//! `swarmlight envelope`: up to what wind, measured where the operator measures it, from
//! each direction, does this show hold? Plan once, for the wind the file names; then fly a
//! grid of mean winds (directions × speeds) over seeds, with the file's turbulence and
//! position error. A cell holds when no seed comes below the minimum distance, none
//! collides, the hard fence cuts none and no drone comes down in an audience area.
//!
//! The walk: per direction, speeds in increasing order; a cell stops at its first failing
//! seed, and the direction stops at its first failing cell. That assumes monotonicity in
//! speed: a show that fails at one speed fails at every higher one from that direction (the
//! wind's force grows with its square; a lucky seed at a higher speed is not counted as
//! holding). Cells beyond the first failure are not flown and are reported as such.

use super::file::Show;
use super::verdict::SeedFlight;
use crate::error::{Error, Result};
use serde::Serialize;

/// What the envelope flies.
#[derive(Clone, Debug)]
pub struct Grid {
    /// Directions the wind blows from, degrees clockwise from north on the site.
    pub from_deg: Vec<f64>,
    /// Mean wind speeds at the reference height, increasing, m/s.
    pub speeds_mps: Vec<f64>,
    /// Seeds a cell flies at most.
    pub seeds: usize,
}

impl Grid {
    /// The default grid: 8 directions (or the one of `from`), speeds `lo..=hi` by `step`.
    pub fn new(from: Option<f64>, lo: f64, hi: f64, step: f64, seeds: usize) -> Result<Grid> {
        let bad = crate::look::cli_error;
        if seeds == 0 {
            return Err(bad("--seeds", "= 0: fly at least one seed a cell".into()));
        }
        if let Some(d) = from {
            if !(d.is_finite() && (0.0..360.0).contains(&d)) {
                return Err(bad(
                    "--from",
                    format!("= {d}: a direction in [0, 360) degrees, clockwise from north"),
                ));
            }
        }
        if !(lo.is_finite() && hi.is_finite() && step.is_finite() && lo >= 0.0 && step > 0.0)
            || hi < lo
        {
            return Err(bad(
                "--speeds",
                format!("= {lo}:{hi}:{step}: an empty or impossible range (LO:HI:STEP, 0 <= LO <= HI, STEP > 0, m/s)"),
            ));
        }
        let n = ((hi - lo) / step + 1e-9).floor() as usize + 1;
        if n > 1000 {
            return Err(bad(
                "--speeds",
                format!("= {lo}:{hi}:{step}: {n} speeds, at most 1000"),
            ));
        }
        Ok(Grid {
            from_deg: from.map_or_else(|| (0..8).map(|k| 45.0 * k as f64).collect(), |d| vec![d]),
            speeds_mps: (0..n).map(|k| lo + step * k as f64).collect(),
            seeds,
        })
    }

    /// Flights in the full grid (no early stop).
    pub fn full(&self) -> usize {
        self.from_deg.len() * self.speeds_mps.len() * self.seeds
    }
}

/// Why one flight does not hold (None: it holds).
pub fn fails(f: &SeedFlight, min_distance_m: f64) -> Option<String> {
    if f.collision {
        return Some(format!("seed {}: {} collision(s)", f.seed, f.collisions));
    }
    if f.hard_fence_cut > 0 {
        return Some(format!(
            "seed {}: the hard fence cut {} drone(s)",
            f.seed, f.hard_fence_cut
        ));
    }
    if f.fell_in_audience > 0 {
        return Some(format!(
            "seed {}: {} drone(s) came down in an audience area",
            f.seed, f.fell_in_audience
        ));
    }
    if f.closest_m + super::safety::FLIGHT_RESOLUTION < min_distance_m {
        return Some(format!(
            "seed {}: closest {:.3} m at t = {:.1} s",
            f.seed, f.closest_m, f.closest_at_s
        ));
    }
    None
}

/// The one-sided 95 % Clopper–Pearson upper bound of a failure probability after `k`
/// failures in `n` flights (1 - 0.05^(1/n) for k = 0: "0 of 20" is "at most 13.9 %").
pub fn p_fail_upper(k: usize, n: usize) -> f64 {
    if n == 0 || k >= n {
        return 1.0;
    }
    // P(X <= k; n, p) falls with p: bisect for 0.05.
    let cdf = |p: f64| {
        let mut term = (1.0 - p).powi(n as i32);
        let mut s = term;
        for j in 0..k {
            term *= (n - j) as f64 / (j + 1) as f64 * p / (1.0 - p);
            s += term;
        }
        s
    };
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if cdf(mid) > 0.05 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// One cell.
#[derive(Clone, Debug, Serialize)]
pub struct Cell {
    /// The mean wind at the reference height, m/s.
    pub speed_mps: f64,
    /// Seeds flown (fewer than the grid's when it stopped early; 0 when not flown).
    pub flown: usize,
    /// Seeds that failed (0 or 1: a cell stops at its first).
    pub failed: usize,
    /// Whether it holds (`None`: not flown, beyond the direction's first failure).
    pub holds: Option<bool>,
    /// What failed.
    pub what: Option<String>,
    /// Clopper–Pearson 95 % upper bound of P(fail) from what was flown.
    pub p_fail_upper: Option<f64>,
}

/// One direction's answer.
#[derive(Clone, Debug, Serialize)]
pub struct Direction {
    /// Where the wind comes from, degrees clockwise from north.
    pub from_deg: f64,
    /// The highest speed that holds, m/s (None: not even the lowest).
    pub highest_holding_mps: Option<f64>,
    /// The first speed that does not, m/s, and what failed there (None: all held).
    pub first_failing_mps: Option<f64>,
    /// What failed there.
    pub failed_because: Option<String>,
    /// Every cell, in speed order.
    pub cells: Vec<Cell>,
    /// Where drones fell in its flights, site coordinates, m.
    pub impacts_m: Vec<[f64; 2]>,
}

/// The envelope.
#[derive(Clone, Debug, Serialize)]
pub struct Envelope {
    /// The show.
    pub show: String,
    /// The site, when one was given.
    pub site: Option<String>,
    /// Height the speeds are measured at, m (None: the same wind at every height).
    pub measured_at_m: Option<f64>,
    /// The world apart from the mean wind, in words.
    pub world: String,
    /// Seeds a cell flies at most.
    pub seeds: usize,
    /// The drone's own wind limit: its top airspeed at its tilt limit against its drag, as
    /// a wind at the reference height that reaches it at the show's highest keyframe, m/s.
    pub drone_limit_mps: f64,
    /// Per direction.
    pub directions: Vec<Direction>,
    /// Flights flown.
    pub flights: usize,
    /// Flights the full grid would have flown.
    pub full_grid_flights: usize,
    /// Wall time, s.
    pub wall_s: f64,
}

/// The mean wind vector in the show's frame (x north, y west as drawn) for a wind from
/// `from_deg` (clockwise from north on the site) at `speed` m/s: it blows towards
/// `from + 180°`; the site's heading turns the show, so the wind turns the other way.
pub fn wind_vector(show: &Show, from_deg: f64, speed: f64) -> [f64; 3] {
    let to = (from_deg + 180.0).to_radians();
    let site = glam::DVec2::new(to.cos(), -to.sin()) * speed;
    let v = match &show.site {
        Some(s) => s.to_show(s.origin_m + site),
        None => site,
    };
    [v.x, v.y, 0.0]
}

/// Flies seeds of a show and returns their flights.
pub type FlySeeds<'a> = dyn Fn(&Show, &[u64]) -> Result<Vec<SeedFlight>> + 'a;

/// Flies `grid` over `show` planned as `plan`; `cell_show(from, speed)` gives the show in
/// that wind (the plan is kept), `fly(show, seeds)` flies seeds and returns their flights.
pub fn walk(
    show: &Show,
    grid: &Grid,
    batch: usize,
    cell_show: &dyn Fn([f64; 3]) -> Result<Show>,
    fly: &FlySeeds<'_>,
    log: &dyn Fn(&str),
) -> Result<(Vec<Direction>, usize)> {
    let mut flights = 0;
    let mut out = Vec::new();
    for &from in &grid.from_deg {
        let mut dir = Direction {
            from_deg: from,
            highest_holding_mps: None,
            first_failing_mps: None,
            failed_because: None,
            cells: Vec::new(),
            impacts_m: Vec::new(),
        };
        for &speed in &grid.speeds_mps {
            if dir.first_failing_mps.is_some() {
                dir.cells.push(Cell {
                    speed_mps: speed,
                    flown: 0,
                    failed: 0,
                    holds: None,
                    what: None,
                    p_fail_upper: None,
                });
                continue;
            }
            // A wind the drone cannot hold station in is refused when the show is read: that
            // cell fails without a flight, with the reason.
            let (sh, mut what) = match cell_show(wind_vector(show, from, speed)) {
                Ok(sh) => (Some(sh), None),
                Err(Error::Invalid { key, message, .. }) if key.starts_with("wind.") => {
                    (None, Some(format!("refused: `{key}` {message}")))
                }
                Err(e) => return Err(e),
            };
            let seeds: Vec<u64> = (0..grid.seeds as u64).map(|k| show.seed + k).collect();
            let mut flown = 0;
            for chunk in seeds.chunks(batch.max(1)) {
                let Some(sh) = &sh else { break };
                let fl = fly(sh, chunk)?;
                flown += fl.len();
                dir.impacts_m
                    .extend(fl.iter().flat_map(|f| f.impacts_m.iter().copied()));
                what = fl.iter().find_map(|f| fails(f, show.limits.min_distance_m));
                if what.is_some() {
                    break;
                }
            }
            flights += flown;
            let failed = what.is_some() as usize;
            log(&format!(
                "from {from:.0}°, {speed:.1} m/s: {} ({flown} seed(s))",
                what.as_deref().unwrap_or("holds")
            ));
            if let Some(w) = &what {
                dir.first_failing_mps = Some(speed);
                dir.failed_because = Some(w.clone());
            } else {
                dir.highest_holding_mps = Some(speed);
            }
            dir.cells.push(Cell {
                speed_mps: speed,
                flown,
                failed,
                holds: Some(what.is_none()),
                what,
                p_fail_upper: Some(p_fail_upper(failed, flown)),
            });
        }
        out.push(dir);
    }
    Ok((out, flights))
}

/// Where the envelope ran and what it found, as Markdown.
pub fn markdown(e: &Envelope) -> String {
    use std::fmt::Write;
    let at = e
        .measured_at_m
        .map_or("the same at every height".to_string(), |z| {
            format!("measured at {z} m")
        });
    let mut s = format!(
        "# Wind envelope of {}\n\nSite: {}. Mean wind {at}; {}. Up to {} seeds a cell; the drone's own wind limit (its top airspeed at its tilt limit, reached at the show's highest point) {:.1} m/s. {} flights of the full grid's {} ({:.1} s).\n\n| from | highest that holds | first that fails | what failed | P(fail) ≤ at the highest |\n|---:|---:|---:|---|---:|\n",
        e.show,
        e.site.as_deref().unwrap_or("none"),
        e.world,
        e.seeds,
        e.drone_limit_mps,
        e.flights,
        e.full_grid_flights,
        e.wall_s
    );
    for d in &e.directions {
        let p = d
            .highest_holding_mps
            .and_then(|v| d.cells.iter().find(|c| c.speed_mps == v))
            .and_then(|c| c.p_fail_upper);
        let _ = writeln!(
            s,
            "| {:.0}° | {} | {} | {} | {} |",
            d.from_deg,
            d.highest_holding_mps
                .map_or("—".into(), |v| format!("{v:.1} m/s")),
            d.first_failing_mps
                .map_or("—".into(), |v| format!("{v:.1} m/s")),
            d.failed_because.as_deref().unwrap_or("—"),
            p.map_or("—".into(), |p| format!("{:.1} %", 100.0 * p))
        );
    }
    s
}

/// Writes `envelope.json`, `envelope.md` and `envelope.png` into `dir`.
pub fn write(e: &Envelope, site: Option<&SitePicture>, dir: &std::path::Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|x| Error::io(dir, x))?;
    let json =
        serde_json::to_vec_pretty(e).map_err(|x| Error::Backend(format!("envelope.json: {x}")))?;
    crate::io::write_atomic(&dir.join("envelope.json"), &json)?;
    crate::io::write_atomic(&dir.join("envelope.md"), markdown(e).as_bytes())?;
    plot(e, &dir.join("envelope.png"))?;
    if let Some(p) = site {
        site_png(e, p, &dir.join("site.png"))?;
    }
    Ok(())
}

/// What `site.png` draws beside the impacts: the site and the show's footprint on it.
pub struct SitePicture<'a> {
    /// The site.
    pub site: &'a crate::site::Site,
    /// Every planned keyframe position, site coordinates, m.
    pub footprint: Vec<[f64; 2]>,
}

/// The top view: fence, audience areas, the show's footprint and every impact over all
/// seeds and cells (north up, east right: x north is drawn up, y west is drawn left).
fn site_png(e: &Envelope, p: &SitePicture, path: &std::path::Path) -> Result<()> {
    use crate::compare::plot::{err, png};
    use plotters::prelude::*;
    let impacts: Vec<[f64; 2]> = e
        .directions
        .iter()
        .flat_map(|d| d.impacts_m.iter().copied())
        .collect();
    let mut all: Vec<[f64; 2]> = p.footprint.clone();
    all.extend(impacts.iter().copied());
    if let Some(f) = &p.site.fence {
        all.extend(f.polygon.vertices.iter().map(|v| [v.x, v.y]));
    }
    for a in &p.site.audience {
        all.extend(a.polygon.vertices.iter().map(|v| [v.x, v.y]));
    }
    // Drawn as (east, north) = (-y, x).
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for q in &all {
        let d = [-q[1], q[0]];
        for k in 0..2 {
            lo[k] = lo[k].min(d[k]);
            hi[k] = hi[k].max(d[k]);
        }
    }
    let pad = 0.05 * (hi[0] - lo[0]).max(hi[1] - lo[1]).max(10.0);
    let (cx, cy) = (0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]));
    let half = 0.5 * (hi[0] - lo[0]).max(hi[1] - lo[1]) + pad;
    let draw = |v: glam::DVec2| (-v.y, v.x);
    png(path, 760, 800, |root| {
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "{} on {}: fence, audience, footprint and {} impact(s)",
                    e.show,
                    p.site.name,
                    impacts.len()
                ),
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(48)
            .build_cartesian_2d((cx - half)..(cx + half), (cy - half)..(cy + half))
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("east (m)")
            .y_desc("north (m)")
            .draw()
            .map_err(err)?;
        if let Some(f) = &p.site.fence {
            let mut v: Vec<(f64, f64)> = f.polygon.vertices.iter().map(|&q| draw(q)).collect();
            v.push(v[0]);
            chart
                .draw_series(LineSeries::new(v, BLACK.stroke_width(2)))
                .map_err(err)?
                .label("fence")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
        }
        for a in &p.site.audience {
            let v: Vec<(f64, f64)> = a.polygon.vertices.iter().map(|&q| draw(q)).collect();
            chart
                .draw_series(std::iter::once(Polygon::new(
                    v.clone(),
                    GREEN.mix(0.3).filled(),
                )))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    a.name.clone(),
                    v[0],
                    ("sans-serif", 14),
                )))
                .map_err(err)?;
        }
        chart
            .draw_series(
                p.footprint
                    .iter()
                    .map(|q| Circle::new((-q[1], q[0]), 1, BLUE.mix(0.4).filled())),
            )
            .map_err(err)?
            .label("the show's keyframes")
            .legend(|(x, y)| Circle::new((x + 10, y), 3, BLUE.filled()));
        chart
            .draw_series(
                impacts
                    .iter()
                    .map(|q| Cross::new((-q[1], q[0]), 4, RED.stroke_width(2))),
            )
            .map_err(err)?
            .label("impact points (all cells and seeds)")
            .legend(|(x, y)| Cross::new((x + 10, y), 4, RED.stroke_width(2)));
        crate::compare::plot::legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        Ok(())
    })
}

/// The polar chart: per direction the highest wind that holds (north up, east right), the
/// speeds' rings, and the drone's own limit.
fn plot(e: &Envelope, path: &std::path::Path) -> Result<()> {
    use crate::compare::plot::{err, png};
    use plotters::prelude::*;
    let top = e
        .directions
        .iter()
        .flat_map(|d| d.cells.iter().map(|c| c.speed_mps))
        .fold(e.drone_limit_mps, f64::max)
        .max(1.0)
        * 1.1;
    // North up, east right: a wind from bearing b is drawn at (sin b, cos b).
    let at = |b: f64, r: f64| (r * b.to_radians().sin(), r * b.to_radians().cos());
    let ring = |r: f64| (0..=72).map(move |k| at(5.0 * k as f64, r));
    png(path, 720, 760, |root| {
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "{}: highest mean wind that holds, by where it comes from",
                    e.show
                ),
                ("sans-serif", 18),
            )
            .margin(16)
            .build_cartesian_2d(-top..top, -top..top)
            .map_err(err)?;
        let step = if top > 20.0 { 5.0 } else { 4.0 };
        let mut r = step;
        while r < top {
            chart
                .draw_series(LineSeries::new(ring(r), BLACK.mix(0.25)))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{r:.0} m/s"),
                    at(8.0, r),
                    ("sans-serif", 12),
                )))
                .map_err(err)?;
            r += step;
        }
        for (b, name) in [(0.0, "N"), (90.0, "E"), (180.0, "S"), (270.0, "W")] {
            chart
                .draw_series(std::iter::once(Text::new(
                    name,
                    at(b, top * 0.95),
                    ("sans-serif", 16),
                )))
                .map_err(err)?;
        }
        chart
            .draw_series(LineSeries::new(
                ring(e.drone_limit_mps),
                BLUE.stroke_width(2),
            ))
            .map_err(err)?
            .label(format!(
                "the drone's own limit {:.1} m/s",
                e.drone_limit_mps
            ))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
        let pts: Vec<(f64, f64)> = e
            .directions
            .iter()
            .map(|d| at(d.from_deg, d.highest_holding_mps.unwrap_or(0.0)))
            .collect();
        let mut closed = pts.clone();
        if pts.len() > 2 {
            closed.push(pts[0]);
        }
        chart
            .draw_series(LineSeries::new(closed, RED.stroke_width(3)))
            .map_err(err)?
            .label("highest that holds (every seed)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, RED.filled())))
            .map_err(err)?;
        crate::compare::plot::legend(&mut chart, SeriesLabelPosition::LowerRight)?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clopper_pearson_reads_zero_of_twenty_as_at_most_fourteen_percent() {
        assert!((p_fail_upper(0, 20) - (1.0 - 0.05f64.powf(1.0 / 20.0))).abs() < 1e-9);
        assert!((p_fail_upper(0, 20) - 0.1391).abs() < 1e-4);
        // 1 of 20: the exact one-sided 95 % bound is 0.2161 (Beta(2, 19) quantile).
        assert!(
            (p_fail_upper(1, 20) - 0.2161).abs() < 1e-3,
            "{}",
            p_fail_upper(1, 20)
        );
        assert_eq!(p_fail_upper(1, 1), 1.0);
    }

    /// A fake show that fails from 5 m/s on (seed 2 only): the walk stops each cell at its
    /// first failing seed and each direction at its first failing speed.
    #[test]
    fn the_walk_stops_early_and_assumes_monotonicity() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/shows/first_show.toml");
        let show = crate::show::open::open(&path, &Default::default()).unwrap();
        let grid = Grid::new(None, 0.0, 8.0, 1.0, 4).unwrap();
        let speed = std::cell::Cell::new(0.0);
        let flown = std::cell::Cell::new(0usize);
        let cell_show = |v: [f64; 3]| {
            speed.set(glam::DVec3::from_array(v).length());
            Ok(show.clone())
        };
        let fly = |_: &Show, seeds: &[u64]| {
            flown.set(flown.get() + seeds.len());
            Ok(seeds
                .iter()
                .map(|&s| {
                    let fails = speed.get() > 4.5 && s == show.seed + 1;
                    SeedFlight::quiet(s, if fails { 2.0 } else { 3.5 })
                })
                .collect())
        };
        let (dirs, flights) = walk(&show, &grid, 1, &cell_show, &fly, &|_| {}).unwrap();
        // A wind the show file refuses (the drone cannot hold station) fails its cell
        // without a flight, and the walk goes on to the next direction.
        let refusing = |v: [f64; 3]| {
            if glam::DVec3::from_array(v).length() > 2.5 {
                Err(Error::Invalid {
                    path: "f.toml".into(),
                    line: Some(3),
                    key: "wind.mean_mps".into(),
                    message: "= 3 m/s: too much".into(),
                })
            } else {
                cell_show(v)
            }
        };
        let before = flown.get();
        let (d2, f2) = walk(&show, &grid, 1, &refusing, &fly, &|_| {}).unwrap();
        assert_eq!(f2, 8 * 3 * 4);
        assert_eq!(flown.get() - before, f2);
        assert!(d2.iter().all(|d| d.highest_holding_mps == Some(2.0)
            && d.first_failing_mps == Some(3.0)
            && d.cells[3].flown == 0
            && d.failed_because
                .as_deref()
                .is_some_and(|w| w.contains("refused"))));
        // Per direction: 5 holding cells x 4 seeds, then the failing cell's 2 seeds.
        assert_eq!(flights, 8 * (5 * 4 + 2));
        assert_eq!(flights, before);
        for d in &dirs {
            assert_eq!(
                (d.highest_holding_mps, d.first_failing_mps),
                (Some(4.0), Some(5.0))
            );
            assert!(d.cells[6..]
                .iter()
                .all(|c| c.holds.is_none() && c.flown == 0));
            assert_eq!(d.cells[5].flown, 2);
            assert!((d.cells[4].p_fail_upper.unwrap() - p_fail_upper(0, 4)).abs() < 1e-12);
        }
    }

    /// A wind from the north blows towards the south (-x), one from the east towards the
    /// west (+y); with the show turned 90° on its site, the vector in the show's frame still
    /// points south on the site (checked through the placement itself).
    #[test]
    fn the_wind_turns_with_the_site() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/shows/first_show.toml");
        let mut show = crate::show::open::open(&path, &Default::default()).unwrap();
        let v = wind_vector(&show, 0.0, 10.0);
        assert!((glam::DVec3::from_array(v) - glam::DVec3::new(-10.0, 0.0, 0.0)).length() < 1e-9);
        let v = wind_vector(&show, 90.0, 10.0);
        assert!(
            (glam::DVec3::from_array(v) - glam::DVec3::new(0.0, 10.0, 0.0)).length() < 1e-9,
            "{v:?}"
        );
        let site =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/sites/lakeside.toml");
        let text = std::fs::read_to_string(&site)
            .unwrap()
            .replace("heading_deg = 0.0 ", "heading_deg = 90.0 ");
        let tmp =
            std::env::temp_dir().join(format!("swarmlight_env_site_{}.toml", std::process::id()));
        std::fs::write(&tmp, text).unwrap();
        show.site = Some(crate::site::Site::read(&tmp).unwrap());
        // From the north, blowing south on the site: the show's axis that points south.
        let v = glam::DVec3::from_array(wind_vector(&show, 0.0, 10.0));
        let s = show.site.as_ref().unwrap();
        let south = s.to_site(v) - s.to_site(glam::DVec3::ZERO);
        assert!(
            (south - glam::DVec2::new(-10.0, 0.0)).length() < 1e-9,
            "{south}"
        );
    }

    #[test]
    fn bad_grids_say_what_is_allowed() {
        assert!(Grid::new(None, 0.0, 16.0, 1.0, 0)
            .unwrap_err()
            .to_string()
            .contains("--seeds"));
        assert!(Grid::new(Some(360.0), 0.0, 16.0, 1.0, 4)
            .unwrap_err()
            .to_string()
            .contains("[0, 360)"));
        assert!(Grid::new(None, 8.0, 4.0, 1.0, 4)
            .unwrap_err()
            .to_string()
            .contains("empty"));
        let g = Grid::new(None, 0.0, 16.0, 1.0, 20).unwrap();
        assert_eq!(
            (g.from_deg.len(), g.speeds_mps.len(), g.full()),
            (8, 17, 2720)
        );
    }
}
