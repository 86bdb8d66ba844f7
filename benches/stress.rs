//! The long stress run: many frames of the moving scene with GI (`scenes/moving.toml`, 2 bounces)
//! in every method, every frame's image read back and scanned for non-finite pixels; reports the
//! sanitized reservoirs and texels the shaders counted and the mean frame time.
//!
//! `cargo bench --bench stress [-- FRAMES [SIZE]]` (default 10 000 frames at 64²)

use shadel::engine::gpu::{GpuConfig, GpuContext};
use shadel::engine::render::{Method, RenderOptions, Renderer};
use shadel::engine::report::RenderLog;
use shadel::engine::scene::Scene;

fn main() {
    let args: Vec<u32> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let frames = args.first().copied().unwrap_or(10_000);
    let size = args.get(1).copied().unwrap_or(64);
    let ctx = GpuContext::new(&GpuConfig::from_env()).expect("no Vulkan device with ray queries");
    println!("device: {} ({}); lavapipe = CPU", ctx.report().name, ctx.report().driver);
    let scene = Scene::load("scenes/moving.toml").unwrap();
    println!("| method | frames | size | non-finite pixels | sanitized | frame ms (mean, warm-up excluded) | rays per frame |");
    println!("|---|---|---|---|---|---|---|");
    for method in [Method::OsHtex, Method::SsRestir, Method::Pt] {
        let options = RenderOptions {
            width: size,
            height: size,
            bounces: 2,
            frames,
            ..RenderOptions::for_scene(&scene, method)
        };
        let mut r = Renderer::new(&ctx, &scene, &options).unwrap();
        let mut log = RenderLog::new(&options);
        let mut non_finite = 0u64;
        for _ in 0..frames {
            let f = r.render_frame().unwrap();
            non_finite +=
                f.image.iter().filter(|p| p.iter().any(|c| !c.is_finite())).count() as u64;
            log.push(&f);
        }
        println!(
            "| {method} | {frames} | {size}² | {non_finite} | {} | {:.2} | {:.0} |",
            log.sanitized(),
            log.frame_ms_mean().unwrap_or(f64::NAN),
            log.rays_per_frame().unwrap_or(f64::NAN)
        );
    }
    ctx.canary().check().expect("validation messages");
}
