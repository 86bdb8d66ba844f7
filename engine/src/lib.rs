//! shadel-engine: object-space shading on a virtualized per-halfedge texture.
//!
//! Modules:
//! - [`gpu`]: every `unsafe` Vulkan call (device, memory, acceleration structures, pipelines).
//! - [`scene`]: scenes (TOML), meshes (OBJ, generators), cameras.
//! - [`accel`]: Morton ordering of triangles and instances, and the GPU scene (BLAS/TLAS).
//! - [`visibility`]: the primary-ray visibility pass.
//! - [`reference`]: CPU twins (obvhs) of GPU passes.
//! - [`shaders`]: the embedded SPIR-V of `shaders_glsl/*.comp`.

pub mod accel;
pub mod frame;
pub mod gpu;
pub mod htex;
pub mod os_htex;
pub mod pt;
pub mod reference;
pub mod render;
pub mod report;
pub mod scene;
pub mod scene_data;
pub mod shading;
pub mod virtual_texture;
pub mod visibility;

/// The render graph crate, for users of the engine (`shadel graph`, custom graphs).
pub use shadel_rg as rg;

/// SPIR-V of every production compute shader in `shaders_glsl/`, compiled by the build script.
pub mod shaders {
    include!(concat!(env!("OUT_DIR"), "/shaders.rs"));
}

/// SPIR-V of the kernels in `shaders_glsl/test/`, which exist only to test GPU code against its
/// Rust twin (never part of a frame graph).
pub mod test_shaders {
    include!(concat!(env!("OUT_DIR"), "/test_shaders.rs"));
}
