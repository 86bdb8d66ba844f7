//! Halfedge meshes built robustly from indexed triangles and polygons.
//!
//! The build welds positions, triangulates polygons, drops degenerate and duplicated faces,
//! makes orientation consistent where it can, splits non-manifold edges into boundaries and
//! drops isolated vertices, and says what it did in a [`MeshReport`]. It runs in near-linear
//! time (hash maps keyed by quantized positions and by vertex pairs).
//!
//! ```
//! use shadel_htex::{HalfedgeMesh, MeshOptions};
//! use glam::Vec3;
//! let positions = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::ONE];
//! let (mesh, report) = HalfedgeMesh::build(&positions, &[vec![0, 1, 2], vec![2, 1, 3]], &MeshOptions::default());
//! assert_eq!(mesh.face_count(), 2);
//! assert_eq!(report.boundary_edges, 4);
//! assert_eq!(mesh.edge_count(), 5);
//! ```

use crate::union_find::DisjointSets;
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use shadel_scene::hashing::FastMap;

/// No twin: the halfedge lies on a boundary.
pub const NONE: u32 = u32::MAX;

/// Options for [`HalfedgeMesh::build`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshOptions {
    /// Merge vertices closer than this fraction of the bounding-box diagonal (0 = exact matches
    /// only). Default 1e-6.
    pub weld_tolerance: f32,
    /// Weld at all (off for meshes that are already indexed the way they should be).
    pub weld: bool,
    /// Make face orientation consistent across shared edges.
    pub fix_orientation: bool,
}

impl Default for MeshOptions {
    fn default() -> Self {
        MeshOptions { weld_tolerance: 1e-6, weld: true, fix_orientation: true }
    }
}

/// Everything the build found and changed.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct MeshReport {
    pub input_vertices: usize,
    pub input_faces: usize,
    /// Vertices merged into another by welding.
    pub welded_vertices: usize,
    /// Vertices no face uses (dropped).
    pub isolated_vertices: usize,
    /// Polygons with more than 3 corners, fan-triangulated.
    pub polygons_triangulated: usize,
    /// Faces with repeated vertices or (near-)zero area (dropped).
    pub degenerate_faces: usize,
    /// Faces with the same vertices as an earlier face (dropped; they map to the kept face).
    pub duplicate_faces: usize,
    /// Faces with fewer than 3 corners or an index out of range (dropped).
    pub invalid_faces: usize,
    /// Faces flipped to agree with their neighbours.
    pub flipped_faces: usize,
    /// Edges shared by more than two faces; the extra faces see a boundary there.
    pub non_manifold_edges: usize,
    /// Edge uses that could not be paired because orientation could not be made consistent.
    pub orientation_conflicts: usize,
    pub boundary_edges: usize,
    pub faces: usize,
    pub vertices: usize,
    pub edges: usize,
    /// Connected components (over shared edges).
    pub components: usize,
}

/// A triangle mesh in halfedge form. Halfedge `h` belongs to face `h / 3`; its next is
/// `3·(h/3) + (h+1)%3`. Each halfedge owns the Htex sub-triangle (c_f, v(h), v(next h)).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HalfedgeMesh {
    pub positions: Vec<Vec3>,
    /// Origin vertex of each halfedge.
    pub vert: Vec<u32>,
    /// Twin halfedge, or [`NONE`] on a boundary.
    pub twin: Vec<u32>,
    /// Edge of each halfedge.
    pub edge: Vec<u32>,
    /// For each edge, its larger-id halfedge (h_max: owns the quad half x + y ≤ 1).
    pub edge_halfedge: Vec<u32>,
    /// For each face, the input face (polygon) it came from.
    pub face_source: Vec<u32>,
    /// For each input face: the face that represents it ([`NONE`] when it was dropped as
    /// degenerate or invalid; a duplicate maps to the face it duplicates; a polygon to its first
    /// fan triangle).
    pub source_face: Vec<u32>,
    /// For each input face and each of its first three corners: which halfedge slot (0..3) of
    /// `source_face` starts at that corner's vertex. Flips and duplicates in another rotation
    /// show up here.
    pub source_corner: Vec<[u8; 3]>,
}

impl HalfedgeMesh {
    pub fn face_count(&self) -> usize {
        self.vert.len() / 3
    }
    pub fn halfedge_count(&self) -> usize {
        self.vert.len()
    }
    pub fn edge_count(&self) -> usize {
        self.edge_halfedge.len()
    }
    #[inline]
    pub fn face(&self, h: u32) -> u32 {
        h / 3
    }
    #[inline]
    pub fn next(&self, h: u32) -> u32 {
        3 * (h / 3) + (h + 1) % 3
    }
    #[inline]
    pub fn prev(&self, h: u32) -> u32 {
        3 * (h / 3) + (h + 2) % 3
    }
    #[inline]
    pub fn twin(&self, h: u32) -> u32 {
        self.twin[h as usize]
    }
    /// Whether `h` is the larger-id halfedge of its edge (its quad half is x + y ≤ 1).
    #[inline]
    pub fn is_edge_owner(&self, h: u32) -> bool {
        self.edge_halfedge[self.edge[h as usize] as usize] == h
    }
    /// Origin position of `h`.
    #[inline]
    pub fn origin(&self, h: u32) -> Vec3 {
        self.positions[self.vert[h as usize] as usize]
    }
    /// Centroid of face `f`.
    pub fn centroid(&self, f: u32) -> Vec3 {
        let h = 3 * f as usize;
        (self.positions[self.vert[h] as usize]
            + self.positions[self.vert[h + 1] as usize]
            + self.positions[self.vert[h + 2] as usize])
            / 3.0
    }

    /// Builds a halfedge mesh from `faces` (polygons of ≥ 3 indices into `positions`).
    /// Never panics: bad faces are dropped and counted in the report.
    pub fn build<F: AsRef<[u32]> + Sync>(
        positions: &[Vec3],
        faces: &[F],
        options: &MeshOptions,
    ) -> (HalfedgeMesh, MeshReport) {
        let mut report = MeshReport {
            input_vertices: positions.len(),
            input_faces: faces.len(),
            ..Default::default()
        };

        // 1. Weld: map every input vertex to a representative.
        let remap = if options.weld {
            weld(positions, options.weld_tolerance, &mut report)
        } else {
            (0..positions.len() as u32).collect()
        };

        // 2. Triangulate, drop invalid / degenerate / duplicate faces.
        let diag = {
            let (lo, hi) = shadel_scene::bounds(positions);
            ((hi - lo).as_dvec3().length()).max(f64::MIN_POSITIVE)
        };
        let area_eps = 1e-14 * diag * diag;
        // Candidate triangles in input order (each polygon's fan) with their corners after
        // welding, and whether they have an area: found in parallel, one entry per fan triangle.
        let in_range =
            |f: &[u32]| f.len() >= 3 && f.iter().all(|&i| (i as usize) < positions.len());
        let candidates: Vec<(u32, [u32; 3], bool)> = faces
            .par_iter()
            .enumerate()
            .flat_map_iter(|(fi, f)| {
                let f = f.as_ref();
                let fans = if in_range(f) { f.len() - 2 } else { 0 };
                let remap = &remap;
                (1..fans + 1).map(move |k| {
                    let t = [remap[f[0] as usize], remap[f[k] as usize], remap[f[k + 1] as usize]];
                    let distinct = t[0] != t[1] && t[1] != t[2] && t[0] != t[2];
                    let [a, b, c] = t.map(|i| positions[i as usize].as_dvec3());
                    let area2 = (b - a).cross(c - a).length();
                    (fi as u32, t, distinct && !area2.is_nan() && area2 > area_eps)
                })
            })
            .collect();
        (report.invalid_faces, report.polygons_triangulated) =
            faces
                .par_iter()
                .map(|f| {
                    if in_range(f.as_ref()) {
                        (0, (f.as_ref().len() > 3) as usize)
                    } else {
                        (1, 0)
                    }
                })
                .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
        // Duplicates (the same three vertices in any order): sorted by (vertex set, candidate),
        // the first candidate of each set is kept and the others point at it.
        let mut keyed: Vec<([u32; 3], u32)> = candidates
            .par_iter()
            .enumerate()
            .filter(|(_, c)| c.2)
            .map(|(ci, c)| {
                let mut key = c.1;
                key.sort_unstable();
                (key, ci as u32)
            })
            .collect();
        keyed.par_sort_unstable();
        let mut duplicate_of = vec![NONE; candidates.len()];
        for group in keyed.chunk_by(|a, b| a.0 == b.0) {
            for &(_, ci) in &group[1..] {
                duplicate_of[ci as usize] = group[0].1;
            }
        }
        drop(keyed);
        let mut tris: Vec<[u32; 3]> = Vec::with_capacity(candidates.len());
        let mut source: Vec<u32> = Vec::with_capacity(candidates.len());
        // Input face → (kept triangle, the triangle's corners as remapped vertices).
        let mut source_tri: Vec<(u32, [u32; 3])> = vec![(NONE, [0; 3]); faces.len()];
        let mut triangle_of = vec![NONE; candidates.len()];
        for (ci, &(fi, t, has_area)) in candidates.iter().enumerate() {
            if !has_area {
                report.degenerate_faces += 1;
                continue;
            }
            let kept = match duplicate_of[ci] {
                NONE => {
                    tris.push(t);
                    source.push(fi);
                    tris.len() as u32 - 1
                }
                first => {
                    report.duplicate_faces += 1;
                    triangle_of[first as usize]
                }
            };
            triangle_of[ci] = kept;
            if source_tri[fi as usize].0 == NONE {
                source_tri[fi as usize] = (kept, t);
            }
        }
        drop((candidates, duplicate_of, triangle_of));

        // Every face-edge as (the edge's larger vertex, face·3 + k), bucketed by its smaller
        // vertex with a counting sort and sorted within each bucket: the order of one full sort
        // by (undirected edge, face-edge), in linear time, and the uses of one edge contiguous.
        // Sorting beats hashing here (one allocation, cache-friendly).
        let nf = tris.len();
        let mut bucket = vec![0u32; positions.len() + 1];
        for t in &tris {
            for k in 0..3 {
                bucket[t[k].min(t[(k + 1) % 3]) as usize + 1] += 1;
            }
        }
        for v in 1..bucket.len() {
            bucket[v] += bucket[v - 1];
        }
        let mut uses: Vec<(u32, u32)> = vec![(0, 0); 3 * nf];
        let mut fill = bucket.clone();
        for (f, t) in tris.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let slot = &mut fill[a.min(b) as usize];
                uses[*slot as usize] = (a.max(b), (3 * f + k) as u32);
                *slot += 1;
            }
        }
        drop(fill);
        // One edge's uses: a run of equal larger vertices within a bucket.
        let mut groups: Vec<(u32, u32)> = Vec::with_capacity(3 * nf / 2 + 1);
        for v in 0..positions.len() {
            let (lo, hi) = (bucket[v] as usize, bucket[v + 1] as usize);
            uses[lo..hi].sort_unstable();
            push_runs(&uses[lo..hi], lo, &mut groups);
        }
        drop(bucket);

        // 3. Orientation: breadth-first over faces sharing a two-face edge, flipping disagreeing
        // ones. `across[3f + k]`: the face-edge on the other side of face-edge k of f.
        let mut across = vec![NONE; 3 * nf];
        for &(a, b) in &groups {
            let (a, b) = (a as usize, b as usize);
            if b - a == 2 {
                across[uses[a].1 as usize] = uses[a + 1].1;
                across[uses[a + 1].1 as usize] = uses[a].1;
            }
        }
        // Face-edge k of an unflipped face runs t[k] → t[k+1].
        let starts_at = |fe: u32| tris[(fe / 3) as usize][(fe % 3) as usize];
        let mut flipped = vec![false; nf];
        let mut components = 0;
        let mut visited = vec![false; nf];
        let mut queue = std::collections::VecDeque::new();
        for start in 0..nf {
            if visited[start] {
                continue;
            }
            components += 1;
            visited[start] = true;
            queue.push_back(start as u32);
            while let Some(f) = queue.pop_front() {
                for k in 0..3 {
                    let fe = 3 * f + k;
                    let other = across[fe as usize];
                    if other == NONE {
                        continue; // boundary or non-manifold: no orientation constraint
                    }
                    let g = other / 3;
                    if visited[g as usize] {
                        continue;
                    }
                    visited[g as usize] = true;
                    if options.fix_orientation {
                        // Consistent neighbours run the shared edge in opposite directions.
                        let same_start = starts_at(fe) == starts_at(other);
                        flipped[g as usize] = same_start != flipped[f as usize];
                    }
                    queue.push_back(g);
                }
            }
        }
        report.components = components;
        report.flipped_faces = flipped.iter().filter(|&&x| x).count();

        // 4. Halfedges (flipped faces as t0, t2, t1), then twins per undirected edge.
        let mut vert = Vec::with_capacity(3 * nf);
        for (f, t) in tris.iter().enumerate() {
            if flipped[f] {
                vert.extend_from_slice(&[t[0], t[2], t[1]]);
            } else {
                vert.extend_from_slice(t);
            }
        }
        // Face-edge k (t[k] → t[k+1]) is halfedge slot k, or 2 − k once the face is flipped.
        let halfedge_of = |fe: u32| {
            let (f, k) = (fe / 3, fe % 3);
            3 * f + if flipped[f as usize] { 2 - k } else { k }
        };
        let mut source_face = Vec::with_capacity(faces.len());
        let mut source_corner = Vec::with_capacity(faces.len());
        for &(f, corners) in &source_tri {
            if f == NONE {
                source_face.push(NONE);
                source_corner.push([0, 1, 2]);
                continue;
            }
            let slots = corners
                .map(|v| (0..3u8).find(|&j| vert[3 * f as usize + j as usize] == v).unwrap_or(0));
            source_face.push(f);
            source_corner.push(slots);
        }
        let next = |h: usize| 3 * (h / 3) + (h + 1) % 3;
        let mut twin = vec![NONE; 3 * nf];
        let mut edge = vec![0u32; 3 * nf];
        let mut edge_halfedge = Vec::with_capacity(groups.len());
        let mut hs: Vec<u32> = Vec::new();
        let mut used: Vec<bool> = Vec::new();
        for &(a, b) in &groups {
            let (a, b) = (a as usize, b as usize);
            // The common case, an edge of two faces: its halfedges pair if they run opposite
            // ways (the general rule below on two uses, without its scratch lists).
            if b - a == 2 {
                let (h0, h1) = (halfedge_of(uses[a].1), halfedge_of(uses[a + 1].1));
                let (lo, hi) = (h0.min(h1) as usize, h0.max(h1) as usize);
                let e = edge_halfedge.len() as u32;
                if vert[lo] == vert[next(hi)] && vert[hi] == vert[next(lo)] {
                    twin[lo] = hi as u32;
                    twin[hi] = lo as u32;
                    edge[lo] = e;
                    edge[hi] = e;
                    edge_halfedge.push(hi as u32);
                } else {
                    // Counted per halfedge, as the general rule counts them.
                    report.orientation_conflicts += 2;
                    report.boundary_edges += 2;
                    edge[lo] = e;
                    edge[hi] = e + 1;
                    edge_halfedge.extend_from_slice(&[lo as u32, hi as u32]);
                }
                continue;
            }
            hs.clear();
            hs.extend(uses[a..b].iter().map(|u| halfedge_of(u.1)));
            hs.sort_unstable();
            if hs.len() > 2 {
                report.non_manifold_edges += 1;
            }
            // Pair opposite directions greedily in id order; the rest become boundaries.
            used.clear();
            used.resize(hs.len(), false);
            for i in 0..hs.len() {
                if used[i] {
                    continue;
                }
                let hi = hs[i] as usize;
                let partner = (i + 1..hs.len()).find(|&j| {
                    let hj = hs[j] as usize;
                    !used[j] && vert[hi] == vert[next(hj)] && vert[hj] == vert[next(hi)]
                });
                used[i] = true;
                let e = edge_halfedge.len() as u32;
                match partner {
                    Some(j) => {
                        used[j] = true;
                        let hj = hs[j];
                        twin[hi] = hj;
                        twin[hj as usize] = hi as u32;
                        edge[hi] = e;
                        edge[hj as usize] = e;
                        edge_halfedge.push(hj.max(hi as u32));
                    }
                    None => {
                        if hs.len() == 2 {
                            report.orientation_conflicts += 1;
                        }
                        edge[hi] = e;
                        edge_halfedge.push(hi as u32);
                        report.boundary_edges += 1;
                    }
                }
            }
        }

        // 5. Drop unused vertices, compacting indices.
        let mut new_index = vec![NONE; positions.len()];
        let mut out_positions = Vec::new();
        for v in vert.iter_mut() {
            let slot = &mut new_index[*v as usize];
            if *slot == NONE {
                *slot = out_positions.len() as u32;
                out_positions.push(positions[*v as usize]);
            }
            *v = *slot;
        }
        let representatives = remap.iter().enumerate().filter(|(i, &r)| *i as u32 == r).count();
        report.isolated_vertices = representatives - out_positions.len();
        report.faces = nf;
        report.vertices = out_positions.len();
        report.edges = edge_halfedge.len();
        let mesh = HalfedgeMesh {
            positions: out_positions,
            vert,
            twin,
            edge,
            edge_halfedge,
            face_source: source,
            source_face,
            source_corner,
        };
        (mesh, report)
    }

    /// Checks the structural invariants (for tests and after loading a layout file): twins are
    /// mutual and reversed, edge ids and owners are consistent, every index is in range.
    pub fn check(&self) -> Result<(), String> {
        let nh = self.vert.len();
        if !nh.is_multiple_of(3)
            || self.twin.len() != nh
            || self.edge.len() != nh
            || self.face_source.len() != nh / 3
            || self.source_corner.len() != self.source_face.len()
        {
            return Err("array lengths disagree".into());
        }
        let nv = self.positions.len() as u32;
        for h in 0..nh as u32 {
            if self.vert[h as usize] >= nv {
                return Err(format!("halfedge {h}: vertex out of range"));
            }
            let e = self.edge[h as usize];
            if e as usize >= self.edge_halfedge.len() {
                return Err(format!("halfedge {h}: edge {e} out of range"));
            }
            let t = self.twin(h);
            if t != NONE {
                if t as usize >= nh || self.twin(t) != h {
                    return Err(format!("halfedge {h}: twin {t} is not mutual"));
                }
                if self.vert[t as usize] != self.vert[self.next(h) as usize]
                    || self.edge[t as usize] != e
                {
                    return Err(format!("halfedge {h}: twin {t} is not the reversed edge"));
                }
            }
            let owner = self.edge_halfedge[e as usize];
            let expect = if t == NONE { h } else { h.max(t) };
            if owner != expect {
                return Err(format!("edge {e}: owner {owner} should be {expect}"));
            }
        }
        for (i, (&f, c)) in self.source_face.iter().zip(&self.source_corner).enumerate() {
            let mut s = *c;
            s.sort_unstable();
            if s != [0, 1, 2] || (f != NONE && f as usize >= nh / 3) {
                return Err(format!("input face {i}: face {f} / corner map {c:?} invalid"));
            }
        }
        Ok(())
    }
}

/// Appends the runs of equal keys (`.0`) of sorted `items` as index ranges, offset by `at`.
fn push_runs<K: PartialEq, V>(items: &[(K, V)], mut at: usize, out: &mut Vec<(u32, u32)>) {
    for run in items.chunk_by(|a, b| a.0 == b.0) {
        out.push((at as u32, (at + run.len()) as u32));
        at += run.len();
    }
}

/// Maps each vertex to the lowest-index vertex within `tolerance · diagonal` (transitively, by
/// union-find over a grid of cells 64 tolerances wide).
fn weld(positions: &[Vec3], tolerance: f32, report: &mut MeshReport) -> Vec<u32> {
    let n = positions.len();
    let (lo, hi) = shadel_scene::bounds(positions);
    let diag = (hi - lo).as_dvec3().length();
    let tol = tolerance.max(0.0) as f64 * diag;
    let mut sets = DisjointSets::new(n);
    let finite = |p: &Vec3| p.is_finite();
    if tol <= 0.0 || !tol.is_finite() {
        // Exact matches only.
        let mut exact: FastMap<[u32; 3], u32> =
            FastMap::with_capacity_and_hasher(n, Default::default());
        for (i, p) in positions.iter().enumerate() {
            if !finite(p) {
                continue;
            }
            let key = p.to_array().map(|c| (c + 0.0).to_bits()); // +0.0 folds −0 into 0
            let r = *exact.entry(key).or_insert(i as u32);
            sets.union(i as u32, r);
        }
    } else {
        // Cells of side 2·K·tol, packed into one key: a ball of radius tol then meets at most
        // two cells per axis (its own and the nearer neighbour), and only a vertex within tol of
        // a cell's face needs the neighbour at all (about 1/K of them per axis). Vertices sorted
        // by cell make each cell a run of `order`; a neighbour cell is found by binary search.
        const K: f64 = 32.0;
        let width = 2.0 * K * tol;
        let max_cell = (1i64 << 20) - 2;
        let lo = lo.as_dvec3();
        let pack = |c: [i64; 3]| {
            (((c[0] + 1) as u64) << 42) | (((c[1] + 1) as u64) << 21) | (c[2] + 1) as u64
        };
        let raw_cell = |p: DVec3| ((p - lo) / width).floor();
        let cell = |r: DVec3| r.to_array().map(|x| (x as i64).clamp(-1, max_cell));
        // Points that are not finite are never welded: their key (which no cell packs to)
        // sorts them last, where they are cut off.
        let mut order: Vec<(u64, u32)> = positions
            .par_iter()
            .enumerate()
            .map(|(i, p)| {
                (if finite(p) { pack(cell(raw_cell(p.as_dvec3()))) } else { u64::MAX }, i as u32)
            })
            .collect();
        order.par_sort_unstable();
        order.truncate(order.partition_point(|o| o.0 != u64::MAX));
        let mut runs: Vec<(u32, u32)> = Vec::new();
        push_runs(&order, 0, &mut runs);
        // The fraction of a cell within tol of its face, with a margin against rounding.
        let near = 0.5 / K + 1e-3;
        // Pairs (j < i) closer than tol, found in parallel; joined below in one pass.
        let close = |i: u32, j: u32, p: DVec3| {
            j < i && (positions[j as usize].as_dvec3() - p).length() <= tol
        };
        let pairs: Vec<Vec<(u32, u32)>> = runs
            .par_chunks(1024)
            .map(|chunk| {
                let mut found = Vec::new();
                let mut by_x: Vec<(f64, u32)> = Vec::new();
                for &(a, b) in chunk {
                    let run = &order[a as usize..b as usize];
                    // Pairs within the cell: all of them in a small cell; in a crowded one (a
                    // detailed part far smaller than the scene, many vertices per cell) a sweep
                    // along x compares only vertices less than tol apart in x.
                    if run.len() <= 32 {
                        for &(_, i) in run {
                            let p = positions[i as usize].as_dvec3();
                            found.extend(
                                run.iter().filter(|&&(_, j)| close(i, j, p)).map(|&(_, j)| (i, j)),
                            );
                        }
                    } else {
                        by_x.clear();
                        by_x.extend(run.iter().map(|&(_, i)| (positions[i as usize].x as f64, i)));
                        by_x.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
                        for (k, &(x, i)) in by_x.iter().enumerate() {
                            let p = positions[i as usize].as_dvec3();
                            for &(_, j) in by_x[k + 1..].iter().take_while(|o| o.0 - x <= tol) {
                                if (positions[j as usize].as_dvec3() - p).length() <= tol {
                                    found.push((i.max(j), i.min(j)));
                                }
                            }
                        }
                    }
                    for &(_, i) in run {
                        let p = positions[i as usize].as_dvec3();
                        let raw = raw_cell(p);
                        let c = cell(raw);
                        // Per axis: the own cell, and the neighbour on a side within reach
                        // (both sides where the cell was clamped, far outside the box).
                        let axis = |a: usize| -> ([i64; 3], usize) {
                            let r = raw.to_array()[a];
                            let frac = (p.to_array()[a] - lo.to_array()[a]) / width - r;
                            match ((r as i64) != c[a], frac < near, frac > 1.0 - near) {
                                (true, _, _) | (false, true, true) => ([0, -1, 1], 3),
                                (false, true, false) => ([0, -1, 0], 2),
                                (false, false, true) => ([0, 1, 0], 2),
                                (false, false, false) => ([0, 0, 0], 1),
                            }
                        };
                        let [(xs, nx), (ys, ny), (zs, nz)] = [0, 1, 2].map(axis);
                        for &dz in &zs[..nz] {
                            for &dy in &ys[..ny] {
                                for &dx in &xs[..nx] {
                                    if (dx, dy, dz) == (0, 0, 0) {
                                        continue;
                                    }
                                    let key = pack([c[0] + dx, c[1] + dy, c[2] + dz]);
                                    let from = order.partition_point(|o| o.0 < key);
                                    let other = order[from..].iter().take_while(|o| o.0 == key);
                                    found.extend(
                                        other
                                            .filter(|&&(_, j)| close(i, j, p))
                                            .map(|&(_, j)| (i, j)),
                                    );
                                }
                            }
                        }
                    }
                }
                found
            })
            .collect();
        for &(i, j) in pairs.iter().flatten() {
            sets.union(i, j);
        }
    }
    let out: Vec<u32> = (0..n as u32).map(|i| sets.find(i)).collect();
    report.welded_vertices = out.iter().enumerate().filter(|(i, &r)| *i as u32 != r).count();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The weld joins exactly the pairs closer than the tolerance (transitively, each vertex to
    /// its component's lowest index): checked against all pairs on clustered random points,
    /// some just inside and some just outside the tolerance, across cell boundaries.
    #[test]
    fn weld_matches_all_pairs() {
        let mut state = 0x1234_5678_9abc_def1u64;
        let mut unit = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        for case in 0..20 {
            let tolerance = 1e-3f32;
            let mut positions: Vec<Vec3> = (0..300)
                .map(|_| Vec3::new(unit(), unit(), if case % 2 == 0 { 0.5 } else { unit() }))
                .collect();
            positions.extend_from_slice(&[Vec3::ZERO, Vec3::ONE]); // the box: diagonal √3
            let diag = 3f64.sqrt();
            let tol = tolerance as f64 * diag;
            // Neighbours at 0.5–1.5 tolerances from earlier points, in random directions.
            for i in 0..200 {
                let dir = Vec3::new(unit() - 0.5, unit() - 0.5, unit() - 0.5).normalize_or(Vec3::X);
                positions.push(positions[i] + dir * (tol as f32) * (0.5 + unit()));
            }
            if case % 5 == 4 {
                // A crowded cell: a thousand points within a few tolerances of each other.
                let c = Vec3::new(unit(), unit(), unit());
                for _ in 0..1000 {
                    positions.push(
                        c + Vec3::new(unit() - 0.5, unit() - 0.5, unit() - 0.5)
                            * (8.0 * tol as f32),
                    );
                }
            }
            let mut report = MeshReport::default();
            let got = weld(&positions, tolerance, &mut report);
            let (lo, hi) = shadel_scene::bounds(&positions);
            let tol = tolerance as f64 * (hi - lo).as_dvec3().length();
            let mut parent: Vec<u32> = (0..positions.len() as u32).collect();
            fn root(p: &[u32], mut x: u32) -> u32 {
                while p[x as usize] != x {
                    x = p[x as usize];
                }
                x
            }
            for i in 0..positions.len() {
                for j in 0..i {
                    if (positions[i].as_dvec3() - positions[j].as_dvec3()).length() <= tol {
                        let (a, b) = (root(&parent, i as u32), root(&parent, j as u32));
                        parent[a.max(b) as usize] = a.min(b);
                    }
                }
            }
            let want: Vec<u32> = (0..positions.len() as u32).map(|i| root(&parent, i)).collect();
            assert_eq!(got, want, "case {case}");
            assert!(
                report.welded_vertices > 0,
                "case {case}: the test places points within the tolerance"
            );
        }
    }

    /// Packed cell keys of a flat grid (one z cell) spread over the table's buckets: before the
    /// final mix they all shared their low bits, and welding a flat 1 M-vertex grid never ended.
    #[test]
    fn fast_hash_spreads_flat_grid_cells() {
        use std::hash::BuildHasher;
        let build = std::hash::BuildHasherDefault::<shadel_scene::hashing::FastHasher>::default();
        let mut buckets = std::collections::HashSet::new();
        for y in 0..256u64 {
            for x in 0..256u64 {
                let key = ((x + 1) << 42) | ((y + 1) << 21) | 1;
                buckets.insert(build.hash_one(key) & 0xffff);
            }
        }
        assert!(buckets.len() > 30_000, "{} of 65536 buckets used", buckets.len());
    }
}
