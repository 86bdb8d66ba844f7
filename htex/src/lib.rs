//! shadel-htex: per-halfedge textures (Barbier & Dupuy 2022) on the CPU, with the conventions of
//! `docs/ARCHITECTURE.md` §5 — robust halfedge meshes ([`HalfedgeMesh`]), chart coordinates and
//! transitions ([`chart`]), texels and the seamless filter ([`HtexTexture`]), the atlas layout
//! ([`atlas`]), baking ([`bake`]) into layout files ([`layout_file`]), seam verification
//! ([`verify`]), and the virtual texture's model that the GPU kernels mirror
//! ([`virtual_texture`]). Nothing here links Vulkan: an asset pipeline or a build farm bakes and
//! verifies layouts with this crate and [`shadel_scene`] alone (`examples/bake.rs`).
//!
//! ```
//! use shadel_htex::{HalfedgeMesh, MeshOptions};
//! use glam::Vec3;
//! // Two triangles sharing an edge: one interior edge, four on the boundary.
//! let positions = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::ONE];
//! let (mesh, report) = HalfedgeMesh::build(&positions, &[[0u32, 1, 2], [2, 1, 3]], &MeshOptions::default());
//! assert_eq!((mesh.face_count(), mesh.edge_count(), report.boundary_edges), (2, 5, 4));
//! ```

pub mod atlas;
pub mod bake;
pub mod chart;
pub mod layout_file;
pub mod mesh;
pub mod texture;
pub use shadel_scene::union_find;
pub mod verify;
pub mod virtual_texture;
pub mod walk;

pub use atlas::{auto_density, object_density, AtlasConfig, AtlasError, AtlasLayout, ObjectLayout};
pub use bake::{bake_scene, densities, DensityRule};
pub use chart::ChartPoint;
pub use layout_file::{BakedLayout, BakedObject, LayoutFileError};
pub use mesh::{HalfedgeMesh, MeshOptions, MeshReport, NONE};
pub use texture::{
    filter_bilinear, filter_trilinear, level_resolution, CreaseRule, HtexTexture, QuadHalf,
};
