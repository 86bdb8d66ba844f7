//! Rasterized primary visibility, the frame's first nodes under [`Primary::Raster`] (the
//! default): `clear raster` zeroes one 64-bit word per pixel and `rasterize` draws every
//! instance's triangles into them (`raster_visibility.vert` / `.frag`), each pixel keeping its
//! nearest fragment as (1/w) << 32 | draw triangle. The methods' first pass (os-htex's and os-uv's
//! prez, ss-restir's G-buffer) then reads each pixel's hit from there (`raster.glsl`) instead of
//! tracing a primary ray: on lavapipe a ray costs the same in every pass, and a primary ray per
//! pixel was a third of all the rays of a frame.
//!
//! The draw's triangles are the instances' in instance order ([`crate::accel::GpuInstanceInfo`]'s
//! `draw_offset`); the barycentrics and distance come from intersecting the pixel's ray with the
//! kept triangle, as the ray query would report them. The CPU twins: [`instance_of`] and
//! [`resolve_hit`].
//!
//! ```
//! use shadel_engine::raster::{instance_of, resolve_hit};
//! // Instances of 4, 0 and 6 triangles: draw triangle 5 is the third one's second.
//! assert_eq!(instance_of(&[0, 4, 4], 5), 2);
//! let ([b1, b2], t) = resolve_hit([0.0, 0.0, -2.0], [1.0, 0.0, -2.0], [0.0, 1.0, -2.0], [0.0; 3], [0.0, 0.0, -1.0]);
//! assert_eq!((b1, b2, t), (0.0, 0.0, 2.0));
//! ```

use std::collections::HashMap;

use glam::{Mat4, Vec3};
use shadel_rg::{BufferDesc as RgBuffer, BufferHandle, Dispatch, FaceCull, GraphBuilder, Lifetime, RasterDraw, Shader};

use crate::frame::FramePush;
use crate::render::{FrameIo, OptionsError};
use crate::scene::{Mesh, Scene};
use crate::shaders;
use crate::union_find::DisjointSets;

/// How a frame finds each pixel's primary hit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Primary {
    /// Whichever of the two costs less for the scene at the frame's size ([`Primary::resolve`]).
    #[default]
    Auto,
    /// Rasterize the instances (no rays).
    Raster,
    /// One ray query per pixel.
    Ray,
}

/// Pixels per drawn triangle below which [`Primary::Auto`] traces instead of rasterizing. On
/// lavapipe the draw costs about 1 µs per triangle (setup and binning, one thread) and a primary
/// ray 0.2–0.6 µs per pixel: 100 k triangles took 97 ms to draw at 128² against 10 ms of rays.
pub const PIXELS_PER_RASTER_TRIANGLE: u64 = 4;

impl Primary {
    /// The name the CLI, the suites and `stats.json` use.
    pub fn name(self) -> &'static str {
        match self {
            Primary::Auto => "auto",
            Primary::Raster => "raster",
            Primary::Ray => "ray",
        }
    }

    /// The choice for a scene drawing `triangles` triangles into `pixels` pixels: `Auto`
    /// rasterizes when there are at least [`PIXELS_PER_RASTER_TRIANGLE`] pixels per triangle and
    /// traces otherwise; the others stay as they are.
    ///
    /// ```
    /// use shadel_engine::raster::Primary;
    /// assert_eq!(Primary::Auto.resolve(36, 128 * 128), Primary::Raster); // the Cornell box
    /// assert_eq!(Primary::Auto.resolve(100_000, 128 * 128), Primary::Ray); // a scanned bust
    /// assert_eq!(Primary::Raster.resolve(100_000, 128 * 128), Primary::Raster);
    /// ```
    pub fn resolve(self, triangles: u64, pixels: u64) -> Primary {
        match self {
            Primary::Auto if triangles.saturating_mul(PIXELS_PER_RASTER_TRIANGLE) <= pixels => Primary::Raster,
            Primary::Auto => Primary::Ray,
            chosen => chosen,
        }
    }
}

/// Triangles of the raster draw: every instance's mesh, hidden instances too (they draw nothing
/// but keep their run, so the draw's triangle ids do not move).
pub fn draw_triangles(scene: &Scene) -> Result<u32, OptionsError> {
    let n = scene.triangle_count() as u64;
    // Three vertices each in one draw, and ids in the visibility word's low 32 bits.
    if 3 * n > u32::MAX as u64 {
        return Err(OptionsError(format!("the scene's instances hold {n} triangles; rasterized visibility draws at most {} (use --primary ray)", u32::MAX / 3)));
    }
    Ok(n as u32)
}

/// Declares `clear raster` and `rasterize` for a `triangles`-triangle draw at the frame's size;
/// returns the visibility words the methods' first pass reads.
pub fn declare(g: &mut GraphBuilder, io: &FrameIo, triangles: u32) -> BufferHandle {
    let (w, h) = io.size;
    let mut hits = g.buffer("raster visibility", RgBuffer { size: 8 * w as u64 * h as u64 }, Lifetime::Transient);
    let push = [0u8; std::mem::size_of::<FramePush>()];
    // A few workgroups, each invocation clearing a strided run (a CPU driver pays per workgroup).
    let groups = (2 * w as u64 * h as u64).div_ceil(64).clamp(1, crate::os_htex::CLEAR_WORKGROUPS as u64) as u32;
    g.node("clear raster", Shader { name: "clear_raster", spirv: shaders::CLEAR_RASTER }).push_constants(&push).write(&mut hits).dispatch(Dispatch::Fixed([groups, 1, 1]));
    g.node("rasterize", Shader { name: "raster_visibility_vert", spirv: shaders::RASTER_VISIBILITY_VERT })
        .push_constants(&push)
        .read_write(&mut hits)
        .external()
        .draw(Shader { name: "raster_visibility_frag", spirv: shaders::RASTER_VISIBILITY_FRAG }, 3 * triangles, [w, h]);
    hits
}

/// Whether a mesh is a closed solid facing outward, seen from outside of which every back face
/// lies behind a front face of the same mesh: with vertices welded by position (and triangles
/// that collapse to a line or point left out), every edge is run once in each direction, and
/// every connected part encloses a positive volume (so a part facing inward, even a cavity's
/// shell, makes the mesh refused). The draw may then cull the mesh's back
/// faces wherever the eye is outside its bounds ([`draws`]), leaving each pixel's nearest
/// triangle as it was.
///
/// ```
/// use shadel_engine::raster::closed_outward;
/// use shadel_engine::scene::generate;
/// assert!(closed_outward(&generate::cuboid("box", [-1.0; 3].into(), [1.0; 3].into())));
/// assert!(!closed_outward(&generate::plane(1))); // open
/// ```
pub fn closed_outward(mesh: &Mesh) -> bool {
    let mut welded: HashMap<[u32; 3], u32> = HashMap::new();
    let ids: Vec<u32> = mesh
        .positions
        .iter()
        .map(|p| {
            let next = welded.len() as u32;
            *welded.entry(p.to_array().map(f32::to_bits)).or_insert(next)
        })
        .collect();
    // (runs a → b with a < b, runs b → a) per undirected edge, and the parts by union-find.
    let mut edges: HashMap<(u32, u32), (u32, u32)> = HashMap::new();
    let mut parts = DisjointSets::new(welded.len());
    let mut kept = Vec::with_capacity(mesh.triangles.len());
    for t in &mesh.triangles {
        let Some(v) = t.iter().map(|&i| ids.get(i as usize).copied()).collect::<Option<Vec<u32>>>() else { return false };
        if v[0] == v[1] || v[1] == v[2] || v[2] == v[0] {
            continue;
        }
        for k in 0..3 {
            let (a, b) = (v[k], v[(k + 1) % 3]);
            let e = edges.entry((a.min(b), a.max(b))).or_default();
            if a < b { e.0 += 1 } else { e.1 += 1 }
            parts.union(a, b);
        }
        kept.push([t[0], t[1], t[2], v[0]]);
    }
    if kept.is_empty() || edges.values().any(|&(f, b)| (f, b) != (1, 1)) {
        return false;
    }
    // Six times each part's signed volume, in f64 about the mesh's first vertex.
    let origin = mesh.positions[kept[0][0] as usize].as_dvec3();
    let mut volume: HashMap<u32, f64> = HashMap::new();
    for [a, b, c, v0] in kept {
        let p = |i: u32| mesh.positions[i as usize].as_dvec3() - origin;
        *volume.entry(parts.find(v0)).or_default() += p(a).dot(p(b).cross(p(c)));
    }
    volume.values().all(|&v| v > 0.0)
}

/// A mesh's object-space bounds if the draw may cull its back faces ([`closed_outward`]): what
/// [`draws`] needs of it each frame, found once.
pub fn cullable_bounds(mesh: &Mesh) -> Option<(Vec3, Vec3)> {
    closed_outward(mesh).then(|| crate::scene::bounds(&mesh.positions))
}

/// The raster node's draws for one frame: each shown instance's run of the draw (hidden ones
/// draw nothing), culling back faces where its mesh has `cullable` bounds ([`cullable_bounds`],
/// per mesh) and `eye` is outside those bounds placed in the world: [`FaceCull::Back`] under a
/// transform that keeps orientation, [`FaceCull::Front`] under a mirroring one (its back faces
/// turn counter-clockwise on screen). Consecutive runs alike are merged into one draw.
/// `transforms`: each instance's this frame.
pub fn draws(scene: &Scene, cullable: &[Option<(Vec3, Vec3)>], transforms: &[Mat4], visible: &[bool], eye: Vec3) -> Vec<RasterDraw> {
    let mut out: Vec<RasterDraw> = Vec::new();
    for (i, (inst, (first, triangles))) in scene.instances.iter().zip(scene.triangle_runs()).enumerate() {
        // Vertices: the draw holds at most u32::MAX of them (draw_triangles).
        let (first, count) = ((3 * first) as u32, (3 * triangles) as u32);
        let t = transforms.get(i).copied().unwrap_or(inst.transform);
        if visible.get(i).copied().unwrap_or(true) && count > 0 {
            let det = t.determinant();
            let cull = match cullable.get(inst.mesh as usize).copied().flatten() {
                Some(object) if det != 0.0 && det.is_finite() && !inside_bounds(object, t, eye) => {
                    if det > 0.0 {
                        FaceCull::Back
                    } else {
                        FaceCull::Front
                    }
                }
                _ => FaceCull::None,
            };
            match out.last_mut() {
                Some(d) if d.cull == cull && d.first_vertex + d.vertex_count == first => d.vertex_count += count,
                _ => out.push(RasterDraw { first_vertex: first, vertex_count: count, cull }),
            }
        }
    }
    out
}

/// Whether `eye` is in (or within a ten-thousandth of their size of) the world bounds of the
/// object-space box `(lo, hi)` placed by `t`.
fn inside_bounds((lo, hi): (Vec3, Vec3), t: Mat4, eye: Vec3) -> bool {
    let corners = (0..8).map(|k| t.transform_point3(Vec3::new([lo.x, hi.x][k & 1], [lo.y, hi.y][(k >> 1) & 1], [lo.z, hi.z][k >> 2])));
    let (wlo, whi) = corners.fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(a, b), p| (a.min(p), b.max(p)));
    let margin = 1e-4 * (whi - wlo).max_element() + f32::MIN_POSITIVE;
    !(eye.cmplt(wlo - margin).any() || eye.cmpgt(whi + margin).any())
}

/// Twin of `raster_instance` (raster.glsl): the instance whose run of the draw holds draw
/// triangle `g`, given each instance's first draw triangle (non-decreasing).
pub fn instance_of(draw_offsets: &[u32], g: u32) -> usize {
    let (mut lo, mut hi) = (0usize, draw_offsets.len());
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if draw_offsets[mid] <= g {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Twin of `raster_resolve` (raster.glsl): the barycentrics (of the second and third corner)
/// and distance a ray query would report for the ray `o + t·dir` (unit `dir`) on triangle
/// (a, b, c), clamped into the triangle; the centroid for a triangle seen edge-on.
pub fn resolve_hit(a: [f32; 3], b: [f32; 3], c: [f32; 3], o: [f32; 3], dir: [f32; 3]) -> ([f32; 2], f32) {
    let (a, b, c, o, dir) = (Vec3::from(a), Vec3::from(b), Vec3::from(c), Vec3::from(o), Vec3::from(dir));
    let (e1, e2, s) = (b - a, c - a, o - a);
    let (p, q) = (dir.cross(e2), s.cross(e1));
    let inv = 1.0 / e1.dot(p);
    let (mut u, mut v, mut t) = (s.dot(p) * inv, dir.dot(q) * inv, e2.dot(q) * inv);
    if !(u.is_finite() && v.is_finite() && t.is_finite()) {
        (u, v) = (1.0 / 3.0, 1.0 / 3.0);
        t = ((a + b + c) / 3.0 - o).length();
    }
    let (u, v) = (u.max(0.0), v.max(0.0));
    let sum = u + v;
    let bary = if sum > 1.0 { [u / sum, v / sum] } else { [u, v] };
    (bary, t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{generate, Instance};

    fn cube() -> Mesh {
        generate::cuboid("cube", Vec3::splat(-1.0), Vec3::splat(1.0))
    }

    #[test]
    fn closed_outward_accepts_solids_and_refuses_open_inverted_or_broken_meshes() {
        assert!(closed_outward(&cube()));
        // Poles of repeated vertices collapse triangles, which are left out.
        assert!(closed_outward(&generate::sphere("ball", 8, 16, |_| 1.0)));
        assert!(closed_outward(&generate::cylinder("plate", 12, 0.3, 0.05, false)));
        assert!(!closed_outward(&generate::cylinder("cup", 12, 0.1, 0.2, true)), "open top");
        let mut hole = cube();
        hole.triangles.pop();
        assert!(!closed_outward(&hole), "a missing triangle leaves a boundary");
        let mut inverted = cube();
        inverted.triangles.iter_mut().for_each(|t| t.swap(1, 2));
        assert!(!closed_outward(&inverted), "faces inward");
        let mut flipped = cube();
        flipped.triangles[0].swap(1, 2);
        assert!(!closed_outward(&flipped), "one triangle against its neighbours");
        // A part facing inward is refused even where the total volume is positive: a separate
        // one could be seen from outside; a cavity's shell could not, but is refused too.
        let inner = generate::cuboid("inner", Vec3::splat(-0.5), Vec3::splat(0.5));
        let mut hollow = cube();
        hollow.positions.extend(&inner.positions);
        hollow.triangles.extend(inner.triangles.iter().map(|t| [t[0] + 8, t[2] + 8, t[1] + 8]));
        assert!(!closed_outward(&hollow), "a cavity's shell: refused (conservative)");
        let mut pair = cube();
        pair.positions.extend(inner.positions.iter().map(|p| *p + Vec3::new(5.0, 0.0, 0.0)));
        pair.triangles.extend(inner.triangles.iter().map(|t| [t[0] + 8, t[1] + 8, t[2] + 8]));
        assert!(closed_outward(&pair), "two solids facing outward");
        let mut two = cube();
        two.positions.extend(inner.positions.iter().map(|p| *p + Vec3::new(5.0, 0.0, 0.0)));
        two.triangles.extend(inner.triangles.iter().map(|t| [t[0] + 8, t[2] + 8, t[1] + 8]));
        assert!(!closed_outward(&two), "a separate part facing inward");
        let mut broken = cube();
        broken.triangles[3][0] = 99;
        assert!(!closed_outward(&broken), "an index out of range");
        // Unwelded corners (a box of 24 vertices) are welded by position.
        let mut unwelded = cube();
        let old = std::mem::take(&mut unwelded.positions);
        for t in unwelded.triangles.iter_mut() {
            for v in t.iter_mut() {
                unwelded.positions.push(old[*v as usize]);
                *v = unwelded.positions.len() as u32 - 1;
            }
        }
        assert!(closed_outward(&unwelded));
    }

    #[test]
    fn draws_cull_closed_instances_seen_from_outside_and_merge_runs() {
        let mut scene = Scene::from_mesh(cube(), vec![Default::default()]);
        scene.meshes.push(generate::plane(1));
        let at = |x: f32| Mat4::from_translation(Vec3::new(x, 0.0, 0.0));
        scene.instances = vec![
            Instance { mesh: 0, transform: at(0.0), texel_density: None },
            Instance { mesh: 0, transform: at(4.0), texel_density: None },
            Instance { mesh: 1, transform: at(8.0), texel_density: None },
            Instance { mesh: 0, transform: at(12.0) * Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)), texel_density: None },
        ];
        let closed: Vec<Option<(Vec3, Vec3)>> = scene.meshes.iter().map(cullable_bounds).collect();
        assert_eq!(closed, [Some((Vec3::splat(-1.0), Vec3::splat(1.0))), None]);
        let transforms: Vec<Mat4> = scene.instances.iter().map(|i| i.transform).collect();
        let (cube_v, plane_v) = (36, 3 * scene.meshes[1].triangles.len() as u32);
        let d = |first, count, cull| RasterDraw { first_vertex: first, vertex_count: count, cull };
        let (none, back, front) = (FaceCull::None, FaceCull::Back, FaceCull::Front);
        // From outside everything: both cubes culled (one draw), the plane not, the mirrored cube
        // by its front faces.
        let eye = Vec3::new(0.0, 0.0, 10.0);
        assert_eq!(draws(&scene, &closed, &transforms, &[true; 4], eye), [d(0, 2 * cube_v, back), d(2 * cube_v, plane_v, none), d(2 * cube_v + plane_v, cube_v, front)]);
        // From inside the first cube: that one is drawn whole.
        assert_eq!(draws(&scene, &closed, &transforms, &[true; 4], Vec3::ZERO), [d(0, cube_v, none), d(cube_v, cube_v, back), d(2 * cube_v, plane_v, none), d(2 * cube_v + plane_v, cube_v, front)]);
        // Hidden instances draw nothing; the others keep their runs.
        assert_eq!(draws(&scene, &closed, &transforms, &[false, true, false, true], eye), [d(cube_v, cube_v, back), d(2 * cube_v + plane_v, cube_v, front)]);
        // A flattened (singular) placement culls nothing.
        let flat = [transforms[0], transforms[1], transforms[2], Mat4::from_scale(Vec3::new(1.0, 0.0, 1.0))];
        assert_eq!(draws(&scene, &closed, &flat, &[false, false, false, true], eye), [d(2 * cube_v + plane_v, cube_v, none)]);
    }
}
