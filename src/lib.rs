//! shadel: object-space shading on a virtualized per-halfedge texture (Htex) with ReSTIR GI.
//!
//! This facade re-exports the workspace crates: [`engine`] (GPU context, scenes, passes) and
//! [`rg`] (the render graph). See `README.md` and `docs/ARCHITECTURE.md` for the picture.
//!
//! ```no_run
//! use shadel::engine::{gpu::{GpuConfig, GpuContext}, scene::Scene};
//! let ctx = GpuContext::new(&GpuConfig::from_env()).unwrap();
//! let scene = Scene::load("scenes/cornell.toml").unwrap();
//! println!("{} on {}", scene.name, ctx.report().name);
//! ```

pub use shadel_engine as engine;
pub use shadel_rg as rg;
