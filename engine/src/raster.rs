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
//! kept triangle, as the ray query would report them, its corners read from the record
//! `raster small` keeps for it ([`RasterVisibility::corners`]). The CPU twins: [`instance_of`]
//! and [`resolve_hit`].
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
use shadel_rg::{BufferDesc as RgBuffer, Dispatch, FaceCull, GraphBuilder, Lifetime, Shader};

use crate::frame::FramePush;
use crate::frame::CLEAR_WORKGROUPS;
pub use crate::method::RasterVisibility;
use crate::method::DRAW_PHASE;
use crate::options::OptionsError;
pub use crate::options::{
    Primary, PIXELS_PER_RASTER_TRIANGLE, RASTER_TRIANGLES_PER_PIXEL, SMALL_TRIANGLE_PIXELS,
};
use crate::shaders;
use shadel_htex::union_find::DisjointSets;
use shadel_scene::{Mesh, Scene};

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

/// Bytes of [`RasterVisibility::corners`] per draw triangle.
pub const CORNER_RECORD_BYTES: u64 = 48;

/// Declares `clear raster`, `raster small` and `rasterize` for a `triangles`-triangle draw at the
/// frame's size, triangles of up to `small_pixels` pixel centres in their bounds rasterized in
/// compute (0: all of them drawn); returns what the methods' first pass reads.
pub fn declare(
    g: &mut GraphBuilder,
    (w, h): (u32, u32),
    triangles: u32,
    small_pixels: u32,
) -> RasterVisibility {
    // Rounded up to whole 16-byte words, which `clear raster` writes.
    let mut hits = g.buffer(
        "raster visibility",
        RgBuffer { size: 16 * (w as u64 * h as u64).div_ceil(2) },
        Lifetime::Transient,
    );
    let mut corners = g.buffer(
        "raster corners",
        RgBuffer { size: CORNER_RECORD_BYTES * triangles.max(1) as u64 },
        Lifetime::Transient,
    );
    // The draw's VkDrawIndirectCommand, then the triangles it draws (`raster_small.comp`).
    let mut list = g.buffer(
        "raster list",
        RgBuffer { size: 4 * (RASTER_LIST_HEADER + triangles as u64) },
        Lifetime::Transient,
    );
    let push = [0u8; std::mem::size_of::<FramePush>()];
    // A few workgroups, each invocation clearing a strided run (a CPU driver pays per workgroup).
    let groups = (w as u64 * h as u64).div_ceil(2 * 64).clamp(1, CLEAR_WORKGROUPS as u64) as u32;
    g.node("clear raster", Shader { name: "clear_raster", spirv: shaders::CLEAR_RASTER })
        .phase(DRAW_PHASE)
        .push_constants(&push)
        .write(&mut hits)
        .write(&mut list)
        .dispatch(Dispatch::Fixed([groups, 1, 1]));
    g.node("raster small", Shader { name: "raster_small", spirv: shaders::RASTER_SMALL })
        .phase(DRAW_PHASE)
        .spec(&[("SMALL_PIXELS", small_pixels)])
        .push_constants(&push)
        .read_write(&mut hits)
        .read_write(&mut list)
        .write(&mut corners)
        .external()
        .dispatch(Dispatch::Threads([triangles.max(1), 1, 1]));
    g.node(
        "rasterize",
        Shader { name: "raster_visibility_vert", spirv: shaders::RASTER_VISIBILITY_VERT },
    )
    .phase(DRAW_PHASE)
    .push_constants(&push)
    .read_write(&mut hits)
    .read(&list)
    .external()
    .draw_indirect(
        Shader { name: "raster_visibility_frag", spirv: shaders::RASTER_VISIBILITY_FRAG },
        &list,
        0,
        [w, h],
    );
    RasterVisibility { hits, corners }
}

/// Words before the listed triangles in `raster list` (`RASTER_LIST_HEADER` in `raster.glsl`):
/// the draw's `VkDrawIndirectCommand`.
pub const RASTER_LIST_HEADER: u64 = 4;

/// Whether a mesh is a closed solid facing outward, seen from outside of which every back face
/// lies behind a front face of the same mesh: with vertices welded by position (and triangles
/// that collapse to a line or point left out), every edge is run once in each direction, and
/// every connected part encloses a positive volume (so a part facing inward, even a cavity's
/// shell, makes the mesh refused). The draw may then cull the mesh's back
/// faces wherever the eye is outside its bounds ([`cull_modes`]), leaving each pixel's nearest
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
        let Some(v) = t.iter().map(|&i| ids.get(i as usize).copied()).collect::<Option<Vec<u32>>>()
        else {
            return false;
        };
        if v[0] == v[1] || v[1] == v[2] || v[2] == v[0] {
            continue;
        }
        for k in 0..3 {
            let (a, b) = (v[k], v[(k + 1) % 3]);
            let e = edges.entry((a.min(b), a.max(b))).or_default();
            if a < b {
                e.0 += 1
            } else {
                e.1 += 1
            }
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
/// [`cull_modes`] needs of it each frame, found once.
pub fn cullable_bounds(mesh: &Mesh) -> Option<(Vec3, Vec3)> {
    closed_outward(mesh).then(|| shadel_scene::bounds(&mesh.positions))
}

/// The faces the raster culls of each instance this frame: [`FaceCull::Back`] where its mesh has
/// `cullable` bounds ([`cullable_bounds`], per mesh), `eye` is outside those bounds placed in the
/// world and its transform keeps orientation, [`FaceCull::Front`] under a mirroring transform
/// (its back faces turn counter-clockwise on screen), else [`FaceCull::None`]. Hidden instances
/// draw nothing and get `None`. `transforms`: each instance's this frame. The GPU reads them as
/// `raster_cull` ([`cull_word`]).
pub fn cull_modes(
    scene: &Scene,
    cullable: &[Option<(Vec3, Vec3)>],
    transforms: &[Mat4],
    visible: &[bool],
    eye: Vec3,
) -> Vec<FaceCull> {
    let modes = scene.instances.iter().enumerate().map(|(i, inst)| {
        if !visible.get(i).copied().unwrap_or(true) {
            return FaceCull::None;
        }
        let t = transforms.get(i).copied().unwrap_or(inst.transform);
        let det = t.determinant();
        match cullable.get(inst.mesh as usize).copied().flatten() {
            Some(object) if det != 0.0 && det.is_finite() && !inside_bounds(object, t, eye) => {
                if det > 0.0 {
                    FaceCull::Back
                } else {
                    FaceCull::Front
                }
            }
            _ => FaceCull::None,
        }
    });
    modes.collect()
}

/// A cull mode as `raster_cull` holds it (`RASTER_CULL_*` in `objects.glsl`).
pub fn cull_word(cull: FaceCull) -> u32 {
    match cull {
        FaceCull::None => 0,
        FaceCull::Back => 1,
        FaceCull::Front => 2,
    }
}

/// Whether `eye` is in (or within a ten-thousandth of their size of) the world bounds of the
/// object-space box `(lo, hi)` placed by `t`.
fn inside_bounds((lo, hi): (Vec3, Vec3), t: Mat4, eye: Vec3) -> bool {
    let corners = (0..8).map(|k| {
        t.transform_point3(Vec3::new(
            [lo.x, hi.x][k & 1],
            [lo.y, hi.y][(k >> 1) & 1],
            [lo.z, hi.z][k >> 2],
        ))
    });
    let (wlo, whi) =
        corners.fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(a, b), p| (a.min(p), b.max(p)));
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
pub fn resolve_hit(
    a: [f32; 3],
    b: [f32; 3],
    c: [f32; 3],
    o: [f32; 3],
    dir: [f32; 3],
) -> ([f32; 2], f32) {
    let (a, b, c, o, dir) =
        (Vec3::from(a), Vec3::from(b), Vec3::from(c), Vec3::from(o), Vec3::from(dir));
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

/// Twin of `raster_screen` (raster.glsl): the framebuffer position (pixel centres at k + 0.5)
/// and view-axis distance w of the camera-relative point `d`, for a camera of axes `f`, `r`, `u`
/// (`GpuCameraFrame`'s forward, right, up), a `size`-pixel frame and `jitter`.
pub fn screen_point(
    d: Vec3,
    f: Vec3,
    r: Vec3,
    u: Vec3,
    size: [f32; 2],
    jitter: [f32; 2],
) -> [f32; 3] {
    let w = d.dot(f) / f.dot(f);
    let (sx, sy) = (d.dot(r) / r.dot(r) / w, -d.dot(u) / u.dot(u) / w);
    [(sx + 1.0) * 0.5 * size[0] - jitter[0], (sy + 1.0) * 0.5 * size[1] - jitter[1], w]
}

/// Twin of `raster_area`: twice the signed area of screen triangle (a, b, c), positive where it
/// turns clockwise on screen (y down): a back face to the draw's counter-clockwise front face.
pub fn screen_area(a: [f32; 2], b: [f32; 2], c: [f32; 2]) -> f32 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Twin of `raster_edge`: the edge function of (a, b) at p, from the lesser endpoint, so that an
/// edge shared by two triangles gives them exactly opposite values.
fn edge(a: [f32; 2], b: [f32; 2], p: [f32; 2]) -> f32 {
    let swap = a[0] > b[0] || (a[0] == b[0] && a[1] > b[1]);
    let (lo, hi) = if swap { (b, a) } else { (a, b) };
    let e = (hi[0] - lo[0]) * (p[1] - lo[1]) - (hi[1] - lo[1]) * (p[0] - lo[0]);
    if swap {
        -e
    } else {
        e
    }
}

/// How a triangle covers a pixel centre ([`covers`]; `RASTER_*` in `raster.glsl`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cover {
    Outside,
    /// Outside, but within 1/64 pixel of the edges: `raster small` keeps it at half its depth's
    /// 1/w, to fill a pixel nothing else covers.
    NearEdge([f32; 3]),
    /// Inside or on every edge, with the point's barycentric weights.
    Inside([f32; 3]),
}

/// Twin of `raster_covers`: how screen triangle (a, b, c) of non-zero double area `area`
/// ([`screen_area`]) covers pixel centre `p`: inside (every edge function ≥ 0), near an edge
/// (inside with each edge moved out by 1/64 pixel, in L1 length) or outside, with p's
/// barycentric weights of a, b, c clamped to the triangle.
///
/// ```
/// use shadel_engine::raster::{covers, screen_area, Cover};
/// let (a, b, c) = ([0.0, 0.0], [4.0, 0.0], [0.0, 4.0]);
/// let area = screen_area(a, b, c);
/// assert_eq!(covers(a, b, c, area, [1.0, 1.0]), Cover::Inside([0.5, 0.25, 0.25]));
/// assert_eq!(covers(a, b, c, area, [2.0, 2.0]), Cover::Inside([0.0, 0.5, 0.5])); // on the long edge
/// assert!(matches!(covers(a, b, c, area, [2.01, 2.0]), Cover::NearEdge(l) if l[0] == 0.0));
/// assert_eq!(covers(a, b, c, area, [2.5, 2.5]), Cover::Outside);
/// ```
pub fn covers(a: [f32; 2], b: [f32; 2], c: [f32; 2], area: f32, p: [f32; 2]) -> Cover {
    let sgn = if area > 0.0 { 1.0 } else { -1.0 };
    let e = [edge(b, c, p) * sgn, edge(c, a, p) * sgn, edge(a, b, p) * sgn];
    let l1 = |x: [f32; 2], y: [f32; 2]| (y[0] - x[0]).abs() + (y[1] - x[1]).abs();
    let slack = [l1(b, c), l1(c, a), l1(a, b)].map(|s| s * (-1.0 / 64.0));
    let l = e.map(|x| x.max(0.0));
    let sum = (l[0] + l[1] + l[2]).max(1e-30);
    let l = l.map(|x| x / sum);
    if e.iter().all(|&x| x >= 0.0) {
        Cover::Inside(l)
    } else if (0..3).all(|k| e[k] >= slack[k]) {
        Cover::NearEdge(l)
    } else {
        Cover::Outside
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shadel_scene::{generate, Instance};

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

    /// Two triangles sharing an edge leave no pixel centre between them out, whatever the
    /// edge's direction (pixel centres exactly on it included), and a point the slack takes in
    /// lies within 1/64 pixel of the triangle.
    #[test]
    fn triangles_sharing_an_edge_cover_every_pixel_centre_between_them() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::SmallRng::seed_from_u64(3);
        for k in 0..400 {
            // Corners on a pixel-centre grid half the time, so that edges run through centres.
            let mut pt = || {
                let p: [f32; 2] = [rng.gen_range(0.0..8.0), rng.gen_range(0.0..8.0)];
                if k % 2 == 0 {
                    p.map(|x| x.floor() + 0.5)
                } else {
                    p
                }
            };
            let (a, b, c, d) = (pt(), pt(), pt(), pt());
            // (a, b, c) and (b, a, d) share edge ab; d on the other side of it from c.
            let (ac, ad) = (screen_area(a, b, c), screen_area(b, a, d));
            if ac == 0.0 || ad == 0.0 || (ac > 0.0) != (ad > 0.0) {
                continue;
            }
            for y in 0..8 {
                for x in 0..8 {
                    let p = [x as f32 + 0.5, y as f32 + 0.5];
                    let weights = |c: Cover| match c {
                        Cover::Inside(l) => Some((l, true)),
                        Cover::NearEdge(l) => Some((l, false)),
                        Cover::Outside => None,
                    };
                    let (in_c, in_d) =
                        (weights(covers(a, b, c, ac, p)), weights(covers(b, a, d, ad, p)));
                    // Inside the quad (a, c, b, d) exactly: the union of the two triangles.
                    let exact = |t: [[f32; 2]; 3], area: f32| {
                        let s = area.signum();
                        [(t[1], t[2]), (t[2], t[0]), (t[0], t[1])]
                            .iter()
                            .all(|&(u, v)| s * screen_area(u, v, p) >= 0.0)
                    };
                    if exact([a, b, c], ac) || exact([b, a, d], ad) {
                        // Without the slack: the edge functions alone leave no centre out.
                        let inside =
                            |x: Option<([f32; 3], bool)>| x.is_some_and(|(_, inside)| inside);
                        assert!(
                            inside(in_c) || inside(in_d),
                            "case {k}: pixel centre {p:?} between {a:?} {b:?} {c:?} {d:?} left out"
                        );
                    }
                    if let Some((l, _)) = in_c {
                        assert!(
                            (l.iter().sum::<f32>() - 1.0).abs() < 1e-5
                                && l.iter().all(|&w| w >= 0.0),
                            "case {k}: weights {l:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn closed_instances_seen_from_outside_cull_their_back_faces() {
        let mut scene = Scene::from_mesh(cube(), vec![Default::default()]);
        scene.meshes.push(generate::plane(1));
        let at = |x: f32| Mat4::from_translation(Vec3::new(x, 0.0, 0.0));
        scene.instances = vec![
            Instance { mesh: 0, transform: at(0.0), texel_density: None },
            Instance { mesh: 0, transform: at(4.0), texel_density: None },
            Instance { mesh: 1, transform: at(8.0), texel_density: None },
            Instance {
                mesh: 0,
                transform: at(12.0) * Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)),
                texel_density: None,
            },
        ];
        let closed: Vec<Option<(Vec3, Vec3)>> = scene.meshes.iter().map(cullable_bounds).collect();
        assert_eq!(closed, [Some((Vec3::splat(-1.0), Vec3::splat(1.0))), None]);
        let transforms: Vec<Mat4> = scene.instances.iter().map(|i| i.transform).collect();
        let (none, back, front) = (FaceCull::None, FaceCull::Back, FaceCull::Front);
        // From outside everything: both cubes culled, the plane not, the mirrored cube by its
        // front faces.
        let eye = Vec3::new(0.0, 0.0, 10.0);
        assert_eq!(
            cull_modes(&scene, &closed, &transforms, &[true; 4], eye),
            [back, back, none, front]
        );
        // From inside the first cube: that one is drawn whole.
        assert_eq!(
            cull_modes(&scene, &closed, &transforms, &[true; 4], Vec3::ZERO),
            [none, back, none, front]
        );
        // Hidden instances draw nothing.
        assert_eq!(
            cull_modes(&scene, &closed, &transforms, &[false, true, false, true], eye),
            [none, back, none, front]
        );
        // A flattened (singular) placement culls nothing.
        let flat = [
            transforms[0],
            transforms[1],
            transforms[2],
            Mat4::from_scale(Vec3::new(1.0, 0.0, 1.0)),
        ];
        assert_eq!(
            cull_modes(&scene, &closed, &flat, &[false, false, false, true], eye),
            [none, none, none, none]
        );
        assert_eq!([none, back, front].map(cull_word), [0, 1, 2]);
    }
}
