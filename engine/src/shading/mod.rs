//! Light transport shared by the GPU kernels and their CPU twins (ARCHITECTURE §6): emissive-triangle
//! light lists sampled by power, next-event estimation, random numbers, robust ray offsets.
//! `shaders_glsl/include/sampling.glsl` mirrors every function here.

mod lights;
mod random;

pub use lights::{
    cone_direction, luminance, mis_power, GpuLight, LightKind, LightList, LightSample, NeeSample,
    NO_LIGHT, SHADOW_TO_INFINITY,
};
pub use random::{offset_ray, offset_scale, pcg_hash, Rng};

/// +1, or −1 for a mirroring transform: the factor that turns the cross product of world-space
/// triangle edges into the front-face normal (ARCHITECTURE §6).
pub fn winding(t: &glam::Mat4) -> f32 {
    if t.determinant() < 0.0 {
        -1.0
    } else {
        1.0
    }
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
