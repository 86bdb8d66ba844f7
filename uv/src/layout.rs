//! The UV layout of a scene (`*.uvl`): one UV atlas per instance ([`crate::charts`]) at the
//! texel density of the Htex layout, its mip chain, every level's texel → surface table, and
//! where each level lies in the virtual texture. `shadel bake --param uv` writes it; os-uv loads
//! it or builds it at load time.
//!
//! The file uses the Htex layouts' container (magic `SHDLUVAT`, version, length,
//! [`Checksum`](shadel_scene::hashing::Checksum); written atomically) and is validated on load: counts bounded by the bytes left,
//! every table entry naming a triangle of its object, every level rectangle inside the virtual
//! texture and disjoint from the others.

use std::path::Path;

use glam::Vec2;

use crate::charts::{
    parameterize, UvAtlas, UvError, UvOptions, UvSource, MAX_LEVELS, TABLE_EMPTY, TABLE_GUTTER,
};
use shadel_htex::atlas::Skyline;
use shadel_htex::layout_file::{
    read_file, seal, source_hash, unseal, write_sealed, LayoutFileError, Reader, Writer,
};
use shadel_htex::virtual_texture::{VtGeometry, VtRect, SHADEL};
use shadel_htex::AtlasConfig;
use shadel_scene::{Mesh, Scene};

pub const MAGIC: [u8; 8] = *b"SHDLUVAT";
/// 2: surface tables stored as runs. 3: word-wise checksum and source hash
/// ([`shadel_scene::hashing::Checksum`]).
pub const VERSION: u32 = 3;

/// One instance's atlas and where its levels lie in the virtual texture.
#[derive(Clone, Debug, PartialEq)]
pub struct UvObject {
    pub name: String,
    /// [`source_hash`] of the mesh the atlas was made from.
    pub source_hash: u64,
    pub atlas: UvAtlas,
    /// Top-left virtual texel of each level (multiples of 8).
    pub level_origin: Vec<[u32; 2]>,
    /// Per level: the surface table ([`UvAtlas::surface_table`]).
    pub tables: Vec<Vec<u32>>,
}

impl UvObject {
    pub fn levels(&self) -> u32 {
        self.level_origin.len() as u32
    }

    /// The surface-table entry of texel (x, y) of `level` ([`TABLE_EMPTY`] outside the level).
    pub fn entry(&self, level: u32, x: u32, y: u32) -> u32 {
        let [w, h] = self.atlas.level_size(level);
        if x >= w || y >= h {
            return TABLE_EMPTY;
        }
        self.tables[level as usize][(y * w + x) as usize]
    }

    /// Charts and level-0 texels by kind (one pass over the level-0 table).
    pub fn summary(&self) -> UvSummary {
        let gutter =
            self.tables[0].iter().filter(|&&e| e != TABLE_EMPTY && e & TABLE_GUTTER != 0).count()
                as u64;
        let filled = self.tables[0].iter().filter(|&&e| e != TABLE_EMPTY).count() as u64;
        UvSummary {
            charts: self.atlas.chart_count as u64,
            page_texels: self.atlas.width as u64 * self.atlas.height as u64,
            chart_texels: filled - gutter,
            gutter_texels: gutter,
        }
    }
}

/// Charts and level-0 texels of an atlas or a whole layout: page (the atlas rectangle), chart
/// (a triangle covers the centre) and gutter (dilated) texels.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UvSummary {
    pub charts: u64,
    pub page_texels: u64,
    pub chart_texels: u64,
    pub gutter_texels: u64,
}

impl UvSummary {
    /// Share of the page that charts cover.
    pub fn utilization(&self) -> f64 {
        self.chart_texels as f64 / self.page_texels.max(1) as f64
    }

    /// Share of the page that gutters take.
    pub fn gutter_share(&self) -> f64 {
        self.gutter_texels as f64 / self.page_texels.max(1) as f64
    }
}

impl std::ops::Add for UvSummary {
    type Output = UvSummary;
    fn add(self, o: UvSummary) -> UvSummary {
        UvSummary {
            charts: self.charts + o.charts,
            page_texels: self.page_texels + o.page_texels,
            chart_texels: self.chart_texels + o.chart_texels,
            gutter_texels: self.gutter_texels + o.gutter_texels,
        }
    }
}

/// A scene's UV layout.
#[derive(Clone, Debug, PartialEq)]
pub struct UvLayout {
    /// Side of the virtual texture in texels.
    pub extent: u32,
    pub source: UvSource,
    pub gutter: u32,
    pub objects: Vec<UvObject>,
}

/// How to build a UV layout.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvLayoutOptions {
    pub source: UvSource,
    /// Gutter texels around each chart (`--gutter`).
    pub gutter: u32,
    pub virtual_extent: u32,
}

impl Default for UvLayoutOptions {
    fn default() -> Self {
        UvLayoutOptions {
            source: UvSource::Auto,
            gutter: 2,
            virtual_extent: shadel_htex::atlas::DEFAULT_VIRTUAL_EXTENT,
        }
    }
}

/// Why a UV layout could not be built.
#[derive(Debug, thiserror::Error)]
pub enum UvLayoutError {
    // The atlas error is the source, printed once by `{:#}`.
    #[error("instance {instance}")]
    Atlas { instance: usize, source: UvError },
    #[error("the UV atlases do not fit the {extent}×{extent} virtual texture even at 1/{shrink} of the Htex density ({texels} texels): raise the virtual extent")]
    DoesNotFit { extent: u32, shrink: u32, texels: u64 },
    #[error("invalid configuration: {0}")]
    Config(String),
}

/// Where levels of `objects` lie in a virtual texture of `extent` texels (tallest first on a
/// skyline, in shadels), or None when they do not fit.
fn place(objects: &[&UvAtlas], extent: u32) -> Option<Vec<Vec<[u32; 2]>>> {
    let mut rects: Vec<(usize, u32, u32, u32)> = Vec::new();
    for (o, a) in objects.iter().enumerate() {
        for level in 0..a.levels() {
            let [w, h] = a.level_size(level);
            rects.push((o, level, w.div_ceil(SHADEL), h.div_ceil(SHADEL)));
        }
    }
    rects.sort_by_key(|&(o, l, w, h)| (std::cmp::Reverse(h), std::cmp::Reverse(w), o, l));
    let side = extent / SHADEL;
    let mut sky = Skyline::new(side);
    let mut origins: Vec<Vec<[u32; 2]>> =
        objects.iter().map(|a| vec![[0, 0]; a.levels() as usize]).collect();
    for &(o, level, w, h) in &rects {
        let (x, y) = sky.place(w, h)?;
        if y + h > side {
            return None;
        }
        origins[o][level as usize] = [x * SHADEL, y * SHADEL];
    }
    Some(origins)
}

impl UvLayout {
    /// Builds the UV layout of `scene`: per instance, an atlas whose texels per unit area equal
    /// those of level 0 of the instance's Htex object in `htex` (both methods shade the same
    /// texels per area), then its mip chain and tables, placed in the virtual texture. When the
    /// atlases do not fit, every density is halved together (as the Htex bake does).
    /// `progress(instance, count)` is called before each instance's unwrap.
    pub fn build(
        scene: &Scene,
        htex: &shadel_htex::BakedLayout,
        options: &UvLayoutOptions,
        mut progress: impl FnMut(usize, usize),
    ) -> Result<Self, UvLayoutError> {
        AtlasConfig { virtual_extent: options.virtual_extent, ..Default::default() }
            .validate()
            .map_err(|e| UvLayoutError::Config(e.to_string()))?;
        if htex.objects.len() != scene.instances.len() {
            return Err(UvLayoutError::Config(format!(
                "the Htex layout has {} objects, the scene {} instances",
                htex.objects.len(),
                scene.instances.len()
            )));
        }
        let extent = options.virtual_extent;
        // Unwrapped in world space (under the instances' transforms), so a non-uniform
        // scale does not stretch the charts; texels per unit matching Htex level 0: E·R² texels
        // over the instance's area.
        let world: Vec<Mesh> = scene.instances.iter().map(|inst| world_mesh(scene, inst)).collect();
        let area: Vec<f64> = world.iter().map(surface_area).collect();
        let density: Vec<f32> = htex
            .objects
            .iter()
            .zip(&area)
            .map(|(b, &a)| {
                crate::charts::density_matching_htex(
                    b.mesh.edge_count(),
                    1 << b.layout.quad_log2,
                    a,
                )
            })
            .collect();
        // Start at a density whose estimated texels (charts fill ~60 % of a page, mips 4/3) fit.
        let estimate: f64 = area
            .iter()
            .zip(&density)
            .map(|(&a, &d)| a * (d as f64).powi(2) / 0.6 * 4.0 / 3.0)
            .sum();
        let capacity = extent as f64 * extent as f64;
        let mut shrink = 1u32;
        while estimate / (shrink as f64).powi(2) > capacity && shrink < 1 << 16 {
            shrink *= 2;
        }
        // Instances of one mesh under one linear transform share their atlas and its tables.
        let linear = |k: usize| glam::Mat3::from_mat4(scene.instances[k].transform);
        let shares: Vec<Option<usize>> = (0..scene.instances.len())
            .map(|i| {
                (0..i).find(|&j| {
                    scene.instances[j].mesh == scene.instances[i].mesh && linear(j) == linear(i)
                })
            })
            .collect();
        loop {
            let mut atlases: Vec<UvAtlas> = Vec::with_capacity(scene.instances.len());
            let mut too_big = false;
            for i in 0..scene.instances.len() {
                progress(i, scene.instances.len());
                let opts = UvOptions {
                    source: options.source,
                    gutter: options.gutter,
                    texels_per_unit: density[i] / shrink as f32,
                };
                let atlas = match shares[i] {
                    Some(j) => atlases[j].clone(),
                    None => parameterize(&world[i], &opts)
                        .map_err(|source| UvLayoutError::Atlas { instance: i, source })?,
                };
                too_big |= atlas.width > extent || atlas.height > extent;
                atlases.push(atlas);
            }
            let placed =
                if too_big { None } else { place(&atlases.iter().collect::<Vec<_>>(), extent) };
            if let Some(origins) = placed {
                let mut objects: Vec<UvObject> = Vec::with_capacity(atlases.len());
                for (i, (atlas, level_origin)) in atlases.into_iter().zip(origins).enumerate() {
                    let mesh = &scene.meshes[scene.instances[i].mesh as usize];
                    let tables = match shares[i] {
                        Some(j) => objects[j].tables.clone(),
                        None => (0..atlas.levels()).map(|l| atlas.surface_table(l)).collect(),
                    };
                    let hash = match shares[i] {
                        Some(j) => objects[j].source_hash,
                        None => source_hash(&mesh.positions, &mesh.triangles),
                    };
                    objects.push(UvObject {
                        name: mesh.name.clone(),
                        source_hash: hash,
                        atlas,
                        level_origin,
                        tables,
                    });
                }
                return Ok(UvLayout {
                    extent,
                    source: options.source,
                    gutter: options.gutter,
                    objects,
                });
            }
            if shrink >= 1 << 12 {
                let texels = atlases.iter().map(|a| a.width as u64 * a.height as u64).sum();
                return Err(UvLayoutError::DoesNotFit { extent, shrink, texels });
            }
            shrink *= 2;
        }
    }

    /// The virtual texture the layout lives in.
    pub fn vt(&self) -> VtGeometry {
        VtGeometry { extent: self.extent }
    }

    /// Every (object, level) rectangle.
    pub fn vt_rects(&self) -> Vec<VtRect> {
        let mut rects = Vec::new();
        for (o, obj) in self.objects.iter().enumerate() {
            for level in 0..obj.levels() {
                rects.push(VtRect {
                    object: o as u32,
                    level,
                    origin: obj.level_origin[level as usize],
                    size: obj.atlas.level_size(level),
                    coarsest: level + 1 == obj.levels(),
                });
            }
        }
        rects
    }

    /// Charts and level-0 texels of all objects together.
    pub fn summary(&self) -> UvSummary {
        self.objects.iter().map(UvObject::summary).fold(UvSummary::default(), |a, b| a + b)
    }

    /// Texels of every level of every object.
    pub fn table_texels(&self) -> u64 {
        self.objects.iter().flat_map(|o| o.tables.iter()).map(|t| t.len() as u64).sum()
    }

    /// Whether this layout was made from `scene`'s geometry (one object per instance, same
    /// triangle count and geometry hash); the error names the object.
    pub fn check_scene(&self, scene: &Scene) -> Result<(), String> {
        if self.objects.len() != scene.instances.len() {
            return Err(format!(
                "the UV layout has {} objects, the scene {} instances: bake it from this scene",
                self.objects.len(),
                scene.instances.len()
            ));
        }
        for (o, (u, inst)) in self.objects.iter().zip(&scene.instances).enumerate() {
            let mesh = &scene.meshes[inst.mesh as usize];
            let hash = source_hash(&mesh.positions, &mesh.triangles);
            if u.atlas.triangle_uv.len() != mesh.triangles.len() || u.source_hash != hash {
                return Err(format!(
                    "UV layout object {o} `{}` was made from other geometry than the scene's mesh `{}` ({} triangles, geometry hash {hash:016x}; the layout's: {} triangles, {:016x}): bake it from this scene",
                    u.name,
                    mesh.name,
                    mesh.triangles.len(),
                    u.atlas.triangle_uv.len(),
                    u.source_hash
                ));
            }
        }
        Ok(())
    }

    /// The file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        seal(MAGIC, VERSION, &self.payload())
    }

    /// The bytes after the header.
    fn payload(&self) -> Writer<'_> {
        let mut w = Writer::default();
        w.u32(self.extent);
        w.u32(source_code(self.source));
        w.u32(self.gutter);
        w.u32(self.objects.len() as u32);
        for o in &self.objects {
            let a = &o.atlas;
            w.str(&o.name);
            w.u64(o.source_hash);
            w.u32(a.width);
            w.u32(a.height);
            w.f32(a.texels_per_unit);
            w.u32(a.chart_count);
            w.f32(a.utilization);
            w.u32(a.from_mesh_uvs as u32);
            w.u32(a.gutter);
            w.u32(a.triangle_uv.len() as u32);
            for t in &a.triangle_uv {
                t.iter().for_each(|c| {
                    w.f32(c.x);
                    w.f32(c.y);
                });
            }
            w.u32s(&a.triangle_chart);
            w.u32(o.levels());
            for org in &o.level_origin {
                w.u32(org[0]);
                w.u32(org[1]);
            }
            for t in &o.tables {
                write_runs(&mut w, t);
            }
        }
        w
    }

    /// Parses and validates a file's bytes; `path` only names the file in errors.
    pub fn from_bytes(bytes: &[u8], path: &Path) -> Result<Self, LayoutFileError> {
        let payload = unseal(bytes, path, MAGIC, VERSION, "a UV layout file")?;
        let invalid = |what: String| LayoutFileError::Invalid { path: path.into(), what };
        let mut r = Reader { bytes: payload, at: 0, path };
        let extent = r.u32("virtual extent")?;
        AtlasConfig { virtual_extent: extent, ..Default::default() }
            .validate()
            .map_err(|e| invalid(e.to_string()))?;
        let source =
            source_from(r.u32("UV source")?).ok_or_else(|| invalid("unknown UV source".into()))?;
        let gutter = r.u32("gutter")?;
        let n = r.count(16, "object count")?;
        let mut objects = Vec::with_capacity(n);
        for i in 0..n {
            let name = r.str(&format!("object {i} name"))?;
            let what = |s: &str| format!("object {i} `{name}` {s}");
            let source_hash = r.u64(&what("source hash"))?;
            let (width, height) = (r.u32(&what("width"))?, r.u32(&what("height"))?);
            let texels_per_unit = r.f32(&what("texels per unit"))?;
            let chart_count = r.u32(&what("chart count"))?;
            let utilization = r.f32(&what("utilization"))?;
            let from_mesh_uvs = r.u32(&what("UV source"))? != 0;
            let atlas_gutter = r.u32(&what("gutter"))?;
            let nt = r.count(24, &what("triangle UVs"))?;
            let mut triangle_uv = Vec::with_capacity(nt);
            for _ in 0..nt {
                let mut t = [Vec2::ZERO; 3];
                for c in t.iter_mut() {
                    *c = Vec2::new(r.f32(&what("triangle UVs"))?, r.f32(&what("triangle UVs"))?);
                }
                triangle_uv.push(t);
            }
            let triangle_chart = r.u32s(&what("triangle charts"))?;
            let levels = r.u32(&what("levels"))?;
            if levels == 0 || levels > MAX_LEVELS {
                return Err(invalid(what(&format!("has {levels} levels (1..={MAX_LEVELS})"))));
            }
            let mut level_origin = Vec::with_capacity(levels as usize);
            for _ in 0..levels {
                level_origin.push([r.u32(&what("level origin"))?, r.u32(&what("level origin"))?]);
            }
            let mut tables = Vec::with_capacity(levels as usize);
            for l in 0..levels {
                let [lw, lh] = UvAtlas { width, height, ..UvAtlas::empty() }.level_size(l);
                tables.push(read_runs(
                    &mut r,
                    lw as u64 * lh as u64,
                    &what(&format!("level {l} surface table")),
                )?);
            }
            let atlas = UvAtlas {
                width,
                height,
                texels_per_unit,
                chart_count,
                utilization,
                from_mesh_uvs,
                gutter: atlas_gutter,
                triangle_uv,
                triangle_chart,
            };
            let object = UvObject { name: name.clone(), source_hash, atlas, level_origin, tables };
            validate_object(&object, extent).map_err(|e| invalid(what(&e)))?;
            objects.push(object);
        }
        if r.at != payload.len() {
            return Err(invalid("trailing bytes in the payload".into()));
        }
        let layout = UvLayout { extent, source, gutter, objects };
        layout.check_disjoint().map_err(invalid)?;
        Ok(layout)
    }

    /// No two level rectangles share a shadel.
    fn check_disjoint(&self) -> Result<(), String> {
        let spr = (self.extent / SHADEL) as usize;
        let mut owner = vec![u32::MAX; spr * spr];
        for (k, r) in self.vt_rects().iter().enumerate() {
            for sy in r.origin[1] / SHADEL..(r.origin[1] + r.size[1]).div_ceil(SHADEL) {
                for sx in r.origin[0] / SHADEL..(r.origin[0] + r.size[0]).div_ceil(SHADEL) {
                    let o = &mut owner[sy as usize * spr + sx as usize];
                    if *o != u32::MAX {
                        return Err(format!(
                            "object {} level {} overlaps another level in the virtual texture",
                            r.object, r.level
                        ));
                    }
                    *o = k as u32;
                }
            }
        }
        Ok(())
    }

    /// Reads and validates a UV layout file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, LayoutFileError> {
        let path = path.as_ref();
        Self::from_bytes(&read_file(path)?, path)
    }

    /// Writes the file atomically.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), LayoutFileError> {
        write_sealed(path.as_ref(), MAGIC, VERSION, &self.payload())
    }
}

/// The instance's mesh under its transform (animations only move instances: the shape is this).
fn world_mesh(scene: &Scene, inst: &shadel_scene::Instance) -> Mesh {
    let m = &scene.meshes[inst.mesh as usize];
    let t = inst.transform;
    Mesh { positions: m.positions.iter().map(|p| t.transform_point3(*p)).collect(), ..m.clone() }
}

/// Surface area (f64 sums: a mesh of millions of triangles).
fn surface_area(m: &Mesh) -> f64 {
    m.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| m.positions[i as usize].as_dvec3());
            0.5 * (b - a).cross(c - a).length()
        })
        .sum()
}

/// A surface table as runs of equal entries (count, entry): a triangle covers whole spans of a
/// row, so the tables shrink ~20–50× (fandisk at the default density: 146 MB of entries).
fn write_runs(w: &mut Writer, table: &[u32]) {
    let mut runs: Vec<u32> = Vec::new();
    let mut k = 0;
    while k < table.len() {
        let e = table[k];
        let n = table[k..].iter().take_while(|&&x| x == e).count().min(u32::MAX as usize);
        runs.push(n as u32);
        runs.push(e);
        k += n;
    }
    w.u32s_owned(runs);
}

/// Decodes [`write_runs`] into exactly `len` entries (a run past `len` is an error, not an
/// allocation).
fn read_runs(r: &mut Reader, len: u64, what: &str) -> Result<Vec<u32>, LayoutFileError> {
    let runs = r.u32s(what)?;
    if runs.len() % 2 != 0 {
        return Err(LayoutFileError::Invalid {
            path: r.path.into(),
            what: format!("{what}: odd run list"),
        });
    }
    let total: u64 = runs.chunks_exact(2).map(|c| c[0] as u64).sum();
    if total != len {
        return Err(LayoutFileError::Invalid {
            path: r.path.into(),
            what: format!("{what}: runs cover {total} texels of {len}"),
        });
    }
    let mut table = Vec::with_capacity(len as usize);
    for c in runs.chunks_exact(2) {
        table.extend(std::iter::repeat_n(c[1], c[0] as usize));
    }
    Ok(table)
}

fn source_code(s: UvSource) -> u32 {
    match s {
        UvSource::Auto => 0,
        UvSource::Mesh => 1,
        UvSource::Unwrap => 2,
    }
}

fn source_from(c: u32) -> Option<UvSource> {
    [UvSource::Auto, UvSource::Mesh, UvSource::Unwrap].get(c as usize).copied()
}

/// The checks a loaded object must pass before any of its indices is trusted.
fn validate_object(o: &UvObject, extent: u32) -> Result<(), String> {
    let a = &o.atlas;
    if a.width == 0 || a.height == 0 || a.width > extent || a.height > extent {
        return Err(format!(
            "atlas {}×{} does not fit the {extent}² virtual texture",
            a.width, a.height
        ));
    }
    if !(a.texels_per_unit.is_finite() && a.texels_per_unit > 0.0) {
        return Err(format!("texels per unit {}", a.texels_per_unit));
    }
    if o.levels() != a.levels() {
        return Err(format!(
            "{} levels for a {}×{} atlas (expected {})",
            o.levels(),
            a.width,
            a.height,
            a.levels()
        ));
    }
    if a.triangle_chart.len() != a.triangle_uv.len() {
        return Err(format!(
            "{} chart ids for {} triangles",
            a.triangle_chart.len(),
            a.triangle_uv.len()
        ));
    }
    if let Some(t) = a
        .triangle_uv
        .iter()
        .position(|t| !t.iter().all(|c| c.is_finite() && c.abs().max_element() <= 1e7))
    {
        return Err(format!("triangle {t} has non-finite or out-of-range UVs"));
    }
    if let Some(t) = a.triangle_chart.iter().position(|&c| c != u32::MAX && c >= a.chart_count) {
        return Err(format!(
            "triangle {t} names chart {} of {}",
            a.triangle_chart[t], a.chart_count
        ));
    }
    let triangles = a.triangle_uv.len() as u64;
    for (l, (table, org)) in o.tables.iter().zip(&o.level_origin).enumerate() {
        let [w, h] = a.level_size(l as u32);
        if table.len() as u64 != w as u64 * h as u64 {
            return Err(format!("level {l}: {} table entries for {w}×{h} texels", table.len()));
        }
        if org[0] % SHADEL != 0
            || org[1] % SHADEL != 0
            || org[0] as u64 + w as u64 > extent as u64
            || org[1] as u64 + h as u64 > extent as u64
        {
            return Err(format!(
                "level {l} at ({}, {}) is not shadel-aligned inside the virtual texture",
                org[0], org[1]
            ));
        }
        if let Some(k) =
            table.iter().position(|&e| e != TABLE_EMPTY && (e & !TABLE_GUTTER) as u64 >= triangles)
        {
            return Err(format!(
                "level {l} texel {k} names triangle {} of {triangles}",
                table[k] & !TABLE_GUTTER
            ));
        }
    }
    Ok(())
}
