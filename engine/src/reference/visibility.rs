//! CPU twin of the visibility pass: the same primary rays traced through an obvhs CWBVH over
//! the scene's world-space triangles.

use glam::{DVec3, Vec3, Vec3A};
use obvhs::{
    cwbvh::builder::build_cwbvh_from_tris,
    ray::{Ray, RayHit},
    triangle::Triangle,
    BvhBuildParams,
};

use crate::visibility::VisHit;
use shadel_scene::{CameraFrame, Scene};

/// The scene flattened to world-space triangles with one BVH over all of them.
pub struct CpuScene {
    triangles: Vec<Triangle>,
    /// (instance, mesh triangle id) of each entry of `triangles`.
    ids: Vec<(u32, u32)>,
    /// Index in `triangles` of each instance's first triangle.
    first: Vec<u32>,
    /// −1 for instances under a mirroring transform (their front faces wind clockwise).
    winding: Vec<f32>,
    /// Each instance's normal matrix (inverse transpose), for shading normals.
    normal_to_world: Vec<glam::Mat3>,
    bvh: obvhs::cwbvh::CwBvh,
}

/// A hit's surface ([`CpuScene::surface`]).
#[derive(Clone, Copy, Debug)]
pub struct CpuSurface {
    /// Geometric front-face normal (counter-clockwise, clockwise under a mirroring transform;
    /// world space).
    pub n: Vec3,
    /// Shading normal (the mesh's vertex normals interpolated; `n` without them), on `n`'s side.
    pub ns: Vec3,
    pub p: Vec3,
    pub albedo: Vec3,
    pub emission: Vec3,
    pub two_sided: bool,
}

impl CpuScene {
    /// Flattens `scene` with its instances at frame 0.
    pub fn new(scene: &Scene) -> Self {
        Self::at_frame(scene, 0)
    }

    /// Flattens `scene` with its instances at `frame` (animated scenes).
    pub fn at_frame(scene: &Scene, frame: u32) -> Self {
        let mut triangles = Vec::with_capacity(scene.triangle_count());
        let mut ids = Vec::with_capacity(scene.triangle_count());
        let transforms = scene.at_frame(frame);
        let mut first = Vec::with_capacity(scene.instances.len());
        let winding = transforms.iter().map(crate::shading::winding).collect();
        let normal_to_world =
            transforms.iter().map(|t| glam::Mat3::from_mat4(*t).inverse().transpose()).collect();
        for (i, inst) in scene.instances.iter().enumerate() {
            first.push(triangles.len() as u32);
            let mesh = &scene.meshes[inst.mesh as usize];
            let world: Vec<Vec3A> =
                mesh.positions.iter().map(|p| transforms[i].transform_point3(*p).into()).collect();
            for (t, tri) in mesh.triangles.iter().enumerate() {
                triangles.push(Triangle {
                    v0: world[tri[0] as usize],
                    v1: world[tri[1] as usize],
                    v2: world[tri[2] as usize],
                });
                ids.push((i as u32, t as u32));
            }
        }
        let mut build_time = std::time::Duration::ZERO;
        let bvh =
            build_cwbvh_from_tris(&triangles, BvhBuildParams::medium_build(), &mut build_time);
        CpuScene { triangles, ids, first, winding, normal_to_world, bvh }
    }

    /// What a path needs of the surface a hit found (textures applied). Twin of `surface_at`
    /// in `path.glsl`.
    pub fn surface(&self, scene: &Scene, hit: &VisHit, origin: Vec3, dir: Vec3) -> CpuSurface {
        let k = self.index_of(hit);
        let t = &self.triangles[k];
        let i = hit.instance as usize;
        let n =
            (Vec3::from((t.v1 - t.v0).cross(t.v2 - t.v0)) * self.winding[i]).normalize_or(Vec3::Y);
        let mesh = scene.instances[i].mesh;
        let ns = scene.meshes[mesh as usize]
            .normal_at(hit.triangle as usize, hit.b1, hit.b2)
            .map_or(n, |m| crate::shading::world_shading_normal(self.normal_to_world[i], m, n));
        let (albedo, emission, two_sided) = scene.surface(mesh, hit.triangle, hit.b1, hit.b2);
        CpuSurface { n, ns, p: origin + dir * hit.t, albedo, emission, two_sided }
    }

    /// The hit triangle's index in the scene's flattening (instances in order, each instance's
    /// triangles in mesh order), as `LightList::triangle_light` is indexed.
    pub fn triangle_index(&self, hit: &VisHit) -> Option<usize> {
        hit.is_hit().then(|| self.index_of(hit))
    }

    fn index_of(&self, hit: &VisHit) -> usize {
        self.first[hit.instance as usize] as usize + hit.triangle as usize
    }

    /// Whether anything lies along `dir` (unit) from `origin` closer than `tmax`.
    pub fn occluded(&self, origin: Vec3, dir: Vec3, tmax: f32) -> bool {
        let ray = Ray::new(origin.into(), dir.into(), 0.0, tmax);
        let mut hit = RayHit::none();
        self.bvh.ray_traverse(ray, &mut hit, |r, id| {
            let tri = &self.triangles[self.bvh.primitive_indices[id] as usize];
            intersect(tri, r).map_or(f32::INFINITY, |(t, _, _)| t)
        })
    }

    /// Closest hit along `dir` (unit) from `origin`, as a [`VisHit`].
    pub fn closest_hit(&self, origin: Vec3, dir: Vec3) -> VisHit {
        let ray = Ray::new(origin.into(), dir.into(), 0.0, f32::INFINITY);
        let mut hit = RayHit::none();
        let mut best = (f32::INFINITY, 0.0f32, 0.0f32);
        let found = self.bvh.ray_traverse(ray, &mut hit, |r, id| {
            let tri = &self.triangles[self.bvh.primitive_indices[id] as usize];
            match intersect(tri, r) {
                Some((t, b1, b2)) if t < r.tmax => {
                    if t < best.0 {
                        best = (t, b1, b2);
                    }
                    t
                }
                _ => f32::INFINITY,
            }
        });
        if !found {
            return VisHit::MISS;
        }
        let (instance, triangle) =
            self.ids[self.bvh.primitive_indices[hit.primitive_id as usize] as usize];
        VisHit { instance, triangle, b1: best.1, b2: best.2, t: best.0, lod: 0.0 }
    }
}

/// Möller–Trumbore in f64, two-sided: (t, b1, b2) of the hit within `[ray.tmin, ray.tmax]`.
/// Double precision keeps the twin's barycentrics far below the GPU comparison tolerance, also
/// for tiny triangles seen at grazing angles.
fn intersect(tri: &Triangle, ray: &Ray) -> Option<(f32, f32, f32)> {
    let d = |v: Vec3A| DVec3::new(v.x as f64, v.y as f64, v.z as f64);
    let (v0, v1, v2) = (d(tri.v0), d(tri.v1), d(tri.v2));
    let (o, dir) = (d(ray.origin), d(ray.direction));
    let e1 = v1 - v0;
    let e2 = v2 - v0;
    let p = dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-300 {
        return None;
    }
    let inv = 1.0 / det;
    let s = o - v0;
    let b1 = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&b1) {
        return None;
    }
    let q = s.cross(e1);
    let b2 = dir.dot(q) * inv;
    if b2 < 0.0 || b1 + b2 > 1.0 {
        return None;
    }
    let t = (e2.dot(q) * inv) as f32;
    (t >= ray.tmin && t <= ray.tmax).then_some((t, b1 as f32, b2 as f32))
}

/// Traces one primary ray per pixel of `frame` on all cores; row-major like the GPU buffer.
pub fn trace_visibility(scene: &CpuScene, frame: &CameraFrame, jitter: [f32; 2]) -> Vec<VisHit> {
    super::parallel_pixels(
        frame.width,
        frame.height,
        VisHit::MISS,
        |_, _| {},
        |x, y| scene.closest_hit(frame.origin, frame.ray_dir(x, y, jitter)),
    )
}
