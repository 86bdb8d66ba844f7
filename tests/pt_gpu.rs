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
        let (gpu, _, log) = common::render_mean(&mut pt, frames as usize);
        assert_eq!(log.sanitized(), 0);
        let cpu = render_path(
            &scene,
            &PathSettings { width: w, height: h, spp: frames, bounces, seed: 0, frame: 0 },
            |_, _| {},
        );
        let close = gpu
            .iter()
            .zip(&cpu)
            .filter(|(a, b)| (0..3).all(|c| (a[c] - b[c]).abs() <= 1e-3 * (1.0 + b[c].abs())))
            .count();
        let e = rel_mse(&gpu, &cpu);
        let same = gpu.iter().zip(&cpu).filter(|(a, b)| a[..3] == b[..3]).count();
        eprintln!(
            "{name}: {same}/{} pixels identical, {close} agree to 1e-3, relMSE {e:.2e}",
            w * h
        );
        assert!(close as f64 >= 0.95 * (w * h) as f64, "{name}: only {close} pixels agree");
        assert!(e < 1e-3, "{name}: relMSE {e}");
    }
    common::finish(ctx);
}
