//! Light-transport invariants every method keeps: the same scene far from the origin renders as
//! it does at the origin (shadow rays are offset at both ends, with direction and length taken
//! between the offset points).

mod common;

use glam::{Mat4, Vec3};
use shadel::engine::render::{Method, RenderOptions, Renderer};
use shadel::engine::scene::Scene;

fn translated(scene: &Scene, by: Vec3) -> Scene {
    let mut s = scene.clone();
    for inst in &mut s.instances {
        inst.transform = Mat4::from_translation(by) * inst.transform;
    }
    s.camera.eye += by;
    s.camera.target += by;
    s
}

fn mean_luminance(ctx: &shadel::engine::gpu::GpuContext, scene: &Scene, method: Method) -> f64 {
    let options = RenderOptions { width: 32, height: 32, bounces: 0, samples: 4, ..RenderOptions::for_scene(scene, method) };
    let mut r = Renderer::new(ctx, scene, &options).unwrap();
    let (img, _, log) = common::render_mean(&mut r, 6);
    assert_eq!(log.sanitized(), 0);
    img.iter().map(|p| (p[0] + p[1] + p[2]) as f64).sum::<f64>() / img.len() as f64
}

#[test]
fn direct_light_does_not_change_far_from_the_origin() {
    let ctx = common::gpu();
    let scene = Scene::load(common::repo("scenes/cornell.toml")).unwrap();
    let cpu = |s: &Scene| {
        let settings = shadel::engine::reference::PathSettings { width: 32, height: 32, spp: 24, bounces: 0, seed: 5, frame: 0 };
        let img = shadel::engine::reference::render_path(s, &settings, |_, _| {});
        img.iter().map(|p| (p[0] + p[1] + p[2]) as f64).sum::<f64>() / img.len() as f64
    };
    for method in [Method::OsHtex, Method::SsRestir, Method::Pt] {
        let at_origin = mean_luminance(&ctx, &scene, method);
        for d in [1e2f32, 1e3, 1e4] {
            let far = mean_luminance(&ctx, &translated(&scene, Vec3::new(d, 0.5 * d, -d)), method);
            eprintln!("{method} at |t| ≈ {d:e}: mean {far:.4} against {at_origin:.4}");
            // Same random streams; only float positions differ: within 2 %.
            assert!((far / at_origin - 1.0).abs() < 0.02, "{method} at translation {d:e}: {far} against {at_origin}");
        }
    }
    let (near, far) = (cpu(&scene), cpu(&translated(&scene, Vec3::splat(1e3))));
    eprintln!("CPU reference: {far:.4} against {near:.4}");
    assert!((far / near - 1.0).abs() < 0.02, "the CPU reference at translation 1e3: {far} against {near}");
    common::finish(ctx);
}
