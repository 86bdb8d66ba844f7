//! glTF 2.0 loading: external and embedded buffers, node hierarchy transforms, materials
//! (factors, textures, emissive strength, doubleSided), texture coordinates, cameras; and a clear
//! error for a missing buffer.

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};
use shadel_scene::{load_gltf, Scene, SceneError};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shadel-gltf-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn buffer_bytes() -> Vec<u8> {
    let positions: [[f32; 3]; 4] =
        [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
    let uvs: [[f32; 2]; 4] = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let indices: [u32; 6] = [0, 1, 2, 0, 2, 3];
    // Not unit, and one of zero length: the loader normalizes and repairs them.
    let normals: [[f32; 3]; 4] =
        [[0.0, 0.0, 2.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    let mut b = Vec::new();
    b.extend_from_slice(bytemuck_bytes(&positions));
    b.extend_from_slice(bytemuck_bytes(&uvs));
    b.extend_from_slice(bytemuck_bytes(&indices));
    b.extend_from_slice(bytemuck_bytes(&normals));
    b
}

fn bytemuck_bytes<T>(v: &[T]) -> &[u8] {
    unsafe { std::slice::from_raw_parts(v.as_ptr() as *const u8, std::mem::size_of_val(v)) }
}

fn base64(data: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for c in data.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                out.push(T[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn write_gltf(d: &Path, buffer_uri: &str) -> PathBuf {
    let tex =
        image::RgbaImage::from_fn(2, 2, |x, y| image::Rgba([255 * x as u8, 255 * y as u8, 0, 255]));
    tex.save(d.join("tex.png")).unwrap();
    let json = format!(
        r#"{{
  "asset": {{ "version": "2.0" }},
  "extensionsUsed": ["KHR_materials_emissive_strength"],
  "scene": 0,
  "scenes": [{{ "nodes": [0, 2] }}],
  "nodes": [
    {{ "translation": [0, 1, 0], "children": [1] }},
    {{ "scale": [2, 2, 2], "mesh": 0 }},
    {{ "translation": [0.5, 0.5, 3], "camera": 0 }}
  ],
  "cameras": [{{ "type": "perspective", "perspective": {{ "yfov": 0.7, "znear": 0.01 }} }}],
  "meshes": [{{ "name": "quad", "primitives": [{{ "attributes": {{ "POSITION": 0, "TEXCOORD_0": 1, "NORMAL": 3 }}, "indices": 2, "material": 0 }}] }}],
  "materials": [{{
    "name": "glow",
    "pbrMetallicRoughness": {{ "baseColorFactor": [0.5, 0.25, 1.0, 1.0], "baseColorTexture": {{ "index": 0 }}, "metallicFactor": 0.0 }},
    "emissiveFactor": [1.0, 0.5, 0.0],
    "extensions": {{ "KHR_materials_emissive_strength": {{ "emissiveStrength": 4.0 }} }},
    "doubleSided": true
  }}],
  "textures": [{{ "source": 0 }}],
  "images": [{{ "uri": "tex.png" }}],
  "buffers": [{{ "byteLength": 152, "uri": "{buffer_uri}" }}],
  "bufferViews": [
    {{ "buffer": 0, "byteOffset": 0, "byteLength": 48 }},
    {{ "buffer": 0, "byteOffset": 48, "byteLength": 32 }},
    {{ "buffer": 0, "byteOffset": 80, "byteLength": 24 }},
    {{ "buffer": 0, "byteOffset": 104, "byteLength": 48 }}
  ],
  "accessors": [
    {{ "bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0] }},
    {{ "bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2" }},
    {{ "bufferView": 2, "componentType": 5125, "count": 6, "type": "SCALAR" }},
    {{ "bufferView": 3, "componentType": 5126, "count": 4, "type": "VEC3" }}
  ]
}}"#
    );
    let p = d.join("quad.gltf");
    std::fs::write(&p, json).unwrap();
    p
}

fn check(path: &Path) {
    let g = load_gltf(path).unwrap();
    assert_eq!((g.meshes.len(), g.instances.len()), (1, 1));
    let inst = &g.instances[0];
    let world: Vec<Vec3> =
        g.meshes[0].positions.iter().map(|p| inst.transform.transform_point3(*p)).collect();
    assert_eq!(world[2], Vec3::new(2.0, 3.0, 0.0), "parent translation then child scale");
    assert_eq!(g.meshes[0].triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(g.meshes[0].uvs[2], Vec2::new(1.0, 1.0));
    assert_eq!(g.meshes[0].normals, vec![Vec3::Z; 4], "NORMAL normalized, the zero one repaired");
    let m = &g.materials[g.meshes[0].material[0] as usize];
    assert_eq!(m.base_color, Vec3::new(0.5, 0.25, 1.0));
    assert_eq!(m.emission, Vec3::new(4.0, 2.0, 0.0), "emissive factor × strength");
    assert!(m.double_sided);
    let t = &g.textures[m.base_color_texture.unwrap() as usize];
    assert_eq!((t.width, t.height, t.rgba8.len()), (2, 2, 16));
    assert_eq!(&t.rgba8[4..8], &[255, 0, 0, 255], "texel (1, 0)");
    let cam = g.camera.unwrap();
    assert_eq!(cam.eye, Vec3::new(0.5, 0.5, 3.0));
    assert!((cam.fov_y_deg - 0.7f32.to_degrees()).abs() < 1e-4);
    assert!((cam.target - cam.eye).normalize().dot(Vec3::NEG_Z) > 0.999);
}

#[test]
fn external_buffer() {
    let d = dir("external");
    std::fs::write(d.join("quad.bin"), buffer_bytes()).unwrap();
    check(&write_gltf(&d, "quad.bin"));
}

#[test]
fn embedded_buffer() {
    let d = dir("embedded");
    check(&write_gltf(
        &d,
        &format!("data:application/octet-stream;base64,{}", base64(&buffer_bytes())),
    ));
}

#[test]
fn gltf_as_a_scene_and_inside_a_scene() {
    let d = dir("scene");
    std::fs::write(d.join("quad.bin"), buffer_bytes()).unwrap();
    let path = write_gltf(&d, "quad.bin");
    let s = Scene::load(&path).unwrap();
    assert_eq!(s.instances.len(), 1);
    assert_eq!(s.camera.eye, Vec3::new(0.5, 0.5, 3.0));
    std::fs::write(d.join("s.toml"), "[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\nfov_y = 40\n[[object]]\nmesh = \"quad.gltf\"\ntranslate = [10, 0, 0]\n[[object]]\nmesh = \"quad.gltf\"\n").unwrap();
    let s = Scene::load(d.join("s.toml")).unwrap();
    assert_eq!((s.instances.len(), s.materials.len(), s.textures.len()), (2, 4, 2));
    let p = s.instances[0].transform.transform_point3(Vec3::ZERO);
    assert_eq!(p, Vec3::new(10.0, 1.0, 0.0));
    // The second copy's material points at its own texture.
    let m1 = &s.materials[s.meshes[1].material[0] as usize];
    assert_eq!(m1.base_color_texture, Some(1));
}

#[test]
fn missing_buffer_is_named() {
    let d = dir("missing");
    let path = write_gltf(&d, "gone.bin");
    let e = load_gltf(&path).err().unwrap();
    let s = e.to_string();
    assert!(matches!(e, SceneError::Invalid { .. }));
    assert!(s.contains("quad.gltf") && s.contains("buffer 0") && s.contains("gone.bin"), "{s}");
}

#[test]
fn node_cycles_and_bad_cameras_are_errors_not_hangs() {
    let d = dir("cycle");
    let good = write_gltf(&d, "quad.bin");
    std::fs::write(d.join("quad.bin"), buffer_bytes()).unwrap();
    let json = std::fs::read_to_string(&good).unwrap();
    let cycle = d.join("cycle.gltf");
    std::fs::write(
        &cycle,
        json.replace(
            r#"{ "scale": [2, 2, 2], "mesh": 0 }"#,
            r#"{ "scale": [2, 2, 2], "mesh": 0, "children": [0] }"#,
        ),
    )
    .unwrap();
    let e = load_gltf(&cycle).err().expect("a cycle must be an error").to_string();
    assert!(e.contains("cycle.gltf") && e.contains("node") && e.contains("cycle"), "{e}");
    let camera = d.join("camera.gltf");
    std::fs::write(&camera, json.replace(r#""yfov": 0.7"#, r#""yfov": 0.0"#)).unwrap();
    let e = load_gltf(&camera).err().expect("yfov 0 must be an error").to_string();
    assert!(e.contains("camera 0") && e.contains("yfov"), "{e}");
}

/// An accessor or buffer view reaching past the data is named as such (the reader alone would
/// just yield nothing, read as "no POSITION attribute").
#[test]
fn accessor_past_the_buffer_is_named() {
    let d = dir("past");
    let good = write_gltf(&d, "quad.bin");
    std::fs::write(d.join("quad.bin"), buffer_bytes()).unwrap();
    let json = std::fs::read_to_string(&good).unwrap();
    let count = d.join("count.gltf");
    std::fs::write(
        &count,
        json.replace(r#""count": 4, "type": "VEC3""#, r#""count": 40, "type": "VEC3""#),
    )
    .unwrap();
    let e = load_gltf(&count).err().expect("must fail").to_string();
    assert!(
        e.contains("count.gltf")
            && e.contains("POSITION")
            && e.contains("accessor 0")
            && e.contains("buffer view 0"),
        "{e}"
    );
    let view = d.join("view.gltf");
    std::fs::write(
        &view,
        json.replace(
            r#"{ "buffer": 0, "byteOffset": 80, "byteLength": 24 }"#,
            r#"{ "buffer": 0, "byteOffset": 136, "byteLength": 24 }"#,
        ),
    )
    .unwrap();
    let e = load_gltf(&view).err().expect("must fail").to_string();
    assert!(e.contains("view.gltf") && e.contains("indices") && e.contains("buffer view 2"), "{e}");
}

/// Accessor references the glTF library itself would panic on: a POSITION index past the
/// accessor list (its validation indexes first), indices that are not scalar integers.
#[test]
fn bad_accessor_references_are_errors_not_panics() {
    let d = dir("refs");
    let good = write_gltf(&d, "quad.bin");
    std::fs::write(d.join("quad.bin"), buffer_bytes()).unwrap();
    let json = std::fs::read_to_string(&good).unwrap();
    let missing = d.join("missing.gltf");
    std::fs::write(&missing, json.replace(r#""POSITION": 0"#, r#""POSITION": 7"#)).unwrap();
    let e = load_gltf(&missing).err().expect("must fail").to_string();
    assert!(e.contains("missing.gltf") && e.contains("accessor 7"), "{e}");
    let kind = d.join("kind.gltf");
    std::fs::write(&kind, json.replace(r#""indices": 2"#, r#""indices": 0"#)).unwrap();
    let e = load_gltf(&kind).err().expect("must fail").to_string();
    assert!(e.contains("kind.gltf") && e.contains("indices") && e.contains("Vec3"), "{e}");
    let empty = d.join("empty.gltf");
    std::fs::write(
        &empty,
        json.replace(r#""count": 6, "type": "SCALAR""#, r#""count": 0, "type": "SCALAR""#),
    )
    .unwrap();
    let e = load_gltf(&empty).err().expect("must fail").to_string();
    assert!(e.contains("empty.gltf") && e.contains("no elements"), "{e}");
}

#[test]
fn a_gltf_without_lights_gets_the_default_sky_and_says_so() {
    let d = dir("unlit");
    std::fs::write(d.join("quad.bin"), buffer_bytes()).unwrap();
    let path = write_gltf(&d, "quad.bin");
    let json =
        std::fs::read_to_string(&path).unwrap().replace("[1.0, 0.5, 0.0]", "[0.0, 0.0, 0.0]");
    std::fs::write(&path, json).unwrap();
    let s = Scene::load(&path).unwrap();
    assert_eq!(s.sky, Some(shadel_scene::Sky::constant(shadel_scene::DEFAULT_SKY_RADIANCE)));
    assert!(s.notes.len() == 1 && s.notes[0].contains("quad.gltf") && s.notes[0].contains("sky"));
    assert!(s.warnings().is_empty());
    // Inside a scene file the scene decides its lights: none, so a warning and no sky.
    std::fs::write(d.join("s.toml"), "[camera]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\nfov_y = 40\n[[object]]\nmesh = \"quad.gltf\"\n").unwrap();
    let s = Scene::load(d.join("s.toml")).unwrap();
    assert!(s.sky.is_none() && s.notes.is_empty() && s.warnings().len() == 1);
}

#[test]
fn khr_lights_punctual_become_suns_point_and_spot_lights() {
    let d = dir("punctual");
    std::fs::write(d.join("quad.bin"), buffer_bytes()).unwrap();
    let path = write_gltf(&d, "quad.bin");
    let json = std::fs::read_to_string(&path)
        .unwrap()
        .replace(
            r#""extensionsUsed": ["KHR_materials_emissive_strength"],"#,
            r#""extensionsUsed": ["KHR_materials_emissive_strength", "KHR_lights_punctual"],
  "extensions": { "KHR_lights_punctual": { "lights": [
    { "type": "directional", "color": [1.0, 0.5, 0.25], "intensity": 2.0 },
    { "type": "point", "intensity": 3.0 },
    { "type": "spot", "spot": { "outerConeAngle": 0.5 } }
  ] } },"#,
        )
        .replace(r#""nodes": [0, 2] }"#, r#""nodes": [0, 2, 3, 4, 5] }"#)
        .replace(
            r#"{ "translation": [0.5, 0.5, 3], "camera": 0 }"#,
            r#"{ "translation": [0.5, 0.5, 3], "camera": 0 },
    { "rotation": [-0.7071068, 0, 0, 0.7071068], "extensions": { "KHR_lights_punctual": { "light": 0 } } },
    { "translation": [1, 2, 3], "extensions": { "KHR_lights_punctual": { "light": 1 } } },
    { "extensions": { "KHR_lights_punctual": { "light": 2 } } }"#,
        );
    std::fs::write(&path, json).unwrap();
    let s = Scene::load(&path).unwrap();
    // Nodes are walked depth first from the last root: find each kind.
    let mut lights = s.lights.clone();
    lights.sort_by_key(|l| match l {
        shadel_scene::Light::Sun { .. } => 0,
        shadel_scene::Light::Point { .. } => 1,
        shadel_scene::Light::Spot { .. } => 2,
    });
    let [shadel_scene::Light::Sun { direction, irradiance, .. }, shadel_scene::Light::Point { position, intensity }, shadel_scene::Light::Spot { direction: axis, inner_angle_deg, outer_angle_deg, .. }] =
        lights[..]
    else {
        panic!("{:?}", s.lights)
    };
    // A spot shines down its node's −z; glTF's default inner angle is 0.
    assert_eq!((axis, inner_angle_deg), (Vec3::NEG_Z, 0.0));
    assert!((outer_angle_deg - 0.5f32.to_degrees()).abs() < 1e-4);
    // Rotated −90° about x, the light's −z shines down −y: the sun is straight up.
    assert!((direction - Vec3::Y).length() < 1e-5, "{direction}");
    assert_eq!(irradiance, Vec3::new(2.0, 1.0, 0.5));
    assert_eq!((position, intensity), (Vec3::new(1.0, 2.0, 3.0), Vec3::splat(3.0)));
    assert!(s.sky.is_none(), "a glTF with lights gets no default sky");
}

/// What the diffuse model leaves out of a material is said once per material, naming the file
/// and the material: glTF's default metallicFactor is 1, so a material that leaves it out warns.
#[test]
fn ignored_material_features_are_warned_once_per_material() {
    let d = dir("pbr");
    std::fs::write(d.join("quad.bin"), buffer_bytes()).unwrap();
    let path = write_gltf(&d, "quad.bin");
    let json = std::fs::read_to_string(&path).unwrap().replace(
        r#""metallicFactor": 0.0 }"#,
        r#""metallicRoughnessTexture": { "index": 0 } }, "normalTexture": { "index": 0 }, "alphaMode": "MASK""#,
    );
    std::fs::write(&path, json).unwrap();
    let g = load_gltf(&path).unwrap();
    assert_eq!(g.warnings.len(), 1, "{:?}", g.warnings);
    let w = &g.warnings[0];
    for what in [
        "quad.gltf",
        "`glow`",
        "metallicFactor 1",
        "metallicRoughnessTexture",
        "normalTexture",
        "alphaMode Mask",
    ] {
        assert!(w.contains(what), "{what} missing from {w}");
    }
    // A scene of it says so among its warnings.
    let s = Scene::load(&path).unwrap();
    assert!(s.warnings().iter().any(|x| x.contains("normalTexture")), "{:?}", s.warnings());
}
