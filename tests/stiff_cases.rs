//! Stiff and extreme numerical cases: a tiny emitter of radiance 10⁶ above walls of albedo 10⁻⁶
//! (GI sample radiance beyond f16), sliver triangles of aspect 10⁵, the scene at scales 10⁻⁴ and
//! 10⁵, a room beside a plane a thousand times its size, a floor seen at a grazing angle. Every method's every pixel stays finite, the sanitized
//! count is reported, and where a closed answer or the CPU reference exists it is met.

mod common;

use glam::{Mat4, Vec3};
use shadel::engine::gpu::GpuContext;
use shadel::engine::reference::{render_path, PathSettings};
use shadel::engine::render::{Method, RenderOptions, Renderer};
use shadel::engine::scene::{Instance, Material, Mesh, Scene};

const METHODS: [Method; 4] = [Method::OsHtex, Method::OsUv, Method::SsRestir, Method::Pt];

fn mean_lum(img: &[[f32; 4]]) -> f64 {
    img.iter().map(|p| (p[0] + p[1] + p[2]) as f64 / 3.0).sum::<f64>() / img.len() as f64
}

/// Mean luminance and sanitized count of `frames` frames of `method` (finite pixels asserted by
/// `render_mean`).
fn render(
    ctx: &GpuContext,
    scene: &Scene,
    method: Method,
    size: u32,
    bounces: u32,
    frames: usize,
) -> (f64, u64) {
    let options = RenderOptions {
        width: size,
        height: size,
        bounces,
        samples: 2,
        ..RenderOptions::for_scene(scene, method)
    };
    let mut r = Renderer::new(ctx, scene, &options).unwrap_or_else(|e| panic!("{method}: {e}"));
    let (img, _, log) = common::render_mean(&mut r, frames);
    (mean_lum(&img), log.sanitized())
}

fn scene_file(name: &str, toml: &str) -> Scene {
    let dir = std::env::temp_dir().join(format!("shadel-stiff-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, toml).unwrap();
    Scene::load(&p).unwrap()
}

/// A room of albedo 10⁻⁶ with one grey floor, lit by a 2 cm emitter of radiance 10⁶: paths that
/// hit the emitter carry radiance past f16's largest value (65504) into the reservoirs.
#[test]
fn a_tiny_bright_emitter_over_near_black_walls_stays_finite() {
    let ctx = common::gpu();
    let wall = |t: &str, r: &str| {
        format!("[[object]]\ngenerator = {{ kind = \"plane\", resolution = 2 }}\n{t}\n{r}\nscale = 1.0\nbase_color = [1e-6, 1e-6, 1e-6]\n\n")
    };
    let mut toml = String::from(
        "[camera]\neye = [0.0, 0.9, 0.95]\ntarget = [0.0, 0.3, 0.0]\nfov_y = 60.0\n\n",
    );
    toml += "[[object]]\ngenerator = { kind = \"plane\", resolution = 2 }\nbase_color = [0.5, 0.5, 0.5]\n\n";
    toml += &wall("translate = [0.0, 2.0, 0.0]", "rotate_x = 180.0");
    toml += &wall("translate = [0.0, 1.0, -1.0]", "rotate_x = 90.0");
    toml += &wall("translate = [-1.0, 1.0, 0.0]", "rotate_z = -90.0");
    toml += &wall("translate = [1.0, 1.0, 0.0]", "rotate_z = 90.0");
    toml += "[[object]]\ngenerator = { kind = \"plane\", resolution = 1 }\nrotate_x = 180.0\ntranslate = [0.0, 1.2, 0.0]\nscale = 0.01\nemission = [1e6, 1e6, 1e6]\n";
    let scene = scene_file("bright.toml", &toml);
    let reference = mean_lum(&render_path(
        &scene,
        &PathSettings { width: 24, height: 24, spp: 256, bounces: 2, seed: 3, frame: 0 },
        |_, _| {},
    ));
    for method in METHODS {
        let (m, sanitized) = render(&ctx, &scene, method, 24, 2, 8);
        eprintln!("{method}: mean {m:.4} against the CPU reference {reference:.4} (ratio {:.3}), sanitized {sanitized}", m / reference);
        // The floor's direct light dominates; the walls add almost nothing back.
        assert!((m / reference - 1.0).abs() < 0.1, "{method}: {m} against {reference}");
    }
    common::finish(ctx);
}

/// Slivers of aspect 10⁵ standing on a floor, in front of the camera.
#[test]
fn sliver_triangles_stay_finite() {
    let ctx = common::gpu();
    let mut scene = Scene::load(common::repo("scenes/square-light.toml")).unwrap();
    let (mut positions, mut triangles) = (Vec::new(), Vec::new());
    for k in 0..16 {
        let x = -0.6 + 0.08 * k as f32;
        let base = positions.len() as u32;
        positions.extend([
            Vec3::new(x, 0.0, 0.0),
            Vec3::new(x + 1e-5, 0.0, 0.0),
            Vec3::new(x, 1.0, 0.0),
        ]);
        triangles.push([base, base + 1, base + 2]);
        triangles.push([base, base + 2, base + 1]); // both sides face the camera once
    }
    let material = scene.materials.len() as u32;
    scene.materials.push(Material {
        name: "sliver".into(),
        base_color: Vec3::splat(0.8),
        ..Material::default()
    });
    scene.meshes.push(Mesh {
        name: "slivers".into(),
        material: vec![material; triangles.len()],
        positions,
        triangles,
        uvs: Vec::new(),
        normals: Vec::new(),
    });
    scene.instances.push(Instance {
        mesh: scene.meshes.len() as u32 - 1,
        transform: Mat4::IDENTITY,
        texel_density: None,
    });
    for method in METHODS {
        let (m, sanitized) = render(&ctx, &scene, method, 32, 2, 4);
        eprintln!("{method} with slivers: mean {m:.4}, sanitized {sanitized}");
        assert!(m.is_finite() && m > 0.0);
    }
    common::finish(ctx);
}

/// Radiance does not depend on the scene's scale: the Cornell box shrunk to 10⁻⁴ and grown to
/// 10⁵ (camera with it) renders what it renders at scale 1, in every method.
#[test]
fn tiny_and_huge_scales_render_alike() {
    let ctx = common::gpu();
    let scene = Scene::load(common::repo("scenes/cornell.toml")).unwrap();
    let scaled = |s: f32| {
        let mut c = scene.clone();
        for inst in &mut c.instances {
            inst.transform = Mat4::from_scale(Vec3::splat(s)) * inst.transform;
        }
        c.camera.eye *= s;
        c.camera.target *= s;
        c
    };
    for method in METHODS {
        let (one, _) = render(&ctx, &scene, method, 24, 1, 6);
        for s in [1e-4f32, 1e5] {
            let (m, sanitized) = render(&ctx, &scaled(s), method, 24, 1, 6);
            eprintln!(
                "{method} at scale {s:e}: mean {m:.4} against {one:.4}, sanitized {sanitized}"
            );
            // Measured: within 0.3 % (−3 % at 1e5 and +3 % at 1e-4 before the ray offsets
            // scaled with the scene).
            assert!((m / one - 1.0).abs() < 0.01, "{method} at scale {s:e}: {m} against {one}");
            assert_eq!(sanitized, 0, "{method} at scale {s:e}");
        }
    }
    common::finish(ctx);
}

/// A 2 km ground plane 1 km below the Cornell box (`scenes/far-plane.toml`) leaves every
/// method's box as it is alone (the plane sends almost no light back): rays take their own
/// object's offset scale, where one scale for the scene moved every shadow ray in the box 4 cm
/// off its surface (os-htex +3.5 %, pt +0.9 % at 64², 64 frames).
#[test]
fn a_far_ground_plane_leaves_the_room_as_it_was() {
    let ctx = common::gpu();
    let far = Scene::load(common::repo("scenes/far-plane.toml")).unwrap();
    let mut alone = far.clone();
    alone.instances.pop(); // the plane, the last object
    for method in METHODS {
        // The same seeds in both scenes: the difference is the plane's, little of it noise.
        let (a, _) = render(&ctx, &alone, method, 32, 2, 96);
        let (f, sanitized) = render(&ctx, &far, method, 32, 2, 96);
        eprintln!("{method}: the box alone {a:.5}, above the far plane {f:.5}");
        assert!((f / a - 1.0).abs() < 0.01, "{method}: {f} above the far plane against {a}");
        assert_eq!(sanitized, 0, "{method}");
    }
    let settings = PathSettings { width: 32, height: 32, spp: 64, bounces: 2, seed: 5, frame: 0 };
    let (a, f) = (
        mean_lum(&render_path(&alone, &settings, |_, _| {})),
        mean_lum(&render_path(&far, &settings, |_, _| {})),
    );
    eprintln!("CPU reference: the box alone {a:.5}, above the far plane {f:.5}");
    assert!((f / a - 1.0).abs() < 0.01, "the CPU reference: {f} against {a}");
    common::finish(ctx);
}

/// A floor seen at 89.5° from its normal: few pixels, extreme footprints; finite in every method.
#[test]
fn grazing_views_stay_finite() {
    let ctx = common::gpu();
    let mut scene = Scene::load(common::repo("scenes/square-light.toml")).unwrap();
    scene.camera.eye = Vec3::new(0.0, 0.01, 3.0);
    scene.camera.target = Vec3::new(0.0, 0.0, 0.0);
    for method in METHODS {
        let (m, sanitized) = render(&ctx, &scene, method, 32, 2, 4);
        eprintln!("{method} at a grazing view: mean {m:.5}, sanitized {sanitized}");
        assert!(m.is_finite());
    }
    common::finish(ctx);
}

/// The reconnection Jacobian at its limits (the GLSL twin is compared on random input in
/// `reservoir_gpu.rs`): coincident points, a sample normal perpendicular to the old direction,
/// distance ratios from 10⁻³⁰ to 10³⁰, subnormal offsets — always finite and ≥ 0, and 0 where it
/// is undefined, so the [0.1, 10] rejection sees a number.
#[test]
fn reconnection_jacobians_at_their_limits_are_finite() {
    use shadel::engine::object_space::restir::jacobian;
    let x2 = Vec3::ZERO;
    let n2 = Vec3::Y;
    let points = [
        Vec3::ZERO,
        Vec3::new(1e-30, 1e-30, 0.0),
        Vec3::new(1e-40, 1e-40, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
        Vec3::new(1e30, 1e30, 0.0),
        Vec3::new(0.3, 1e-7, 0.2),
        Vec3::splat(3e38),
    ];
    let mut defined = 0;
    for q in points {
        for r in points {
            let j = jacobian(q, r, x2, n2);
            assert!(j.is_finite() && j >= 0.0, "jacobian({q}, {r}) = {j}");
            defined += (j > 0.0) as u32;
        }
    }
    assert_eq!(jacobian(Vec3::X, Vec3::X, x2, n2), 0.0, "n2 ⟂ the direction: undefined, 0");
    assert!((jacobian(Vec3::Y, Vec3::Y, x2, n2) - 1.0).abs() < 1e-6, "same receiver: 1");
    assert!(defined >= 4, "{defined} pairs defined");
}
