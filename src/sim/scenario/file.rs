//! The scenario file's TOML schema: every section and key, unknown keys refused.

use serde::Deserialize;

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct FileSim {
    pub(super) duration_s: Option<f64>,
    pub(super) control_rate_hz: Option<f64>,
    pub(super) seed: Option<u64>,
    pub(super) telemetry_every: Option<i64>,
    pub(super) backend: Option<String>,
    pub(super) parallel: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileVehicle {
    pub(super) kind: String,
    pub(super) k_v: Option<f64>,
    pub(super) k_psi: Option<f64>,
    pub(super) k_omega: Option<f64>,
    pub(super) k_z: Option<f64>,
    pub(super) v_min: Option<f64>,
    pub(super) v_max: Option<f64>,
    pub(super) a_max: Option<f64>,
    pub(super) climb_max: Option<f64>,
    pub(super) hand_distance_m: Option<f64>,
    pub(super) v_max_h: Option<f64>,
    pub(super) v_up: Option<f64>,
    pub(super) v_down: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileController {
    pub(super) kind: String,
    pub(super) k1: Option<f64>,
    pub(super) kp: Option<Vec<f64>>,
    pub(super) kc: Option<Vec<f64>>,
    pub(super) r_v: Option<f64>,
    pub(super) r_omega: Option<f64>,
    pub(super) r: Option<f64>,
    pub(super) r_z: Option<f64>,
    pub(super) kd: Option<f64>,
    pub(super) pinning: Option<f64>,
    pub(super) horizon: Option<i64>,
    pub(super) step_s: Option<f64>,
    pub(super) q_track: Option<f64>,
    pub(super) q_vel: Option<f64>,
    pub(super) q_form: Option<f64>,
    pub(super) r_effort: Option<f64>,
    pub(super) r_delta: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileGraph {
    pub(super) kind: String,
    pub(super) k: Option<i64>,
    pub(super) radius_m: Option<f64>,
    pub(super) edges: Option<Vec<Vec<f64>>>,
    pub(super) weight: Option<f64>,
    pub(super) lambda2: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileLeader {
    pub(super) kind: String,
    pub(super) start: Option<Vec<f64>>,
    pub(super) velocity: Option<Vec<f64>>,
    pub(super) center: Option<Vec<f64>>,
    pub(super) radius_m: Option<f64>,
    pub(super) speed_mps: Option<f64>,
    pub(super) direction: Option<String>,
    pub(super) phase_rad: Option<f64>,
    pub(super) position: Option<Vec<f64>>,
    pub(super) heading_rad: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileFormation {
    pub(super) kind: String,
    pub(super) count: Option<i64>,
    pub(super) radius_m: Option<f64>,
    pub(super) spacing_m: Option<f64>,
    pub(super) plane: Option<String>,
    pub(super) offsets: Option<Vec<Vec<f64>>>,
    pub(super) spin_rad_s: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct FileInitial {
    pub(super) position_error_m: Option<f64>,
    pub(super) altitude_error_m: Option<f64>,
    pub(super) heading_error_rad: Option<f64>,
    pub(super) speed_error_mps: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct FileRender {
    pub(super) width: Option<i64>,
    pub(super) height: Option<i64>,
    pub(super) fps: Option<f64>,
    pub(super) light_radius_m: Option<f64>,
    pub(super) intensity: Option<f64>,
    pub(super) exposure: Option<f64>,
    pub(super) ground: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileCamera {
    pub(super) position: Option<Vec<f64>>,
    pub(super) target: Option<Vec<f64>>,
    pub(super) up: Option<Vec<f64>>,
    pub(super) fov_deg: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FileLights {
    pub(super) kind: String,
    pub(super) color: Option<Vec<f64>>,
    pub(super) from: Option<Vec<f64>>,
    pub(super) to: Option<Vec<f64>>,
    pub(super) start_s: Option<f64>,
    pub(super) end_s: Option<f64>,
    pub(super) max_m: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct File {
    pub(super) name: Option<String>,
    pub(super) description: Option<String>,
    #[serde(default)]
    pub(super) sim: FileSim,
    pub(super) vehicle: FileVehicle,
    pub(super) controller: FileController,
    pub(super) graph: FileGraph,
    pub(super) leader: FileLeader,
    pub(super) formation: FileFormation,
    #[serde(default)]
    pub(super) initial: FileInitial,
    #[serde(default)]
    pub(super) render: FileRender,
    pub(super) camera: Option<FileCamera>,
    pub(super) lights: Option<FileLights>,
}
