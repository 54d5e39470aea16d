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

mod plot;
pub mod store;
pub mod walk;

pub use plot::SitePicture;
pub use store::{CellRecord, RunInfo, Store};

use super::file::Show;
use super::open::{Source, WorldFlags};
use super::pipeline::Checked;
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

/// The show an envelope flies: `source` with `flags`, planned for the file's own wind
/// (the flags' turbulence and position error are flown, not planned for). `--wind` is
/// refused: the envelope varies it.
pub fn prepare(source: Source, flags: &WorldFlags) -> Result<Checked> {
    if flags.wind.is_some() {
        return Err(crate::look::cli_error(
            "--wind",
            "is what the envelope varies: give --speeds and --from (and --wind-at for the height)"
                .into(),
        ));
    }
    let mut flags = flags.clone();
    flags.keep_plan = true;
    super::pipeline::check(source, &flags)
}

/// What `c` flown over `grid` is, for the run file: the world, the drone's own limit at the
/// reference height, the site picture and the fingerprint of what defines the cells.
pub fn run_info(c: &Checked, grid: &Grid) -> RunInfo {
    let sc = &c.scenario;
    // The drone's own limit as a wind at the reference height: for the show's highest
    // keyframe, where the profile blows hardest.
    let z_top = c.plan.keyframes.iter().map(|p| p.z).fold(0.0, f64::max);
    let factor = sc
        .world
        .profile
        .map_or(1.0, |p| p.factor(z_top - sc.ground_z));
    let what = format!(
        "{}\n{:?}\n{:?}\n{:?}\n{}\n{}",
        c.source.text, c.flags, grid.from_deg, grid.speeds_mps, grid.seeds, c.show.sim.seed
    );
    RunInfo {
        show: c.show.name.clone(),
        site: c.show.site.as_ref().map(|s| s.name.clone()),
        measured_at_m: c.flags.wind_at,
        world: sc.world.summary(),
        seeds: grid.seeds,
        from_deg: grid.from_deg.clone(),
        speeds_mps: grid.speeds_mps.clone(),
        drone_limit_mps: c.show.drone.envelope.top_airspeed() / factor,
        picture: c.show.site.as_ref().map(|s| SitePicture::of(s, &c.plan)),
        fingerprint: store::fingerprint(what.as_bytes()),
    }
}

/// Flies the directions `dirs` (indices into `grid.from_deg`) of `c`'s envelope on
/// `backend`, seeds `threads` at a time on the CPU, keeping each cell in `out/cells` as it
/// ends and reading back those an earlier run left. `log` gets a line a cell. Returns the
/// envelope of those directions (whole when `dirs` is every direction), the run file's
/// content and how many cells were read back.
pub fn run(
    c: &Checked,
    grid: &Grid,
    dirs: std::ops::Range<usize>,
    threads: usize,
    backend: &str,
    out: &std::path::Path,
    log: &(dyn Fn(&str) + Sync),
) -> Result<(Envelope, RunInfo, usize)> {
    let start = std::time::Instant::now();
    let info = run_info(c, grid);
    let store = Store::open(out, &info)?;
    let part = Grid {
        from_deg: grid.from_deg[dirs].to_vec(),
        ..grid.clone()
    };
    // Each cell's world, against the plan `c` was made for (the text read once).
    let cell_show = |v: [f64; 3]| {
        let mut f = c.flags.clone();
        f.wind = Some(v.to_vec());
        f.keep_plan = false;
        let mut s = c.source.open(&f)?;
        super::open::keep_plan_of(&mut s, &c.show);
        Ok(s)
    };
    let fly = |s: &Show, seeds: &[u64]| {
        super::verdict::fly_list(
            s,
            &c.plan,
            seeds,
            super::verdict::FlyOn {
                threads,
                backend,
                worlds: 0,
            },
            &|_| {},
        )
        .map(|r| r.0)
    };
    // A cell's seeds fly a core's worth at a time on the CPU (stopping at the first chunk
    // that fails), and all at once on the GPU, where they are one swarm: more seeds there
    // cost little more than one.
    let drones = c.show.drones;
    let fleet = crate::sim::fleet::Fleet::new(threads);
    let all = super::verdict::worlds_per_swarm(0, grid.seeds, drones);
    let on_gpu =
        fleet.lane(backend, all * drones, crate::control::Law::Ph) == crate::sim::fleet::Lane::Gpu;
    let batch = if on_gpu { all } else { threads };
    let (directions, flights, resumed) = walk::walk(
        &c.show,
        &part,
        batch,
        &cell_show,
        &fly,
        &|f, s| store.stored(f, s),
        &|r| store.save(r),
        log,
    )?;
    let e = store::assemble(&info, directions, flights, start.elapsed().as_secs_f64());
    Ok((e, info, resumed))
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
    plot::plot(e, &dir.join("envelope.png"))?;
    if let Some(p) = site {
        plot::site_png(e, p, &dir.join("site.png"))?;
    }
    Ok(())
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
