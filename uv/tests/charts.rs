//! The UV atlas of the os-uv baseline: every texel centre maps to a surface point that maps back
//! into the same texel; a cube's charts are its six sides, bounded exactly by its edges; the
//! mesh's own UVs are used when valid and refused with a clear error when they are not.

use glam::{Vec2, Vec3};
use rand::{Rng, SeedableRng};
use shadel_scene::{generate, Mesh};
use shadel_uv::charts::{parameterize, UvError, UvOptions, UvSource};

fn meshes() -> Vec<Mesh> {
    vec![
        generate::sphere("sphere", 8, 16, |_| 1.0),
        generate::blob(12),
        generate::torus(16, 24, 0.3),
        generate::cuboid("cube", Vec3::ZERO, Vec3::new(1.0, 2.0, 0.5)),
    ]
}

/// Random chart texels: the centre's surface point, mapped back through its triangle's UVs, lands
/// within half a texel of the centre (exactly at it, to float precision); gutter texels take a
/// chart texel's point within `gutter` texels.
#[test]
fn texel_surface_round_trip() {
    let mut rng = rand::rngs::SmallRng::seed_from_u64(11);
    for mesh in meshes() {
        let atlas = parameterize(
            &mesh,
            &UvOptions { texels_per_unit: 48.0, source: UvSource::Unwrap, ..Default::default() },
        )
        .unwrap();
        let table = atlas.texel_table();
        let filled: Vec<usize> = (0..table.len()).filter(|&i| table[i].is_some()).collect();
        let chart_texels = filled.iter().filter(|&&i| !table[i].unwrap().gutter).count();
        assert!(chart_texels > 100, "{}: {chart_texels} chart texels", mesh.name);
        let (mut worst, mut worst_gutter) = (0.0f32, 0.0f32);
        for _ in 0..2000 {
            let i = filled[rng.gen_range(0..filled.len())];
            let s = table[i].unwrap();
            let centre = Vec2::new(
                (i as u32 % atlas.width) as f32 + 0.5,
                (i as u32 / atlas.width) as f32 + 0.5,
            );
            let back = atlas.uv_of(s.triangle, s.b1, s.b2);
            let d = (back - centre).abs().max_element();
            assert!(s.position(&mesh).is_finite());
            if s.gutter {
                worst_gutter = worst_gutter.max(d);
            } else {
                worst = worst.max(d);
            }
        }
        eprintln!("{}: {}×{} texels, {} charts, utilization {:.2}, max |back − centre| {worst:.2e} (gutter {worst_gutter:.2})", mesh.name, atlas.width, atlas.height, atlas.chart_count, atlas.utilization);
        assert!(worst < 1e-3, "{}: chart texel maps back {worst} texels away", mesh.name);
        assert!(
            worst_gutter <= 2.0 * 2f32.sqrt() + 0.5,
            "{}: gutter texel {worst_gutter} texels from its chart point",
            mesh.name
        );
    }
}

/// A box has six charts, one per side, each of coplanar triangles; every chart-boundary texel
/// lies within a texel and a half of a box edge, and every side's rim is boundary.
#[test]
fn a_cubes_charts_are_its_sides() {
    let mesh = generate::cuboid("cube", Vec3::ZERO, Vec3::ONE);
    let atlas =
        parameterize(&mesh, &UvOptions { texels_per_unit: 32.0, ..Default::default() }).unwrap();
    assert_eq!(atlas.chart_count, 6);
    for c in 0..6 {
        let normals: Vec<Vec3> = (0..mesh.triangles.len())
            .filter(|&t| atlas.triangle_chart[t] == c)
            .map(|t| mesh.face_normal(t))
            .collect();
        assert!(
            !normals.is_empty() && normals.iter().all(|n| n.dot(normals[0]) > 0.9999),
            "chart {c} is one side"
        );
    }
    let table = atlas.texel_table();
    let boundary = atlas.boundary_texels(&table);
    let mut boundary_count = 0;
    for (i, &b) in boundary.iter().enumerate() {
        let Some(s) = table[i] else { continue };
        let p = s.position(&mesh);
        // Distance to the nearest box edge: the second-smallest distance to a face plane.
        let mut d = [p.x, 1.0 - p.x, p.y, 1.0 - p.y, p.z, 1.0 - p.z].map(f32::abs);
        d.sort_by(f32::total_cmp);
        let near_edge = d[1] < 1.5 / 32.0;
        if b {
            boundary_count += 1;
            assert!(near_edge, "boundary texel at {p} is {} from the nearest edge", d[1]);
        }
    }
    assert!(boundary_count >= 6 * 4 * 28, "every side's rim is boundary: {boundary_count} texels");
}

/// `--uv-source mesh` refuses missing, degenerate and overlapping UVs, naming the mesh and the
/// triangles; `auto` falls back to an unwrap; valid UVs are used.
#[test]
fn mesh_uvs_are_validated() {
    let mut quad = generate::plane(2);
    quad.uvs = quad.positions.iter().map(|p| Vec2::new(p.x, p.z)).collect();
    let mesh_source =
        UvOptions { source: UvSource::Mesh, texels_per_unit: 16.0, ..Default::default() };
    let ok = parameterize(&quad, &mesh_source).unwrap();
    assert!(ok.from_mesh_uvs);
    let mut none = quad.clone();
    none.uvs.clear();
    let e = parameterize(&none, &mesh_source).unwrap_err();
    assert!(
        matches!(e, UvError::BadMeshUvs { .. })
            && e.to_string().contains("no texture coordinates")
            && e.to_string().contains(&quad.name),
        "{e}"
    );
    // The left half mirrored onto the right: every triangle valid, halves overlapping.
    let mut folded = quad.clone();
    folded.uvs = quad.uvs.iter().map(|t| Vec2::new(t.x.abs(), t.y)).collect();
    let e = parameterize(&folded, &mesh_source).unwrap_err().to_string();
    assert!(e.contains("overlap") && e.contains("triangles"), "{e}");
    // A column of vertices collapsed: triangles without area.
    let mut flat = quad.clone();
    flat.uvs = quad.uvs.iter().map(|t| Vec2::new(t.x.min(0.0), t.y)).collect();
    let e = parameterize(&flat, &mesh_source).unwrap_err().to_string();
    assert!(e.contains("no area"), "{e}");
    let auto = parameterize(
        &folded,
        &UvOptions { source: UvSource::Auto, texels_per_unit: 16.0, ..Default::default() },
    )
    .unwrap();
    assert!(!auto.from_mesh_uvs, "auto unwraps overlapping UVs");
}

/// At the density matching an Htex layout, a UV atlas's chart texels equal the Htex object's
/// level-0 texels to within what rasterizing chart borders adds or drops (measured: ≤ 0.7 % on
/// these meshes; uvunwrap keeps area distortion within 4×, on average 1).
#[test]
fn matched_density_shades_as_many_texels_as_htex() {
    use shadel_htex::{HalfedgeMesh, MeshOptions};
    use shadel_uv::charts::density_matching_htex;
    for mesh in meshes() {
        let faces: Vec<Vec<u32>> = mesh.triangles.iter().map(|t| t.to_vec()).collect();
        let (he, _) = HalfedgeMesh::build(&mesh.positions, &faces, &MeshOptions::default());
        let area: f64 = (0..mesh.triangles.len())
            .map(|t| {
                let [a, b, c] = mesh.triangles[t].map(|i| mesh.positions[i as usize].as_dvec3());
                0.5 * (b - a).cross(c - a).length()
            })
            .sum();
        let r = 8;
        let htex = he.edge_count() as f64 * (r * r) as f64;
        let atlas = parameterize(
            &mesh,
            &UvOptions {
                texels_per_unit: density_matching_htex(he.edge_count(), r, area),
                source: UvSource::Unwrap,
                ..Default::default()
            },
        )
        .unwrap();
        let chart_texels =
            atlas.texel_table().iter().filter(|t| t.is_some_and(|s| !s.gutter)).count() as f64;
        eprintln!(
            "{}: Htex {htex} texels, UV chart texels {chart_texels} ({:.3}×)",
            mesh.name,
            chart_texels / htex
        );
        assert!(
            (chart_texels / htex - 1.0).abs() < 0.03,
            "{}: {chart_texels} against {htex}",
            mesh.name
        );
    }
}
