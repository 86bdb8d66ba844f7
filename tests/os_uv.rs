//! os-uv end to end on lavapipe with synchronization validation: every scene renders clean,
//! prez's mip level and marking and the gather's filter and seam mask against their Rust twins,
//! direct lighting on the Cornell box against the CPU reference away from the seam mask, and
//! the UV layout file's round trip and refusals.
mod common;

use shadel::engine::options::DirectLight;
use shadel::engine::os_uv::{self, UvLayout};
use shadel::engine::render::{Method, RenderOptions, Renderer};
use shadel::engine::scene::Scene;

fn os_uv(
    ctx: &shadel::engine::gpu::GpuContext,
    scene: &Scene,
    w: u32,
    h: u32,
    edit: impl FnOnce(&mut RenderOptions),
) -> Renderer {
    let mut o = RenderOptions {
        width: w,
        height: h,
        bounces: 0,
        samples: 2,
        ..RenderOptions::for_scene(scene, Method::OsUv)
    };
    edit(&mut o);
    Renderer::new(ctx, scene, &o).unwrap_or_else(|e| panic!("os-uv on {}: {e}", scene.name))
}

fn cornell() -> Scene {
    Scene::load(common::repo("scenes/cornell.toml")).unwrap()
}

fn page_table(r: &Renderer) -> Vec<(u32, u64)> {
    let raw: Vec<[u32; 4]> =
        bytemuck::pod_collect_to_vec(&r.read_graph_buffer("page table", false).unwrap());
    raw.iter().map(|e| (e[0], e[1] as u64 | (e[2] as u64) << 32)).collect()
}

/// Every scene in the repository renders with finite pixels, nothing sanitized (ReSTIR GI on, two
/// bounces, three frames), no texel the gather needed left unshaded, and a seam mask that marks
/// some but not all covered pixels.
#[test]
fn every_scene_renders_clean() {
    let ctx = common::gpu();
    let mut scenes: Vec<_> = std::fs::read_dir(common::repo("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    for path in scenes {
        let scene = Scene::load(&path).unwrap();
        let mut r = os_uv(&ctx, &scene, 32, 32, |o| {
            o.samples = 1;
            o.bounces = 2;
        });
        let mut f = r.render_frame().unwrap();
        for _ in 0..2 {
            let next = r.render_frame().unwrap();
            assert_eq!(next.stats.sanitized, 0, "{}", path.display());
            f = next;
        }
        eprintln!("{}: {:?}", path.display(), f.stats);
        assert!(f.stats.covered_pixels > 0, "{}", path.display());
        assert_eq!((f.stats.sanitized, f.stats.gather_misses), (0, 0), "{}", path.display());
        assert!(f.stats.seam_pixels < f.stats.covered_pixels, "{}", path.display());
        assert!(
            f.image.iter().all(|p| p.iter().all(|c| c.is_finite() && *c >= 0.0)),
            "{}",
            path.display()
        );
        let seam: Vec<u32> = r.read_output(shadel::engine::object_space::SEAM_MASK).unwrap();
        assert_eq!(
            seam.iter().filter(|&&s| s != 0).count() as u32,
            f.stats.seam_pixels,
            "{}: mask and count agree",
            path.display()
        );
    }
    common::finish(ctx);
}

/// prez's mip level against `os_uv::pixel_lod`, and the page table's masks against the
/// `os_uv::footprint` marks of prez's visibility buffer plus the persistent layer, exactly.
#[test]
fn prez_lod_and_marking_match_rust_twins() {
    use shadel::engine::virtual_texture::{persistent_occupancy, texel_lod};
    let ctx = common::gpu();
    for scene in [cornell(), Scene::load(common::repo("scenes/torus.toml")).unwrap()] {
        let (w, h) = (48, 40);
        let mut r = os_uv(&ctx, &scene, w, h, |_| {});
        let f = r.render_frame().unwrap();
        assert_eq!(
            (f.stats.bias, f.stats.overflows, f.stats.remap_work),
            (0, 0, 0),
            "no overflow, no remap work"
        );
        let plan = r.os_uv().unwrap().clone();
        let vis = r.visibility().unwrap();
        let frame = scene.camera.frame(w, h);
        let dir_at = |px: f32, py: f32| {
            let sx = 2.0 * px / w as f32 - 1.0;
            let sy = 1.0 - 2.0 * py / h as f32;
            (frame.forward + sx * frame.right + sy * frame.up).normalize()
        };
        let options = r.options().os_htex.clone();
        let mut occ = persistent_occupancy(&plan.layout.vt_rects(), &plan.vt);
        let (mut worst, mut n) = (0.0f32, 0);
        for (i, v) in vis.iter().enumerate().filter(|(_, v)| v.is_hit()) {
            let inst = &scene.instances[v.instance as usize];
            let mesh = &scene.meshes[inst.mesh as usize];
            let o = &plan.layout.objects[v.instance as usize];
            let tri = mesh.triangles[v.triangle as usize]
                .map(|k| inst.transform.transform_point3(mesh.positions[k as usize]));
            let (x, y) = ((i % w as usize) as f32 + 0.5, (i / w as usize) as f32 + 0.5);
            let d = dir_at(x, y);
            let raw = os_uv::pixel_lod(
                tri,
                o.atlas.triangle_uv[v.triangle as usize],
                frame.origin,
                frame.origin + d * v.t,
                [dir_at(x + 1.0, y), dir_at(x, y + 1.0)],
                o.levels(),
                options.max_anisotropy,
            ) + options.lod_bias;
            os_uv::footprint(o, &plan.vt, v.triangle, v.b1, v.b2, v.lod, |g, b| {
                occ[g as usize] |= 1 << b
            });
            // Nearest level: a raw level within rounding of a half level may round either way.
            if !options.trilinear && ((raw + 0.5).rem_euclid(1.0) - 0.5).abs() > 0.499 {
                continue;
            }
            worst = worst.max((texel_lod(raw, options.trilinear) - v.lod).abs());
            n += 1;
        }
        eprintln!("{}: {n} hits, max |lod GPU − Rust| {worst:.2e}", scene.name);
        assert!(n > 200 && worst <= 1e-3, "{worst}");
        let gpu = page_table(&r);
        let differ = occ.iter().zip(&gpu).filter(|(want, (_, mask))| *want != mask).count();
        assert_eq!(differ, 0, "{}: {differ} groups differ", scene.name);
        assert_eq!(f.stats.marked_shadels, occ.iter().map(|m| m.count_ones()).sum::<u32>());
    }
    common::finish(ctx);
}

/// The gather's image and seam mask against `os_uv::filter` on the pool and page table the frame
/// left (colour = emission + albedo/π · E on front faces; the Cornell box has no textures).
#[test]
fn gather_matches_rust_twin() {
    use shadel::engine::virtual_texture::{slot_of, VtGeometry};
    let ctx = common::gpu();
    let scene = cornell();
    let (w, h) = (40, 40);
    // Direct light per texel: the twin filters what shade wrote, all of the light.
    let mut r = os_uv(&ctx, &scene, w, h, |o| {
        o.bounces = 1;
        o.os_htex.direct_light = DirectLight::Texel;
    });
    r.render_frame().unwrap();
    let f = r.render_frame().unwrap();
    assert_eq!(f.stats.bias, 0);
    let plan = r.os_uv().unwrap().clone();
    let vt: VtGeometry = plan.vt;
    let vis = r.visibility().unwrap();
    let seam: Vec<u32> = r.read_output(shadel::engine::object_space::SEAM_MASK).unwrap();
    let pool: Vec<[f32; 4]> =
        bytemuck::pod_collect_to_vec(&r.read_graph_buffer("pool", false).unwrap());
    let pt = page_table(&r);
    let frame = scene.camera.frame(w, h);
    let (mut worst, mut checked, mut seams) = (0.0f32, 0, 0);
    for (i, v) in vis.iter().enumerate() {
        if !v.is_hit() {
            assert_eq!(seam[i], 0);
            continue;
        }
        let inst = &scene.instances[v.instance as usize];
        let mesh = &scene.meshes[inst.mesh as usize];
        let o = &plan.layout.objects[v.instance as usize];
        let fetch = |level: u32, t: [u32; 2]| {
            let [ox, oy] = o.level_origin[level as usize];
            let (g, b) = vt.locate(ox + t[0], oy + t[1]);
            let slot = slot_of(pt[g as usize], b)?;
            let k = (slot * 64 + ((oy + t[1]) % 8) * 8 + (ox + t[0]) % 8) as usize;
            Some(glam::Vec3::from_slice(&pool[k][..3]))
        };
        let (e, resident, s) = os_uv::filter(o, v.triangle, v.b1, v.b2, v.lod, fetch);
        assert!(resident > 0.999, "pixel {i}: resident share {resident}");
        assert_eq!(seam[i] != 0, s, "pixel {i}: seam");
        seams += s as u32;
        let m = &scene.materials[mesh.material[v.triangle as usize] as usize];
        let [a, b, c] = mesh.triangles[v.triangle as usize]
            .map(|k| inst.transform.transform_point3(mesh.positions[k as usize]));
        let (x, y) = ((i as u32 % w) as f32 + 0.5, (i as u32 / w) as f32 + 0.5);
        let d = (frame.forward
            + (2.0 * x / w as f32 - 1.0) * frame.right
            + (1.0 - 2.0 * y / h as f32) * frame.up)
            .normalize();
        let front = (b - a).cross(c - a).dot(-d) > 0.0;
        let want = if front || m.double_sided {
            m.emission + m.base_color / std::f32::consts::PI * e
        } else {
            glam::Vec3::ZERO
        };
        let got = glam::Vec3::from_slice(&f.image[i][..3]);
        worst =
            worst.max(((got - want).abs() / (want.abs() + glam::Vec3::splat(1e-3))).max_element());
        checked += 1;
    }
    eprintln!("{checked} pixels, {seams} on seams, max relative |GPU − Rust| {worst:.2e}");
    assert!(checked > 1000 && seams > 0 && worst < 1e-3, "{worst}");
    common::finish(ctx);
}

/// Direct lighting on the Cornell box, accumulated, against the CPU reference: relMSE over the
/// pixels outside the seam mask within a bound set by measurement; the seam pixels' error is
/// higher (it is what the comparison with os-htex measures).
#[test]
fn direct_lighting_converges_away_from_seams() {
    use shadel::engine::reference::{rel_mse, render_direct, CpuScene};
    let ctx = common::gpu();
    let scene = cornell();
    let (w, h) = (64, 64);
    // Per texel: the seams are the texel filter's (per pixel, direct light has none).
    let mut r = os_uv(&ctx, &scene, w, h, |o| {
        o.samples = 4;
        o.os_htex.direct_light = DirectLight::Texel;
    });
    let frames = 16;
    let mut accum = vec![[0.0f32; 4]; (w * h) as usize];
    for _ in 0..frames {
        let f = r.render_frame().unwrap();
        assert_eq!((f.stats.gather_misses, f.stats.sanitized), (0, 0));
        for (a, p) in accum.iter_mut().zip(&f.image) {
            for c in 0..3 {
                a[c] += p[c] / frames as f32;
            }
        }
    }
    let seam: Vec<u32> = r.read_output(shadel::engine::object_space::SEAM_MASK).unwrap();
    let reference = render_direct(
        &scene,
        &CpuScene::new(&scene),
        &r.scene_data.lights,
        &scene.camera.frame(w, h),
        512,
        1,
    );
    let split = |want: bool| -> (Vec<[f32; 4]>, Vec<[f32; 4]>) {
        (0..accum.len())
            .filter(|&i| (seam[i] != 0) == want)
            .map(|i| (accum[i], reference[i]))
            .unzip()
    };
    let (away, away_ref) = split(false);
    let (on, on_ref) = split(true);
    let (e_away, e_on) = (rel_mse(&away, &away_ref), rel_mse(&on, &on_ref));
    eprintln!(
        "relMSE away from seams {e_away:.5} ({} px), on seams {e_on:.5} ({} px)",
        away.len(),
        on.len()
    );
    common::finish(ctx);
    assert!(on.len() > 20 && away.len() > 3000);
    // Measured: 0.0002 away from seams, 0.003 on them (16 frames of 4 light samples); the bound
    // leaves 10× for noise, and the seam pixels must carry the interpolation error.
    assert!(e_away <= 0.002, "relMSE away from the seam mask {e_away}");
    assert!(e_on > 2.0 * e_away, "seam pixels {e_on} vs the rest {e_away}");
}

/// A UV layout survives its file byte for byte; a flipped byte, a truncation, another magic and
/// another version are refused with the file named; a layout of other geometry is refused by the
/// plan, naming the object.
#[test]
fn uv_layout_file_round_trip_and_refusals() {
    use shadel::engine::htex::LayoutFileError;
    use shadel::engine::os_uv::{htex_layout_for, UvLayoutOptions};
    let scene = cornell();
    let htex = htex_layout_for(&scene, &Default::default()).unwrap();
    let layout = UvLayout::build(&scene, &htex, &UvLayoutOptions::default(), |_, _| {}).unwrap();
    let path = std::path::Path::new("cornell.uvl");
    let bytes = layout.to_bytes();
    assert_eq!(UvLayout::from_bytes(&bytes, path).unwrap(), layout);
    // `save` (the payload written part by part) writes what `to_bytes` gathers.
    let dir = std::env::temp_dir().join(format!("shadel-uvl-save-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    layout.save(dir.join("cornell.uvl")).unwrap();
    assert!(
        std::fs::read(dir.join("cornell.uvl")).unwrap() == bytes,
        "saved bytes differ from to_bytes"
    );
    std::fs::remove_dir_all(&dir).unwrap();
    let mut flipped = bytes.clone();
    flipped[bytes.len() / 2] ^= 0x10;
    assert!(matches!(UvLayout::from_bytes(&flipped, path), Err(LayoutFileError::Checksum { .. })));
    assert!(matches!(
        UvLayout::from_bytes(&bytes[..bytes.len() - 5], path),
        Err(LayoutFileError::Truncated { .. })
    ));
    assert!(matches!(
        UvLayout::from_bytes(&htex.to_bytes(), path),
        Err(LayoutFileError::BadMagic { .. })
    ));
    let mut old = bytes.clone();
    old[8] = 0;
    let e = UvLayout::from_bytes(&old, path).unwrap_err();
    assert!(
        matches!(e, LayoutFileError::Version { found: 0, .. })
            && e.to_string().contains("cornell.uvl"),
        "{e}"
    );
    // Same triangle counts, one vertex moved: the geometry hash differs.
    let mut moved = scene.clone();
    moved.meshes[0].positions[0].x += 0.01;
    let options = RenderOptions {
        os_uv: os_uv::OsUvOptions { layout: Some(layout.clone()), ..Default::default() },
        ..RenderOptions::for_scene(&moved, Method::OsUv)
    };
    let err = shadel::engine::render::RenderPlan::new(&moved, &options)
        .err()
        .expect("refused")
        .to_string();
    assert!(err.contains("other geometry") && err.contains(&layout.objects[0].name), "{err}");
}

/// `uv_closest_barycentric` (the texel → surface point of shade and spatial) against
/// `uv::charts::closest_barycentric` on random triangles — ordinary, slivers, degenerate — and
/// points inside and around them: the points agree within 1e-5 of the triangle's size.
#[test]
fn closest_barycentric_matches_rust_twin() {
    use glam::Vec2;
    use rand::{Rng, SeedableRng};
    use shadel::engine::uv::charts::closest_barycentric;
    let ctx = common::gpu();
    let mut rng = rand::rngs::SmallRng::seed_from_u64(5);
    let n = 8192usize;
    let mut queries: Vec<[f32; 4]> = Vec::with_capacity(2 * n);
    let mut tris = Vec::with_capacity(n);
    for k in 0..n {
        let mut v = || Vec2::new(rng.gen_range(-50.0..50.0), rng.gen_range(-50.0..50.0));
        let (a, b) = (v(), v());
        let c = match k % 4 {
            0 => v(),
            1 => a + (b - a) * 0.37 + Vec2::new(1e-4, -1e-4), // sliver
            2 => a,                                           // degenerate
            _ => a + (b - a).perp() * 0.01,
        };
        let p = (a + b + c) / 3.0
            + Vec2::new(rng.gen_range(-60.0..60.0), rng.gen_range(-60.0..60.0))
                * if k % 3 == 0 { 0.01 } else { 1.0 };
        queries.push([a.x, a.y, b.x, b.y]);
        queries.push([c.x, c.y, p.x, p.y]);
        tris.push(([a, b, c], p));
    }
    let gpu: Vec<[f32; 2]> = common::run_test_kernel(
        &ctx,
        "uv_test",
        shadel::engine::test_shaders::UV_TEST,
        &[bytemuck::cast_slice(&queries)],
        (n * 8) as u64,
        n,
    );
    let mut worst = 0.0f32;
    for ((t, p), g) in tris.iter().zip(&gpu) {
        let point = |(b1, b2): (f32, f32)| t[0] + b1 * (t[1] - t[0]) + b2 * (t[2] - t[0]);
        let (want, got) = (point(closest_barycentric(t, *p)), point((g[0], g[1])));
        assert!(got.is_finite(), "{t:?} {p:?}");
        let size = (t[1] - t[0]).length().max((t[2] - t[0]).length()).max(1e-6);
        worst = worst.max((want - got).length() / size);
        // The Rust point is the nearest: no corner or the GPU's point is closer to p.
        let d = (want - *p).length();
        assert!(t.iter().all(|c| (*c - *p).length() >= d - 1e-3 * size), "{t:?} {p:?}");
    }
    eprintln!("{n} queries, max |GPU − Rust| / size {worst:.2e}");
    assert!(worst < 1e-5, "{worst}");
    common::finish(ctx);
}
