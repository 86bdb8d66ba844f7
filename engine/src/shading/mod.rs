//! Light transport shared by the GPU kernels and their CPU twins (ARCHITECTURE §6): emissive-triangle
//! light lists sampled by power, next-event estimation, random numbers, robust ray offsets.
//! `shaders_glsl/include/sampling.glsl` mirrors every function here.

mod lights;
pub mod octahedral;
mod random;

pub use lights::{
    cone_direction, luminance, mis_power, GpuLight, LightKind, LightList, LightSample, NeeSample,
    NO_LIGHT, SHADOW_TO_INFINITY,
};
pub use random::{offset_ray, pcg_hash, RayOffsets, Rng};

/// +1, or −1 for a mirroring transform: the factor that turns the cross product of world-space
/// triangle edges into the front-face normal (ARCHITECTURE §6).
pub fn winding(t: &glam::Mat4) -> f32 {
    if t.determinant() < 0.0 {
        -1.0
    } else {
        1.0
    }
}

/// A shading normal `n` (object space, not unit) in world space under the normal matrix
/// `normal_to_world`, on the side of the geometric normal `ng` (world, unit): `ng` itself where
/// `n` vanishes or points to the other side (normals that disagree with the winding). Twin of
/// `obj_world_shading_normal` in `objects.glsl`.
///
/// ```
/// use glam::{Mat3, Vec3};
/// use shadel_engine::shading::world_shading_normal;
/// let tilted = world_shading_normal(Mat3::IDENTITY, Vec3::new(0.0, 2.0, 1.0), Vec3::Y);
/// assert!((tilted - Vec3::new(0.0, 2.0, 1.0).normalize()).length() < 1e-6);
/// assert_eq!(world_shading_normal(Mat3::IDENTITY, -Vec3::Y, Vec3::Y), Vec3::Y);
/// ```
pub fn world_shading_normal(
    normal_to_world: glam::Mat3,
    n: glam::Vec3,
    ng: glam::Vec3,
) -> glam::Vec3 {
    let n = normal_to_world * n;
    let l = n.length();
    if !l.is_finite() || l <= 0.0 {
        return ng;
    }
    let n = n / l;
    if n.dot(ng) > 0.0 {
        n
    } else {
        ng
    }
}

/// The shading normal at Htex chart point (`h`, `uv`) from the corner normals of h's face
/// (`corners[k]` at the origin of halfedge 3·face + k), interpolated as Htex positions are (the
/// centroid's normal the mean of the three), not normalized. Twin of `obj_htex_shading_normal`
/// in `objects.glsl` (before [`world_shading_normal`]).
pub fn htex_shading_normal(corners: [glam::Vec3; 3], h: u32, uv: glam::Vec2) -> glam::Vec3 {
    let k = (h % 3) as usize;
    let (na, nb) = (corners[k], corners[(k + 1) % 3]);
    let nc = (corners[0] + corners[1] + corners[2]) / 3.0;
    nc + uv.x * (na - nc) + uv.y * (nb - nc)
}

/// A unit vector in the hemisphere around `n`, cosine-distributed. Twin of
/// `cosine_hemisphere` in `path.glsl`.
pub fn cosine_hemisphere(n: glam::Vec3, u1: f32, u2: f32) -> glam::Vec3 {
    let r = u1.sqrt();
    let phi = std::f32::consts::TAU * u2;
    let (t, b) = n.any_orthonormal_pair();
    (t * (r * phi.cos()) + b * (r * phi.sin()) + n * (1.0 - u1).max(0.0).sqrt()).normalize_or(n)
}

/// `bounces` value that means no limit: paths end by Russian roulette.
pub const BOUNCES_UNBOUNDED: u32 = u32::MAX;

/// Bounces before Russian roulette starts, in unbounded mode.
pub const RR_START: u32 = 3;

/// Whether the path plays Russian roulette after the bounce at `depth`: unbounded mode only,
/// from [`RR_START`] on (bounded paths stay exact and draw no extra random number).
pub fn plays_roulette(bounces: u32, depth: u32) -> bool {
    bounces == BOUNCES_UNBOUNDED && depth >= RR_START
}

/// Russian roulette: the path survives with probability q = min(max component of the
/// throughput, 0.999), its throughput divided by q — so a path's throughput stays near 1 instead
/// of growing (a cap well below the albedo, such as 0.95 at albedo 0.99, is unbiased but so
/// heavy-tailed that 10⁵ paths still read 7 % low in a furnace). Returns false when the path
/// ends. Twin of `russian_roulette` in `path.glsl`.
pub fn russian_roulette(throughput: &mut glam::Vec3, u: f32) -> bool {
    let q = throughput.max_element().min(0.999);
    if u >= q {
        return false;
    }
    *throughput /= q;
    true
}
