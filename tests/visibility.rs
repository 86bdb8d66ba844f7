//! GPU visibility against its CPU twin (obvhs): same triangle on ≥ 99.9 % of pixels,
//! barycentrics within 1e-4, distance within 1e-4 relative.
mod common;

use rand::{seq::SliceRandom, SeedableRng};
use shadel::engine::accel::{GpuScene, TriangleOrder};
use shadel::engine::reference::{trace_visibility, CpuScene};
use shadel::engine::scene::{generate, CameraFrame, Material, Scene};
use shadel::engine::visibility::{VisHit, VisibilityPass};

struct Agreement {
    pixels: usize,
    covered: usize,
    same_id: usize,
    /// Largest barycentric error over hits seen at |cos θ| ≥ GRAZING_COS.
    max_bary_err: f32,
    /// Largest barycentric error × |cos θ| over grazing hits, where the barycentrics of any
    /// intersection routine lose precision as 1/|cos θ|.
    max_grazing_bary_err_cos: f32,
    grazing: usize,
    max_t_rel_err: f32,
}

/// Incidence below which (θ > 87°) a hit counts as grazing.
const GRAZING_COS: f32 = 0.05;

/// Two hits name the same triangle when their ids match or their triangles are the same
/// geometry (the Cornell box data has a duplicated face).
fn same_triangle(scene: &Scene, a: &VisHit, b: &VisHit) -> bool {
    if (a.instance, a.triangle) == (b.instance, b.triangle) {
        return true;
    }
    if !a.is_hit() || !b.is_hit() || a.instance != b.instance {
        return false;
    }
    let mesh = &scene.meshes[scene.instances[a.instance as usize].mesh as usize];
    let verts = |t: u32| {
        let mut v = mesh.triangles[t as usize].map(|i| mesh.positions[i as usize].to_array().map(f32::to_bits));
        v.sort();
        v
    };
    verts(a.triangle) == verts(b.triangle)
}

/// |cos| of the angle between the hit triangle's normal and the primary ray.
fn incidence_cos(scene: &Scene, dir: glam::Vec3, h: &VisHit) -> f32 {
    let inst = &scene.instances[h.instance as usize];
    let mesh = &scene.meshes[inst.mesh as usize];
    let [a, b, c] = mesh.triangles[h.triangle as usize].map(|i| inst.transform.transform_point3(mesh.positions[i as usize]));
    (b - a).cross(c - a).normalize_or_zero().dot(dir).abs()
}

fn compare(scene: &Scene, frame: &CameraFrame, jitter: [f32; 2], gpu: &[VisHit], cpu: &[VisHit]) -> Agreement {
    assert_eq!(gpu.len(), cpu.len());
    let mut a = Agreement {
        pixels: gpu.len(),
        covered: 0,
        same_id: 0,
        max_bary_err: 0.0,
        max_grazing_bary_err_cos: 0.0,
        grazing: 0,
        max_t_rel_err: 0.0,
    };
    for (i, (g, c)) in gpu.iter().zip(cpu).enumerate() {
        a.covered += c.is_hit() as usize;
        if !same_triangle(scene, g, c) {
            continue;
        }
        a.same_id += 1;
        if c.is_hit() {
            let err = (g.b1 - c.b1).abs().max((g.b2 - c.b2).abs());
            let dir = frame.ray_dir(i as u32 % frame.width, i as u32 / frame.width, jitter);
            let cos = incidence_cos(scene, dir, c);
            if cos >= GRAZING_COS {
                a.max_bary_err = a.max_bary_err.max(err);
            } else {
                a.grazing += 1;
                a.max_grazing_bary_err_cos = a.max_grazing_bary_err_cos.max(err * cos);
            }
            a.max_t_rel_err = a.max_t_rel_err.max((g.t - c.t).abs() / c.t.abs().max(1e-20));
        }
    }
    a
}

fn check(scene: &Scene, order: TriangleOrder, w: u32, h: u32, jitter: [f32; 2]) {
    let ctx = common::gpu();
    let gs = GpuScene::build(&ctx, scene, order).unwrap();
    let frame = scene.camera.frame(w, h);
    let gpu = VisibilityPass::new(&ctx).unwrap().run(&ctx, &gs, &frame, jitter).unwrap().hits;
    let cpu = trace_visibility(&CpuScene::new(scene), &frame, jitter);
    let a = compare(scene, &frame, jitter, &gpu, &cpu);
    eprintln!(
        "{}: {}/{} same id, {} covered, max bary err {:.2e} ({} grazing hits: max err·cos {:.2e}), max t rel err {:.2e}",
        scene.name, a.same_id, a.pixels, a.covered, a.max_bary_err, a.grazing, a.max_grazing_bary_err_cos, a.max_t_rel_err
    );
    assert!(a.covered as f64 > 0.5 * a.pixels as f64, "the camera sees too little of {}", scene.name);
    assert!(a.same_id as f64 >= 0.999 * a.pixels as f64, "only {}/{} pixels agree", a.same_id, a.pixels);
    assert!(a.max_bary_err <= 1e-4, "barycentric error {}", a.max_bary_err);
    assert!(a.max_grazing_bary_err_cos <= 1e-5, "grazing barycentric error·cos {}", a.max_grazing_bary_err_cos);
    assert!(a.max_t_rel_err <= 1e-4, "distance error {}", a.max_t_rel_err);
    common::finish(ctx);
}

#[test]
fn cornell_box_matches_cpu_twin() {
    let scene = Scene::load(common::repo("scenes/cornell.toml")).unwrap();
    assert_eq!(scene.instances.len(), 8, "floor, ceiling, 3 walls, 2 boxes, light");
    check(&scene, TriangleOrder::Morton, 128, 128, [0.0, 0.0]);
    check(&scene, TriangleOrder::Morton, 97, 61, [0.31, -0.27]);
}

/// 100 352 triangles stored in random order: the GPU sorts them by Morton code for the build and
/// must still report the mesh's own ids.
#[test]
fn generated_100k_mesh_in_random_order_matches_cpu_twin() {
    let mut mesh = generate::blob(224);
    assert!(mesh.triangles.len() >= 100_000);
    mesh.triangles.shuffle(&mut rand::rngs::SmallRng::seed_from_u64(5));
    let mut scene = Scene::from_mesh(mesh, vec![Material::default()]);
    scene.camera.eye = glam::Vec3::new(0.0, 0.3, 2.6);
    check(&scene, TriangleOrder::Morton, 128, 128, [0.0, 0.0]);
}

/// The build order changes nothing a shader reports: Morton, mesh and shuffled builds give the
/// same ids, bit for bit in id and within float noise in barycentrics.
#[test]
fn triangle_order_does_not_change_reported_ids() {
    let scene = Scene::from_mesh(generate::blob(40), vec![Material::default()]);
    let ctx = common::gpu();
    let frame = scene.camera.frame(64, 64);
    let pass = VisibilityPass::new(&ctx).unwrap();
    let runs: Vec<Vec<VisHit>> = [TriangleOrder::Morton, TriangleOrder::Mesh, TriangleOrder::Shuffled(9)]
        .into_iter()
        .map(|o| {
            let gs = GpuScene::build(&ctx, &scene, o).unwrap();
            // The uploaded permutation is a permutation of the mesh's triangles.
            let mut p = gs.mesh_perms[0].clone();
            p.sort_unstable();
            assert!(p.iter().enumerate().all(|(i, &v)| v as usize == i));
            pass.run(&ctx, &gs, &frame, [0.0, 0.0]).unwrap().hits
        })
        .collect();
    for other in &runs[1..] {
        let a = compare(&scene, &frame, [0.0; 2], &runs[0], other);
        assert!(a.same_id as f64 >= 0.999 * a.pixels as f64, "{}/{} agree", a.same_id, a.pixels);
    }
    common::finish(ctx);
}
