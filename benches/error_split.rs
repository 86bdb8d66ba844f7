//! os-htex's accumulated error split into its two parts: noise, which falls as 1/frames, and
//! texel-space interpolation error, which stays and falls with texel density. Direct lighting on
//! the Cornell box at 64² against the pixel-exact CPU direct reference; relMSE(N) after N frames
//! is fitted as a + b/N (least squares over N = 4…64): a is the interpolation part, b/N the noise.
//! Density is changed by the lod bias (−1 shades 2×2 texels per pixel footprint). With GI
//! (2 bounces) the reference is the CPU path tracer at 4096 spp.
//!
//! `cargo bench --bench error_split`

use shadel::engine::gpu::{GpuConfig, GpuContext};
use shadel::engine::reference::{rel_mse, render_direct, CpuScene};
use shadel::engine::render::{Method, RenderOptions, Renderer};
use shadel::engine::report::RenderLog;
use shadel::engine::scene::Scene;

fn main() {
    let ctx = GpuContext::new(&GpuConfig::from_env()).expect("no Vulkan device with ray queries");
    println!("device: {} ({}); lavapipe = CPU", ctx.report().name, ctx.report().driver);
    let scene = Scene::load("scenes/cornell.toml").unwrap();
    let (w, h) = (64u32, 64u32);
    let lights = shadel::engine::shading::LightList::build(&scene, &scene.at_frame(0));
    let direct = render_direct(&scene, &CpuScene::new(&scene), &lights, &scene.camera.frame(w, h), 4096, 7);
    let gi = shadel::engine::reference::render_path(&scene, &shadel::engine::reference::PathSettings { width: w, height: h, spp: 4096, bounces: 2, seed: 7, frame: 0 }, |_, _| {});
    println!("| bounces | lod bias | shadels allocated | interpolation part a | noise b (relMSE·frames) | relMSE at 64 frames | noise share at 64 |");
    println!("|---|---|---|---|---|---|---|");
    for (bounces, lod_bias) in [(0u32, 0.0f32), (0, -1.0), (2, 0.0), (2, -1.0)] {
        let reference = if bounces == 0 { &direct } else { &gi };
        let mut options = RenderOptions { width: w, height: h, bounces, samples: 2, ..RenderOptions::for_scene(&scene, Method::OsHtex) };
        options.os_htex.lod_bias = lod_bias;
        let mut r = Renderer::new(&ctx, &scene, &options).unwrap();
        let mut log = RenderLog::new(&options);
        let mut points = Vec::new();
        let mut allocated = 0;
        for n in 1..=64u32 {
            let f = r.render_frame().unwrap();
            allocated = f.stats.allocated;
            log.push(&f);
            if n >= 4 && n.is_power_of_two() {
                points.push((n as f64, rel_mse(&log.mean_image(), reference)));
            }
        }
        // Least squares of e = a + b·x with x = 1/N.
        let k = points.len() as f64;
        let (sx, sy) = points.iter().fold((0.0, 0.0), |(sx, sy), (n, e)| (sx + 1.0 / n, sy + e));
        let (sxx, sxy) = points.iter().fold((0.0, 0.0), |(sxx, sxy), (n, e)| (sxx + 1.0 / (n * n), sxy + e / n));
        let b = (k * sxy - sx * sy) / (k * sxx - sx * sx);
        let a = (sy - b * sx) / k;
        let last = points.last().unwrap().1;
        println!("| {bounces} | {lod_bias} | {allocated} | {a:.5} | {b:.4} | {last:.5} | {:.0} % |", 100.0 * (b / 64.0) / last);
    }
}
