//! CPU reference for direct lighting: per pixel, the primary hit at the pixel centre and
//! irradiance by next-event estimation with the same light sampling as the GPU (`LightList`),
//! shadow rays through obvhs. Pixel = Le (front side) + albedo / π · E.

use glam::Vec3;

use super::CpuScene;
use crate::scene::{CameraFrame, Scene};
use crate::shading::{LightList, Rng};

/// Renders direct lighting with `spp` light samples per pixel on all cores.
pub fn render_direct(scene: &Scene, cpu: &CpuScene, lights: &LightList, frame: &CameraFrame, spp: u32, seed: u32) -> Vec<[f32; 4]> {
    let (w, h) = (frame.width, frame.height);
    let transforms = scene.at_frame(0);
    let mut out = vec![[0.0f32; 4]; (w * h) as usize];
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let rows_per = (h as usize).div_ceil(threads).max(1);
    std::thread::scope(|s| {
        for (chunk_idx, chunk) in out.chunks_mut(rows_per * w as usize).enumerate() {
            let transforms = &transforms;
            s.spawn(move || {
                for (k, px) in chunk.iter_mut().enumerate() {
                    let idx = chunk_idx * rows_per * w as usize + k;
                    let (x, y) = ((idx % w as usize) as u32, (idx / w as usize) as u32);
                    let dir = frame.ray_dir(x, y, [0.0, 0.0]);
                    let hit = cpu.closest_hit(frame.origin, dir);
                    if !hit.is_hit() {
                        continue;
                    }
                    let inst = &scene.instances[hit.instance as usize];
                    let mesh = &scene.meshes[inst.mesh as usize];
                    let t = transforms[hit.instance as usize];
                    let tri = mesh.triangles[hit.triangle as usize];
                    let [a, b, c] = tri.map(|v| t.transform_point3(mesh.positions[v as usize]));
                    let n = (b - a).cross(c - a).normalize_or_zero();
                    let p = a * (1.0 - hit.b1 - hit.b2) + b * hit.b1 + c * hit.b2;
                    let (albedo, emission, double_sided) = scene.surface(inst.mesh, hit.triangle, hit.b1, hit.b2);
                    let mut e = Vec3::ZERO;
                    let mut rng = Rng::new(idx as u32, seed, 0xd1ec7);
                    for _ in 0..spp {
                        let u = [rng.next_f32(), rng.next_f32(), rng.next_f32()];
                        if let Some((contribution, origin, w, tmax)) = lights.nee(p, n, u) {
                            if !cpu.occluded(origin, w, tmax) {
                                e += contribution;
                            }
                        }
                    }
                    e /= spp.max(1) as f32;
                    let front = n.dot(-dir) > 0.0;
                    let le = if front || double_sided { emission } else { Vec3::ZERO };
                    let color = le + albedo / std::f32::consts::PI * e;
                    *px = [color.x, color.y, color.z, 1.0];
                }
            });
        }
    });
    out
}

/// relMSE (DESIGN §9): mean over pixels and channels of (x − r)² / (r² + 0.01).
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
