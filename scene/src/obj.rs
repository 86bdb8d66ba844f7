//! Wavefront OBJ + MTL loading: one [`Mesh`] per OBJ object or group (and per material change
//! inside one), with Kd and Ke materials from the MTL files (read through tobj).
//!
//! The OBJ text is parsed in parallel: it is cut into chunks of whole lines, a first pass counts
//! each chunk's `v`/`vt`/`vn` statements (so relative indices resolve without a second look), a
//! second parses every chunk, and the meshes are assembled in file order. The result is what
//! tobj gives with `triangulate` and `single_index` (a vertex per distinct `v/vt/vn` corner,
//! numbered by first use within its mesh; polygons fan-triangulated), which a test checks on
//! random files. Line and point elements are skipped with a warning; a malformed statement, a
//! face with fewer than 3 corners and an index that does not name an earlier element are errors
//! naming the line.

use std::path::Path;

use glam::{Vec2, Vec3};
use rayon::prelude::*;

use super::{Material, Mesh, SceneError, Texture};
use crate::hashing::FastMap;

/// Meshes (one per OBJ object or group), the materials they index and the textures those use.
pub type ObjContent = (Vec<Mesh>, Vec<Material>, Vec<Texture>);

/// An absent `vt` or `vn` in a corner.
const ABSENT: u32 = u32::MAX;

/// The mesh name of faces before any `o` or `g` (tobj's).
const UNNAMED: &str = "unnamed_object";

/// Loads an OBJ file into meshes (one per object/group), the materials they index and the
/// textures those use.
///
/// ```
/// let dir = std::env::temp_dir().join(format!("shadel-obj-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// let path = dir.join("quad.obj");
/// std::fs::write(&path, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\no quad\nf 1 2 3 4\n").unwrap();
/// let (meshes, _materials, _textures) = shadel_scene::load_obj(&path).unwrap();
/// assert_eq!((meshes[0].name.as_str(), meshes[0].triangles.len()), ("quad", 2));
/// ```
pub fn load_obj(path: &Path) -> Result<ObjContent, SceneError> {
    if !path.exists() {
        return Err(SceneError::Io {
            path: path.into(),
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
        });
    }
    let bytes =
        std::fs::read(path).map_err(|source| SceneError::Io { path: path.into(), source })?;
    // A stray non-UTF-8 byte (a Latin-1 comment, a name) must not fail the whole file. (The
    // strict check first: it is several times faster than the lossy one on valid text.)
    let text = match std::str::from_utf8(&bytes) {
        Ok(text) => std::borrow::Cow::Borrowed(text),
        Err(_) => String::from_utf8_lossy(&bytes),
    };
    let parse_error = |(line, what): (usize, String)| SceneError::Parse {
        path: path.into(),
        message: format!("line {line}: {what}"),
    };
    let chunks = parse_chunks(&text).map_err(parse_error)?;
    let skipped: usize = chunks.iter().map(|c| c.skipped).sum();
    if skipped > 0 {
        log::warn!(
            "{}: {skipped} line or point elements (`l`, `p`) ignored: only faces are shaded",
            path.display()
        );
    }

    // Materials and mesh boundaries, in file order: `usemtl` sees the libraries loaded before it.
    let dir = path.parent().unwrap_or(Path::new("."));
    let mut library = MaterialLibrary::default();
    let mut models: Vec<Model> = Vec::new();
    let mut current = Model { name: UNNAMED.into(), material: None, spans: Vec::new() };
    for (ci, chunk) in chunks.iter().enumerate() {
        let mut cursor = 0;
        for (at, event) in &chunk.events {
            if *at > cursor {
                current.spans.push((ci, cursor..*at));
                cursor = *at;
            }
            match event {
                Event::Object(name) => {
                    if current.has_faces() {
                        models.push(current.split());
                    }
                    current.name = if name.is_empty() { UNNAMED.into() } else { name.to_string() };
                }
                Event::UseMtl(name) => {
                    let material = library.index.get(*name).copied();
                    if material.is_none() {
                        log::warn!("{}: object `{}` uses material `{name}`, which no loaded library defines", path.display(), current.name);
                    }
                    if material != current.material && current.has_faces() {
                        models.push(current.split());
                    }
                    current.material = material;
                }
                Event::MtlLib(file) => library.load(&dir.join(file)),
            }
        }
        let faces = chunk.face_ends.len();
        if faces > cursor {
            current.spans.push((ci, cursor..faces));
        }
    }
    if current.has_faces() {
        models.push(current);
    }
    if let (true, Some(e)) = (library.materials.is_empty(), &library.error) {
        log::warn!("{}: materials not loaded ({e}); using the default material", path.display());
    }

    let mut textures: Vec<Texture> = Vec::new();
    let mut out_materials: Vec<Material> = Vec::with_capacity(library.materials.len() + 1);
    for m in &library.materials {
        let emission = match m.emissive {
            Some(e) if e.iter().all(|c| c.is_finite()) => Vec3::from(e),
            Some(e) => {
                return Err(SceneError::Invalid {
                    path: path.into(),
                    element: format!("material `{}` Ke", m.name),
                    message: format!("{e:?} is not finite"),
                })
            }
            None => Vec3::ZERO,
        };
        let base_color_texture = match &m.diffuse_texture {
            Some(file) => {
                textures.push(Texture::load(&dir.join(file))?);
                Some(textures.len() as u32 - 1)
            }
            None => None,
        };
        out_materials.push(Material {
            name: m.name.clone(),
            base_color: m.diffuse.map(Vec3::from).unwrap_or(Vec3::splat(0.8)),
            emission,
            double_sided: false,
            base_color_texture,
            emission_texture: None,
        });
    }
    let default_material = out_materials.len() as u32;
    out_materials.push(Material::default());

    let positions: Vec<&[Vec3]> = chunks.iter().map(|c| c.positions.as_slice()).collect();
    let texcoords: Vec<&[Vec2]> = chunks.iter().map(|c| c.texcoords.as_slice()).collect();
    let normals: Vec<&[Vec3]> = chunks.iter().map(|c| c.normals.as_slice()).collect();
    let (positions, texcoords) = (Concat::new(&positions), Concat::new(&texcoords));
    let normals = Concat::new(&normals);
    let meshes: Vec<Mesh> = models
        .par_iter()
        .map(|model| {
            let material = model
                .material
                .map(|id| id as u32)
                .filter(|&id| id < default_material)
                .unwrap_or(default_material);
            let mut mesh = model.mesh(&chunks, &positions, &texcoords, &normals, material);
            let element = format!("mesh `{}`", mesh.name);
            crate::normals::repair_with_warning(&mut mesh, path, &element, "normals (`vn`)");
            mesh.validate(path)?;
            Ok(mesh)
        })
        .collect::<Result<_, SceneError>>()?;
    if meshes.is_empty() {
        return Err(SceneError::Invalid {
            path: path.into(),
            element: "mesh".into(),
            message: "contains no faces".into(),
        });
    }
    Ok((meshes, out_materials, textures))
}

/// The MTL libraries named so far, merged in order (tobj's rules: a later definition of a name
/// wins; a library that fails to load is remembered and reported only if none loaded).
#[derive(Default)]
struct MaterialLibrary {
    materials: Vec<tobj::Material>,
    index: FastMap<String, usize>,
    error: Option<tobj::LoadError>,
}

impl MaterialLibrary {
    fn load(&mut self, file: &Path) {
        match tobj::load_mtl(file) {
            Ok((materials, names)) => {
                let offset = self.materials.len();
                self.materials.extend(materials);
                self.index.extend(names.into_iter().map(|(name, i)| (name, i + offset)));
            }
            Err(e) => self.error = Some(e),
        }
    }
}

/// One output mesh: a name, a material and the runs of faces (chunk, face range) it holds.
struct Model {
    name: String,
    material: Option<usize>,
    spans: Vec<(usize, std::ops::Range<usize>)>,
}

impl Model {
    fn has_faces(&self) -> bool {
        !self.spans.is_empty()
    }

    /// This model, and a new empty one with the same name and material in its place.
    fn split(&mut self) -> Model {
        let next = Model { name: self.name.clone(), material: self.material, spans: Vec::new() };
        std::mem::replace(self, next)
    }

    /// The mesh: one vertex per distinct (v, vt, vn) corner in order of first use, polygons as
    /// fans (a, b, c), (a, c, d), ….
    fn mesh(
        &self,
        chunks: &[Chunk],
        positions: &Concat<Vec3>,
        texcoords: &Concat<Vec2>,
        normals: &Concat<Vec3>,
        material: u32,
    ) -> Mesh {
        let corners_total: usize =
            self.spans.iter().map(|(c, r)| chunks[*c].corner_range(r.clone()).len()).sum();
        // Most corners are told apart by their position index alone: a dense table by `v` when
        // the mesh uses a good share of the file's positions, a map for the rest.
        let dense = corners_total.saturating_mul(4) >= positions.len();
        let mut first_by_v: Vec<u32> =
            if dense { vec![ABSENT; positions.len()] } else { Vec::new() };
        let mut others: FastMap<[u32; 3], u32> = FastMap::default();
        let mut vertices: Vec<[u32; 3]> = Vec::new();
        let mut triangles: Vec<[u32; 3]> = Vec::with_capacity(corners_total);
        let mut add = |corner: [u32; 3]| -> u32 {
            if dense {
                let first = first_by_v[corner[0] as usize];
                if first == ABSENT {
                    first_by_v[corner[0] as usize] = vertices.len() as u32;
                    vertices.push(corner);
                    return vertices.len() as u32 - 1;
                }
                if vertices[first as usize] == corner {
                    return first;
                }
            }
            *others.entry(corner).or_insert_with(|| {
                vertices.push(corner);
                vertices.len() as u32 - 1
            })
        };
        for (c, faces) in &self.spans {
            let chunk = &chunks[*c];
            for f in faces.clone() {
                let corners = &chunk.corners[chunk.corner_range(f..f + 1)];
                for k in 1..corners.len() - 1 {
                    let a = add(corners[0]);
                    let b = add(corners[k]);
                    let c = add(corners[k + 1]);
                    triangles.push([a, b, c]);
                }
            }
        }
        let mesh_positions: Vec<Vec3> = vertices.iter().map(|v| positions.get(v[0])).collect();
        // OBJ's v runs up; images' rows run down. Texture coordinates only when every vertex has one.
        let uvs: Vec<Vec2> = if vertices.iter().all(|v| v[1] != ABSENT) {
            vertices
                .iter()
                .map(|v| texcoords.get(v[1]))
                .map(|t| Vec2::new(t.x, 1.0 - t.y))
                .collect()
        } else {
            Vec::new()
        };
        // Normals likewise only when every corner names one (else the smoothing angle decides).
        let normals: Vec<Vec3> = if vertices.iter().all(|v| v[2] != ABSENT) {
            vertices.iter().map(|v| normals.get(v[2])).collect()
        } else {
            Vec::new()
        };
        Mesh {
            name: self.name.clone(),
            normals,
            material: vec![material; triangles.len()],
            positions: mesh_positions,
            triangles,
            uvs,
        }
    }
}

/// Chunk-local arrays read as one, indexed globally.
struct Concat<'a, T> {
    parts: &'a [&'a [T]],
    /// Global index of each part's first element, and the total last.
    starts: Vec<usize>,
}

impl<'a, T: Copy> Concat<'a, T> {
    fn new(parts: &'a [&'a [T]]) -> Self {
        let mut starts = Vec::with_capacity(parts.len() + 1);
        let mut n = 0;
        for p in parts {
            starts.push(n);
            n += p.len();
        }
        starts.push(n);
        Concat { parts, starts }
    }
    fn len(&self) -> usize {
        *self.starts.last().unwrap()
    }
    fn get(&self, i: u32) -> T {
        let part = self.starts.partition_point(|&s| s <= i as usize) - 1;
        self.parts[part][i as usize - self.starts[part]]
    }
}

/// Statements that change how later faces are grouped, at the face count they follow.
enum Event<'a> {
    Object(&'a str),
    UseMtl(&'a str),
    MtlLib(&'a str),
}

/// What one chunk of lines holds; indices in `corners` are global and 0-based.
#[derive(Default)]
struct Chunk<'a> {
    positions: Vec<Vec3>,
    texcoords: Vec<Vec2>,
    normals: Vec<Vec3>,
    /// (v, vt, vn) of every face corner, in order.
    corners: Vec<[u32; 3]>,
    /// End of each face's corners in `corners`.
    face_ends: Vec<u32>,
    events: Vec<(usize, Event<'a>)>,
    skipped: usize,
}

impl Chunk<'_> {
    fn corner_range(&self, faces: std::ops::Range<usize>) -> std::ops::Range<usize> {
        let start = if faces.start == 0 { 0 } else { self.face_ends[faces.start - 1] as usize };
        start..self.face_ends[faces.end - 1] as usize
    }
}

/// How many of each element a chunk defines, and its lines (and faces, to size its arrays).
#[derive(Clone, Copy, Default)]
struct Counts {
    lines: usize,
    v: usize,
    vt: usize,
    vn: usize,
    f: usize,
}

/// Cuts `text` into chunks of whole lines (a few per core) and parses them in parallel; the
/// error is the first bad line of the file.
fn parse_chunks(text: &str) -> Result<Vec<Chunk<'_>>, (usize, String)> {
    let pieces = split_lines(text, 8 * rayon::current_num_threads());
    let counts: Vec<Counts> =
        pieces.par_iter().map(|piece| count_piece(piece.as_bytes())).collect();
    let mut before = Vec::with_capacity(counts.len());
    let mut total = Counts::default();
    for c in &counts {
        before.push(total);
        total = Counts {
            lines: total.lines + c.lines,
            v: total.v + c.v,
            vt: total.vt + c.vt,
            vn: total.vn + c.vn,
            f: total.f + c.f,
        };
    }
    pieces
        .par_iter()
        .zip(before)
        .zip(counts)
        .map(|((piece, start), own)| parse_chunk(piece, start, own))
        .collect()
}

/// The lines of `piece` (as `str::lines` counts them) and how many of them define a position,
/// a texture coordinate, a normal and a face: a byte scan, as the parse's first pass over the file.
fn count_piece(piece: &[u8]) -> Counts {
    let mut c = Counts::default();
    let ws = |b: u8| b.is_ascii_whitespace();
    for line in piece.split(|&b| b == b'\n') {
        c.lines += 1;
        // The keyword: the first word, ended by whitespace or the line's end.
        let Some(at) = line.iter().position(|&b| !ws(b)) else { continue };
        let word = &line[at..];
        let ends = |k: usize| word.get(k).is_none_or(|&b| ws(b));
        match (word[0], word.get(1)) {
            (b'v', _) if ends(1) => c.v += 1,
            (b'v', Some(b't')) if ends(2) => c.vt += 1,
            (b'v', Some(b'n')) if ends(2) => c.vn += 1,
            (b'f', _) if ends(1) => c.f += 1,
            _ => {}
        }
    }
    // `split` yields an empty piece after a final line break; `lines` does not count it.
    if piece.last() == Some(&b'\n') {
        c.lines -= 1;
    }
    c
}

/// `text` in about `n` pieces, each ending at a line break.
fn split_lines(text: &str, n: usize) -> Vec<&str> {
    let target = (text.len() / n.max(1)).max(1 << 16);
    let mut pieces = Vec::new();
    let mut rest = text;
    while !rest.is_empty() {
        let cut = if rest.len() <= target {
            rest.len()
        } else {
            rest[target..].find('\n').map_or(rest.len(), |i| target + i + 1)
        };
        pieces.push(&rest[..cut]);
        rest = &rest[cut..];
    }
    pieces
}

/// Parses one piece of the file; `start` counts what came before it, `own` what it holds (its
/// arrays are sized once, as triangles where faces have more corners).
fn parse_chunk(text: &str, start: Counts, own: Counts) -> Result<Chunk<'_>, (usize, String)> {
    let mut chunk = Chunk {
        positions: Vec::with_capacity(own.v),
        texcoords: Vec::with_capacity(own.vt),
        normals: Vec::with_capacity(own.vn),
        corners: Vec::with_capacity(3 * own.f),
        face_ends: Vec::with_capacity(own.f),
        ..Default::default()
    };
    for (n, line) in text.lines().enumerate() {
        let number = start.lines + n + 1;
        let fail = |what: String| Err((number, what));
        let mut words = line.split_ascii_whitespace();
        let Some(kw) = words.next() else { continue };
        // The rest of the line after the keyword (names and file names may hold spaces).
        let rest = || line.trim_start_matches(|c: char| c.is_ascii_whitespace())[kw.len()..].trim();
        match kw {
            "v" => {
                let mut xyz = [0f32; 3];
                for c in &mut xyz {
                    match words.next().map(str::parse::<f32>) {
                        Some(Ok(x)) => *c = x,
                        _ => return fail(format!("vertex `{}` needs three numbers", line.trim())),
                    }
                }
                let p = Vec3::from_array(xyz);
                let first_extra = words.next();
                // x y z, x y z w (homogeneous) or x y z r g b (the colour is not used).
                let p = match (first_extra, words.count()) {
                    (None, _) | (Some(_), 2) => p,
                    (Some(w), 0) => match w.parse::<f32>() {
                        Ok(w) if w != 0.0 => p / w,
                        _ => {
                            return fail(format!(
                                "vertex `{}`: the weight must be a non-zero number",
                                line.trim()
                            ))
                        }
                    },
                    _ => {
                        return fail(format!(
                            "vertex `{}`: expected x y z, x y z w or x y z r g b",
                            line.trim()
                        ))
                    }
                };
                chunk.positions.push(p);
            }
            "vt" => {
                let mut uv = words.take(2).map(|w| w.parse::<f32>());
                match (uv.next(), uv.next()) {
                    (Some(Ok(u)), Some(Ok(v))) => chunk.texcoords.push(Vec2::new(u, v)),
                    _ => {
                        return fail(format!(
                            "texture coordinate `{}` needs two numbers",
                            line.trim()
                        ))
                    }
                }
            }
            "vn" => {
                let mut xyz = [0f32; 3];
                for c in &mut xyz {
                    match words.next().map(str::parse::<f32>) {
                        Some(Ok(x)) => *c = x,
                        _ => return fail(format!("normal `{}` needs three numbers", line.trim())),
                    }
                }
                chunk.normals.push(Vec3::from_array(xyz));
            }
            "f" => {
                let first = chunk.corners.len();
                // Elements defined so far (indices name earlier lines only).
                let defined = [
                    start.v + chunk.positions.len(),
                    start.vt + chunk.texcoords.len(),
                    start.vn + chunk.normals.len(),
                ];
                for corner in words {
                    let mut c = [ABSENT; 3];
                    let mut parts = corner.split('/');
                    for (slot, part) in parts.by_ref().take(3).enumerate() {
                        if part.is_empty() && slot > 0 {
                            continue; // v//vn
                        }
                        let Ok(i) = part.parse::<i64>() else {
                            return fail(format!("face corner `{corner}` is not an index"));
                        };
                        let count = defined[slot] as i64;
                        let resolved = if i < 0 { count + i } else { i - 1 };
                        if i == 0 || resolved < 0 || resolved >= count {
                            let what = [
                                "face index",
                                "face texture coordinate index",
                                "face normal index",
                            ][slot];
                            let of = ["vertices", "texture coordinates", "normals"][slot];
                            return fail(format!("{what} {i} out of range ({count} {of} so far)"));
                        }
                        c[slot] = resolved as u32;
                    }
                    if parts.next().is_some() {
                        return fail(format!("face corner `{corner}` has more than three indices"));
                    }
                    chunk.corners.push(c);
                }
                if chunk.corners.len() - first < 3 {
                    return fail(format!("face `{}` has fewer than 3 corners", line.trim()));
                }
                chunk.face_ends.push(chunk.corners.len() as u32);
            }
            // Line and point elements are not surfaces.
            "l" | "p" => chunk.skipped += 1,
            "o" | "g" => chunk.events.push((chunk.face_ends.len(), Event::Object(rest()))),
            "usemtl" => match rest() {
                "" => return fail("`usemtl` names no material".into()),
                name => chunk.events.push((chunk.face_ends.len(), Event::UseMtl(name))),
            },
            "mtllib" => chunk.events.push((chunk.face_ends.len(), Event::MtlLib(rest()))),
            _ => {} // comments, smoothing groups, curves: not used
        }
    }
    Ok(chunk)
}
