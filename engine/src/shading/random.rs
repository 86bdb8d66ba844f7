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
/// towards the side `n` points to does not hit the surface it starts on (Wächter & Binder, Ray
/// Tracing Gems ch. 6). Near the origin, where ULPs vanish, the offset is absolute: 1/65536 of
/// `scale` within `scale`/32 of it, `scale` being the scene's [`offset_scale`].
pub fn offset_ray(p: Vec3, n: Vec3, scale: f32) -> Vec3 {
    const ORIGIN: f32 = 1.0 / 32.0;
    const FLOAT_SCALE: f32 = 1.0 / 65536.0;
    const INT_SCALE: f32 = 256.0;
    let of = (n * INT_SCALE).as_ivec3();
    let f = |p: f32, n: f32, o: i32| {
        if p.abs() < ORIGIN * scale {
            p + FLOAT_SCALE * scale * n
        } else {
            f32::from_bits((p.to_bits() as i32 + if p < 0.0 { -o } else { o }) as u32)
        }
    };
    Vec3::new(f(p.x, n.x, of.x), f(p.y, n.y, of.y), f(p.z, n.z, of.z))
}

/// The scale of [`offset_ray`]'s absolute offsets for `scene`: the diagonal of its world-space
/// bounds at frame 0 (camera included), at least 10⁻²⁰. The published constants assume a scene of
/// unit size: near the origin a hit point's error follows the size of the triangles and the
/// distance of the ray's origin, not |p|. Scaled with the scene, the Cornell box renders alike
/// from 10⁻⁴ to 10⁵ (`tests/stiff_cases.rs`; with the constants fixed, −3 % at 10⁵ and +3 % at
/// 10⁻⁴). The price: in a scene that spans far more than its objects (a unit object at the origin
/// beside one 10⁴ away) the near-origin offsets grow with the span.
pub fn offset_scale(scene: &shadel_scene::Scene) -> f32 {
    let (mut lo, mut hi) = (scene.camera.eye, scene.camera.eye);
    for (inst, t) in scene.instances.iter().zip(scene.at_frame(0)) {
        for p in &scene.meshes[inst.mesh as usize].positions {
            let w = t.transform_point3(*p);
            lo = lo.min(w);
            hi = hi.max(w);
        }
    }
    let d = (hi - lo).length();
    if d.is_finite() {
        d.max(1e-20)
    } else {
        1.0
    }
}
