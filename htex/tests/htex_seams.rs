//! The seamless filter is continuous across every edge, every centroid line and around every
//! vertex, at every level, on generated meshes (closed, open, high valence).

use glam::Vec3;
use shadel_htex::{verify::verify_mesh, HalfedgeMesh, MeshOptions};
use shadel_scene::generate;

fn halfedge(mesh: &shadel_scene::Mesh) -> HalfedgeMesh {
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
            eprintln!(
                "{name} level {level}: max {:.3e} mean {:.3e} over {} pairs",
                s.max, s.mean, s.pairs
            );
            assert!(s.max <= 1e-4, "{name} level {level}: discontinuity {}", s.max);
        }
    }
    let _ = Vec3::ZERO;
}

/// Two triangles folded by 90° along their shared edge, face A's texels 1 and face B's 0: across
/// the crease each face reads only its own texels (A exactly 1, B exactly 0 everywhere, at every
/// level); the plain seamless filter blends the two near the fold.
#[test]
fn the_crease_aware_filter_does_not_blend_across_a_fold() {
    use glam::{Vec2, Vec4};
    use shadel_htex::chart::{quad_to_halfedge, ChartPoint};
    use shadel_htex::texture::{face_charts, filter_taps};
    use shadel_htex::{CreaseRule, HtexTexture};
    let positions = [Vec3::ZERO, Vec3::X, Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 0.0, 1.0)];
    // A = (0, 1, 2) in the z = 0 plane, B = (1, 0, 3) in the y = 0 plane, sharing edge 0–1.
    let (m, _) = HalfedgeMesh::build(
        &positions,
        &[vec![0, 1, 2], vec![1, 0, 3]],
        &MeshOptions { weld: false, ..Default::default() },
    );
    m.check().unwrap();
    let face_a = m.face_source.iter().position(|&s| s == 0).unwrap() as u32;
    let base_log2 = 3;
    let mut tex = HtexTexture::bake(&m, base_log2, |_| Vec4::ZERO);
    for l in 0..tex.levels.len() as u32 {
        let r = tex.resolution(l);
        for e in 0..m.edge_count() as u32 {
            for j in 0..r {
                for i in 0..r {
                    let xy = Vec2::new((i as f32 + 0.5) / r as f32, (j as f32 + 0.5) / r as f32);
                    let on_a = m.face(quad_to_halfedge(&m, e, xy).h) == face_a;
                    tex.levels[l as usize][((e * r + j) * r + i) as usize] =
                        Vec4::splat(if on_a { 1.0 } else { 0.0 });
                }
            }
        }
    }
    let mut blended = 0;
    for l in 0..tex.levels.len() as u32 {
        for h in 0..m.halfedge_count() as u32 {
            for k in 0..64 {
                let uv = Vec2::new((k % 8) as f32 + 0.5, (k / 8) as f32 + 0.5) / 8.0;
                if uv.x + uv.y >= 1.0 {
                    // On the edge itself (a measure-zero set both faces share) a face with no
                    // tap in its own half reads both, like the smooth filter: never black.
                    let p = ChartPoint { h, uv: uv / (uv.x + uv.y) };
                    let charts = face_charts(&m, CreaseRule::from_degrees(45.0), p);
                    assert!(
                        filter_taps(&m, &charts, tex.resolution(l)).iter().count() > 0,
                        "level {l}, halfedge {h}: no tap on the edge"
                    );
                    continue;
                }
                let p = ChartPoint { h, uv };
                let want = if m.face(h) == face_a { 1.0 } else { 0.0 };
                let got = tex.sample(&m, CreaseRule::from_degrees(45.0), l, p).x;
                assert_eq!(got, want, "level {l}, halfedge {h}, uv {uv}");
                if (tex.sample(&m, CreaseRule::SMOOTH, l, p).x - want).abs() > 0.01 {
                    blended += 1;
                }
            }
        }
    }
    assert!(blended > 0, "the plain filter blends across the fold");
    // At 45° a 90° fold is a crease; at 135° it is not.
    assert!(
        CreaseRule::from_degrees(45.0).is_crease(Vec3::Z, Vec3::Y)
            && !CreaseRule::from_degrees(135.0).is_crease(Vec3::Z, Vec3::Y)
    );
}

/// The seam check's per-chart filter (`FaceFilter`, quads looked up once per chart) gives the
/// plain filter's values bit for bit, at random points of every chart, on every level, smooth
/// and with creases, on a closed, an open and a folded mesh, points on edges and corners included.
#[test]
fn face_filter_equals_the_filter_bit_for_bit() {
    use glam::{Vec2, Vec4};
    use rand::{Rng, SeedableRng};
    use shadel_htex::chart::ChartPoint;
    use shadel_htex::texture::FaceFilter;
    use shadel_htex::verify::smooth_random;
    use shadel_htex::{CreaseRule, HtexTexture};
    let mut rng = rand::rngs::SmallRng::seed_from_u64(5);
    let mut compared = 0;
    for (mesh, log2) in [
        (generate::sphere("sphere", 5, 9, |_| 1.0), 3),
        (generate::plane(3), 2),
        (generate::blob(6), 3),
    ] {
        let m = halfedge(&mesh);
        let a = HtexTexture::bake(&m, log2, |p| p.extend(1.0));
        let b = HtexTexture::bake(&m, log2, smooth_random(3, 2.0));
        for crease in [CreaseRule::SMOOTH, CreaseRule::from_degrees(20.0)] {
            for level in 0..a.levels.len() as u32 {
                for _ in 0..3000 {
                    let h = rng.gen_range(0..m.halfedge_count() as u32);
                    // Interior points, points on the chart's edges and its corners.
                    let uv = match rng.gen_range(0..4) {
                        0 => Vec2::new(0.0, rng.gen()),
                        1 => [Vec2::ZERO, Vec2::X, Vec2::Y][rng.gen_range(0..3)],
                        2 => {
                            let x: f32 = rng.gen();
                            Vec2::new(x, 1.0 - x)
                        }
                        _ => {
                            let (u, v): (f32, f32) = (rng.gen(), rng.gen());
                            if u + v > 1.0 {
                                Vec2::new(1.0 - u, 1.0 - v)
                            } else {
                                Vec2::new(u, v)
                            }
                        }
                    };
                    let want = [&a, &b].map(|t| t.sample(&m, crease, level, ChartPoint { h, uv }));
                    let got = FaceFilter::new([&a, &b], &m, crease, level, h).sample(uv);
                    for (g, w) in got.iter().zip(&want) {
                        assert_eq!(
                            g.to_array().map(f32::to_bits),
                            w.to_array().map(f32::to_bits),
                            "level {level}, h {h}, uv {uv}: {got:?} against {want:?}"
                        );
                    }
                    assert!(want[0] != Vec4::ZERO, "every point has taps");
                    compared += 1;
                }
            }
        }
    }
    assert!(compared > 20_000);
}
