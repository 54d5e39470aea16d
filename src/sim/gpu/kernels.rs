//! The WGSL kernels: sources (each kernel file is prepended with `shaders/common.wgsl`) and
//! their compute pipelines.

/// Shared structs and functions.
pub const COMMON: &str = include_str!("../../../shaders/common.wgsl");

/// The kernels, by the name of the CPU function each mirrors.
pub const KERNELS: [(&str, &str); 14] = [
    ("errors", include_str!("../../../shaders/errors.wgsl")),
    ("control", include_str!("../../../shaders/control.wgsl")),
    ("reduce", include_str!("../../../shaders/reduce.wgsl")),
    (
        "reduce_lanes",
        include_str!("../../../shaders/reduce_lanes.wgsl"),
    ),
    (
        "reduce_worlds",
        include_str!("../../../shaders/reduce_worlds.wgsl"),
    ),
    (
        "grid_clear",
        include_str!("../../../shaders/grid_clear.wgsl"),
    ),
    ("grid_scan", include_str!("../../../shaders/grid_scan.wgsl")),
    (
        "grid_scatter",
        include_str!("../../../shaders/grid_scatter.wgsl"),
    ),
    (
        "wake_count",
        include_str!("../../../shaders/wake_count.wgsl"),
    ),
    (
        "wake_scatter",
        include_str!("../../../shaders/wake_scatter.wgsl"),
    ),
    (
        "sample_count",
        include_str!("../../../shaders/sample_count.wgsl"),
    ),
    (
        "sample_scatter",
        include_str!("../../../shaders/sample_scatter.wgsl"),
    ),
    (
        "sample_near",
        include_str!("../../../shaders/sample_near.wgsl"),
    ),
    (
        "sample_reduce",
        include_str!("../../../shaders/sample_reduce.wgsl"),
    ),
];

/// The full WGSL source of kernel `name` (common part first).
pub fn source(name: &str) -> Option<String> {
    KERNELS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, body)| format!("{COMMON}\n{body}"))
}

/// The entry point of `control` on devices with subgroup operations (its workgroup fold in
/// one barrier; measured on lavapipe, `bench --kernels`: `control` 7-10 % faster).
pub const CONTROL_SUBGROUPS: &str = include_str!("../../../shaders/control_subgroups.wgsl");

/// The WGSL source of kernel `name` for a device with (`subgroups`) or without subgroup
/// operations: only `control` differs, its entry point replaced by `CONTROL_SUBGROUPS`.
pub fn source_for(name: &str, subgroups: bool) -> Option<String> {
    let src = source(name)?;
    if !(subgroups && name == "control") {
        return Some(src);
    }
    let at = src.rfind("@compute @workgroup_size(256)\nfn main(")?;
    Some(format!("{}\n{CONTROL_SUBGROUPS}", &src[..at]))
}

/// A compute pipeline for kernel `name` with its automatic bind group layout, its
/// pipeline-overridable constants set to `constants` (`VEHICLE`, `LAW`). Workgroup memory
/// is not zeroed first: every kernel that has some (`control`, `reduce`, `grid_scan`)
/// writes each invocation's own slot before its first barrier and reads only written slots.
pub fn pipeline(
    device: &wgpu::Device,
    name: &str,
    constants: &[(&str, f64)],
) -> wgpu::ComputePipeline {
    let subgroups = device.features().contains(wgpu::Features::SUBGROUP);
    let src = source_for(name, subgroups).expect("known kernel");
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(name),
        source: wgpu::ShaderSource::Wgsl(src.into()),
    });
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(name),
        layout: None,
        module: &module,
        entry_point: Some("main"),
        compilation_options: wgpu::PipelineCompilationOptions {
            constants,
            zero_initialize_workgroup_memory: false,
        },
        cache: None,
    })
}
