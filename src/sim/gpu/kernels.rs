//! The WGSL kernels: sources (each kernel file is prepended with `shaders/common.wgsl`) and
//! their compute pipelines; [`TWINS`], each shader's CPU twin.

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

/// The constants the kernels share with Rust, by their WGSL names: Rust's values, written
/// into every kernel's source ahead of `common.wgsl` ([`shared_header`]), so the two sides
/// cannot part (`tests::no_shader_defines_a_shared_constant` keeps the WGSL from defining
/// its own).
pub fn shared() -> Vec<(&'static str, Shared)> {
    use super::{law_ids, world_bits, LANE, WORKGROUP};
    use crate::model::{FixedWing, Multirotor};
    use Shared::U32;
    vec![
        (
            "VEHICLE_FIXED_WING",
            U32(<FixedWing as super::vehicle::GpuVehicle>::KIND),
        ),
        (
            "VEHICLE_MULTIROTOR",
            U32(<Multirotor as super::vehicle::GpuVehicle>::KIND),
        ),
        ("LAW_PH", U32(law_ids::PH)),
        ("LAW_CB", U32(law_ids::CB)),
        ("WG", U32(WORKGROUP)),
        ("LANE", U32(LANE)),
        ("WORLD_TURBULENCE", U32(world_bits::TURBULENCE)),
        ("WORLD_POSITION", U32(world_bits::POSITION)),
        ("WORLD_FAILURES", U32(world_bits::FAILURES)),
        ("WORLD_LINKS", U32(world_bits::LINKS)),
        ("WORLD_BURSTS", U32(world_bits::BURSTS)),
        ("WORLD_FILTER", U32(world_bits::FILTER)),
        ("WORLD_DOWNWASH", U32(world_bits::DOWNWASH)),
        ("GRAVITY", Shared::F32(crate::world::GRAVITY as f32)),
    ]
}

/// A shared constant's value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shared {
    /// A `u32`.
    U32(u32),
    /// An `f32`.
    F32(f32),
}

/// The WGSL declarations of [`shared`].
pub fn shared_header() -> String {
    let mut h = String::from("// Generated from Rust (src/sim/gpu/kernels.rs `shared`).\n");
    for (name, v) in shared() {
        h += &match v {
            Shared::U32(x) => format!("const {name}: u32 = {x}u;\n"),
            Shared::F32(x) => format!("const {name}: f32 = {x:?};\n"),
        };
    }
    h
}

/// The full WGSL source of kernel `name` (the shared constants, the common part, then it).
pub fn source(name: &str) -> Option<String> {
    KERNELS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, body)| format!("{}{COMMON}\n{body}", shared_header()))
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

/// Where a shader's CPU twin lives, the function that computes the same thing with the same
/// names and order, or why it has none.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Twin {
    /// The file and the function.
    Cpu(&'static str, &'static str),
    /// No twin, and why.
    None(&'static str),
}

/// Every shader in `shaders/` (by file name; `common.wgsl` is not a kernel) and its twin. Each
/// shader's header says the same in its `// Twin:` line; `tests::every_shader_has_its_twin`
/// checks both, and that the function exists.
pub const TWINS: [(&str, Twin); 18] = [
    ("errors", Twin::Cpu("src/sim/cpu/errors.rs", "errors")),
    ("control", Twin::Cpu("src/sim/cpu/control.rs", "control")),
    ("control_subgroups", Twin::Cpu("src/sim/cpu/control.rs", "control")),
    ("reduce", Twin::Cpu("src/sim/cpu/mod.rs", "reduce_step")),
    ("reduce_lanes", Twin::Cpu("src/sim/cpu/mod.rs", "reduce_step")),
    ("reduce_worlds", Twin::Cpu("src/sim/cpu/mod.rs", "reduce_step")),
    ("grid_clear", Twin::Cpu("src/control/cbf.rs", "build")),
    ("grid_scan", Twin::Cpu("src/control/cbf.rs", "build")),
    ("grid_scatter", Twin::Cpu("src/control/cbf.rs", "build")),
    ("wake_count", Twin::Cpu("src/sim/cpu/mod.rs", "wake_sources")),
    ("wake_scatter", Twin::Cpu("src/sim/cpu/mod.rs", "wake_sources")),
    ("sample_count", Twin::Cpu("src/sim/cpu/sampling.rs", "sample_now")),
    ("sample_scatter", Twin::Cpu("src/sim/cpu/sampling.rs", "sample_now")),
    ("sample_near", Twin::Cpu("src/sim/cpu/sampling.rs", "sample_now")),
    ("sample_reduce", Twin::Cpu("src/sim/cpu/sampling.rs", "sample_now")),
    ("tonemap", Twin::Cpu("src/render/mod.rs", "background")),
    (
        "plain",
        Twin::None(
            "bench's GPU baseline, the plainest fixed-wing step; what it is measured against is the full step, not a CPU function",
        ),
    ),
    (
        "sprites",
        Twin::None(
            "the glow is drawn on the GPU only; src/render/mod.rs is its host driver, and the frames tests check the sprites where they land",
        ),
    ),
];

#[cfg(test)]
mod tests {
    use super::{shared, Twin, KERNELS, TWINS};

    /// No shader declares a constant of [`shared`] itself (it would shadow Rust's value or
    /// fail to compile), and every shared constant is read by some shader.
    #[test]
    fn no_shader_defines_a_shared_constant() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut all = String::new();
        for e in std::fs::read_dir(root.join("shaders")).unwrap() {
            let p = e.unwrap().path();
            let src = std::fs::read_to_string(&p).unwrap();
            for (name, _) in shared() {
                assert!(
                    !src.contains(&format!("const {name}:")),
                    "{} declares {name}: it comes from Rust",
                    p.display()
                );
            }
            all += &src;
        }
        for (name, _) in shared() {
            assert!(all.contains(name), "no shader reads {name}");
        }
    }

    /// Every shader file is in [`TWINS`] once, its header's `// Twin:` line says the same,
    /// each named function exists in its file, and every kernel of [`KERNELS`] is a shader.
    #[test]
    fn every_shader_has_its_twin() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut files: Vec<String> = std::fs::read_dir(root.join("shaders"))
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .filter(|f| f.ends_with(".wgsl") && f != "common.wgsl")
            .collect();
        files.sort();
        let mut listed: Vec<String> = TWINS.iter().map(|(n, _)| format!("{n}.wgsl")).collect();
        listed.sort();
        assert_eq!(files, listed, "shaders/ against TWINS");
        for (name, twin) in TWINS {
            let src = std::fs::read_to_string(root.join(format!("shaders/{name}.wgsl"))).unwrap();
            let head = src
                .lines()
                .find(|l| l.starts_with("// Twin:"))
                .unwrap_or_else(|| panic!("shaders/{name}.wgsl has no `// Twin:` line"));
            match twin {
                Twin::Cpu(file, function) => {
                    assert_eq!(
                        head,
                        format!("// Twin: {file} `{function}` (src/sim/gpu/kernels.rs TWINS)."),
                        "{name}"
                    );
                    let rust = std::fs::read_to_string(root.join(file)).unwrap();
                    assert!(
                        rust.contains(&format!("fn {function}("))
                            || rust.contains(&format!("fn {function}<")),
                        "{file} has no fn {function}"
                    );
                }
                Twin::None(why) => {
                    assert!(!why.is_empty());
                    assert_eq!(
                        head,
                        format!("// Twin: none: {why} (src/sim/gpu/kernels.rs TWINS)."),
                        "{name}"
                    );
                }
            }
        }
        for (k, _) in KERNELS {
            assert!(TWINS.iter().any(|(n, _)| *n == k), "kernel {k}");
        }
    }
}
