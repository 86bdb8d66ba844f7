//! ss-restir against os-htex (and pt for scale): steady GPU time per frame and rays per pixel per
//! frame (counted on the GPU) at 64², 128², 256² on the Cornell box, the table scene and the
//! moving scene, every variant in one process. lavapipe times are CPU times: compare the ratios
//! and the rays, which carry over to a GPU.
//!
//! `cargo bench --bench methods`

use shadel::engine::gpu::{GpuConfig, GpuContext};
use shadel::engine::render::{Method, RenderOptions, Renderer};
use shadel::engine::report::RenderLog;
use shadel::engine::scene::Scene;

fn main() {
    let ctx = GpuContext::new(&GpuConfig::from_env()).expect("no Vulkan device with ray queries");
    println!("device: {} ({}); lavapipe = CPU", ctx.report().name, ctx.report().driver);
    println!("| scene | size | os-htex ms | ss-restir ms | pt ms | ss-restir / os-htex time | os-htex rays/px | ss-restir rays/px | pt rays/px |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for scene_path in ["scenes/cornell.toml", "scenes/table.toml", "scenes/moving.toml"] {
        let scene = Scene::load(scene_path).unwrap();
        for size in [64u32, 128, 256] {
            let mut cells = Vec::new();
            for method in [Method::OsHtex, Method::SsRestir, Method::Pt] {
                let options = RenderOptions { width: size, height: size, samples: if method == Method::Pt { 1 } else { 2 }, ..RenderOptions::for_scene(&scene, method) };
                let mut r = Renderer::new(&ctx, &scene, &options).unwrap();
                let mut log = RenderLog::new(&options); // the first (pipeline-compiling) frame is left out
                for _ in 0..6 {
                    log.push(&r.render_frame().unwrap());
                }
                let rays = log.rays_per_frame().unwrap() / (size * size) as f64;
                cells.push((log.frame_ms_mean().unwrap(), rays));
            }
            let [(os, os_r), (ss, ss_r), (pt, pt_r)] = [cells[0], cells[1], cells[2]];
            println!("| {scene_path} | {size}² | {os:.1} | {ss:.1} | {pt:.1} | {:.2} | {os_r:.2} | {ss_r:.2} | {pt_r:.2} |", ss / os);
        }
    }
}
