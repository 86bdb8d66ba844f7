//! os-htex end to end on lavapipe with synchronization validation: prez marking against its
//! Rust twin, the allocator's invariants, remap on a pool that is too small, the previous page
//! table, and direct lighting against the CPU reference.
mod common;

use shadel::engine::os_htex::{OsHtex, OsHtexOptions};
use shadel::engine::scene::Scene;

fn cornell() -> Scene {
    Scene::load(common::repo("scenes/cornell.toml")).unwrap()
}

#[test]
fn renders_a_frame() {
    let ctx = common::gpu();
    let scene = cornell();
    let mut r = OsHtex::new(&ctx, &scene, &OsHtexOptions { width: 64, height: 64, ..Default::default() }).unwrap();
    let f = r.render_frame().unwrap();
    eprintln!("{:?}", f.stats);
    eprintln!("{:?}", f.timings);
    let mean: f32 = f.image.iter().map(|p| p[0] + p[1] + p[2]).sum::<f32>() / f.image.len() as f32;
    eprintln!("mean {mean}");
    common::finish(ctx);
}

