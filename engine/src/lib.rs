//! shadel-engine: object-space shading on a virtualized per-halfedge texture.
//!
//! Modules (the design: `docs/ARCHITECTURE.md`):
//! - [`options`]: every render option ([`options::RenderOptions`]) and the one type the CLI, the
//!   suites and the viewer change them through ([`options::RenderOverrides`]).
//! - [`render`]: the frame plan and graph, and the [`render::Renderer`] that runs any method on
//!   its own device or an engine's.
//! - [`method`]: what every method's nodes share with the frame (inputs, outputs, phases).
//! - [`object_space`] (the frame both os-htex and os-uv run), [`os_htex`], [`os_uv`], [`ss_restir`],
//!   [`pt`]: the methods; each declares its nodes into the frame graph.
//! - [`report`]: one report (accumulation, warm-up-free means, `stats.json`) for every method.
//! - [`scene_data`]: the scene on the GPU (set 1) and the optional Htex tables (set 2).
//! - [`frame`]: the per-frame push constants, flags, stats words and argument layout shared with GLSL.
//! - [`gpu`]: every `unsafe` Vulkan call (device, memory, acceleration structures, pipelines).
//! - [`scene`] (the `shadel-scene` crate): scenes (TOML), meshes (OBJ, glTF, generators), cameras.
//! - [`htex`] (the `shadel-htex` crate), [`virtual_texture`]: per-halfedge textures, atlas
//!   layouts, the virtual texture's CPU model; [`uv`] (the `shadel-uv` crate): os-uv's UV charts
//!   and layout files.
//! - [`accel`]: Morton ordering of triangles and instances, and the BLAS/TLAS.
//! - [`raster`]: rasterized primary visibility, the frame's first nodes (no primary rays).
//! - [`visibility`]: the standalone primary-ray visibility pass.
//! - [`reference`](mod@reference): CPU twins (obvhs) of GPU passes and the CPU path tracer.
//! - [`shaders`], [`test_shaders`]: the embedded SPIR-V of `shaders_glsl/*.comp` and `shaders_glsl/test/`.

pub mod accel;
pub mod frame;
pub mod gpu;
pub mod method;
pub mod object_space;
pub mod options;
pub mod os_htex;
pub mod os_uv;
pub mod pt;
pub mod raster;
pub mod reference;
pub mod render;
pub mod report;
pub mod scene_data;
pub mod shading;
pub mod ss_restir;
pub mod visibility;

// The CPU crates below the engine, under the names the engine's users have always had.
pub use shadel_htex as htex;
pub use shadel_htex::{union_find, virtual_texture};
pub use shadel_scene as scene;
pub use shadel_scene::{atomic_file, hashing};
pub use shadel_uv as uv;

/// The render graph crate, for users of the engine (`shadel graph`, custom graphs).
pub use shadel_rg as rg;

/// SPIR-V of every production shader in `shaders_glsl/` (compute, and the raster's vertex and fragment), compiled by the build script.
pub mod shaders {
    include!(concat!(env!("OUT_DIR"), "/shaders.rs"));
}

/// SPIR-V of the kernels in `shaders_glsl/test/`, which exist only to test GPU code against its
/// Rust twin (never part of a frame graph).
pub mod test_shaders {
    include!(concat!(env!("OUT_DIR"), "/test_shaders.rs"));
}
