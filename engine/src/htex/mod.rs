//! Htex: per-halfedge textures (Barbier & Dupuy 2022) with the conventions of ARCHITECTURE §5 —
//! robust halfedge meshes ([`HalfedgeMesh`]), chart coordinates and transitions ([`chart`]),
//! texels and the seamless filter ([`HtexTexture`]), the atlas layout ([`atlas`]), baked layout
//! files ([`layout_file`]) and seam verification ([`verify`]).

pub mod atlas;
pub mod bake;
pub mod chart;
pub mod layout_file;
pub mod mesh;
pub mod texture;
pub mod verify;
pub mod walk;

pub use atlas::{auto_density, object_density, AtlasConfig, AtlasError, AtlasLayout, ObjectLayout};
pub use bake::{bake_scene, densities, DensityRule};
pub use chart::ChartPoint;
pub use layout_file::{BakedLayout, BakedObject, LayoutFileError};
pub use mesh::{HalfedgeMesh, MeshOptions, MeshReport, NONE};
pub use texture::{filter_bilinear, filter_trilinear, level_resolution, CreaseRule, HtexTexture, QuadHalf};
