//! The two object-space parameterizations side by side on the repository's scenes: bake time,
//! texels and utilisation of the Htex layout (`bake_scene`) and of os-uv's UV layout
//! (`os_uv::UvLayout::build`: a lightmap atlas per instance with 2-texel gutters, its mip chain,
//! texel → surface tables and virtual-texture placement) at the same texel density per unit
//! area — the Htex layout's level 0 holds E·R² texels for E edges at quad resolution R, so the
//! UV atlas gets R·√(E / area) texels per unit.
//!
//! `cargo bench --bench uv_vs_htex`

use std::time::Instant;

use shadel::engine::htex::{bake_scene, AtlasConfig, DensityRule, MeshOptions};
use shadel::engine::os_uv::{UvLayout, UvLayoutOptions};
use shadel::engine::scene::Scene;
use shadel::engine::uv::charts::UvSource;

fn main() {
    println!("| scene | objects | triangles | Htex bake ms | Htex level-0 texels | Htex packing | UV bake ms | UV level-0 texels | UV chart texels | UV utilisation | UV charts | gutter share | UV tables MiB |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut paths: Vec<_> = std::fs::read_dir("scenes")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    paths.sort();
    for path in paths {
        let scene = Scene::load(&path).unwrap();
        let t0 = Instant::now();
        let baked = bake_scene(
            &scene,
            &MeshOptions::default(),
            &AtlasConfig::default(),
            DensityRule::PerObject,
            |_, _, _| {},
        )
        .unwrap();
        let htex_ms = t0.elapsed().as_secs_f64() * 1e3;
        let htex_texels: u64 = baked
            .objects
            .iter()
            .map(|o| o.mesh.edge_count() as u64 * (o.layout.resolution(0) as u64).pow(2))
            .sum();
        let t1 = Instant::now();
        let uv = UvLayout::build(
            &scene,
            &baked,
            &UvLayoutOptions { source: UvSource::Unwrap, ..Default::default() },
            |_, _| {},
        )
        .unwrap();
        let uv_ms = t1.elapsed().as_secs_f64() * 1e3;
        let u = uv.summary();
        let (page, chart, charts) = (u.page_texels, u.chart_texels, u.charts);
        println!(
            "| {} | {} | {} | {htex_ms:.1} | {htex_texels} | {:.1} % | {uv_ms:.1} | {page} | {chart} | {:.1} % | {charts} | {:.1} % | {:.1} |",
            path.file_stem().unwrap().to_string_lossy(),
            scene.instances.len(),
            scene.triangle_count(),
            100.0 * baked.atlas.packing_efficiency,
            100.0 * u.utilization(),
            100.0 * u.gutter_share(),
            uv.table_texels() as f64 * 4.0 / (1 << 20) as f64
        );
    }
}
