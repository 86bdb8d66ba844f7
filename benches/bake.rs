//! Bake throughput (triangles/s) for 10 k, 100 k and 1 M triangles — halfedge build (all cores),
//! atlas layout and layout-file encoding — and packing efficiency on the repository's scenes.
//!
//! `cargo bench --bench bake`

use std::time::Instant;

use shadel::engine::htex::atlas::{layout, quad_log2_for};
use shadel::engine::htex::{
    bake_scene, AtlasConfig, BakedLayout, BakedObject, DensityRule, HalfedgeMesh, MeshOptions,
};
use shadel::engine::scene::{generate, Scene};

fn main() {
    println!("| triangles | input | halfedge build ms (all cores) | layout ms | encode ms | total triangles/s |");
    println!("|---|---|---|---|---|---|");
    for res in [71u32, 224, 707] {
        let mesh = generate::blob(res);
        let indexed: Vec<Vec<u32>> = mesh.triangles.iter().map(|t| t.to_vec()).collect();
        // The same surface as an unwelded soup: every corner its own vertex.
        let soup_positions: Vec<glam::Vec3> =
            mesh.triangles.iter().flat_map(|t| t.map(|v| mesh.positions[v as usize])).collect();
        let soup: Vec<Vec<u32>> =
            (0..mesh.triangles.len() as u32).map(|t| vec![3 * t, 3 * t + 1, 3 * t + 2]).collect();
        for (label, positions, faces) in
            [("indexed", &mesh.positions, &indexed), ("soup (welded)", &soup_positions, &soup)]
        {
            let t0 = Instant::now();
            let (he, report) = HalfedgeMesh::build(positions, faces, &MeshOptions::default());
            let build = t0.elapsed().as_secs_f64();
            assert_eq!(report.boundary_edges, 0, "the blob is closed");
            let config = AtlasConfig {
                virtual_extent: 32768,
                texel_density: 8.0,
                max_quad_resolution: 4,
                ..Default::default()
            };
            let t1 = Instant::now();
            let log2 = quad_log2_for(&he, glam::Mat4::IDENTITY, &config);
            let atlas = layout(&[(&he, log2)], &config).unwrap();
            let lay = t1.elapsed().as_secs_f64();
            let t2 = Instant::now();
            let baked = BakedLayout {
                objects: vec![BakedObject {
                    name: "blob".into(),
                    source_hash: 0,
                    mesh: he,
                    report,
                    layout: atlas.objects[0].clone(),
                }],
                atlas,
            };
            let bytes = baked.to_bytes();
            let enc = t2.elapsed().as_secs_f64();
            let total = build + lay + enc;
            println!(
                "| {} | {label} | {:.1} | {:.1} | {:.1} | {:.2} M ({} B file) |",
                mesh.triangles.len(),
                build * 1e3,
                lay * 1e3,
                enc * 1e3,
                mesh.triangles.len() as f64 / total / 1e6,
                bytes.len()
            );
        }
    }

    println!();
    println!("| scene | objects | quads | packing efficiency | used height (texels) |");
    println!("|---|---|---|---|---|");
    let mut scenes: Vec<_> = std::fs::read_dir("scenes")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    for path in scenes {
        let scene = Scene::load(&path).unwrap();
        let config = AtlasConfig::default();
        let baked = bake_scene(
            &scene,
            &MeshOptions::default(),
            &config,
            DensityRule::PerObject,
            |_, _, _| {},
        )
        .unwrap();
        let quads: usize = baked.objects.iter().map(|o| o.mesh.edge_count()).sum();
        println!(
            "| {} | {} | {quads} | {:.1} % | {} |",
            path.file_name().unwrap().to_string_lossy(),
            baked.objects.len(),
            100.0 * baked.atlas.packing_efficiency,
            baked.atlas.used_height
        );
    }
}
