//! Mutated inputs for the property-based tests (`tests/mutated_inputs.rs`: a short run in CI) and
//! their long run (`cargo bench --bench mutated_inputs`): small valid OBJ, glTF, scene and layout
//! files with a few random edits each — bytes deleted, inserted, flipped, lines duplicated,
//! numbers replaced by extreme ones (NaN, ±inf, 1e39, 2^32, …). Every consumer must answer with
//! a value or an error: no panic and no hang; whatever loads plans, bakes and round-trips, and
//! renders finite pixels in the CPU reference.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use shadel::engine::htex::layout_file::checksum;
use shadel::engine::htex::{bake_scene, AtlasConfig, BakedLayout, DensityRule, MeshOptions};
use shadel::engine::reference::{render_path, PathSettings};
use shadel::engine::render::{Method, RenderOptions, RenderPlan};
use shadel::engine::scene::{load_obj, Instance, Scene};

/// A case that takes longer than this counts as a hang.
const HANG: Duration = Duration::from_secs(20);

/// Numbers that break naive code.
const NUMBERS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "-0",
    "1e39",
    "-1e39",
    "1e-39",
    "3.4e38",
    "4294967295",
    "4294967296",
    "2147483648",
    "65536",
    "1e6",
    "0.5",
    "3",
];
/// Fragments that change structure.
const FRAGMENTS: &[&str] = &[
    "\n",
    " ",
    "/",
    "#",
    "f 1 2 3\n",
    "f -1 -2 -3\n",
    "v 0 0 0\n",
    "l 1 2\n",
    "o x\n",
    "[",
    "]",
    "{",
    "}",
    "=",
    "\"",
    ",",
    "[[object]]\n",
    "\u{0}",
    "é",
];

#[derive(Clone, Debug)]
pub enum Edit {
    Delete { at: u32, len: u8 },
    Insert { at: u32, text: &'static str },
    InsertByte { at: u32, byte: u8 },
    Truncate { at: u32 },
    FlipBit { at: u32, bit: u8 },
    DuplicateLine { at: u32 },
    ReplaceNumber { k: u32, with: &'static str },
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<u32>(), 1u8..16).prop_map(|(at, len)| Edit::Delete { at, len }),
        (any::<u32>(), proptest::sample::select(FRAGMENTS))
            .prop_map(|(at, text)| Edit::Insert { at, text }),
        (any::<u32>(), any::<u8>()).prop_map(|(at, byte)| Edit::InsertByte { at, byte }),
        any::<u32>().prop_map(|at| Edit::Truncate { at }),
        (any::<u32>(), 0u8..8).prop_map(|(at, bit)| Edit::FlipBit { at, bit }),
        any::<u32>().prop_map(|at| Edit::DuplicateLine { at }),
        (any::<u32>(), proptest::sample::select(NUMBERS))
            .prop_map(|(k, with)| Edit::ReplaceNumber { k, with }),
        (any::<u32>(), proptest::sample::select(NUMBERS))
            .prop_map(|(k, with)| Edit::ReplaceNumber { k, with }),
    ]
}

/// One to four edits.
pub fn edits() -> impl Strategy<Value = Vec<Edit>> {
    proptest::collection::vec(edit(), 1..=4)
}

/// Byte ranges of the number tokens in `b`.
fn numbers(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let starts = b[i].is_ascii_digit()
            || (b[i] == b'-' && b.get(i + 1).is_some_and(|c| c.is_ascii_digit()));
        if starts && (i == 0 || !b[i - 1].is_ascii_alphanumeric()) {
            let s = i;
            i += 1;
            while i < b.len()
                && (b[i].is_ascii_digit() || matches!(b[i], b'.' | b'e' | b'E' | b'+' | b'-'))
            {
                i += 1;
            }
            out.push((s, i));
        } else {
            i += 1;
        }
    }
    out
}

pub fn apply(seed: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut b = seed.to_vec();
    let at = |a: u32, n: usize| if n == 0 { 0 } else { a as usize % (n + 1) };
    for e in edits {
        match *e {
            Edit::Delete { at: a, len } => {
                let s = at(a, b.len());
                let end = (s + len as usize).min(b.len());
                b.drain(s..end);
            }
            Edit::Insert { at: a, text } => {
                let s = at(a, b.len());
                b.splice(s..s, text.bytes());
            }
            Edit::InsertByte { at: a, byte } => {
                let s = at(a, b.len());
                b.insert(s, byte);
            }
            Edit::Truncate { at: a } => b.truncate(at(a, b.len())),
            Edit::FlipBit { at: a, bit } => {
                if !b.is_empty() {
                    let s = a as usize % b.len();
                    b[s] ^= 1 << bit;
                }
            }
            Edit::DuplicateLine { at: a } => {
                let lines: Vec<usize> = std::iter::once(0)
                    .chain(b.iter().enumerate().filter(|(_, &c)| c == b'\n').map(|(i, _)| i + 1))
                    .filter(|&i| i < b.len())
                    .collect();
                if !lines.is_empty() {
                    let s = lines[a as usize % lines.len()];
                    let e = b[s..].iter().position(|&c| c == b'\n').map_or(b.len(), |p| s + p + 1);
                    let line = b[s..e].to_vec();
                    b.splice(s..s, line);
                }
            }
            Edit::ReplaceNumber { k, with } => {
                let nums = numbers(&b);
                if !nums.is_empty() {
                    let (s, e) = nums[k as usize % nums.len()];
                    b.splice(s..e, with.bytes());
                }
            }
        }
    }
    b
}

pub const OBJ_SEED: &str = "# a cube with texture coordinates and a triangle fan\n\
o cube\n\
v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n\
vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
f 1/1 4/4 3/3 2/2\nf 5/1 6/2 7/3 8/4\nf 1/1 2/2 6/3 5/4\nf 2/1 3/2 7/3 6/4\nf 3/1 4/2 8/3 7/4\nf 4/1 1/2 5/3 8/4\n\
o tri\nv 0 3 0\nv 1 3 0\nv 0 4 0\nf -3 -2 -1\n";

pub const SCENE_SEED: &str = r#"[camera]
eye = [0.0, 1.0, 3.0]
target = [0.0, 0.3, 0.0]
fov_y = 40.0

[render]
size = [32, 32]
frames = 4
bounces = 2

[[object]]
generator = { kind = "plane", resolution = 2 }
scale = 2.0
base_color = [0.8, 0.8, 0.8]

[[object]]
generator = { kind = "sphere", resolution = 6 }
translate = [0.0, 0.5, 0.0]
scale = 0.4
animation = { circle = { center = [0.0, 0.5, 0.0], radius = 0.5, period = 8 } }
texel_density = 64.0

[[object]]
generator = { kind = "plane", resolution = 1 }
rotate_x = 180.0
translate = [0.0, 2.0, 0.0]
scale = 0.5
emission = [10.0, 10.0, 9.0]
"#;

/// Positions (4 × vec3), indices (6 × u32) of a quad, base64 in a data URI.
fn gltf_seed() -> String {
    let positions: [[f32; 3]; 4] =
        [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
    let indices: [u32; 6] = [0, 1, 2, 0, 2, 3];
    let mut bytes: Vec<u8> = bytemuck::cast_slice(&positions).to_vec();
    bytes.extend_from_slice(bytemuck::cast_slice(&indices));
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut b64 = String::new();
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            b64.push(if k <= c.len() { T[(n >> (18 - 6 * k) & 63) as usize] as char } else { '=' });
        }
    }
    format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0, 2]}}],
"nodes": [{{"translation": [0, 1, 0], "children": [1]}}, {{"scale": [2, 2, 2], "mesh": 0}}, {{"translation": [0.5, 0.5, 3], "camera": 0}}],
"cameras": [{{"type": "perspective", "perspective": {{"yfov": 0.7, "znear": 0.01}}}}],
"meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1, "material": 0}}]}}],
"materials": [{{"pbrMetallicRoughness": {{"baseColorFactor": [0.5, 0.25, 1.0, 1.0]}}, "emissiveFactor": [1.0, 0.5, 0.0]}}],
"buffers": [{{"byteLength": 72, "uri": "data:application/octet-stream;base64,{b64}"}}],
"bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": 48}}, {{"buffer": 0, "byteOffset": 48, "byteLength": 24}}],
"accessors": [{{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}},
{{"bufferView": 1, "componentType": 5125, "count": 6, "type": "SCALAR"}}]}}"#
    )
}

/// What a property's cases came to.
#[derive(Default)]
pub struct Outcome {
    pub cases: AtomicUsize,
    /// Inputs that loaded (and went through every later stage).
    pub accepted: AtomicUsize,
    /// Inputs rejected with an error.
    pub rejected: AtomicUsize,
}

impl Outcome {
    fn count(&self, ok: bool) {
        self.cases.fetch_add(1, Ordering::Relaxed);
        if ok { &self.accepted } else { &self.rejected }.fetch_add(1, Ordering::Relaxed);
    }
    pub fn summary(&self) -> String {
        format!(
            "{} cases: {} accepted, {} rejected with an error, 0 panics, 0 hangs",
            self.cases.load(Ordering::Relaxed),
            self.accepted.load(Ordering::Relaxed),
            self.rejected.load(Ordering::Relaxed)
        )
    }
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("shadel-mutate-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// What every loaded scene must survive: the os-htex plan (bake, pool, graph) and the CPU
/// reference at 8×8, 1 spp, with finite pixels.
fn exercise(scene: &Scene) -> Result<(), TestCaseError> {
    let options =
        RenderOptions { width: 16, height: 16, ..RenderOptions::for_scene(scene, Method::OsHtex) };
    if let Ok(plan) = RenderPlan::new(scene, &options) {
        let _ = plan.compile();
    }
    let image = render_path(
        scene,
        &PathSettings { width: 8, height: 8, spp: 1, bounces: 2, seed: 1, frame: 1 },
        |_, _| {},
    );
    prop_assert!(
        image.iter().all(|p| p.iter().all(|c| c.is_finite())),
        "non-finite reference pixel"
    );
    Ok(())
}

fn timed(
    what: &str,
    f: impl FnOnce() -> Result<bool, TestCaseError>,
    outcome: &Outcome,
) -> Result<(), TestCaseError> {
    let t = Instant::now();
    let ok = f()?;
    prop_assert!(t.elapsed() < HANG, "{what}: one case took {:?}", t.elapsed());
    outcome.count(ok);
    Ok(())
}

/// Random cases instead of the fixed sequence the tests use (the long run sets it).
pub static RANDOM: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

fn runner(cases: u32) -> TestRunner {
    let config = Config { cases, failure_persistence: None, ..Config::default() };
    if RANDOM.load(Ordering::Relaxed) {
        TestRunner::new(config)
    } else {
        let rng = proptest::test_runner::TestRng::deterministic_rng(config.rng_algorithm);
        TestRunner::new_with_rng(config, rng)
    }
}

pub fn obj(cases: u32) -> Outcome {
    let outcome = Outcome::default();
    let path = scratch("case.obj");
    runner(cases)
        .run(&edits(), |e| {
            timed(
                "obj",
                || {
                    std::fs::write(&path, apply(OBJ_SEED.as_bytes(), &e)).unwrap();
                    let Ok((meshes, materials, textures)) = load_obj(&path) else {
                        return Ok(false);
                    };
                    let instances = (0..meshes.len() as u32)
                        .map(|m| Instance {
                            mesh: m,
                            transform: glam::Mat4::IDENTITY,
                            texel_density: None,
                        })
                        .collect();
                    let scene = Scene {
                        name: "case".into(),
                        meshes,
                        materials,
                        textures,
                        instances,
                        ..Default::default()
                    };
                    if let Ok(baked) = bake_scene(
                        &scene,
                        &MeshOptions::default(),
                        &AtlasConfig { virtual_extent: 2048, ..Default::default() },
                        DensityRule::PerObject,
                        |_, _, _| {},
                    ) {
                        let again =
                            BakedLayout::from_bytes(&baked.to_bytes(), Path::new("case.htexl"))
                                .map_err(|e| TestCaseError::fail(e.to_string()))?;
                        prop_assert!(again == baked && again.check_scene(&scene).is_ok());
                    }
                    let image = render_path(
                        &scene,
                        &PathSettings {
                            width: 8,
                            height: 8,
                            spp: 1,
                            bounces: 1,
                            seed: 1,
                            frame: 0,
                        },
                        |_, _| {},
                    );
                    prop_assert!(image.iter().all(|p| p.iter().all(|c| c.is_finite())));
                    Ok(true)
                },
                &outcome,
            )
        })
        .unwrap();
    outcome
}

pub fn scene(cases: u32) -> Outcome {
    loaded_scene(cases, "case.toml", SCENE_SEED)
}

pub fn gltf(cases: u32) -> Outcome {
    loaded_scene(cases, "case.gltf", &gltf_seed())
}

/// Mutations of `seed` saved as `file` and read by `Scene::load` (TOML or glTF by extension).
fn loaded_scene(cases: u32, file: &str, seed: &str) -> Outcome {
    let outcome = Outcome::default();
    let path = scratch(file);
    runner(cases)
        .run(&edits(), |e| {
            timed(
                file,
                || {
                    std::fs::write(&path, apply(seed.as_bytes(), &e)).unwrap();
                    let Ok(scene) = Scene::load(&path) else { return Ok(false) };
                    exercise(&scene)?;
                    Ok(true)
                },
                &outcome,
            )
        })
        .unwrap();
    outcome
}

/// Layout files: edits inside the payload with length and checksum recomputed, so the structural
/// checks behind the checksum are what must catch them.
/// A layout file with `edit` applied to its payload behind a recomputed length and checksum (so
/// the edit reaches the parser's validation instead of the checksum).
fn reseal(bytes: &[u8], edit: &[Edit]) -> Vec<u8> {
    const HEADER: usize = 32;
    let payload = apply(&bytes[HEADER..], edit);
    let mut file = bytes[..HEADER].to_vec();
    file[16..24].copy_from_slice(&(payload.len() as u64).to_le_bytes());
    file[24..32].copy_from_slice(&checksum(&payload).to_le_bytes());
    file.extend_from_slice(&payload);
    file
}

pub fn layout(cases: u32) -> Outcome {
    let outcome = Outcome::default();
    let seed_path = scratch("seed.toml");
    std::fs::write(&seed_path, SCENE_SEED).unwrap();
    let scene = Scene::load(&seed_path).unwrap();
    let baked = bake_scene(
        &scene,
        &MeshOptions::default(),
        &AtlasConfig { virtual_extent: 1024, ..Default::default() },
        DensityRule::PerObject,
        |_, _, _| {},
    )
    .unwrap();
    let bytes = baked.to_bytes();
    runner(cases)
        .run(&edits(), |e| {
            timed(
                "layout",
                || {
                    let file = reseal(&bytes, &e);
                    let Ok(layout) = BakedLayout::from_bytes(&file, Path::new("case.htexl")) else {
                        return Ok(false);
                    };
                    if layout.check_scene(&scene).is_err() {
                        return Ok(false);
                    }
                    let mut options = RenderOptions {
                        width: 16,
                        height: 16,
                        ..RenderOptions::for_scene(&scene, Method::OsHtex)
                    };
                    options.os_htex.layout = Some(layout);
                    if let Ok(plan) = RenderPlan::new(&scene, &options) {
                        let _ = plan.compile();
                    }
                    Ok(true)
                },
                &outcome,
            )
        })
        .unwrap();
    outcome
}

/// Mutated UV layout files (edits behind a recomputed checksum): whatever loads and matches the
/// scene plans and compiles without a panic.
pub fn uv_layout(cases: u32) -> Outcome {
    use shadel::engine::os_uv::{UvLayout, UvLayoutOptions};
    let outcome = Outcome::default();
    let seed_path = scratch("seed-uv.toml");
    std::fs::write(&seed_path, SCENE_SEED).unwrap();
    let scene = Scene::load(&seed_path).unwrap();
    let baked = bake_scene(
        &scene,
        &MeshOptions::default(),
        &AtlasConfig { virtual_extent: 1024, ..Default::default() },
        DensityRule::PerObject,
        |_, _, _| {},
    )
    .unwrap();
    let uv = UvLayout::build(
        &scene,
        &baked,
        &UvLayoutOptions { virtual_extent: 1024, ..Default::default() },
        |_, _| {},
    )
    .unwrap();
    let bytes = uv.to_bytes();
    runner(cases)
        .run(&edits(), |e| {
            timed(
                "uv layout",
                || {
                    let file = reseal(&bytes, &e);
                    let Ok(layout) = UvLayout::from_bytes(&file, Path::new("case.uvl")) else {
                        return Ok(false);
                    };
                    if layout.check_scene(&scene).is_err() {
                        return Ok(false);
                    }
                    let mut options = RenderOptions {
                        width: 16,
                        height: 16,
                        ..RenderOptions::for_scene(&scene, Method::OsUv)
                    };
                    options.os_uv.layout = Some(layout);
                    if let Ok(plan) = RenderPlan::new(&scene, &options) {
                        let _ = plan.compile();
                    }
                    Ok(true)
                },
                &outcome,
            )
        })
        .unwrap();
    outcome
}
