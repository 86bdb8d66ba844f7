//! Error inside and outside os-uv's seam mask, for os-uv and os-htex on the same frames: each
//! method accumulates `FRAMES` frames (64² by default) of direct light (against the pixel-exact
//! CPU direct reference, 4096 samples) and of 2-bounce GI (against the CPU path tracer at 1024
//! spp); the seam mask is os-uv's (pixels whose gather footprint touches a UV chart boundary),
//! so both methods are scored on the same pixels. Also frame time and rays per pixel, side by
//! side in one process.
//!
//! `cargo bench --bench seam_error [-- FRAMES SIZE MORE_SCENES.toml …]`

use shadel::engine::gpu::{GpuConfig, GpuContext};
use shadel::engine::reference::{rel_mse, render_direct, render_path, CpuScene, PathSettings};
use shadel::engine::render::{Method, RenderOptions, Renderer};
use shadel::engine::report::RenderLog;
use shadel::engine::scene::Scene;

struct Run {
    mean: Vec<[f32; 4]>,
    seam: Vec<u32>,
    frame_ms: f64,
    rays_per_pixel: f64,
    covered: u32,
}

fn run(
    ctx: &GpuContext,
    scene: &Scene,
    method: Method,
    (w, h): (u32, u32),
    bounces: u32,
    frames: u32,
) -> Run {
    let options = RenderOptions {
        width: w,
        height: h,
        bounces,
        samples: 2,
        frames,
        ..RenderOptions::for_scene(scene, method)
    };
    let mut r = Renderer::new(ctx, scene, &options).unwrap();
    let mut log = RenderLog::new(&options);
    let mut covered = 0;
    for _ in 0..frames {
        let f = r.render_frame().unwrap();
        covered = f.stats.covered_pixels;
        log.push(&f);
    }
    assert_eq!(log.sanitized(), 0);
    let seam = if method == Method::OsUv {
        r.read_output(shadel::engine::object_space::SEAM_MASK).unwrap()
    } else {
        Vec::new()
    };
    Run {
        mean: log.mean_image(),
        seam,
        frame_ms: log.frame_ms_mean().unwrap_or(0.0),
        rays_per_pixel: log.rays_per_frame().unwrap_or(0.0) / (w * h) as f64,
        covered,
    }
}

/// relMSE over the pixels where `keep(i)`.
fn rel_mse_where(x: &[[f32; 4]], r: &[[f32; 4]], keep: impl Fn(usize) -> bool) -> (f64, usize) {
    let (a, b): (Vec<[f32; 4]>, Vec<[f32; 4]>) =
        (0..x.len()).filter(|&i| keep(i)).map(|i| (x[i], r[i])).unzip();
    (if a.is_empty() { 0.0 } else { rel_mse(&a, &b) }, a.len())
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    let frames: u32 = args.first().and_then(|a| a.parse().ok()).unwrap_or(32);
    let side: u32 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(64);
    let mut scenes: Vec<String> =
        ["scenes/cornell.toml", "scenes/torus.toml", "scenes/thin-slab.toml", "scenes/moving.toml"]
            .map(String::from)
            .to_vec();
    scenes.extend(args.iter().skip(2).cloned());
    let ctx = GpuContext::new(&GpuConfig::from_env()).expect("no Vulkan device with ray queries");
    println!("device: {} ({}); lavapipe = CPU. {frames} frames at {side}², 2 samples, accumulated; moving.toml at its frame 0 (static here)", ctx.report().name, ctx.report().driver);
    println!();
    println!("| scene | light | seam pixels | os-uv all | os-uv seams | os-uv rest | os-htex all | os-htex seams | os-htex rest | os-uv ms | os-htex ms | os-uv rays/px | os-htex rays/px |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let size = (side, side);
    for path in &scenes {
        let mut scene = Scene::load(path).unwrap();
        scene.animation.clear();
        let lights = shadel::engine::shading::LightList::build(&scene, &scene.at_frame(0));
        for (label, bounces) in [("direct", 0u32), ("GI, 2 bounces", 2)] {
            let reference = if bounces == 0 {
                render_direct(
                    &scene,
                    &CpuScene::new(&scene),
                    &lights,
                    &scene.camera.frame(side, side),
                    4096,
                    7,
                )
            } else {
                render_path(
                    &scene,
                    &PathSettings {
                        width: side,
                        height: side,
                        spp: 1024,
                        bounces,
                        seed: 7,
                        frame: 0,
                    },
                    |_, _| {},
                )
            };
            let uv = run(&ctx, &scene, Method::OsUv, size, bounces, frames);
            let htex = run(&ctx, &scene, Method::OsHtex, size, bounces, frames);
            let on = |i: usize| uv.seam[i] != 0;
            let covered = uv.covered;
            let cell = |x: &[[f32; 4]]| {
                let (all, _) = rel_mse_where(x, &reference, |_| true);
                let (s, n) = rel_mse_where(x, &reference, on);
                let (rest, _) = rel_mse_where(x, &reference, |i| !on(i));
                (all, s, rest, n)
            };
            let (ua, us, ur, n) = cell(&uv.mean);
            let (ha, hs, hr, _) = cell(&htex.mean);
            let name =
                std::path::Path::new(path).file_stem().unwrap().to_string_lossy().to_string();
            println!(
                "| {name} | {label} | {n} of {covered} | {ua:.5} | {us:.5} | {ur:.5} | {ha:.5} | {hs:.5} | {hr:.5} | {:.1} | {:.1} | {:.1} | {:.1} |",
                uv.frame_ms, htex.frame_ms, uv.rays_per_pixel, htex.rays_per_pixel
            );
        }
    }
}
