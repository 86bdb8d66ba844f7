//! ReSTIR GI in Htex space against the CPU reference and the path-tracing baseline.
mod common;

use shadel::engine::reference::{rel_mse, render_path, PathSettings};
use shadel::engine::scene::Scene;

#[test]
fn cornell_gi_beats_path_tracing_at_equal_frames() {
    let ctx = common::gpu();
    let scene = Scene::load(common::repo("scenes/cornell.toml")).unwrap();
    let (w, h, frames, bounces) = (64u32, 64u32, 32usize, 2u32);
    let reference = render_path(
        &scene,
        &PathSettings { width: w, height: h, spp: 1024, bounces, seed: 9, frame: 0 },
        |_, _| {},
    );
    // At 2×2 texels per pixel footprint (lod bias −1): at 64² one texel per footprint (the
    // default) converges to 0.0045, its texel-space interpolation error, about pt's 32 frames.
    let mut gi = common::os_htex(&ctx, &scene, w, h, |o| {
        o.samples = 4;
        o.bounces = bounces;
        o.restir.spatial = 5;
        o.os_htex.lod_bias = -1.0;
    });
    let (os, _, log) = common::render_mean(&mut gi, frames);
    assert_eq!(log.sanitized(), 0);
    let mut pt = common::pt(&ctx, &scene, w, h, bounces, 1);
    let (ptm, _, _) = common::render_mean(&mut pt, frames);
    let (e_os, e_pt) = (rel_mse(&os, &reference), rel_mse(&ptm, &reference));
    let last = rel_mse(log.last_image(), &reference);
    eprintln!("relMSE after {frames} frames: os-htex {e_os:.4} (last frame alone {last:.4}), pt {e_pt:.4}");
    let lum = |img: &[[f32; 4]]| img.iter().map(|p| (p[0] + p[1] + p[2]) as f64).sum::<f64>();
    eprintln!(
        "mean ratio to reference: os-htex {:.4}, pt {:.4}",
        lum(&os) / lum(&reference),
        lum(&ptm) / lum(&reference)
    );
    let mut direct = common::os_htex(&ctx, &scene, w, h, |o| {
        o.samples = 2;
        o.bounces = 0;
    });
    let (dm, _, _) = common::render_mean(&mut direct, 8);
    eprintln!(
        "GI share: reference {:.4}, os-htex {:.4}",
        1.0 - lum(&dm) / lum(&reference),
        1.0 - lum(&dm) / lum(&os)
    );
    common::finish(ctx);
    assert!(e_os < e_pt, "os-htex {e_os} is not below pt {e_pt}");
    // Measured 0.0029 here (lavapipe); the bound leaves room for another device's float order.
    assert!(e_os <= 0.005, "relMSE {e_os} above the measured 0.0029 plus margin");
}

/// In `basic` mode the mean over many frames converges to the reference: the brightness matches
/// within 1 % (pt's own mean after 32 frames is within 0.1 %; the rest is the texel-space
/// interpolation of os-htex), and `none` (1/M) is darker, as expected of its bias. Not tracing
/// the chosen candidate's visibility again (the default) saves rays and converges the same.
#[test]
fn basic_bias_correction_converges_to_the_reference() {
    let ctx = common::gpu();
    let scene = Scene::load(common::repo("scenes/cornell.toml")).unwrap();
    let (w, h, frames, bounces) = (48u32, 48u32, 32usize, 2u32);
    let reference = render_path(
        &scene,
        &PathSettings { width: w, height: h, spp: 1024, bounces, seed: 4, frame: 0 },
        |_, _| {},
    );
    let lum = |img: &[[f32; 4]]| img.iter().map(|p| (p[0] + p[1] + p[2]) as f64).sum::<f64>();
    let (mut ratios, mut rays) = (Vec::new(), Vec::new());
    for (basic, retrace) in [(true, false), (false, false), (true, true)] {
        let mut r = common::os_htex(&ctx, &scene, w, h, |o| {
            o.samples = 2;
            o.bounces = bounces;
            o.restir.bias_basic = basic;
            o.restir.retrace_chosen = retrace;
            o.restir.spatial = 5;
        });
        let (mean, _, log) = common::render_mean(&mut r, frames);
        ratios.push(lum(&mean) / lum(&reference));
        rays.push(log.rays_per_frame().unwrap());
    }
    eprintln!(
        "mean / reference: basic {:.4}, none {:.4}, basic retracing the chosen {:.4}",
        ratios[0], ratios[1], ratios[2]
    );
    eprintln!(
        "rays per frame: basic {:.0}, none {:.0}, basic retracing the chosen {:.0}",
        rays[0], rays[1], rays[2]
    );
    assert!(
        (ratios[0] - 1.0).abs() <= 0.01,
        "basic mode is off by {:.2} %",
        100.0 * (ratios[0] - 1.0)
    );
    assert!(
        (ratios[2] - 1.0).abs() <= 0.01,
        "basic mode retracing the chosen is off by {:.2} %",
        100.0 * (ratios[2] - 1.0)
    );
    assert!(
        (ratios[0] - ratios[2]).abs() <= 0.003,
        "skipping the chosen candidate's ray moved the mean: {ratios:?}"
    );
    assert!(ratios[1] < ratios[0], "none should be darker than basic");
    assert!(
        rays[0] < 0.97 * rays[2],
        "skipping the chosen candidate's ray should save rays: {rays:?}"
    );
    assert!(rays[1] < rays[0], "none traces no correction rays: {rays:?}");
    common::finish(ctx);
}

/// On the moving-object scene, the persistent-layer fallback lowers the error in the pixels the
/// sphere uncovered this frame (both settings in one run, the error summed over four seeds).
#[test]
fn persistent_fallback_helps_disoccluded_pixels() {
    let ctx = common::gpu();
    let scene = Scene::load(common::repo("scenes/moving.toml")).unwrap();
    let sphere = scene.animation[0].instance();
    let (w, h, frames, bounces) = (48u32, 48u32, 12u32, 2u32);
    let reference = render_path(
        &scene,
        &PathSettings { width: w, height: h, spp: 512, bounces, seed: 2, frame: frames - 1 },
        |_, _| {},
    );
    let mut errors = [0.0f64; 2];
    for seed in 0..4u32 {
        let mut results = Vec::new();
        let mut disoccluded: Vec<usize> = Vec::new();
        for fallback in [true, false] {
            // The mechanism alone: every shadel shaded every frame, the persistent layer too
            // (carried shadels never take the fallback), no spatial reuse (its neighbours bring
            // the history the fallback would, which hides the fallback in the noise of 26 pixels),
            // trilinear and at lod bias −1 as when the fallback was measured (at 48² and lod bias
            // 0 the uncovered wall is read at its persistent level, which needs none).
            let mut r = common::os_htex(&ctx, &scene, w, h, |o| {
                o.samples = 2;
                o.bounces = bounces;
                o.seed = seed;
                o.restir.spatial = 0;
                o.os_htex.fallback = fallback;
                o.os_htex.shade_interval = 1;
                o.os_htex.persistent_interval = 1;
                o.os_htex.persistent_refresh_per_pixel = None;
                o.os_htex.trilinear = true;
                o.os_htex.lod_bias = -1.0;
            });
            let mut prev_vis = Vec::new();
            let mut last = Vec::new();
            for _ in 0..frames {
                last = r.render_frame().unwrap().image;
                let vis = r.visibility().unwrap();
                if fallback {
                    // Pixels that showed the sphere last frame and something else now.
                    disoccluded = vis
                        .iter()
                        .zip(&prev_vis)
                        .enumerate()
                        .filter(
                            |(_, (v, p)): &(
                                usize,
                                (
                                    &shadel::engine::visibility::VisHit,
                                    &shadel::engine::visibility::VisHit,
                                ),
                            )| {
                                p.instance == sphere && v.instance != sphere && v.is_hit()
                            },
                        )
                        .map(|(i, _)| i)
                        .collect();
                }
                prev_vis = vis;
            }
            results.push(last);
        }
        let pick = |img: &[[f32; 4]]| disoccluded.iter().map(|&i| img[i]).collect::<Vec<_>>();
        let r_ref = pick(&reference);
        let (with, without) =
            (rel_mse(&pick(&results[0]), &r_ref), rel_mse(&pick(&results[1]), &r_ref));
        eprintln!("seed {seed}: {} disoccluded pixels: relMSE with fallback {with:.4}, without {without:.4}", disoccluded.len());
        assert!(disoccluded.len() >= 10, "the sphere uncovered too few pixels");
        errors[0] += with;
        errors[1] += without;
    }
    assert!(
        errors[0] < errors[1],
        "fallback {} is not below no-fallback {} (summed over seeds)",
        errors[0],
        errors[1]
    );
    common::finish(ctx);
}

/// Extreme radiance (emitters 1e7× and 1e-5× the Cornell light; f16 reservoir radiance clamps) and tiny and huge scene scales
/// keep every output finite with nothing sanitized.
#[test]
fn extreme_radiance_and_scale_stay_finite() {
    let ctx = common::gpu();
    for (emission_scale, geometry_scale) in [(1e7f32, 1.0f32), (1e-5, 1.0), (1.0, 1e-4), (1.0, 1e4)]
    {
        let mut scene = Scene::load(common::repo("scenes/cornell.toml")).unwrap();
        for m in &mut scene.materials {
            m.emission *= emission_scale;
        }
        for mesh in &mut scene.meshes {
            mesh.positions.iter_mut().for_each(|p| *p *= geometry_scale);
        }
        scene.camera.eye *= geometry_scale;
        scene.camera.target *= geometry_scale;
        let mut r = common::os_htex(&ctx, &scene, 24, 24, |o| {
            o.samples = 1;
            o.bounces = 2;
        });
        for _ in 0..3 {
            let f = r.render_frame().unwrap();
            assert_eq!(
                (f.stats.sanitized, f.stats.gather_misses),
                (0, 0),
                "emission ×{emission_scale}, scale ×{geometry_scale}"
            );
            assert!(
                f.image.iter().all(|p| p.iter().all(|c| c.is_finite())),
                "emission ×{emission_scale}, scale ×{geometry_scale}"
            );
            let lit = f.image.iter().filter(|p| p[0] + p[1] + p[2] > 0.0).count();
            assert!(
                lit > 100,
                "emission ×{emission_scale}, scale ×{geometry_scale}: only {lit} lit pixels"
            );
        }
    }
    common::finish(ctx);
}
