//! The world a flight meets (DESIGN §9): wind (mean, gusts, Dryden turbulence), position
//! error (Gauss-Markov per drone plus a common part), drone failures and link drops, with
//! counter-based randomness identical on the CPU and the GPU backends.

pub mod config;
pub mod faults;
pub mod hash;
pub mod position;
pub mod resolve;
pub mod step;
pub mod wake;
pub mod wind;

use faults::Faults;
use glam::DVec3;
use position::PositionError;
use wind::{Gust, Turbulence, WindProfile};

/// Gravity, m/s².
pub const GRAVITY: f64 = 9.81;
/// Terminal speed of a falling show drone, m/s (a ~250 g drone, drag area ~0.02 m²): its
/// linear drag when falling is `GRAVITY / FALL_TERMINAL_MPS` 1/s.
pub const FALL_TERMINAL_MPS: f64 = 15.0;

/// Everything the flight meets besides its own controller.
#[derive(Clone, Debug, Default)]
pub struct World {
    /// Seed of the counter-based draws.
    pub seed: u32,
    /// Steady wind, world frame, m/s: at every height, or, with a profile, as measured at
    /// its `measured_at_m`.
    pub mean: DVec3,
    /// The mean wind's growth with height (None: the same mean at every height).
    pub profile: Option<WindProfile>,
    /// 1-cosine gusts, uniform over the swarm.
    pub gusts: Vec<Gust>,
    /// Dryden turbulence field.
    pub turbulence: Option<Turbulence>,
    /// Position error of the controller's estimate.
    pub position: Option<PositionError>,
    /// Failures and link drops.
    pub faults: Faults,
}

impl World {
    /// No wind, no error, no faults.
    pub fn calm(seed: u32) -> Self {
        Self {
            seed,
            ..Default::default()
        }
    }

    /// Mean wind plus gusts at `t`, m/s (the part of the wind that is the same everywhere).
    pub fn uniform_wind(&self, t: f64) -> DVec3 {
        self.gusts.iter().fold(self.mean, |w, g| w + g.at(t))
    }

    /// The steady wind at height `z` m above the ground, m/s.
    pub fn mean_at(&self, z: f64) -> DVec3 {
        wind::mean_at(self.mean, self.profile, z)
    }

    /// Whether any wind blows.
    pub fn windy(&self) -> bool {
        self.mean != DVec3::ZERO || !self.gusts.is_empty() || self.turbulence.is_some()
    }

    /// Whether nothing at all is switched on.
    pub fn is_calm(&self) -> bool {
        !self.windy() && self.position.is_none() && !self.faults.any()
    }

    /// Why the Hamiltonian check cannot be judged on this world (None: it can). A constant
    /// wind is allowed: the check then uses the Hamiltonian shifted to the disturbed
    /// equilibrium.
    pub fn unjudged(&self) -> Option<&'static str> {
        if !self.gusts.is_empty() || self.turbulence.is_some() {
            Some("time-varying wind (gusts or turbulence) supplies energy")
        } else if self.profile.is_some() && self.mean != DVec3::ZERO {
            Some("the mean wind grows with height: drones at other heights meet other winds")
        } else if self.position.is_some() {
            Some("position error: the law acts on estimates")
        } else if !self.faults.fault.is_empty() {
            Some("drone failures change the formation")
        } else if self.faults.links.on {
            Some("link drops switch the graph")
        } else {
            None
        }
    }

    /// What is on, for metrics.json and the summary.
    pub fn describe(&self) -> serde_json::Value {
        serde_json::json!({
            "wind_mean_mps": self.mean.to_array(),
            "wind_profile": self.profile.map(|p| serde_json::json!({
                "measured_at_m": p.measured_at_m, "exponent": p.alpha,
            })),
            "turbulence": self.turbulence.as_ref().map(|t| serde_json::json!({
                "intensity": t.intensity.name(),
                "altitude_m": t.altitude_m,
                "sigma_uv_mps": t.dryden.sigma_u,
                "sigma_w_mps": t.dryden.sigma_w,
                "length_uv_m": t.dryden.l_u,
                "length_w_m": t.dryden.l_w,
            })),
            "gusts": self.gusts.iter().map(|g| serde_json::json!({
                "start_s": g.start_s, "duration_s": g.duration_s, "peak_mps": g.peak.to_array()
            })).collect::<Vec<_>>(),
            "position_error": self.position.as_ref().map(|p| serde_json::json!({
                "kind": p.kind, "sigma_m": p.sigma_m, "tau_s": p.tau_s,
                "common_sigma_m": p.common_sigma_m, "common_tau_s": p.common_tau_s,
                "offset_m": p.offset_m.to_array(),
                "events": p.events.iter().map(|e| serde_json::json!({
                    "start_s": e.start_s, "duration_s": e.duration_s,
                    "fallback": e.fallback.kind, "drones": e.drones,
                })).collect::<Vec<_>>(),
            })),
            "failures_scheduled": self.faults.fault.iter().filter(|&&f| f != faults::NO_FAULT).count(),
            "failure_rate_per_hour": self.faults.rate_per_hour,
            "link_drop": self.faults.link_drop,
            "link_burst_s": self.faults.link_burst_s,
        })
    }

    /// A one-line summary of what is on ("calm" when nothing).
    pub fn summary(&self) -> String {
        let mut parts = Vec::new();
        if self.mean != DVec3::ZERO {
            match self.profile {
                Some(p) => parts.push(format!(
                    "wind {:.1} m/s at {} m (power law, exponent {:.3})",
                    self.mean.length(),
                    p.measured_at_m,
                    p.alpha
                )),
                None => parts.push(format!("wind {:.1} m/s", self.mean.length())),
            }
        }
        if let Some(t) = &self.turbulence {
            parts.push(format!("{} turbulence", t.intensity.name()));
        }
        if !self.gusts.is_empty() {
            parts.push(format!("{} gust(s)", self.gusts.len()));
        }
        if let Some(p) = &self.position {
            parts.push(format!("position error {} (sigma {} m)", p.kind, p.sigma_m));
            for e in &p.events {
                parts.push(format!(
                    "{} from {} s for {} s ({} drones)",
                    e.fallback.kind, e.start_s, e.duration_s, e.drones
                ));
            }
        }
        let nf = self
            .faults
            .fault
            .iter()
            .filter(|&&f| f != faults::NO_FAULT)
            .count();
        if nf > 0 {
            parts.push(format!("{nf} failure(s) scheduled"));
        }
        if self.faults.links.on {
            parts.push(format!("link drop {}", self.faults.link_drop));
        }
        if parts.is_empty() {
            "calm".into()
        } else {
            parts.join(", ")
        }
    }
}
