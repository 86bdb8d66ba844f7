//! os-htex's accumulated error split into its two parts: noise, which falls as 1/frames, and
//! texel-space interpolation error, which stays and falls with texel density. Direct lighting on
//! the Cornell box at 64² against the pixel-exact CPU direct reference; relMSE(N) after N frames
//! is fitted as a + b/N (least squares over N = 4…64): a is the interpolation part, b/N the noise.
//! Density is changed by the lod bias (−1 shades 2×2 texels per pixel footprint). With GI
//! (2 bounces) the reference is the CPU path tracer at 4096 spp. Each setting runs with the
//! filter blending across every edge (crease angle 180°) and with the default crease angle.
//!
//! `cargo bench --bench error_split [-- MORE_SCENES.toml …]`

use shadel::engine::gpu::{GpuConfig, GpuContext};
use shadel::engine::reference::{rel_mse, render_direct, CpuScene};
use shadel::engine::render::{Method, RenderOptions, Renderer};
use shadel::engine::report::RenderLog;
use shadel::engine::scene::Scene;

struct Split {
    allocated: u32,
    /// The interpolation part a and the noise coefficient b of relMSE(N) ≈ a + b/N.
    a: f64,
    b: f64,
    last: f64,
}

fn split(
    ctx: &GpuContext,
    scene: &Scene,
    reference: &[[f32; 4]],
    (w, h): (u32, u32),
    bounces: u32,
    lod_bias: f32,
    crease: f32,
) -> Split {
    let mut options = RenderOptions {
        width: w,
        height: h,
        bounces,
        samples: 2,
        ..RenderOptions::for_scene(scene, Method::OsHtex)
    };
    options.os_htex.lod_bias = lod_bias;
    options.os_htex.crease_angle = crease;
    let mut r = Renderer::new(ctx, scene, &options).unwrap();
    let mut log = RenderLog::new(&options);
    let mut points = Vec::new();
    let mut allocated = 0;
    for n in 1..=64u32 {
        let f = r.render_frame().unwrap();
        allocated = f.stats.allocated;
        log.push(&f);
        if n >= 4 && n.is_power_of_two() {
            points.push((n as f64, rel_mse(&log.mean_image(), reference)));
        }
    }
    // Least squares of e = a + b·x with x = 1/N.
    let k = points.len() as f64;
    let (sx, sy) = points.iter().fold((0.0, 0.0), |(sx, sy), (n, e)| (sx + 1.0 / n, sy + e));
    let (sxx, sxy) =
        points.iter().fold((0.0, 0.0), |(sxx, sxy), (n, e)| (sxx + 1.0 / (n * n), sxy + e / n));
    let b = (k * sxy - sx * sy) / (k * sxx - sx * sx);
    let a = (sy - b * sx) / k;
    Split { allocated, a, b, last: points.last().unwrap().1 }
}

fn direct_reference(scene: &Scene, (w, h): (u32, u32)) -> Vec<[f32; 4]> {
    let lights = shadel::engine::shading::LightList::build(scene, &scene.at_frame(0));
    render_direct(scene, &CpuScene::new(scene), &lights, &scene.camera.frame(w, h), 4096, 7)
}

fn main() {
    let ctx = GpuContext::new(&GpuConfig::from_env()).expect("no Vulkan device with ray queries");
    println!("device: {} ({}); lavapipe = CPU", ctx.report().name, ctx.report().driver);
    let size = (64u32, 64u32);
    let scene = Scene::load("scenes/cornell.toml").unwrap();
    let direct = direct_reference(&scene, size);
    let gi = shadel::engine::reference::render_path(
        &scene,
        &shadel::engine::reference::PathSettings {
            width: size.0,
            height: size.1,
            spp: 4096,
            bounces: 2,
            seed: 7,
            frame: 0,
        },
        |_, _| {},
    );
    println!("| bounces | lod bias | crease angle | shadels allocated | interpolation part a | noise b (relMSE·frames) | relMSE at 64 frames | noise share at 64 |");
    println!("|---|---|---|---|---|---|---|---|");
    let default_crease = shadel::engine::object_space::DEFAULT_CREASE_ANGLE;
    let settings = [(0u32, 0.0f32), (0, -1.0), (2, 0.0), (2, -1.0)];
    for (bounces, lod_bias, crease) in
        settings.into_iter().flat_map(|(b, l)| [(b, l, 180.0f32), (b, l, default_crease)])
    {
        let s = split(
            &ctx,
            &scene,
            if bounces == 0 { &direct } else { &gi },
            size,
            bounces,
            lod_bias,
            crease,
        );
        println!(
            "| {bounces} | {lod_bias} | {crease}° | {} | {:.5} | {:.4} | {:.5} | {:.0} % |",
            s.allocated,
            s.a,
            s.b,
            s.last,
            100.0 * (s.b / 64.0) / s.last
        );
    }
    // The crease angle on curved and mixed surfaces (direct light, lod bias −1). Shading uses face
    // normals, so irradiance really is discontinuous at every edge between non-coplanar faces.
    println!();
    println!(
        "| scene | crease angle | shadels allocated | interpolation part a | relMSE at 64 frames |"
    );
    println!("|---|---|---|---|---|");
    // Scene files given after `--` join the sweep (e.g. a scanned mesh in a lit box).
    let extra: Vec<String> = std::env::args().skip(1).filter(|a| a.ends_with(".toml")).collect();
    for path in
        ["scenes/table.toml".to_string(), "scenes/torus.toml".to_string()].into_iter().chain(extra)
    {
        let scene = Scene::load(&path).unwrap();
        let name = scene.name.clone();
        let direct = direct_reference(&scene, size);
        for crease in [180.0f32, 60.0, 45.0, 30.0, 15.0, 10.0, 5.0, 1.0] {
            let s = split(&ctx, &scene, &direct, size, 0, -1.0, crease);
            println!("| {name} | {crease}° | {} | {:.5} | {:.5} |", s.allocated, s.a, s.last);
        }
    }
}
