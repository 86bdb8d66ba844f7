//! The Htex atlas (Li & Guo, Figure 3): per object, quads laid out in scan-line order in a
//! rectangle, one rectangle per level; all rectangles of all objects packed into one virtual
//! texture by a skyline packer, in units of shadels (8×8 texels) so no shadel spans two
//! rectangles.
//!
//! **Quad resolution rule.** Per object, R = 2^k is the smallest power of two with
//! R ≥ `texel_density` × (world size of the largest quad), clamped to
//! [`min_quad_resolution`, `max_quad_resolution`]; a quad's world size is the square root of its
//! area (the two sub-triangles that share its edge: a third of each adjacent face). Levels run
//! from R down to 2 (the coarsest is the persistent layer).

use glam::{Mat4, Vec3};

use super::mesh::{HalfedgeMesh, NONE};
use super::texture::level_resolution;

/// Texels per side of a shadel.
pub const SHADEL: u32 = 8;

/// How to lay out the atlas. `Copy + Hash + Eq` (densities are stored as bits).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AtlasConfig {
    /// Side of the square virtual texture, in texels (a multiple of 8).
    pub virtual_extent: u32,
    /// Texels per world unit wanted along a quad at level 0.
    pub texel_density: f32,
    pub min_quad_resolution: u32,
    pub max_quad_resolution: u32,
}

/// The virtual extent `shadel bake` and layouts built at load time use unless told otherwise.
/// The paper's texture is 49152×32768, but what an extent costs grows with its square whatever
/// the scene uses — the shadel owner table ((extent/8)² × 4 B), the page table and prez's
/// footprint mask (one bit per virtual texel: 8 MiB at 8192², 288 MiB at 49152²), and the
/// allocator scans every shadel group each frame: at 49152² that is 144 MiB of tables, 54 MiB of
/// other graph resources and 18 ms of allocation per frame on lavapipe, against 4 MiB, 26 MiB and
/// 0.6 ms at 8192² (`cargo bench --bench virtual_extent`). The automatic density always fits
/// (it halves until the atlas does), so a larger extent only buys finer texels in big scenes.
pub const DEFAULT_VIRTUAL_EXTENT: u32 = 8192;

/// The largest virtual extent: texel coordinates stay below 2^16, the shadel table ((extent / 8)²
/// entries) and pool indices (slot · 64 + texel) within u32.
pub const MAX_VIRTUAL_EXTENT: u32 = 65536;

impl AtlasConfig {
    /// Checks the ranges every size computation relies on.
    pub fn validate(&self) -> Result<(), AtlasError> {
        let bad = |m: String| Err(AtlasError::Config(m));
        if self.virtual_extent == 0
            || !self.virtual_extent.is_multiple_of(64)
            || self.virtual_extent > MAX_VIRTUAL_EXTENT
        {
            return bad(format!(
                "virtual extent {} must be a multiple of 64 in 64..={MAX_VIRTUAL_EXTENT}",
                self.virtual_extent
            ));
        }
        if !(self.texel_density > 0.0 && self.texel_density.is_finite()) {
            return bad(format!("texel density {} must be positive", self.texel_density));
        }
        // The shaders hold at most 8 levels per object: 2^8 at level 0.
        let pow2 = |r: u32| r.is_power_of_two() && (2..=256).contains(&r);
        if !pow2(self.min_quad_resolution)
            || !pow2(self.max_quad_resolution)
            || self.min_quad_resolution > self.max_quad_resolution
        {
            return bad(format!(
                "quad resolutions {}..={} must be powers of two in 2..=256, the smallest first",
                self.min_quad_resolution, self.max_quad_resolution
            ));
        }
        Ok(())
    }
}

impl Default for AtlasConfig {
    fn default() -> Self {
        AtlasConfig {
            virtual_extent: DEFAULT_VIRTUAL_EXTENT,
            texel_density: 64.0,
            min_quad_resolution: 2,
            max_quad_resolution: 64,
        }
    }
}

/// Where one object's quads live, per level.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ObjectLayout {
    /// log2 of the level-0 quad resolution.
    pub quad_log2: u32,
    pub levels: u32,
    /// Quads per row of the object's rectangle, and rows.
    pub cols: u32,
    pub rows: u32,
    /// Top-left texel of the object's rectangle at each level.
    pub level_origin: Vec<[u32; 2]>,
}

impl ObjectLayout {
    /// Resolution of a quad at `level`.
    pub fn resolution(&self, level: u32) -> u32 {
        level_resolution(self.quad_log2, level)
    }

    /// Size in texels of the rectangle at `level`, before rounding to shadels.
    pub fn level_size(&self, level: u32) -> [u32; 2] {
        let r = self.resolution(level);
        [self.cols * r, self.rows * r]
    }

    /// Virtual-texture texel of texel (i, j) of quad `edge` at `level`.
    #[inline]
    pub fn texel_address(&self, level: u32, edge: u32, i: u32, j: u32) -> [u32; 2] {
        let r = self.resolution(level);
        let o = self.level_origin[level as usize];
        [o[0] + (edge % self.cols) * r + i, o[1] + (edge / self.cols) * r + j]
    }
}

/// The whole atlas: one layout per object and how well the packer did.
#[derive(Clone, Debug, PartialEq)]
pub struct AtlasLayout {
    pub config: AtlasConfig,
    pub objects: Vec<ObjectLayout>,
    /// Texels of all rectangles (rounded to shadels) over the texels of the bounding box of the
    /// packed area.
    pub packing_efficiency: f64,
    /// Rows of the virtual texture used (texels).
    pub used_height: u32,
}

/// Why a layout could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AtlasError {
    #[error("the scene does not fit the virtual texture: {needed_texels} texels requested ({rects} rectangles, widest {widest} texels), the {extent}×{extent} virtual texture holds {capacity}; lower the texel density (now {density} texels per unit) or raise the virtual extent")]
    DoesNotFit {
        needed_texels: u64,
        rects: usize,
        widest: u32,
        extent: u32,
        capacity: u64,
        density: f32,
    },
    #[error("invalid atlas configuration: {0}")]
    Config(String),
    #[error("object `{object}` (instance {instance}) has no face left to shade: all {input} of its faces are degenerate, duplicate or invalid ({degenerate} degenerate, {duplicate} duplicate, {invalid} invalid)")]
    Empty {
        object: String,
        instance: usize,
        input: usize,
        degenerate: usize,
        duplicate: usize,
        invalid: usize,
    },
}

/// Texels along an object's own bounding-box diagonal at the automatic density.
pub const AUTO_TEXELS_PER_DIAGONAL: f32 = 1024.0;

/// 1024 texels along the diagonal of the world-space bounds of `instances` (the config's
/// default for empty or degenerate bounds).
fn density_over<'a>(
    scene: &shadel_scene::Scene,
    instances: impl IntoIterator<Item = &'a shadel_scene::Instance>,
) -> f32 {
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for inst in instances {
        for p in &scene.meshes[inst.mesh as usize].positions {
            let w = inst.transform.transform_point3(*p);
            lo = lo.min(w);
            hi = hi.max(w);
        }
    }
    let diag = (hi - lo).length();
    if diag.is_finite() && diag > 0.0 {
        AUTO_TEXELS_PER_DIAGONAL / diag
    } else {
        AtlasConfig::default().texel_density
    }
}

/// The automatic density of instance `i`: its own override, else 1024 texels along the diagonal
/// of its own world-space bounding box — independent of the scene's units and of every other
/// object (a large, distant object does not coarsen the others).
pub fn object_density(scene: &shadel_scene::Scene, i: usize) -> f32 {
    let inst = &scene.instances[i];
    inst.texel_density.unwrap_or_else(|| density_over(scene, [inst]))
}

/// A texel density that does not depend on the scene's units: 1024 texels along the diagonal
/// of the scene's world-space bounding box (one density for every object).
pub fn auto_density(scene: &shadel_scene::Scene) -> f32 {
    density_over(scene, &scene.instances)
}

/// Level-0 quad resolution (log2) for `mesh` under `transform`, by the rule in the module docs.
pub fn quad_log2_for(mesh: &HalfedgeMesh, transform: Mat4, config: &AtlasConfig) -> u32 {
    quad_log2_at(mesh, transform, config, config.texel_density)
}

/// [`quad_log2_for`] at texel density `density` instead of the config's.
pub fn quad_log2_at(
    mesh: &HalfedgeMesh,
    transform: Mat4,
    config: &AtlasConfig,
    density: f32,
) -> u32 {
    quad_log2_of(largest_quad(mesh, transform), config, density)
}

/// The world size (square root of the area) of the largest quad of `mesh` under `transform`,
/// the input of the quad resolution rule (computed once per object; in parallel over edges).
pub fn largest_quad(mesh: &HalfedgeMesh, transform: Mat4) -> f64 {
    use rayon::prelude::*;
    let world: Vec<Vec3> =
        mesh.positions.par_iter().map(|p| transform.transform_point3(*p)).collect();
    (0..mesh.edge_count())
        .into_par_iter()
        .map(|e| {
            let h = mesh.edge_halfedge[e];
            let mut area = 0.0f64;
            for x in [h, mesh.twin(h)] {
                if x == NONE {
                    continue;
                }
                let f = 3 * (x / 3) as usize;
                let [a, b, c] = [0, 1, 2].map(|k| world[mesh.vert[f + k] as usize].as_dvec3());
                area += (b - a).cross(c - a).length() / 6.0; // a third of the face
            }
            if area.is_finite() {
                area.sqrt()
            } else {
                0.0
            }
        })
        .reduce(|| 0.0, f64::max)
}

/// The level-0 quad resolution (log2) for an object whose largest quad is `largest` world units
/// across, at texel density `density` (the rule in the module docs).
pub fn quad_log2_of(largest: f64, config: &AtlasConfig, density: f32) -> u32 {
    // Clamped before the integer conversion: a huge density must not overflow it.
    let want =
        (largest * density as f64).ceil().clamp(1.0, config.max_quad_resolution.max(2) as f64);
    let r = (want as u64)
        .next_power_of_two()
        .clamp(config.min_quad_resolution.max(2) as u64, config.max_quad_resolution.max(2) as u64);
    r.trailing_zeros()
}

/// A skyline bottom-left packer over a `width`-wide strip of unlimited height.
pub struct Skyline {
    width: u32,
    /// (x, width, height) segments covering [0, width).
    segments: Vec<(u32, u32, u32)>,
}

impl Skyline {
    pub fn new(width: u32) -> Self {
        Skyline { width, segments: vec![(0, width, 0)] }
    }

    /// Places a w×h rectangle at the lowest position (then leftmost); returns its (x, y).
    pub fn place(&mut self, w: u32, h: u32) -> Option<(u32, u32)> {
        if w > self.width {
            return None;
        }
        let mut best: Option<(u32, u32, usize)> = None; // (y, x, first segment)
        for i in 0..self.segments.len() {
            let x = self.segments[i].0;
            if x + w > self.width {
                break;
            }
            // The rectangle rests on the highest segment it spans.
            let mut y = 0;
            let mut covered = 0;
            let mut j = i;
            while covered < w && j < self.segments.len() {
                y = y.max(self.segments[j].2);
                covered += self.segments[j].1;
                j += 1;
            }
            if best.is_none_or(|(by, bx, _)| (y, x) < (by, bx)) {
                best = Some((y, x, i));
            }
        }
        let (y, x, i) = best?;
        // Replace the spanned segments by the new top and whatever remains of the last one.
        let mut remaining = w;
        let j = i;
        while remaining > 0 {
            let (sx, sw, sh) = self.segments[j];
            if sw <= remaining {
                remaining -= sw;
                self.segments.remove(j);
            } else {
                self.segments[j] = (sx + remaining, sw - remaining, sh);
                remaining = 0;
            }
        }
        self.segments.insert(i, (x, w, y + h));
        // Merge neighbours of equal height.
        let mut k = 0;
        while k + 1 < self.segments.len() {
            if self.segments[k].2 == self.segments[k + 1].2 {
                self.segments[k].1 += self.segments[k + 1].1;
                self.segments.remove(k + 1);
            } else {
                k += 1;
            }
        }
        Some((x, y))
    }
}

/// Lays out `objects` (each a mesh and the quad resolution log2 chosen for it).
pub fn layout(
    objects: &[(&HalfedgeMesh, u32)],
    config: &AtlasConfig,
) -> Result<AtlasLayout, AtlasError> {
    config.validate()?;
    let extent_shadels = config.virtual_extent / SHADEL;
    let mut layouts: Vec<ObjectLayout> = objects
        .iter()
        .map(|&(mesh, quad_log2)| {
            let n = mesh.edge_count().max(1) as u32;
            let cols = (n as f64).sqrt().ceil() as u32;
            let rows = n.div_ceil(cols);
            let levels = quad_log2.max(1);
            ObjectLayout {
                quad_log2,
                levels,
                cols,
                rows,
                level_origin: vec![[0, 0]; levels as usize],
            }
        })
        .collect();
    // Every (object, level) rectangle in shadels, tallest first.
    let mut rects: Vec<(usize, u32, u32, u32)> = Vec::new();
    for (o, l) in layouts.iter().enumerate() {
        for level in 0..l.levels {
            let [w, h] = l.level_size(level);
            rects.push((o, level, w.div_ceil(SHADEL), h.div_ceil(SHADEL)));
        }
    }
    rects.sort_by_key(|&(o, l, w, h)| (std::cmp::Reverse(h), std::cmp::Reverse(w), o, l));
    let needed: u64 =
        rects.iter().map(|r| r.2 as u64 * r.3 as u64 * (SHADEL * SHADEL) as u64).sum();
    let fail = |rects: &[(usize, u32, u32, u32)]| AtlasError::DoesNotFit {
        needed_texels: needed,
        rects: rects.len(),
        widest: rects.iter().map(|r| r.2 * SHADEL).max().unwrap_or(0),
        extent: config.virtual_extent,
        capacity: config.virtual_extent as u64 * config.virtual_extent as u64,
        density: config.texel_density,
    };
    let mut sky = Skyline::new(extent_shadels);
    let mut top = 0u32;
    for &(o, level, w, h) in &rects {
        let Some((x, y)) = sky.place(w, h) else { return Err(fail(&rects)) };
        if y + h > extent_shadels {
            return Err(fail(&rects));
        }
        top = top.max(y + h);
        layouts[o].level_origin[level as usize] = [x * SHADEL, y * SHADEL];
    }
    let used_width = sky.segments.iter().filter(|s| s.2 > 0).map(|s| s.0 + s.1).max().unwrap_or(0);
    let bbox = used_width as f64 * top as f64 * (SHADEL * SHADEL) as f64;
    Ok(AtlasLayout {
        config: *config,
        objects: layouts,
        packing_efficiency: if bbox > 0.0 { needed as f64 / bbox } else { 1.0 },
        used_height: top * SHADEL,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn skyline_packs_without_overlap() {
        let mut s = Skyline::new(10);
        let sizes = [(4, 3), (6, 2), (3, 3), (5, 1), (10, 1), (2, 2), (7, 4)];
        let mut placed: Vec<(u32, u32, u32, u32)> = Vec::new();
        for (w, h) in sizes {
            let (x, y) = s.place(w, h).unwrap();
            assert!(x + w <= 10);
            for &(px, py, pw, ph) in &placed {
                let disjoint = x + w <= px || px + pw <= x || y + h <= py || py + ph <= y;
                assert!(disjoint, "({x},{y},{w},{h}) overlaps ({px},{py},{pw},{ph})");
            }
            placed.push((x, y, w, h));
        }
        assert!(s.place(11, 1).is_none());
    }
}
