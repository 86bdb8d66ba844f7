//! Bad input gets a clear error naming the file and the element, never a panic; a damaged layout
//! file is rejected on load.

use std::path::PathBuf;

use shadel_htex::{
    bake_scene, AtlasConfig, BakedLayout, DensityRule, HalfedgeMesh, LayoutFileError, MeshOptions,
};
use shadel_scene::{load_obj, Scene, SceneError};

fn tmp(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("shadel-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn obj_err(name: &str, text: &str) -> String {
    let p = tmp(name, text);
    let e = load_obj(&p).expect_err("should fail");
    let s = e.to_string();
    assert!(s.contains(name), "error does not name the file: {s}");
    s
}

#[test]
fn nan_vertex() {
    let s = obj_err("nan.obj", "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n");
    assert!(s.contains("vertex 2") && s.contains("not finite"), "{s}");
}

#[test]
fn out_of_range_index() {
    let s = obj_err("range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    assert!(s.contains("line 4") && s.contains("index 9 out of range"), "{s}");
}

#[test]
fn empty_mesh() {
    let s = obj_err("empty.obj", "# nothing here\nv 0 0 0\n");
    assert!(s.contains("no faces"), "{s}");
}

#[test]
fn missing_file() {
    let e = load_obj(std::path::Path::new("/nonexistent/shadel/missing.obj")).unwrap_err();
    assert!(matches!(e, SceneError::Io { .. }) && e.to_string().contains("missing.obj"));
    let e = Scene::load("/nonexistent/shadel/missing.toml").unwrap_err();
    assert!(e.to_string().contains("missing.toml"));
}

#[test]
fn malformed_obj_line() {
    let s = obj_err("malformed.obj", "v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n");
    assert!(s.contains("line 2") && s.contains("three numbers"), "{s}");
}

#[test]
fn malformed_scene_names_the_element() {
    let p = tmp("bad.toml", "[camera]\neye = [0, 0, 1]\ntarget = [0, 0, 0]\nfov_y = 300\n[[object]]\ngenerator = { kind = \"sphere\", resolution = 4 }\n");
    let s = Scene::load(&p).unwrap_err().to_string();
    assert!(s.contains("bad.toml") && s.contains("camera.fov_y"), "{s}");
    let p = tmp("bad2.toml", "[camera]\neye = [0, 0, 1]\ntarget = [0, 0, 0]\nfov_y = 40\n[[object]]\ngenerator = { kind = \"sphere\", resolution = 0 }\n");
    let s = Scene::load(&p).unwrap_err().to_string();
    assert!(s.contains("object[0].generator") && s.contains("resolution"), "{s}");
    let p = tmp("bad3.toml", "[camera]\neye = [0, 0, 1]\ntarget = [0, 0, 0]\nfov_y = 40\n[[object]]\nmesh = \"nope.obj\"\n");
    let s = Scene::load(&p).unwrap_err().to_string();
    assert!(s.contains("nope.obj"), "{s}");
}

fn cornell_layout() -> BakedLayout {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let scene = Scene::load(root.join("scenes/cornell.toml")).unwrap();
    bake_scene(
        &scene,
        &MeshOptions::default(),
        &AtlasConfig { texel_density: 16.0, ..Default::default() },
        DensityRule::Fixed,
        |_, _, _| {},
    )
    .unwrap()
}

#[test]
fn layout_file_round_trips_and_rejects_damage() {
    let baked = cornell_layout();
    let bytes = baked.to_bytes();
    let path = std::path::Path::new("cornell.htexl");
    assert_eq!(BakedLayout::from_bytes(&bytes, path).unwrap(), baked);
    // `save` writes the payload's parts (borrowed arrays, checksummed piece by piece): the same
    // bytes as `to_bytes`, which gathers them.
    let dir = std::env::temp_dir().join(format!("shadel-layout-save-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    baked.save(dir.join("cornell.htexl")).unwrap();
    assert!(
        std::fs::read(dir.join("cornell.htexl")).unwrap() == bytes,
        "saved bytes differ from to_bytes"
    );
    std::fs::remove_dir_all(&dir).unwrap();
    // Every truncation is rejected.
    for cut in [0, 7, 20, 31, 32, bytes.len() / 2, bytes.len() - 1] {
        assert!(
            BakedLayout::from_bytes(&bytes[..cut], path).is_err(),
            "truncated at {cut} accepted"
        );
    }
    // Flipping any single bit is rejected (magic, version, length or checksum catches it).
    let mut rng = 12345u64;
    for _ in 0..300 {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        let bit = (rng % (bytes.len() as u64 * 8)) as usize;
        let mut b = bytes.clone();
        b[bit / 8] ^= 1 << (bit % 8);
        assert!(BakedLayout::from_bytes(&b, path).is_err(), "flipped bit {bit} accepted");
    }
    let mut old = bytes.clone();
    old[8] = 0;
    assert!(matches!(
        BakedLayout::from_bytes(&old, path),
        Err(LayoutFileError::Version { found: 0, .. })
    ));
    let e = BakedLayout::from_bytes(&bytes[..bytes.len() - 3], path).unwrap_err();
    assert!(e.to_string().contains("cornell.htexl") && e.to_string().contains("truncated"), "{e}");
}

#[test]
fn failed_save_never_damages_an_existing_file() {
    let baked = cornell_layout();
    let dir = std::env::temp_dir().join(format!("shadel-save-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("scene.htexl");
    baked.save(&path).unwrap();
    let before = std::fs::read(&path).unwrap();
    // Saving into a folder that does not exist fails without touching anything.
    assert!(baked.save(dir.join("missing/scene.htexl")).is_err());
    assert_eq!(std::fs::read(&path).unwrap(), before);
    assert_eq!(BakedLayout::load(&path).unwrap(), baked);
}

#[test]
fn scene_too_large_for_the_virtual_texture() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let scene = Scene::load(root.join("scenes/cornell.toml")).unwrap();
    let config = AtlasConfig { virtual_extent: 64, texel_density: 1000.0, ..Default::default() };
    let e = bake_scene(&scene, &MeshOptions::default(), &config, DensityRule::Fixed, |_, _, _| {})
        .unwrap_err();
    let s = e.to_string();
    assert!(s.contains("does not fit") && s.contains("64×64"), "{s}");
}

const CAMERA: &str = "[camera]\neye = [0.0, 0.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 40.0\n\n";

/// Materials follow one rule whatever the format: finite, non-negative albedo (above 1 clamped,
/// with a warning) and finite, non-negative emission; the error names the file and the material.
#[test]
fn materials_are_validated_at_load() {
    let scene = |name: &str, kd: &str| {
        let dir =
            std::env::temp_dir().join(format!("shadel-test-{}-mat-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("m.mtl"), format!("newmtl paint\nKd {kd}\n")).unwrap();
        std::fs::write(
            dir.join("m.obj"),
            "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl paint\nf 1 2 3\n",
        )
        .unwrap();
        let toml = dir.join(format!("{name}.toml"));
        std::fs::write(&toml, format!("{CAMERA}[[object]]\nmesh = \"m.obj\"\n")).unwrap();
        Scene::load(&toml)
    };
    for (name, kd) in [("nan", "nan 0.5 0.5"), ("negative", "-1 0.5 0.5")] {
        let e =
            scene(name, kd).err().unwrap_or_else(|| panic!("Kd {kd} must be an error")).to_string();
        assert!(
            e.contains(&format!("{name}.toml"))
                && e.contains("material `paint`")
                && e.contains("base colour"),
            "{e}"
        );
    }
    let bright = scene("bright", "1.5 0.5 0.5").unwrap();
    let m = bright.materials.iter().find(|m| m.name == "paint").unwrap();
    assert_eq!(m.base_color.to_array(), [1.0, 0.5, 0.5], "an albedo above 1 is clamped");
    let p = tmp(
        "emission.toml",
        &format!(
            "{CAMERA}[[object]]\ngenerator = {{ kind = \"cube\" }}\nemission = [inf, 1.0, 1.0]\n"
        ),
    );
    let e = Scene::load(&p).expect_err("infinite emission must be an error").to_string();
    assert!(e.contains("emission.toml") && e.contains("emission"), "{e}");
}

/// Faces need three corners; line and point elements are not surfaces (tobj would make `l a b c`
/// a triangle and `f a b` a degenerate one); a non-UTF-8 byte in a comment is not an error.
#[test]
fn obj_lines_points_short_faces_and_latin1_comments() {
    let quad = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n";
    for (name, face) in [("two.obj", "f 1 2"), ("one.obj", "f 1")] {
        let s = obj_err(name, &format!("{quad}f 1 2 3\n{face}\n"));
        assert!(s.contains("line 6") && s.contains("fewer than 3 corners"), "{s}");
    }
    let p = tmp("lines.obj", &format!("{quad}l 1 2 3\nl 2 4\np 4\nf 1 2 3\n"));
    let (meshes, _, _) = load_obj(&p).unwrap();
    assert_eq!(
        meshes.iter().map(|m| m.triangles.len()).sum::<usize>(),
        1,
        "only the face becomes a triangle"
    );
    let p = tmp("latin1.obj", "");
    std::fs::write(&p, b"# caf\xe9 cr\xe8me\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    assert_eq!(load_obj(&p).unwrap().0[0].triangles.len(), 1);
}

/// An object whose every face is degenerate (here: collinear, and collapsed to a point in f32)
/// is an error at bake time naming the object, not a layout with 0 faces.
#[test]
fn all_degenerate_object_is_an_error() {
    for (name, text) in [
        ("collinear.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n"),
        ("point.obj", "v 1 1 1\nv 1.00000001 1 1\nv 1 1.00000001 1\nf 1 2 3\nf 3 2 1\n"),
    ] {
        let p = tmp(name, text);
        let (meshes, materials, textures) = load_obj(&p).unwrap();
        let instances = vec![shadel_scene::Instance {
            mesh: 0,
            transform: glam::Mat4::IDENTITY,
            texel_density: None,
        }];
        let scene = Scene {
            name: name.into(),
            meshes,
            materials,
            textures,
            instances,
            ..Default::default()
        };
        let e = bake_scene(
            &scene,
            &MeshOptions::default(),
            &AtlasConfig::default(),
            DensityRule::PerObject,
            |_, _, _| {},
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("no face left to shade") && e.contains("degenerate"), "{name}: {e}");
    }
}

/// Extents and resolutions are range-checked before any size is computed: 2^31 (which overflowed
/// u32 sizes) and 2^20 (which allocated gigabytes) are errors, in a config and in a layout file.
#[test]
fn virtual_extent_and_resolutions_are_range_checked() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let scene = Scene::load(root.join("scenes/cornell.toml")).unwrap();
    for (config, what) in [
        (
            AtlasConfig { virtual_extent: 1 << 31, ..Default::default() },
            "virtual extent 2147483648",
        ),
        (AtlasConfig { virtual_extent: 1 << 20, ..Default::default() }, "virtual extent 1048576"),
        (AtlasConfig { virtual_extent: 100, ..Default::default() }, "virtual extent 100"),
        (AtlasConfig { max_quad_resolution: 1024, ..Default::default() }, "2..=1024"),
        (AtlasConfig { max_quad_resolution: 48, ..Default::default() }, "2..=48"),
    ] {
        let e = bake_scene(
            &scene,
            &MeshOptions::default(),
            &config,
            DensityRule::PerObject,
            |_, _, _| {},
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains(what), "{e}");
    }
    // A layout file claiming 2^31 (checksum recomputed, so only the range check can catch it).
    let baked = cornell_layout();
    let mut bytes = baked.to_bytes();
    const HEADER: usize = 32;
    bytes[HEADER..HEADER + 4].copy_from_slice(&(1u32 << 31).to_le_bytes());
    let sum = shadel_htex::layout_file::checksum(&bytes[HEADER..]);
    bytes[24..32].copy_from_slice(&sum.to_le_bytes());
    let e =
        BakedLayout::from_bytes(&bytes, std::path::Path::new("big.htexl")).unwrap_err().to_string();
    assert!(e.contains("big.htexl") && e.contains("virtual extent 2147483648"), "{e}");
}

/// A layout is tied to the geometry it was baked from: the same mesh with one vertex moved (same
/// triangle count) is refused with an error naming the object.
#[test]
fn layout_from_other_geometry_is_refused() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut scene = Scene::load(root.join("scenes/cornell.toml")).unwrap();
    let baked = cornell_layout();
    baked.check_scene(&scene).unwrap();
    let m = scene.instances[3].mesh as usize;
    scene.meshes[m].positions[0].y += 0.01;
    let e = baked.check_scene(&scene).unwrap_err();
    assert!(
        e.contains("layout object 3")
            && e.contains("other geometry")
            && e.contains(&scene.meshes[m].name),
        "{e}"
    );
    // Through the loaded file as well: the hash is part of what is saved.
    let again =
        BakedLayout::from_bytes(&baked.to_bytes(), std::path::Path::new("c.htexl")).unwrap();
    assert!(again.check_scene(&scene).is_err());
}

/// Geometry f32 cannot compute with is refused where it is read, naming the element: a vertex
/// at 3.4e38 (edge products overflow; the BVH builder panicked), a subnormal scale (its bounds
/// collapse), a NaN animation centre.
#[test]
fn coordinates_scales_and_animations_are_range_checked() {
    let s = obj_err("huge.obj", "v 0 0 0\nv 3.4e38 0 0\nv 0 1 0\nf 1 2 3\n");
    assert!(s.contains("vertex 1") && s.contains("beyond"), "{s}");
    let scene = |name: &str, object: &str| {
        let p = tmp(name, &format!("{CAMERA}[[object]]\ngenerator = {{ kind = \"sphere\", resolution = 6 }}\n{object}\n"));
        Scene::load(&p).map(|_| ()).map_err(|e| e.to_string())
    };
    scene("fine.toml", "scale = 1e-4").unwrap();
    scene("big.toml", "scale = 1e5").unwrap();
    let e = scene("tiny.toml", "scale = 1e-39").unwrap_err();
    assert!(
        e.contains("tiny.toml") && e.contains("object 0") && e.contains("scales its axes"),
        "{e}"
    );
    let e = scene("far.toml", "translate = [3e8, 0.0, 0.0]").unwrap_err();
    assert!(e.contains("far.toml") && e.contains("object 0") && e.contains("world space"), "{e}");
    let e = scene(
        "nan.toml",
        "animation = { circle = { center = [nan, 0.5, 0.0], radius = 0.5, period = 8 } }",
    )
    .unwrap_err();
    assert!(e.contains("nan.toml") && e.contains("animation 0"), "{e}");
}

/// A layout whose stored mesh was edited and resealed (a valid checksum over changed bytes) is
/// refused: a NaN position at load, naming the object and vertex; a moved vertex by the scene
/// check, even though the geometry hash in the file still matches the scene.
#[test]
fn edited_and_resealed_layouts_are_refused() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let scene = Scene::load(root.join("scenes/cornell.toml")).unwrap();
    let baked = cornell_layout();
    baked.check_scene(&scene).expect("a fresh bake matches its scene");
    let path = root.join("edited.htexl");
    let mut nan = baked.clone();
    nan.objects[1].mesh.positions[2].y = f32::NAN;
    let e = BakedLayout::from_bytes(&nan.to_bytes(), &path).unwrap_err().to_string();
    assert!(
        e.contains("edited.htexl") && e.contains("vertex 2") && e.contains("not finite"),
        "{e}"
    );
    let mut moved = baked.clone();
    moved.objects[1].mesh.positions[2].y += 0.25;
    let reloaded =
        BakedLayout::from_bytes(&moved.to_bytes(), &path).expect("a moved vertex is a valid file");
    let e = reloaded.check_scene(&scene).unwrap_err();
    assert!(
        e.contains("layout object 1")
            && e.contains("vertex 2")
            && e.contains("changed after baking"),
        "{e}"
    );
}

/// `verify` on a small sphere far from the origin measures the filter, not f32's resolution at
/// 10⁴ (it reported 1.96e-2 before it moved the mesh to its centre; 1e-4 at the origin).
#[test]
fn verify_of_a_small_far_mesh_is_as_tight_as_at_the_origin() {
    use shadel_htex::verify::verify_mesh;
    let sphere = shadel_scene::generate::sphere("ball", 12, 24, |_| 0.05);
    let far: Vec<glam::Vec3> =
        sphere.positions.iter().map(|&p| p + glam::Vec3::new(1e4, -2e4, 1e4)).collect();
    let (at_origin, _) =
        HalfedgeMesh::build(&sphere.positions, &sphere.triangles, &MeshOptions::default());
    let (far_away, _) = HalfedgeMesh::build(&far, &sphere.triangles, &MeshOptions::default());
    let worst = |m: &HalfedgeMesh| verify_mesh(m, 3).iter().map(|s| s.max).fold(0.0, f64::max);
    let (near, away) = (worst(&at_origin), worst(&far_away));
    assert!(near <= 1e-4, "{near}");
    assert!(away <= 1e-4, "far from the origin: {away} (at the origin {near})");
}

#[test]
fn lights_in_a_scene_file_are_checked_naming_the_key() {
    let clear_sky = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../scenes/sky/clear.hdr")
        .display()
        .to_string();
    let scene = |name: &str, lights: &str| {
        let head = "[camera]\neye = [0, 1, 3]\ntarget = [0, 0, 0]\nfov_y = 40\n[[object]]\ngenerator = { kind = \"plane\", resolution = 1 }\n";
        tmp(name, &format!("{head}{lights}"))
    };
    for (name, lights, key) in [
        ("sun0.toml", "[[light]]\nkind = \"sun\"\ndirection = [0, 0, 0]\nirradiance = [1, 1, 1]\n", "light[0].direction"),
        ("sun1.toml", "[[light]]\nkind = \"sun\"\ndirection = [0, 1, 0]\nirradiance = [1, -1, 1]\n", "light[0].irradiance"),
        ("sun2.toml", "[[light]]\nkind = \"sun\"\ndirection = [0, 1, 0]\nirradiance = [1, 1, 1]\nangular_diameter = 120\n", "light[0].angular_diameter"),
        ("point.toml", "[[light]]\nkind = \"point\"\nposition = [0, inf, 0]\nintensity = [1, 1, 1]\n", "light[0].position"),
        ("sky.toml", "[sky]\nradiance = [1, nan, 1]\n", "sky.radiance"),
        ("spot.toml", "[[light]]\nkind = \"spot\"\nposition = [0, 1, 0]\ndirection = [0, -1, 0]\nintensity = [1, 1, 1]\ninner_angle = 30\nouter_angle = 20\n", "light[0].inner_angle"),
        ("area.toml", "[[light]]\nkind = \"area\"\nposition = [0, 1, 0]\n", "area"),
        ("sky2.toml", "[sky]\nradiance = [1, 1, 1]\nmap = \"sky.hdr\"\n", "exactly one of `radiance` or `map`"),
        ("sky3.toml", "[sky]\nmap = \"missing-sky.hdr\"\n", "missing-sky.hdr"),
        ("sky4.toml", "[sky]\nmap = \"sky.png\"\n", "sky.map"),
        ("sky5.toml", &format!("[sky]\nmap = {:?}\nsampling = \"uniform\"\n", clear_sky), "sky.sampling"),
        ("sky6.toml", &format!("[sky]\nmap = {:?}\nscale = -1\n", clear_sky), "sky.scale"),
        ("key.toml", "[[light]]\nkind = \"point\"\nposition = [0, 1, 0]\nintensity = [1, 1, 1]\ncolour = 1\n", "colour"),
    ] {
        let s = Scene::load(scene(name, lights)).unwrap_err().to_string();
        assert!(s.contains(name) && s.contains(key), "{name}: {s}");
    }
    let lit = Scene::load(scene(
        "lit.toml",
        "[sky]\nradiance = [0.5, 0.5, 0.5]\n[[light]]\nkind = \"sun\"\ndirection = [0, 2, 0]\nirradiance = [1, 1, 1]\n",
    ))
    .unwrap();
    assert_eq!(
        lit.lights,
        [shadel_scene::Light::Sun {
            direction: glam::Vec3::Y,
            irradiance: glam::Vec3::ONE,
            angular_diameter_deg: shadel_scene::DEFAULT_SUN_DIAMETER_DEG
        }]
    );
    assert!(lit.sky.is_some() && lit.warnings().is_empty());
    let dark = Scene::load(scene("dark.toml", "")).unwrap();
    let w = dark.warnings();
    assert!(w.len() == 1 && w[0].contains("`dark`") && w[0].contains("black"), "{w:?}");
    assert_eq!(dark.notices(), [format!("warning: {}", w[0])]);
}

#[test]
fn normals_are_read_checked_and_smoothed_by_the_objects_angle() {
    // A vn that is not a number, and one out of range, are errors naming the line.
    let s = obj_err("vn.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 x\nf 1//1 2//1 3//1\n");
    assert!(s.contains("line 4") && s.contains("normal"), "{s}");
    let s = obj_err("vn2.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//2\n");
    assert!(s.contains("normal index 2 out of range"), "{s}");
    // A zero vn is repaired from the face; vn of another length normalized.
    let p = tmp("vn3.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 0\nvn 0 0 5\nf 1//1 2//2 3//2\n");
    let (meshes, _, _) = load_obj(&p).unwrap();
    assert_eq!(meshes[0].normals, vec![glam::Vec3::Z; 3]);
    // smooth_angle per object: checked, and 0 leaves a mesh flat.
    let scene = |name: &str, angle: &str| {
        tmp(
            name,
            &format!(
                "{CAMERA}[[object]]\ngenerator = {{ kind = \"sphere\", resolution = 8 }}\n{angle}"
            ),
        )
    };
    let s = Scene::load(scene("angle.toml", "smooth_angle = 190\n")).unwrap_err().to_string();
    assert!(s.contains("angle.toml") && s.contains("object[0].smooth_angle"), "{s}");
    let flat = Scene::load(scene("flat.toml", "smooth_angle = 0\n")).unwrap();
    assert!(flat.meshes[0].normals.is_empty());
    let smooth = Scene::load(scene("smooth.toml", "")).unwrap();
    let m = &smooth.meshes[0];
    assert_eq!(m.normals.len(), m.positions.len(), "the default angle smooths a sphere");
    let e = Scene::load_with(
        scene("cli.toml", ""),
        &shadel_scene::LoadOptions { smooth_angle: f32::NAN },
    )
    .unwrap_err();
    assert!(e.to_string().contains("smooth angle"), "{e}");
}

#[test]
fn damaged_environment_maps_are_errors_naming_the_file() {
    // Garbage, a truncated map, and a map with a NaN texel (EXR).
    let garbage = tmp("garbage.hdr", "#?RADIANCE\nthis is not a map\n");
    let e = shadel_scene::EnvMap::load(&garbage, 0.0, 1.0).unwrap_err().to_string();
    assert!(e.contains("garbage.hdr"), "{e}");
    let good =
        std::fs::read(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scenes/sky/clear.hdr"))
            .unwrap();
    let cut = tmp("cut.hdr", "");
    std::fs::write(&cut, &good[..good.len() / 2]).unwrap();
    let e = shadel_scene::EnvMap::load(&cut, 0.0, 1.0).unwrap_err().to_string();
    assert!(e.contains("cut.hdr"), "{e}");
    let nan = tmp("nan.exr", "");
    let pixels = |x: usize, y: usize| {
        if (x, y) == (1, 0) {
            (f32::NAN, 0.0, 0.0)
        } else {
            (1.0f32, 1.0f32, 1.0f32)
        }
    };
    exr::prelude::write_rgb_file(&nan, 4, 2, pixels).unwrap();
    let e = shadel_scene::EnvMap::load(&nan, 0.0, 1.0).unwrap_err().to_string();
    assert!(e.contains("nan.exr") && e.contains("texel (1, 0)"), "{e}");
}
