//! The two object-space parameterizations side by side on the repository's scenes: bake time,
//! texels and utilisation of the Htex layout (`bake_scene`) and of a UV lightmap atlas per object
//! (`uv_atlas::parameterize`, 2-texel gutters) at the same texel density per unit area — the
//! Htex layout's level 0 holds E·R² texels for E edges at quad resolution R, so the UV atlas gets
//! R·√(E / area) texels per unit.
//!
//! `cargo bench --bench uv_vs_htex`

use std::time::Instant;

use shadel::engine::htex::{bake_scene, AtlasConfig, DensityRule, MeshOptions};
use shadel::engine::scene::{Mesh, Scene};
use shadel::engine::uv_atlas::{density_matching_htex, parameterize, UvOptions, UvSource};

fn main() {
    println!("| scene | objects | Htex bake ms | Htex level-0 texels | Htex packing | UV unwrap ms | UV atlas texels | UV utilisation | UV charts | gutter share |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut paths: Vec<_> = std::fs::read_dir("scenes").unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|e| e == "toml")).collect();
    paths.sort();
    for path in paths {
        let scene = Scene::load(&path).unwrap();
        let t0 = Instant::now();
        let baked = bake_scene(&scene, &MeshOptions::default(), &AtlasConfig::default(), DensityRule::PerObject, |_, _, _| {}).unwrap();
        let htex_ms = t0.elapsed().as_secs_f64() * 1e3;
        let htex_texels: u64 = baked.objects.iter().map(|o| o.mesh.edge_count() as u64 * (o.layout.resolution(0) as u64).pow(2)).sum();
        let (mut uv_ms, mut uv_texels, mut covered, mut charts, mut gutter) = (0.0f64, 0u64, 0.0f64, 0u32, 0u64);
        for (inst, b) in scene.instances.iter().zip(&baked.objects) {
            let m = &scene.meshes[inst.mesh as usize];
            let world = Mesh { positions: m.positions.iter().map(|p| inst.transform.transform_point3(*p)).collect(), ..m.clone() };
            let area: f64 = (0..world.triangles.len())
                .map(|t| {
                    let [a, b, c] = world.triangles[t].map(|i| world.positions[i as usize].as_dvec3());
                    0.5 * (b - a).cross(c - a).length()
                })
                .sum();
            let tpu = density_matching_htex(b.mesh.edge_count(), b.layout.resolution(0), area);
            let t1 = Instant::now();
            let atlas = parameterize(&world, &UvOptions { source: UvSource::Unwrap, texels_per_unit: tpu, ..Default::default() }).unwrap();
            let table = atlas.texel_table();
            uv_ms += t1.elapsed().as_secs_f64() * 1e3;
            let texels = atlas.width as u64 * atlas.height as u64;
            uv_texels += texels;
            covered += atlas.utilization as f64 * texels as f64;
            charts += atlas.chart_count;
            gutter += table.iter().filter(|t| t.is_some_and(|s| s.gutter)).count() as u64;
        }
        println!(
            "| {} | {} | {htex_ms:.1} | {htex_texels} | {:.1} % | {uv_ms:.1} | {uv_texels} | {:.1} % | {charts} | {:.1} % |",
            path.file_stem().unwrap().to_string_lossy(),
            scene.instances.len(),
            100.0 * baked.atlas.packing_efficiency,
            100.0 * covered / uv_texels as f64,
            100.0 * gutter as f64 / uv_texels as f64
        );
    }
}
