//! The object-space denoiser (`--denoise`, `object_space::denoise`): its arithmetic against the
//! GLSL at random inputs, and what it must do to a frame: less error per frame than the raw
//! estimate on a still and on a moving scene, the same brightness, a quiet validation layer, and
//! nodes only where it runs.

mod common;

use glam::{Vec3, Vec4};
use rand::{Rng, SeedableRng};
use shadel::engine::object_space::denoise::{accumulate, tap_weight, variance, History};
use shadel::engine::reference::{rel_mse, render_path, PathSettings};
use shadel::engine::render::{Method, RenderOptions, RenderPlan, Renderer};
use shadel::engine::scene::Scene;
use shadel::engine::test_shaders;

#[test]
fn glsl_denoise_matches_rust() {
    let ctx = common::gpu();
    let mut rng = rand::rngs::SmallRng::seed_from_u64(41);
    let n = 4096usize;
    let mut inp: Vec<Vec4> = Vec::with_capacity(7 * n);
    for _ in 0..n {
        let scale = if rng.gen_bool(0.05) { 1e4 } else { 1.0 };
        let colour = |rng: &mut rand::rngs::SmallRng| {
            Vec3::new(rng.gen_range(0.0..2.0), rng.gen_range(0.0..2.0), rng.gen_range(0.0..2.0))
                * scale
        };
        let m1: f32 = rng.gen_range(0.0..2.0) * scale;
        // Squared means at or above the squared mean, and now and then just below (rounding).
        let m2 = m1 * m1 * rng.gen_range(0.98..2.0);
        let hn = if rng.gen_bool(0.2) { 0.0 } else { rng.gen_range(1..40) as f32 };
        inp.push(colour(&mut rng).extend(rng.gen_range(1..40) as f32));
        // Now and then an estimate far outside the history's bounds.
        let e = if rng.gen_bool(0.2) { colour(&mut rng) * 10.0 } else { colour(&mut rng) };
        inp.push(e.extend(0.0));
        inp.push(Vec4::new(m1, m2, hn, 0.0));
        inp.push(colour(&mut rng).extend(rng.gen_range(0.0..1.0)));
        let np = common::unit(&mut rng);
        inp.push(np.extend(rng.gen_range(0.0..0.5)));
        inp.push(colour(&mut rng).extend(rng.gen_range(0.0..1.0)));
        // Close normals, where the power leaves a weight worth comparing.
        let nq = if rng.gen_bool(0.7) {
            (np + common::unit(&mut rng) * 0.1).normalize()
        } else {
            common::unit(&mut rng)
        };
        inp.push(nq.extend(0.0));
    }
    let got: Vec<Vec4> = common::run_test_kernel(
        &ctx,
        "denoise_test",
        test_shaders::DENOISE_TEST,
        &[bytemuck::cast_slice(&inp)],
        (n * 32) as u64,
        n,
    );
    let rel = |a: f32, b: f32| (a - b).abs() / b.abs().max(1e-3);
    let mut worst = [0.0f32; 3];
    for q in 0..n {
        let v = &inp[7 * q..7 * q + 7];
        let mut mean = v[0].truncate();
        let mut h = History { m1: v[2].x, m2: v[2].y, n: v[2].z };
        accumulate(&mut mean, &mut h, v[1].truncate(), v[0].w);
        let w = tap_weight(
            v[4].w,
            v[3].truncate(),
            v[4].truncate(),
            v[3].w,
            v[5].truncate(),
            v[6].truncate(),
            v[5].w,
        );
        let (g0, g1) = (got[2 * q], got[2 * q + 1]);
        // The history's length is a decision: it must agree exactly.
        assert_eq!(g1.z, h.n, "query {q}: history length");
        worst[0] = worst[0].max((0..3).map(|c| rel(g0[c], mean[c])).fold(0.0, f32::max));
        worst[0] = worst[0].max(rel(g1.x, h.m1)).max(rel(g1.y, h.m2));
        worst[1] = worst[1].max(rel(g0.w, variance(&h)));
        worst[2] = worst[2].max((g1.w - w).abs());
        assert!(g0.is_finite() && g1.is_finite(), "query {q}: non-finite");
    }
    eprintln!(
        "max |GPU − CPU|: accumulation {:.1e} (relative), variance {:.1e}, weight {:.1e}",
        worst[0], worst[1], worst[2]
    );
    assert!(worst[0] < 1e-4 && worst[1] < 1e-3 && worst[2] < 1e-4, "{worst:?}");
    common::finish(ctx);
}

const SIZE: u32 = 96;

/// A sphere over a floor before a wall under a small light; `moving` sends the sphere on a
/// circle (an instance moving every frame).
fn sphere_room(name: &str, moving: bool) -> Scene {
    let dir = std::env::temp_dir().join(format!("shadel-denoise-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("scene.toml");
    let place = if moving {
        "animation = { circle = { center = [0.0, 0.6, 0.0], radius = 0.5, period = 32 } }"
    } else {
        "translate = [0.3, 0.6, 0.2]"
    };
    let toml = format!(
        "[camera]\neye = [0.0, 1.2, 3.5]\ntarget = [0.0, 0.8, 0.0]\nfov_y = 45.0\n\n\
         [render]\nsize = [{SIZE}, {SIZE}]\nframes = 16\nbounces = 1\n\n\
         [[object]]\ngenerator = {{ kind = \"plane\", resolution = 4 }}\nscale = 2.0\nbase_color = [0.7, 0.7, 0.7]\n\n\
         [[object]]\ngenerator = {{ kind = \"plane\", resolution = 4 }}\nrotate_x = 90.0\ntranslate = [0.0, 1.5, -1.0]\nscale = 2.0\nbase_color = [0.6, 0.6, 0.7]\n\n\
         [[object]]\ngenerator = {{ kind = \"sphere\", resolution = 12 }}\nscale = 0.3\nbase_color = [0.8, 0.3, 0.2]\n{place}\n\n\
         [[object]]\ngenerator = {{ kind = \"plane\", resolution = 1 }}\nrotate_x = 180.0\ntranslate = [0.0, 2.5, 0.5]\nscale = 0.3\nemission = [20.0, 20.0, 20.0]\n"
    );
    std::fs::write(&path, toml).unwrap();
    let scene = Scene::load(&path).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    scene
}

fn luminance_mean(img: &[[f32; 4]]) -> f64 {
    img.iter().map(|p| (0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]) as f64).sum::<f64>()
        / img.len() as f64
}

/// Frames 8, 12, 16 and 20 of os-htex, raw and denoised, against the CPU reference of each frame:
/// the denoised frames have at most half the raw ones' relMSE on the still scene and 0.7× on the
/// moving one (where no texel keeps a history: spatial filtering only), their mean brightness
/// within 1.5 % of the reference's, and nothing is sanitized.
#[test]
fn denoised_frames_have_half_the_error_and_the_same_brightness() {
    let ctx = common::gpu();
    for moving in [false, true] {
        let scene = sphere_room(if moving { "moving" } else { "still" }, moving);
        let reference = |frame: u32| {
            let s =
                PathSettings { width: SIZE, height: SIZE, spp: 1024, bounces: 1, seed: 3, frame };
            render_path(&scene, &s, |_, _| {})
        };
        // The moving sphere's references at the frames compared (every 4th from 8).
        let compared: Vec<u32> = (8..24).step_by(4).collect();
        let refs: Vec<_> = if moving {
            compared.iter().map(|&f| reference(f)).collect()
        } else {
            vec![reference(0)]
        };
        let mut errors = Vec::new();
        let mut brightness = Vec::new();
        for denoise in [false, true] {
            let o = RenderOptions {
                width: SIZE,
                height: SIZE,
                denoise,
                ..RenderOptions::for_scene(&scene, Method::OsHtex)
            };
            let mut r = Renderer::new(&ctx, &scene, &o).unwrap();
            let (mut e, mut b, mut b_ref) = (0.0, 0.0, 0.0);
            for f in 0..24 {
                let out = r.render_frame().unwrap();
                assert_eq!(out.stats.sanitized, 0, "denoise {denoise}, frame {f}");
                if let Some(k) = compared.iter().position(|&c| c == f) {
                    let reference = &refs[if moving { k } else { 0 }];
                    let n = compared.len() as f64;
                    e += rel_mse(&out.image, reference) / n;
                    b += luminance_mean(&out.image) / n;
                    b_ref += luminance_mean(reference) / n;
                }
            }
            eprintln!("moving {moving}, denoise {denoise}: relMSE per frame {e:.5}, brightness {:.4} of the reference's", b / b_ref);
            errors.push(e);
            brightness.push(b / b_ref);
        }
        let most = if moving { 0.7 } else { 0.5 };
        assert!(
            errors[1] <= most * errors[0],
            "moving {moving}: denoised {} against raw {}",
            errors[1],
            errors[0]
        );
        assert!(
            (brightness[1] - 1.0).abs() < 0.015,
            "moving {moving}: brightness {}",
            brightness[1]
        );
    }
    common::finish(ctx);
}

/// The nodes run where the denoiser does: asked for, with lights; a method without a denoiser
/// refuses it by name.
#[test]
fn the_denoiser_runs_only_where_asked_and_where_it_exists() {
    let scene = sphere_room("graph", false);
    let plan = |method, denoise| {
        let o = RenderOptions { denoise, ..RenderOptions::for_scene(&scene, method) };
        RenderPlan::new(&scene, &o)
    };
    let on = plan(Method::OsHtex, true).unwrap().compile().unwrap();
    assert!(
        on.runs("denoise temporal") && on.runs("denoise atrous 0") && on.runs("denoise atrous 1")
    );
    let off = plan(Method::OsHtex, false).unwrap().compile().unwrap();
    assert!(!off.runs("denoise temporal"));
    for m in [Method::SsRestir, Method::Pt, Method::OsUv] {
        let e = plan(m, true).err().expect("refused").to_string();
        assert!(e.contains("--denoise") && e.contains(m.name()), "{m}: {e}");
    }
}

/// The lag scenes' light jumps where the harness counts from, and a jump that never lasts a
/// frame is refused by name.
#[test]
fn a_jumping_light_jumps_where_the_lag_counts() {
    let scene = Scene::load(common::repo("scenes/light-switch.toml")).unwrap();
    let jumps: Vec<u32> =
        (1..48).filter(|&f| scene.animation.iter().any(|a| a.jumps_at(f))).collect();
    assert_eq!(jumps, [12, 24, 36]);
    let light = scene.animation[0].instance() as usize;
    let y = |f: u32| scene.at_frame(f)[light].w_axis.y;
    assert!(y(0) > 2.0 && y(11) > 2.0 && y(12) < -30.0 && y(24) > 2.0, "{} {}", y(0), y(12));
    let dir = std::env::temp_dir().join(format!("shadel-jump-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("scene.toml");
    let text = std::fs::read_to_string(common::repo("scenes/light-switch.toml"))
        .unwrap()
        .replace("every = 12", "every = 0");
    std::fs::write(&path, text).unwrap();
    let e = Scene::load(&path).expect_err("refused").to_string();
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(e.contains("animation.jump.every") && e.contains("scene.toml"), "{e}");
}
