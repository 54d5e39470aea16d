//! Drone failures (at given times, or at random at a rate per drone-hour) and link drops
//! (independent per edge and period, or Gilbert-Elliott bursts), DESIGN §9.
//!
//! A failure is a table `fault[i]`: `NO_FAULT`, or the step at which drone i fails in the
//! low 30 bits and its mode in the top two. Both backends read the same table, so the same
//! drones fail at the same steps. A link's state is decided by comparing a counter hash of
//! (seed, the pair, step) with u32 thresholds: bit-identical on the CPU and the GPU, and the
//! same from both ends of the edge.

use super::hash::{hash4, threshold, uniform01, SALT_LINK, STREAM_FAIL};

/// No failure.
pub const NO_FAULT: u32 = u32::MAX;
/// Mask of the step in a fault word.
pub const STEP_MASK: u32 = (1 << 30) - 1;

/// What a failed drone does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultMode {
    /// Stops following the formation and holds a zero velocity command.
    Hover,
    /// Descends at the descent limit to the ground (z = 0) and stays.
    Land,
    /// Motors off: falls ballistically with drag to the ground.
    Fall,
}

impl FaultMode {
    /// Parses `hover | land | fall`.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "hover" => Self::Hover,
            "land" => Self::Land,
            "fall" => Self::Fall,
            _ => return None,
        })
    }

    /// Name in outputs.
    pub fn name(self) -> &'static str {
        match self {
            Self::Hover => "hover",
            Self::Land => "land",
            Self::Fall => "fall",
        }
    }

    /// Code in the fault word (0, 1, 2).
    pub fn code(self) -> u32 {
        self as u32
    }

    /// From its code.
    pub fn from_code(c: u32) -> Self {
        match c {
            0 => Self::Hover,
            1 => Self::Land,
            _ => Self::Fall,
        }
    }
}

/// The fault word of a failure at `step` in `mode`.
pub fn fault_word(step: u64, mode: FaultMode) -> u32 {
    (step.min(STEP_MASK as u64 - 1) as u32) | (mode.code() << 30)
}

/// Whether the drone with fault word `f` has failed at `step`, and in which mode.
#[inline(always)]
pub fn failed(f: u32, step: u32) -> Option<FaultMode> {
    (f != NO_FAULT && step >= (f & STEP_MASK)).then(|| FaultMode::from_code(f >> 30))
}

/// Link drops as the thresholds of their draws.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Links {
    /// Whether links drop at all.
    pub on: bool,
    /// Whether drops come in bursts (Gilbert-Elliott).
    pub bursty: bool,
    /// P(down) of an independent draw (also the first period of a bursty link).
    pub p: u32,
    /// P(good -> bad) per period (bursty).
    pub gb: u32,
    /// P(bad -> good) per period (bursty).
    pub bg: u32,
}

impl Links {
    /// Loss `p` per edge and period; bursts of mean length `burst_s` (0: independent) at
    /// period `dt`: P(bad -> good) = dt / burst_s, P(good -> bad) = p P(bg) / (1 - p), so
    /// the long-run fraction of lost periods is p. `Err` when that needs P(gb) > 1.
    pub fn new(p: f64, burst_s: f64, dt: f64) -> Result<Self, String> {
        if p <= 0.0 {
            return Ok(Self::default());
        }
        if burst_s <= 0.0 {
            return Ok(Self {
                on: true,
                bursty: false,
                p: threshold(p),
                ..Default::default()
            });
        }
        let bg = (dt / burst_s).min(1.0);
        let gb = p * bg / (1.0 - p).max(1e-12);
        if gb > 1.0 {
            return Err(format!(
                "link_drop = {p} with bursts of {burst_s} s needs a good-to-bad probability of {gb:.3} per period (> 1); use longer bursts or a smaller link_drop"
            ));
        }
        Ok(Self {
            on: true,
            bursty: true,
            p: threshold(p),
            gb: threshold(gb),
            bg: threshold(bg),
        })
    }

    /// Whether the link between `i` and `j` is down at `step`, given whether it was down at
    /// the step before (ignored for independent drops and at step 0).
    #[inline(always)]
    pub fn down(&self, seed: u32, i: u32, j: u32, step: u32, was_down: bool) -> bool {
        if !self.on {
            return false;
        }
        let h = hash4(seed ^ SALT_LINK, i.min(j), i.max(j), step);
        if !self.bursty || step == 0 {
            h < self.p
        } else if was_down {
            h >= self.bg
        } else {
            h < self.gb
        }
    }
}

/// Failure schedule and link drops of a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Faults {
    /// Fault word per drone (empty: no failures).
    pub fault: Vec<u32>,
    /// Failures per drone-hour at random.
    pub rate_per_hour: f64,
    /// Mode of the random failures.
    pub random_mode: Option<FaultMode>,
    /// Loss probability per edge and period.
    pub link_drop: f64,
    /// Mean burst length, s (0: independent).
    pub link_burst_s: f64,
    /// The drawing thresholds.
    pub links: Links,
}

impl Faults {
    /// The schedule of `n` drones: `explicit` (drone, time s, mode) first, then random
    /// failures at `rate_per_hour` (an exponential time per drone from the hash) within
    /// `duration` s, at control period `dt`.
    #[allow(clippy::too_many_arguments)]
    pub fn schedule(
        n: usize,
        explicit: &[(usize, f64, FaultMode)],
        rate_per_hour: f64,
        random_mode: FaultMode,
        duration: f64,
        dt: f64,
        seed: u32,
        links: (f64, f64),
    ) -> Result<Self, String> {
        let mut fault = Vec::new();
        if !explicit.is_empty() || rate_per_hour > 0.0 {
            fault = vec![NO_FAULT; n];
            if rate_per_hour > 0.0 {
                for (i, f) in fault.iter_mut().enumerate() {
                    let u = uniform01(hash4(seed, i as u32, 0, STREAM_FAIL));
                    let t = -u.ln() * 3600.0 / rate_per_hour;
                    if t < duration {
                        *f = fault_word((t / dt).ceil() as u64, random_mode);
                    }
                }
            }
            for &(i, t, mode) in explicit {
                fault[i] = fault_word((t / dt).ceil() as u64, mode);
            }
        }
        Ok(Self {
            fault,
            rate_per_hour,
            random_mode: (rate_per_hour > 0.0).then_some(random_mode),
            link_drop: links.0,
            link_burst_s: links.1,
            links: Links::new(links.0, links.1, dt)?,
        })
    }

    /// The fault word of drone `i`.
    #[inline(always)]
    pub fn word(&self, i: usize) -> u32 {
        self.fault.get(i).copied().unwrap_or(NO_FAULT)
    }

    /// Fails `drones` of `n` in `mode` from `step` on (a collision during the flight),
    /// each unless it already fails that way by then; an earlier failure in another mode (a
    /// hovering drone that is hit) gives way to this one.
    pub fn fail_from(&mut self, n: usize, drones: &[usize], step: u64, mode: FaultMode) {
        if self.fault.is_empty() {
            self.fault = vec![NO_FAULT; n];
        }
        let step32 = step.min(u32::MAX as u64) as u32;
        for &i in drones {
            if failed(self.fault[i], step32) != Some(mode) {
                self.fault[i] = fault_word(step, mode);
            }
        }
    }

    /// Whether anything can fail.
    pub fn any(&self) -> bool {
        !self.fault.is_empty() || self.links.on
    }

    /// The failures that happen within `steps` steps: (drone, step, mode).
    pub fn events(&self, steps: u64) -> Vec<(usize, u64, FaultMode)> {
        self.fault
            .iter()
            .enumerate()
            .filter(|(_, &f)| f != NO_FAULT && ((f & STEP_MASK) as u64) < steps)
            .map(|(i, &f)| (i, (f & STEP_MASK) as u64, FaultMode::from_code(f >> 30)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bursts_keep_the_loss_rate_and_last_as_long_as_asked() {
        let l = Links::new(0.1, 0.5, 0.02).unwrap();
        let (mut down, mut n, mut bursts, mut prev) = (0u32, 0u32, 0u32, false);
        for step in 0..200_000u32 {
            let d = l.down(3, 4, 9, step, prev);
            down += d as u32;
            bursts += (d && !prev) as u32;
            n += 1;
            prev = d;
        }
        let frac = down as f64 / n as f64;
        let mean_len = down as f64 / bursts as f64 * 0.02;
        // 20k lost periods in about 800 bursts: the fraction within 10 % of 0.1, the mean
        // burst within 10 % of 0.5 s (standard errors about 3.5 % each).
        assert!((frac - 0.1).abs() < 0.01, "loss {frac}");
        assert!((mean_len - 0.5).abs() < 0.05, "burst {mean_len} s");
        assert_eq!(l.down(3, 4, 9, 77, true), l.down(3, 9, 4, 77, true));
        assert!(Links::new(0.9, 0.02, 0.02).is_err());
    }

    #[test]
    fn failures_happen_at_their_step() {
        let f = Faults::schedule(
            10,
            &[(3, 1.0, FaultMode::Fall)],
            0.0,
            FaultMode::Land,
            5.0,
            0.02,
            1,
            (0.0, 0.0),
        )
        .unwrap();
        assert_eq!(failed(f.word(3), 49), None);
        assert_eq!(failed(f.word(3), 50), Some(FaultMode::Fall));
        assert_eq!(failed(f.word(2), 1000), None);
        assert_eq!(f.events(250), vec![(3, 50, FaultMode::Fall)]);
    }
}
