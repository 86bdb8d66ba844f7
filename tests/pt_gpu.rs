//! The GPU path tracer against its CPU twin: the same random streams give (nearly) the same
//! paths, so the images agree pixel by pixel up to paths that diverge on float differences.
mod common;

use shadel::engine::reference::{rel_mse, render_path, PathSettings};
use shadel::engine::scene::Scene;

#[test]
fn gpu_path_tracer_matches_cpu_twin() {
    let ctx = common::gpu();
    for (name, bounces) in [("cornell.toml", 2u32), ("table.toml", 1)] {
        let scene = Scene::load(common::repo(&format!("scenes/{name}"))).unwrap();
        let (w, h, frames) = (32u32, 32u32, 16u32);
        let mut pt = common::pt(&ctx, &scene, w, h, bounces, 1);
        let mut gpu = vec![[0.0f32; 4]; (w * h) as usize];
        for _ in 0..frames {
            let f = pt.render_frame().unwrap();
            assert_eq!(f.stats.sanitized, 0);
            for (a, p) in gpu.iter_mut().zip(&f.image) {
                for c in 0..3 {
                    a[c] += p[c] / frames as f32;
                }
            }
        }
        let cpu = render_path(&scene, &PathSettings { width: w, height: h, spp: frames, bounces, seed: 0, frame: 0 }, |_, _| {});
        let close = gpu.iter().zip(&cpu).filter(|(a, b)| (0..3).all(|c| (a[c] - b[c]).abs() <= 1e-3 * (1.0 + b[c].abs()))).count();
        let e = rel_mse(&gpu, &cpu);
        eprintln!("{name}: {close}/{} pixels agree to 1e-3, relMSE {e:.2e}", w * h);
        assert!(close as f64 >= 0.95 * (w * h) as f64, "{name}: only {close} pixels agree");
        assert!(e < 1e-3, "{name}: relMSE {e}");
    }
    common::finish(ctx);
}
