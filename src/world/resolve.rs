//! The checked world sections ([`WorldSections`]) made the flight's [`World`]: the checks
//! that need the flight (its duration, drone count, control period and seed), each naming
//! its key's place found at the parse.

use super::config::WorldSections;
use super::config::{EventDrones, EventSection, FaultsSection, PositionErrorSection, WindSection};
use super::faults::Faults;
use super::position::PositionEvent;
use super::wind::{Intensity, Turbulence};
use super::World;
use crate::error::Result;

/// What the world needs to know of the run.
pub struct RunFacts {
    /// Drones.
    pub n: usize,
    /// Duration, s.
    pub duration: f64,
    /// Control period, s.
    pub dt: f64,
    /// Seed.
    pub seed: u64,
    /// Mean altitude of the formation at t = 0, m above the ground (default altitude of the
    /// turbulence).
    pub altitude_m: f64,
}

impl WorldSections {
    /// The world of a run with `run`'s facts.
    pub fn resolve(&self, run: &RunFacts) -> Result<World> {
        let seed = super::hash::seed32(run.seed);
        let mut w = World::calm(seed);
        if let Some(ws) = &self.wind {
            wind(&mut w, ws, run)?;
        }
        if let Some(ps) = &self.position_error {
            let pe = position_error(ps, run, seed)?;
            if pe.sigma_m > 0.0
                || pe.common_sigma_m > 0.0
                || pe.offset_m != glam::DVec3::ZERO
                || !pe.events.is_empty()
            {
                w.position = Some(pe);
            }
        }
        if let Some(fs) = &self.faults {
            w.faults = faults(fs, run, seed)?;
        }
        Ok(w)
    }
}

/// The mean, its profile, the turbulence (its frozen field moves with the mean wind at its
/// reference altitude) and the gusts, each inside the run.
fn wind(w: &mut World, ws: &WindSection, run: &RunFacts) -> Result<()> {
    w.mean = ws.mean_mps;
    w.profile = ws.profile;
    let alt = ws.altitude_m.unwrap_or(run.altitude_m.max(3.0));
    if ws.turbulence != Intensity::None {
        let advect = w.mean_at(alt);
        w.turbulence = Some(Turbulence::new(ws.turbulence, alt, advect, run.seed));
    }
    for (g, at) in &ws.gusts {
        if g.start_s + g.duration_s > run.duration {
            return Err(at.fail(format!(
                "= {}: the gust ends at {} s, after the run ({} s); it must lie inside the run",
                g.start_s,
                g.start_s + g.duration_s,
                run.duration
            )));
        }
        w.gusts.push(*g);
    }
    Ok(())
}

/// The position error with its events and each drone's member bits.
fn position_error(
    ps: &PositionErrorSection,
    run: &RunFacts,
    seed: u32,
) -> Result<super::position::PositionError> {
    let mut pe = ps.error.clone();
    if ps.events.is_empty() {
        return Ok(pe);
    }
    let mut members = vec![0u32; run.n];
    for (e, ev) in ps.events.iter().enumerate() {
        pe.events.push(event(ev, e, &mut members, run, seed)?);
    }
    pe.members = members;
    Ok(pe)
}

/// Event `e`, its members' bit `e` set in `members`.
fn event(
    ev: &EventSection,
    e: usize,
    members: &mut [u32],
    run: &RunFacts,
    seed: u32,
) -> Result<PositionEvent> {
    if ev.start_s >= run.duration {
        return Err(ev.start_at.fail(format!(
            "= {}: the event starts after the end of the show ({:.1} s)",
            ev.start_s, run.duration
        )));
    }
    let bit = 1u32 << e;
    let drones = match &ev.drones {
        EventDrones::Fraction(frac) => {
            // round(fraction n) drones drawn from the seed (a partial Fisher-Yates shuffle).
            let k = ((frac * run.n as f64).round() as usize).clamp(1, run.n);
            let mut order: Vec<usize> = (0..run.n).collect();
            let mut rng = crate::rng::SplitMix64::new(seed as u64 ^ (0x6576_656e_7400 + e as u64));
            for j in 0..k {
                let pick = j + (rng.next_u64() % (run.n - j) as u64) as usize;
                order.swap(j, pick);
                members[order[j]] |= bit;
            }
            format!("{k} of {} ({:.0} %)", run.n, 100.0 * frac)
        }
        EventDrones::Ids(ids, at) => {
            for &id in ids {
                if id < 0 || id as usize >= run.n {
                    return Err(at.fail(format!(
                        "= {id}: no such drone; ids run from 0 to {}",
                        run.n.saturating_sub(1)
                    )));
                }
                members[id as usize] |= bit;
            }
            format!("{} listed", ids.len())
        }
        EventDrones::All => {
            members.iter_mut().for_each(|m| *m |= bit);
            "all".to_string()
        }
    };
    Ok(PositionEvent {
        start_s: ev.start_s,
        duration_s: ev.duration_s,
        fallback: Box::new(ev.fallback.clone()),
        drones,
    })
}

/// The failure table and the link drops.
fn faults(fs: &FaultsSection, run: &RunFacts, seed: u32) -> Result<Faults> {
    let mut explicit = Vec::new();
    for d in &fs.drones {
        if d.id < 0 || d.id as usize >= run.n {
            return Err(d.id_at.fail(format!(
                "= {}: no such drone; ids run from 0 to {}",
                d.id,
                run.n.saturating_sub(1)
            )));
        }
        if d.at_s >= run.duration {
            return Err(d.at_at.fail(format!(
                "= {}: after the end of the run ({} s)",
                d.at_s, run.duration
            )));
        }
        explicit.push((d.id as usize, d.at_s, d.mode));
    }
    Faults::schedule(
        run.n,
        &explicit,
        fs.failure_rate_per_hour,
        fs.random_mode,
        run.duration,
        run.dt,
        seed,
        (fs.link_drop, fs.link_burst_s),
    )
    .map_err(|m| fs.link_at.fail(m))
}
