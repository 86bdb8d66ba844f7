//! The lights that are not triangles (a sky, a sun, a point light) in every method and the CPU
//! reference, against their closed forms on a Lambertian plane: under a sky of radiance L the
//! plane is ρ·L; under a sun of irradiance E at θ from its normal ρ·E·cos θ / π; below a point
//! light of intensity I at height h, ρ·I / (π h²); a camera ray that leaves the scene sees the
//! sky.

mod common;

use shadel::engine::reference::{render_path, PathSettings};
use shadel::engine::render::{Method, RenderOptions, Renderer};
use shadel::engine::scene::Scene;

const RHO: f64 = 0.5;
const SIZE: u32 = 32;

/// A grey plane ([-4, 4]² at y = 0) seen from straight above, lit by `lights` (scene-file TOML).
fn plane_under(name: &str, lights: &str) -> Scene {
    let dir = std::env::temp_dir().join(format!("shadel-lights-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.toml"));
    let toml = format!(
        "[camera]\neye = [0.0, 2.0, 0.0]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 0.0, -1.0]\nfov_y = 30.0\n\n\
         [render]\nsize = [{SIZE}, {SIZE}]\nframes = 4\nbounces = 2\n\n\
         [[object]]\ngenerator = {{ kind = \"plane\", resolution = 8 }}\nscale = 4.0\nbase_color = [{RHO}, {RHO}, {RHO}]\n\n{lights}"
    );
    std::fs::write(&path, toml).unwrap();
    let scene = Scene::load(&path).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    scene
}

/// The mean grey value over the whole image, and over its 2 × 2 centre pixels.
fn means(img: &[[f32; 4]]) -> (f64, f64) {
    let grey = |p: &[f32; 4]| (p[0] + p[1] + p[2]) as f64 / 3.0;
    let all = img.iter().map(grey).sum::<f64>() / img.len() as f64;
    let c = (SIZE / 2) as usize;
    let centre = [(c - 1, c - 1), (c - 1, c), (c, c - 1), (c, c)]
        .iter()
        .map(|&(y, x)| grey(&img[y * SIZE as usize + x]))
        .sum::<f64>()
        / 4.0;
    (all, centre)
}

/// Renders the plane under `lights` with every method and the CPU reference, and checks the
/// image's mean (or, `at_centre`, its centre's) against `expected` within `tolerance`.
fn check(name: &str, lights: &str, expected: f64, at_centre: bool, tolerance: f64) {
    check_with(name, lights, expected, at_centre, tolerance, false)
}

/// [`check`], and with `dark_corners` that the image's first pixel is black.
fn check_with(
    name: &str,
    lights: &str,
    expected: f64,
    at_centre: bool,
    tolerance: f64,
    dark_corners: bool,
) {
    let ctx = common::gpu();
    let scene = plane_under(name, lights);
    assert!(scene.has_light(), "{name}");
    let pick = |img: &[[f32; 4]]| {
        let (all, centre) = means(img);
        if at_centre {
            centre
        } else {
            all
        }
    };
    for method in [Method::OsHtex, Method::OsUv, Method::SsRestir, Method::Pt] {
        let options = RenderOptions {
            width: SIZE,
            height: SIZE,
            samples: 2,
            ..RenderOptions::for_scene(&scene, method)
        };
        let mut r = Renderer::new(&ctx, &scene, &options).unwrap();
        let (img, _, log) = common::render_mean(&mut r, 2);
        assert_eq!(log.sanitized(), 0, "{name}, {method}");
        let got = pick(&img);
        eprintln!("{name}, {method}: {got:.4} against {expected:.4}");
        let corner = img[0][0].max(img[0][1]).max(img[0][2]);
        assert!(!dark_corners || corner == 0.0, "{name}, {method}: corner {corner}, not black");
        assert!(
            (got / expected - 1.0).abs() <= tolerance,
            "{name}, {method}: {got} against the closed form {expected}"
        );
    }
    let settings =
        PathSettings { width: SIZE, height: SIZE, spp: 4, bounces: 2, seed: 3, frame: 0 };
    let got = pick(&render_path(&scene, &settings, |_, _| {}));
    eprintln!("{name}, CPU reference: {got:.4} against {expected:.4}");
    assert!(
        (got / expected - 1.0).abs() <= tolerance,
        "{name}, the CPU reference: {got} against the closed form {expected}"
    );
    common::finish(ctx);
}

#[test]
fn under_a_constant_sky_a_plane_is_albedo_times_radiance() {
    check("sky", "[sky]\nradiance = [1.0, 1.0, 1.0]\n", RHO, false, 0.01);
}

#[test]
fn under_a_sun_a_plane_is_albedo_times_irradiance_times_cosine_over_pi() {
    let theta = 60f64.to_radians();
    let sun = format!(
        "[[light]]\nkind = \"sun\"\ndirection = [{}, {}, 0.0]\nirradiance = [2.0, 2.0, 2.0]\n",
        theta.sin(),
        theta.cos()
    );
    check("sun", &sun, RHO * 2.0 * theta.cos() / std::f64::consts::PI, false, 0.01);
}

#[test]
fn below_a_point_light_a_plane_is_albedo_times_intensity_over_pi_h_squared() {
    let point =
        "[[light]]\nkind = \"point\"\nposition = [0.0, 1.0, 0.0]\nintensity = [1.0, 1.0, 1.0]\n";
    check("point", point, RHO / std::f64::consts::PI, true, 0.02);
}

#[test]
fn below_a_spot_light_a_plane_is_lit_inside_its_cone_only() {
    // Full within 10° of straight down, nothing beyond 20°: the image's corners are 28° off.
    let spot = "[[light]]\nkind = \"spot\"\nposition = [0.0, 1.0, 0.0]\ndirection = [0.0, -1.0, 0.0]\nintensity = [1.0, 1.0, 1.0]\ninner_angle = 10.0\nouter_angle = 20.0\n";
    check_with("spot", spot, RHO / std::f64::consts::PI, true, 0.02, true);
}

#[test]
fn a_camera_ray_that_leaves_the_scene_sees_the_sky() {
    let ctx = common::gpu();
    let mut scene = plane_under("sky-view", "[sky]\nradiance = [0.25, 0.5, 1.0]\n");
    scene.camera.target = scene.camera.eye + glam::Vec3::Y;
    for method in [Method::OsHtex, Method::OsUv, Method::SsRestir, Method::Pt] {
        let options =
            RenderOptions { width: 8, height: 8, ..RenderOptions::for_scene(&scene, method) };
        let mut r = Renderer::new(&ctx, &scene, &options).unwrap();
        let (img, _, _) = common::render_mean(&mut r, 1);
        assert!(img.iter().all(|p| p[..3] == [0.25, 0.5, 1.0]), "{method}: {:?}", img[0]);
    }
    let settings = PathSettings { width: 8, height: 8, spp: 1, bounces: 2, seed: 3, frame: 0 };
    let img = render_path(&scene, &settings, |_, _| {});
    assert!(img.iter().all(|p| p[..3] == [0.25, 0.5, 1.0]), "the CPU reference: {:?}", img[0]);
    common::finish(ctx);
}
