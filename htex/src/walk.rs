//! Walking across the surface in Htex space: a straight segment in the current sub-triangle's
//! chart, continued through the chart transitions into next(h), prev(h) or the twin whenever it
//! leaves the sub-triangle. This is how spatial reuse finds neighbours without seams. Mirrors
//! `htex_walk` in `htex.glsl`.

use glam::Vec2;

use super::chart::{to_next, to_prev, to_twin, ChartPoint};
use super::mesh::{HalfedgeMesh, NONE};

/// Chart crossings after which a walk stops (a segment never needs this many on sane input).
pub const MAX_CROSSINGS: u32 = 64;

/// Rotates a displacement the way [`to_next`] rotates points (a linear map, no translation).
#[inline]
fn next_dir(d: Vec2) -> Vec2 {
    Vec2::new(d.y, -d.x)
}
#[inline]
fn prev_dir(d: Vec2) -> Vec2 {
    Vec2::new(-d.y, d.x)
}

/// Where a walk ended, the walk's direction in the final chart, and whether it stopped early at
/// a boundary edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WalkEnd {
    pub point: ChartPoint,
    /// `delta` carried through every transition: walking back by −direction returns to the start.
    pub direction: Vec2,
    pub hit_boundary: bool,
    pub crossings: u32,
}

/// Walks from `p` by `delta` (chart units: the sub-triangle's legs have length 1). Stops on a
/// boundary edge where the segment would leave the mesh.
pub fn walk(mesh: &HalfedgeMesh, p: ChartPoint, delta: Vec2) -> WalkEnd {
    let (mut h, mut uv, mut d) = (p.h, p.uv, delta);
    // The whole displacement, rotated along with every transition.
    let mut dir = delta;
    let mut crossings = 0;
    while crossings < MAX_CROSSINGS {
        let end = uv + d;
        // First exit parameter along uv + t·d for t in (0, 1] through u = 0, v = 0, u + v = 1.
        let mut t_exit = f32::INFINITY;
        let mut side = 3u32;
        if end.x < 0.0 && d.x < 0.0 {
            let t = -uv.x / d.x;
            if t < t_exit {
                (t_exit, side) = (t, 0);
            }
        }
        if end.y < 0.0 && d.y < 0.0 {
            let t = -uv.y / d.y;
            if t < t_exit {
                (t_exit, side) = (t, 1);
            }
        }
        let s = d.x + d.y;
        if end.x + end.y > 1.0 && s > 0.0 {
            let t = (1.0 - uv.x - uv.y) / s;
            if t < t_exit {
                (t_exit, side) = (t, 2);
            }
        }
        if side == 3 {
            return WalkEnd {
                point: ChartPoint { h, uv: end },
                direction: dir,
                hit_boundary: false,
                crossings,
            };
        }
        let t = t_exit.clamp(0.0, 1.0);
        let at = uv + t * d;
        let rest = (1.0 - t) * d;
        crossings += 1;
        match side {
            // u = 0: the line c_f → v(next h), shared with next(h).
            0 => {
                (h, uv, d, dir) =
                    (mesh.next(h), to_next(Vec2::new(0.0, at.y)), next_dir(rest), next_dir(dir));
            }
            // v = 0: the line c_f → v(h), shared with prev(h).
            1 => {
                (h, uv, d, dir) =
                    (mesh.prev(h), to_prev(Vec2::new(at.x, 0.0)), prev_dir(rest), prev_dir(dir));
            }
            // u + v = 1: the mesh edge, shared with the twin.
            _ => {
                let tw = mesh.twin(h);
                let on_edge = Vec2::new(at.x, 1.0 - at.x);
                if tw == NONE {
                    return WalkEnd {
                        point: ChartPoint { h, uv: on_edge },
                        direction: dir,
                        hit_boundary: true,
                        crossings,
                    };
                }
                (h, uv, d, dir) = (tw, to_twin(on_edge), -rest, -dir);
            }
        }
    }
    WalkEnd {
        point: ChartPoint { h, uv: uv.clamp(Vec2::ZERO, Vec2::ONE) },
        direction: dir,
        hit_boundary: false,
        crossings,
    }
}

/// The texel of a quad of resolution `r` that texel `ij` of quad `e` reaches when stepping
/// `offset` texels in quad coordinates: inside the quad, that texel; past its border, the texel
/// under the end of a [`walk`] from `ij`'s centre through the chart transitions, so the step
/// crosses into neighbouring quads as the surface does. `None` where it leaves the mesh across a
/// boundary edge. The denoiser's à-trous taps (`htex_texel_step` in `htex.glsl`).
///
/// ```
/// use shadel_htex::{mesh::HalfedgeMesh, walk::texel_step, MeshOptions};
/// let (mesh, _) = HalfedgeMesh::build(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]].map(glam::Vec3::from), &[[0, 1, 2]], &MeshOptions::default());
/// assert_eq!(texel_step(&mesh, 4, 0, [1, 1], [1, 0]), Some((0, [2, 1]))); // inside the quad
/// ```
pub fn texel_step(
    mesh: &HalfedgeMesh,
    r: u32,
    e: u32,
    ij: [u32; 2],
    offset: [i32; 2],
) -> Option<(u32, [u32; 2])> {
    let to = [ij[0] as i64 + offset[0] as i64, ij[1] as i64 + offset[1] as i64];
    if to.iter().all(|&t| (0..r as i64).contains(&t)) {
        return Some((e, [to[0] as u32, to[1] as u32]));
    }
    let rf = r as f32;
    let xy = (Vec2::new(ij[0] as f32, ij[1] as f32) + 0.5) / rf;
    let mut delta = Vec2::new(offset[0] as f32, offset[1] as f32) / rf;
    let p = super::chart::quad_to_halfedge(mesh, e, xy);
    // The quad's coordinates in p's chart: the owner's are its own, the twin's turned half a
    // turn, a boundary edge's missing half mirrored across the diagonal.
    if p.h != mesh.edge_halfedge[e as usize] {
        delta = -delta;
    } else if xy.x + xy.y > 1.0 {
        delta = -Vec2::new(delta.y, delta.x);
    }
    let end = walk(mesh, p, delta);
    if end.hit_boundary {
        return None;
    }
    let (eq, xq) = super::chart::halfedge_to_quad(mesh, end.point);
    let iq = (xq * rf).clamp(Vec2::ZERO, Vec2::splat(rf - 1.0));
    Some((eq, [iq.x as u32, iq.y as u32]))
}
