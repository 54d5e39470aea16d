//! The batteries over a flight: each drone's energy read from the backend once a second,
//! the reserve failsafe (a drone that has used all but its reserve lands where it is: PX4's
//! `BAT_CRIT_THR` with `COM_LOW_BAT_ACT` = land) and the report of what each drone lands
//! with (`metrics.json` `battery`).

use super::Backend;
use crate::error::Result;
use crate::model::energy::{Power, J_PER_WH};
use crate::world::faults::FaultMode;
use serde::{Deserialize, Serialize};

/// Seconds between two reads of the batteries (a drone crossing its reserve is caught
/// within one: about 30 J late, 0.1 % of the show drone's battery).
pub const CHECK_EVERY_S: f64 = 1.0;

/// How many of the lowest drones the report lists.
const LOWEST: usize = 5;

/// A drone the reserve failsafe landed.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ReserveLanding {
    /// The drone.
    pub drone: usize,
    /// When it reached its reserve, s.
    pub t_s: f64,
}

/// One drone's battery at the end.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct DroneBattery {
    /// The drone.
    pub drone: usize,
    /// Energy it used, Wh.
    pub used_wh: f64,
    /// What is left, % of the battery.
    pub left_pct: f64,
}

/// What the batteries did (`metrics.json` `battery`).
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct BatteryReport {
    /// Each drone's battery, Wh.
    pub battery_wh: f64,
    /// The reserve, %.
    pub reserve_pct: f64,
    /// The model's hover power in calm air, W.
    pub hover_w: f64,
    /// Mean energy used over the drones, Wh.
    pub used_mean_wh: f64,
    /// The most any drone used, Wh.
    pub used_max_wh: f64,
    /// The least any drone has left at the end, %.
    pub lowest_left_pct: f64,
    /// The drone that has the least left.
    pub worst_drone: usize,
    /// The drones with the least left, lowest first.
    pub lowest: Vec<DroneBattery>,
    /// The drones the reserve failsafe landed, in order.
    pub reserve_landings: Vec<ReserveLanding>,
}

/// The batteries as a flight goes.
pub struct Watch {
    power: Power,
    every: usize,
    /// The next step to read the batteries at.
    next: usize,
    landed: Vec<bool>,
    landings: Vec<ReserveLanding>,
}

impl Watch {
    /// A watch over `n` drones of `power`, read every [`CHECK_EVERY_S`] at control period `dt`.
    pub fn new(power: Power, n: usize, dt: f64) -> Self {
        Self {
            power,
            every: ((CHECK_EVERY_S / dt).round() as usize).max(1),
            next: 0,
            landed: vec![false; n],
            landings: Vec::new(),
        }
    }

    /// At step `step` (time `t` s), once a second: every drone that has used all but its
    /// reserve lands from the next step on; returns them.
    pub fn check(&mut self, backend: &mut dyn Backend, step: usize, t: f64) -> Result<Vec<usize>> {
        if step < self.next {
            return Ok(Vec::new());
        }
        self.next = step + self.every;
        let Some(used) = backend.energies()? else {
            return Ok(Vec::new());
        };
        let usable = self.power.usable_j();
        let hit: Vec<usize> = used
            .iter()
            .enumerate()
            .filter(|&(i, &e)| e >= usable && !self.landed[i])
            .map(|(i, _)| i)
            .collect();
        if !hit.is_empty() {
            backend.fail(&hit, FaultMode::Land)?;
            for &i in &hit {
                self.landed[i] = true;
                self.landings.push(ReserveLanding { drone: i, t_s: t });
            }
        }
        Ok(hit)
    }

    /// The report at the flight's end.
    pub fn finish(self, backend: &mut dyn Backend) -> Result<Option<BatteryReport>> {
        let Some(used) = backend.energies()? else {
            return Ok(None);
        };
        Ok(Some(report(&self.power, &used, self.landings)))
    }
}

/// The report of drones that used `used` J each.
pub fn report(power: &Power, used: &[f64], landings: Vec<ReserveLanding>) -> BatteryReport {
    let mut order: Vec<usize> = (0..used.len()).collect();
    order.sort_by(|&a, &b| used[b].total_cmp(&used[a]).then(a.cmp(&b)));
    let at = |i: usize| DroneBattery {
        drone: i,
        used_wh: used[i] / J_PER_WH,
        left_pct: power.left_pct(used[i]),
    };
    let worst = order.first().copied().unwrap_or(0);
    let n = used.len().max(1) as f64;
    BatteryReport {
        battery_wh: power.train.battery_wh,
        reserve_pct: power.train.reserve_pct,
        hover_w: power.hover_w(),
        used_mean_wh: used.iter().sum::<f64>() / n / J_PER_WH,
        used_max_wh: used.get(worst).map_or(0.0, |e| e / J_PER_WH),
        lowest_left_pct: used.get(worst).map_or(100.0, |&e| power.left_pct(e)),
        worst_drone: worst,
        lowest: order.iter().take(LOWEST).map(|&i| at(i)).collect(),
        reserve_landings: landings,
    }
}
