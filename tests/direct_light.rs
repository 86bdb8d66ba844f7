//! Direct light per texel or per pixel in the object-space methods (`DirectLight`): per pixel
//! an accumulated image converges to the reference's contact shadow, which the texels' filter
//! blurs; `auto` takes direct light per texel while the view moves and per pixel once it holds
//! still, frame for frame the same images as the fixed choices.

mod common;

use shadel::engine::options::DirectLight;
use shadel::engine::reference::{rel_mse, render_path, PathSettings};
use shadel::engine::render::{Method, RenderOptions, Renderer};
use shadel::engine::scene::Scene;

const SIZE: u32 = 40;

/// A cube on a grey floor under a small area light, seen from above at an angle; `camera_keys`
/// (scene-file TOML) may move the camera.
fn cube_on_floor(name: &str, camera_keys: &str) -> Scene {
    let dir = std::env::temp_dir().join(format!("shadel-direct-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("scene.toml");
    let toml = format!(
        "[camera]\neye = [0.0, 2.2, 2.2]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 40.0\n{camera_keys}\n\
         [render]\nsize = [{SIZE}, {SIZE}]\nframes = 8\nbounces = 1\n\n\
         [[object]]\ngenerator = {{ kind = \"plane\", resolution = 4 }}\nscale = 2.0\nbase_color = [0.6, 0.6, 0.6]\n\n\
         [[object]]\ngenerator = {{ kind = \"cube\" }}\nscale = 0.3\ntranslate = [0.0, 0.3, 0.0]\nbase_color = [0.7, 0.5, 0.4]\n\n\
         [[object]]\ngenerator = {{ kind = \"plane\", resolution = 1 }}\nrotate_x = 180.0\ntranslate = [0.5, 2.0, 0.3]\nscale = 0.15\nemission = [40.0, 40.0, 40.0]\n"
    );
    std::fs::write(&path, toml).unwrap();
    let scene = Scene::load(&path).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    scene
}

fn renderer(
    ctx: &shadel::engine::gpu::GpuContext,
    scene: &Scene,
    method: Method,
    direct: DirectLight,
) -> Renderer {
    let mut o =
        RenderOptions { width: SIZE, height: SIZE, ..RenderOptions::for_scene(scene, method) };
    o.os_htex.direct_light = direct;
    Renderer::new(ctx, scene, &o).unwrap()
}

#[test]
fn per_pixel_direct_light_converges_where_the_texels_blur_the_contact_shadow() {
    let ctx = common::gpu();
    let scene = cube_on_floor("shadow", "");
    let settings =
        PathSettings { width: SIZE, height: SIZE, spp: 1024, bounces: 1, seed: 7, frame: 0 };
    let reference = render_path(&scene, &settings, |_, _| {});
    for method in [Method::OsHtex, Method::OsUv] {
        let mut err = Vec::new();
        for direct in [DirectLight::Texel, DirectLight::Pixel] {
            let mut r = renderer(&ctx, &scene, method, direct);
            let (img, _, log) = common::render_mean(&mut r, 128);
            assert_eq!(log.sanitized(), 0, "{method}, {direct:?}");
            let e = rel_mse(&img, &reference);
            eprintln!("{method}, direct light per {direct:?}: accumulated relMSE {e:.5}");
            err.push(e);
        }
        assert!(
            err[1] < 0.5 * err[0],
            "{method}: per pixel ({}) should converge below half the texels' error ({})",
            err[1],
            err[0]
        );
    }
    common::finish(ctx);
}

/// One renderer's images, frame by frame.
type Frames = Vec<Vec<[f32; 4]>>;

/// Renders `frames` frames of `scene` with each choice and returns the images per choice, and
/// per frame of the first choice whether it took direct light per pixel.
fn frames_of(scene: &Scene, directs: &[DirectLight], frames: usize) -> (Vec<Frames>, Vec<bool>) {
    let ctx = common::gpu();
    let mut per_pixel = Vec::new();
    let out = directs
        .iter()
        .enumerate()
        .map(|(k, &d)| {
            let mut r = renderer(&ctx, scene, Method::OsHtex, d);
            assert_eq!(r.direct_light_per_pixel(), None, "no frame yet");
            (0..frames)
                .map(|_| {
                    let image = r.render_frame().unwrap().image;
                    if k == 0 {
                        per_pixel.push(r.direct_light_per_pixel().unwrap());
                    }
                    image
                })
                .collect()
        })
        .collect();
    common::finish(ctx);
    (out, per_pixel)
}

#[test]
fn auto_is_per_pixel_on_a_still_view() {
    let scene = cube_on_floor("still", "");
    let (runs, per_pixel) =
        frames_of(&scene, &[DirectLight::Auto, DirectLight::Pixel, DirectLight::Texel], 4);
    assert_eq!(per_pixel, [true; 4], "auto on a still view");
    let [auto, pixel, texel] = &runs[..] else { unreachable!() };
    for (f, ((a, p), t)) in auto.iter().zip(pixel).zip(texel).enumerate() {
        assert!(a == p, "frame {f}: auto differs from per pixel on a still view");
        assert!(a != t, "frame {f}: per texel renders the same as per pixel");
    }
}

#[test]
fn auto_is_per_texel_while_the_camera_moves_and_per_pixel_once_it_stops() {
    // The camera moves over frames 0–3 and holds still from frame 3 on.
    let keys = "[[camera.key]]\nframe = 0\neye = [-0.4, 2.2, 2.2]\ntarget = [0.0, 0.0, 0.0]\n\n\
                [[camera.key]]\nframe = 3\neye = [0.0, 2.2, 2.2]\ntarget = [0.0, 0.0, 0.0]\n";
    let scene = cube_on_floor("moving", keys);
    let (runs, per_pixel) = frames_of(&scene, &[DirectLight::Auto, DirectLight::Texel], 6);
    assert_eq!(per_pixel, [false, false, false, false, true, true], "what auto chose per frame");
    // Frame 4 sees frame 3's view again: per pixel from there on.
    for (f, (auto, texel)) in runs[0].iter().zip(&runs[1]).enumerate() {
        if f < 4 {
            assert!(auto == texel, "frame {f}: auto differs from per texel while moving");
        } else {
            assert!(auto != texel, "frame {f}: auto still per texel on a still view");
        }
    }
}
