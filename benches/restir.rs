//! Error against cumulative time: os-htex with ReSTIR GI against plain path tracing (1 path per
//! pixel per frame), side by side, on the Cornell box (static: the frames are accumulated) and
//! the moving-object scene (each frame on its own against that frame's reference). Writes CSV and
//! a PNG plot per scene to `benchmarks/` and prints a table.
//!
//! `cargo bench --bench restir`

use std::io::Write;

use shadel::engine::gpu::{GpuConfig, GpuContext};
use shadel::engine::reference::{rel_mse, render_path, PathSettings};
use shadel::engine::render::{Method, RenderOptions, Renderer};
use shadel::engine::report::RenderLog;
use shadel::engine::scene::Scene;

struct Curve {
    name: &'static str,
    points: Vec<(f64, f64)>, // (cumulative GPU ms, relMSE)
}

fn plot(path: &std::path::Path, title: &str, curves: &[Curve]) {
    let (w, h, m) = (640u32, 400u32, 40i64);
    let mut img = image::RgbImage::from_pixel(w, h, image::Rgb([255, 255, 255]));
    let all: Vec<(f64, f64)> = curves
        .iter()
        .flat_map(|c| c.points.iter().copied())
        .filter(|p| p.0 > 0.0 && p.1 > 0.0)
        .collect();
    let (x0, x1) =
        all.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.0.log10()), b.max(p.0.log10())));
    let (y0, y1) =
        all.iter().fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.1.log10()), b.max(p.1.log10())));
    let to_px = |p: (f64, f64)| {
        let x = m as f64 + (p.0.log10() - x0) / (x1 - x0).max(1e-9) * (w as f64 - 2.0 * m as f64);
        let y = h as f64
            - m as f64
            - (p.1.log10() - y0) / (y1 - y0).max(1e-9) * (h as f64 - 2.0 * m as f64);
        (x as i64, y as i64)
    };
    for x in m..w as i64 - m {
        img.put_pixel(x as u32, (h as i64 - m) as u32, image::Rgb([0, 0, 0]));
    }
    for y in m..h as i64 - m {
        img.put_pixel(m as u32, y as u32, image::Rgb([0, 0, 0]));
    }
    let colours = [[200, 40, 40], [40, 80, 200]];
    for (c, curve) in curves.iter().enumerate() {
        let px: Vec<(i64, i64)> =
            curve.points.iter().filter(|p| p.0 > 0.0 && p.1 > 0.0).map(|&p| to_px(p)).collect();
        for seg in px.windows(2) {
            let steps = ((seg[1].0 - seg[0].0).abs().max((seg[1].1 - seg[0].1).abs())).max(1);
            for s in 0..=steps {
                let x = seg[0].0 + (seg[1].0 - seg[0].0) * s / steps;
                let y = seg[0].1 + (seg[1].1 - seg[0].1) * s / steps;
                for d in -1..=1 {
                    if x >= 0 && x < w as i64 && y + d >= 0 && y + d < h as i64 {
                        img.put_pixel(x as u32, (y + d) as u32, image::Rgb(colours[c % 2]));
                    }
                }
            }
        }
        // A legend swatch per curve, top right.
        for y in 10 + 14 * c as u32..18 + 14 * c as u32 {
            for x in w - 60..w - 20 {
                img.put_pixel(x, y, image::Rgb(colours[c % 2]));
            }
        }
    }
    img.save(path).unwrap();
    println!(
        "wrote {} ({title}: log-log, x = cumulative GPU ms, y = relMSE; red = {}, blue = {})",
        path.display(),
        curves[0].name,
        curves[1].name
    );
}

fn main() {
    let ctx = GpuContext::new(&GpuConfig::from_env()).expect("no Vulkan device with ray queries");
    let out_dir = std::path::Path::new("benchmarks");
    std::fs::create_dir_all(out_dir).unwrap();
    println!("device: {} ({}); lavapipe = CPU", ctx.report().name, ctx.report().driver);
    println!(
        "| scene | method | frames | cumulative GPU ms | relMSE | time to relMSE ≤ 0.01 (ms) |"
    );
    println!("|---|---|---|---|---|---|");
    let (w, h, bounces) = (64u32, 64u32, 2u32);
    for (scene_file, frames, moving) in
        [("scenes/cornell.toml", 32u32, false), ("scenes/moving.toml", 16u32, true)]
    {
        let scene = Scene::load(scene_file).unwrap();
        let reference = |frame: u32| {
            render_path(
                &scene,
                &PathSettings { width: w, height: h, spp: 512, bounces, seed: 11, frame },
                |_, _| {},
            )
        };
        let static_ref = reference(0);
        let options = |method, samples| RenderOptions {
            width: w,
            height: h,
            bounces,
            samples,
            ..RenderOptions::for_scene(&scene, method)
        };
        let (os_options, pt_options) = (options(Method::OsHtex, 2), options(Method::Pt, 1));
        let mut renderers = [
            Renderer::new(&ctx, &scene, &os_options).unwrap(),
            Renderer::new(&ctx, &scene, &pt_options).unwrap(),
        ];
        let mut logs = [RenderLog::new(&os_options), RenderLog::new(&pt_options)];
        let mut curves = vec![
            Curve { name: "os-htex", points: Vec::new() },
            Curve { name: "pt", points: Vec::new() },
        ];
        for f in 0..frames {
            let frame_ref = if moving { reference(f) } else { static_ref.clone() };
            for k in 0..2 {
                let frame = renderers[k].render_frame().unwrap();
                logs[k].push(&frame);
                // The first frame compiles every pipeline on lavapipe: cumulative time counts
                // each frame at the steady mean (from frame 2 on).
                let Some(mean) = logs[k].frame_ms_mean() else { continue };
                let e = if moving {
                    rel_mse(&frame.image, &frame_ref)
                } else {
                    rel_mse(&logs[k].mean_image(), &frame_ref)
                };
                curves[k].points.push((mean * (f + 1) as f64, e));
            }
        }
        let name =
            std::path::Path::new(scene_file).file_stem().unwrap().to_string_lossy().into_owned();
        let mut csv = std::fs::File::create(out_dir.join(format!("restir_{name}.csv"))).unwrap();
        writeln!(csv, "frame,os_htex_ms,os_htex_relmse,pt_ms,pt_relmse").unwrap();
        for f in 0..curves[0].points.len() {
            let (a, b) = (curves[0].points[f], curves[1].points[f]);
            writeln!(csv, "{},{:.3},{:.6},{:.3},{:.6}", f + 2, a.0, a.1, b.0, b.1).unwrap();
        }
        for c in &curves {
            let last = c.points.last().unwrap();
            let hit = c
                .points
                .iter()
                .find(|p| p.1 <= 0.01)
                .map_or("—".to_string(), |p| format!("{:.0}", p.0));
            println!("| {name} | {} | {frames} | {:.0} | {:.4} | {hit} |", c.name, last.0, last.1);
        }
        plot(&out_dir.join(format!("restir_{name}.png")), &name, &curves);
        println!("wrote {}", out_dir.join(format!("restir_{name}.csv")).display());
    }
}
