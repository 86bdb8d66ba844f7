//! The parallel OBJ parser gives what tobj gives (`triangulate`, `single_index`, line and point
//! elements removed) on random files: objects, groups and material changes split meshes the same
//! way, vertices are numbered the same, relative and absolute indices, `v/vt/vn` forms, polygons,
//! homogeneous weights and chunk boundaries (files larger than one chunk) included.

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};
use shadel_scene::load_obj;

/// A small deterministic generator (no dependency): xorshift64*.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn chance(&mut self, p: f64) -> bool {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 <= p
    }
}

/// A random OBJ file and its MTL library; `big` makes it span many parser chunks.
fn random_obj(rng: &mut Rng, dir: &Path, big: bool) -> PathBuf {
    std::fs::write(dir.join("lib.mtl"), "newmtl red\nKd 1 0 0\nnewmtl lamp\nKd 1 1 1\nKe 4 4 4\n")
        .unwrap();
    let mut text = String::from("# random\nmtllib lib.mtl\n");
    let (mut v, mut vt, mut vn) = (0i64, 0i64, 0i64);
    let statements = if big { 60_000 } else { 40 + rng.below(200) };
    let with_vt = rng.chance(0.6);
    let with_vn = rng.chance(0.5);
    for _ in 0..statements {
        match rng.below(20) {
            0..=6 => {
                let c = [0, 1, 2].map(|_| rng.below(9) as f32 * 0.25 - 1.0);
                if rng.chance(0.1) {
                    text += &format!("v {} {} {} 2\n", c[0], c[1], c[2]);
                } else {
                    text += &format!("v {} {} {}\n", c[0], c[1], c[2]);
                }
                v += 1;
            }
            7..=8 if with_vt => {
                text +=
                    &format!("vt {} {}\n", rng.below(5) as f32 * 0.25, rng.below(5) as f32 * 0.25);
                vt += 1;
            }
            9 if with_vn => {
                text += "vn 0 0 1\n";
                vn += 1;
            }
            10..=15 if v >= 3 => {
                let corners = if rng.chance(0.7) { 3 } else { 4 + rng.below(3) };
                text += "f";
                for _ in 0..corners {
                    // A small pool of recent vertices, so corners repeat and faces share edges.
                    let pick = |rng: &mut Rng, count: i64| {
                        let back = rng.below(count.min(12) as u64) as i64;
                        if rng.chance(0.3) {
                            -(back + 1)
                        } else {
                            count - back
                        }
                    };
                    let i = pick(rng, v);
                    let t = (with_vt && vt > 0).then(|| pick(rng, vt));
                    let n = (with_vn && vn > 0).then(|| pick(rng, vn));
                    text += &match (t, n) {
                        (None, None) => format!(" {i}"),
                        (Some(t), None) => format!(" {i}/{t}"),
                        (None, Some(n)) => format!(" {i}//{n}"),
                        (Some(t), Some(n)) => format!(" {i}/{t}/{n}"),
                    };
                }
                text += "\n";
            }
            16 => {
                text +=
                    &format!("{} part{}\n", if rng.chance(0.5) { "o" } else { "g" }, rng.below(4))
            }
            17 => {
                text += ["usemtl red\n", "usemtl lamp\n", "usemtl missing\n"][rng.below(3) as usize]
            }
            18 if v >= 2 => text += "l 1 2\n",
            _ => text += "s off\n",
        }
    }
    let path = dir.join("random.obj");
    std::fs::write(&path, text).unwrap();
    path
}

/// What tobj makes of the same file, in the loader's terms: (name, material, positions,
/// triangles, uvs) per non-empty mesh.
type Reference = Vec<(String, Option<usize>, Vec<Vec3>, Vec<[u32; 3]>, Vec<Vec2>)>;

fn tobj_reference(path: &Path) -> Reference {
    let text = std::fs::read_to_string(path).unwrap();
    let text: String = text
        .lines()
        .filter(|l| !matches!(l.split_whitespace().next(), Some("l") | Some("p")))
        .map(|l| format!("{l}\n"))
        .collect();
    let dir = path.parent().unwrap().to_path_buf();
    let options = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    let (models, _) =
        tobj::load_obj_buf(&mut text.as_bytes(), &options, |m| tobj::load_mtl(dir.join(m)))
            .unwrap();
    models
        .into_iter()
        .filter(|m| !m.mesh.indices.is_empty())
        .map(|m| {
            let m_positions: Vec<Vec3> =
                m.mesh.positions.chunks_exact(3).map(Vec3::from_slice).collect();
            let uvs = if m.mesh.texcoords.len() == 2 * m_positions.len() {
                m.mesh.texcoords.chunks_exact(2).map(|t| Vec2::new(t[0], 1.0 - t[1])).collect()
            } else {
                Vec::new()
            };
            (
                m.name,
                m.mesh.material_id,
                m_positions,
                m.mesh.indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
                uvs,
            )
        })
        .collect()
}

fn compare(path: &Path) {
    let reference = tobj_reference(path);
    let (meshes, materials, _) = load_obj(path).unwrap();
    assert_eq!(meshes.len(), reference.len(), "{}: mesh count", path.display());
    let default = materials.len() as u32 - 1;
    for (m, (name, material, positions, triangles, uvs)) in meshes.iter().zip(&reference) {
        assert_eq!(&m.name, name);
        assert_eq!(
            m.material[0],
            material.map(|i| i as u32).unwrap_or(default),
            "mesh `{name}` material"
        );
        assert_eq!(&m.positions, positions, "mesh `{name}` positions");
        assert_eq!(&m.triangles, triangles, "mesh `{name}` triangles");
        assert_eq!(&m.uvs, uvs, "mesh `{name}` uvs");
    }
}

#[test]
fn parser_matches_tobj_on_random_files() {
    let dir = std::env::temp_dir().join(format!("shadel-obj-parser-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for case in 0..300 {
        let path = random_obj(&mut rng, &dir, case % 100 == 0);
        compare(&path);
    }
    std::fs::remove_dir_all(&dir).ok();
}
