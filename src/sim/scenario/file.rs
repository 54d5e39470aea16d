//! The scenario file's TOML schema: every section and key, unknown keys refused.

use serde::Deserialize;

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileSim {
    pub(crate) duration_s: Option<f64>,
    pub(crate) control_rate_hz: Option<f64>,
    pub(crate) seed: Option<u64>,
    pub(crate) telemetry_every: Option<i64>,
    pub(crate) backend: Option<String>,
    pub(crate) parallel: Option<bool>,
}

super::drone::with_drone_keys! {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    pub(crate) struct FileVehicle {
        pub(crate) kind: String,
        pub(crate) k_v: Option<f64>,
        pub(crate) k_psi: Option<f64>,
        pub(crate) k_omega: Option<f64>,
        pub(crate) k_z: Option<f64>,
        pub(crate) v_min: Option<f64>,
        pub(crate) v_max: Option<f64>,
        pub(crate) a_max: Option<f64>,
        pub(crate) climb_max: Option<f64>,
        pub(crate) hand_distance_m: Option<f64>,
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileController {
    pub(crate) kind: String,
    pub(crate) k1: Option<f64>,
    pub(crate) kp: Option<Vec<f64>>,
    pub(crate) kc: Option<Vec<f64>>,
    pub(crate) r_v: Option<f64>,
    pub(crate) r_omega: Option<f64>,
    pub(crate) r: Option<f64>,
    pub(crate) r_z: Option<f64>,
    pub(crate) kd: Option<f64>,
    pub(crate) pinning: Option<f64>,
    pub(crate) horizon: Option<i64>,
    pub(crate) step_s: Option<f64>,
    pub(crate) q_track: Option<f64>,
    pub(crate) q_vel: Option<f64>,
    pub(crate) q_form: Option<f64>,
    pub(crate) r_effort: Option<f64>,
    pub(crate) r_delta: Option<f64>,
    pub(crate) ki: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileGraph {
    pub(crate) kind: String,
    pub(crate) k: Option<i64>,
    pub(crate) radius_m: Option<f64>,
    pub(crate) edges: Option<Vec<Vec<f64>>>,
    pub(crate) weight: Option<f64>,
    pub(crate) lambda2: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileLeader {
    pub(crate) kind: String,
    pub(crate) start: Option<Vec<f64>>,
    pub(crate) velocity: Option<Vec<f64>>,
    pub(crate) center: Option<Vec<f64>>,
    pub(crate) radius_m: Option<f64>,
    pub(crate) speed_mps: Option<f64>,
    pub(crate) direction: Option<String>,
    pub(crate) phase_rad: Option<f64>,
    pub(crate) position: Option<Vec<f64>>,
    pub(crate) heading_rad: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileFormation {
    pub(crate) kind: String,
    pub(crate) count: Option<i64>,
    pub(crate) radius_m: Option<f64>,
    pub(crate) spacing_m: Option<f64>,
    pub(crate) plane: Option<String>,
    pub(crate) offsets: Option<Vec<Vec<f64>>>,
    pub(crate) spin_rad_s: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct FileInitial {
    pub(crate) position_error_m: Option<f64>,
    pub(crate) altitude_error_m: Option<f64>,
    pub(crate) heading_error_rad: Option<f64>,
    pub(crate) speed_error_mps: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct File {
    pub(crate) name: Option<String>,
    pub(crate) description: Option<String>,
    #[serde(default)]
    pub(crate) sim: FileSim,
    pub(crate) vehicle: FileVehicle,
    pub(crate) controller: FileController,
    pub(crate) graph: FileGraph,
    pub(crate) leader: FileLeader,
    pub(crate) formation: FileFormation,
    #[serde(default)]
    pub(crate) initial: FileInitial,
    /// `[render]`, `[camera]` and `[lights]` belong to the look of frames, parsed by
    /// `crate::look` from the same text: the simulation accepts them unread.
    #[serde(rename = "render")]
    _render: Option<serde::de::IgnoredAny>,
    #[serde(rename = "camera")]
    _camera: Option<serde::de::IgnoredAny>,
    #[serde(rename = "lights")]
    _lights: Option<serde::de::IgnoredAny>,
    pub(crate) wind: Option<crate::world::config::FileWind>,
    pub(crate) position_error: Option<crate::world::config::FilePositionError>,
    pub(crate) faults: Option<crate::world::config::FileFaults>,
    pub(crate) safety: Option<super::filter::FileSafety>,
}
