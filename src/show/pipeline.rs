//! One show pipeline for every caller: `validate`, `show`, `show --seeds`, `envelope`, the
//! sweep's show runs and Python's `sl.validate`, `sl.show` and `sl.envelope`. Open the source
//! (a show file, a Skybrush import or a text) with the world flags, plan it, check the plan
//! (the limits, the world, the site) and build its flight; then fly it once under the flight
//! monitor ([`Checked::fly`]), over seeds ([`Checked::verdict`]) or over a grid of winds
//! (`envelope::run`).

use super::file::Show;
use super::open::{Source, WorldFlags};
use super::phases::Phases;
use super::plan::Plan;
use super::safety::{FlightMonitor, Report};
use super::site_fit::Impact;
use super::verdict::Verdict;
use crate::error::Result;
use crate::sim::{Backend, FrameSink, RunOptions, RunOutput, Sample, Scenario};
use std::time::Instant;

/// A show opened, planned and checked: what every command starts from.
pub struct Checked {
    /// Where it came from (the envelope opens it again in each wind).
    pub source: Source,
    /// The world flags it was opened with.
    pub flags: WorldFlags,
    /// The show, with the flags applied.
    pub show: Show,
    /// Its plan.
    pub plan: Plan,
    /// The plan's safety report: the limits, the world's checks and the site's.
    pub report: Report,
    /// What to do about each world or site check that fails (printed as warnings).
    pub advice: Vec<String>,
    /// The flight of the show's own seed (graph, world, drones).
    pub scenario: Scenario,
    /// Where the time went so far (planning, the plan check; set-up holds building the
    /// flight).
    pub phases: Phases,
}

/// Opens `source` with `flags`, plans it, checks the plan and builds its flight (the world
/// sections depend on the plan's duration, so they are checked here too).
pub fn check(source: Source, flags: &WorldFlags) -> Result<Checked> {
    let show = source.open(flags)?;
    let plan = super::plan::plan(&show)?;
    let t0 = Instant::now();
    let mut report = super::safety::check_plan(&plan, &show.limits);
    let advice = super::world_checks(&show, &plan, &mut report);
    let mut phases = Phases::of_plan(&plan, t0.elapsed().as_secs_f64());
    let t0 = Instant::now();
    let scenario = super::fly::scenario(&show, &plan)?;
    phases.setup_s = Some(t0.elapsed().as_secs_f64());
    Ok(Checked {
        source,
        flags: flags.clone(),
        show,
        plan,
        report,
        advice,
        scenario,
        phases,
    })
}

/// [`check`] of the show at `path` (a show file, a `.skyc`, a CSV zip or folder).
pub fn check_path(path: &std::path::Path, flags: &WorldFlags) -> Result<Checked> {
    check(Source::read(path)?, flags)
}

/// One monitored flight.
pub struct Flight {
    /// Metrics, telemetry and step records.
    pub output: RunOutput,
    /// The flight's safety report (the monitor's limits and collisions).
    pub report: Report,
    /// Where the drones that fell came down, against the site's audience areas.
    pub impacts: Vec<Impact>,
}

/// Flies `sc` (the flight of `show`) on `be` under the flight monitor: `frames` gets the
/// frames (the CLI's recorder, Python's Ctrl-C tap), `also` every sample after the monitor.
pub fn fly_monitored(
    show: &Show,
    sc: &Scenario,
    be: &mut dyn Backend,
    progress: bool,
    frames: Option<&mut dyn FrameSink>,
    also: &mut dyn FnMut(&Sample),
) -> Result<Flight> {
    let mut monitor = FlightMonitor::with_drone(show.limits, &show.drone);
    let opts = RunOptions {
        duration: None,
        progress,
        kinematics: true,
        sample_every: None,
    };
    let output = crate::sim::run::run_recorded(sc, be, &opts, frames, &mut |s| {
        monitor.sample(s);
        also(s);
    })?;
    let mut report = monitor.report(&output.metrics.collisions);
    if let Some(b) = &output.metrics.battery {
        report.items.push(super::safety::battery_item(b));
    }
    let impacts = super::site_fit::impacts(show.site.as_ref(), &output.metrics);
    Ok(Flight {
        output,
        report,
        impacts,
    })
}

impl Checked {
    /// Flies the show's own seed once on `be` (see [`fly_monitored`]).
    pub fn fly(
        &self,
        be: &mut dyn Backend,
        progress: bool,
        frames: Option<&mut dyn FrameSink>,
    ) -> Result<Flight> {
        fly_monitored(
            &self.show,
            &self.scenario,
            be,
            progress,
            frames,
            &mut |_| {},
        )
    }

    /// The verdict over `n` seeds from the show's own (`show --seeds N`) on `backend`, on
    /// the CPU `threads` at a time, on the GPU `worlds` as one swarm (0: as many as fit);
    /// `log` gets a line a seed.
    pub fn verdict(
        &self,
        n: usize,
        threads: usize,
        backend: &str,
        worlds: usize,
        log: &(dyn Fn(&str) + Sync),
    ) -> Result<Verdict> {
        let on = super::verdict::FlyOn {
            threads,
            backend,
            worlds,
        };
        super::verdict::fly_seeds(&self.show, &self.plan, self.show.sim.seed, n, on, log)
    }

    /// Whether the plan and every flight report given pass (`Error::Safety` when not).
    pub fn verdict_of(&self, flight: Option<&Flight>) -> Result<()> {
        match flight {
            Some(f) => super::safety::verdict(&[&self.report, &f.report]),
            None => super::safety::verdict(&[&self.report]),
        }
    }
}
