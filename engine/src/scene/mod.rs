//! Scenes: cameras, meshes, materials and instances, loaded from TOML scene files (DESIGN §7)
//! with meshes from OBJ files or named generators.
//!
//! ```no_run
//! let scene = shadel_engine::scene::Scene::load("scenes/cornell.toml").unwrap();
//! println!("{} instances, {} triangles", scene.instances.len(), scene.triangle_count());
//! ```

mod camera;
mod file;
pub mod generate;
mod obj;

use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};

pub use camera::{Camera, CameraFrame};
pub use file::RenderSettings;
pub use obj::load_obj;

/// Errors from loading a scene or mesh; each names the file and the element.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{path}: cannot read: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{path}: {element}: {message}")]
    Invalid { path: PathBuf, element: String, message: String },
}

/// A Lambertian material with emission (DESIGN §6).
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    pub base_color: Vec3,
    pub emission: Vec3,
    pub double_sided: bool,
}

impl Default for Material {
    fn default() -> Self {
        Material { name: "default".into(), base_color: Vec3::splat(0.8), emission: Vec3::ZERO, double_sided: false }
    }
}

/// An indexed triangle mesh in object space. `material[t]` indexes [`Scene::materials`].
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub name: String,
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
    pub material: Vec<u32>,
}

impl Mesh {
    /// Checks that every index is in range and every position finite; `path` names the source.
    pub fn validate(&self, path: &Path) -> Result<(), SceneError> {
        let invalid = |element: String, message: String| SceneError::Invalid { path: path.into(), element, message };
        if self.triangles.is_empty() {
            return Err(invalid(format!("mesh `{}`", self.name), "has no triangles".into()));
        }
        if let Some((i, p)) = self.positions.iter().enumerate().find(|(_, p)| !p.is_finite()) {
            return Err(invalid(format!("mesh `{}` vertex {i}", self.name), format!("is not finite: {p}")));
        }
        let n = self.positions.len() as u32;
        if let Some((t, tri)) = self.triangles.iter().enumerate().find(|(_, t)| t.iter().any(|&i| i >= n)) {
            return Err(invalid(
                format!("mesh `{}` triangle {t}", self.name),
                format!("index {tri:?} out of range (mesh has {n} vertices)"),
            ));
        }
        if self.material.len() != self.triangles.len() {
            return Err(invalid(format!("mesh `{}`", self.name), "material list does not match triangle count".into()));
        }
        Ok(())
    }

    /// The geometric (counter-clockwise) unit normal of triangle `t`, or zero when degenerate.
    pub fn face_normal(&self, t: usize) -> Vec3 {
        let [a, b, c] = self.triangles[t].map(|i| self.positions[i as usize]);
        (b - a).cross(c - a).normalize_or_zero()
    }

    /// Centroid of triangle `t`.
    pub fn centroid(&self, t: usize) -> Vec3 {
        let [a, b, c] = self.triangles[t].map(|i| self.positions[i as usize]);
        (a + b + c) / 3.0
    }
}

/// A placed mesh.
#[derive(Clone, Debug)]
pub struct Instance {
    pub mesh: u32,
    pub transform: Mat4,
}

/// Everything a frame needs: geometry, materials, camera and render settings.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    pub name: String,
    pub meshes: Vec<Mesh>,
    pub materials: Vec<Material>,
    pub instances: Vec<Instance>,
    pub camera: Camera,
    pub settings: RenderSettings,
}

impl Scene {
    /// Loads a TOML scene file (DESIGN §7).
    pub fn load(path: impl AsRef<Path>) -> Result<Scene, SceneError> {
        file::load_scene(path.as_ref())
    }

    /// A scene holding one mesh with an identity transform and a camera that frames it.
    pub fn from_mesh(mesh: Mesh, materials: Vec<Material>) -> Scene {
        let (lo, hi) = bounds(&mesh.positions);
        let center = (lo + hi) * 0.5;
        let radius = ((hi - lo).length() * 0.5).max(1e-6);
        let fov_y = 40.0f32;
        let dist = radius / (fov_y.to_radians() * 0.5).sin();
        Scene {
            name: mesh.name.clone(),
            meshes: vec![mesh],
            materials,
            instances: vec![Instance { mesh: 0, transform: Mat4::IDENTITY }],
            camera: Camera { eye: center + Vec3::new(0.0, 0.0, dist), target: center, up: Vec3::Y, fov_y_deg: fov_y },
            settings: RenderSettings::default(),
        }
    }

    /// Triangles over all instances.
    pub fn triangle_count(&self) -> usize {
        self.instances.iter().map(|i| self.meshes[i.mesh as usize].triangles.len()).sum()
    }
}

/// Axis-aligned bounds of a point set (zero box for an empty set).
pub fn bounds(points: &[Vec3]) -> (Vec3, Vec3) {
    if points.is_empty() {
        return (Vec3::ZERO, Vec3::ZERO);
    }
    points.iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| (lo.min(*p), hi.max(*p)))
}
