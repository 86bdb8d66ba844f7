//! The ground truth of which pixels are disoccluded: a covered pixel whose surface point, moved
//! to where its instance was in the previous frame, lay off that frame's screen or was hidden
//! from its camera — a ray through last frame's scene, so no depth or normal heuristics. The
//! benchmark harness scores every method in this region; the viewer shows it for the
//! object-space methods.

use glam::Vec3;
use shadel_scene::{CameraFrame, Scene};

use super::CpuScene;
use crate::visibility::VisHit;

/// The world-space point of a hit at the instances' `transforms`.
fn hit_point(scene: &Scene, transforms: &[glam::Mat4], hit: &VisHit) -> Vec3 {
    let inst = &scene.instances[hit.instance as usize];
    let mesh = &scene.meshes[inst.mesh as usize];
    let [a, b, c] = mesh.triangles[hit.triangle as usize].map(|k| mesh.positions[k as usize]);
    transforms[hit.instance as usize].transform_point3(a + hit.b1 * (b - a) + hit.b2 * (c - a))
}

/// Whether world point `p` projects into `cam`'s image (in front of the camera).
fn on_screen(cam: &CameraFrame, p: Vec3) -> bool {
    let d = p - cam.origin;
    let a = d.dot(cam.forward);
    if a.is_nan() || a <= 0.0 {
        return false;
    }
    let sx = d.dot(cam.right) / (cam.right.length_squared() * a);
    let sy = d.dot(cam.up) / (cam.up.length_squared() * a);
    sx.abs() <= 1.0 && sy.abs() <= 1.0
}

/// Disoccluded pixels of `frame` (> 0) of a `w`×`h` render, from the frame's primary hits
/// (`hits`, row by row: the GPU's visibility buffer, or the harness's `masks::primary_hits`): a covered pixel is
/// disoccluded when its surface point, moved to where its instance was in the previous frame,
/// was off that frame's screen or hidden from its camera. Frame 0 has no previous frame: every
/// covered pixel is disoccluded.
pub fn disocclusion(
    scene: &Scene,
    frame: u32,
    (w, h): (u32, u32),
    hits: &[VisHit],
    previous: &CpuScene,
) -> Vec<bool> {
    if frame == 0 {
        return hits.iter().map(|v| v.is_hit()).collect();
    }
    disocclusion_since(
        scene,
        &scene.at_frame(frame - 1),
        &scene.camera_at(frame - 1).frame(w, h),
        hits,
        previous,
    )
}

/// [`disocclusion`] against any earlier view: the instances at `previous_transforms` (as in
/// `previous`, the CPU scene built at them) seen by `previous_camera` (for an interactive
/// camera that follows no path).
pub fn disocclusion_since(
    scene: &Scene,
    previous_transforms: &[glam::Mat4],
    previous_camera: &CameraFrame,
    hits: &[VisHit],
    previous: &CpuScene,
) -> Vec<bool> {
    let cam = previous_camera;
    hits.iter()
        .map(|v| {
            if !v.is_hit() {
                return false;
            }
            let p = hit_point(scene, previous_transforms, v);
            if !on_screen(cam, p) {
                return true;
            }
            let d = p - cam.origin;
            let dist = d.length();
            // The surface itself lies at `dist`: anything before it (with a relative margin for
            // the intersection's rounding) hid it.
            previous.occluded(cam.origin, d / dist, dist * (1.0 - 1e-4))
        })
        .collect()
}
