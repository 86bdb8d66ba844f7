//! Random numbers (PCG hash, as in `sampling.glsl`) and the integer-ULP ray-origin offset of
//! Wächter & Binder (Ray Tracing Gems, ch. 6).

use glam::Vec3;

/// PCG-style hash of a 32-bit value.
#[inline]
pub fn pcg_hash(v: u32) -> u32 {
    let state = v.wrapping_mul(747796405).wrapping_add(2891336453);
    let word = ((state >> ((state >> 28) + 4)) ^ state).wrapping_mul(277803737);
    (word >> 22) ^ word
}

/// A small counter-based generator: seeded from (texel or pixel, frame, purpose).
#[derive(Clone, Copy, Debug)]
pub struct Rng(pub u32);

impl Rng {
    pub fn new(a: u32, b: u32, c: u32) -> Self {
        Rng(pcg_hash(a ^ pcg_hash(b ^ pcg_hash(c))))
    }
    /// Uniform in [0, 1).
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        self.0 = pcg_hash(self.0);
        (self.0 >> 8) as f32 * (1.0 / 16777216.0)
    }
}

/// Moves `p` off the surface along `n` by a few ULPs (relative to |p|) so that a ray leaving
/// towards the side `n` points to does not hit the surface it starts on, at any scale.
pub fn offset_ray(p: Vec3, n: Vec3) -> Vec3 {
    const ORIGIN: f32 = 1.0 / 32.0;
    const FLOAT_SCALE: f32 = 1.0 / 65536.0;
    const INT_SCALE: f32 = 256.0;
    let of = (n * INT_SCALE).as_ivec3();
    let f = |p: f32, n: f32, o: i32| {
        if p.abs() < ORIGIN {
            p + FLOAT_SCALE * n
        } else {
            f32::from_bits((p.to_bits() as i32 + if p < 0.0 { -o } else { o }) as u32)
        }
    };
    Vec3::new(f(p.x, n.x, of.x), f(p.y, n.y, of.y), f(p.z, n.z, of.z))
}
