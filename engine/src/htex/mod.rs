//! Htex: per-halfedge textures (Barbier & Dupuy 2022) with the conventions of DESIGN §5 —
//! robust halfedge meshes ([`HalfedgeMesh`]), chart coordinates and transitions ([`chart`]),
//! texels and the seamless filter ([`HtexTexture`]), seam verification ([`verify`]).

pub mod chart;
pub mod mesh;
pub mod texture;
pub mod verify;

pub use chart::ChartPoint;
pub use mesh::{HalfedgeMesh, MeshOptions, MeshReport, NONE};
pub use texture::{filter_bilinear, filter_trilinear, level_resolution, HtexTexture};
