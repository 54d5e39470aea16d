//! The verdict over seeds: `show SHOW.toml --seeds N` plans once and flies N seeds of the
//! world (wind, turbulence, position error, faults) on the backend asked for (a
//! [`Fleet`]: one seed per core at a time on the CPU, one at a time on the GPU), and answers the
//! designer's question: how close do drones come (min, 1st percentile, median of each seed's
//! closest approach), how often below the minimum distance and how often do two collide
//! (centres within `drones.size_m` at a sample), the worst tracking error and the limits the
//! flights went over; and, for each position-error event (corrections lost), the closest
//! approach while it lasts and in the [`EVENT_AFTER_S`] after it (the fix's return jumps the
//! estimates back). Writes `verdict.json`, `verdict.md` and `verdict.png` (closest approach
//! over show time, every seed, the limit drawn).

use super::file::Show;
use super::plan::Plan;
use crate::error::{Error, Result};
use crate::io::write_atomic;
use crate::plot::{err, png, tidy};
use crate::sim::fleet::{Fleet, Lane};
use plotters::prelude::*;
use serde::Serialize;
use std::path::Path;

/// Seconds after a position-error event its window goes on: when the fix returns the
/// estimates jump back by the fallback's error, and the formation answers within seconds.
pub const EVENT_AFTER_S: f64 = 10.0;

/// The closest approach in one position-error event's window.
#[derive(Clone, Debug, Serialize)]
pub struct EventClosest {
    /// Closest approach from the event's start to [`EVENT_AFTER_S`] after its end, m.
    pub closest_m: f64,
    /// When, s.
    pub at_s: f64,
}

/// One position-error event over the seeds.
#[derive(Clone, Debug, Serialize)]
pub struct EventVerdict {
    /// What it is: fallback, window and drones, in words.
    pub event: String,
    /// Its window, s (start, end + EVENT_AFTER_S).
    pub window_s: (f64, f64),
    /// Smallest closest approach over seeds in the window, m.
    pub closest_min_m: f64,
    /// Median over seeds, m.
    pub closest_median_m: f64,
    /// Seeds below the minimum distance in the window.
    pub below_min: usize,
}

/// A limit a flight went over; written as `[what, worst, limit, seconds over]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Over {
    /// The item's name (`safety::item`).
    pub what: String,
    /// Its worst value.
    pub worst: f64,
    /// The limit.
    pub limit: f64,
    /// Seconds over it.
    pub over_s: f64,
}

impl Serialize for Over {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        (&self.what, self.worst, self.limit, self.over_s).serialize(s)
    }
}

/// One seed's flight.
#[derive(Clone, Debug, Serialize)]
pub struct SeedFlight {
    /// The seed.
    pub seed: u64,
    /// Closest approach of two drones over the flight, m (failed ones included).
    pub closest_m: f64,
    /// When, s.
    pub closest_at_s: f64,
    /// Whether two drones collided (centres within the drone's size; both then fell).
    pub collision: bool,
    /// How many collisions the flight had.
    pub collisions: usize,
    /// Worst tracking error, m.
    pub worst_error_m: f64,
    /// RMS tracking error at the end, m.
    pub rms_error_m: f64,
    /// Limits the flight went over.
    pub over: Vec<Over>,
    /// Whether the flight fails the verdict (see `safety::Item::fails`).
    pub fails: bool,
    /// Drone-periods in which the safety filter acted.
    pub filtered: u64,
    /// The closest approach in each position-error event's window.
    pub events: Vec<EventClosest>,
    /// Drones that left their bubble fence (the firmware's failsafe, `sim/failsafe.rs`).
    pub left_bubble: usize,
    /// Drones whose motors the hard fence cut.
    pub hard_fence_cut: usize,
    /// Drones that fell (motors off: collisions, failsafes, `[faults]`).
    pub fell: usize,
    /// Of which inside an audience area of the site.
    pub fell_in_audience: usize,
    /// Where each fallen drone lies, site coordinates (the show's frame without a site), m.
    pub impacts_m: Vec<[f64; 2]>,
    /// The least battery any drone landed with, % (None: no energy model).
    pub battery_left_pct: Option<f64>,
    /// Drones the reserve failsafe landed.
    pub reserve_landings: usize,
    /// The closest approach at every sample: (t s, m).
    #[serde(skip)]
    pub trace: Vec<(f64, f64)>,
}

/// The distribution over seeds.
#[derive(Clone, Debug, Serialize)]
pub struct Verdict {
    /// The show's name.
    pub show: String,
    /// The world in words.
    pub world: String,
    /// Seeds flown.
    pub seeds: usize,
    /// The backend that flew them (`cpu-serial`, `cpu`, `gpu`).
    pub backend: String,
    /// The GPU adapter, when the GPU flew them.
    pub adapter: Option<String>,
    /// The minimum distance, m.
    pub min_distance_m: f64,
    /// The drone's size (collision distance), m.
    pub size_m: f64,
    /// Closest approach: smallest over seeds, 1st percentile, median, m.
    pub closest_min_m: f64,
    /// 1st percentile (nearest rank), m.
    pub closest_p1_m: f64,
    /// Median, m.
    pub closest_median_m: f64,
    /// Seeds whose flight came below the minimum distance.
    pub below_min: usize,
    /// Seeds with a collision.
    pub collided: usize,
    /// Worst tracking error over seeds, m.
    pub worst_error_m: f64,
    /// Seeds that fail the verdict.
    pub failed: usize,
    /// Each position-error event over the seeds.
    pub events: Vec<EventVerdict>,
    /// The least battery any drone of any seed landed with, % (None: no energy model).
    pub battery_lowest_left_pct: Option<f64>,
    /// The reserve, %.
    pub reserve_pct: Option<f64>,
    /// Every seed.
    pub flights: Vec<SeedFlight>,
}

impl Verdict {
    /// The line a designer reads.
    pub fn line(&self) -> String {
        let battery = match (self.battery_lowest_left_pct, self.reserve_pct) {
            (Some(l), Some(r)) => {
                let landed: usize = self.flights.iter().map(|f| f.reserve_landings).sum();
                format!(
                    "; battery at landing: lowest {l:.1} % (reserve {r} %){}",
                    if landed > 0 {
                        format!(", {landed} drone(s) landed on the reserve")
                    } else {
                        String::new()
                    }
                )
            }
            _ => String::new(),
        };
        format!(
            "{}: {} of {} seeds below {:.2} m (closest: min {:.3}, 1st percentile {:.3}, median {:.3} m), {}; worst tracking error {:.2} m{battery}",
            self.world,
            self.below_min,
            self.seeds,
            self.min_distance_m,
            self.closest_min_m,
            self.closest_p1_m,
            self.closest_median_m,
            if self.collided == 0 {
                "no collision".to_string()
            } else {
                format!("a collision in {} of {} seeds", self.collided, self.seeds)
            },
            self.worst_error_m
        )
    }

    /// A Markdown table of the seeds.
    pub fn markdown(&self) -> String {
        let mut s = format!("# Verdict: {}\n\n{}\n\n", self.show, self.line());
        if !self.events.is_empty() {
            s += &format!("Position-error events (each window runs {EVENT_AFTER_S} s past the event: the fix's return jumps the estimates back):\n\n");
            s += "| event | window (s) | closest: min (m) | median (m) | seeds below the minimum |\n|---|---|---:|---:|---:|\n";
            for e in &self.events {
                s += &format!(
                    "| {} | {:.1}–{:.1} | {:.3} | {:.3} | {} of {} |\n",
                    e.event,
                    e.window_s.0,
                    e.window_s.1,
                    e.closest_min_m,
                    e.closest_median_m,
                    e.below_min,
                    self.seeds
                );
            }
            s += "\n";
        }
        s += "| seed | closest (m) | at (s) | collisions | worst error (m) | battery left (%) | over the limits |\n|---:|---:|---:|:-:|---:|---:|---|\n";
        for f in &self.flights {
            let over: Vec<String> = f
                .over
                .iter()
                // The worst value to the flight checks' resolution (1 mm/s, 1 mm/s²), as the
                // safety table prints it: at two decimals 2.003 read as "2.00 > 2.00".
                .map(|o| {
                    format!(
                        "{} {:.3} > {:.2} for {:.1} s",
                        o.what, o.worst, o.limit, o.over_s
                    )
                })
                .collect();
            s += &format!(
                "| {} | {:.3} | {:.1} | {} | {:.3} | {} | {} |\n",
                f.seed,
                f.closest_m,
                f.closest_at_s,
                if f.collision {
                    format!("{}", f.collisions)
                } else {
                    "no".into()
                },
                f.worst_error_m,
                f.battery_left_pct.map_or("—".into(), |l| format!("{l:.1}")),
                if over.is_empty() {
                    "none".into()
                } else {
                    over.join("; ")
                }
            );
        }
        s
    }
}

/// Nearest-rank percentile `p` (0–100) of sorted `v`.
fn percentile(v: &[f64], p: f64) -> f64 {
    let k = ((p / 100.0 * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[k - 1]
}

#[cfg(test)]
impl SeedFlight {
    /// A flight of `seed` whose closest approach is `closest_m` and nothing else happened.
    pub(crate) fn quiet(seed: u64, closest_m: f64) -> SeedFlight {
        SeedFlight {
            seed,
            closest_m,
            closest_at_s: 0.0,
            collision: false,
            collisions: 0,
            worst_error_m: 0.0,
            rms_error_m: 0.0,
            over: Vec::new(),
            fails: false,
            filtered: 0,
            events: Vec::new(),
            left_bubble: 0,
            hard_fence_cut: 0,
            fell: 0,
            fell_in_audience: 0,
            impacts_m: Vec::new(),
            battery_left_pct: None,
            reserve_landings: 0,
            trace: Vec::new(),
        }
    }
}

/// Seed `seed` of `show` (planned as `plan`): the show with that seed and its flight.
fn seed_scenario(show: &Show, plan: &Plan, seed: u64) -> Result<(Show, crate::sim::Scenario)> {
    let mut sh = show.clone();
    sh.sim.seed = seed;
    let sc = super::fly::scenario(&sh, plan)?;
    Ok((sh, sc))
}

/// Flies seed `seed` of `show` (planned as `plan`) in `lane` of `fleet`; also returns the
/// backend's name and adapter.
fn fly_seed(
    show: &Show,
    plan: &Plan,
    seed: u64,
    fleet: &Fleet,
    lane: Lane,
) -> Result<(SeedFlight, String, Option<String>)> {
    let (sh, sc) = seed_scenario(show, plan, seed)?;
    let mut be = fleet.backend(&sc, lane)?;
    fly_seed_on(&sh, &sc, be.as_mut())
}

/// Flies `sh` (one seed of a show, its flight `sc`) on `be`; also returns the backend's
/// name and adapter.
fn fly_seed_on(
    sh: &Show,
    sc: &crate::sim::Scenario,
    be: &mut dyn crate::sim::Backend,
) -> Result<(SeedFlight, String, Option<String>)> {
    let seed = sh.sim.seed;
    let mut trace = Vec::new();
    let flight = super::pipeline::fly_monitored(sh, sc, be, false, None, &mut |s| {
        if let Some((d, _, _)) = s.closest {
            trace.push((s.t, d));
        }
    })?;
    let (out, rep, impacts) = (flight.output, flight.report, flight.impacts);
    let dist = rep
        .item(super::safety::item::MIN_DISTANCE)
        .ok_or_else(|| Error::Backend("the flight's report has no distance item".into()))?;
    let events = event_windows(&sc.world)
        .into_iter()
        .map(|(_, t0, t1)| {
            let c = trace.iter().filter(|(t, _)| (t0..=t1).contains(t)).fold(
                (f64::INFINITY, t0),
                |a, &(t, d)| if d < a.0 { (d, t) } else { a },
            );
            EventClosest {
                closest_m: c.0,
                at_s: c.1,
            }
        })
        .collect();
    let m = &out.metrics;
    let fs = m.failsafe.clone().unwrap_or_default();
    let flight = SeedFlight {
        left_bubble: fs.left_bubble,
        hard_fence_cut: fs.events.iter().filter(|e| e.what == "hard_fence").count(),
        fell: impacts.len(),
        impacts_m: impacts.iter().map(|i| i.site_m).collect(),
        fell_in_audience: impacts.iter().filter(|i| i.in_audience()).count(),
        battery_left_pct: m.battery.as_ref().map(|b| b.lowest_left_pct),
        reserve_landings: m.battery.as_ref().map_or(0, |b| b.reserve_landings.len()),
        seed,
        closest_m: dist.worst,
        closest_at_s: dist.time_s,
        collision: !m.collisions.is_empty(),
        collisions: m.collisions.len(),
        worst_error_m: m.worst_error_m,
        rms_error_m: m.final_rms_error_m,
        over: super::safety::item::MOTION
            .iter()
            .filter_map(|&name| rep.item(name))
            .filter(|i| !i.ok)
            .map(|i| Over {
                what: i.name.clone(),
                worst: i.worst,
                limit: i.limit,
                over_s: i.over_s.unwrap_or(0.0),
            })
            .collect(),
        fails: !rep.passes(),
        filtered: m.filter_periods,
        events,
        trace,
    };
    Ok((flight, m.backend.clone(), m.adapter.clone()))
}

/// Each position-error event of `world` in words, and its window (s).
fn event_windows(world: &crate::world::World) -> Vec<(String, f64, f64)> {
    world
        .position
        .iter()
        .flat_map(|pe| &pe.events)
        .map(|e| {
            let end = e.start_s + e.duration_s;
            (
                format!(
                    "{} from {} s for {} s, drones: {}",
                    e.fallback.kind, e.start_s, e.duration_s, e.drones
                ),
                e.start_s,
                end + EVENT_AFTER_S,
            )
        })
        .collect()
}

/// A seed's flight, the backend's name and its adapter (or why it failed).
type SeedResult = Result<(SeedFlight, String, Option<String>)>;

/// Where and how seeds fly: `threads` CPU threads, the backend (`cpu`, `cpu-serial`, `gpu`,
/// `auto`), and on the GPU `worlds` seeds as one swarm (0: as many as fit,
/// [`worlds_per_swarm`]; 1: one flight after another).
#[derive(Clone, Copy, Debug)]
pub struct FlyOn<'a> {
    /// CPU threads.
    pub threads: usize,
    /// The backend.
    pub backend: &'a str,
    /// GPU worlds per swarm (0: as many as fit).
    pub worlds: usize,
}

/// Most worlds flown as one GPU swarm (a thread each on the host).
pub const MAX_WORLDS: usize = 32;

/// Most drones of all the worlds of one GPU swarm together.
pub const MAX_WORLD_DRONES: usize = 100_000;

/// The worlds per GPU swarm for `seeds` seeds of `drones` drones, `asked` (0: as many as
/// fit, [`MAX_WORLDS`] and [`MAX_WORLD_DRONES`]).
pub fn worlds_per_swarm(asked: usize, seeds: usize, drones: usize) -> usize {
    let fit = (MAX_WORLD_DRONES / drones.max(1)).clamp(1, MAX_WORLDS);
    match asked {
        0 => fit,
        k => k,
    }
    .min(seeds)
    .max(1)
}

/// Flies `seeds` of `show` (planned as `plan`) as `on` says: on the CPU `on.threads` at a
/// time, on the GPU `on.worlds` seeds as one swarm; also returns the backend's name and
/// adapter.
pub fn fly_list(
    show: &Show,
    plan: &Plan,
    seeds: &[u64],
    on: FlyOn,
    log: &(dyn Fn(&str) + Sync),
) -> Result<(Vec<SeedFlight>, String, Option<String>)> {
    let fleet = Fleet::new(on.threads).for_cpu_runs(seeds.len());
    let k = worlds_per_swarm(on.worlds, seeds.len(), show.drones);
    // `auto` weighs the swarm the GPU would fly: k seeds' drones at once.
    let lane = fleet.lane(on.backend, k * show.drones, crate::control::Law::Ph);
    let said = |r: &SeedResult| {
        if let Ok((f, name, _)) = r {
            log(&format!(
                "seed {} on {name}: closest {:.3} m at t = {:.1} s, worst error {:.3} m",
                f.seed, f.closest_m, f.closest_at_s, f.worst_error_m
            ));
        }
    };
    let runs = if lane == Lane::Gpu && k > 1 {
        let mut runs = Vec::with_capacity(seeds.len());
        for group in seeds.chunks(k) {
            runs.extend(fly_worlds(show, plan, group, &fleet, &said)?);
        }
        runs
    } else {
        let lanes = vec![lane; seeds.len()];
        fleet.run(&lanes, &|k, lane| {
            let r = fly_seed(show, plan, seeds[k], &fleet, lane);
            said(&r);
            r
        })
    };
    let mut flights = Vec::with_capacity(seeds.len());
    let (mut name, mut adapter) = (String::new(), None);
    for r in runs {
        let (f, b, a) = r?;
        (name, adapter) = (b, a);
        flights.push(f);
    }
    Ok((flights, name, adapter))
}

/// Flies `seeds` of `show` as one GPU swarm (`sim/gpu/worlds.rs`), each world's run loop
/// on a thread of its own; `said` gets each result as it ends.
fn fly_worlds(
    show: &Show,
    plan: &Plan,
    seeds: &[u64],
    fleet: &Fleet,
    said: &(dyn Fn(&SeedResult) + Sync),
) -> Result<Vec<SeedResult>> {
    let flights = seeds
        .iter()
        .map(|&seed| seed_scenario(show, plan, seed))
        .collect::<Result<Vec<_>>>()?;
    let scenarios: Vec<crate::sim::Scenario> = flights.iter().map(|f| f.1.clone()).collect();
    let views = crate::sim::gpu_worlds_on(&scenarios, fleet.gpu()?)?;
    Ok(std::thread::scope(|s| {
        let runs: Vec<_> = views
            .into_iter()
            .zip(&flights)
            .map(|(mut be, (sh, sc))| {
                s.spawn(move || {
                    let r = fly_seed_on(sh, sc, be.as_mut());
                    // The world leaves the swarm before its result is told.
                    drop(be);
                    said(&r);
                    r
                })
            })
            .collect();
        runs.into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(Error::Backend("a world's flight panicked".into())))
            })
            .collect()
    }))
}

/// Flies seeds `first..first + n` of `show` as `on` says (see [`fly_list`]). `log` gets a
/// line a seed.
pub fn fly_seeds(
    show: &Show,
    plan: &Plan,
    first: u64,
    n: usize,
    on: FlyOn,
    log: &(dyn Fn(&str) + Sync),
) -> Result<Verdict> {
    if n == 0 {
        return Err(Error::invalid(
            "--seeds",
            None,
            "--seeds",
            "= 0: fly at least one seed (for one flight, leave --seeds out)",
        ));
    }
    let seeds: Vec<u64> = (0..n as u64).map(|k| first + k).collect();
    let (flights, name, adapter) = fly_list(show, plan, &seeds, on, log)?;
    let mut closest: Vec<f64> = flights.iter().map(|f| f.closest_m).collect();
    closest.sort_by(f64::total_cmp);
    let sc = super::fly::scenario(show, plan)?;
    let min_d = show.limits.min_distance_m;
    let events = event_windows(&sc.world)
        .into_iter()
        .enumerate()
        .map(|(k, (event, t0, t1))| {
            let mut c: Vec<f64> = flights.iter().map(|f| f.events[k].closest_m).collect();
            c.sort_by(f64::total_cmp);
            EventVerdict {
                event,
                window_s: (t0, t1),
                closest_min_m: c[0],
                closest_median_m: percentile(&c, 50.0),
                below_min: c
                    .iter()
                    .filter(|&&d| d + super::safety::FLIGHT_RESOLUTION < min_d)
                    .count(),
            }
        })
        .collect();
    Ok(Verdict {
        show: show.name.clone(),
        world: sc.world.summary(),
        seeds: n,
        backend: name,
        adapter,
        min_distance_m: show.limits.min_distance_m,
        size_m: show.drone.envelope.size_m,
        closest_min_m: closest[0],
        closest_p1_m: percentile(&closest, 1.0),
        closest_median_m: percentile(&closest, 50.0),
        below_min: flights
            .iter()
            .filter(|f| f.closest_m + super::safety::FLIGHT_RESOLUTION < show.limits.min_distance_m)
            .count(),
        collided: flights.iter().filter(|f| f.collision).count(),
        worst_error_m: flights.iter().map(|f| f.worst_error_m).fold(0.0, f64::max),
        failed: flights.iter().filter(|f| f.fails).count(),
        events,
        battery_lowest_left_pct: flights
            .iter()
            .filter_map(|f| f.battery_left_pct)
            .min_by(f64::total_cmp),
        reserve_pct: sc.power().map(|p| p.train.reserve_pct),
        flights,
    })
}

/// Writes `verdict.json`, `verdict.md` and `verdict.png` into `dir`.
pub fn write(v: &Verdict, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    write_atomic(
        &dir.join("verdict.json"),
        format!("{:#}\n", serde_json::to_value(v)?).as_bytes(),
    )?;
    write_atomic(&dir.join("verdict.md"), v.markdown().as_bytes())?;
    plot(v, &dir.join("verdict.png"))
}

/// Closest approach over show time, one line a seed, the minimum distance and the drone's
/// size drawn.
fn plot(v: &Verdict, path: &Path) -> Result<()> {
    let t_end = v
        .flights
        .iter()
        .filter_map(|f| f.trace.last().map(|x| x.0))
        .fold(1.0, f64::max);
    let hi = v
        .flights
        .iter()
        .flat_map(|f| f.trace.iter().map(|x| x.1))
        .fold(v.min_distance_m * 2.0, f64::max)
        .min(v.min_distance_m * 4.0);
    png(path, 1200, 520, |root| {
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "{}: closest approach, {} seeds — {}",
                    v.show, v.seeds, v.world
                ),
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_end, 0.0..hi)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("show time (s)")
            .y_desc("closest pair (m)")
            .x_label_formatter(&|x| tidy(*x))
            .y_label_formatter(&|y| tidy(*y))
            .draw()
            .map_err(err)?;
        for (k, f) in v.flights.iter().enumerate() {
            let c = Palette99::pick(k).mix(0.7);
            chart
                .draw_series(LineSeries::new(
                    f.trace.iter().map(|&(t, d)| (t, d.min(hi))),
                    c.stroke_width(1),
                ))
                .map_err(err)?;
        }
        for (y, c, label) in [
            (v.min_distance_m, RED, "minimum distance"),
            (v.size_m, BLACK, "collision (drone size)"),
        ] {
            chart
                .draw_series(LineSeries::new([(0.0, y), (t_end, y)], c.stroke_width(2)))
                .map_err(err)?
                .label(format!("{label} {y:.2} m"))
                .legend(move |(x, yy)| PathElement::new(vec![(x, yy), (x + 20, yy)], c));
        }
        crate::plot::legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A seed just over a limit reads as over it: the worst value to a thousandth (the
    /// flight checks' resolution), not rounded back onto the limit.
    #[test]
    fn a_value_just_over_its_limit_is_printed_over_it() {
        let flight = SeedFlight {
            closest_at_s: 98.0,
            worst_error_m: 0.49,
            rms_error_m: 0.1,
            over: vec![Over {
                what: "descent rate (m/s)".into(),
                worst: 2.003,
                limit: 2.0,
                over_s: 0.1,
            }],
            ..SeedFlight::quiet(2, 3.001)
        };
        let v = Verdict {
            show: "comet".into(),
            world: "calm".into(),
            seeds: 1,
            backend: "cpu".into(),
            adapter: None,
            min_distance_m: 3.0,
            size_m: 0.38,
            closest_min_m: 3.001,
            closest_p1_m: 3.001,
            closest_median_m: 3.001,
            below_min: 0,
            collided: 0,
            worst_error_m: 0.49,
            failed: 0,
            events: Vec::new(),
            battery_lowest_left_pct: None,
            reserve_pct: None,
            flights: vec![flight],
        };
        let md = v.markdown();
        assert!(
            md.contains("descent rate (m/s) 2.003 > 2.00 for 0.1 s"),
            "{md}"
        );
    }
}
