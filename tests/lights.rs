//! The lights that are not triangles (a sky, a sun, a point light) in every method and the CPU
//! reference, against their closed forms on a Lambertian plane: under a sky of radiance L the
//! plane is ρ·L; under a sun of irradiance E at θ from its normal ρ·E·cos θ / π; below a point
//! light of intensity I at height h, ρ·I / (π h²); a camera ray that leaves the scene sees the
//! sky.

mod common;

use shadel::engine::options::DirectLight;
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
    check_with(name, lights, expected, at_centre, tolerance, false, 2)
}

/// [`check`] over `frames` frames, and with `dark_corners` that the image's first pixel is
/// black.
fn check_with(
    name: &str,
    lights: &str,
    expected: f64,
    at_centre: bool,
    tolerance: f64,
    dark_corners: bool,
    frames: usize,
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
    // The object-space methods with direct light per texel (the default) and per pixel.
    let variants = [
        (Method::OsHtex, DirectLight::Texel),
        (Method::OsHtex, DirectLight::Pixel),
        (Method::OsUv, DirectLight::Texel),
        (Method::OsUv, DirectLight::Pixel),
        (Method::SsRestir, DirectLight::Texel),
        (Method::Pt, DirectLight::Texel),
    ];
    for (method, direct) in variants {
        let mut options = RenderOptions {
            width: SIZE,
            height: SIZE,
            samples: 2,
            ..RenderOptions::for_scene(&scene, method)
        };
        options.os_htex.direct_light = direct;
        let method =
            format!("{method} (direct light per {})", format!("{direct:?}").to_lowercase());
        let mut r = Renderer::new(&ctx, &scene, &options).unwrap();
        let (img, _, log) = common::render_mean(&mut r, frames);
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
    check_with("spot", spot, RHO / std::f64::consts::PI, true, 0.02, true, 2);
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

/// A map written for a test, by absolute path (the scene file is written elsewhere).
fn map_file(name: &str, map: &shadel::engine::scene::EnvMap) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("shadel-maps-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.hdr"));
    map.save_hdr(&path).unwrap();
    path
}

#[test]
fn under_a_uniform_environment_map_a_plane_is_albedo_times_radiance() {
    use shadel::engine::scene::EnvMap;
    let texels = vec![glam::Vec3::splat(0.5); 32 * 16];
    let map = map_file("uniform", &EnvMap::from_texels(32, 16, texels, 0.0, 1.0).unwrap());
    // scale 2: radiance 1.
    let sky =
        format!("[sky]\nmap = {:?}\nscale = 2.0\nrotate_y = 30.0\n", map.display().to_string());
    // Unlike a constant sky's cosine samples, the map's samples (by solid angle) carry noise:
    // 64 frames bring it below the tolerance (at 512 every method is within 0.3 %).
    check_with("uniform map", &sky, RHO, false, 0.01, false, 64);
}

/// The environment map with a bright sun disc (`scenes/sky/bright-spot.hdr`) over the plane:
/// sampled by importance, path tracing's error after 16 frames is at least 4× lower than when
/// the map is sampled by cosine, so it reaches an error in at least 4× fewer frames (relMSE of
/// an unbiased estimate falls as 1/frames). The camera sees the map where it misses the plane.
#[test]
fn importance_sampling_a_bright_spot_needs_four_times_fewer_frames_than_cosine() {
    use shadel::engine::reference::rel_mse;
    let map = common::repo("scenes/sky/bright-spot.hdr");
    let sky = |sampling: &str| {
        format!("[sky]\nmap = {:?}\nsampling = \"{sampling}\"\n", map.display().to_string())
    };
    let importance = plane_under("map-importance", &sky("map"));
    let cosine = plane_under("map-cosine", &sky("cosine"));
    let settings =
        PathSettings { width: SIZE, height: SIZE, spp: 1024, bounces: 2, seed: 9, frame: 0 };
    let reference = render_path(&importance, &settings, |_, _| {});
    let ctx = common::gpu();
    let mut errors = Vec::new();
    for scene in [&importance, &cosine] {
        let options = RenderOptions {
            width: SIZE,
            height: SIZE,
            samples: 1,
            ..RenderOptions::for_scene(scene, Method::Pt)
        };
        let mut r = Renderer::new(&ctx, scene, &options).unwrap();
        let (img, _, log) = common::render_mean(&mut r, 16);
        assert_eq!(log.sanitized(), 0);
        errors.push(rel_mse(&img, &reference));
    }
    eprintln!(
        "relMSE after 16 frames: importance {:.5}, cosine {:.5} ({:.1}×)",
        errors[0],
        errors[1],
        errors[1] / errors[0]
    );
    assert!(errors[1] >= 4.0 * errors[0], "{errors:?}");
    // Both converge to one image: cosine sampling is only slower (at 4096 paths its mean is
    // still ±1 % noise).
    let cos_ref = render_path(&cosine, &PathSettings { spp: 4096, ..settings }, |_, _| {});
    let (a, b) = (means(&reference).0, means(&cos_ref).0);
    assert!((a / b - 1.0).abs() < 0.03, "importance {a} against cosine {b}");
    common::finish(ctx);
}

#[test]
fn a_camera_ray_that_leaves_the_scene_sees_the_environment_map() {
    use shadel::engine::scene::EnvMap;
    // A map of distinct texels: each pixel shows the one its direction falls in.
    let texels = (0..64 * 32)
        .map(|i| glam::Vec3::new((i % 64) as f32 / 64.0, (i / 64) as f32 / 32.0, 0.25))
        .collect();
    let map = map_file("distinct", &EnvMap::from_texels(64, 32, texels, 45.0, 1.0).unwrap());
    let mut scene =
        plane_under("map-view", &format!("[sky]\nmap = {:?}\n", map.display().to_string()));
    scene.camera.target = scene.camera.eye + glam::Vec3::new(0.3, 1.0, 0.1);
    let settings = PathSettings { width: 16, height: 16, spp: 1, bounces: 2, seed: 3, frame: 0 };
    let want = render_path(&scene, &settings, |_, _| {});
    let ctx = common::gpu();
    for method in [Method::OsHtex, Method::OsUv, Method::SsRestir, Method::Pt] {
        let options =
            RenderOptions { width: 16, height: 16, ..RenderOptions::for_scene(&scene, method) };
        let mut r = Renderer::new(&ctx, &scene, &options).unwrap();
        let (img, _, _) = common::render_mean(&mut r, 1);
        // A direction on a texel's edge may round to either side on the GPU.
        let off = img.iter().zip(&want).filter(|(a, b)| a[..3] != b[..3]).count();
        assert!(
            off <= 4,
            "{method}: {off} of 256 pixels differ from the map, e.g. {:?} against {:?}",
            img[0],
            want[0]
        );
    }
    common::finish(ctx);
}
