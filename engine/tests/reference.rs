//! The CPU reference path tracer: with no bounces it agrees with the direct-lighting reference,
//! bounces add light, results are deterministic per seed, and the cache key follows the inputs.

use std::path::PathBuf;

use shadel_engine::reference::{
    cache_key, rel_mse, render_direct, render_path, CpuScene, PathSettings,
};
use shadel_engine::scene::Scene;
use shadel_engine::shading::LightList;

fn cornell() -> Scene {
    Scene::load(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes/cornell.toml")).unwrap()
}

fn mean(img: &[[f32; 4]]) -> f64 {
    img.iter().map(|p| (p[0] + p[1] + p[2]) as f64).sum::<f64>() / img.len() as f64
}

#[test]
fn zero_bounces_is_direct_lighting() {
    let scene = cornell();
    let s = PathSettings { width: 32, height: 32, spp: 256, bounces: 0, seed: 1, frame: 0 };
    let path = render_path(&scene, &s, |_, _| {});
    let lights = LightList::build(&scene, &scene.at_frame(0));
    let direct =
        render_direct(&scene, &CpuScene::new(&scene), &lights, &scene.camera.frame(32, 32), 256, 7);
    let e = rel_mse(&path, &direct);
    assert!(e < 0.01, "relMSE {e}");
}

#[test]
fn bounces_add_light_and_seeds_are_deterministic() {
    let scene = cornell();
    let s0 = PathSettings { width: 24, height: 24, spp: 64, bounces: 0, seed: 1, frame: 0 };
    let s2 = PathSettings { bounces: 2, ..s0 };
    let (i0, i2) = (render_path(&scene, &s0, |_, _| {}), render_path(&scene, &s2, |_, _| {}));
    let (m0, m2) = (mean(&i0), mean(&i2));
    // The emitter's own pixels dominate the mean; the rest gains about a fifth.
    assert!(m2 > 1.1 * m0, "indirect light missing: {m0} → {m2}");
    // Pixels in full shadow of the light (not the background: it stays black) are lit only by
    // bounces.
    let lit_by_bounces = i0
        .iter()
        .zip(&i2)
        .filter(|(a, b)| a[0] + a[1] + a[2] < 1e-4 && b[0] + b[1] + b[2] > 1e-3)
        .count();
    assert!(lit_by_bounces > 5, "only {lit_by_bounces} shadowed pixels gained light");
    let a = render_path(&scene, &s2, |_, _| {});
    let b = render_path(&scene, &s2, |_, _| {});
    assert_eq!(a, b, "same seed, same image");
    assert!(a.iter().all(|p| p.iter().all(|c| c.is_finite() && *c >= 0.0)));
    let rows = std::sync::atomic::AtomicU32::new(0);
    render_path(&scene, &s0, |_, _| {
        rows.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    });
    assert_eq!(rows.into_inner(), 24, "progress is reported once per row");
}

#[test]
fn cache_key_follows_scene_and_settings() {
    let scene = cornell();
    let s = PathSettings { width: 32, height: 32, spp: 16, bounces: 2, seed: 1, frame: 0 };
    let k = cache_key(&scene, &s);
    assert_eq!(k, cache_key(&cornell(), &s));
    assert_ne!(k, cache_key(&scene, &PathSettings { spp: 17, ..s }));
    assert_ne!(k, cache_key(&scene, &PathSettings { bounces: 1, ..s }));
    let mut moved = scene.clone();
    moved.meshes[0].positions[0].x += 1e-3;
    assert_ne!(k, cache_key(&moved, &s));
    let mut recoloured = scene.clone();
    recoloured.materials[0].base_color.x *= 0.5;
    assert_ne!(k, cache_key(&recoloured, &s));
}
