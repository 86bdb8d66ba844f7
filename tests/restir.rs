//! ReSTIR GI in Htex space against the CPU reference and the path-tracing baseline.
mod common;

use shadel::engine::os_htex::{OsHtex, OsHtexOptions};
use shadel::engine::pt::PathTracer;
use shadel::engine::reference::{rel_mse, render_path, PathSettings};
use shadel::engine::scene::Scene;

fn mean_of(frames: &[Vec<[f32; 4]>]) -> Vec<[f32; 4]> {
    let mut m = vec![[0.0f32; 4]; frames[0].len()];
    for f in frames {
        for (a, p) in m.iter_mut().zip(f) {
            for c in 0..3 {
                a[c] += p[c] / frames.len() as f32;
            }
        }
    }
    m
}

#[test]
fn cornell_gi_beats_path_tracing_at_equal_frames() {
    let ctx = common::gpu();
    let scene = Scene::load(common::repo("scenes/cornell.toml")).unwrap();
    let (w, h, frames, bounces) = (64u32, 64u32, 32usize, 2u32);
    let reference = render_path(&scene, &PathSettings { width: w, height: h, spp: 1024, bounces, seed: 9 }, |_, _| {});
    let mut gi = OsHtex::new(&ctx, &scene, &OsHtexOptions { width: w, height: h, samples: 4, bounces, spatial: 5, ..Default::default() }).unwrap();
    let mut imgs = Vec::new();
    for _ in 0..frames {
        let f = gi.render_frame().unwrap();
        assert_eq!(f.stats.sanitized, 0);
        imgs.push(f.image);
    }
    let os = mean_of(&imgs);
    let mut pt = PathTracer::new(&ctx, &scene, w, h, bounces, 1).unwrap();
    let pts: Vec<_> = (0..frames).map(|_| pt.render_frame().unwrap().image).collect();
    let ptm = mean_of(&pts);
    let (e_os, e_pt) = (rel_mse(&os, &reference), rel_mse(&ptm, &reference));
    let last = rel_mse(imgs.last().unwrap(), &reference);
    eprintln!("relMSE after {frames} frames: os-htex {e_os:.4} (last frame alone {last:.4}), pt {e_pt:.4}");
    let lum = |img: &[[f32; 4]]| img.iter().map(|p| (p[0] + p[1] + p[2]) as f64).sum::<f64>();
    eprintln!("mean ratio to reference: os-htex {:.4}, pt {:.4}", lum(&os) / lum(&reference), lum(&ptm) / lum(&reference));
    let mut direct = OsHtex::new(&ctx, &scene, &OsHtexOptions { width: w, height: h, samples: 2, bounces: 0, ..Default::default() }).unwrap();
    let d: Vec<_> = (0..8).map(|_| direct.render_frame().unwrap().image).collect();
    let dm = mean_of(&d);
    eprintln!("GI share: reference {:.4}, os-htex {:.4}", 1.0 - lum(&dm) / lum(&reference), 1.0 - lum(&dm) / lum(&os));
    common::finish(ctx);
    assert!(e_os < e_pt, "os-htex {e_os} is not below pt {e_pt}");
}
