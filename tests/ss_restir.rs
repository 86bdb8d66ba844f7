//! ss-restir, the screen-space ReSTIR GI baseline: its reprojection against the CPU twin on the
//! moving-object scene, and convergence on the Cornell box against the CPU reference and 1-spp
//! path tracing.

mod common;

use shadel::engine::reference::{rel_mse, render_path, PathSettings};
use shadel::engine::scene::Scene;
use shadel::engine::ss_restir::{reproject, GPixel, Reprojected};

#[test]
fn reprojection_matches_its_cpu_twin_on_the_moving_scene() {
    let ctx = common::gpu();
    let scene = Scene::load(common::repo("scenes/moving.toml")).unwrap();
    let (w, h) = (48u32, 48u32);
    let mut r = common::ss_restir(&ctx, &scene, w, h, |o| o.samples = 1);
    let cam = scene.camera.frame(w, h);
    let (mut disoccluded, mut checked, mut mismatched) = (0usize, 0usize, 0usize);
    for f in 0..4u32 {
        let stats = r.render_frame().unwrap().stats;
        let gpu_mask: Vec<u32> = r.read_output("disocclusion").unwrap();
        let motion: Vec<[f32; 2]> = r.read_output("motion").unwrap();
        if f == 0 {
            // No history yet: every covered pixel is disoccluded.
            assert_eq!(gpu_mask.iter().filter(|&&m| m != 0).count() as u32, stats.covered_pixels);
            continue;
        }
        let current: Vec<GPixel> =
            bytemuck::pod_collect_to_vec(&r.read_graph_buffer("gbuffer", false).unwrap());
        let previous: Vec<GPixel> =
            bytemuck::pod_collect_to_vec(&r.read_graph_buffer("gbuffer", true).unwrap());
        let twin = reproject(
            &scene,
            &scene.at_frame(f),
            &scene.at_frame(f - 1),
            &current,
            &previous,
            &cam,
        );
        for (i, t) in twin.iter().enumerate() {
            let gpu = gpu_mask[i] != 0;
            match t {
                Reprojected::Empty => {
                    assert!(!gpu, "pixel {i}: an empty pixel is never disoccluded")
                }
                Reprojected::Disoccluded => {
                    disoccluded += 1;
                    mismatched += !gpu as usize;
                }
                Reprojected::History(q) => {
                    mismatched += gpu as usize;
                    // The motion vector points at the same history pixel.
                    let (x, y) = (
                        (i as u32 % w) as f32 + 0.5 - motion[i][0],
                        (i as u32 / w) as f32 + 0.5 - motion[i][1],
                    );
                    if !gpu {
                        let q_gpu = y as u32 * w + x as u32;
                        mismatched += (q_gpu != *q) as usize;
                    }
                }
            }
            checked += 1;
        }
        assert_eq!(stats.disoccluded as usize, gpu_mask.iter().filter(|&&m| m != 0).count());
    }
    eprintln!("{checked} pixels, {disoccluded} disoccluded by the twin, {mismatched} disagree");
    assert!(disoccluded > 0, "the moving sphere uncovers pixels");
    // The twin recovers barycentrics from the stored world position, so a pixel whose reprojected
    // point lies within float noise of a pixel edge (or of the 10 % depth bound) may land on the
    // other side: allow 0.5 % of the pixels.
    assert!(mismatched * 200 <= checked, "{mismatched} of {checked} pixels disagree");
    common::finish(ctx);
}

#[test]
fn cornell_basic_converges_and_beats_path_tracing_at_equal_frames() {
    let ctx = common::gpu();
    let scene = Scene::load(common::repo("scenes/cornell.toml")).unwrap();
    let (w, h, frames, bounces) = (64u32, 64u32, 32usize, 2u32);
    let reference = render_path(
        &scene,
        &PathSettings { width: w, height: h, spp: 1024, bounces, seed: 9, frame: 0 },
        |_, _| {},
    );
    // RTXDI's 32-pixel spatial radius is meant for frames hundreds of pixels wide; on a 64² image
    // it reaches across the whole box and spreads each bright sample over much of it for many
    // frames (accumulated relMSE 0.009 at 32 px, 0.0031 at 4 px; BENCHMARKS.md). 4 px is the same
    // share of the image as 32 px at 512².
    let mut ss = common::ss_restir(&ctx, &scene, w, h, |o| {
        o.samples = 1;
        o.bounces = bounces;
        o.restir.spatial_radius = Some(4);
    });
    let (ss_mean, stats, log) = common::render_mean(&mut ss, frames);
    assert_eq!(log.sanitized(), 0);
    assert_eq!(stats.disoccluded, 0, "a static scene disoccludes nothing after the first frame");
    let mut pt = common::pt(&ctx, &scene, w, h, bounces, 1);
    let (pt_mean, _, _) = common::render_mean(&mut pt, frames);
    let (e_ss, e_pt) = (rel_mse(&ss_mean, &reference), rel_mse(&pt_mean, &reference));
    let lum = |img: &[[f32; 4]]| img.iter().map(|p| (p[0] + p[1] + p[2]) as f64).sum::<f64>();
    let ratio = lum(&ss_mean) / lum(&reference);
    eprintln!("relMSE after {frames} frames: ss-restir {e_ss:.4}, pt {e_pt:.4}; mean / reference {ratio:.4}");
    // The reference's own noise at 1024 spp and the basic mode's residual bias (temporal reuse
    // of visibility-stale samples) stay well inside 2 % of the mean; `none` is darker.
    assert!(
        (ratio - 1.0).abs() <= 0.02,
        "ss-restir's mean is off by {:.2} %",
        100.0 * (ratio - 1.0)
    );
    assert!(
        e_ss < e_pt,
        "ss-restir {e_ss} should beat 1-spp path tracing {e_pt} at {frames} frames"
    );
    common::finish(ctx);
}

#[test]
fn direct_lighting_matches_os_htex_budget_and_leaves_out_gi() {
    let ctx = common::gpu();
    let scene = Scene::load(common::repo("scenes/cornell.toml")).unwrap();
    let mut ss = common::ss_restir(&ctx, &scene, 32, 32, |o| o.bounces = 0);
    assert!(
        !ss.compiled().runs("ss spatial") && ss.reservoir_bytes() == 0,
        "no GI: no spatial node, no reservoirs"
    );
    let f = ss.render_frame().unwrap();
    // One primary ray and `samples` shadow rays per shaded pixel, like os-htex per texel.
    assert!(
        f.stats.rays >= f.stats.covered_pixels
            && f.stats.rays <= f.stats.covered_pixels * 3 + 32 * 32,
        "{} rays",
        f.stats.rays
    );
    common::finish(ctx);
}

/// `Renderer::hold_animation` freezes the scene where it is: while held, the moving scene
/// reprojects onto itself (no pixel disoccluded after the first frame); released, it moves again.
#[test]
fn held_animation_stands_still_and_plays_again() {
    let ctx = common::gpu();
    let scene = Scene::load(common::repo("scenes/moving.toml")).unwrap();
    let mut r = common::ss_restir(&ctx, &scene, 48, 48, |o| o.samples = 1);
    r.hold_animation(Some(2));
    assert_eq!(r.scene_frame(), 2);
    let mut held = Vec::new();
    for _ in 0..4 {
        held.push(r.render_frame().unwrap().stats.disoccluded);
    }
    assert!(held[0] > 0, "the first frame has no history");
    assert_eq!(&held[1..], &[0, 0, 0], "held: nothing moves");
    r.hold_animation(None);
    assert_eq!(r.scene_frame(), 4);
    let moving: Vec<u32> = (0..3).map(|_| r.render_frame().unwrap().stats.disoccluded).collect();
    assert!(
        moving.iter().all(|&d| d > 0),
        "playing again, the sphere disoccludes pixels: {moving:?}"
    );
    common::finish(ctx);
}
