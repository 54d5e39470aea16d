//! Every WGSL kernel parses and validates with naga (no adapter needed), and the structs
//! shared with Rust have exactly naga's layout (size and member offsets).

use std::mem::{offset_of, size_of};
use swarmlight::render::layout::{PostUniform, ViewUniform};
use swarmlight::sim::gpu::kernels::{source, KERNELS};
use swarmlight::sim::gpu::layout::*;

fn module(name: &str) -> naga::Module {
    let src = match name {
        "sprites" => swarmlight::render::SPRITES_WGSL.to_string(),
        "tonemap" => swarmlight::render::TONEMAP_WGSL.to_string(),
        _ => source(name).unwrap(),
    };
    let m = naga::front::wgsl::parse_str(&src)
        .unwrap_or_else(|e| panic!("{name}.wgsl: {}", e.emit_to_string(&src)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&m)
    .unwrap_or_else(|e| panic!("{name}.wgsl does not validate: {e:?}"));
    m
}

/// `control`'s entry point for devices with subgroup operations validates with them.
#[test]
fn the_subgroup_control_kernel_validates() {
    let src = swarmlight::sim::gpu::kernels::source_for("control", true).unwrap();
    assert!(
        src.contains("subgroupAdd"),
        "the subgroup entry point is in"
    );
    assert_eq!(src.matches("fn main(").count(), 1, "one entry point");
    let m = naga::front::wgsl::parse_str(&src)
        .unwrap_or_else(|e| panic!("control (subgroups): {}", e.emit_to_string(&src)));
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::SUBGROUP,
    )
    .subgroup_stages(naga::valid::ShaderStages::COMPUTE)
    .subgroup_operations(naga::valid::SubgroupOperationSet::ARITHMETIC)
    .validate(&m)
    .unwrap_or_else(|e| panic!("control (subgroups) does not validate: {e:?}"));
}

#[test]
fn every_kernel_validates() {
    for (name, _) in KERNELS {
        module(name);
    }
    module("sprites");
    module("tonemap");
}

/// (size, member offsets) of WGSL struct `name` as naga lays it out.
fn wgsl_layout(m: &naga::Module, name: &str) -> (u32, Vec<(String, u32)>) {
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(m.to_ctx()).unwrap();
    for (handle, ty) in m.types.iter() {
        if ty.name.as_deref() == Some(name) {
            if let naga::TypeInner::Struct { members, .. } = &ty.inner {
                let offsets = members
                    .iter()
                    .map(|mm| (mm.name.clone().unwrap_or_default(), mm.offset))
                    .collect();
                return (layouter[handle].size, offsets);
            }
        }
    }
    panic!("struct {name} not in the WGSL");
}

macro_rules! check {
    ($m:expr, $wgsl:literal, $rust:ty, [$($field:ident),*]) => {{
        let (size, offsets) = wgsl_layout($m, $wgsl);
        assert_eq!(size as usize, size_of::<$rust>(), "size of {}", $wgsl);
        for (name, off) in &offsets {
            if name.starts_with('_') {
                continue;
            }
            let rust_off = match name.as_str() {
                $(stringify!($field) => offset_of!($rust, $field),)*
                other => panic!("{}.{other} has no Rust twin", $wgsl),
            };
            assert_eq!(*off as usize, rust_off, "offset of {}.{name}", $wgsl);
        }
    }};
}

#[test]
fn shared_structs_match_naga_layouts() {
    let m = module("control");
    check!(
        &m,
        "Params",
        GpuParams,
        [
            n,
            vehicle,
            law,
            n_groups,
            dt,
            kp_h,
            kp_v,
            kc_h,
            kc_v,
            r_along,
            r_cross,
            r_z,
            kd,
            pinning,
            fw_k_v,
            fw_k_psi,
            fw_k_omega,
            fw_k_z,
            fw_v_min,
            fw_v_max,
            fw_a_max,
            fw_climb_max,
            fw_hand,
            mr_tau,
            mr_v_max_h,
            mr_v_up,
            mr_v_down,
            mr_t_max,
            eps,
            one,
            ki,
            mr_drag,
            seed,
            world,
            noise_a,
            noise_b,
            noise_sigma,
            link_p,
            link_gb,
            link_bg,
            profile_alpha,
            profile_measured_at_m,
            ground_z,
            fall_drag,
            shift_e_x,
            shift_e_y,
            shift_e_z,
            shift_s_x,
            shift_s_y,
            shift_s_z,
            shift_z_x,
            shift_z_y,
            shift_z_z,
            turb_every,
            cbf_d,
            cbf_r,
            cbf_a,
            cbf_gamma,
            grid_mask,
            mr_tan_tilt,
            mr_t_min,
            mr_xy_p,
            mr_z_p,
            mr_xy_vel_p,
            mr_xy_vel_i,
            mr_xy_vel_d,
            mr_z_vel_p,
            mr_z_vel_i,
            mr_z_vel_d,
            ki_range,
            worlds,
            nnz,
            world_groups,
            wake_cell,
            wake_u0,
            wake_zc,
            wake_r0,
            wake_z_end,
            wake_spread,
            cbf_zs,
            energy_induced,
            energy_parasite,
            energy_climb,
            energy_avionics
        ]
    );
    check!(
        &m,
        "Frame",
        GpuFrame,
        [
            p,
            p_lo,
            v,
            a,
            j,
            rot,
            blend,
            keys,
            wind,
            shift,
            mean,
            common_error,
            event,
            event_common
        ]
    );
    check!(&m, "WorldState", GpuWorld, [wind, noise, z, z_rate]);
    check!(&m, "Counter", GpuCounter, [k, first]);
    check!(&m, "State", GpuState, [a, b, c, lo, eps_p, eps_v, vel_int]);
    check!(&m, "DroneError", GpuDroneError, [e, edot, eb, hddot_d]);
    let sprites = module("sprites");
    check!(
        &sprites,
        "View",
        ViewUniform,
        [view_proj, size, sprite, n, stride, hi, lo]
    );
    check!(
        &module("tonemap"),
        "Post",
        PostUniform,
        [inv_view_proj, camera, size, sky_top, sky_horizon, ground]
    );
    check!(
        &m,
        "Partial",
        GpuPartial,
        [
            h_d,
            edot_delta,
            e_max_sq,
            e_sq_sum,
            cohesion_sq,
            cmd_rate_sum,
            cmd_rate_sq_sum,
            h_round,
            saturated,
            nonfinite,
            dropped,
            healthy,
            filtered,
            barrier_min
        ]
    );
    // The sample's structs (src/sim/gpu/sampler.rs).
    use swarmlight::sim::gpu::sampler::*;
    let near = module("sample_near");
    check!(
        &near,
        "SampleParams",
        GpuSampleParams,
        [hint_i, hint_j, cap, kinematics, step]
    );
    check!(&near, "Pick", GpuPick, [hi, lo, i, j]);
    check!(
        &near,
        "SamplePartial",
        GpuSamplePartial,
        [pair, top, bottom, speed_h, climb, descent, accel, moved]
    );
    let reduce = module("sample_reduce");
    check!(
        &reduce,
        "SampleResult",
        GpuSampleResult,
        [part, states, winds]
    );
}
