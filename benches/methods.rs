//! ss-restir against os-htex (and pt for scale): steady GPU time per frame and rays per pixel per
//! frame (counted on the GPU) at 64², 128², 256² on the Cornell box, the table scene and the
//! moving scene, every variant in one process: os-htex at its defaults, os-htex at lod bias −1
//! (2×2 texels per pixel footprint, the default before the lod-bias sweep), os-htex shading every
//! frame with trilinear marking at lod bias −1 (the defaults before issue 15), and os-htex at
//! issue 15's cheapest setting (each shadel every 4 frames). lavapipe times are CPU times:
//! compare the ratios and the rays, which carry over to a GPU.
//!
//! `cargo bench --bench methods`

use shadel::engine::gpu::{GpuConfig, GpuContext};
use shadel::engine::render::{Method, RenderOptions, Renderer};
use shadel::engine::report::RenderLog;
use shadel::engine::scene::Scene;

/// A column: a method with its options edited.
struct Variant {
    label: &'static str,
    method: Method,
    edit: fn(&mut RenderOptions),
}

fn main() {
    let ctx = GpuContext::new(&GpuConfig::from_env()).expect("no Vulkan device with ray queries");
    println!("device: {} ({}); lavapipe = CPU", ctx.report().name, ctx.report().driver);
    let variants = [
        Variant { label: "os-htex", method: Method::OsHtex, edit: |_| {} },
        Variant {
            label: "os-htex lod -1",
            method: Method::OsHtex,
            edit: |o| o.os_htex.lod_bias = -1.0,
        },
        Variant {
            label: "os-htex every frame, trilinear, lod -1",
            method: Method::OsHtex,
            edit: |o| {
                o.os_htex.shade_interval = 1;
                o.os_htex.trilinear = true;
                o.os_htex.lod_bias = -1.0;
            },
        },
        Variant {
            label: "os-htex every 4",
            method: Method::OsHtex,
            edit: |o| o.os_htex.shade_interval = 4,
        },
        Variant { label: "ss-restir", method: Method::SsRestir, edit: |_| {} },
        Variant { label: "pt", method: Method::Pt, edit: |o| o.samples = 1 },
    ];
    let ss = variants.iter().position(|v| v.method == Method::SsRestir).unwrap();
    print!("| scene | size |");
    for v in &variants {
        print!(" {} ms (rays/px) |", v.label);
    }
    for v in variants.iter().filter(|v| v.method != Method::SsRestir) {
        print!(" {} / ss-restir time |", v.label);
    }
    println!();
    println!("|---|---|{}", "---|".repeat(2 * variants.len() - 1));
    for scene_path in ["scenes/cornell.toml", "scenes/table.toml", "scenes/moving.toml"] {
        let scene = Scene::load(scene_path).unwrap();
        for size in [64u32, 128, 256] {
            let mut cells = Vec::new();
            for v in &variants {
                let mut options = RenderOptions {
                    width: size,
                    height: size,
                    samples: 2,
                    ..RenderOptions::for_scene(&scene, v.method)
                };
                (v.edit)(&mut options);
                let mut r = Renderer::new(&ctx, &scene, &options).unwrap();
                let mut log = RenderLog::new(&options); // the first (pipeline-compiling) frame is left out
                for _ in 0..8 {
                    log.push(&r.render_frame().unwrap());
                }
                let rays = log.rays_per_frame().unwrap() / (size * size) as f64;
                cells.push((log.frame_ms_mean().unwrap(), rays));
            }
            print!("| {scene_path} | {size}² |");
            for (ms, rays) in &cells {
                print!(" {ms:.1} ({rays:.2}) |");
            }
            for (i, (ms, _)) in cells.iter().enumerate().filter(|&(i, _)| i != ss) {
                let _ = i;
                print!(" {:.2} |", ms / cells[ss].0);
            }
            println!();
        }
    }
}
