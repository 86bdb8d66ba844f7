//! Shading normals in every method and the CPU reference: a low-poly sphere (a 12 × 6 UV sphere
//! whose OBJ carries `vn`) lit by a small emitter shows no facet steps along a scanline (its
//! neighbouring pixels differ no more than the reference's do), and each method's mean is the
//! reference's. The same sphere shaded flat does show the steps, so the test can fail.

mod common;

use shadel::engine::reference::{render_path, PathSettings};
use shadel::engine::render::{Method, RenderOptions, Renderer};
use shadel::engine::scene::{generate, LoadOptions, Scene};

const SIZE: u32 = 64;

/// The most a step along the scanline may exceed the reference's, as a share of its mean:
/// the methods' noise after 8 frames reaches 0.1, the flat sphere's facet edges 0.5.
const FACET_STEP: f64 = 0.2;

/// A 12 × 6 UV sphere as OBJ text: `vn` the radial directions (`with_normals`) or none.
fn sphere_obj(with_normals: bool) -> String {
    let mesh = generate::sphere("sphere", 6, 12, |_| 1.0);
    let mut obj = String::from("o sphere\n");
    for p in &mesh.positions {
        obj += &format!("v {} {} {}\n", p.x, p.y, p.z);
    }
    if with_normals {
        for p in &mesh.positions {
            let n = p.normalize();
            obj += &format!("vn {} {} {}\n", n.x, n.y, n.z);
        }
    }
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| i + 1);
        obj += &if with_normals {
            format!("f {a}//{a} {b}//{b} {c}//{c}\n")
        } else {
            format!("f {a} {b} {c}\n")
        };
    }
    obj
}

/// The sphere in front of the camera under a small square emitter beside the camera, above and
/// to the left: the terminator, where low-poly shading normals meet the facets' own horizon,
/// stays near the silhouette.
fn scene(with_normals: bool) -> Scene {
    let dir = std::env::temp_dir()
        .join(format!("shadel-shading-normals-{}-{with_normals}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("sphere.obj"), sphere_obj(with_normals)).unwrap();
    let toml = format!(
        "[camera]\neye = [0.0, 0.0, 3.2]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 45.0\n\n\
         [render]\nsize = [{SIZE}, {SIZE}]\nframes = 4\nbounces = 2\n\n\
         [[object]]\nmesh = \"sphere.obj\"\nbase_color = [0.7, 0.7, 0.7]\n\n\
         [[object]]\ngenerator = {{ kind = \"plane\", resolution = 1 }}\nrotate_x = -90.0\n\
         translate = [-0.8, 0.8, 3.0]\nscale = 0.3\nemission = [40.0, 40.0, 40.0]\n"
    );
    std::fs::write(dir.join("scene.toml"), toml).unwrap();
    // Without `vn` the sphere stays flat: no smoothing angle.
    let scene =
        Scene::load_with(dir.join("scene.toml"), &LoadOptions { smooth_angle: 0.0 }).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    scene
}

fn grey(p: &[f32; 4]) -> f64 {
    (p[0] + p[1] + p[2]) as f64 / 3.0
}

/// Along the middle row, over pixels two of whose neighbours on each side see the sphere too
/// (the silhouette's footprints are another matter): the most by which a step between neighbouring pixels of
/// `img` exceeds the same step of `reference`, relative to the reference's mean. A facet edge is
/// a step where the smooth reference has none.
fn excess_step(img: &[[f32; 4]], reference: &[[f32; 4]], covered: &[bool]) -> f64 {
    let y = (SIZE / 2) as usize;
    let row = |x: usize| y * SIZE as usize + x;
    let step = |im: &[[f32; 4]], x: usize| (grey(&im[row(x + 1)]) - grey(&im[row(x)])).abs();
    let worst = (1..SIZE as usize - 2)
        .filter(|&x| x >= 2 && (x - 2..=x + 3).all(|k| covered.get(row(k)) == Some(&true)))
        .map(|x| step(img, x) - step(reference, x))
        .fold(0.0, f64::max);
    worst / mean_over(reference, covered)
}

fn mean_over(img: &[[f32; 4]], covered: &[bool]) -> f64 {
    let (sum, n) = img
        .iter()
        .zip(covered)
        .filter(|(_, &c)| c)
        .fold((0.0, 0usize), |(s, n), (p, _)| (s + grey(p), n + 1));
    sum / n as f64
}

#[test]
fn a_low_poly_sphere_with_normals_shows_no_facets_in_any_method() {
    let smooth = scene(true);
    assert!(!smooth.meshes[0].normals.is_empty(), "the OBJ's vn were read");
    let settings =
        PathSettings { width: SIZE, height: SIZE, spp: 256, bounces: 2, seed: 5, frame: 0 };
    let reference = render_path(&smooth, &settings, |_, _| {});
    // Pixels that see the sphere (the emitter is out of view), by the reference's hit test.
    let covered: Vec<bool> = {
        let cpu = shadel::engine::reference::CpuScene::new(&smooth);
        let frame = smooth.camera.frame(SIZE, SIZE);
        (0..SIZE * SIZE)
            .map(|i| {
                cpu.closest_hit(frame.origin, frame.ray_dir(i % SIZE, i / SIZE, [0.0; 2])).is_hit()
            })
            .collect()
    };
    let ref_mean = mean_over(&reference, &covered);
    // The flat sphere steps at every facet edge: what the check below must tell apart.
    let flat = render_path(&scene(false), &settings, |_, _| {});
    let flat_excess = excess_step(&flat, &reference, &covered);
    eprintln!(
        "reference: mean {ref_mean:.4}; the flat sphere's steps exceed it by {flat_excess:.3}"
    );
    assert!(flat_excess > 2.0 * FACET_STEP, "flat {flat_excess}");

    let ctx = common::gpu();
    for method in [Method::OsHtex, Method::OsUv, Method::SsRestir, Method::Pt] {
        let options = RenderOptions {
            width: SIZE,
            height: SIZE,
            samples: 4,
            ..RenderOptions::for_scene(&smooth, method)
        };
        let mut r = Renderer::new(&ctx, &smooth, &options).unwrap();
        let (img, _, log) = common::render_mean(&mut r, 8);
        assert_eq!(log.sanitized(), 0, "{method}");
        let (excess, mean) = (excess_step(&img, &reference, &covered), mean_over(&img, &covered));
        eprintln!("{method}: steps exceed the reference's by {excess:.3}, mean {mean:.4}");
        if std::env::var_os("SHADEL_DUMP").is_some() {
            let y = (SIZE / 2) as usize;
            let line = |im: &[[f32; 4]]| {
                (0..SIZE as usize)
                    .map(|x| format!("{:.3}", grey(&im[y * SIZE as usize + x])))
                    .collect::<Vec<_>>()
                    .join(" ")
            };
            eprintln!("ref  {}\nflat {}\n{method} {}", line(&reference), line(&flat), line(&img));
        }
        assert!(
            excess <= FACET_STEP,
            "{method}: a step {excess} of the mean larger than the reference's along the scanline (flat: {flat_excess})"
        );
        assert!(
            (mean / ref_mean - 1.0).abs() <= 0.02,
            "{method}: mean {mean} against the reference's {ref_mean}"
        );
    }
    common::finish(ctx);
}

#[test]
fn smoothing_by_angle_gives_a_flat_obj_the_same_normals_as_its_vn() {
    // The sphere without vn, smoothed at 60° (its faces meet at 30°), gets vertex normals close
    // to the radial ones the OBJ with vn carries.
    let dir = std::env::temp_dir().join(format!("shadel-smooth-angle-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("flat.obj"), sphere_obj(false)).unwrap();
    let smoothed =
        Scene::load_with(dir.join("flat.obj"), &LoadOptions { smooth_angle: 60.0 }).unwrap();
    let flat = Scene::load_with(dir.join("flat.obj"), &LoadOptions { smooth_angle: 0.0 }).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let m = &smoothed.meshes[0];
    assert!(flat.meshes[0].normals.is_empty());
    assert_eq!(m.positions.len(), flat.meshes[0].positions.len(), "no vertex split below 60°");
    for (p, n) in m.positions.iter().zip(&m.normals) {
        assert!(p.normalize().dot(*n) > 0.98, "{p}: {n}");
    }
}
