//! The multirotor show drone's keys, shared by a scenario's `[vehicle]` and a show's
//! `[drones]`: its physical envelope and its autopilot's gains, checked (an impossible
//! envelope names file, line and key).

use crate::config::Check;
use crate::error::Result;
use crate::model::energy::{Power, PowerTrain};
use crate::model::multirotor::{DEFAULT_ROTORS, DEFAULT_ROTOR_D_M};
use crate::model::{AutopilotGains, Envelope, Multirotor};
use crate::world::wake::Wake;

/// Declares a file struct with its own fields followed by the drone's keys (serde cannot
/// flatten into a struct that refuses unknown keys), and `DroneKeys` for it.
macro_rules! with_drone_keys {
    ($(#[$m:meta])* $vis:vis struct $name:ident { $($(#[$fm:meta])* $fvis:vis $field:ident : $ty:ty,)* }) => {
        $(#[$m])*
        $vis struct $name {
            $($(#[$fm])* $fvis $field: $ty,)*
            pub(crate) mass_kg: Option<f64>,
            pub(crate) drag_area_m2: Option<f64>,
            pub(crate) size_m: Option<f64>,
            pub(crate) v_max_h: Option<f64>,
            pub(crate) v_up: Option<f64>,
            pub(crate) v_down: Option<f64>,
            pub(crate) tilt_max_deg: Option<f64>,
            pub(crate) thrust_to_weight: Option<f64>,
            pub(crate) thrust_min: Option<f64>,
            pub(crate) tau_s: Option<f64>,
            pub(crate) xy_p: Option<f64>,
            pub(crate) z_p: Option<f64>,
            pub(crate) xy_vel_p: Option<f64>,
            pub(crate) xy_vel_i: Option<f64>,
            pub(crate) xy_vel_d: Option<f64>,
            pub(crate) z_vel_p: Option<f64>,
            pub(crate) z_vel_i: Option<f64>,
            pub(crate) z_vel_d: Option<f64>,
            pub(crate) downwash: Option<bool>,
            pub(crate) rotors: Option<f64>,
            pub(crate) rotor_diameter_m: Option<f64>,
            pub(crate) battery_wh: Option<f64>,
            pub(crate) reserve_pct: Option<f64>,
            pub(crate) figure_of_merit: Option<f64>,
            pub(crate) drive_efficiency: Option<f64>,
            pub(crate) avionics_w: Option<f64>,
        }

        impl $crate::sim::scenario::drone::DroneKeys for $name {
            fn drone_keys(&self) -> $crate::sim::scenario::drone::Keys {
                $crate::sim::scenario::drone::Keys {
                    mass_kg: self.mass_kg,
                    drag_area_m2: self.drag_area_m2,
                    size_m: self.size_m,
                    v_max_h: self.v_max_h,
                    v_up: self.v_up,
                    v_down: self.v_down,
                    tilt_max_deg: self.tilt_max_deg,
                    thrust_to_weight: self.thrust_to_weight,
                    thrust_min: self.thrust_min,
                    tau_s: self.tau_s,
                    xy_p: self.xy_p,
                    z_p: self.z_p,
                    xy_vel_p: self.xy_vel_p,
                    xy_vel_i: self.xy_vel_i,
                    xy_vel_d: self.xy_vel_d,
                    z_vel_p: self.z_vel_p,
                    z_vel_i: self.z_vel_i,
                    z_vel_d: self.z_vel_d,
                    downwash: self.downwash,
                    rotors: self.rotors,
                    rotor_diameter_m: self.rotor_diameter_m,
                    battery_wh: self.battery_wh,
                    reserve_pct: self.reserve_pct,
                    figure_of_merit: self.figure_of_merit,
                    drive_efficiency: self.drive_efficiency,
                    avionics_w: self.avionics_w,
                }
            }
        }
    };
}
pub(crate) use with_drone_keys;

/// The drone's keys as written (None: the default).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Keys {
    pub(crate) mass_kg: Option<f64>,
    pub(crate) drag_area_m2: Option<f64>,
    pub(crate) size_m: Option<f64>,
    pub(crate) v_max_h: Option<f64>,
    pub(crate) v_up: Option<f64>,
    pub(crate) v_down: Option<f64>,
    pub(crate) tilt_max_deg: Option<f64>,
    pub(crate) thrust_to_weight: Option<f64>,
    pub(crate) thrust_min: Option<f64>,
    pub(crate) tau_s: Option<f64>,
    pub(crate) xy_p: Option<f64>,
    pub(crate) z_p: Option<f64>,
    pub(crate) xy_vel_p: Option<f64>,
    pub(crate) xy_vel_i: Option<f64>,
    pub(crate) xy_vel_d: Option<f64>,
    pub(crate) z_vel_p: Option<f64>,
    pub(crate) z_vel_i: Option<f64>,
    pub(crate) z_vel_d: Option<f64>,
    /// Whether each drone's rotor wake pushes down on the drones below it (default false:
    /// the flight of the releases before the wake model, bit for bit).
    pub(crate) downwash: Option<bool>,
    /// Rotors per drone (default 4, a quadrotor).
    pub(crate) rotors: Option<f64>,
    /// Rotor diameter, m (default 0.1524: the Shooting Star's 6-inch propellers).
    pub(crate) rotor_diameter_m: Option<f64>,
    /// The power train and battery (`model/energy.rs` `PowerTrain`, its defaults there).
    pub(crate) battery_wh: Option<f64>,
    pub(crate) reserve_pct: Option<f64>,
    pub(crate) figure_of_merit: Option<f64>,
    pub(crate) drive_efficiency: Option<f64>,
    pub(crate) avionics_w: Option<f64>,
}

impl Keys {
    /// Which keys other than the speed limits were written (for a vehicle kind that has
    /// none of them).
    pub(crate) fn written(&self) -> Vec<&'static str> {
        let all = [
            ("mass_kg", self.mass_kg),
            ("drag_area_m2", self.drag_area_m2),
            ("size_m", self.size_m),
            ("tilt_max_deg", self.tilt_max_deg),
            ("thrust_to_weight", self.thrust_to_weight),
            ("thrust_min", self.thrust_min),
            ("tau_s", self.tau_s),
            ("xy_p", self.xy_p),
            ("z_p", self.z_p),
            ("xy_vel_p", self.xy_vel_p),
            ("xy_vel_i", self.xy_vel_i),
            ("xy_vel_d", self.xy_vel_d),
            ("z_vel_p", self.z_vel_p),
            ("z_vel_i", self.z_vel_i),
            ("z_vel_d", self.z_vel_d),
            ("rotors", self.rotors),
            ("rotor_diameter_m", self.rotor_diameter_m),
            ("downwash", self.downwash.map(f64::from)),
            ("battery_wh", self.battery_wh),
            ("reserve_pct", self.reserve_pct),
            ("figure_of_merit", self.figure_of_merit),
            ("drive_efficiency", self.drive_efficiency),
            ("avionics_w", self.avionics_w),
        ];
        all.iter()
            .filter(|(_, v)| v.is_some())
            .map(|(k, _)| *k)
            .collect()
    }
}

/// A file struct that carries the drone's keys.
pub(crate) trait DroneKeys {
    /// Its drone keys.
    fn drone_keys(&self) -> Keys;
}

/// The drone of section `section` (`vehicle` or `drones`) with planning acceleration
/// `a_max` (m/s²), every key checked against what a flying multirotor allows.
pub(crate) fn drone(ck: &Check, section: &str, k: &Keys, a_max: f64) -> Result<Multirotor> {
    let key = |name: &str| format!("{section}.{name}");
    let (d, g) = (Envelope::default(), AutopilotGains::default());
    let envelope = Envelope {
        mass_kg: ck.positive(&key("mass_kg"), k.mass_kg, d.mass_kg)?,
        drag_area_m2: ck.non_negative(&key("drag_area_m2"), k.drag_area_m2, d.drag_area_m2)?,
        size_m: ck.positive(&key("size_m"), k.size_m, d.size_m)?,
        v_max_h: ck.positive(&key("v_max_h"), k.v_max_h, d.v_max_h)?,
        v_up: ck.positive(&key("v_up"), k.v_up, d.v_up)?,
        v_down: ck.positive(&key("v_down"), k.v_down, d.v_down)?,
        tilt_max_deg: ck.positive(&key("tilt_max_deg"), k.tilt_max_deg, d.tilt_max_deg)?,
        thrust_to_weight: ck.positive(
            &key("thrust_to_weight"),
            k.thrust_to_weight,
            d.thrust_to_weight,
        )?,
        thrust_min: ck.non_negative(&key("thrust_min"), k.thrust_min, d.thrust_min)?,
        tau_s: ck.positive(&key("tau_s"), k.tau_s, d.tau_s)?,
    };
    if envelope.tilt_max_deg >= 90.0 {
        return Err(ck.fail(
            &key("tilt_max_deg"),
            format!(
                "= {}: a multirotor tilted 90° or more cannot hold its height; need 0 < tilt < 90 (degrees)",
                envelope.tilt_max_deg
            ),
        ));
    }
    if envelope.thrust_to_weight <= 1.0 {
        return Err(ck.fail(
            &key("thrust_to_weight"),
            format!(
                "= {}: a drone that cannot lift more than its weight cannot fly; need > 1",
                envelope.thrust_to_weight
            ),
        ));
    }
    if envelope.thrust_min * envelope.thrust_to_weight >= 1.0 {
        return Err(ck.fail(
            &key("thrust_min"),
            format!(
                "= {}: the minimum thrust ({} g) must be below the weight (1 g) to hover; need thrust_min < 1 / thrust_to_weight = {:.3}",
                envelope.thrust_min,
                envelope.thrust_min * envelope.thrust_to_weight,
                1.0 / envelope.thrust_to_weight
            ),
        ));
    }
    let gains = AutopilotGains {
        xy_p: ck.positive(&key("xy_p"), k.xy_p, g.xy_p)?,
        z_p: ck.positive(&key("z_p"), k.z_p, g.z_p)?,
        xy_vel_p: ck.positive(&key("xy_vel_p"), k.xy_vel_p, g.xy_vel_p)?,
        xy_vel_i: ck.non_negative(&key("xy_vel_i"), k.xy_vel_i, g.xy_vel_i)?,
        xy_vel_d: ck.non_negative(&key("xy_vel_d"), k.xy_vel_d, g.xy_vel_d)?,
        z_vel_p: ck.positive(&key("z_vel_p"), k.z_vel_p, g.z_vel_p)?,
        z_vel_i: ck.non_negative(&key("z_vel_i"), k.z_vel_i, g.z_vel_i)?,
        z_vel_d: ck.non_negative(&key("z_vel_d"), k.z_vel_d, g.z_vel_d)?,
    };
    let mut drone = Multirotor::new(envelope, gains, a_max);
    let rotors = ck.positive(&key("rotors"), k.rotors, DEFAULT_ROTORS)?;
    if rotors.fract() != 0.0 {
        return Err(ck.fail(
            &key("rotors"),
            format!("= {rotors}: a drone has a whole number of rotors (4 on a quadrotor)"),
        ));
    }
    let rotor_d = ck.positive(
        &key("rotor_diameter_m"),
        k.rotor_diameter_m,
        DEFAULT_ROTOR_D_M,
    )?;
    if rotor_d < 0.02 || rotor_d > envelope.size_m {
        return Err(ck.fail(
            &key("rotor_diameter_m"),
            format!(
                "= {rotor_d} m: a rotor is between 0.02 m and the drone's size ({} m, size_m)",
                envelope.size_m
            ),
        ));
    }
    if k.downwash.unwrap_or(false) {
        drone.wake = Wake::of(&envelope, rotors, rotor_d);
    }
    drone.power = Some(Power::of(
        &envelope,
        rotors,
        rotor_d,
        train(ck, section, k)?,
    ));
    Ok(drone)
}

/// The power train and battery of section `section`, each key checked.
fn train(ck: &Check, section: &str, k: &Keys) -> Result<PowerTrain> {
    let key = |name: &str| format!("{section}.{name}");
    let d = PowerTrain::default();
    let share = |name: &str, v: Option<f64>, def: f64| -> Result<f64> {
        let x = ck.positive(&key(name), v, def)?;
        if x > 1.0 {
            return Err(ck.fail(
                &key(name),
                format!("= {x}: an efficiency is a share of the power, in (0, 1]"),
            ));
        }
        Ok(x)
    };
    let reserve = ck.non_negative(&key("reserve_pct"), k.reserve_pct, d.reserve_pct)?;
    if reserve >= 100.0 {
        return Err(ck.fail(
            &key("reserve_pct"),
            format!("= {reserve}: the reserve is a share of the battery, 0 <= reserve < 100 (%)"),
        ));
    }
    Ok(PowerTrain {
        figure_of_merit: share("figure_of_merit", k.figure_of_merit, d.figure_of_merit)?,
        drive_efficiency: share("drive_efficiency", k.drive_efficiency, d.drive_efficiency)?,
        avionics_w: ck.non_negative(&key("avionics_w"), k.avionics_w, d.avionics_w)?,
        battery_wh: ck.positive(&key("battery_wh"), k.battery_wh, d.battery_wh)?,
        reserve_pct: reserve,
    })
}

/// Planning limits above the drone's envelope: the first one, as an error on the limit's
/// key naming both. `limits` are `(key, value, envelope key, envelope value)`.
pub(crate) fn limits_within(ck: &Check, limits: &[(&str, f64, &str, f64)]) -> Result<()> {
    for (key, value, env_key, env) in limits {
        if value > env {
            return Err(ck.fail(
                key,
                format!(
                    "= {value} is above the drone's envelope {env_key} = {env:.3}: the plan would ask for more than the drone can do; lower it or raise the envelope"
                ),
            ));
        }
    }
    Ok(())
}
