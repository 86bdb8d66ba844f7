//! Seam checks: bake smooth signals, then evaluate the seamless filter on both sides of every
//! edge (densely near its ends), on both sides of every centroid-to-vertex line inside faces,
//! and from every chart around every vertex and centroid. Discontinuities are reported relative
//! to the signal's range.

use glam::{Vec2, Vec3, Vec4};

use super::chart::to_next;
use super::layout_file::BakedLayout;
use super::mesh::{HalfedgeMesh, NONE};
use super::texture::{corner_groups, CreaseRule, FaceFilter, HtexTexture};

/// Largest and mean discontinuity found, relative to the signal's range (per channel, max over
/// channels), and how many point pairs were compared.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SeamStats {
    pub max: f64,
    pub mean: f64,
    pub pairs: u64,
}

impl SeamStats {
    /// Combines two results.
    pub fn merge(self, o: SeamStats) -> SeamStats {
        let pairs = self.pairs + o.pairs;
        let mean = if pairs == 0 {
            0.0
        } else {
            (self.mean * self.pairs as f64 + o.mean * o.pairs as f64) / pairs as f64
        };
        SeamStats { max: self.max.max(o.max), mean, pairs }
    }
}

/// A smooth pseudo-random function of position (a sum of a few seeded sinusoids), in [−1, 1]⁴.
pub fn smooth_random(seed: u64, scale: f32) -> impl Fn(Vec3) -> Vec4 + Sync {
    let mut s = seed.wrapping_mul(0x9E3779B97F4A7C15) | 1;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f32 / (1u64 << 53) as f32
    };
    let waves: Vec<(Vec3, f32)> = (0..12)
        .map(|_| {
            (Vec3::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 6.0 / scale.max(1e-30), rnd() * 6.3)
        })
        .collect();
    move |p: Vec3| {
        let mut out = [0.0f32; 4];
        for (k, (w, ph)) in waves.iter().enumerate() {
            out[k % 4] += (w.dot(p) + ph).sin() / 3.0;
        }
        Vec4::from_array(out)
    }
}

/// Parameters along an edge (quad coordinate from one end) where samples are taken: dense within
/// a texel of the ends, where corner handling matters. Each once: at coarse levels the texel
/// marks meet the fixed ones (at 2 texels per quad 26 are 19 points).
fn edge_params(r: u32) -> Vec<f32> {
    let t = 1.0 / r as f32;
    let mut s = vec![
        0.0,
        1e-4,
        0.1 * t,
        0.25 * t,
        0.49 * t,
        0.5 * t,
        0.51 * t,
        0.75 * t,
        t,
        1.5 * t,
        0.3,
        0.5,
        0.7,
    ];
    let mirrored: Vec<f32> = s.iter().map(|x| 1.0 - x).collect();
    s.extend(mirrored);
    s.sort_by(f32::total_cmp);
    s.dedup();
    s
}

/// Running totals of compared pairs (merged across threads).
#[derive(Clone, Copy, Default)]
struct Acc {
    max: f64,
    sum: f64,
    pairs: u64,
}

impl Acc {
    fn add(&mut self, d: f64) {
        self.max = self.max.max(d);
        self.sum += d;
        self.pairs += 1;
    }
    fn merge(self, o: Acc) -> Acc {
        Acc { max: self.max.max(o.max), sum: self.sum + o.sum, pairs: self.pairs + o.pairs }
    }
}

/// Checks every seam of each texture on `level` (in parallel over edges and halfedges), each
/// with the per-channel range of its signal. The textures are baked on `mesh` at one resolution
/// and read together: the filter's taps are found once per point for all of them.
pub fn check_level<const N: usize>(
    mesh: &HalfedgeMesh,
    textures: [(&HtexTexture, Vec4); N],
    level: u32,
) -> SeamStats {
    use rayon::prelude::*;
    let r = textures[0].0.resolution(level);
    let texs = textures.map(|(t, _)| t);
    let inv = textures.map(|(_, range)| Vec4::ONE / range.max(Vec4::splat(1e-30)));
    // Each face chart's quads are looked up once for all the points sampled in it.
    let filter = |h: u32| FaceFilter::new(texs, mesh, CreaseRule::SMOOTH, level, h);
    // One compared pair per texture.
    let add = |acc: &mut Acc, a: [Vec4; N], b: [Vec4; N]| {
        for k in 0..N {
            acc.add(((a[k] - b[k]).abs() * inv[k]).max_element() as f64);
        }
    };
    let params = edge_params(r);
    let inner: Vec<f32> = params.iter().copied().filter(|&s| s != 0.0 && s != 1.0).collect();
    // Across every mesh edge: the owner's chart at (x, 1 − x) and the twin's at (1 − x, x).
    let edges = (0..mesh.edge_count() as u32).into_par_iter().fold(Acc::default, |mut acc, e| {
        let h = mesh.edge_halfedge[e as usize];
        let t = mesh.twin(h);
        if t != NONE {
            let (fh, ft) = (filter(h), filter(t));
            for &x in &params {
                let uv = Vec2::new(x, 1.0 - x);
                add(&mut acc, fh.sample(uv), ft.sample(Vec2::ONE - uv));
            }
        }
        acc
    });
    let halfedges =
        (0..mesh.halfedge_count() as u32).into_par_iter().fold(Acc::default, |mut acc, h| {
            let (fh, fnext) = (filter(h), filter(mesh.next(h)));
            // Across the centroid-to-vertex lines inside faces: (0, s) in h is (s, 0) in next(h).
            // (Their ends are the centroid and vertex pairs compared below.)
            for &s in &inner {
                let uv = Vec2::new(0.0, s);
                add(&mut acc, fh.sample(uv), fnext.sample(to_next(uv)));
            }
            // Around vertices and centroids: every chart that reaches the point must agree.
            // v(h) from h (1, 0) and from prev(h) (0, 1); against the fan's first halfedge.
            let a = fh.sample(Vec2::X);
            add(&mut acc, a, filter(mesh.prev(h)).sample(Vec2::Y));
            let t = mesh.twin(h);
            if t != NONE {
                // The same vertex seen from the neighbouring face across edge(h).
                add(&mut acc, a, filter(mesh.next(t)).sample(Vec2::X));
            }
            // The centroid from h and from next(h).
            add(&mut acc, fh.sample(Vec2::ZERO), fnext.sample(Vec2::ZERO));
            acc
        });
    let acc = edges.chain(halfedges).reduce(Acc::default, Acc::merge);
    SeamStats {
        max: acc.max,
        mean: if acc.pairs == 0 { 0.0 } else { acc.sum / acc.pairs as f64 },
        pairs: acc.pairs,
    }
}

/// Bakes position and a smooth random function at 2^`base_log2` and checks every level.
///
/// The mesh is checked moved to its bounds' centre: continuity does not depend on where the mesh
/// lies, but f32 does. A small mesh far from the origin (a 0.1-unit sphere at 10⁴) would
/// otherwise interpolate its surface points to a few ULPs of 10⁴, 1 % of its own size, and
/// report that as a seam.
pub fn verify_mesh(mesh: &HalfedgeMesh, base_log2: u32) -> Vec<SeamStats> {
    let (lo, hi) = shadel_scene::bounds(&mesh.positions);
    let centre = 0.5 * (lo + hi);
    let centred;
    let mesh = if centre.abs().max_element() > 0.0 && centre.is_finite() {
        centred = HalfedgeMesh {
            positions: mesh.positions.iter().map(|&p| p - centre).collect(),
            ..mesh.clone()
        };
        &centred
    } else {
        mesh
    };
    let extent = (hi - lo).max_element().max(1e-30);
    let pos = |p: Vec3| p.extend(0.0);
    let rnd = smooth_random(17, extent);
    // One range for all three coordinates: a flat mesh has a zero range along its normal.
    let range_pos = Vec4::splat(extent);
    let groups = corner_groups(mesh);
    let a = HtexTexture::bake_with_groups(mesh, &groups, base_log2, pos);
    let b = HtexTexture::bake_with_groups(mesh, &groups, base_log2, rnd);
    drop(groups);
    (0..a.levels.len() as u32)
        .map(|l| check_level(mesh, [(&a, range_pos), (&b, Vec4::splat(2.0))], l))
        .collect()
}

/// The seam check of one object of a baked layout ([`verify_layout`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectSeams {
    pub name: String,
    /// The quad resolution checked at level 0 (log2): the object's own, capped so that the test
    /// signals fit a few million texels (continuity does not depend on the resolution ≥ 2).
    pub base_log2: u32,
    /// Per level, finest first.
    pub levels: Vec<SeamStats>,
}

impl ObjectSeams {
    /// All levels together.
    pub fn total(&self) -> SeamStats {
        self.levels.iter().fold(SeamStats::default(), |a, &b| a.merge(b))
    }
}

/// Checks every object of `layout` (what `shadel bake --verify` prints); `progress(done)` is
/// called after each object.
pub fn verify_layout(layout: &BakedLayout, mut progress: impl FnMut(usize)) -> Vec<ObjectSeams> {
    let mut out = Vec::with_capacity(layout.objects.len());
    for (k, o) in layout.objects.iter().enumerate() {
        let mut base_log2 = o.layout.quad_log2.max(1);
        while base_log2 > 1 && (o.mesh.edge_count() as u64) << (2 * base_log2) > 4 << 20 {
            base_log2 -= 1;
        }
        out.push(ObjectSeams {
            name: o.name.clone(),
            base_log2,
            levels: verify_mesh(&o.mesh, base_log2),
        });
        progress(k + 1);
    }
    out
}
