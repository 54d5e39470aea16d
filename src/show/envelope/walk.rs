//! How the envelope walks its grid: per direction, speeds in increasing order; a cell stops at
//! its first failing seed, and the direction at its first failing cell. A cell's record comes
//! from its flights, or from the cells folder where an earlier (killed) run or another task
//! left it.

use super::store::CellRecord;
use super::{fails, p_fail_upper, wind_vector, Cell, Direction, Grid};
use crate::error::{Error, Result};
use crate::show::file::Show;
use crate::show::verdict::SeedFlight;
use std::time::Instant;

/// Flies seeds of a show and returns their flights.
pub type FlySeeds<'a> = dyn Fn(&Show, &[u64]) -> Result<Vec<SeedFlight>> + 'a;

/// Walks one direction: `cell(speed)` gives each speed's record, in increasing order, until
/// the first that fails; the speeds after it are not asked for and are reported as not
/// flown. Returns the direction and the flights its records count.
pub fn walk_direction(
    from_deg: f64,
    speeds: &[f64],
    cell: &mut dyn FnMut(f64) -> Result<CellRecord>,
) -> Result<(Direction, usize)> {
    let mut dir = Direction {
        from_deg,
        highest_holding_mps: None,
        first_failing_mps: None,
        failed_because: None,
        cells: Vec::new(),
        impacts_m: Vec::new(),
    };
    let mut flights = 0;
    for &speed in speeds {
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
        let r = cell(speed)?;
        flights += r.flown;
        dir.impacts_m.extend(r.impacts_m.iter().copied());
        let failed = r.what.is_some() as usize;
        match &r.what {
            Some(w) => {
                dir.first_failing_mps = Some(speed);
                dir.failed_because = Some(w.clone());
            }
            None => dir.highest_holding_mps = Some(speed),
        }
        dir.cells.push(Cell {
            speed_mps: speed,
            flown: r.flown,
            failed,
            holds: Some(r.what.is_none()),
            p_fail_upper: Some(p_fail_upper(failed, r.flown)),
            what: r.what,
        });
    }
    Ok((dir, flights))
}

/// Flies one cell: the show in the wind from `from_deg` at `speed` (`cell_show` opens it
/// against the kept plan), its seeds `batch` at a time, stopping at the first that fails.
/// A wind the show file refuses (the drone cannot hold station in it) fails the cell
/// without a flight, with the reason.
pub fn fly_cell(
    show: &Show,
    grid: &Grid,
    batch: usize,
    from_deg: f64,
    speed: f64,
    cell_show: &dyn Fn([f64; 3]) -> Result<Show>,
    fly: &FlySeeds<'_>,
) -> Result<CellRecord> {
    let start = Instant::now();
    let (sh, mut what) = match cell_show(wind_vector(show, from_deg, speed)) {
        Ok(sh) => (Some(sh), None),
        Err(Error::Invalid { key, message, .. }) if key.starts_with("wind.") => {
            (None, Some(format!("refused: `{key}` {message}")))
        }
        Err(e) => return Err(e),
    };
    let seeds: Vec<u64> = (0..grid.seeds as u64).map(|k| show.sim.seed + k).collect();
    let (mut flown, mut impacts_m) = (0, Vec::new());
    for chunk in seeds.chunks(batch.max(1)) {
        let Some(sh) = &sh else { break };
        let fl = fly(sh, chunk)?;
        flown += fl.len();
        impacts_m.extend(fl.iter().flat_map(|f| f.impacts_m.iter().copied()));
        what = fl.iter().find_map(|f| fails(f, show.limits.min_distance_m));
        if what.is_some() {
            break;
        }
    }
    Ok(CellRecord {
        from_deg,
        speed_mps: speed,
        flown,
        what,
        impacts_m,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// Walks `grid` over `show`: each cell from `stored` when an earlier run left it there,
/// else flown by [`fly_cell`] and handed to `save`. `log` gets a line a cell. Returns the
/// directions, the flights their cells count and how many cells were read back.
#[allow(clippy::too_many_arguments)]
pub fn walk(
    show: &Show,
    grid: &Grid,
    batch: usize,
    cell_show: &dyn Fn([f64; 3]) -> Result<Show>,
    fly: &FlySeeds<'_>,
    stored: &dyn Fn(f64, f64) -> Result<Option<CellRecord>>,
    save: &dyn Fn(&CellRecord) -> Result<()>,
    log: &dyn Fn(&str),
) -> Result<(Vec<Direction>, usize, usize)> {
    let (mut out, mut flights, mut resumed) = (Vec::new(), 0, 0);
    for &from in &grid.from_deg {
        let (dir, n) = walk_direction(from, &grid.speeds_mps, &mut |speed| {
            if let Some(r) = stored(from, speed)? {
                resumed += 1;
                log(&format!(
                    "from {from:.0}°, {speed:.1} m/s: {} ({} seed(s), read back)",
                    r.what.as_deref().unwrap_or("holds"),
                    r.flown
                ));
                return Ok(r);
            }
            let r = fly_cell(show, grid, batch, from, speed, cell_show, fly)?;
            save(&r)?;
            log(&format!(
                "from {from:.0}°, {speed:.1} m/s: {} ({} seed(s), {:.1} s)",
                r.what.as_deref().unwrap_or("holds"),
                r.flown,
                r.wall_s
            ));
            Ok(r)
        })?;
        flights += n;
        out.push(dir);
    }
    Ok((out, flights, resumed))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn none(_: f64, _: f64) -> Result<Option<CellRecord>> {
        Ok(None)
    }

    fn drop_it(_: &CellRecord) -> Result<()> {
        Ok(())
    }

    /// A fake show: `fails(speed, k)` says whether its k-th seed fails in that wind; it
    /// counts the seeds flown.
    struct Fake {
        show: Show,
        speed: std::cell::Cell<f64>,
        flown: std::cell::Cell<usize>,
        fails: fn(f64, u64) -> bool,
    }

    impl Fake {
        fn new(fails: fn(f64, u64) -> bool) -> Fake {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("assets/shows/first_show.toml");
            Fake {
                show: crate::show::open::open(&path, &Default::default()).unwrap(),
                speed: Default::default(),
                flown: Default::default(),
                fails,
            }
        }

        fn cell_show(&self, v: [f64; 3]) -> Result<Show> {
            self.speed.set(glam::DVec3::from_array(v).length());
            Ok(self.show.clone())
        }

        fn fly(&self, seeds: &[u64]) -> Result<Vec<SeedFlight>> {
            self.flown.set(self.flown.get() + seeds.len());
            Ok(seeds
                .iter()
                .map(|&s| {
                    let fails = (self.fails)(self.speed.get(), s - self.show.sim.seed);
                    SeedFlight::quiet(s, if fails { 2.0 } else { 3.5 })
                })
                .collect())
        }
    }

    /// A fake show that fails from 5 m/s on (seed 2 only): the walk stops each cell at its
    /// first failing seed and each direction at its first failing speed.
    #[test]
    fn the_walk_stops_early_and_assumes_monotonicity() {
        let fake = Fake::new(|speed, k| speed > 4.5 && k == 1);
        let show = &fake.show;
        let grid = Grid::new(None, 0.0, 8.0, 1.0, 4).unwrap();
        let cell_show = |v: [f64; 3]| fake.cell_show(v);
        let fly = |_: &Show, seeds: &[u64]| fake.fly(seeds);
        let (dirs, flights, _) =
            walk(show, &grid, 1, &cell_show, &fly, &none, &drop_it, &|_| {}).unwrap();
        // A wind the show file refuses (the drone cannot hold station) fails its cell
        // without a flight, and the walk goes on to the next direction.
        let refusing = |v: [f64; 3]| {
            if glam::DVec3::from_array(v).length() > 2.5 {
                Err(Error::invalid(
                    "f.toml",
                    Some(3),
                    "wind.mean_mps",
                    "= 3 m/s: too much",
                ))
            } else {
                cell_show(v)
            }
        };
        let before = fake.flown.get();
        let (d2, f2, _) = walk(show, &grid, 1, &refusing, &fly, &none, &drop_it, &|_| {}).unwrap();
        assert_eq!(f2, 8 * 3 * 4);
        assert_eq!(fake.flown.get() - before, f2);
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

    /// Cells read back are not flown again, and give the same directions as flying them:
    /// a run killed after some cells resumes where it stopped.
    #[test]
    fn stored_cells_are_read_back_not_flown() {
        let fake = Fake::new(|speed, _| speed > 3.5);
        let show = &fake.show;
        let grid = Grid::new(Some(90.0), 0.0, 6.0, 1.0, 3).unwrap();
        let cell_show = |v: [f64; 3]| fake.cell_show(v);
        let fly = |_: &Show, seeds: &[u64]| fake.fly(seeds);
        let saved = std::cell::RefCell::new(Vec::new());
        let save = |r: &CellRecord| {
            saved.borrow_mut().push(r.clone());
            Ok(())
        };
        let (full, _, _) = walk(show, &grid, 3, &cell_show, &fly, &none, &save, &|_| {}).unwrap();
        assert_eq!(saved.borrow().len(), 5, "0..=3 hold, 4 fails");
        // Killed after two cells: those two are read back, the rest flown.
        let kept: Vec<CellRecord> = saved.borrow()[..2].to_vec();
        let stored = |f: f64, s: f64| {
            Ok(kept
                .iter()
                .find(|r| r.from_deg == f && r.speed_mps == s)
                .cloned())
        };
        let before = fake.flown.get();
        let (again, _, resumed) =
            walk(show, &grid, 3, &cell_show, &fly, &stored, &drop_it, &|_| {}).unwrap();
        assert_eq!(resumed, 2);
        assert_eq!(
            fake.flown.get() - before,
            3 * 3,
            "speeds 2, 3 and 4: one batch of 3 each"
        );
        assert_eq!(
            serde_json::to_string(&full).unwrap(),
            serde_json::to_string(&again).unwrap()
        );
    }
}
