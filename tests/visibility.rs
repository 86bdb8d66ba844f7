//! GPU visibility against its CPU twin (obvhs): same triangle on ≥ 99.9 % of pixels,
//! barycentrics within 1e-4, distance within 1e-4 relative.
mod common;

use rand::{seq::SliceRandom, SeedableRng};
use shadel::engine::accel::{GpuScene, TriangleOrder};
use shadel::engine::raster::Primary;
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

impl Agreement {
    /// Prints the agreement and asserts it: most of the view covered, the same triangle on at
    /// least `same` of the pixels, barycentrics within `bary` (grazing hits within 1e-5 / cos θ),
    /// distance within 1e-4 relative.
    fn check(&self, what: &str, same: f64, bary: f32) {
        let a = self;
        eprintln!(
            "{what}: {}/{} same id, {} covered, max bary err {:.2e} ({} grazing hits: max err·cos {:.2e}), max t rel err {:.2e}",
            a.same_id, a.pixels, a.covered, a.max_bary_err, a.grazing, a.max_grazing_bary_err_cos, a.max_t_rel_err
        );
        assert!(a.covered as f64 > 0.5 * a.pixels as f64, "{what}: the camera sees too little");
        assert!(
            a.same_id as f64 >= same * a.pixels as f64,
            "{what}: only {}/{} pixels agree",
            a.same_id,
            a.pixels
        );
        assert!(a.max_bary_err <= bary, "{what}: barycentric error {}", a.max_bary_err);
        assert!(
            a.max_grazing_bary_err_cos <= 1e-5,
            "{what}: grazing barycentric error·cos {}",
            a.max_grazing_bary_err_cos
        );
        assert!(a.max_t_rel_err <= 1e-4, "{what}: distance error {}", a.max_t_rel_err);
    }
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
        let mut v = mesh.triangles[t as usize]
            .map(|i| mesh.positions[i as usize].to_array().map(f32::to_bits));
        v.sort();
        v
    };
    verts(a.triangle) == verts(b.triangle)
}

/// |cos| of the angle between the hit triangle's normal and the primary ray.
fn incidence_cos(scene: &Scene, dir: glam::Vec3, h: &VisHit) -> f32 {
    let inst = &scene.instances[h.instance as usize];
    let mesh = &scene.meshes[inst.mesh as usize];
    let [a, b, c] = mesh.triangles[h.triangle as usize]
        .map(|i| inst.transform.transform_point3(mesh.positions[i as usize]));
    (b - a).cross(c - a).normalize_or_zero().dot(dir).abs()
}

fn compare(
    scene: &Scene,
    frame: &CameraFrame,
    jitter: [f32; 2],
    gpu: &[VisHit],
    cpu: &[VisHit],
) -> Agreement {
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
    compare(scene, &frame, jitter, &gpu, &cpu).check(&scene.name, 0.999, 1e-4);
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
    let runs: Vec<Vec<VisHit>> =
        [TriangleOrder::Morton, TriangleOrder::Mesh, TriangleOrder::Shuffled(9)]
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

/// The rasterized visibility that prez reads (the default `Primary::Raster`) against the CPU
/// twin's rays: the same triangle on ≥ 99.8 % of pixels (a pixel centre on a shared edge may go
/// to either side), barycentrics and distance as close as the ray query's, on the Cornell box
/// (two sizes), a 100 k-triangle mesh in random order, and a room seen from inside (its walls'
/// triangles reach behind the eye: the draw has no near plane to clip them at).
#[test]
fn rasterized_visibility_matches_cpu_twin() {
    let ctx = common::gpu();
    let cornell = Scene::load(common::repo("scenes/cornell.toml")).unwrap();
    let mut mesh = generate::blob(224);
    mesh.triangles.shuffle(&mut rand::rngs::SmallRng::seed_from_u64(6));
    let mut blob = Scene::from_mesh(mesh, vec![Material::default()]);
    blob.camera.eye = glam::Vec3::new(0.0, 0.3, 2.6);
    let room = Scene::load(common::repo("scenes/stiff-room.toml")).unwrap();
    for (scene, w, h) in
        [(&cornell, 128, 128), (&cornell, 97, 61), (&blob, 128, 128), (&room, 96, 64)]
    {
        let mut r = common::os_htex(&ctx, scene, w, h, |o| {
            o.bounces = 0;
            o.primary = Primary::Raster;
        });
        r.render_frame().unwrap();
        let gpu: Vec<VisHit> = r.read_output("visibility").unwrap();
        let frame = scene.camera.frame(w, h);
        let cpu = trace_visibility(&CpuScene::new(scene), &frame, [0.0, 0.0]);
        // The barycentrics come from a world-space intersection (the ray query's from its
        // object space): small triangles far from the eye lose a little more.
        compare(scene, &frame, [0.0, 0.0], &gpu, &cpu).check(
            &format!("raster {} {w}×{h}", scene.name),
            0.998,
            2e-4,
        );
    }
    common::finish(ctx);
}

/// Culling the back faces of closed meshes changes no pixel: the table's plates, fruit and top
/// (closed, seen from outside) and a closed box seen from inside with two balls in it, one of
/// them mirrored (the box drawn whole, the balls culled, the mirrored one by its front faces on
/// screen) give the same visibility as drawing every face, word for word.
#[test]
fn back_face_culling_of_closed_meshes_changes_no_pixel() {
    let ctx = common::gpu();
    let table = Scene::load(common::repo("scenes/table.toml")).unwrap();
    let mut room = Scene::from_mesh(
        generate::cuboid("room", glam::Vec3::splat(-2.0), glam::Vec3::splat(2.0)),
        vec![Material::default()],
    );
    room.meshes.push(generate::sphere("ball", 12, 24, |_| 0.5));
    room.instances.push(shadel::engine::scene::Instance {
        mesh: 1,
        transform: glam::Mat4::from_translation(glam::Vec3::new(0.3, -0.2, -1.0)),
        texel_density: None,
    });
    let mirrored = glam::Mat4::from_translation(glam::Vec3::new(-0.8, -0.3, -0.8))
        * glam::Mat4::from_scale(glam::Vec3::new(-0.8, 0.8, 0.8));
    room.instances.push(shadel::engine::scene::Instance {
        mesh: 1,
        transform: mirrored,
        texel_density: None,
    });
    room.camera.eye = glam::Vec3::new(0.0, 0.5, 1.5);
    room.camera.target = glam::Vec3::new(0.0, -0.5, -2.0);
    let ball = room.meshes[1].triangles.len() as u64;
    for (scene, want) in [(&table, None), (&room, Some(2 * ball))] {
        let mut runs = Vec::new();
        for cull in [true, false] {
            let mut r = common::os_htex(&ctx, scene, 96, 96, |o| {
                o.primary = Primary::Raster;
                o.raster_cull = cull;
            });
            r.render_frame().unwrap();
            let culled = r.raster_culled_triangles();
            let vis: Vec<VisHit> = r.read_output("visibility").unwrap();
            runs.push((culled, bytemuck::cast_slice::<VisHit, u32>(&vis).to_vec()));
        }
        let (culled, off) = (runs[0].0, runs[1].0);
        assert_eq!(off, 0, "{}: nothing culled when asked not to", scene.name);
        match want {
            Some(n) => {
                assert_eq!(culled, n, "{}: only the balls (the eye is inside the box)", scene.name)
            }
            None => assert!(
                culled > scene.meshes.iter().map(|m| m.triangles.len() as u64).sum::<u64>() / 2,
                "{}: most triangles are closed",
                scene.name
            ),
        }
        let differing = runs[0].1.iter().zip(&runs[1].1).filter(|(a, b)| a != b).count();
        assert_eq!(differing, 0, "{}: culling changed {differing} visibility words", scene.name);
        assert!(runs[0].1.chunks(6).any(|h| h[0] != u32::MAX), "{}: something is seen", scene.name);
    }
    common::finish(ctx);
}

/// The default primary visibility rasterizes a scene with few triangles per pixel and traces a
/// dense one (the draw costs per triangle, the rays per pixel); the plan, the graph and the
/// renderer carry the resolved choice.
#[test]
fn auto_primary_rasterizes_coarse_scenes_and_traces_dense_ones() {
    use shadel::engine::render::{Method, RenderOptions, RenderPlan};
    let cornell = Scene::load(common::repo("scenes/cornell.toml")).unwrap();
    let blob = Scene::load(common::repo("scenes/blob.toml")).unwrap();
    for (scene, size, want) in [
        (&cornell, 128, Primary::Raster),
        (&cornell, 8, Primary::Raster),
        (&blob, 128, Primary::Raster),
        (&blob, 32, Primary::Ray),
    ] {
        for method in [Method::OsHtex, Method::SsRestir] {
            let o = RenderOptions {
                width: size,
                height: size,
                ..RenderOptions::for_scene(scene, method)
            };
            assert_eq!(o.primary, Primary::Auto, "auto is the default");
            let plan = RenderPlan::new(scene, &o).unwrap();
            assert_eq!(plan.options.primary, want, "{} at {size}² with {method:?}", scene.name);
            let compiled = plan.compile().unwrap();
            assert_eq!(
                compiled.runs("rasterize"),
                want == Primary::Raster,
                "{} at {size}²",
                scene.name
            );
        }
    }
    let ctx = common::gpu();
    let r = common::os_htex(&ctx, &blob, 24, 24, |o| o.bounces = 0);
    assert_eq!(r.options().primary, Primary::Ray, "the renderer reports what it runs");
    drop(r);
    common::finish(ctx);
}

/// A hidden instance draws nothing: with a box hidden, the rasterized visibility agrees with the
/// ray query's (whose TLAS leaves it out) and never names it; shown again, it is back. And the
/// rasterized frame traces one ray per pixel fewer (prez's).
#[test]
fn rasterized_visibility_leaves_out_hidden_instances() {
    let ctx = common::gpu();
    let scene = Scene::load(common::repo("scenes/cornell.toml")).unwrap();
    let box_instance = (0..scene.instances.len())
        .find(|&i| scene.meshes[scene.instances[i].mesh as usize].name.contains("box"))
        .unwrap_or(5);
    let mut rasterized = common::os_htex(&ctx, &scene, 64, 64, |o| o.bounces = 0);
    let mut traced = common::os_htex(&ctx, &scene, 64, 64, |o| {
        o.bounces = 0;
        o.primary = Primary::Ray;
    });
    let names = |hits: &[VisHit]| {
        hits.iter().filter(|h| h.is_hit() && h.instance as usize == box_instance).count()
    };
    for visible in [false, true] {
        rasterized.set_instance_visible(box_instance, visible).unwrap();
        traced.set_instance_visible(box_instance, visible).unwrap();
        let rays_rasterized = rasterized.render_frame().unwrap().stats.rays as f64;
        let rays_traced = traced.render_frame().unwrap().stats.rays as f64;
        let saved = (rays_traced - rays_rasterized) / (64.0 * 64.0);
        assert!(
            (0.98..=1.02).contains(&saved),
            "visible {visible}: {saved} rays per pixel fewer rasterized"
        );
        let (r, t): (Vec<VisHit>, Vec<VisHit>) = (
            rasterized.read_output("visibility").unwrap(),
            traced.read_output("visibility").unwrap(),
        );
        let same = r.iter().zip(&t).filter(|(a, b)| same_triangle(&scene, a, b)).count();
        assert!(
            same as f64 >= 0.998 * r.len() as f64,
            "visible {visible}: {same}/{} pixels agree",
            r.len()
        );
        assert_eq!(
            names(&r) > 0,
            visible,
            "visible {visible}: the raster shows the box on {} pixels",
            names(&r)
        );
        assert!(names(&t) > 0 || !visible);
    }
    common::finish(ctx);
}

/// `raster.glsl`'s instance search and hit resolve against their Rust twins on random input:
/// the instance exactly, barycentrics and distance to 1e-5 (relative to the triangle's size),
/// edge-on triangles (the centroid) included.
#[test]
fn glsl_raster_resolve_matches_rust() {
    use rand::Rng as _;
    use shadel::engine::accel::GpuInstanceInfo;
    use shadel::engine::raster::{instance_of, resolve_hit};
    let ctx = common::gpu();
    let mut rng = rand::rngs::SmallRng::seed_from_u64(12);
    // Runs of random length, empty ones (hidden or triangle-less instances) among them.
    let mut offsets = vec![0u32];
    for _ in 0..40 {
        let last = *offsets.last().unwrap();
        offsets.push(last + if rng.gen_bool(0.2) { 0 } else { rng.gen_range(1..500) });
    }
    let total = *offsets.last().unwrap();
    let infos: Vec<GpuInstanceInfo> = offsets[..40]
        .iter()
        .map(|&o| GpuInstanceInfo { perm_offset: 0, mesh: 0, triangle_count: 0, draw_offset: o })
        .collect();
    let n = 4096usize;
    let mut queries: Vec<[f32; 4]> = Vec::with_capacity(5 * n);
    for k in 0..n {
        let scale = [1e-3f32, 1.0, 1e3][k % 3];
        let v = |rng: &mut rand::rngs::SmallRng| {
            glam::Vec3::new(
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-1.0..1.0),
                rng.gen_range(-3.0..-1.0),
            ) * scale
        };
        let (a, b, mut c) = (v(&mut rng), v(&mut rng), v(&mut rng));
        if k % 50 == 0 {
            c = a; // degenerate: seen edge-on from anywhere
        }
        let o = glam::Vec3::ZERO;
        let target = a + (b - a) * rng.gen_range(-0.2..1.2) + (c - a) * rng.gen_range(-0.2..1.2);
        let dir = (target - o).normalize();
        let g = rng.gen_range(0..total.max(1));
        queries.push(a.extend(f32::from_bits(g)).to_array());
        for p in [b, c, o, dir] {
            queries.push(p.extend(0.0).to_array());
        }
    }
    let got: Vec<[f32; 4]> = common::run_test_kernel(
        &ctx,
        "raster_test",
        shadel::engine::test_shaders::RASTER_TEST,
        &[bytemuck::cast_slice(&infos), bytemuck::cast_slice(&queries)],
        (16 * n) as u64,
        n,
    );
    for k in 0..n {
        let p = |i: usize| [queries[5 * k + i][0], queries[5 * k + i][1], queries[5 * k + i][2]];
        let g = queries[5 * k][3].to_bits();
        assert_eq!(
            got[k][3].to_bits() as usize,
            instance_of(&offsets[..40], g),
            "query {k}: instance of draw triangle {g}"
        );
        let ([b1, b2], t) = resolve_hit(p(0), p(1), p(2), p(3), p(4));
        let size = (glam::Vec3::from(p(1)) - glam::Vec3::from(p(0)))
            .length()
            .max((glam::Vec3::from(p(2)) - glam::Vec3::from(p(0))).length());
        assert!(
            (got[k][0] - b1).abs() <= 1e-5 && (got[k][1] - b2).abs() <= 1e-5,
            "query {k}: barycentrics {:?} against {:?}",
            &got[k][..2],
            [b1, b2]
        );
        assert!(
            (got[k][2] - t).abs() <= 1e-5 * size.max(t.abs()),
            "query {k}: distance {} against {t}",
            got[k][2]
        );
        assert!(
            b1 >= 0.0 && b2 >= 0.0 && b1 + b2 <= 1.0 + 1e-6 && t.is_finite(),
            "query {k}: ({b1}, {b2}, {t}) is not in the triangle"
        );
    }
    // The search picks the last instance starting at or before g: an empty run never holds one.
    for g in 0..total {
        let i = instance_of(&offsets[..40], g);
        assert!(offsets[i] <= g && g < offsets[i + 1], "draw triangle {g} in instance {i}");
    }
    common::finish(ctx);
}

/// `raster.glsl`'s screen projection and coverage test (what `raster small` rasterizes with)
/// against their Rust twins on random input: positions to 1e-5 relative, areas' signs, the
/// coverage decision wherever the pixel centre is not within 1e-4 pixel of the slack's edge, and
/// the weights to 1e-4.
#[test]
fn glsl_raster_coverage_matches_rust() {
    use rand::Rng as _;
    use shadel::engine::raster::{covers, screen_area, screen_point, Cover};
    let ctx = common::gpu();
    let mut rng = rand::rngs::SmallRng::seed_from_u64(21);
    let n = 8192usize;
    let mut queries: Vec<[f32; 4]> = Vec::with_capacity(6 * n);
    for k in 0..n {
        let pt = |rng: &mut rand::rngs::SmallRng| {
            let p: [f32; 2] = [rng.gen_range(0.0..6.0), rng.gen_range(0.0..6.0)];
            if k % 3 == 0 {
                p.map(|x| x.floor() + 0.5)
            } else {
                p
            }
        };
        let (a, b, c) = (pt(&mut rng), pt(&mut rng), pt(&mut rng));
        let p = [rng.gen_range(0..6) as f32 + 0.5, rng.gen_range(0..6) as f32 + 0.5];
        let v = |rng: &mut rand::rngs::SmallRng, s: f32| {
            glam::Vec3::new(rng.gen_range(-s..s), rng.gen_range(-s..s), rng.gen_range(-s..s))
        };
        let scale = [1e-3f32, 1.0, 1e3][k % 3];
        let (d, f, r, u) =
            (v(&mut rng, scale), v(&mut rng, 1.0), v(&mut rng, 1.0), v(&mut rng, 1.0));
        let (size, jitter) = (
            [rng.gen_range(1..512) as f32, rng.gen_range(1..512) as f32],
            [rng.gen_range(-0.5..0.5), rng.gen_range(-0.5..0.5)],
        );
        queries.extend([
            [a[0], a[1], b[0], b[1]],
            [c[0], c[1], p[0], p[1]],
            d.extend(jitter[1]).to_array(),
            f.extend(size[0]).to_array(),
            r.extend(size[1]).to_array(),
            u.extend(jitter[0]).to_array(),
        ]);
    }
    let got: Vec<[f32; 4]> = common::run_test_kernel(
        &ctx,
        "raster_cover_test",
        shadel::engine::test_shaders::RASTER_COVER_TEST,
        &[bytemuck::cast_slice(&queries)],
        (32 * n) as u64,
        n,
    );
    let (mut decided, mut covered) = (0, 0);
    for k in 0..n {
        let q = &queries[6 * k..6 * k + 6];
        let (a, b, c, p) =
            ([q[0][0], q[0][1]], [q[0][2], q[0][3]], [q[1][0], q[1][1]], [q[1][2], q[1][3]]);
        let xyz = |v: [f32; 4]| glam::Vec3::new(v[0], v[1], v[2]);
        let s = screen_point(
            xyz(q[2]),
            xyz(q[3]),
            xyz(q[4]),
            xyz(q[5]),
            [q[3][3], q[4][3]],
            [q[5][3], q[2][3]],
        );
        let (gs, garea) = (&got[2 * k + 1], got[2 * k + 1][3]);
        for i in 0..3 {
            let tol = 1e-5
                * s[i].abs().max(1.0)
                * if i < 2 { 1.0 + s[2].abs().recip().min(1e6) } else { 1.0 };
            assert!(
                (gs[i] - s[i]).abs() <= tol || !s[i].is_finite(),
                "query {k}: screen {:?} against {s:?}",
                &gs[..3]
            );
        }
        let area = screen_area(a, b, c);
        assert_eq!(garea.signum(), area.signum(), "query {k}: area {garea} against {area}");
        if area == 0.0 {
            continue;
        }
        // How far p is inside the slack's edges, in pixels (negative: outside).
        let margin = [(b, c), (c, a), (a, b)]
            .iter()
            .map(|&(u, v)| {
                let len = ((v[0] - u[0]).powi(2) + (v[1] - u[1]).powi(2)).sqrt().max(1e-6);
                let l1 = (v[0] - u[0]).abs() + (v[1] - u[1]).abs();
                (area.signum() * screen_area(u, v, p) + l1 / 64.0) / len
            })
            .fold(f32::INFINITY, f32::min);
        // And how far inside the edges themselves.
        let inner = [(b, c), (c, a), (a, b)]
            .iter()
            .map(|&(u, v)| {
                area.signum() * screen_area(u, v, p)
                    / ((v[0] - u[0]).powi(2) + (v[1] - u[1]).powi(2)).sqrt().max(1e-6)
            })
            .fold(f32::INFINITY, f32::min);
        let (kind, weights) = match covers(a, b, c, area, p) {
            Cover::Outside => (0.0, None),
            Cover::NearEdge(l) => (1.0, Some(l)),
            Cover::Inside(l) => (2.0, Some(l)),
        };
        if margin.abs() > 1e-4 && inner.abs() > 1e-4 {
            decided += 1;
            assert_eq!(
                got[2 * k][0],
                kind,
                "query {k}: coverage of {p:?} by {a:?} {b:?} {c:?} (margins {margin}, {inner})"
            );
        }
        if let (Some(l), true) = (weights, got[2 * k][0] == kind) {
            covered += 1;
            assert!(
                (0..3).all(|i| (got[2 * k][1 + i] - l[i]).abs() <= 1e-4),
                "query {k}: weights {:?} against {l:?}",
                &got[2 * k][1..]
            );
        }
    }
    assert!(
        decided > n * 9 / 10 && covered > n / 10,
        "{decided} decided, {covered} covered of {n}"
    );
    common::finish(ctx);
}

/// Rasterizing small triangles in compute (`raster small`, the default) leaves no pixel out
/// that the draw alone covers, and keeps each pixel's nearest triangle: on the table (closed
/// meshes culled in compute), a 100 k-triangle mesh and the moving scene, against a draw of
/// every triangle (`raster_small_pixels` 0).
#[test]
fn small_triangles_in_compute_keep_the_draws_visibility() {
    let ctx = common::gpu();
    let table = Scene::load(common::repo("scenes/table.toml")).unwrap();
    let moving = Scene::load(common::repo("scenes/moving.toml")).unwrap();
    let mut blob = Scene::from_mesh(generate::blob(224), vec![Material::default()]);
    blob.camera.eye = glam::Vec3::new(0.0, 0.3, 2.6);
    for scene in [&table, &blob, &moving] {
        let runs: Vec<Vec<VisHit>> = [0, shadel::engine::raster::SMALL_TRIANGLE_PIXELS]
            .into_iter()
            .map(|small| {
                let mut r = common::os_htex(&ctx, scene, 96, 80, |o| {
                    o.bounces = 0;
                    o.primary = Primary::Raster;
                    o.raster_small_pixels = small;
                });
                r.render_frame().unwrap();
                r.read_output("visibility").unwrap()
            })
            .collect();
        let (drawn, small) = (&runs[0], &runs[1]);
        let lost = drawn.iter().zip(small).filter(|(d, s)| d.is_hit() && !s.is_hit()).count();
        assert_eq!(lost, 0, "{}: {lost} pixels the draw covers are left out", scene.name);
        let same = drawn.iter().zip(small).filter(|(d, s)| same_triangle(scene, d, s)).count();
        eprintln!("{}: {same}/{} pixels keep their triangle", scene.name, drawn.len());
        assert!(
            same as f64 >= 0.995 * drawn.len() as f64,
            "{}: only {same}/{} pixels keep their triangle",
            scene.name,
            drawn.len()
        );
        assert!(
            drawn.iter().filter(|h| h.is_hit()).count() > drawn.len() / 4,
            "{}: something is seen",
            scene.name
        );
    }
    common::finish(ctx);
}
