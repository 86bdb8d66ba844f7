//! What the virtual texture's extent costs: memory by resource and frame time of os-htex on the
//! Cornell box (128², 2 bounces) at virtual extents from 4096² to 65536² (the paper's texture is
//! 49152×32768), side by side in one process. The page table and the tables per shadel grow
//! with the extent's square whatever the scene uses; the occupancy, the footprint mask and the
//! allocator's scan grow with the rows of groups the atlas uses.
//!
//! `cargo bench --bench virtual_extent`

use shadel::engine::gpu::{GpuConfig, GpuContext};
use shadel::engine::render::{Method, RenderOptions, Renderer};
use shadel::engine::report::RenderLog;
use shadel::engine::scene::Scene;

fn main() {
    let ctx = GpuContext::new(&GpuConfig::from_env()).expect("no Vulkan device with ray queries");
    println!("device: {} ({}); lavapipe = CPU", ctx.report().name, ctx.report().driver);
    let scene = Scene::load("scenes/cornell.toml").unwrap();
    println!("| virtual extent | Htex tables MiB | page table MiB | occupancy MiB | footprint mask MiB | groups used | graph total MiB | frame ms | allocate ms |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let mib = |b: u64| b as f64 / (1 << 20) as f64;
    for extent in [4096u32, 8192, 16384, 32768, 49152, 65536] {
        let mut options = RenderOptions {
            width: 128,
            height: 128,
            bounces: 2,
            ..RenderOptions::for_scene(&scene, Method::OsHtex)
        };
        options.os_htex.virtual_extent = extent;
        let mut r = Renderer::new(&ctx, &scene, &options).unwrap();
        let mut log = RenderLog::new(&options);
        for _ in 0..9 {
            log.push(&r.render_frame().unwrap());
        }
        let m = r.memory();
        let graph: u64 = m.graph.iter().map(|(_, b)| b).sum();
        let frame = r.method_plan().object_space().unwrap().frame;
        let allocate: f64 = log
            .node_ms_mean()
            .iter()
            .filter(|(n, _)| n.starts_with("allocate"))
            .map(|(_, ms)| ms)
            .sum();
        println!(
            "| {extent}² | {:.1} | {:.1} | {:.2} | {:.2} | {} of {} | {:.1} | {:.2} | {allocate:.2} |",
            mib(m.scene.htex),
            mib(m.resource("page table")),
            mib(m.resource("occupancy")),
            mib(m.resource("footprint mask")),
            frame.groups,
            frame.vt.group_count(),
            mib(graph),
            log.frame_ms_mean().unwrap_or(f64::NAN)
        );
        if extent == 65536 {
            let mut big: Vec<_> = m.graph.clone();
            big.sort_by_key(|(_, b)| std::cmp::Reverse(*b));
            println!(
                "\nlargest resources at 65536²: {}",
                big.iter()
                    .take(5)
                    .map(|(n, b)| format!("{n} {:.1} MiB", mib(*b)))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
    }
}
