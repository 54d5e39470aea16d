//! Structs shared with the WGSL kernels: `#[repr(C)]` Pod types, f32/u32 only, with size
//! asserts. Keep in sync with `shaders/common.wgsl` (a test compares them with naga's layout).

use bytemuck::{Pod, Zeroable};

/// Uniform parameters of every kernel (`Params` in WGSL).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuParams {
    /// Drones per world.
    pub n: u32,
    /// 0 = fixed-wing, 1 = multirotor.
    pub vehicle: u32,
    /// 0 = PH, 1 = CB.
    pub law: u32,
    /// Workgroups of the per-drone kernels (`ceil(worlds n / 256)`).
    pub n_groups: u32,
    /// Control period, s.
    pub dt: f32,
    /// Kp horizontal, 1/s².
    pub kp_h: f32,
    /// Kp vertical, 1/s².
    pub kp_v: f32,
    /// Kc horizontal, 1/s².
    pub kc_h: f32,
    /// Kc vertical, 1/s².
    pub kc_v: f32,
    /// Along-track damping, 1/s.
    pub r_along: f32,
    /// Cross-track damping, 1/s.
    pub r_cross: f32,
    /// Vertical damping, 1/s.
    pub r_z: f32,
    /// CB velocity gain, 1/s.
    pub kd: f32,
    /// CB pinning gain.
    pub pinning: f32,
    /// Fixed-wing kV, 1/s.
    pub fw_k_v: f32,
    /// Fixed-wing kpsi, 1/s².
    pub fw_k_psi: f32,
    /// Fixed-wing komega, 1/s.
    pub fw_k_omega: f32,
    /// Fixed-wing kz, 1/s.
    pub fw_k_z: f32,
    /// Fixed-wing Vmin, m/s.
    pub fw_v_min: f32,
    /// Fixed-wing Vmax, m/s.
    pub fw_v_max: f32,
    /// Fixed-wing amax, m/s².
    pub fw_a_max: f32,
    /// Fixed-wing climb limit, m/s.
    pub fw_climb_max: f32,
    /// Fixed-wing hand distance L, m.
    pub fw_hand: f32,
    /// Multirotor attitude/thrust time constant, s.
    pub mr_tau: f32,
    /// Multirotor horizontal speed limit, m/s.
    pub mr_v_max_h: f32,
    /// Multirotor climb limit, m/s.
    pub mr_v_up: f32,
    /// Multirotor descent limit, m/s.
    pub mr_v_down: f32,
    /// Multirotor maximum specific thrust, m/s².
    pub mr_t_max: f32,
    /// Unit roundoff of f32 (for the rounding allowance of `H_d`).
    pub eps: f32,
    /// Always 1.0: an opaque factor that keeps compilers from folding the TwoSum away.
    pub one: f32,
    /// Integral action beta (0 = off).
    pub ki: f32,
    /// Multirotor quadratic drag `rho Cd A / (2 m)` on the air-relative velocity, 1/m.
    pub mr_drag: f32,
    /// Seed of the counter-based draws (world 0's; the step's kernels read each world's
    /// from the `seeds` buffer).
    pub seed: u32,
    /// What the world switches on (`WORLD_*` bits in WGSL; the step's kernels are compiled
    /// for them, as the override `WORLD`, and the sample's read them here).
    pub world: u32,
    /// Position error recursion `a`.
    pub noise_a: f32,
    /// Position error recursion `b`, m.
    pub noise_b: f32,
    /// Position error sigma (the first step), m.
    pub noise_sigma: f32,
    /// Link draw threshold of an independent drop (and a bursty link's first period).
    pub link_p: u32,
    /// Bursty link: P(good -> bad) threshold.
    pub link_gb: u32,
    /// Bursty link: P(bad -> good) threshold.
    pub link_bg: u32,
    /// Wind profile exponent (`WindProfile::alpha`).
    pub profile_alpha: f32,
    /// Height the mean wind is measured at, m (`WindProfile::measured_at_m`; 0: no profile).
    pub profile_measured_at_m: f32,
    /// Ground height relative to the origin, m.
    pub ground_z: f32,
    /// Linear drag of a falling drone, 1/s.
    pub fall_drag: f32,
    /// Shift of the checked Hamiltonian: e*, m.
    pub shift_e_x: f32,
    /// e* y.
    pub shift_e_y: f32,
    /// e* z.
    pub shift_e_z: f32,
    /// s*, m/s.
    pub shift_s_x: f32,
    /// s* y.
    pub shift_s_y: f32,
    /// s* z.
    pub shift_s_z: f32,
    /// z*, m/s.
    pub shift_z_x: f32,
    /// z* y.
    pub shift_z_y: f32,
    /// z* z.
    pub shift_z_z: f32,
    /// Control steps between turbulence samples.
    pub turb_every: u32,
    /// CBF safety distance `D_s`, m.
    pub cbf_d: f32,
    /// CBF sensing radius and grid cell, m.
    pub cbf_r: f32,
    /// CBF relative braking acceleration `a_s`, m/s².
    pub cbf_a: f32,
    /// CBF class-K gain, 1/s.
    pub cbf_gamma: f32,
    /// Grid table size - 1.
    pub grid_mask: u32,
    /// Multirotor tan of the tilt limit.
    pub mr_tan_tilt: f32,
    /// Multirotor minimum specific thrust, m/s².
    pub mr_t_min: f32,
    /// Multirotor horizontal position P, 1/s.
    pub mr_xy_p: f32,
    /// Multirotor vertical position P, 1/s.
    pub mr_z_p: f32,
    /// Multirotor horizontal velocity P, 1/s.
    pub mr_xy_vel_p: f32,
    /// Multirotor horizontal velocity I, 1/s².
    pub mr_xy_vel_i: f32,
    /// Multirotor horizontal velocity D, s.
    pub mr_xy_vel_d: f32,
    /// Multirotor vertical velocity P, 1/s.
    pub mr_z_vel_p: f32,
    /// Multirotor vertical velocity I, 1/s².
    pub mr_z_vel_i: f32,
    /// Multirotor vertical velocity D, s.
    pub mr_z_vel_d: f32,
    /// The vehicle's integral range, m/s² (`Vehicle::integral_range`; f32::MAX for any).
    pub ki_range: f32,
    /// Worlds flown as one swarm (1 for a single flight), each `n` drones.
    pub worlds: u32,
    /// CSR entries of the graph (each world's links are `nnz` words).
    pub nnz: u32,
    /// Lanes of the packed reduction a world (`ceil(n / LANE)`; `reduce_lanes`).
    pub world_groups: u32,
    /// The rotor wake's grid cell, m (`Wake::cell`; 0 with `downwash` off).
    pub wake_cell: f32,
    /// Its far-wake speed `U0`, m/s (`Wake::u0`).
    pub wake_u0: f32,
    /// Its potential core's length, m (`Wake::zc`).
    pub wake_zc: f32,
    /// Its contracted tube's half-width, m (`Wake::r0`).
    pub wake_r0: f32,
    /// The depth where it ends, m (`Wake::z_end`).
    pub wake_z_end: f32,
    /// The jet's spreading rate (`JET_SPREAD_S`).
    pub wake_spread: f32,
    /// The safety filter's vertical scale `min_distance_m / min_vertical_m` (`CbfParams::z_scale`;
    /// 1: a sphere).
    pub cbf_zs: f32,
    /// The energy model's induced power per (m/s²)^{3/2} of specific thrust (`Power::k_induced`;
    /// 0: no energy model).
    pub energy_induced: f32,
    /// Its parasite power per (m/s)³ of airspeed (`Power::k_parasite`).
    pub energy_parasite: f32,
    /// Its climb power per m/s (`Power::k_climb`).
    pub energy_climb: f32,
    /// The avionics' power, W (`PowerTrain::avionics_w`).
    pub energy_avionics: f32,
}

/// Leader state and offset rotation at one control instant (`Frame`): `rot = (cos, sin, rate, t)`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuFrame {
    /// Leader position relative to the origin, m (high part).
    pub p: [f32; 4],
    /// Its low part: the position is the double-float `p + p_lo`.
    pub p_lo: [f32; 4],
    /// Leader velocity, m/s.
    pub v: [f32; 4],
    /// Leader acceleration, m/s².
    pub a: [f32; 4],
    /// Leader jerk, m/s³.
    pub j: [f32; 4],
    /// (cos theta, sin theta, rotation rate, t).
    pub rot: [f32; 4],
    /// Time scaling of the segment `(s, s', s'', s''')` (zero without a timeline).
    pub blend: [[f32; 4]; crate::reference::STAGGER_LEVELS],
    /// Index of the segment's first and last keyframe in `offsets` (`k n`), the bit of the
    /// position-error event under way and of the one that ended now (`EventStep`).
    pub keys: [u32; 4],
    /// Mean wind plus gusts, m/s.
    pub wind: [f32; 4],
    /// The frozen turbulence field's shift, m (`WorldStep::shift`).
    pub shift: [f32; 4],
    /// The mean wind as measured, m/s (`World::mean`; the profile scales it).
    pub mean: [f32; 4],
    /// Common position error, m.
    pub common_error: [f32; 4],
    /// The event under way: its recursion `(a, b)`, its sigma (m) and 1 at its first step.
    pub event: [f32; 4],
    /// Its common part, m.
    pub event_common: [f32; 4],
}

/// One drone's world state (`WorldState`, src/world/step.rs `DroneWorld`); the held
/// turbulence is packed in `(wind[3], noise[3], z[3])`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuWorld {
    /// Wind at the drone, held over the period, m/s.
    pub wind: [f32; 4],
    /// Its position error, m.
    pub noise: [f32; 4],
    /// Integrator state z, m/s.
    pub z: [f32; 4],
    /// Its held rate, m/s².
    pub z_rate: [f32; 4],
}

/// Step counter (`Counter`): index within the submit and global index of its first step.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuCounter {
    /// Step within the current submit.
    pub k: u32,
    /// Global index of the submit's first step.
    pub first: u32,
    /// Padding.
    pub _pad: [u32; 2],
}

/// One drone's state (`State`); see `shaders/common.wgsl` for the packing per vehicle.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct GpuState {
    /// Fixed-wing (x, y, z, psi) high parts; multirotor (p, 0).
    pub a: [f32; 4],
    /// Fixed-wing (V, omega, w, psi_c - psi); multirotor (v, 0).
    pub b: [f32; 4],
    /// Fixed-wing (V_c, psidot_c, w_c, 0); multirotor (thrust, 0).
    pub c: [f32; 4],
    /// Low parts of the position and heading (double-floats `a + lo`).
    pub lo: [f32; 4],
    /// Multirotor setpoint position error `p_sp - p` (fixed-wing: zero).
    pub eps_p: [f32; 4],
    /// Multirotor setpoint velocity error `v_sp - v` (fixed-wing: zero).
    pub eps_v: [f32; 4],
    /// Multirotor velocity integrator (fixed-wing: zero).
    pub vel_int: [f32; 4],
}

/// Splits an f64 into a double-float `(hi, lo)` of f32s.
pub fn split(x: f64) -> (f32, f32) {
    let hi = x as f32;
    (hi, (x - hi as f64) as f32)
}

/// A position (relative to the origin) as double-float high and low parts.
pub fn split3(v: glam::DVec3) -> ([f32; 4], [f32; 4]) {
    let (x, y, z) = (split(v.x), split(v.y), split(v.z));
    ([x.0, y.0, z.0, 0.0], [x.1, y.1, z.1, 0.0])
}

/// One drone's errors (`DroneError`), with sin/cos psi in `e[3]`, `edot[3]`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuDroneError {
    /// Control-point error, m.
    pub e: [f32; 4],
    /// Its rate, m/s.
    pub edot: [f32; 4],
    /// Body error, m.
    pub eb: [f32; 4],
    /// Feed-forward, m/s².
    pub hddot_d: [f32; 4],
}

/// A share of a step's reductions (`Partial`), and a step's record.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuPartial {
    /// Sum of `H_d` shares.
    pub h_d: f32,
    /// `sum |edot||delta|`.
    pub edot_delta: f32,
    /// Max squared body error, m².
    pub e_max_sq: f32,
    /// Sum of squared body errors, m².
    pub e_sq_sum: f32,
    /// Max squared cohesion error, m².
    pub cohesion_sq: f32,
    /// Sum of command rates.
    pub cmd_rate_sum: f32,
    /// Sum of their squares.
    pub cmd_rate_sq_sum: f32,
    /// Rounding allowance of `H_d`.
    pub h_round: f32,
    /// Saturated drones.
    pub saturated: u32,
    /// Lowest non-finite drone index, `u32::MAX` when none.
    pub nonfinite: u32,
    /// CSR entries whose link was down.
    pub dropped: u32,
    /// Drones that had not failed.
    pub healthy: u32,
    /// Drones whose command the safety filter changed.
    pub filtered: u32,
    /// Smallest barrier value, m/s (f32::MAX: none seen).
    pub barrier_min: f32,
    /// Padding to 16 bytes.
    pub _pad: [u32; 2],
}

const _: () = {
    assert!(std::mem::size_of::<GpuParams>() == 336);
    assert!(std::mem::size_of::<GpuFrame>() == 224 + 16 * (crate::reference::STAGGER_LEVELS - 1));
    assert!(std::mem::size_of::<GpuWorld>() == 64);
    assert!(std::mem::size_of::<GpuCounter>() == 16);
    assert!(std::mem::size_of::<GpuState>() == 112);
    assert!(std::mem::size_of::<GpuDroneError>() == 64);
    assert!(std::mem::size_of::<GpuPartial>() == 64);
};
