//! shadel-uv: UV-atlas layouts on the CPU, the parameterization of the os-uv baseline — charts
//! unwrapped or taken from the mesh's UVs and packed with gutters ([`charts`]), and a scene's
//! layout file (`*.uvl`) with its mip chain, per-level texel → surface tables and places in the
//! virtual texture ([`layout`]). It shares the virtual texture and the layout-file container with
//! `shadel-htex` and links no Vulkan: `shadel bake --param uv` is CPU work.
//!
//! ```
//! use shadel_uv::charts::{parameterize, UvOptions};
//! let plane = shadel_scene::generate::plane(4);
//! let atlas = parameterize(&plane, &UvOptions::default()).unwrap();
//! assert!(atlas.chart_count >= 1);
//! ```

pub mod charts;
pub mod layout;
