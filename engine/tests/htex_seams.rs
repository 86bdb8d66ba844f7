//! The seamless filter is continuous across every edge, every centroid line and around every
//! vertex, at every level, on generated meshes (closed, open, high valence).

use glam::Vec3;
use shadel_engine::htex::{verify::verify_mesh, HalfedgeMesh, MeshOptions};
use shadel_engine::scene::generate;

fn halfedge(mesh: &shadel_engine::scene::Mesh) -> HalfedgeMesh {
    let faces: Vec<Vec<u32>> = mesh.triangles.iter().map(|t| t.to_vec()).collect();
    let (m, _) = HalfedgeMesh::build(&mesh.positions, &faces, &MeshOptions::default());
    m.check().unwrap();
    m
}

#[test]
fn generated_meshes_are_seamless_at_every_level() {
    for (name, mesh, log2) in [
        ("sphere", generate::sphere("sphere", 6, 12, |_| 1.0), 3),
        ("plane", generate::plane(4), 4),
        ("blob", generate::blob(10), 2),
    ] {
        let m = halfedge(&mesh);
        for (level, s) in verify_mesh(&m, log2).iter().enumerate() {
            eprintln!("{name} level {level}: max {:.3e} mean {:.3e} over {} pairs", s.max, s.mean, s.pairs);
            assert!(s.max <= 1e-4, "{name} level {level}: discontinuity {}", s.max);
        }
    }
    let _ = Vec3::ZERO;
}
