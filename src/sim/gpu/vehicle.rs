//! How each vehicle's f64 state and parameters map onto the GPU's f32 layout.

use super::layout::{split, split3, GpuParams, GpuState};
use crate::model::{FixedWing, FixedWingState, Multirotor, MultirotorState, Vehicle};
use glam::DVec3;

/// A vehicle the GPU backend can fly.
pub trait GpuVehicle: Vehicle + Clone {
    /// `Params.vehicle` in WGSL.
    const KIND: u32;
    /// Writes the vehicle's parameters.
    fn params(&self, p: &mut GpuParams);
    /// f64 state → f32 layout, positions relative to `origin`.
    fn to_gpu(s: &Self::State, origin: DVec3) -> GpuState;
    /// f32 layout → f64 state.
    fn from_gpu(g: &GpuState, origin: DVec3) -> Self::State;
}

impl GpuVehicle for FixedWing {
    const KIND: u32 = 0;

    fn params(&self, p: &mut GpuParams) {
        p.fw_k_v = self.k_v as f32;
        p.fw_k_psi = self.k_psi as f32;
        p.fw_k_omega = self.k_omega as f32;
        p.fw_k_z = self.k_z as f32;
        p.fw_v_min = self.v_min as f32;
        p.fw_v_max = self.v_max as f32;
        p.fw_a_max = self.a_max as f32;
        p.fw_climb_max = self.climb_max as f32;
        p.fw_hand = self.hand as f32;
    }

    /// Position and heading as double-floats; `psi_c` as the difference `psi_c - psi`.
    fn to_gpu(s: &FixedWingState, o: DVec3) -> GpuState {
        let (hi, mut lo) = split3(DVec3::new(s.x, s.y, s.z) - o);
        let (psi, psi_lo) = split(s.psi);
        lo[3] = psi_lo;
        GpuState {
            a: [hi[0], hi[1], hi[2], psi],
            b: [
                s.v as f32,
                s.omega as f32,
                s.w as f32,
                (s.psi_c - s.psi) as f32,
            ],
            c: [s.v_c as f32, s.psi_dot_c as f32, s.w_c as f32, 0.0],
            lo,
            ..Default::default()
        }
    }

    fn from_gpu(g: &GpuState, o: DVec3) -> FixedWingState {
        FixedWingState {
            x: g.a[0] as f64 + g.lo[0] as f64 + o.x,
            y: g.a[1] as f64 + g.lo[1] as f64 + o.y,
            z: g.a[2] as f64 + g.lo[2] as f64 + o.z,
            psi: g.a[3] as f64 + g.lo[3] as f64,
            v: g.b[0] as f64,
            omega: g.b[1] as f64,
            w: g.b[2] as f64,
            psi_c: g.a[3] as f64 + g.lo[3] as f64 + g.b[3] as f64,
            v_c: g.c[0] as f64,
            psi_dot_c: g.c[1] as f64,
            w_c: g.c[2] as f64,
        }
    }
}

fn v4(v: DVec3) -> [f32; 4] {
    [v.x as f32, v.y as f32, v.z as f32, 0.0]
}

fn d3(a: &[f32; 4]) -> DVec3 {
    DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64)
}

impl GpuVehicle for Multirotor {
    const KIND: u32 = 1;

    fn params(&self, p: &mut GpuParams) {
        let (en, g) = (&self.envelope, &self.gains);
        p.mr_tau = en.tau_s as f32;
        p.mr_v_max_h = en.v_max_h as f32;
        p.mr_v_up = en.v_up as f32;
        p.mr_v_down = en.v_down as f32;
        p.mr_t_max = en.thrust_max() as f32;
        p.mr_drag = en.drag_k() as f32;
        p.mr_tan_tilt = en.tilt_max_deg.to_radians().tan() as f32;
        p.mr_t_min = (en.thrust_min * en.thrust_max()) as f32;
        p.mr_xy_p = g.xy_p as f32;
        p.mr_z_p = g.z_p as f32;
        p.mr_xy_vel_p = g.xy_vel_p as f32;
        p.mr_xy_vel_i = g.xy_vel_i as f32;
        p.mr_xy_vel_d = g.xy_vel_d as f32;
        p.mr_z_vel_p = g.z_vel_p as f32;
        p.mr_z_vel_i = g.z_vel_i as f32;
        p.mr_z_vel_d = g.z_vel_d as f32;
    }

    /// The held thrust setpoint lives only within a step on the GPU: not carried.
    fn to_gpu(s: &MultirotorState, o: DVec3) -> GpuState {
        let (a, lo) = split3(s.p - o);
        GpuState {
            a,
            b: v4(s.v),
            c: v4(s.thrust),
            lo,
            eps_p: v4(s.eps_p),
            eps_v: v4(s.eps_v),
            vel_int: v4(s.vel_int),
        }
    }

    fn from_gpu(g: &GpuState, o: DVec3) -> MultirotorState {
        let thrust = d3(&g.c);
        MultirotorState {
            p: d3(&g.a) + d3(&g.lo) + o,
            v: d3(&g.b),
            thrust,
            eps_p: d3(&g.eps_p),
            eps_v: d3(&g.eps_v),
            vel_int: d3(&g.vel_int),
            thrust_sp: thrust,
            u_sp: DVec3::ZERO,
            pos_error: DVec3::ZERO,
        }
    }
}
