//! os-htex costs: per-node GPU ms and the share of prez + allocate + remap, over-shading at 128²
//! and 256², and pool + page-table bytes against a fully resident atlas; the crease test's cost.
//!
//! `cargo bench --bench os_htex`

use shadel::engine::gpu::{GpuConfig, GpuContext};
use shadel::engine::render::{Method, RenderOptions, Renderer};
use shadel::engine::report::RenderLog;
use shadel::engine::scene::Scene;

fn main() {
    let ctx = GpuContext::new(&GpuConfig::from_env()).expect("no Vulkan device with ray queries");
    println!("device: {} ({})", ctx.report().name, ctx.report().driver);
    println!("| scene | size | frame ms (GPU) | prez | allocate | remap | shade | gather | prez+alloc+remap share | over-shading | pool + page table MiB | of which used | fully resident MiB | ratio (used / resident) |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for scene_path in ["scenes/cornell.toml", "scenes/table.toml"] {
        let scene = Scene::load(scene_path).unwrap();
        for size in [128u32, 256] {
            let options = RenderOptions {
                width: size,
                height: size,
                bounces: 0,
                ..RenderOptions::for_scene(&scene, Method::OsHtex)
            };
            let mut r = Renderer::new(&ctx, &scene, &options).unwrap();
            let mut log = RenderLog::new(&options); // leaves the warm-up frame out of the means
            for _ in 0..9 {
                log.push(&r.render_frame().unwrap());
            }
            let stats = r.finish_frame().unwrap().stats;
            let sums = log.node_ms_mean();
            let get = |pred: &dyn Fn(&str) -> bool| {
                sums.iter().filter(|(n, _)| pred(n)).map(|(_, ms)| ms).sum::<f64>()
            };
            let total = get(&|_| true);
            let prez = get(&|n| n == "prez");
            let alloc = get(&|n| n == "allocate");
            let remap = get(&|n| n.starts_with("remap"));
            let memory = r.memory();
            let (pt, pool) = (memory.resource("page table"), memory.resource("pool"));
            let resident = r.os_htex().unwrap().resident_bytes();
            // Both copies of the page table and of the allocated part of the pool (1 KiB per slot).
            let used = pt + 2 * 1024 * stats.allocated as u64;
            let mib = |b: u64| b as f64 / (1024.0 * 1024.0);
            let s = stats;
            println!(
                "| {scene_path} | {size}² | {total:.2} | {prez:.2} | {alloc:.2} | {remap:.2} | {:.2} | {:.2} | {:.0} % | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
                get(&|n| n == "shade"),
                get(&|n| n == "gather"),
                100.0 * (prez + alloc + remap) / total,
                64.0 * s.marked_shadels as f64 / s.covered_pixels.max(1) as f64,
                mib(pt + pool),
                mib(used),
                mib(resident),
                used as f64 / resident as f64
            );
        }
    }
    // What the crease test costs: prez and gather read both faces' positions per edge of the
    // hit face. Alternating runs, each 9 frames (the first left out), in one process.
    println!();
    println!("| scene | size | crease angle | frame ms | prez ms | gather ms | marked shadels |");
    println!("|---|---|---|---|---|---|---|");
    for scene_path in ["scenes/cornell.toml", "scenes/table.toml", "scenes/torus.toml"] {
        let scene = Scene::load(scene_path).unwrap();
        for crease in [180.0f32, 1.0, 180.0, 1.0] {
            let mut options = RenderOptions {
                width: 256,
                height: 256,
                bounces: 0,
                ..RenderOptions::for_scene(&scene, Method::OsHtex)
            };
            options.os_htex.crease_angle = crease;
            let mut r = Renderer::new(&ctx, &scene, &options).unwrap();
            let mut log = RenderLog::new(&options);
            let mut marked = 0;
            for _ in 0..9 {
                let f = r.render_frame().unwrap();
                marked = f.stats.marked_shadels;
                log.push(&f);
            }
            let sums = log.node_ms_mean();
            let get =
                |name: &str| sums.iter().filter(|(n, _)| n == name).map(|(_, ms)| ms).sum::<f64>();
            println!(
                "| {scene_path} | 256² | {crease}° | {:.2} | {:.2} | {:.2} | {marked} |",
                log.frame_ms_mean().unwrap_or(f64::NAN),
                get("prez"),
                get("gather")
            );
        }
    }
}
