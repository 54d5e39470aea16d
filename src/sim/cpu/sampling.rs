//! The CPU backend's sample, reduced on its thread team: positions and, over the drones still
//! flying, the extremes, chunk by chunk (partials combined in chunk order, so the parallel
//! sample equals the serial one); the largest move since the previous sample; and the
//! closest pair, kept from sample to sample (`spatial/kept.rs`) or searched afresh. Every
//! reduction is exact or order-independent (min/max, the least pair), so the answer does not
//! depend on how the team splits the work.

use super::{team, CpuBackend, CHUNK};
use crate::error::Result;
use crate::model::Vehicle;
use crate::sim::sample::{Extremes, Sample};
use crate::spatial::closest::{least, Pair};
use crate::spatial::kept::ListSearch;
use crate::spatial::ClosestSearch;
use crate::world::faults::failed;
use glam::DVec3;

/// Listed pairs below which one thread measures them all (waking the team costs more).
const SERIAL_PAIRS: usize = 1 << 15;

/// What one chunk of the extremes pass gives.
#[derive(Clone, Copy, Default)]
struct ChunkSample {
    extremes: Extremes,
    /// The largest squared move since the previous sample, m².
    moved2: f64,
}

/// Runs `f(t)` on every thread `t` of `pool` and returns the results in thread order.
fn each_thread<T: Send + Clone>(
    pool: &team::Pool,
    start: T,
    f: impl Fn(usize) -> T + Sync,
) -> Vec<T> {
    let threads = pool.threads();
    let mut out = vec![start; threads];
    let shared = team::Shared::new(&mut out);
    let work = |t: usize| {
        let r = f(t);
        // SAFETY: thread t alone writes element t.
        unsafe { shared.part(t..t + 1)[0] = r };
    };
    pool.scope(&work, || work(0));
    out
}

impl<V: Vehicle> CpuBackend<V> {
    /// The sample of the current state (speeds and accelerations with `kinematics`).
    pub(super) fn sample_now(&mut self, kinematics: bool) -> Result<Sample> {
        let n = self.states.len();
        let chunks = n.div_ceil(CHUNK);
        self.pool();
        let pool = self.pool.as_ref().expect("started above");
        let threads = pool.threads();
        // This sample's positions go where the previous one's were: those become the
        // previous sample's.
        std::mem::swap(&mut self.pos, &mut self.prev_pos);
        let had_prev = self.prev_pos.len() == n;
        self.pos.resize(n, DVec3::ZERO);
        let mut parts_v = vec![ChunkSample::default(); chunks];
        let (sw, states, dw) = (&self.swarm, &self.states, &self.dw);
        let prev = had_prev.then_some(&self.prev_pos[..]);
        let step = self.step.min(u32::MAX as u64) as u32;
        let pos = team::Shared::new(&mut self.pos);
        let parts = team::Shared::new(&mut parts_v);
        let extremes = |t: usize| {
            for c in chunks * t / threads..chunks * (t + 1) / threads {
                let (a, b) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
                // SAFETY: thread t alone writes its chunks' positions and partials.
                let (p, part) = unsafe { (pos.part(a..b), &mut parts.part(c..c + 1)[0]) };
                for (k, s) in states[a..b].iter().enumerate() {
                    let i = a + k;
                    p[k] = sw.vehicle.body(s);
                    if let Some(prev) = prev {
                        part.moved2 = part.moved2.max(p[k].distance_squared(prev[i]));
                    }
                    if failed(sw.world.faults.word(i), step).is_none() {
                        let kin = kinematics.then(|| {
                            let pre = sw.vehicle.prepare(s);
                            let w = dw[i].wind;
                            let v = sw.vehicle.velocity(s, &pre, w);
                            (v, sw.vehicle.acceleration(s, &pre, w))
                        });
                        part.extremes.add(i, p[k], kin);
                    }
                }
            }
        };
        pool.scope(&extremes, || extremes(0));
        let whole = parts_v
            .iter()
            .fold(ChunkSample::default(), |a, b| ChunkSample {
                extremes: a.extremes.then(&b.extremes),
                moved2: a.moved2.max(b.moved2),
            });
        let closest = self.closest_now();
        self.last_pair = closest.map(|(_, i, j)| [i, j]);
        Ok(Sample {
            t: self.time(),
            closest,
            extremes: whole.extremes,
            // Rounding: the move is measured in f64 from positions of this size.
            moved: Some(if had_prev {
                whole.moved2.sqrt() * (1.0 + 1e-12) + 1e-9
            } else {
                f64::INFINITY
            }),
            dmpc: self.dmpc.as_ref().map(|d| d.stats()),
        })
    }

    /// The closest pair of this sample's positions: the kept list's least pair when it
    /// holds, else a search that lists pairs again (when the excess per sample would let a
    /// list hold) or a plain one.
    fn closest_now(&mut self) -> Option<Pair> {
        let pool = self.pool.as_ref().expect("started by the sample");
        let (pts, list) = (&self.pos[..], &mut self.kept);
        let m = list.pairs();
        let best = if m < SERIAL_PAIRS {
            list.least_in(pts, 0..m)
        } else {
            let t = pool.threads();
            let shared = &*list;
            each_thread(pool, None, |k| {
                shared.least_in(pts, m * k / t..m * (k + 1) / t)
            })
            .into_iter()
            .flatten()
            .reduce(least)
        };
        let excess = list.excess(pts);
        if list.holds(best, excess) {
            return best;
        }
        let near = self.last_pair.map_or(0.0, |[i, j]| pts[i].distance(pts[j]));
        if list.worth_listing(excess, near) {
            let search = ListSearch::new(pts, self.last_pair)?;
            let (cells, t) = (search.cells(), pool.threads());
            let found = each_thread(pool, (search.bound(), Vec::new()), |k| {
                let mut pairs = Vec::new();
                let best = search.part(cells * k / t..cells * (k + 1) / t, &mut pairs);
                (best, pairs)
            });
            let bound = search.bound();
            let reach = search.reach;
            let mut pairs = Vec::with_capacity(found.iter().map(|f| f.1.len()).sum());
            let mut best = bound;
            for (b, p) in found {
                best = least(best, b);
                pairs.extend(p);
            }
            list.set(pts, pairs, reach, best.0);
            Some(best)
        } else {
            let search = ClosestSearch::new(pts, self.last_pair)?;
            let (cells, t) = (search.cells(), pool.threads());
            let best = each_thread(pool, search.bound(), |k| {
                search.part(cells * k / t..cells * (k + 1) / t)
            })
            .into_iter()
            .fold(search.bound(), least);
            list.set(pts, Vec::new(), 0.0, best.0);
            Some(best)
        }
    }

    /// The previous sample's positions, m (None before the second sample).
    pub(super) fn prev_sample_positions(&self) -> Option<Vec<DVec3>> {
        (self.prev_pos.len() == self.states.len()).then(|| self.prev_pos.clone())
    }
}
