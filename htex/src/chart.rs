//! Htex coordinates (ARCHITECTURE §5): (triangle, barycentrics) ↔ (halfedge, u, v) ↔ (edge quad, x, y),
//! and the chart transitions used to walk across sub-triangles and quads.
//! `shaders_glsl/include/htex.glsl` mirrors every function here.

use glam::{Vec2, Vec3};

use super::mesh::{HalfedgeMesh, NONE};

/// A point of an Htex chart: halfedge `h` and local coordinates `uv` of its sub-triangle
/// (c_f, v(h), v(next h)): P = (1−u−v)·c_f + u·v(h) + v·v(next h).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChartPoint {
    pub h: u32,
    pub uv: Vec2,
}

/// Chart transition into next(h)'s sub-triangle: (u, v) → (v, −u).
#[inline]
pub fn to_next(uv: Vec2) -> Vec2 {
    Vec2::new(uv.y, -uv.x)
}

/// Chart transition into prev(h)'s sub-triangle: (u, v) → (−v, u).
#[inline]
pub fn to_prev(uv: Vec2) -> Vec2 {
    Vec2::new(-uv.y, uv.x)
}

/// Chart transition across the edge into the twin's sub-triangle: (u, v) → (1−u, 1−v).
#[inline]
pub fn to_twin(uv: Vec2) -> Vec2 {
    Vec2::ONE - uv
}

/// Quad coordinates of a chart point: (u, v) for the edge's owner (larger id), (1−u, 1−v) for
/// the other halfedge.
#[inline]
pub fn halfedge_to_quad(mesh: &HalfedgeMesh, p: ChartPoint) -> (u32, Vec2) {
    let e = mesh.edge[p.h as usize];
    if mesh.is_edge_owner(p.h) {
        (e, p.uv)
    } else {
        (e, to_twin(p.uv))
    }
}

/// The chart point of quad coordinates `xy` of edge `e`: the owner's half where x + y ≤ 1, the
/// twin's where x + y > 1. On a boundary edge the missing half mirrors the present one across
/// the diagonal, (x, y) → (1 − y, 1 − x).
#[inline]
pub fn quad_to_halfedge(mesh: &HalfedgeMesh, e: u32, xy: Vec2) -> ChartPoint {
    let h = mesh.edge_halfedge[e as usize];
    if xy.x + xy.y <= 1.0 {
        return ChartPoint { h, uv: xy };
    }
    match mesh.twin(h) {
        NONE => ChartPoint { h, uv: Vec2::new(1.0 - xy.y, 1.0 - xy.x) },
        t => ChartPoint { h: t, uv: to_twin(xy) },
    }
}

/// Object-space position of a chart point.
pub fn position(mesh: &HalfedgeMesh, p: ChartPoint) -> Vec3 {
    let c = mesh.centroid(mesh.face(p.h));
    let a = mesh.origin(p.h);
    let b = mesh.origin(mesh.next(p.h));
    c + p.uv.x * (a - c) + p.uv.y * (b - c)
}

/// The chart point of the input triangle `t` (the mesh's source face) at barycentrics
/// (b0, b1, b2) of its corners: the sub-triangle whose opposite weight is smallest, with
/// u = w(v(h)) − w_min, v = w(v(next h)) − w_min. None when the triangle was dropped.
pub fn triangle_to_halfedge(mesh: &HalfedgeMesh, t: u32, bary: [f32; 3]) -> Option<ChartPoint> {
    let f = *mesh.source_face.get(t as usize)?;
    if f == NONE {
        return None;
    }
    let corner = mesh.source_corner[t as usize];
    let mut w = [0.0f32; 3]; // weight per halfedge slot of face f
    for k in 0..3 {
        w[corner[k] as usize] = bary[k];
    }
    let m = if w[0] <= w[1] && w[0] <= w[2] {
        0
    } else if w[1] <= w[2] {
        1
    } else {
        2
    };
    let (a, b) = ((m + 1) % 3, (m + 2) % 3);
    Some(ChartPoint { h: 3 * f + a as u32, uv: Vec2::new(w[a] - w[m], w[b] - w[m]) })
}

/// Barycentrics of a chart point on its face, per halfedge slot of the face (slot k is the
/// weight of the origin of halfedge 3f + k).
pub fn halfedge_to_face_weights(p: ChartPoint) -> [f32; 3] {
    let slot = (p.h % 3) as usize;
    let w_min = (1.0 - p.uv.x - p.uv.y) / 3.0;
    let mut w = [w_min; 3];
    w[slot] += p.uv.x;
    w[(slot + 1) % 3] += p.uv.y;
    w
}

/// Barycentrics on the input triangle `t` (inverse of [`triangle_to_halfedge`]).
pub fn halfedge_to_triangle(mesh: &HalfedgeMesh, t: u32, p: ChartPoint) -> [f32; 3] {
    let w = halfedge_to_face_weights(p);
    let corner = mesh.source_corner[t as usize];
    [w[corner[0] as usize], w[corner[1] as usize], w[corner[2] as usize]]
}
