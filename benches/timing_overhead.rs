//! What timing a frame costs: os-htex and ss-restir frames timed whole (two timestamps), by
//! phase (`FrameTiming::Phases`, the CLI's and the harness's default: three or four) and by node
//! (`FrameTiming::Nodes`: three per node), on the Cornell box, the table and the moving scene at
//! 128² and 256². The three renderers of a (scene, size, method) take turns frame by frame in
//! one process, so the machine's drift hits them alike. On lavapipe every timestamp after the
//! draw costs a pass of the rasterizer's threads, and os-htex has 12 nodes after it, ss-restir 4.
//!
//! `cargo bench --bench timing_overhead`

use shadel::engine::gpu::{GpuConfig, GpuContext};
use shadel::engine::render::{FrameTiming, Method, RenderOptions, Renderer};
use shadel::engine::report::RenderLog;
use shadel::engine::scene::Scene;

const TIMINGS: [FrameTiming; 3] = [FrameTiming::Frame, FrameTiming::Phases, FrameTiming::Nodes];

fn main() {
    let ctx = GpuContext::new(&GpuConfig::from_env()).expect("no Vulkan device with ray queries");
    println!("device: {} ({}); lavapipe = CPU", ctx.report().name, ctx.report().driver);
    println!("| scene | size | method | frame ms, timed whole | by phase | by node | phases / whole | nodes / whole | front %, by phase | by node |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for name in ["cornell", "table", "moving"] {
        let scene = Scene::load(format!("scenes/{name}.toml")).unwrap();
        for (size, frames) in [(128u32, 25u32), (256, 13)] {
            for method in [Method::OsHtex, Method::SsRestir] {
                let mut runs: Vec<(Renderer, RenderLog)> = TIMINGS
                    .iter()
                    .map(|&timing| {
                        let options = RenderOptions {
                            width: size,
                            height: size,
                            frames,
                            timing,
                            ..RenderOptions::for_scene(&scene, method)
                        };
                        (Renderer::new(&ctx, &scene, &options).unwrap(), RenderLog::new(&options))
                    })
                    .collect();
                for _ in 0..frames {
                    for (r, log) in &mut runs {
                        log.push(&r.render_frame().unwrap());
                    }
                }
                let ms: Vec<f64> =
                    runs.iter().map(|(_, log)| log.frame_ms_mean().unwrap()).collect();
                let front = |log: &RenderLog| 100.0 * log.front_share().unwrap();
                println!(
                    "| {name} | {size}² | {} | {:.1} | {:.1} | {:.1} | {:.3} | {:.3} | {:.1} | {:.1} |",
                    method.name(),
                    ms[0],
                    ms[1],
                    ms[2],
                    ms[1] / ms[0],
                    ms[2] / ms[0],
                    front(&runs[1].1),
                    front(&runs[2].1)
                );
            }
        }
    }
}
