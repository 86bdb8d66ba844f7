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

/// The scales of [`offset_ray`]'s absolute offsets for a scene, fixed for a renderer's life (the
/// scene at frame 0). The published constants assume a scene of unit size: near the origin a
/// hit point's error follows the size of the triangles and the distance of the ray's origin,
/// not |p|. Scaled with the geometry, the Cornell box renders alike from 10⁻⁴ to 10⁵
/// (`tests/stiff_cases.rs`; with the constants fixed, −3 % at 10⁵ and +3 % at 10⁻⁴).
///
/// Each object's rays take its own scale: the diagonal of its world-space bounds with the camera
/// (the points on it are computed from its vertices, and the primary hits from the eye). One
/// scale for the whole scene let a 2 km ground plane 1 km below a room move every shadow ray in
/// the room 4 cm off its surface, which lit contact shadows and brightened the room
/// (`scenes/far-plane.toml`, `tests/stiff_cases.rs`).
#[derive(Clone, Debug, PartialEq)]
pub struct RayOffsets {
    /// The whole scene's diagonal (camera included): what "far outside the scene" means (a sky
    /// sample's distance, the radius lights deliver their power onto).
    pub scene: f32,
    /// Per instance, the scale of the rays that leave its surface.
    pub objects: Vec<f32>,
}

/// The published unit scale, for every object.
impl Default for RayOffsets {
    fn default() -> Self {
        RayOffsets { scene: 1.0, objects: Vec::new() }
    }
}

impl RayOffsets {
    /// ```
    /// use shadel_engine::shading::RayOffsets;
    /// let scene = shadel_engine::scene::Scene::default();
    /// let o = RayOffsets::of(&scene);
    /// assert!(o.scene > 0.0 && o.objects.iter().all(|&s| s > 0.0 && s <= o.scene));
    /// ```
    pub fn of(scene: &shadel_scene::Scene) -> Self {
        let eye = scene.camera.eye;
        let diagonal = |(lo, hi): (Vec3, Vec3)| {
            let d = (hi - lo).length();
            if d.is_finite() {
                d.max(1e-20)
            } else {
                1.0
            }
        };
        let mut all = (eye, eye);
        let objects = scene
            .instances
            .iter()
            .zip(scene.at_frame(0))
            .map(|(inst, t)| {
                let mut b = (eye, eye);
                for p in &scene.meshes[inst.mesh as usize].positions {
                    let w = t.transform_point3(*p);
                    b = (b.0.min(w), b.1.max(w));
                }
                all = (all.0.min(b.0), all.1.max(b.1));
                diagonal(b)
            })
            .collect();
        RayOffsets { scene: diagonal(all), objects }
    }

    /// The scale of the rays that leave instance `instance` (the scene's for an unknown one).
    pub fn object(&self, instance: u32) -> f32 {
        self.objects.get(instance as usize).copied().unwrap_or(self.scene)
    }
}
