//! Htex texels on the CPU and the seamless filter (Barbier & Dupuy, with true fractional
//! bilinear weights and consistent corners; ARCHITECTURE §5).
//!
//! Every edge owns an R×R quad of texels per level (R = 2^(base − level), at least 2). Texel
//! (i, j) of a quad has its centre at x = (i + ½)/R, y = (j + ½)/R. The filter evaluates a
//! bilinear kernel in the quads of h, next(h) and prev(h), each restricted to the texels inside
//! its own quad, and divides by the sum of the weights. Within half a texel of a vertex or a
//! face centroid only corner texels carry weight, so making all corner texels around a vertex
//! (and around a centroid) equal makes the filter continuous everywhere, at any valence.
//! Across a crease ([`CreaseRule`]) each face reads only its own half of the edge's quad: the
//! filter is then continuous within every smooth region and deliberately not across sharp edges.

use glam::{Vec2, Vec3, Vec4};

use super::chart::{halfedge_to_quad, position, quad_to_halfedge, to_next, to_prev, ChartPoint};
use super::mesh::{HalfedgeMesh, NONE};
use crate::union_find::DisjointSets;

/// Resolution of level `level` for base resolution 2^`base_log2` (never below 2).
#[inline]
pub fn level_resolution(base_log2: u32, level: u32) -> u32 {
    1 << base_log2.saturating_sub(level).max(1)
}

/// When the filter treats an edge as sharp: its two faces' normals (object space) differ by more
/// than `degrees`. Across such a crease the filter reads only the query face's half of the
/// edge's quad, so light does not bleed around a corner (a thin object's lit side into its dark
/// side at a grazing view, a red wall onto the floor it meets).
///
/// ```
/// use shadel_htex::CreaseRule;
/// assert!(CreaseRule::from_degrees(45.0).is_crease(glam::Vec3::X, glam::Vec3::Y));
/// assert!(!CreaseRule::SMOOTH.is_crease(glam::Vec3::X, -glam::Vec3::X));
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CreaseRule {
    /// Cosine of the crease angle; −1 (180°): no edge is a crease.
    pub cos: f32,
}

impl CreaseRule {
    /// The filter blends across every edge (the plain seamless filter).
    pub const SMOOTH: CreaseRule = CreaseRule { cos: -1.0 };

    pub fn from_degrees(degrees: f32) -> Self {
        CreaseRule { cos: if degrees >= 180.0 { -1.0 } else { degrees.to_radians().cos() } }
    }

    /// Whether faces with (unnormalized) normals `a` and `b` meet at a crease.
    #[inline]
    pub fn is_crease(self, a: Vec3, b: Vec3) -> bool {
        normals_cos(a, b) < self.cos
    }

    /// Which half of h's quad the charts of h's face read. Mirrors `htex_chart`'s half, which reads
    /// the same [`edge_cos`] from a table made when the scene is uploaded.
    pub fn quad_half(self, mesh: &HalfedgeMesh, h: u32) -> QuadHalf {
        // −1 (180°): no edge is a crease, without reading the mesh (as `htex_is_crease_edge`).
        if self.cos <= -1.0 {
            return QuadHalf::Both;
        }
        // Not a crease unless strictly below the threshold (a NaN cosine is no crease).
        if edge_cos(mesh, mesh.edge[h as usize]).partial_cmp(&self.cos)
            != Some(std::cmp::Ordering::Less)
        {
            QuadHalf::Both
        } else if mesh.is_edge_owner(h) {
            QuadHalf::Owner
        } else {
            QuadHalf::Twin
        }
    }
}

/// Unnormalized object-space normal of face `f`.
fn face_normal(mesh: &HalfedgeMesh, f: u32) -> Vec3 {
    let p = |k: u32| mesh.positions[mesh.vert[(3 * f + k) as usize] as usize];
    (p(1) - p(0)).cross(p(2) - p(0))
}

/// Cosine of the angle between two (unnormalized) normals; 1 where one is degenerate.
#[inline]
fn normals_cos(a: Vec3, b: Vec3) -> f32 {
    let l = a.length() * b.length();
    if l > 0.0 {
        a.dot(b) / l
    } else {
        1.0
    }
}

/// Cosine of the angle between the object-space normals of edge `e`'s two faces (1 on a
/// boundary: a boundary edge is no crease, its missing half mirrors the present one). The
/// crease rule compares it with its own cosine; the GPU reads it per edge from a table
/// (`HTEX_EDGE_COS`) instead of computing four face normals per pixel.
pub fn edge_cos(mesh: &HalfedgeMesh, e: u32) -> f32 {
    let h = mesh.edge_halfedge[e as usize];
    match mesh.twin(h) {
        NONE => 1.0,
        t => normals_cos(face_normal(mesh, mesh.face(h)), face_normal(mesh, mesh.face(t))),
    }
}

/// [`edge_cos`] of every edge, in edge order (in parallel: it is read at scene upload).
pub fn edge_cos_table(mesh: &HalfedgeMesh) -> Vec<f32> {
    use rayon::prelude::*;
    (0..mesh.edge_count() as u32).into_par_iter().map(|e| edge_cos(mesh, e)).collect()
}

/// The texels of a quad a chart may read (`HTEX_HALF_*` in `htex.glsl`): all, or across a
/// crease only its own face's half — the owner's x + y ≤ 1 (the diagonal's texels are shaded on
/// the owner's face), the twin's x + y > 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum QuadHalf {
    Both,
    Owner,
    Twin,
}

impl QuadHalf {
    #[inline]
    fn contains(self, r: u32, i: i64, j: i64) -> bool {
        match self {
            QuadHalf::Both => true,
            QuadHalf::Owner => i + j < r as i64,
            QuadHalf::Twin => i + j >= r as i64,
        }
    }
}

/// The charts of p's face that the filter reads (p, next, prev) with the quad half each reads.
pub fn face_charts(
    mesh: &HalfedgeMesh,
    crease: CreaseRule,
    p: ChartPoint,
) -> [(ChartPoint, QuadHalf); 3] {
    [
        p,
        ChartPoint { h: mesh.next(p.h), uv: to_next(p.uv) },
        ChartPoint { h: mesh.prev(p.h), uv: to_prev(p.uv) },
    ]
    .map(|c| (c, crease.quad_half(mesh, c.h)))
}

/// The texels of an `r`×`r` quad with nonzero bilinear weight at `xy` in `half` (at most 4), as
/// (i, j, weight). Shared by the filter and by prez's footprint marking; mirrors
/// `htex_bilinear_taps` in `htex.glsl`.
pub fn bilinear_taps(r: u32, xy: Vec2, half: QuadHalf) -> impl Iterator<Item = (u32, u32, f32)> {
    let (taps, n) = bilinear_taps_array(r, xy, half);
    taps.into_iter().take(n)
}

/// [`bilinear_taps`] into a fixed array, in the same order.
#[inline]
fn bilinear_taps_array(r: u32, xy: Vec2, half: QuadHalf) -> ([(u32, u32, f32); 4], usize) {
    let s = xy * r as f32 - Vec2::splat(0.5);
    let base = s.floor();
    let f = s - base;
    let (i0, j0) = (base.x as i64, base.y as i64);
    let rr = r as i64;
    let mut out = [(0, 0, 0.0); 4];
    let mut n = 0;
    for (dj, wy) in [(0i64, 1.0 - f.y), (1, f.y)] {
        for (di, wx) in [(0i64, 1.0 - f.x), (1, f.x)] {
            let (i, j, w) = (i0 + di, j0 + dj, wx * wy);
            if i >= 0 && i < rr && j >= 0 && j < rr && wy > 0.0 && w > 0.0 && half.contains(r, i, j)
            {
                out[n] = (i as u32, j as u32, w);
                n += 1;
            }
        }
    }
    (out, n)
}

/// The seamless bilinear filter at `p` on a level of resolution `r`, reading across an edge only
/// where `crease` says it is smooth. `fetch(edge, i, j)` reads a texel. Mirrors
/// `htex_filter_bilinear` in `htex.glsl`.
pub fn filter_bilinear(
    mesh: &HalfedgeMesh,
    crease: CreaseRule,
    r: u32,
    fetch: impl Fn(u32, u32, u32) -> Vec4,
    p: ChartPoint,
) -> Vec4 {
    filter_charts(mesh, &face_charts(mesh, crease, p), r, &fetch)
}

/// The filter over p's face charts: the weighted mean of [`filter_taps`].
fn filter_charts(
    mesh: &HalfedgeMesh,
    charts: &[(ChartPoint, QuadHalf); 3],
    r: u32,
    fetch: &impl Fn(u32, u32, u32) -> Vec4,
) -> Vec4 {
    filter_taps(mesh, charts, r).mean(fetch)
}

/// The (edge, i, j, weight) taps the filter reads on a level of resolution `r` at p's face
/// charts (at most 12), shared by the filter and prez's footprint marking. A point exactly on a
/// crease edge (on its twin's side) can have no weight in its own half; it then reads both
/// halves, as the smooth filter does.
pub fn filter_taps(mesh: &HalfedgeMesh, charts: &[(ChartPoint, QuadHalf); 3], r: u32) -> Taps {
    let mut taps = Taps { n: 0, taps: [(0, 0, 0, 0.0); 12] };
    for both in [false, true] {
        for &(c, half) in charts {
            let (e, xy) = halfedge_to_quad(mesh, c);
            for (i, j, w) in bilinear_taps(r, xy, if both { QuadHalf::Both } else { half }) {
                taps.taps[taps.n] = (e, i, j, w);
                taps.n += 1;
            }
        }
        if taps.n > 0 {
            break;
        }
    }
    taps
}

/// The levels the trilinear filter reads at `lod` (after bias): the level below it and, where
/// `lod` is not a whole level, the one above.
#[inline]
pub fn filter_levels(lod: f32, levels: u32) -> (u32, Option<u32>) {
    let max = levels.saturating_sub(1) as f32;
    let lod = if lod.is_finite() { lod.clamp(0.0, max) } else { 0.0 };
    let l0 = lod.floor() as u32;
    let t = lod - l0 as f32;
    (l0, (t > 0.0 && l0 + 1 < levels).then_some(l0 + 1))
}

/// Whether a pixel at `lod` (after every bias; prez stores `levels` for such a pixel,
/// `virtual_texture::stored_lod`) reads one texel instead of filtering: its footprint
/// spans at least one of the object's coarsest texels along every axis, so one tap drawn by
/// the filter's weights each frame ([`Taps::pick`]) averages to the filter over frames. Mirrors
/// `htex_coarse_one_tap`.
///
/// ```
/// use shadel_htex::texture::coarse_one_tap;
/// assert!(!coarse_one_tap(3, 2.9) && coarse_one_tap(3, 3.0) && !coarse_one_tap(3, f32::NAN));
/// ```
#[inline]
pub fn coarse_one_tap(levels: u32, lod: f32) -> bool {
    lod >= levels.max(1) as f32
}

/// How a pixel reads an object's Htex: which edges the seamless filter does not blend across,
/// and whether a pixel past the coarsest level ([`coarse_one_tap`]) reads one of the filter's
/// taps drawn by weight (stochastic filtering: over frames its mean is the filter's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelFilter {
    pub crease: CreaseRule,
    pub coarse_stochastic: bool,
}

impl PixelFilter {
    /// The (level, edge, i, j) texels a pixel at `p` with `lod` reads: the filter's taps on its
    /// one or two trilinear levels, or the coarsest level's tap that `u` (uniform in [0, 1), per
    /// pixel and frame) draws. Mirrors prez's `mark_footprint` and the gather.
    // The arguments are the GPU function's, one for one.
    #[allow(clippy::too_many_arguments)]
    pub fn texels(
        &self,
        mesh: &HalfedgeMesh,
        base_log2: u32,
        levels: u32,
        p: ChartPoint,
        lod: f32,
        u: f32,
        mut read: impl FnMut(u32, u32, u32, u32),
    ) {
        let charts = face_charts(mesh, self.crease, p);
        if self.coarse_stochastic && coarse_one_tap(levels, lod) {
            let lc = levels.saturating_sub(1);
            if let Some((e, i, j)) =
                filter_taps(mesh, &charts, level_resolution(base_log2, lc)).pick(u)
            {
                read(lc, e, i, j);
            }
            return;
        }
        let (l0, l1) = filter_levels(lod, levels);
        for level in std::iter::once(l0).chain(l1) {
            for &(e, i, j, _) in
                filter_taps(mesh, &charts, level_resolution(base_log2, level)).iter()
            {
                read(level, e, i, j);
            }
        }
    }
}

/// Up to 12 filter taps, without allocating.
#[derive(Clone, Copy, Debug)]
pub struct Taps {
    n: usize,
    taps: [(u32, u32, u32, f32); 12],
}

impl Taps {
    pub fn iter(&self) -> std::slice::Iter<'_, (u32, u32, u32, f32)> {
        self.taps[..self.n].iter()
    }

    /// The (edge, i, j) that `u` in [0, 1) draws with probability proportional to its weight:
    /// the first tap whose running weight exceeds u · Σ weight, summed in the taps' order
    /// (`htex_stochastic_tap`); None without taps.
    pub fn pick(&self, u: f32) -> Option<(u32, u32, u32)> {
        let total: f32 = self.iter().map(|t| t.3).sum();
        let target = u * total;
        let mut running = 0.0f32;
        for &(e, i, j, w) in self.iter() {
            running += w;
            if target < running {
                return Some((e, i, j));
            }
        }
        self.iter().last().map(|&(e, i, j, _)| (e, i, j))
    }

    /// The weighted mean of `fetch(edge, i, j)` over the taps (zero when none has weight).
    pub fn mean(&self, fetch: &impl Fn(u32, u32, u32) -> Vec4) -> Vec4 {
        let (sum, wsum) = self
            .iter()
            .fold((Vec4::ZERO, 0.0f32), |(s, ws), &(e, i, j, w)| (s + w * fetch(e, i, j), ws + w));
        if wsum > 0.0 {
            sum / wsum
        } else {
            Vec4::ZERO
        }
    }
}

/// Trilinear: bilinear on levels ⌊lod⌋ and ⌊lod⌋ + 1, blended. `fetch(level, edge, i, j)`.
pub fn filter_trilinear(
    mesh: &HalfedgeMesh,
    crease: CreaseRule,
    base_log2: u32,
    levels: u32,
    fetch: impl Fn(u32, u32, u32, u32) -> Vec4,
    p: ChartPoint,
    lod: f32,
) -> Vec4 {
    let max = levels.saturating_sub(1) as f32;
    let lod = if lod.is_finite() { lod.clamp(0.0, max) } else { 0.0 };
    let l0 = lod.floor() as u32;
    let t = lod - l0 as f32;
    let charts = face_charts(mesh, crease, p);
    let a = filter_charts(mesh, &charts, level_resolution(base_log2, l0), &|e, i, j| {
        fetch(l0, e, i, j)
    });
    if t <= 0.0 || l0 + 1 >= levels {
        return a;
    }
    let b = filter_charts(mesh, &charts, level_resolution(base_log2, l0 + 1), &|e, i, j| {
        fetch(l0 + 1, e, i, j)
    });
    a + t * (b - a)
}

/// The seamless bilinear filter of several textures (one mesh, one resolution) at many points of
/// one face chart h: the three quads it reads, their owner flags and halves are looked up once,
/// not per point. Each [`FaceFilter::sample`] equals [`HtexTexture::sample`] of each texture at
/// (h, uv) bit for bit (same taps, same order of sums); the seam check evaluates hundreds of
/// millions of points this way.
pub struct FaceFilter<'a, const N: usize> {
    r: u32,
    /// Per chart (h, next(h), prev(h)): the edge's quad holds its x + y ≤ 1 half (the owner's).
    owner: [bool; 3],
    half: [QuadHalf; 3],
    /// Per chart and texture: the quad's r × r texels.
    quads: [[&'a [Vec4]; N]; 3],
}

impl<'a, const N: usize> FaceFilter<'a, N> {
    pub fn new(
        textures: [&'a HtexTexture; N],
        mesh: &HalfedgeMesh,
        crease: CreaseRule,
        level: u32,
        h: u32,
    ) -> Self {
        let r = textures[0].resolution(level);
        debug_assert!(
            textures.iter().all(|t| t.resolution(level) == r),
            "textures of one resolution"
        );
        let hs = [h, mesh.next(h), mesh.prev(h)];
        let n = (r * r) as usize;
        FaceFilter {
            r,
            owner: hs.map(|c| mesh.is_edge_owner(c)),
            half: hs.map(|c| crease.quad_half(mesh, c)),
            quads: hs.map(|c| {
                let e = mesh.edge[c as usize] as usize;
                textures.map(|t| &t.levels[level as usize][e * n..(e + 1) * n])
            }),
        }
    }

    /// The filtered values of every texture at `uv` of h's chart.
    pub fn sample(&self, uv: Vec2) -> [Vec4; N] {
        let charts = [uv, to_next(uv), to_prev(uv)];
        let mut sum = [Vec4::ZERO; N];
        let mut wsum = 0.0f32;
        // As `filter_taps`: both halves only where the face's own have no tap.
        for both in [false, true] {
            for (k, &chart) in charts.iter().enumerate() {
                let xy = if self.owner[k] { chart } else { super::chart::to_twin(chart) };
                let (taps, n) = bilinear_taps_array(
                    self.r,
                    xy,
                    if both { QuadHalf::Both } else { self.half[k] },
                );
                for &(i, j, w) in &taps[..n] {
                    let at = (j * self.r + i) as usize;
                    for (s, q) in sum.iter_mut().zip(&self.quads[k]) {
                        *s += w * q[at];
                    }
                    wsum += w;
                }
            }
            if wsum > 0.0 {
                return sum.map(|s| s / wsum);
            }
        }
        [Vec4::ZERO; N]
    }
}

/// Texel (i, j) of the corner of a quad at quad coordinates `xy` ∈ {0, 1}².
#[inline]
fn corner_texel(r: u32, xy: Vec2) -> (u32, u32) {
    (if xy.x > 0.5 { r - 1 } else { 0 }, if xy.y > 0.5 { r - 1 } else { 0 })
}

/// The sets of corner texels that must agree: one per vertex fan (corners around a vertex
/// reachable through shared edges) and one per face centroid. Each entry is (edge, corner xy);
/// group `g` is `entries[starts[g]..starts[g + 1]]`.
pub struct CornerGroups {
    pub starts: Vec<u32>,
    pub entries: Vec<(u32, Vec2)>,
}

impl CornerGroups {
    pub fn len(&self) -> usize {
        self.starts.len() - 1
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn group(&self, g: usize) -> &[(u32, Vec2)] {
        &self.entries[self.starts[g] as usize..self.starts[g + 1] as usize]
    }
}

/// The [`CornerGroups`] of `mesh`: vertex fans ordered by their lowest halfedge, then the faces.
/// One flat array, filled by counting (a map of a million small lists cost seconds on the 2 M
/// grid, most of it in the allocator and in first touches of fresh memory).
pub fn corner_groups(mesh: &HalfedgeMesh) -> CornerGroups {
    let nh = mesh.halfedge_count();
    // Union-find over halfedges: h and next(twin(h)) leave the same vertex through one fan.
    let mut fans = DisjointSets::new(nh);
    for h in 0..nh as u32 {
        let t = mesh.twin(h);
        if t != NONE {
            let o = mesh.next(t);
            fans.union(h, o);
        }
    }
    // Each fan's root is its lowest halfedge; two candidate entries per halfedge, in halfedge
    // order, the repeats (a quad's corner seen from both of its halfedges) dropped.
    let root: Vec<u32> = (0..nh as u32).map(|h| fans.find(h)).collect();
    let mut slot = vec![NONE; nh];
    let mut capacity: Vec<u32> = Vec::new();
    for h in 0..nh {
        if root[h] == h as u32 {
            slot[h] = capacity.len() as u32;
            capacity.push(0);
        }
    }
    for h in 0..nh {
        capacity[slot[root[h] as usize] as usize] += 2;
    }
    let mut begin = Vec::with_capacity(capacity.len() + 1);
    let mut total = 0u32;
    for &c in &capacity {
        begin.push(total);
        total += c;
    }
    begin.push(total);
    let mut filled = vec![0u32; capacity.len()];
    let mut scratch = vec![(0u32, Vec2::ZERO); total as usize];
    for h in 0..nh as u32 {
        let g = slot[root[h as usize] as usize] as usize;
        // The vertex v(h) is corner (1, 0) of h's chart and (0, 1) of prev(h)'s chart.
        for c in [ChartPoint { h, uv: Vec2::X }, ChartPoint { h: mesh.prev(h), uv: Vec2::Y }] {
            let entry = halfedge_to_quad(mesh, c);
            let at = begin[g] as usize;
            let group = &mut scratch[at..at + filled[g] as usize + 1];
            let (last, seen) = group.split_last_mut().unwrap();
            if !seen.contains(&entry) {
                *last = entry;
                filled[g] += 1;
            }
        }
    }
    // Compacted in place (each group moves down or stays): fresh memory is what costs here.
    let mut starts = Vec::with_capacity(capacity.len() + mesh.face_count() + 1);
    let mut entries = scratch;
    let mut end = 0;
    for g in 0..capacity.len() {
        starts.push(end as u32);
        let at = begin[g] as usize;
        entries.copy_within(at..at + filled[g] as usize, end);
        end += filled[g] as usize;
    }
    entries.truncate(end);
    for f in 0..mesh.face_count() as u32 {
        starts.push(entries.len() as u32);
        entries.extend(
            (0..3).map(|k| halfedge_to_quad(mesh, ChartPoint { h: 3 * f + k, uv: Vec2::ZERO })),
        );
    }
    starts.push(entries.len() as u32);
    CornerGroups { starts, entries }
}

/// Texels of one object at every level: `levels[l][(edge · R_l + j) · R_l + i]`.
#[derive(Clone, Debug, PartialEq)]
pub struct HtexTexture {
    pub base_log2: u32,
    pub levels: Vec<Vec<Vec4>>,
}

impl HtexTexture {
    /// Number of levels from 2^`base_log2` down to 2.
    pub fn level_count(base_log2: u32) -> u32 {
        base_log2.max(1)
    }

    pub fn resolution(&self, level: u32) -> u32 {
        level_resolution(self.base_log2, level)
    }

    /// Texel (i, j) of quad `edge` at `level`.
    #[inline]
    pub fn texel(&self, level: u32, edge: u32, i: u32, j: u32) -> Vec4 {
        let r = self.resolution(level);
        self.levels[level as usize][((edge * r + j) * r + i) as usize]
    }

    #[inline]
    fn texel_mut(&mut self, level: u32, edge: u32, i: u32, j: u32) -> &mut Vec4 {
        let r = self.resolution(level);
        &mut self.levels[level as usize][((edge * r + j) * r + i) as usize]
    }

    /// Bakes `signal(object-space position)` into every texel of every level, then makes corners
    /// consistent and boundary halves mirror their present halves.
    pub fn bake(mesh: &HalfedgeMesh, base_log2: u32, signal: impl Fn(Vec3) -> Vec4 + Sync) -> Self {
        Self::bake_with_groups(mesh, &corner_groups(mesh), base_log2, signal)
    }

    /// [`HtexTexture::bake`] with `mesh`'s [`corner_groups`] made once for several textures.
    pub fn bake_with_groups(
        mesh: &HalfedgeMesh,
        groups: &CornerGroups,
        base_log2: u32,
        signal: impl Fn(Vec3) -> Vec4 + Sync,
    ) -> Self {
        let nlevels = Self::level_count(base_log2);
        let ne = mesh.edge_count() as u32;
        let mut levels = Vec::with_capacity(nlevels as usize);
        for l in 0..nlevels {
            let r = level_resolution(base_log2, l);
            let mut data = vec![Vec4::ZERO; (ne * r * r) as usize];
            let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
            let per = (ne as usize).div_ceil(threads).max(1) * (r * r) as usize;
            std::thread::scope(|s| {
                for (chunk_idx, chunk) in data.chunks_mut(per).enumerate() {
                    let signal = &signal;
                    s.spawn(move || {
                        for (k, out) in chunk.iter_mut().enumerate() {
                            let idx = (chunk_idx * per + k) as u32;
                            let (e, rem) = (idx / (r * r), idx % (r * r));
                            let (i, j) = (rem % r, rem / r);
                            let xy =
                                Vec2::new((i as f32 + 0.5) / r as f32, (j as f32 + 0.5) / r as f32);
                            *out = signal(position(mesh, quad_to_halfedge(mesh, e, xy)));
                        }
                    });
                }
            });
            levels.push(data);
        }
        let mut tex = HtexTexture { base_log2, levels };
        tex.make_corners_consistent(groups);
        tex.mirror_boundaries(mesh);
        tex
    }

    /// Sets every corner texel of each vertex fan and each face centroid to the group's mean.
    pub fn make_corners_consistent(&mut self, groups: &CornerGroups) {
        for l in 0..self.levels.len() as u32 {
            let r = self.resolution(l);
            for g in 0..groups.len() {
                let group = groups.group(g);
                let texel = |&(e, xy): &(u32, Vec2)| {
                    let (i, j) = corner_texel(r, xy);
                    (e, i, j)
                };
                let mean =
                    group.iter().map(texel).map(|(e, i, j)| self.texel(l, e, i, j)).sum::<Vec4>()
                        / group.len() as f32;
                for (e, i, j) in group.iter().map(texel) {
                    *self.texel_mut(l, e, i, j) = mean;
                }
            }
        }
    }

    /// On boundary edges, copies the present half (x + y ≤ 1) onto the missing half, mirrored
    /// across the diagonal, so the filter sees a symmetric quad.
    pub fn mirror_boundaries(&mut self, mesh: &HalfedgeMesh) {
        for l in 0..self.levels.len() as u32 {
            let r = self.resolution(l);
            for e in 0..mesh.edge_count() as u32 {
                if mesh.twin(mesh.edge_halfedge[e as usize]) != NONE {
                    continue;
                }
                for j in 0..r {
                    for i in 0..r {
                        if i + j > r - 1 {
                            *self.texel_mut(l, e, i, j) = self.texel(l, e, r - 1 - j, r - 1 - i);
                        }
                    }
                }
            }
        }
    }

    /// The seamless bilinear filter on `level`.
    pub fn sample(
        &self,
        mesh: &HalfedgeMesh,
        crease: CreaseRule,
        level: u32,
        p: ChartPoint,
    ) -> Vec4 {
        filter_bilinear(
            mesh,
            crease,
            self.resolution(level),
            |e, i, j| self.texel(level, e, i, j),
            p,
        )
    }

    /// The seamless trilinear filter at `lod`.
    pub fn sample_trilinear(
        &self,
        mesh: &HalfedgeMesh,
        crease: CreaseRule,
        p: ChartPoint,
        lod: f32,
    ) -> Vec4 {
        filter_trilinear(
            mesh,
            crease,
            self.base_log2,
            self.levels.len() as u32,
            |l, e, i, j| self.texel(l, e, i, j),
            p,
            lod,
        )
    }
}
