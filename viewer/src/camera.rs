//! The viewer's camera: the scene's own camera or camera path as presets, and orbit and fly
//! controls that start from wherever the camera was.

use glam::{Vec2, Vec3};
use shadel_engine::scene::{Camera, Scene};

/// Where the camera comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CameraMode {
    /// The scene's camera at frame 0 (its `[camera]` table).
    Scene,
    /// The scene's camera path, at the frame the scene shows.
    Path,
    /// Around a target: drag rotates, scroll zooms.
    Orbit,
    /// From an eye point: drag looks, W/A/S/D/Q/E move, scroll changes speed.
    Fly,
}

impl CameraMode {
    pub const ALL: [CameraMode; 4] =
        [CameraMode::Scene, CameraMode::Path, CameraMode::Orbit, CameraMode::Fly];

    pub fn name(self) -> &'static str {
        match self {
            CameraMode::Scene => "scene",
            CameraMode::Path => "path",
            CameraMode::Orbit => "orbit",
            CameraMode::Fly => "fly",
        }
    }
}

/// The camera controls. Yaw and pitch are in radians; yaw 0 looks along −Z.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraRig {
    pub mode: CameraMode,
    pub target: Vec3,
    pub distance: f32,
    pub eye: Vec3,
    pub yaw: f32,
    pub pitch: f32,
    pub fov_y_deg: f32,
    /// Fly speed in scene units per second.
    pub speed: f32,
}

const PITCH_LIMIT: f32 = 1.55;

fn direction(yaw: f32, pitch: f32) -> Vec3 {
    Vec3::new(yaw.sin() * pitch.cos(), pitch.sin(), -yaw.cos() * pitch.cos())
}

impl CameraRig {
    /// Starts from the scene's camera; the path preset when the scene has a camera path.
    pub fn new(scene: &Scene) -> Self {
        let mut rig = CameraRig {
            mode: CameraMode::Scene,
            target: Vec3::ZERO,
            distance: 1.0,
            eye: Vec3::ZERO,
            yaw: 0.0,
            pitch: 0.0,
            fov_y_deg: 40.0,
            speed: 1.0,
        };
        rig.take(&scene.camera_at(0));
        rig.mode = if scene.camera_path.is_empty() { CameraMode::Scene } else { CameraMode::Path };
        rig
    }

    /// Makes orbit and fly start from `camera`.
    pub fn take(&mut self, camera: &Camera) {
        let d = camera.target - camera.eye;
        self.distance = d.length().max(1e-4);
        let f = d / self.distance;
        self.yaw = f.x.atan2(-f.z);
        self.pitch = f.y.clamp(-1.0, 1.0).asin().clamp(-PITCH_LIMIT, PITCH_LIMIT);
        self.target = camera.target;
        self.eye = camera.eye;
        self.fov_y_deg = camera.fov_y_deg;
        self.speed = self.distance.max(1e-3);
    }

    /// The camera for the scene frame the renderer shows.
    pub fn camera(&self, scene: &Scene, scene_frame: u32) -> Camera {
        match self.mode {
            CameraMode::Scene => scene.camera_at(0),
            CameraMode::Path => scene.camera_at(scene_frame),
            CameraMode::Orbit => {
                let eye = self.target - self.distance * direction(self.yaw, self.pitch);
                Camera { eye, target: self.target, up: Vec3::Y, fov_y_deg: self.fov_y_deg }
            }
            CameraMode::Fly => Camera {
                eye: self.eye,
                target: self.eye + direction(self.yaw, self.pitch),
                up: Vec3::Y,
                fov_y_deg: self.fov_y_deg,
            },
        }
    }

    /// Switches to `mode`, starting orbit and fly from the camera shown now.
    pub fn set_mode(&mut self, mode: CameraMode, scene: &Scene, scene_frame: u32) {
        if mode != self.mode {
            let shown = self.camera(scene, scene_frame);
            self.take(&shown);
            self.mode = mode;
        }
    }

    /// A drag of `delta` (fractions of the render region): orbit turns around the target, fly
    /// looks around; a preset becomes an orbit first.
    pub fn drag(&mut self, delta: Vec2, scene: &Scene, scene_frame: u32) {
        if matches!(self.mode, CameraMode::Scene | CameraMode::Path) {
            self.set_mode(CameraMode::Orbit, scene, scene_frame);
        }
        let (dyaw, dpitch) =
            (delta.x * std::f32::consts::PI, -delta.y * std::f32::consts::FRAC_PI_2);
        match self.mode {
            CameraMode::Orbit => {
                self.yaw += dyaw;
                self.pitch = (self.pitch - dpitch).clamp(-PITCH_LIMIT, PITCH_LIMIT);
            }
            _ => {
                self.yaw += dyaw;
                self.pitch = (self.pitch + dpitch).clamp(-PITCH_LIMIT, PITCH_LIMIT);
            }
        }
    }

    /// Scroll: orbit zooms (each notch ±10 %), fly changes speed.
    pub fn scroll(&mut self, notches: f32, scene: &Scene, scene_frame: u32) {
        if matches!(self.mode, CameraMode::Scene | CameraMode::Path) {
            self.set_mode(CameraMode::Orbit, scene, scene_frame);
        }
        let f = 0.9f32.powf(notches);
        match self.mode {
            CameraMode::Orbit => self.distance = (self.distance * f).max(1e-4),
            _ => self.speed = (self.speed / f).max(1e-4),
        }
    }

    /// Fly movement for `seconds` along (right, up, forward) in {−1, 0, 1}; a preset or orbit
    /// becomes a fly camera first.
    pub fn fly(&mut self, axes: Vec3, seconds: f32, scene: &Scene, scene_frame: u32) {
        if axes == Vec3::ZERO {
            return;
        }
        self.set_mode(CameraMode::Fly, scene, scene_frame);
        let forward = direction(self.yaw, self.pitch);
        let right = forward.cross(Vec3::Y).normalize_or(Vec3::X);
        self.eye += (axes.x * right + axes.y * Vec3::Y + axes.z * forward) * self.speed * seconds;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> Scene {
        Scene {
            camera: Camera {
                eye: Vec3::new(1.0, 2.0, 5.0),
                target: Vec3::new(0.0, 1.0, 0.0),
                up: Vec3::Y,
                fov_y_deg: 45.0,
            },
            ..Default::default()
        }
    }

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-4 * (1.0 + b.length())
    }

    #[test]
    fn orbit_and_fly_start_from_the_shown_camera() {
        let s = scene();
        let mut rig = CameraRig::new(&s);
        assert_eq!(rig.mode, CameraMode::Scene);
        let cam = rig.camera(&s, 0);
        for mode in [CameraMode::Orbit, CameraMode::Fly] {
            let mut r = rig.clone();
            r.set_mode(mode, &s, 0);
            let c = r.camera(&s, 0);
            assert!(close(c.eye, cam.eye), "{mode:?}: eye {:?} vs {:?}", c.eye, cam.eye);
            let (d0, d1) = ((cam.target - cam.eye).normalize(), (c.target - c.eye).normalize());
            assert!(close(d0, d1), "{mode:?}: direction {d1:?} vs {d0:?}");
        }
        rig.set_mode(CameraMode::Orbit, &s, 0);
        rig.drag(Vec2::new(0.25, 0.1), &s, 0);
        let c = rig.camera(&s, 0);
        assert!(close(c.target, cam.target));
        assert!(
            ((c.eye - c.target).length() - (cam.eye - cam.target).length()).abs() < 1e-4,
            "orbiting keeps the distance"
        );
        assert!(!close(c.eye, cam.eye), "the drag moved the eye");
    }

    #[test]
    fn zoom_and_fly_move_the_eye_and_pitch_stays_bounded() {
        let s = scene();
        let mut rig = CameraRig::new(&s);
        let d0 = rig.distance;
        rig.scroll(2.0, &s, 0);
        assert_eq!(rig.mode, CameraMode::Orbit);
        assert!((rig.distance - d0 * 0.81).abs() < 1e-4);
        for _ in 0..100 {
            rig.drag(Vec2::new(0.0, 1.0), &s, 0);
        }
        assert!(rig.pitch.abs() <= PITCH_LIMIT && rig.camera(&s, 0).eye.is_finite());
        let before = rig.camera(&s, 0);
        rig.fly(Vec3::Z, 0.5, &s, 0);
        assert_eq!(rig.mode, CameraMode::Fly);
        let after = rig.camera(&s, 0);
        let moved = after.eye - before.eye;
        assert!(
            moved.length() > 0.0
                && moved.normalize().dot((before.target - before.eye).normalize()) > 0.999,
            "forward moves along the view"
        );
    }
}
