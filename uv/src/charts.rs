//! The UV-atlas parameterization of the os-uv baseline (a conventional lightmap atlas, as
//! production engines bake them): charts, their flattening and packing (the `uvunwrap` crate,
//! modelled on xatlas) or the mesh's own UV set repacked, gutter texels around every chart, and
//! the table from every texel centre to the surface point it shades — gutter texels take their
//! nearest chart texel's point (dilation), as lightmap bakers do. Charts are packed on whole 4×4
//! blocks (as for block-compressed lightmaps), so two charts share no texel down to mip level 2.
//!
//! ```
//! use shadel_scene::generate;
//! use shadel_uv::charts::{parameterize, UvOptions};
//! let cube = generate::cuboid("cube", glam::Vec3::ZERO, glam::Vec3::ONE);
//! let atlas = parameterize(&cube, &UvOptions { texels_per_unit: 32.0, ..Default::default() }).unwrap();
//! assert_eq!(atlas.chart_count, 6, "one chart per side");
//! let table = atlas.texel_table();
//! assert!(table.iter().any(|t| t.is_some()));
//! ```

use glam::{Vec2, Vec3};

use shadel_scene::Mesh;

/// Where the charts' UVs come from (`--uv-source`; named `auto`, `mesh`, `unwrap`).
///
/// ```
/// use shadel_uv::charts::UvSource;
/// assert_eq!("mesh".parse::<UvSource>(), Ok(UvSource::Mesh));
/// assert_eq!(UvSource::Unwrap.name(), "unwrap");
/// assert!("charts".parse::<UvSource>().is_err());
/// ```
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum UvSource {
    /// The mesh's own UVs when they are valid and non-overlapping (repacked at the atlas'
    /// density), else an automatic unwrap.
    #[default]
    Auto,
    /// The mesh's own UVs, repacked; missing, degenerate or overlapping UVs are an error.
    Mesh,
    /// Always an automatic unwrap.
    Unwrap,
}

impl UvSource {
    pub const ALL: [UvSource; 3] = [UvSource::Auto, UvSource::Mesh, UvSource::Unwrap];

    /// The name the CLI, the suites and `stats.json` use.
    pub fn name(self) -> &'static str {
        match self {
            UvSource::Auto => "auto",
            UvSource::Mesh => "mesh",
            UvSource::Unwrap => "unwrap",
        }
    }
}

impl std::str::FromStr for UvSource {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        UvSource::ALL
            .into_iter()
            .find(|u| u.name() == s)
            .ok_or_else(|| format!("`{s}`: expected auto, mesh or unwrap"))
    }
}

/// How to build a UV atlas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvOptions {
    pub source: UvSource,
    /// Empty texels kept around each chart (charts are at least twice this apart).
    pub gutter: u32,
    /// Texels per world unit (match the Htex layout's density so both methods shade the same
    /// number of texels per area).
    pub texels_per_unit: f32,
}

impl Default for UvOptions {
    fn default() -> Self {
        UvOptions { source: UvSource::Auto, gutter: 2, texels_per_unit: 64.0 }
    }
}

/// Why a UV atlas could not be built.
#[derive(Debug, thiserror::Error)]
pub enum UvError {
    #[error("mesh `{mesh}`: --uv-source mesh, but {what}")]
    BadMeshUvs { mesh: String, what: String },
    #[error("mesh `{mesh}`: {what}")]
    Invalid { mesh: String, what: String },
    #[error("mesh `{mesh}`: UV unwrap failed: {source}")]
    Unwrap { mesh: String, source: uvunwrap::Error },
}

/// A mesh's charts packed into one atlas page.
#[derive(Clone, Debug, PartialEq)]
pub struct UvAtlas {
    pub width: u32,
    pub height: u32,
    pub texels_per_unit: f32,
    pub chart_count: u32,
    /// Fraction of the page's texels covered by charts.
    pub utilization: f32,
    /// Whether the charts came from the mesh's own UVs.
    pub from_mesh_uvs: bool,
    /// Empty texels kept around each chart ([`UvOptions::gutter`]); the texel table fills them.
    pub gutter: u32,
    /// Per input triangle: its corners in texel units ((0, 0) the corner of texel (0, 0)).
    pub triangle_uv: Vec<[Vec2; 3]>,
    /// Per input triangle: its chart (`u32::MAX` for degenerate triangles without one).
    pub triangle_chart: Vec<u32>,
}

/// Where a texel centre lies on the surface: triangle and barycentrics (of corners 1 and 2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TexelSurface {
    pub triangle: u32,
    pub b1: f32,
    pub b2: f32,
    /// The texel lies in a gutter and took its nearest chart texel's point.
    pub gutter: bool,
}

impl TexelSurface {
    /// The object-space point of this texel on `mesh`.
    pub fn position(&self, mesh: &Mesh) -> Vec3 {
        let [a, b, c] = mesh.triangles[self.triangle as usize].map(|i| mesh.positions[i as usize]);
        a + self.b1 * (b - a) + self.b2 * (c - a)
    }
}

/// The UV texels per unit that shade as many texels per unit area as an Htex object with `edges`
/// edges at level-0 quad resolution `quad_resolution` over `area` (world units²): Htex level 0
/// holds E·R² texels, a UV atlas t² per unit area of chart.
pub fn density_matching_htex(edges: usize, quad_resolution: u32, area: f64) -> f32 {
    (quad_resolution as f64 * (edges as f64 / area.max(1e-30)).sqrt()) as f32
}

/// Barycentrics (b1, b2) of `p` in the UV triangle `t`, or None when degenerate.
fn barycentric(t: &[Vec2; 3], p: Vec2) -> Option<(f32, f32)> {
    let (e1, e2, d) = (t[1] - t[0], t[2] - t[0], p - t[0]);
    let det = e1.perp_dot(e2);
    if det.is_nan() || det.abs() <= 1e-12 {
        return None;
    }
    Some((d.perp_dot(e2) / det, e1.perp_dot(d) / det))
}

/// The texel centres a UV triangle covers (centre inside or on its edges), with barycentrics.
fn covered_texels(
    t: &[Vec2; 3],
    width: u32,
    height: u32,
) -> impl Iterator<Item = (u32, u32, f32, f32)> + '_ {
    let lo = t[0].min(t[1]).min(t[2]);
    let hi = t[0].max(t[1]).max(t[2]);
    let (x0, y0) = ((lo.x - 0.5).ceil().max(0.0) as u32, (lo.y - 0.5).ceil().max(0.0) as u32);
    let (x1, y1) = (
        ((hi.x - 0.5).floor().max(-1.0) + 1.0).min(width as f32) as u32,
        ((hi.y - 0.5).floor().max(-1.0) + 1.0).min(height as f32) as u32,
    );
    (y0..y1).flat_map(move |y| (x0..x1).map(move |x| (x, y))).filter_map(move |(x, y)| {
        let (b1, b2) = barycentric(t, Vec2::new(x as f32 + 0.5, y as f32 + 0.5))?;
        const EPS: f32 = -1e-5;
        (b1 >= EPS && b2 >= EPS && 1.0 - b1 - b2 >= EPS).then_some((x, y, b1, b2))
    })
}

/// Checks the mesh's own UVs: present, finite, every triangle with positive area in UV space
/// and no two triangles covering the same point (tested on a 512² raster of their unit square).
fn check_mesh_uvs(mesh: &Mesh) -> Result<(), String> {
    if mesh.uvs.len() != mesh.positions.len() {
        return Err("it has no texture coordinates".into());
    }
    if let Some(i) = mesh.uvs.iter().position(|t| !t.is_finite()) {
        return Err(format!("texture coordinate {i} is not finite"));
    }
    let (lo, hi) = mesh
        .uvs
        .iter()
        .fold((Vec2::splat(f32::MAX), Vec2::splat(f32::MIN)), |(l, h), &t| (l.min(t), h.max(t)));
    let size = (hi - lo).max(Vec2::splat(1e-30));
    const R: u32 = 512;
    let mut owner = vec![u32::MAX; (R * R) as usize];
    for (k, tri) in mesh.triangles.iter().enumerate() {
        let t = tri.map(|i| (mesh.uvs[i as usize] - lo) / size * R as f32);
        let area = (t[1] - t[0]).perp_dot(t[2] - t[0]);
        let world = mesh.face_normal(k) != Vec3::ZERO;
        if world && (area.is_nan() || area.abs() <= 1e-9) {
            return Err(format!("triangle {k} has no area in UV space"));
        }
        // Strictly inside only: triangles sharing an edge may both touch its texel centres.
        for (x, y, b1, b2) in covered_texels(&t, R, R) {
            if b1 <= 1e-4 || b2 <= 1e-4 || 1.0 - b1 - b2 <= 1e-4 {
                continue;
            }
            let o = &mut owner[(y * R + x) as usize];
            if *o != u32::MAX && *o != k as u32 {
                return Err(format!("triangles {} and {k} overlap in UV space", *o));
            }
            *o = k as u32;
        }
    }
    Ok(())
}

/// Builds the UV atlas of `mesh` (object space; the caller folds the instance's scale into
/// `texels_per_unit`).
pub fn parameterize(mesh: &Mesh, options: &UvOptions) -> Result<UvAtlas, UvError> {
    let invalid = |what: String| UvError::Invalid { mesh: mesh.name.clone(), what };
    if !(options.texels_per_unit.is_finite() && options.texels_per_unit > 0.0) {
        return Err(invalid(format!(
            "texels per unit {} must be positive",
            options.texels_per_unit
        )));
    }
    if options.gutter > 64 {
        return Err(invalid(format!("gutter {} texels: at most 64", options.gutter)));
    }
    let use_mesh_uvs = match options.source {
        UvSource::Unwrap => false,
        UvSource::Mesh => {
            check_mesh_uvs(mesh)
                .map_err(|what| UvError::BadMeshUvs { mesh: mesh.name.clone(), what })?;
            true
        }
        UvSource::Auto => check_mesh_uvs(mesh).is_ok(),
    };
    let positions: Vec<[f32; 3]> = mesh.positions.iter().map(|p| p.to_array()).collect();
    let indices: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
    let uvs: Vec<[f32; 2]> = mesh.uvs.iter().map(|t| t.to_array()).collect();
    let input = uvunwrap::MeshInput {
        existing_uvs: use_mesh_uvs.then_some(&uvs[..]),
        ..uvunwrap::MeshInput::new(&positions, &indices)
    };
    let unwrap_options = uvunwrap::Options {
        density: uvunwrap::Density::Fixed {
            texels_per_unit: options.texels_per_unit,
            page_size: None,
        },
        padding: options.gutter,
        // Charts on whole 4×4 blocks that no other chart shares (as block-compressed lightmaps
        // are packed): at mip levels 1 and 2 no two charts share a texel. Measured on Spot in a
        // box (64², direct light): seam relMSE 0.31 → 0.064.
        block_align: true,
        ..Default::default()
    };
    let atlas = uvunwrap::generate(&[input], &unwrap_options)
        .map_err(|source| UvError::Unwrap { mesh: mesh.name.clone(), source })?;
    let out = &atlas.meshes[0];
    let texel = Vec2::new(atlas.width as f32, atlas.height as f32);
    let mut triangle_uv = Vec::with_capacity(mesh.triangles.len());
    let mut triangle_chart = Vec::with_capacity(mesh.triangles.len());
    for t in out.indices.chunks_exact(3) {
        let v = [t[0], t[1], t[2]].map(|i| out.vertices[i as usize]);
        triangle_uv.push(v.map(|v| Vec2::from(v.uv) * texel));
        triangle_chart.push(v.iter().find_map(|v| v.chart).unwrap_or(u32::MAX));
    }
    Ok(UvAtlas {
        width: atlas.width,
        height: atlas.height,
        texels_per_unit: atlas.texels_per_unit,
        chart_count: atlas.chart_count,
        utilization: atlas.utilization,
        from_mesh_uvs: use_mesh_uvs,
        gutter: options.gutter,
        triangle_uv,
        triangle_chart,
    })
}

/// Levels of an atlas' mip chain at most (as many as the shaders' objects hold).
pub const MAX_LEVELS: u32 = 8;
/// A surface-table entry with no surface point (neither chart nor gutter).
pub const TABLE_EMPTY: u32 = u32::MAX;
/// Bit of a surface-table entry that marks a gutter texel (the rest is its triangle).
pub const TABLE_GUTTER: u32 = 1 << 31;

/// Barycentrics (b1, b2) of the point of UV triangle `t` nearest to `p` (Ericson's closest point
/// on a triangle, in 2D): `p`'s own barycentrics when it lies inside. Twin of
/// `uv_closest_barycentric` in `uv_surface.glsl`.
pub fn closest_barycentric(t: &[Vec2; 3], p: Vec2) -> (f32, f32) {
    let (a, b, c) = (t[0], t[1], t[2]);
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (0.0, 0.0);
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (1.0, 0.0);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return if v.is_finite() { (v, 0.0) } else { (0.0, 0.0) };
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (0.0, 1.0);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return if w.is_finite() { (0.0, w) } else { (0.0, 0.0) };
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return if w.is_finite() { (1.0 - w, w) } else { (0.0, 0.0) };
    }
    let denom = va + vb + vc;
    if !denom.is_finite() || denom <= 0.0 {
        return (0.0, 0.0);
    }
    (vb / denom, vc / denom)
}

impl UvAtlas {
    /// An atlas of no triangles (a base for struct updates).
    pub fn empty() -> Self {
        UvAtlas {
            width: 1,
            height: 1,
            texels_per_unit: 1.0,
            chart_count: 0,
            utilization: 0.0,
            from_mesh_uvs: false,
            gutter: 0,
            triangle_uv: Vec::new(),
            triangle_chart: Vec::new(),
        }
    }

    /// Levels of the mip chain: halving down to 8 texels along the longer side (one shadel),
    /// at most [`MAX_LEVELS`].
    pub fn levels(&self) -> u32 {
        let side = self.width.max(self.height).max(1);
        (1 + (side / 8).max(1).ilog2()).min(MAX_LEVELS)
    }

    /// Texels of `level` (each level halves, rounding up; its texel centres sit at
    /// (i + ½)·2^level in level-0 texels).
    pub fn level_size(&self, level: u32) -> [u32; 2] {
        [self.width.div_ceil(1 << level).max(1), self.height.div_ceil(1 << level).max(1)]
    }

    /// The surface table of `level`, row by row: per texel [`TABLE_EMPTY`], a chart texel's
    /// triangle, or a gutter texel's triangle | [`TABLE_GUTTER`]. A texel's surface point is
    /// the point of its triangle nearest to its centre in UV ([`UvAtlas::surface_at`]): the
    /// centre itself for chart texels.
    ///
    /// Chart texels are those whose centre a triangle covers (the first such triangle); a
    /// triangle that covers no centre (smaller than a texel at coarse levels) takes the texel
    /// under its centroid if that is still empty, so every chart is represented at every level.
    /// Then `max(gutter, 1)` rings of dilation: each empty texel next to a filled one (edge
    /// neighbours before diagonal ones) takes that texel's triangle, as lightmap bakers dilate.
    pub fn surface_table(&self, level: u32) -> Vec<u32> {
        let [w, h] = self.level_size(level);
        let scale = 1.0 / (1u32 << level) as f32;
        let mut table = vec![TABLE_EMPTY; w as usize * h as usize];
        for (k, t) in self.triangle_uv.iter().enumerate() {
            if self.triangle_chart[k] == u32::MAX {
                continue;
            }
            let t = t.map(|c| c * scale);
            let mut any = false;
            for (x, y, _, _) in covered_texels(&t, w, h) {
                any = true;
                let slot = &mut table[(y * w + x) as usize];
                if *slot == TABLE_EMPTY {
                    *slot = k as u32;
                }
            }
            if !any {
                let c = (t[0] + t[1] + t[2]) / 3.0;
                if c.is_finite() && c.x >= 0.0 && c.y >= 0.0 && (c.x as u32) < w && (c.y as u32) < h
                {
                    let slot = &mut table[(c.y as u32 * w + c.x as u32) as usize];
                    if *slot == TABLE_EMPTY {
                        *slot = k as u32;
                    }
                }
            }
        }
        // Dilation without a copy per ring: `ring` holds the ring each texel was filled in, and
        // a texel of ring r only takes from texels of earlier rings.
        let mut ring =
            table.iter().map(|&e| if e == TABLE_EMPTY { u8::MAX } else { 0 }).collect::<Vec<u8>>();
        for r in 1..=self.gutter.clamp(1, 200) as u8 {
            for y in 0..h as i32 {
                for x in 0..w as i32 {
                    let i = (y as u32 * w + x as u32) as usize;
                    if ring[i] != u8::MAX {
                        continue;
                    }
                    let mut best: Option<(i32, u32)> = None;
                    for (dx, dy) in
                        [(-1i32, 0i32), (1, 0), (0, -1), (0, 1), (-1, -1), (1, -1), (-1, 1), (1, 1)]
                    {
                        let (nx, ny) = (x + dx, y + dy);
                        if nx < 0 || ny < 0 || nx >= w as i32 || ny >= h as i32 {
                            continue;
                        }
                        let n = (ny as u32 * w + nx as u32) as usize;
                        if ring[n] < r {
                            let d = dx * dx + dy * dy;
                            if best.is_none_or(|(bd, _)| d < bd) {
                                best = Some((d, table[n] | TABLE_GUTTER));
                            }
                        }
                    }
                    if let Some((_, e)) = best {
                        table[i] = e;
                        ring[i] = r;
                    }
                }
            }
        }
        table
    }

    /// The surface point of texel (x, y) of `level` with surface-table entry `entry`.
    pub fn surface_at(&self, level: u32, x: u32, y: u32, entry: u32) -> Option<TexelSurface> {
        if entry == TABLE_EMPTY {
            return None;
        }
        let triangle = entry & !TABLE_GUTTER;
        let t = self.triangle_uv.get(triangle as usize)?;
        let centre = (Vec2::new(x as f32, y as f32) + 0.5) * (1u32 << level) as f32;
        let (b1, b2) = closest_barycentric(t, centre);
        Some(TexelSurface { triangle, b1, b2, gutter: entry & TABLE_GUTTER != 0 })
    }

    /// For every level-0 texel (row by row, `width × height`): the surface point its centre
    /// shades ([`UvAtlas::surface_table`] decoded).
    pub fn texel_table(&self) -> Vec<Option<TexelSurface>> {
        let w = self.width;
        self.surface_table(0)
            .iter()
            .enumerate()
            .map(|(i, &e)| self.surface_at(0, i as u32 % w, i as u32 / w, e))
            .collect()
    }

    /// Where a surface point (triangle, barycentrics) lies in the atlas, in texel units.
    pub fn uv_of(&self, triangle: u32, b1: f32, b2: f32) -> Vec2 {
        let t = &self.triangle_uv[triangle as usize];
        t[0] + b1 * (t[1] - t[0]) + b2 * (t[2] - t[0])
    }

    /// Chart texels whose 4-neighbourhood holds a texel of another chart or no chart: the texels
    /// where a bilinear filter reads across a chart boundary.
    pub fn boundary_texels(&self, table: &[Option<TexelSurface>]) -> Vec<bool> {
        let (w, h) = (self.width as i32, self.height as i32);
        let chart = |x: i32, y: i32| -> Option<u32> {
            if x < 0 || y < 0 || x >= w || y >= h {
                return None;
            }
            table[(y * w + x) as usize]
                .filter(|s| !s.gutter)
                .map(|s| self.triangle_chart[s.triangle as usize])
        };
        (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| match chart(x, y) {
                None => false,
                Some(c) => [(1, 0), (-1, 0), (0, 1), (0, -1)]
                    .iter()
                    .any(|&(dx, dy)| chart(x + dx, y + dy) != Some(c)),
            })
            .collect()
    }
}
