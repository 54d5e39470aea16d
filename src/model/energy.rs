//! The electrical power a multirotor draws and its battery (DESIGN §15): induced power from
//! momentum theory over a figure of merit, parasite power of the airframe's drag, climb
//! power, through the motors and their controllers, plus the avionics and the lights.
//! Mirrors `power` in `shaders/control.wgsl` (same names, same order).
//!
//! `P = (T^{3/2} / (FM sqrt(2 ρ A)) + ½ ρ C_d A |v - w|³ + m g max(v_z, 0)) / η + P_av`,
//! `T = m |thrust|` the rotors' thrust (the plant's thrust state: tilt, drag and the wake's
//! push included), `A` the rotors' disc area (Leishman, *Principles of Helicopter
//! Aerodynamics*, 2nd ed. 2006, §2.2 and §5.3: the figure of merit `FM` is ideal over actual
//! hover power; the profile power is folded into it). A drone resting on the ground draws
//! nothing: it is disarmed before its takeoff and after its landing (PX4 `COM_DISARM_LAND`),
//! and what it lands with is what the show spent. What it leaves out: the induced power's fall with forward speed
//! (translational lift: the model overestimates fast flight in calm air), the battery's
//! voltage sag and its temperature.

use super::multirotor::{Envelope, RHO_AIR};
use crate::world::GRAVITY;
use glam::DVec3;

/// Joules in a watt-hour.
pub const J_PER_WH: f64 = 3600.0;

/// The drone's power train and battery, as the show file gives them (defaults: the show
/// drone of [`Envelope::default`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PowerTrain {
    /// The rotors' figure of merit, in (0, 1] (default 0.55: our estimate; small rotors of
    /// 0.1–0.3 m hover at 0.5–0.65, Bohorquez and Pines 2010, "Rotor design for efficient
    /// hover of micro air vehicles", and Leishman §2.3).
    pub figure_of_merit: f64,
    /// Motors and their controllers, electrical to shaft power, in (0, 1] (default 0.70: our
    /// estimate for 2204-class brushless motors at hover throttle).
    pub drive_efficiency: f64,
    /// Flight controller, RTK receiver, radio and LEDs, W (default 4.0: our estimate).
    pub avionics_w: f64,
    /// Battery energy, Wh (default 11.1: a 3S 1000 mAh pack, our estimate; with these
    /// defaults the show drone hovers 20.8 min on it, Intel's "up to 20 minutes" for the
    /// Shooting Star).
    pub battery_wh: f64,
    /// Reserve, % of the battery: a drone that reaches it lands where it is (default 7:
    /// PX4's `BAT_CRIT_THR` 0.07 with `COM_LOW_BAT_ACT` = 2, land).
    pub reserve_pct: f64,
}

impl Default for PowerTrain {
    fn default() -> Self {
        Self {
            figure_of_merit: 0.55,
            drive_efficiency: 0.70,
            avionics_w: 4.0,
            battery_wh: 11.1,
            reserve_pct: 7.0,
        }
    }
}

/// The power model of one drone, its coefficients worked out once.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Power {
    /// Its power train and battery.
    pub train: PowerTrain,
    /// `m^{3/2} / (FM sqrt(2 ρ A) η)`: the induced power per (m/s²)^{3/2} of specific thrust.
    pub k_induced: f64,
    /// `½ ρ C_d A / η`, W per (m/s)³ of airspeed.
    pub k_parasite: f64,
    /// `m g / η`, W per m/s of climb.
    pub k_climb: f64,
}

impl Power {
    /// The power model of a drone with `envelope` on `rotors` rotors of diameter `rotor_d_m`.
    pub fn of(envelope: &Envelope, rotors: f64, rotor_d_m: f64, train: PowerTrain) -> Power {
        let area = rotors * std::f64::consts::PI * (0.5 * rotor_d_m).powi(2);
        let eta = train.drive_efficiency;
        let m = envelope.mass_kg;
        Power {
            train,
            k_induced: m * m.sqrt() / (train.figure_of_merit * (2.0 * RHO_AIR * area).sqrt() * eta),
            k_parasite: 0.5 * RHO_AIR * envelope.drag_area_m2 / eta,
            k_climb: m * GRAVITY / eta,
        }
    }

    /// Electrical power, W, of a drone with specific thrust `thrust` (m/s²) moving at `v`
    /// (m/s) in wind `wind` (m/s); `grounded`: resting on the ground, disarmed (0 W).
    #[inline(always)]
    pub fn power(&self, thrust: DVec3, v: DVec3, wind: DVec3, grounded: bool) -> f64 {
        if grounded {
            return 0.0;
        }
        let t = thrust.length();
        let air = (v - wind).length();
        self.k_induced * t * t.sqrt()
            + self.k_parasite * air * air * air
            + self.k_climb * v.z.max(0.0)
            + self.train.avionics_w
    }

    /// Hover power in calm air, W.
    pub fn hover_w(&self) -> f64 {
        self.power(
            DVec3::new(0.0, 0.0, GRAVITY),
            DVec3::ZERO,
            DVec3::ZERO,
            false,
        )
    }

    /// The battery's energy, J.
    pub fn battery_j(&self) -> f64 {
        self.train.battery_wh * J_PER_WH
    }

    /// The energy a drone may use before it reaches its reserve, J.
    pub fn usable_j(&self) -> f64 {
        self.battery_j() * (1.0 - 0.01 * self.train.reserve_pct)
    }

    /// What is left of the battery after using `used_j` J, % (negative past empty).
    pub fn left_pct(&self, used_j: f64) -> f64 {
        100.0 * (1.0 - used_j / self.battery_j())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The show drone's hover power by hand: `T = 0.28 · 9.81` = 2.747 N over
    /// `A = 4 π 0.0762²` = 0.07297 m²: ideal `T^{3/2} / sqrt(2 ρ A)` = 10.77 W, over
    /// FM 0.55 and η 0.70 27.97 W, plus 4 W: 31.97 W; 11.1 Wh last 20.8 min.
    #[test]
    fn the_show_drone_hovers_twenty_minutes() {
        let p = Power::of(&Envelope::default(), 4.0, 0.1524, PowerTrain::default());
        let t: f64 = 0.28 * 9.81;
        let a = 4.0 * std::f64::consts::PI * 0.0762f64.powi(2);
        let ideal = t.powf(1.5) / (2.0 * 1.225 * a).sqrt();
        assert!((ideal - 10.77).abs() < 0.01, "{ideal}");
        let hover = ideal / (0.55 * 0.70) + 4.0;
        assert!(
            (p.hover_w() - hover).abs() < 1e-9,
            "{} {hover}",
            p.hover_w()
        );
        let minutes = p.battery_j() / p.hover_w() / 60.0;
        assert!((minutes - 20.8).abs() < 0.05, "{minutes}");
    }
}
