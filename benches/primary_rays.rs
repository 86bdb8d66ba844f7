//! Primary-ray throughput (rays/s) on a generated 100 k-triangle mesh with the BLAS built from
//! Morton-sorted, mesh-order and shuffled triangles, measured side by side in one run.
//!
//! `cargo bench --bench primary_rays` (SHADEL_BENCH_SIZE=WxH to change the image size,
//! SHADEL_BENCH_MESH=file.obj to measure a mesh of your own instead of the generated one).

use std::time::Instant;

use shadel::engine::accel::{GpuScene, TriangleOrder};
use shadel::engine::gpu::{GpuConfig, GpuContext};
use shadel::engine::scene::{generate, load_obj, Material, Scene};
use shadel::engine::visibility::VisibilityPass;

fn main() {
    let (w, h) = std::env::var("SHADEL_BENCH_SIZE")
        .ok()
        .and_then(|s| s.split_once('x').and_then(|(a, b)| Some((a.parse().ok()?, b.parse().ok()?))))
        .unwrap_or((128u32, 128u32));
    let ctx = GpuContext::new(&GpuConfig::from_env()).expect("no Vulkan device with ray queries");
    let scene = match std::env::var("SHADEL_BENCH_MESH") {
        Ok(path) => {
            let (meshes, materials, _) =
                load_obj(std::path::Path::new(&path)).unwrap_or_else(|e| panic!("{e}"));
            let mut merged = meshes[0].clone();
            for m in &meshes[1..] {
                let base = merged.positions.len() as u32;
                merged.positions.extend_from_slice(&m.positions);
                merged.triangles.extend(m.triangles.iter().map(|t| t.map(|i| i + base)));
                merged.material.extend_from_slice(&m.material);
            }
            Scene::from_mesh(merged, materials)
        }
        Err(_) => {
            let mut s = Scene::from_mesh(generate::blob(224), vec![Material::default()]);
            s.camera.eye = glam::Vec3::new(0.0, 0.3, 2.6);
            s
        }
    };
    let frame = scene.camera.frame(w, h);
    let pass = VisibilityPass::new(&ctx).unwrap();
    let rays = (w * h) as f64;
    println!("device: {} ({})", ctx.report().name, ctx.report().driver);
    println!(
        "mesh: {} triangles, image {w}x{h} ({} rays per frame)",
        scene.triangle_count(),
        w * h
    );
    println!(
        "| order | BLAS build ms (wall) | frame ms (GPU, median) | Mrays/s | time / Morton time |"
    );
    println!("|---|---|---|---|---|");
    let mut morton_ms = None;
    for (label, order, reps) in [
        ("Morton", TriangleOrder::Morton, 7),
        ("mesh order", TriangleOrder::Mesh, 7),
        ("shuffled", TriangleOrder::Shuffled(1), 2),
    ] {
        let t = Instant::now();
        let gs = GpuScene::build(&ctx, &scene, order).unwrap();
        let build_ms = t.elapsed().as_secs_f64() * 1e3;
        pass.run(&ctx, &gs, &frame, [0.0, 0.0]).unwrap(); // warm-up
        let mut ms: Vec<f64> =
            (0..reps).map(|_| pass.run(&ctx, &gs, &frame, [0.0, 0.0]).unwrap().gpu_ms).collect();
        ms.sort_by(f64::total_cmp);
        let median = ms[ms.len() / 2];
        let base = *morton_ms.get_or_insert(median);
        println!(
            "| {label} | {build_ms:.1} | {median:.2} | {:.3} | {:.2} |",
            rays / (median * 1e-3) / 1e6,
            median / base
        );
    }
}
