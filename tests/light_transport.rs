//! Light-transport invariants every method keeps: the same scene far from the origin renders as
//! it does at the origin (shadow rays are offset at both ends, with direction and length taken
//! between the offset points).

mod common;

use glam::{Mat4, Vec3};
use shadel::engine::options::DirectLight;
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
    let options = RenderOptions {
        width: 32,
        height: 32,
        bounces: 0,
        samples: 4,
        ..RenderOptions::for_scene(scene, method)
    };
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
        let settings = shadel::engine::reference::PathSettings {
            width: 32,
            height: 32,
            spp: 24,
            bounces: 0,
            seed: 5,
            frame: 0,
        };
        let img = shadel::engine::reference::render_path(s, &settings, |_, _| {});
        img.iter().map(|p| (p[0] + p[1] + p[2]) as f64).sum::<f64>() / img.len() as f64
    };
    for method in [Method::OsHtex, Method::SsRestir, Method::Pt] {
        let at_origin = mean_luminance(&ctx, &scene, method);
        for d in [1e2f32, 1e3, 1e4] {
            let far = mean_luminance(&ctx, &translated(&scene, Vec3::new(d, 0.5 * d, -d)), method);
            eprintln!("{method} at |t| ≈ {d:e}: mean {far:.4} against {at_origin:.4}");
            // Same random streams; only float positions differ: within 2 %.
            assert!(
                (far / at_origin - 1.0).abs() < 0.02,
                "{method} at translation {d:e}: {far} against {at_origin}"
            );
        }
    }
    let (near, far) = (cpu(&scene), cpu(&translated(&scene, Vec3::splat(1e3))));
    eprintln!("CPU reference: {far:.4} against {near:.4}");
    assert!(
        (far / near - 1.0).abs() < 0.02,
        "the CPU reference at translation 1e3: {far} against {near}"
    );
    common::finish(ctx);
}

/// The inside of a closed cube whose every surface emits Le = 1 and reflects albedo ρ, seen from
/// its centre (the cube's triangles turned to face inwards).
fn furnace(rho: f32) -> Scene {
    let dir = std::env::temp_dir().join(format!("shadel-furnace-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("furnace-{rho}.toml"));
    let toml = format!(
        "[camera]\neye = [0.0, 0.0, 0.0]\ntarget = [0.0, 0.0, -1.0]\nfov_y = 60.0\n\n[render]\nsize = [24, 24]\nframes = 4\nbounces = 2\n\n\
         [[object]]\ngenerator = {{ kind = \"cube\" }}\nbase_color = [{rho}, {rho}, {rho}]\nemission = [1.0, 1.0, 1.0]\n"
    );
    std::fs::write(&path, toml).unwrap();
    let mut s = Scene::load(&path).unwrap();
    for m in &mut s.meshes {
        for t in &mut m.triangles {
            t.swap(1, 2);
        }
    }
    s
}

/// Le·(1 − ρ^(B+2))/(1 − ρ): emission plus B + 1 reflections (direct light, then B bounces).
fn furnace_radiance(rho: f64, bounces: u32) -> f64 {
    if bounces == shadel::engine::shading::BOUNCES_UNBOUNDED {
        1.0 / (1.0 - rho)
    } else {
        (1.0 - rho.powi(bounces as i32 + 2)) / (1.0 - rho)
    }
}

fn furnace_mean(
    ctx: &shadel::engine::gpu::GpuContext,
    scene: &Scene,
    method: Method,
    bounces: u32,
    frames: usize,
) -> f64 {
    let options = RenderOptions {
        width: 24,
        height: 24,
        bounces,
        samples: 2,
        ..RenderOptions::for_scene(scene, method)
    };
    let mut r = Renderer::new(ctx, scene, &options).unwrap();
    let (img, _, log) = common::render_mean(&mut r, frames);
    assert_eq!(log.sanitized(), 0, "{method}");
    img.iter().map(|p| (p[0] + p[1] + p[2]) as f64 / 3.0).sum::<f64>() / img.len() as f64
}

/// Every method in a furnace at three albedos matches the closed form within 2 % (the first
/// frame of the ReSTIR methods, with no history yet, included). Without MIS, next-event
/// estimation near the cube's concave edges is heavy-tailed: 8 frames left pt 2.2 % high at
/// ρ 0.5, 64 frames brought every method within 0.9 %; 32 frames are the compromise.
#[test]
fn every_method_matches_the_furnace_closed_form() {
    let ctx = common::gpu();
    for rho in [0.5f32, 0.95, 0.99] {
        let scene = furnace(rho);
        for (method, bounces) in [
            (Method::Pt, 0u32),
            (Method::Pt, 6),
            (Method::OsHtex, 0),
            (Method::OsHtex, 6),
            (Method::SsRestir, 6),
        ] {
            let got = furnace_mean(&ctx, &scene, method, bounces, 32);
            let want = furnace_radiance(rho as f64, bounces);
            eprintln!("ρ {rho}, {method}, {bounces} bounces: {got:.4} against {want:.4}");
            assert!(
                (got / want - 1.0).abs() <= 0.02,
                "ρ {rho}, {method}, {bounces} bounces: {got} against {want}"
            );
        }
    }
    common::finish(ctx);
}

/// Unbounded paths (Russian roulette) converge to Le/(1 − ρ) in every method and the CPU
/// reference, and a long bounded path (1000 bounces) is exact where the old 8-bit bounce count
/// was not.
#[test]
fn unbounded_and_long_paths_reach_the_closed_form() {
    use shadel::engine::reference::{render_path, PathSettings};
    use shadel::engine::shading::BOUNCES_UNBOUNDED;
    let ctx = common::gpu();
    for rho in [0.5f32, 0.95, 0.99] {
        let scene = furnace(rho);
        let want = furnace_radiance(rho as f64, BOUNCES_UNBOUNDED);
        // The path length is geometric (mean 1/(1 − ρ)): one path's relative spread is about 1,
        // so tens of thousands of paths are needed for 2 %.
        let got = furnace_mean(&ctx, &scene, Method::Pt, BOUNCES_UNBOUNDED, 96);
        let settings = PathSettings {
            width: 24,
            height: 24,
            spp: 256,
            bounces: BOUNCES_UNBOUNDED,
            seed: 2,
            frame: 0,
        };
        let img = render_path(&scene, &settings, |_, _| {});
        let cpu =
            img.iter().map(|p| (p[0] + p[1] + p[2]) as f64 / 3.0).sum::<f64>() / img.len() as f64;
        eprintln!("ρ {rho}, unbounded: pt {got:.3}, CPU reference {cpu:.3}, closed form {want:.3}");
        assert!((got / want - 1.0).abs() <= 0.02, "ρ {rho}: pt {got} against {want}");
        assert!((cpu / want - 1.0).abs() <= 0.02, "ρ {rho}: CPU reference {cpu} against {want}");
    }
    for rho in [0.5f32, 0.95, 0.99] {
        let scene = furnace(rho);
        let want = furnace_radiance(rho as f64, BOUNCES_UNBOUNDED);
        // The ReSTIR methods' GI samples are unbounded paths too (a texel or pixel per
        // receiver; ss-restir's per-pixel reservoirs are noisier per frame, and cheaper).
        // os-htex shades about one texel per pixel footprint (lod bias 0) every other frame:
        // ~300 heavy-tailed paths a frame, whose mean approaches the closed form from below
        // (ρ 0.95: 3.9 % low after 48 frames, 1.1 % after 160).
        for (method, frames) in [(Method::OsHtex, 160), (Method::SsRestir, 48)] {
            let got = furnace_mean(&ctx, &scene, method, BOUNCES_UNBOUNDED, frames);
            eprintln!("ρ {rho}, unbounded, {method}: {got:.3} against {want:.3}");
            assert!(
                (got / want - 1.0).abs() <= 0.02,
                "ρ {rho}, unbounded, {method}: {got} against {want}"
            );
        }
    }
    let scene = furnace(0.99);
    let got = furnace_mean(&ctx, &scene, Method::Pt, 1000, 2);
    let want = furnace_radiance(0.99, 1000);
    eprintln!("ρ 0.99, 1000 bounces: pt {got:.3} against {want:.3}");
    assert!((got / want - 1.0).abs() <= 0.02);
    common::finish(ctx);
}

/// Irradiance at `p` (normal `n`) from a uniform Lambertian polygon of radiance `le` with
/// vertices `v`, by Lambert's formula: E = le/2 · Σ θ_i n·(r_i × r_i+1)/|r_i × r_i+1|.
fn polygon_irradiance(p: Vec3, n: Vec3, v: &[Vec3], le: f64) -> f64 {
    let mut sum = 0.0f64;
    for i in 0..v.len() {
        let (a, b) = ((v[i] - p).normalize(), (v[(i + 1) % v.len()] - p).normalize());
        let c = a.cross(b);
        let theta = a.dot(b).clamp(-1.0, 1.0).acos() as f64;
        if c.length() > 0.0 {
            sum += theta * n.dot(c.normalize()) as f64;
        }
    }
    0.5 * le * sum.abs()
}

/// A square light over a floor: every method's direct lighting against the closed form —
/// pt and the CPU reference within 1 % of the mean over the floor's pixels, os-htex within 2 %
/// (its texels interpolate the irradiance bilinearly, which a function this smooth allows).
#[test]
fn direct_light_from_a_square_matches_lamberts_formula() {
    use shadel::engine::reference::{render_path, PathSettings};
    let ctx = common::gpu();
    let scene = Scene::load(common::repo("scenes/square-light.toml")).unwrap();
    let (w, h) = (32u32, 32u32);
    let cam = scene.camera.frame(w, h);
    let corners = [
        Vec3::new(-0.25, 1.0, -0.25),
        Vec3::new(0.25, 1.0, -0.25),
        Vec3::new(0.25, 1.0, 0.25),
        Vec3::new(-0.25, 1.0, 0.25),
    ];
    // Analytic radiance of each pixel that sees the floor (ρ/π · E, ρ = 0.5, Le = 10).
    let truth: Vec<Option<f64>> = (0..w * h)
        .map(|i| {
            let d = cam.ray_dir(i % w, i / w, [0.0, 0.0]);
            let t = -cam.origin.y / d.y;
            let p = cam.origin + t * d;
            (t > 0.0 && p.x.abs() < 4.0 && p.z.abs() < 4.0).then(|| {
                0.5 / std::f64::consts::PI * polygon_irradiance(p, Vec3::Y, &corners, 10.0)
            })
        })
        .collect();
    let floor = truth.iter().filter(|t| t.is_some()).count();
    assert!(floor > (w * h) as usize / 2, "the floor fills the view");
    let ratio = |img: &[[f32; 4]]| {
        let (mut got, mut want) = (0.0f64, 0.0f64);
        for (p, t) in img.iter().zip(&truth) {
            if let Some(t) = t {
                got += (p[0] + p[1] + p[2]) as f64 / 3.0;
                want += t;
            }
        }
        got / want
    };
    for (method, bound) in [(Method::Pt, 0.01), (Method::SsRestir, 0.01), (Method::OsHtex, 0.02)] {
        let options = RenderOptions {
            width: w,
            height: h,
            bounces: 0,
            // The leaks compared are a few per cent of the slab's radiance: at 4 samples the
            // texels' noise (seeded by virtual address, so by layout) is of the same size.
            samples: 16,
            ..RenderOptions::for_scene(&scene, method)
        };
        let mut r = Renderer::new(&ctx, &scene, &options).unwrap();
        let (img, _, _) = common::render_mean(&mut r, 8);
        let q = ratio(&img);
        eprintln!("{method}: mean over the floor / Lambert's formula = {q:.4}");
        assert!((q - 1.0).abs() <= bound, "{method}: {q}");
    }
    let cpu = render_path(
        &scene,
        &PathSettings { width: w, height: h, spp: 128, bounces: 0, seed: 1, frame: 0 },
        |_, _| {},
    );
    let q = ratio(&cpu);
    eprintln!("CPU reference: {q:.4}");
    assert!((q - 1.0).abs() <= 0.01, "CPU reference: {q}");
    common::finish(ctx);
}

/// A thin slab lit on one side, seen at a grazing angle from its unlit side: with the mip level
/// taken from the footprint's major axis and a filter that blends across every edge, the lit
/// side's texels bleed across the slab's edges into the dark side. Either the crease-aware filter
/// (the default) or the anisotropy clamp stops it.
#[test]
fn grazing_views_do_not_leak_light_across_a_thin_objects_edges() {
    use shadel::engine::reference::{render_direct, CpuScene};
    let ctx = common::gpu();
    let mut scene = Scene::load(common::repo("scenes/thin-slab.toml")).unwrap();
    for p in &mut scene.meshes[scene.instances[0].mesh as usize].positions {
        p.x *= 0.01; // 0.02 thick
    }
    let (w, h) = (48u32, 48u32);
    let lum = |p: &[f32; 4]| (p[0] + p[1] + p[2]) as f64 / 3.0;
    let reference = render_direct(
        &scene,
        &CpuScene::new(&scene),
        &shadel::engine::shading::LightList::build(&scene, &scene.at_frame(0)),
        &scene.camera.frame(w, h),
        64,
        1,
    );
    let mut leak = Vec::new();
    let default_crease = RenderOptions::for_scene(&scene, Method::OsHtex).os_htex.crease_angle;
    // (crease angle, max anisotropy, lod bias): the crease filter at the default footprint, and
    // the anisotropy clamp at the 2×2-texel footprint it was measured at, each against blending
    // across every edge at the same footprint.
    let default_lod = RenderOptions::for_scene(&scene, Method::OsHtex).os_htex.lod_bias;
    for (crease, aniso, lod) in [
        (180.0f32, 1.0f32, default_lod),
        (default_crease, 1.0, default_lod),
        (180.0, 1.0, -1.0),
        (180.0, 2.0, -1.0),
    ] {
        let mut options = RenderOptions {
            width: w,
            height: h,
            bounces: 0,
            samples: 16,
            ..RenderOptions::for_scene(&scene, Method::OsHtex)
        };
        // The texels' filter is what may leak: direct light through it.
        options.os_htex.direct_light = DirectLight::Texel;
        options.os_htex.max_anisotropy = aniso;
        options.os_htex.crease_angle = crease;
        options.os_htex.lod_bias = lod;
        let mut r = Renderer::new(&ctx, &scene, &options).unwrap();
        let (img, _, _) = common::render_mean(&mut r, 4);
        let slab: Vec<usize> = r
            .visibility()
            .unwrap()
            .iter()
            .enumerate()
            .filter(|(_, v)| v.is_hit() && v.instance == 0)
            .map(|(i, _)| i)
            .collect();
        assert!(slab.len() > 100, "the slab's dark side fills part of the view");
        let (got, want) = (
            slab.iter().map(|&i| lum(&img[i])).sum::<f64>() / slab.len() as f64,
            slab.iter().map(|&i| lum(&reference[i])).sum::<f64>() / slab.len() as f64,
        );
        let (a, b): (Vec<[f32; 4]>, Vec<[f32; 4]>) =
            slab.iter().map(|&i| (img[i], reference[i])).unzip();
        let e = shadel::engine::reference::rel_mse(&a, &b);
        eprintln!("crease angle {crease}°, max anisotropy {aniso}, lod bias {lod}: mean radiance on the slab {got:.5} (reference {want:.5}, {} pixels), relMSE {e:.5}", slab.len());
        leak.push((got - want, e));
    }
    for base in [0, 2] {
        assert!(leak[base].0 > 0.0, "blending across every edge at the major-axis level leaks light into the slab: {leak:?}");
    }
    // Measured at lod bias −1: relMSE on the slab 0.0069 blending across every edge; 0.00004
    // with creases at the default crease angle or with the anisotropy clamp at 2. At lod bias 0
    // the crease filter still cuts it to 9e-5 of 0.19; the clamp at 2 only to 0.02.
    for (k, base, what) in [(1, 0, "the crease-aware filter"), (3, 2, "the anisotropy clamp")] {
        assert!(
            leak[k].0.abs() <= 0.5 * leak[base].0 && leak[k].1 < 0.05 * leak[base].1,
            "{what} should cut the leak: {leak:?}"
        );
    }
    common::finish(ctx);
}

/// A camera inside a closed sphere with the light outside sees nothing in any method: one-sided
/// surfaces do not reflect on their back, so the texels' front-side irradiance must not show
/// through (os-htex used to apply it to the inside).
#[test]
fn light_does_not_leak_into_a_closed_mesh() {
    let ctx = common::gpu();
    let dir = std::env::temp_dir().join(format!("shadel-inside-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("inside.toml");
    std::fs::write(&path, "[camera]\neye = [0.0, 0.0, 0.0]\ntarget = [0.0, 0.0, -1.0]\nfov_y = 60.0\n\n[[object]]\ngenerator = { kind = \"sphere\", resolution = 12 }\n\n[[object]]\ngenerator = { kind = \"plane\", resolution = 1 }\nrotate_x = 180.0\ntranslate = [0.0, 2.0, 0.0]\nemission = [10.0, 10.0, 10.0]\n").unwrap();
    let scene = Scene::load(&path).unwrap();
    for method in [Method::OsHtex, Method::SsRestir, Method::Pt] {
        for bounces in [0u32, 2] {
            let options = RenderOptions {
                width: 24,
                height: 24,
                bounces,
                ..RenderOptions::for_scene(&scene, method)
            };
            let mut r = Renderer::new(&ctx, &scene, &options).unwrap();
            let (img, stats, _) = common::render_mean(&mut r, 3);
            let brightest = img.iter().map(|p| p[0].max(p[1]).max(p[2])).fold(0.0f32, f32::max);
            eprintln!("{method}, {bounces} bounces: brightest pixel {brightest}");
            assert!(
                stats.covered_pixels == 24 * 24 || method != Method::OsHtex,
                "the sphere fills the view"
            );
            assert_eq!(
                brightest, 0.0,
                "{method} at {bounces} bounces: light inside a closed sphere"
            );
        }
    }
    common::finish(ctx);
}
