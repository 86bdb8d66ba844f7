//! The Htex walk: short walks land on geometrically adjacent surface points (world-space
//! distance), across edges and around vertices of any valence, stop at boundaries, and walking
//! back returns to the start.

use glam::{Vec2, Vec3};
use rand::{Rng, SeedableRng};
use shadel_htex::chart::{position, ChartPoint};
use shadel_htex::walk::walk;
use shadel_htex::{HalfedgeMesh, MeshOptions};
use shadel_scene::generate;

fn meshes() -> Vec<(&'static str, HalfedgeMesh)> {
    let build = |positions: &[Vec3], faces: Vec<Vec<u32>>| {
        HalfedgeMesh::build(positions, &faces, &MeshOptions::default()).0
    };
    let tris = |m: &shadel_scene::Mesh| m.triangles.iter().map(|t| t.to_vec()).collect::<Vec<_>>();
    let sphere = generate::sphere("s", 8, 16, |_| 1.0);
    let plane = generate::plane(4);
    let n = 1000u32;
    let mut fan = vec![Vec3::ZERO];
    fan.extend((0..n).map(|k| {
        let a = std::f32::consts::TAU * k as f32 / n as f32;
        Vec3::new(a.cos(), 0.0, -a.sin())
    }));
    let fan_faces = (0..n).map(|k| vec![0, 1 + k, 1 + (k + 1) % n]).collect();
    let blob = generate::blob(12);
    vec![
        ("sphere", build(&sphere.positions, tris(&sphere))),
        ("plane (open)", build(&plane.positions, tris(&plane))),
        ("valence 1000 (open)", build(&fan, fan_faces)),
        ("blob", build(&blob.positions, tris(&blob))),
    ]
}

fn max_leg(m: &HalfedgeMesh) -> f32 {
    (0..m.halfedge_count() as u32)
        .map(|h| (m.origin(h) - m.centroid(m.face(h))).length())
        .fold(0.0, f32::max)
}

#[test]
fn short_walks_land_nearby_and_walk_back() {
    let mut rng = rand::rngs::SmallRng::seed_from_u64(6);
    for (name, m) in meshes() {
        let leg = max_leg(&m);
        let (mut crossed, mut boundary, mut back_err) = (0, 0, 0.0f32);
        for _ in 0..3000 {
            let h = rng.gen_range(0..m.halfedge_count() as u32);
            let (a, b): (f32, f32) = (rng.gen(), rng.gen());
            let uv = if a + b > 1.0 { Vec2::new(1.0 - a, 1.0 - b) } else { Vec2::new(a, b) };
            let start = ChartPoint { h, uv };
            let delta = Vec2::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0))
                * rng.gen_range(0.0..0.6);
            let end = walk(&m, start, delta);
            let (ps, pe) = (position(&m, start), position(&m, end.point));
            // A walk of chart length |δ| moves at most |δ|·(longest leg)·√2 in space.
            let bound = delta.length() * leg * 1.5 + 1e-5;
            assert!(
                (pe - ps).length() <= bound,
                "{name}: walked {} for δ {delta} (bound {bound})",
                (pe - ps).length()
            );
            let (u, v) = (end.point.uv.x, end.point.uv.y);
            assert!(
                u >= -1e-5 && v >= -1e-5 && u + v <= 1.0 + 1e-5,
                "{name}: ended outside its sub-triangle: {:?}",
                end.point
            );
            crossed += (end.crossings > 0) as u32;
            if end.hit_boundary {
                boundary += 1;
                continue;
            }
            let back = walk(&m, end.point, -end.direction);
            if !back.hit_boundary {
                back_err = back_err.max((position(&m, back.point) - ps).length() / leg);
            }
        }
        eprintln!("{name}: {crossed} of 3000 walks crossed charts, {boundary} stopped at a boundary, walk-back error {back_err:.1e} legs");
        assert!(crossed > 1000, "{name}: too few crossings to test anything");
        assert!(back_err < 1e-4, "{name}: walking back missed by {back_err} legs");
        assert_eq!(boundary > 0, name.contains("open"), "{name}: boundary stops");
    }
}

#[test]
fn crossing_an_edge_reaches_the_neighbouring_face() {
    let (_, m) = meshes().swap_remove(0);
    for h in 0..m.halfedge_count() as u32 {
        let t = m.twin(h);
        // From just inside the edge, straight across it.
        let start = ChartPoint { h, uv: Vec2::new(0.45, 0.45) };
        let end = walk(&m, start, Vec2::new(0.1, 0.1));
        assert_eq!(end.point.h, t, "halfedge {h}");
        assert_eq!(end.crossings, 1);
        // The mirrored point across the edge in the twin's chart.
        assert!((end.point.uv - Vec2::new(0.45, 0.45)).length() < 1e-5);
    }
}

#[test]
fn walking_around_a_vertex_of_valence_1000_stays_on_the_fan() {
    let (_, m) = meshes().swap_remove(2);
    // Start next to the centre vertex (v(h) = corner (1, 0) of its chart), walk a little.
    let h = (0..m.halfedge_count() as u32).find(|&h| m.vert[h as usize] == 0).unwrap();
    let centre = m.origin(h);
    let start = ChartPoint { h, uv: Vec2::new(0.95, 0.02) };
    let d0 = (position(&m, start) - centre).length();
    for k in 0..64 {
        let a = std::f32::consts::TAU * k as f32 / 64.0;
        let end = walk(&m, start, 0.05 * Vec2::new(a.cos(), a.sin()));
        let d = (position(&m, end.point) - centre).length();
        assert!(d <= d0 + 0.05 * max_leg(&m) * 1.5, "direction {k}: {d}");
    }
}
