//! Baked Htex layouts (`*.htexl`): what `shadel bake` writes and the renderer loads.
//!
//! Format (little-endian): an 8-byte magic `SHDLHTEX`, u32 version, u32 reserved, u64 payload
//! length, u64 [`Checksum`] of the payload, then the payload: the atlas configuration and,
//! per object, its name, the hash of the geometry it was baked from ([`source_hash`]), halfedge
//! topology, mesh report and layout. Loading checks magic,
//! version, length and checksum, bounds every count by the bytes left, and validates the
//! topology and layout, so a truncated, corrupted or old file is rejected with a clear error.
//! Writing goes through a temporary file and a rename: an existing file is never damaged.

use std::path::{Path, PathBuf};

use glam::Vec3;

pub use shadel_scene::hashing::checksum;
use shadel_scene::hashing::Checksum;

use super::atlas::{AtlasConfig, AtlasLayout, ObjectLayout};
use super::mesh::{HalfedgeMesh, MeshReport, NONE};

pub const MAGIC: [u8; 8] = *b"SHDLHTEX";
/// 2: each object carries the hash of its source geometry. 3: word-wise checksum and source
/// hash ([`Checksum`]) in place of FNV-1a.
pub const VERSION: u32 = 3;
const HEADER: usize = 8 + 4 + 4 + 8 + 8;

/// One object of a baked layout.
#[derive(Clone, Debug, PartialEq)]
pub struct BakedObject {
    pub name: String,
    /// [`source_hash`] of the mesh it was baked from: a layout is used only with that geometry.
    pub source_hash: u64,
    pub mesh: HalfedgeMesh,
    pub report: MeshReport,
    pub layout: ObjectLayout,
}

/// A whole baked layout.
#[derive(Clone, Debug, PartialEq)]
pub struct BakedLayout {
    pub atlas: AtlasLayout,
    pub objects: Vec<BakedObject>,
}

/// Why a layout file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum LayoutFileError {
    // The io error is the source, not part of the message: `{:#}` prints it once.
    #[error("{path}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: not {kind} (bad magic)")]
    BadMagic { path: PathBuf, kind: &'static str },
    #[error("{path}: layout version {found}, this build reads version {expected}; bake it again with `shadel bake`")]
    Version { path: PathBuf, found: u32, expected: u32 },
    #[error("{path}: truncated: {what}")]
    Truncated { path: PathBuf, what: String },
    #[error("{path}: checksum mismatch (the file is corrupted); bake it again")]
    Checksum { path: PathBuf },
    #[error("{path}: {what}")]
    Invalid { path: PathBuf, what: String },
}

/// The identity of the geometry a layout object is baked from: the [`Checksum`] of its object-space
/// positions (bit patterns) and triangle indices. Another mesh with the same triangle count (or
/// the same mesh edited) hashes differently, so its layout is refused instead of misused.
pub fn source_hash(positions: &[Vec3], triangles: &[[u32; 3]]) -> u64 {
    let mut c = Checksum::default();
    c.update(&(positions.len() as u64).to_le_bytes());
    c.update(bytemuck::cast_slice(positions));
    c.update(&(triangles.len() as u64).to_le_bytes());
    c.update(bytemuck::cast_slice(triangles));
    c.finish()
}

/// The header of a sealed file: `magic`, `version`, a reserved word, the payload's length and
/// checksum.
fn header(magic: [u8; 8], version: u32, payload_len: usize, checksum: u64) -> [u8; HEADER] {
    let mut h = [0u8; HEADER];
    h[..8].copy_from_slice(&magic);
    h[8..12].copy_from_slice(&version.to_le_bytes());
    h[16..24].copy_from_slice(&(payload_len as u64).to_le_bytes());
    h[24..32].copy_from_slice(&checksum.to_le_bytes());
    h
}

/// A file's bytes: the `header`, then the payload (the container every baked layout file uses).
pub fn seal(magic: [u8; 8], version: u32, payload: &Writer) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER + payload.len());
    out.extend_from_slice(&header(magic, version, payload.len(), payload.checksum()));
    payload.parts.iter().for_each(|part| out.extend_from_slice(part));
    out
}

/// Writes the bytes [`seal`] would make to `path`, atomically, without gathering the payload
/// into one buffer (a 2 M-triangle layout is 118 MB, mostly the mesh's own arrays): the checksum
/// runs on one core while the payload's parts are written on another, then the header goes in
/// front.
pub fn write_sealed(
    path: &Path,
    magic: [u8; 8],
    version: u32,
    payload: &Writer,
) -> Result<(), LayoutFileError> {
    use std::io::{Seek, SeekFrom, Write};
    shadel_scene::atomic_file::write_with(path, |tmp| -> std::io::Result<()> {
        let mut file = std::fs::File::create(tmp)?;
        let (checksum, written) = rayon::join(
            || payload.checksum(),
            || -> std::io::Result<std::fs::File> {
                file.seek(SeekFrom::Start(HEADER as u64))?;
                for part in &payload.parts {
                    shadel_scene::atomic_file::write_all_chunked(&mut file, part)?;
                }
                Ok(file)
            },
        );
        let mut file = written?;
        file.seek(SeekFrom::Start(0))?;
        file.write_all(&header(magic, version, payload.len(), checksum))?;
        file.flush()
    })
    .map_err(|source| LayoutFileError::Io { path: path.into(), source })
}

/// The payload of a [`seal`]ed file after checking magic, version, length and checksum; `kind`
/// names what the file should be in the bad-magic error.
pub fn unseal<'a>(
    bytes: &'a [u8],
    path: &Path,
    magic: [u8; 8],
    version: u32,
    kind: &'static str,
) -> Result<&'a [u8], LayoutFileError> {
    let p = || path.to_path_buf();
    if bytes.len() < 8 || bytes[..8] != magic {
        return Err(LayoutFileError::BadMagic { path: p(), kind });
    }
    if bytes.len() < HEADER {
        return Err(LayoutFileError::Truncated { path: p(), what: "header".into() });
    }
    let found = u32::from_le_bytes(bytes[8..12].try_into().unwrap());
    if found != version {
        return Err(LayoutFileError::Version { path: p(), found, expected: version });
    }
    let len = u64::from_le_bytes(bytes[16..24].try_into().unwrap());
    let sum = u64::from_le_bytes(bytes[24..32].try_into().unwrap());
    let payload = &bytes[HEADER..];
    if (payload.len() as u64) < len {
        return Err(LayoutFileError::Truncated {
            path: p(),
            what: format!("payload has {} of {len} bytes", payload.len()),
        });
    }
    if payload.len() as u64 != len {
        return Err(LayoutFileError::Invalid {
            path: p(),
            what: format!("{} bytes after the payload", payload.len() as u64 - len),
        });
    }
    if checksum(payload) != sum {
        return Err(LayoutFileError::Checksum { path: p() });
    }
    Ok(payload)
}

/// A layout file's bytes, the io error naming the file.
pub fn read_file(path: &Path) -> Result<Vec<u8>, LayoutFileError> {
    std::fs::read(path).map_err(|source| LayoutFileError::Io { path: path.into(), source })
}

/// Builds a layout file's payload (little-endian) as a list of parts: small fields gathered in
/// owned parts, large arrays borrowed from their owner where the machine is little-endian (no
/// copy of the mesh's arrays).
#[derive(Default)]
pub struct Writer<'a> {
    parts: Vec<std::borrow::Cow<'a, [u8]>>,
}

impl<'a> Writer<'a> {
    /// Appends `bytes` to the last part when it is owned, else starts an owned part.
    fn put(&mut self, bytes: &[u8]) {
        match self.parts.last_mut() {
            Some(std::borrow::Cow::Owned(last)) => last.extend_from_slice(bytes),
            _ => self.parts.push(std::borrow::Cow::Owned(bytes.to_vec())),
        }
    }
    pub fn u32(&mut self, v: u32) {
        self.put(&v.to_le_bytes());
    }
    pub fn u64(&mut self, v: u64) {
        self.put(&v.to_le_bytes());
    }
    pub fn f32(&mut self, v: f32) {
        self.put(&v.to_le_bytes());
    }
    pub fn f64(&mut self, v: f64) {
        self.put(&v.to_le_bytes());
    }
    pub fn u32s(&mut self, v: &'a [u32]) {
        self.u32(v.len() as u32);
        self.le_words(v);
    }
    /// `v`'s words in little-endian order, borrowed where the machine is little-endian.
    pub fn le_words<T: bytemuck::Pod>(&mut self, v: &'a [T]) {
        let bytes: &[u8] = bytemuck::cast_slice(v);
        if cfg!(target_endian = "little") {
            self.bytes(bytes);
        } else {
            self.parts.push(le_copy(bytes).into());
        }
    }
    /// Like [`Writer::u32s`], for words made for the file.
    pub fn u32s_owned(&mut self, v: Vec<u32>) {
        self.u32(v.len() as u32);
        self.parts.push(le_copy(bytemuck::cast_slice(&v)).into());
    }
    /// Raw bytes, borrowed when large.
    pub fn bytes(&mut self, bytes: &'a [u8]) {
        if bytes.len() >= 4096 {
            self.parts.push(bytes.into());
        } else {
            self.put(bytes);
        }
    }
    pub fn str(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.put(s.as_bytes());
    }
    /// Bytes of the payload so far.
    pub fn len(&self) -> usize {
        self.parts.iter().map(|p| p.len()).sum()
    }
    /// Whether nothing was written yet.
    pub fn is_empty(&self) -> bool {
        self.parts.iter().all(|p| p.is_empty())
    }
    /// The [`Checksum`] of the parts' concatenation.
    pub fn checksum(&self) -> u64 {
        let mut c = Checksum::default();
        self.parts.iter().for_each(|part| c.update(part));
        c.finish()
    }
}

/// A copy of `bytes`, 4-byte words in native order, in little-endian order. Every type written
/// as words is made of them (u32, f32, Vec3).
fn le_copy(bytes: &[u8]) -> Vec<u8> {
    if cfg!(target_endian = "little") {
        bytes.to_vec()
    } else {
        bytes.chunks_exact(4).flat_map(|c| [c[3], c[2], c[1], c[0]]).collect()
    }
}

/// Reads a payload with every count bounded by the bytes left; errors name the field and offset.
pub struct Reader<'a> {
    pub bytes: &'a [u8],
    pub at: usize,
    pub path: &'a Path,
}

impl<'a> Reader<'a> {
    pub fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], LayoutFileError> {
        if self.bytes.len() - self.at < n {
            return Err(LayoutFileError::Truncated {
                path: self.path.into(),
                what: format!("{what} at byte {}", HEADER + self.at),
            });
        }
        let s = &self.bytes[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    pub fn u32(&mut self, what: &str) -> Result<u32, LayoutFileError> {
        Ok(u32::from_le_bytes(self.take(4, what)?.try_into().unwrap()))
    }
    pub fn u64(&mut self, what: &str) -> Result<u64, LayoutFileError> {
        Ok(u64::from_le_bytes(self.take(8, what)?.try_into().unwrap()))
    }
    pub fn f32(&mut self, what: &str) -> Result<f32, LayoutFileError> {
        Ok(f32::from_le_bytes(self.take(4, what)?.try_into().unwrap()))
    }
    pub fn f64(&mut self, what: &str) -> Result<f64, LayoutFileError> {
        Ok(f64::from_le_bytes(self.take(8, what)?.try_into().unwrap()))
    }
    /// A count of `elem`-byte items, checked against the bytes left before anything is allocated.
    pub fn count(&mut self, elem: usize, what: &str) -> Result<usize, LayoutFileError> {
        let n = self.u32(what)? as usize;
        if n.saturating_mul(elem) > self.bytes.len() - self.at {
            return Err(LayoutFileError::Truncated {
                path: self.path.into(),
                what: format!("{what}: {n} items do not fit the file"),
            });
        }
        Ok(n)
    }
    pub fn u32s(&mut self, what: &str) -> Result<Vec<u32>, LayoutFileError> {
        let n = self.count(4, what)?;
        let raw = self.take(4 * n, what)?;
        Ok(raw.chunks_exact(4).map(|c| u32::from_le_bytes(c.try_into().unwrap())).collect())
    }
    pub fn str(&mut self, what: &str) -> Result<String, LayoutFileError> {
        let n = self.count(1, what)?;
        let raw = self.take(n, what)?;
        String::from_utf8(raw.to_vec()).map_err(|_| LayoutFileError::Invalid {
            path: self.path.into(),
            what: format!("{what} is not UTF-8"),
        })
    }
}

fn report_fields(r: &MeshReport) -> [usize; 16] {
    [
        r.input_vertices,
        r.input_faces,
        r.welded_vertices,
        r.isolated_vertices,
        r.polygons_triangulated,
        r.degenerate_faces,
        r.duplicate_faces,
        r.invalid_faces,
        r.flipped_faces,
        r.non_manifold_edges,
        r.orientation_conflicts,
        r.boundary_edges,
        r.faces,
        r.vertices,
        r.edges,
        r.components,
    ]
}

fn report_from(f: [usize; 16]) -> MeshReport {
    MeshReport {
        input_vertices: f[0],
        input_faces: f[1],
        welded_vertices: f[2],
        isolated_vertices: f[3],
        polygons_triangulated: f[4],
        degenerate_faces: f[5],
        duplicate_faces: f[6],
        invalid_faces: f[7],
        flipped_faces: f[8],
        non_manifold_edges: f[9],
        orientation_conflicts: f[10],
        boundary_edges: f[11],
        faces: f[12],
        vertices: f[13],
        edges: f[14],
        components: f[15],
    }
}

impl BakedLayout {
    /// The file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        seal(MAGIC, VERSION, &self.payload())
    }

    /// The bytes after the header.
    fn payload(&self) -> Writer<'_> {
        let mut w = Writer::default();
        let c = &self.atlas.config;
        w.u32(c.virtual_extent);
        w.f32(c.texel_density);
        w.u32(c.min_quad_resolution);
        w.u32(c.max_quad_resolution);
        w.f64(self.atlas.packing_efficiency);
        w.u32(self.atlas.used_height);
        w.u32(self.objects.len() as u32);
        for o in &self.objects {
            w.str(&o.name);
            w.u64(o.source_hash);
            let m = &o.mesh;
            w.u32(m.positions.len() as u32);
            w.le_words(&m.positions);
            w.u32s(&m.vert);
            w.u32s(&m.twin);
            w.u32s(&m.edge);
            w.u32s(&m.edge_halfedge);
            w.u32s(&m.face_source);
            w.u32s(&m.source_face);
            w.u32(m.source_corner.len() as u32);
            w.bytes(bytemuck::cast_slice(&m.source_corner));
            report_fields(&o.report).iter().for_each(|&x| w.u64(x as u64));
            let l = &o.layout;
            w.u32(l.quad_log2);
            w.u32(l.levels);
            w.u32(l.cols);
            w.u32(l.rows);
            for o in &l.level_origin {
                w.u32(o[0]);
                w.u32(o[1]);
            }
        }
        w
    }

    /// Parses and validates a file's bytes; `path` only names the file in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, LayoutFileError> {
        let p = || path.to_path_buf();
        let payload = unseal(bytes, path, MAGIC, VERSION, "an Htex layout file")?;
        let mut r = Reader { bytes: payload, at: 0, path };
        let config = AtlasConfig {
            virtual_extent: r.u32("virtual extent")?,
            texel_density: r.f32("texel density")?,
            min_quad_resolution: r.u32("min quad resolution")?,
            max_quad_resolution: r.u32("max quad resolution")?,
        };
        config
            .validate()
            .map_err(|e| LayoutFileError::Invalid { path: p(), what: e.to_string() })?;
        let packing_efficiency = r.f64("packing efficiency")?;
        let used_height = r.u32("used height")?;
        let n = r.count(16, "object count")?;
        let mut objects = Vec::with_capacity(n);
        for i in 0..n {
            let name = r.str(&format!("object {i} name"))?;
            let what = |s: &str| format!("object {i} `{name}` {s}");
            let source_hash = r.u64(&what("source hash"))?;
            let nv = r.count(12, &what("positions"))?;
            let mut positions = Vec::with_capacity(nv);
            for _ in 0..nv {
                positions.push(Vec3::new(
                    r.f32(&what("positions"))?,
                    r.f32(&what("positions"))?,
                    r.f32(&what("positions"))?,
                ));
            }
            let vert = r.u32s(&what("vertices"))?;
            let twin = r.u32s(&what("twins"))?;
            let edge = r.u32s(&what("edges"))?;
            let edge_halfedge = r.u32s(&what("edge owners"))?;
            let face_source = r.u32s(&what("face sources"))?;
            let source_face = r.u32s(&what("source faces"))?;
            let nc = r.count(3, &what("source corners"))?;
            let raw = r.take(3 * nc, &what("source corners"))?;
            let source_corner = raw.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
            let mut fields = [0usize; 16];
            for f in fields.iter_mut() {
                *f = r.u64(&what("report"))? as usize;
            }
            let quad_log2 = r.u32(&what("quad resolution"))?;
            let levels = r.u32(&what("levels"))?;
            let cols = r.u32(&what("columns"))?;
            let rows = r.u32(&what("rows"))?;
            if levels > 16 || quad_log2 > 16 {
                return Err(LayoutFileError::Invalid {
                    path: p(),
                    what: what(&format!("has {levels} levels of 2^{quad_log2}")),
                });
            }
            let mut level_origin = Vec::with_capacity(levels as usize);
            for _ in 0..levels {
                level_origin.push([r.u32(&what("level origin"))?, r.u32(&what("level origin"))?]);
            }
            let mesh = HalfedgeMesh {
                positions,
                vert,
                twin,
                edge,
                edge_halfedge,
                face_source,
                source_face,
                source_corner,
            };
            let layout = ObjectLayout { quad_log2, levels, cols, rows, level_origin };
            validate_object(&mesh, &layout, &config)
                .map_err(|e| LayoutFileError::Invalid { path: p(), what: what(&e) })?;
            objects.push(BakedObject {
                name,
                source_hash,
                mesh,
                report: report_from(fields),
                layout,
            });
        }
        if r.at != payload.len() {
            return Err(LayoutFileError::Invalid {
                path: p(),
                what: "trailing bytes in the payload".into(),
            });
        }
        let atlas = AtlasLayout {
            config,
            objects: objects.iter().map(|o| o.layout.clone()).collect(),
            packing_efficiency,
            used_height,
        };
        Ok(BakedLayout { atlas, objects })
    }

    /// Whether this layout was baked from `scene`'s geometry: one object per instance, each with
    /// the triangle count and [`source_hash`] of the instance's mesh. The error names the object.
    pub fn check_scene(&self, scene: &shadel_scene::Scene) -> Result<(), String> {
        if self.objects.len() != scene.instances.len() {
            return Err(format!("the layout has {} objects, the scene {} instances: bake the layout from this scene", self.objects.len(), scene.instances.len()));
        }
        for (o, (b, inst)) in self.objects.iter().zip(&scene.instances).enumerate() {
            let mesh = &scene.meshes[inst.mesh as usize];
            let hash = source_hash(&mesh.positions, &mesh.triangles);
            if b.mesh.source_face.len() != mesh.triangles.len() || b.source_hash != hash {
                return Err(format!(
                    "layout object {o} `{}` was baked from other geometry than the scene's mesh `{}` ({} triangles, geometry hash {:016x}; the layout's: {} triangles, {:016x}): bake the layout from this scene",
                    b.name,
                    mesh.name,
                    mesh.triangles.len(),
                    hash,
                    b.mesh.source_face.len(),
                    b.source_hash
                ));
            }
            // The hash names the source geometry, but the file's own mesh could still differ from
            // it (a file edited and resealed): every welded vertex is one of the source's
            // vertices, bit for bit (the weld keeps each cluster's first vertex where it is).
            let source: std::collections::HashSet<[u32; 3]> =
                mesh.positions.iter().map(|p| p.to_array().map(f32::to_bits)).collect();
            if let Some((v, p)) = b
                .mesh
                .positions
                .iter()
                .enumerate()
                .find(|(_, p)| !source.contains(&p.to_array().map(f32::to_bits)))
            {
                return Err(format!(
                    "layout object {o} `{}`: vertex {v} at {:?} is none of mesh `{}`'s vertices, though the geometry hash matches: the file was changed after baking; bake it again",
                    b.name,
                    p.to_array(),
                    mesh.name
                ));
            }
        }
        Ok(())
    }

    /// Reads and validates a layout file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, LayoutFileError> {
        let path = path.as_ref();
        Self::from_bytes(&read_file(path)?, path)
    }

    /// Writes the file atomically ([`shadel_scene::atomic_file`]: a uniquely named temporary file in the
    /// same folder, then a rename; a target that is not a regular file is refused).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), LayoutFileError> {
        write_sealed(path.as_ref(), MAGIC, VERSION, &self.payload())
    }
}

/// The checks a loaded object must pass before any of its indices is trusted.
fn validate_object(
    mesh: &HalfedgeMesh,
    layout: &ObjectLayout,
    config: &AtlasConfig,
) -> Result<(), String> {
    mesh.check()?;
    if let Some((v, p)) = mesh
        .positions
        .iter()
        .enumerate()
        .find(|(_, p)| !p.is_finite() || p.abs().max_element() > shadel_scene::MAX_COORDINATE)
    {
        return Err(format!(
            "vertex {v}: position {:?} is not finite or beyond ±{:e}",
            p.to_array(),
            shadel_scene::MAX_COORDINATE
        ));
    }
    for &f in &mesh.source_face {
        if f != NONE && f as usize >= mesh.face_count() {
            return Err(format!("source face {f} out of range"));
        }
    }
    if layout.levels != layout.quad_log2.max(1) {
        return Err(format!("{} levels for quad resolution 2^{}", layout.levels, layout.quad_log2));
    }
    if (layout.cols as u64) * (layout.rows as u64) < mesh.edge_count() as u64 {
        return Err(format!(
            "{}×{} quads cannot hold {} edges",
            layout.cols,
            layout.rows,
            mesh.edge_count()
        ));
    }
    let r0 = 1u64 << layout.quad_log2.min(31);
    if !(config.min_quad_resolution as u64..=config.max_quad_resolution as u64).contains(&r0)
        && layout.quad_log2 > 1
    {
        return Err(format!(
            "quad resolution 2^{} outside the layout's {}..={}",
            layout.quad_log2, config.min_quad_resolution, config.max_quad_resolution
        ));
    }
    for l in 0..layout.levels {
        // In u64: a damaged file's columns times the resolution may not fit u32.
        let r = layout.resolution(l) as u64;
        let (w, h) = (layout.cols as u64 * r, layout.rows as u64 * r);
        let o = layout.level_origin[l as usize];
        if o[0] as u64 + w > config.virtual_extent as u64
            || o[1] as u64 + h > config.virtual_extent as u64
        {
            return Err(format!(
                "level {l} rectangle at {o:?} of {w}×{h} leaves the {0}×{0} virtual texture",
                config.virtual_extent
            ));
        }
    }
    Ok(())
}
