//! The ReSTIR GI reservoir and its arithmetic: the CPU twin of
//! `shaders_glsl/include/reservoir.glsl` (packing into 32 bytes, the target function, the
//! reconnection Jacobian, streaming candidates).

use glam::Vec3;

use crate::shading::luminance;
pub use crate::shading::octahedral::{oct_decode, oct_encode};

/// One texel's reservoir (unpacked).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reservoir {
    /// The reconnection vertex x2 and its normal (on the side the sample arrived from).
    pub position: Vec3,
    pub normal: Vec3,
    /// Radiance leaving x2 towards the receiver.
    pub radiance: Vec3,
    /// Candidates seen (capped).
    pub m: f32,
    /// Unbiased contribution weight.
    pub w: f32,
    pub receiver_normal: Vec3,
}

impl Reservoir {
    pub const EMPTY: Reservoir = Reservoir {
        position: Vec3::ZERO,
        normal: Vec3::Y,
        radiance: Vec3::ZERO,
        m: 0.0,
        w: 0.0,
        receiver_normal: Vec3::Y,
    };
}

fn half2(a: f32, b: f32) -> u32 {
    half::f16::from_f32(a).to_bits() as u32 | (half::f16::from_f32(b).to_bits() as u32) << 16
}

fn unhalf2(u: u32) -> (f32, f32) {
    (half::f16::from_bits(u as u16).to_f32(), half::f16::from_bits((u >> 16) as u16).to_f32())
}

/// Largest finite f16: brighter radiance is clamped rather than stored as infinity.
pub const RADIANCE_MAX: f32 = 65504.0;

/// The 32 bytes (two `uvec4`) a reservoir is stored as.
pub fn pack(r: &Reservoir) -> [u32; 8] {
    let rad = r.radiance.min(Vec3::splat(RADIANCE_MAX));
    [
        r.position.x.to_bits(),
        r.position.y.to_bits(),
        r.position.z.to_bits(),
        oct_encode(r.normal),
        half2(rad.x, rad.y),
        half2(rad.z, r.m),
        r.w.to_bits(),
        oct_encode(r.receiver_normal),
    ]
}

pub fn unpack(p: &[u32; 8]) -> Reservoir {
    let (rx, ry) = unhalf2(p[4]);
    let (rz, m) = unhalf2(p[5]);
    Reservoir {
        position: Vec3::new(f32::from_bits(p[0]), f32::from_bits(p[1]), f32::from_bits(p[2])),
        normal: oct_decode(p[3]),
        radiance: Vec3::new(rx, ry, rz),
        m,
        w: f32::from_bits(p[6]),
        receiver_normal: oct_decode(p[7]),
    }
}

/// Target function at receiver (p, n): luminance of the irradiance integrand, zero when either
/// side faces away (`reservoir_target`).
pub fn target(p: Vec3, n: Vec3, x2: Vec3, n2: Vec3, radiance: Vec3) -> f32 {
    let d = x2 - p;
    let l = d.length();
    if l.is_nan() || l <= 0.0 {
        return 0.0;
    }
    let d = d / l;
    let (cos_r, cos_s) = (n.dot(d), n2.dot(-d));
    if cos_r <= 0.0 || cos_s <= 0.0 {
        return 0.0;
    }
    luminance(radiance) * cos_r
}

/// Solid-angle Jacobian dω_r / dω_q of moving a reconnection from receiver q to receiver r
/// (`reconnection_jacobian`).
pub fn jacobian(q: Vec3, r: Vec3, x2: Vec3, n2: Vec3) -> f32 {
    let (dq, dr) = (q - x2, r - x2);
    let (lq, lr) = (dq.length(), dr.length());
    if lq.is_nan() || lq <= 0.0 || lr.is_nan() || lr <= 0.0 {
        return 0.0;
    }
    let (cq, cr) = (n2.dot(dq / lq).abs(), n2.dot(dr / lr).abs());
    if cq.is_nan() || cq <= 0.0 {
        return 0.0;
    }
    (cr / cq) * (lq * lq) / (lr * lr)
}

/// Streams candidate `c` with resampling weight `weight` (counting `m` candidates) into
/// (`r`, `w_sum`), selecting it when `u · w_sum < weight` (`reservoir_add`); true when it was
/// selected (spatial reuse remembers which candidate's sample it holds).
pub fn add(r: &mut Reservoir, w_sum: &mut f32, c: &Reservoir, weight: f32, m: f32, u: f32) -> bool {
    if weight.is_nan() || weight <= 0.0 || weight.is_infinite() {
        r.m += m;
        return false;
    }
    *w_sum += weight;
    r.m += m;
    if u * *w_sum < weight {
        r.position = c.position;
        r.normal = c.normal;
        r.radiance = c.radiance;
        return true;
    }
    false
}
