//! Robust halfedge meshes: every awkward input builds without panicking, is reported, keeps the
//! halfedge invariants, and stays seamless under the Htex filter.

use glam::Vec3;
use shadel_engine::htex::{verify::verify_mesh, HalfedgeMesh, MeshOptions, MeshReport};
use shadel_engine::scene::generate;

fn build(positions: &[Vec3], faces: &[Vec<u32>]) -> (HalfedgeMesh, MeshReport) {
    let (m, r) = HalfedgeMesh::build(positions, faces, &MeshOptions::default());
    m.check().unwrap_or_else(|e| panic!("invariant broken: {e}"));
    (m, r)
}

fn assert_seamless(m: &HalfedgeMesh, what: &str) {
    for (l, s) in verify_mesh(m, 2).iter().enumerate() {
        assert!(s.max <= 1e-4, "{what} level {l}: max discontinuity {}", s.max);
        assert!(s.max.is_finite() && s.mean.is_finite());
    }
}

fn tris(m: &shadel_engine::scene::Mesh) -> Vec<Vec<u32>> {
    m.triangles.iter().map(|t| t.to_vec()).collect()
}

#[test]
fn closed_sphere_has_no_boundary_and_one_component() {
    let s = generate::sphere("s", 8, 16, |_| 1.0);
    let (m, r) = build(&s.positions, &tris(&s));
    assert_eq!(
        (r.boundary_edges, r.non_manifold_edges, r.flipped_faces, r.components),
        (0, 0, 0, 1)
    );
    assert_eq!(m.edge_count() * 2, m.halfedge_count());
    // Euler characteristic of a sphere.
    assert_eq!(m.positions.len() as i64 - m.edge_count() as i64 + m.face_count() as i64, 2);
    assert_seamless(&m, "sphere");
}

#[test]
fn open_boundary() {
    let p = generate::plane(5);
    let (m, r) = build(&p.positions, &tris(&p));
    assert_eq!(r.boundary_edges, 4 * 5);
    assert!(m.twin.iter().filter(|&&t| t == u32::MAX).count() == 20);
    assert_seamless(&m, "plane");
}

#[test]
fn edge_with_four_faces_is_split_into_boundaries() {
    // Four triangles fanned around the edge (0,1).
    let positions = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z, Vec3::NEG_Y, Vec3::NEG_Z];
    let faces = vec![vec![0, 1, 2], vec![1, 0, 3], vec![0, 1, 4], vec![1, 0, 5]];
    let (m, r) = build(&positions, &faces);
    assert_eq!(r.non_manifold_edges, 1);
    assert_eq!(m.face_count(), 4);
    // Two pairs are twinned, nothing more.
    let paired = m.twin.iter().filter(|&&t| t != u32::MAX).count();
    assert_eq!(paired, 4);
    assert_seamless(&m, "4-face edge");
}

#[test]
fn vertex_of_valence_1000() {
    let n = 1000u32;
    let mut positions = vec![Vec3::ZERO];
    for k in 0..n {
        let a = std::f32::consts::TAU * k as f32 / n as f32;
        positions.push(Vec3::new(a.cos(), 0.0, -a.sin()));
    }
    let faces: Vec<Vec<u32>> = (0..n).map(|k| vec![0, 1 + k, 1 + (k + 1) % n]).collect();
    let (m, r) = build(&positions, &faces);
    assert_eq!(r.boundary_edges, n as usize);
    assert_eq!(m.vert.iter().filter(|&&v| v == 0).count(), n as usize);
    assert_seamless(&m, "valence 1000");
}

#[test]
fn slivers_of_aspect_1e5_are_kept_and_seamless() {
    // A strip of long thin triangles: height 1e-5 against length 1.
    let mut positions = Vec::new();
    for k in 0..=10 {
        positions.push(Vec3::new(k as f32 * 0.1, 0.0, 0.0));
        positions.push(Vec3::new(k as f32 * 0.1 + 0.05, 1e-5, 0.0));
    }
    let mut faces = Vec::new();
    for k in 0..10u32 {
        faces.push(vec![2 * k, 2 * k + 2, 2 * k + 1]);
        faces.push(vec![2 * k + 1, 2 * k + 2, 2 * k + 3]);
    }
    let (m, r) = build(&positions, &faces);
    assert_eq!((r.degenerate_faces, m.face_count()), (0, 20));
    assert_seamless(&m, "slivers");
}

#[test]
fn zero_area_and_duplicate_faces_are_dropped_and_reported() {
    let positions = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(2.0, 0.0, 0.0), Vec3::ONE];
    let faces = vec![
        vec![0, 1, 2],
        vec![0, 1, 3], // collinear: zero area
        vec![1, 1, 2], // repeated index
        vec![2, 0, 1], // duplicate of the first, rotated
        vec![1, 4, 2],
    ];
    let (m, r) = build(&positions, &faces);
    assert_eq!((r.degenerate_faces, r.duplicate_faces, m.face_count()), (2, 1, 2));
    // The duplicate maps to the kept face, with its own corner order.
    assert_eq!(m.source_face[3], m.source_face[0]);
    assert_ne!(m.source_corner[3], m.source_corner[0]);
    assert_eq!(m.source_face[1], u32::MAX);
    // Vertex 3 is only used by the dropped face.
    assert_eq!(r.isolated_vertices, 1);
    assert_seamless(&m, "dropped faces");
}

#[test]
fn flipped_faces_are_reoriented() {
    let s = generate::sphere("s", 6, 10, |_| 1.0);
    let mut faces = tris(&s);
    for f in faces.iter_mut().skip(1).step_by(3) {
        f.swap(1, 2);
    }
    let (m, r) = build(&s.positions, &faces);
    assert!(r.flipped_faces > 0);
    assert_eq!((r.boundary_edges, r.orientation_conflicts), (0, 0));
    // The BFS keeps the first face's orientation: everything else follows it.
    let (m0, _) = build(&s.positions, &tris(&s));
    assert_eq!(m.edge_count(), m0.edge_count());
    assert_seamless(&m, "reoriented sphere");
}

/// Two faces that run their shared edge the same way, kept as they are (no reorientation): the
/// edge cannot pair, so each side becomes a boundary edge of its own, and both halfedges count
/// as a conflict. A Möbius strip, which no orientation fixes, gets the same treatment at one
/// edge while the rest of its edges pair.
#[test]
fn edges_run_the_same_way_become_two_boundaries() {
    let positions = vec![Vec3::ZERO, Vec3::X, Vec3::Y, -Vec3::Y];
    let faces = vec![vec![0, 1, 2], vec![0, 1, 3]];
    let keep = MeshOptions { fix_orientation: false, ..Default::default() };
    let (m, r) = HalfedgeMesh::build(&positions, &faces, &keep);
    m.check().unwrap();
    assert_eq!((r.orientation_conflicts, r.boundary_edges, m.edge_count()), (2, 6, 6));
    assert!((0..6).all(|h| m.twin(h) == u32::MAX), "no halfedge pairs");
    // Reoriented, the same faces pair at the shared edge.
    let (m, r) = build(&positions, &faces);
    assert_eq!(
        (r.flipped_faces, r.orientation_conflicts, r.boundary_edges, m.edge_count()),
        (1, 0, 4, 5)
    );

    // A Möbius strip of 8 quads (16 triangles): one edge stays in conflict whichever way the
    // faces are turned.
    let n = 8u32;
    let mut positions = Vec::new();
    for i in 0..n {
        let a = i as f32 / n as f32 * std::f32::consts::TAU;
        let (w, t) = (0.3f32, a / 2.0);
        let c = Vec3::new(a.cos(), a.sin(), 0.0);
        let d = Vec3::new(a.cos() * t.cos(), a.sin() * t.cos(), t.sin()) * w;
        positions.extend([c - d, c + d]);
    }
    let mut faces = Vec::new();
    for i in 0..n {
        let (a0, a1) = (2 * i, 2 * i + 1);
        // The last quad joins the first one's rows swapped: the half twist.
        let (b0, b1) = if i + 1 == n { (1, 0) } else { (2 * i + 2, 2 * i + 3) };
        faces.push(vec![a0, b0, b1]);
        faces.push(vec![a0, b1, a1]);
    }
    let (m, r) = build(&positions, &faces);
    assert_eq!(r.orientation_conflicts, 2, "{r:?}");
    assert_eq!(r.non_manifold_edges, 0);
    // The strip's one boundary loop (2n edges) and the conflicted edge's two sides.
    assert_eq!(r.boundary_edges, 2 * n as usize + 2, "{r:?}");
    assert_eq!(m.edge_count(), 3 * 2 * n as usize / 2 + n as usize + 1, "{r:?}");
}

#[test]
fn unwelded_soup_welds_back_to_a_closed_mesh() {
    let s = generate::sphere("s", 6, 10, |_| 1.0);
    let mut positions = Vec::new();
    let mut faces = Vec::new();
    for t in &s.triangles {
        let base = positions.len() as u32;
        // Each corner its own vertex, jittered far below the weld tolerance.
        for (k, &v) in t.iter().enumerate() {
            positions.push(s.positions[v as usize] + Vec3::splat(1e-9 * k as f32));
        }
        faces.push(vec![base, base + 1, base + 2]);
    }
    let (m, r) = build(&positions, &faces);
    assert_eq!(r.welded_vertices, positions.len() - s.positions.len());
    assert_eq!((r.boundary_edges, r.components), (0, 1));
    assert_eq!(m.positions.len(), s.positions.len());
    // Without welding it stays a soup of separate triangles.
    let (_, r2) =
        HalfedgeMesh::build(&positions, &faces, &MeshOptions { weld: false, ..Default::default() });
    assert_eq!(r2.boundary_edges, 3 * faces.len());
    assert_seamless(&m, "welded soup");
}

#[test]
fn quads_and_ngons_are_triangulated() {
    let positions = vec![
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(2.0, 0.5, 0.0),
        Vec3::new(1.8, 1.4, 0.0),
        Vec3::new(1.5, 1.9, 0.0),
    ];
    let faces = vec![vec![0, 1, 2, 3], vec![1, 4, 5, 6, 2]];
    let (m, r) = build(&positions, &faces);
    assert_eq!((r.polygons_triangulated, m.face_count()), (2, 5));
    assert_eq!(r.non_manifold_edges, 0);
    assert_seamless(&m, "polygons");
}

#[test]
fn invalid_faces_never_panic() {
    let positions = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::splat(f32::NAN)];
    let faces = vec![vec![0, 1], vec![0, 1, 99], vec![0, 1, 3], vec![0, 1, 2]];
    let (m, r) = build(&positions, &faces);
    assert_eq!(r.invalid_faces, 2);
    assert_eq!(r.degenerate_faces, 1, "a NaN corner has no area");
    assert_eq!(m.face_count(), 1);
    let (m, r) = build(&[], &[]);
    assert_eq!((m.face_count(), r.faces), (0, 0));
}

#[test]
fn tiny_and_huge_scales_are_seamless() {
    for scale in [1e-4f32, 1e5] {
        let s = generate::blob(8);
        let positions: Vec<Vec3> = s.positions.iter().map(|p| *p * scale).collect();
        let (m, r) = build(&positions, &tris(&s));
        assert_eq!(r.boundary_edges, 0, "scale {scale}");
        assert_seamless(&m, &format!("blob ×{scale}"));
    }
}

#[test]
fn edge_words_carry_each_halfedges_edge_and_one_owner_per_edge() {
    let s = generate::sphere("s", 6, 12, |_| 1.0);
    let p = generate::plane(4);
    for (what, mesh) in [("sphere", &s), ("plane", &p)] {
        let (m, _) = build(&mesh.positions, &tris(mesh));
        let words = shadel_engine::scene_data::edge_words(&m).expect("few edges");
        assert_eq!(words.len(), m.halfedge_count(), "{what}");
        let mut owners = vec![0u32; m.edge_count()];
        for (h, &w) in words.iter().enumerate() {
            assert_eq!(w & 0x7fff_ffff, m.edge[h], "{what}: halfedge {h}'s edge");
            let owns = w >> 31 == 1;
            assert_eq!(owns, m.is_edge_owner(h as u32), "{what}: halfedge {h}'s owner flag");
            owners[m.edge[h] as usize] += u32::from(owns);
        }
        // The shaders read a quad's texels on its owner's side: exactly one halfedge per edge.
        assert!(owners.iter().all(|&n| n == 1), "{what}: an edge without exactly one owner");
    }
}
