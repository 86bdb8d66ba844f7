//! CPU reference for direct lighting: per pixel, the primary hit at the pixel centre and
//! irradiance by next-event estimation with the same light sampling as the GPU (`LightList`),
//! shadow rays through obvhs. Pixel = Le (front side) + albedo / π · E.

use glam::Vec3;

use super::CpuScene;
use crate::shading::{LightList, Rng};
use shadel_scene::{CameraFrame, Scene};

/// Renders direct lighting with `spp` light samples per pixel on all cores.
pub fn render_direct(
    scene: &Scene,
    cpu: &CpuScene,
    lights: &LightList,
    frame: &CameraFrame,
    spp: u32,
    seed: u32,
) -> Vec<[f32; 4]> {
    let w = frame.width;
    super::parallel_pixels(
        w,
        frame.height,
        [0.0f32; 4],
        |_, _| {},
        |x, y| {
            let dir = frame.ray_dir(x, y, [0.0, 0.0]);
            let hit = cpu.closest_hit(frame.origin, dir);
            if !hit.is_hit() {
                return [0.0; 4];
            }
            let s = cpu.surface(scene, &hit, frame.origin, dir);
            let (n, p, albedo, emission, double_sided) =
                (s.n, s.p, s.albedo, s.emission, s.two_sided);
            let mut e = Vec3::ZERO;
            let mut rng = Rng::new(y * w + x, seed, 0xd1ec7);
            for _ in 0..spp {
                let u = [rng.next_f32(), rng.next_f32(), rng.next_f32()];
                if let Some(s) = lights.nee(p, n, s.ns, u, lights.offsets.object(hit.instance)) {
                    if !cpu.occluded(s.origin, s.dir, s.tmax) {
                        e += s.contribution;
                    }
                }
            }
            e /= spp.max(1) as f32;
            let le = if n.dot(-dir) > 0.0 || double_sided { emission } else { Vec3::ZERO };
            let color = le + albedo / std::f32::consts::PI * e;
            [color.x, color.y, color.z, 1.0]
        },
    )
}

/// relMSE (ARCHITECTURE §9): mean over pixels and channels of (x − r)² / (r² + 0.01).
pub fn rel_mse(x: &[[f32; 4]], r: &[[f32; 4]]) -> f64 {
    let mut sum = 0.0f64;
    for (a, b) in x.iter().zip(r) {
        for c in 0..3 {
            let d = (a[c] - b[c]) as f64;
            sum += d * d / ((b[c] as f64).powi(2) + 0.01);
        }
    }
    sum / (3 * x.len().max(1)) as f64
}

/// Mean squared error over pixels and channels.
pub fn mse(x: &[[f32; 4]], r: &[[f32; 4]]) -> f64 {
    let mut sum = 0.0f64;
    for (a, b) in x.iter().zip(r) {
        for c in 0..3 {
            sum += ((a[c] - b[c]) as f64).powi(2);
        }
    }
    sum / (3 * x.len().max(1)) as f64
}
