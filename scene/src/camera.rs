//! Pinhole camera and the per-pixel primary-ray rule shared by the GPU and its CPU twin.

use glam::Vec3;

/// A pinhole camera: right-handed, looking from `eye` to `target` (ARCHITECTURE §6).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub fov_y_deg: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Camera { eye: Vec3::new(0.0, 0.0, 3.0), target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 40.0 }
    }
}

/// The camera basis for one image size: pixel (x, y) with jitter (jx, jy) ∈ [-0.5, 0.5)² looks
/// along `normalize(forward + sx·right + sy·up)`, sx = 2(x+0.5+jx)/w − 1, sy = 1 − 2(y+0.5+jy)/h.
/// `right` and `up` are pre-scaled by the field of view and aspect. Row 0 is the top.
#[derive(Clone, Copy, Debug)]
pub struct CameraFrame {
    pub origin: Vec3,
    pub forward: Vec3,
    pub right: Vec3,
    pub up: Vec3,
    pub width: u32,
    pub height: u32,
}

impl Camera {
    /// The basis for a `width`×`height` image.
    pub fn frame(&self, width: u32, height: u32) -> CameraFrame {
        let forward = (self.target - self.eye).normalize_or(Vec3::NEG_Z);
        let right = forward.cross(self.up).normalize_or(Vec3::X);
        let up = right.cross(forward);
        let t = (self.fov_y_deg.to_radians() * 0.5).tan();
        let aspect = width as f32 / height.max(1) as f32;
        CameraFrame {
            origin: self.eye,
            forward,
            right: right * (t * aspect),
            up: up * t,
            width,
            height,
        }
    }
}

impl CameraFrame {
    /// Direction (unit) of the primary ray through pixel (x, y) with sub-pixel `jitter`.
    /// Mirrors `primary_ray_dir` in `shaders_glsl/include/camera.glsl`.
    pub fn ray_dir(&self, x: u32, y: u32, jitter: [f32; 2]) -> Vec3 {
        let sx = 2.0 * (x as f32 + 0.5 + jitter[0]) / self.width as f32 - 1.0;
        let sy = 1.0 - 2.0 * (y as f32 + 0.5 + jitter[1]) / self.height as f32;
        (self.forward + sx * self.right + sy * self.up).normalize()
    }
}
