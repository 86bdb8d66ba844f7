//! Against an independent renderer: the Cornell box without its ceiling light, lit through its
//! open front by a sun and a constant sky (`scenes/cornell-outdoors.toml`), rendered by Mitsuba 3
//! at 16 384 paths per pixel through the pixel centres
//! (`benchmarks/independent/mitsuba_reference.py`, its EXR committed in `tests/data`). The CPU
//! reference and the GPU path tracer match it: mean within 2 %, relMSE at most 0.02.

mod common;

use shadel::engine::reference::{rel_mse, render_path, PathSettings};
use shadel::engine::render::{Method, RenderOptions, Renderer};
use shadel::engine::scene::Scene;

fn mitsuba() -> (u32, u32, Vec<[f32; 4]>) {
    let path = common::repo("tests/data/cornell-outdoors.mitsuba.exr");
    let (w, h, mut px) = shadel::engine::scene::exr_file::read_rgba(&path).unwrap();
    px.iter_mut().for_each(|p| p[3] = 1.0);
    (w, h, px)
}

fn mean(img: &[[f32; 4]]) -> f64 {
    img.iter().map(|p| (p[0] + p[1] + p[2]) as f64).sum::<f64>() / (3 * img.len()) as f64
}

/// Compares `img` with the other renderer's image, printing both numbers.
fn check(what: &str, img: &[[f32; 4]], other: &[[f32; 4]]) {
    let (m, o) = (mean(img), mean(other));
    let e = rel_mse(img, other);
    eprintln!(
        "{what}: mean {m:.5} against Mitsuba's {o:.5} ({:+.2} %), relMSE {e:.5}",
        100.0 * (m / o - 1.0)
    );
    assert!((m / o - 1.0).abs() <= 0.02, "{what}: mean {m} against Mitsuba's {o}");
    assert!(e <= 0.02, "{what}: relMSE {e} against Mitsuba");
}

#[test]
fn the_cpu_reference_and_pt_match_mitsuba_under_a_sun_and_a_sky() {
    let scene = Scene::load(common::repo("scenes/cornell-outdoors.toml")).unwrap();
    let (w, h, other) = mitsuba();
    assert_eq!((w, h), (scene.settings.width, scene.settings.height));
    let bounces = scene.settings.bounces;
    let settings = PathSettings { width: w, height: h, spp: 256, bounces, seed: 1, frame: 0 };
    check("CPU reference", &render_path(&scene, &settings, |_, _| {}), &other);

    let ctx = common::gpu();
    let options = RenderOptions {
        width: w,
        height: h,
        samples: 8,
        ..RenderOptions::for_scene(&scene, Method::Pt)
    };
    let mut r = Renderer::new(&ctx, &scene, &options).unwrap();
    let (img, _, log) = common::render_mean(&mut r, 32);
    assert_eq!(log.sanitized(), 0);
    check("pt", &img, &other);
    common::finish(ctx);
}
