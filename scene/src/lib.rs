//! shadel-scene: scenes on the CPU. Cameras, meshes, materials and instances, loaded from TOML
//! scene files (`docs/ARCHITECTURE.md` §7) with meshes from OBJ or glTF files or named
//! generators; plus the two small services every crate above needs for files: content hashes
//! ([`hashing`]) and outputs written atomically ([`atomic_file`]). Nothing here links Vulkan.
//!
//! ```no_run
//! let scene = shadel_scene::Scene::load("scenes/cornell.toml").unwrap();
//! println!("{} instances, {} triangles", scene.instances.len(), scene.triangle_count());
//! ```

pub mod atomic_file;
pub mod envmap;
pub mod exr_file;
pub mod hashing;
pub mod normals;
pub mod union_find;

mod camera;
mod file;
pub mod generate;
mod gltf;
mod obj;

use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};

pub use camera::{Camera, CameraFrame};
pub use envmap::{EnvMap, MAX_ENV_MAP_SIDE};
pub use file::RenderSettings;
pub use gltf::{load_gltf, GltfContent};
pub use obj::{load_obj, ObjContent};

/// Errors from loading a scene or mesh; each names the file and the element.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    // The io error is the source, not part of the message: `{:#}` prints it once.
    #[error("{path}: cannot read")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{path}: {element}: {message}")]
    Invalid { path: PathBuf, element: String, message: String },
}

/// A Lambertian material with emission (ARCHITECTURE §6): factor × texture for both.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    pub base_color: Vec3,
    pub emission: Vec3,
    pub double_sided: bool,
    /// Index into [`Scene::textures`] (sRGB, multiplied with `base_color`).
    pub base_color_texture: Option<u32>,
    /// Index into [`Scene::textures`] (sRGB, multiplied with `emission`).
    pub emission_texture: Option<u32>,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            name: "default".into(),
            base_color: Vec3::splat(0.8),
            emission: Vec3::ZERO,
            double_sided: false,
            base_color_texture: None,
            emission_texture: None,
        }
    }
}

/// An 8-bit RGBA image (sRGB colour), row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    pub name: String,
    pub width: u32,
    pub height: u32,
    pub rgba8: Vec<u8>,
}

/// sRGB-encoded [0, 1] → linear.
#[inline]
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

impl Texture {
    /// Linear RGB at `uv` (wrapping), bilinear between texel centres, each texel decoded from
    /// sRGB first. Mirrors `sample_texture` in `gather.comp`.
    pub fn sample(&self, uv: glam::Vec2) -> Vec3 {
        let (w, h) = (self.width.max(1) as i64, self.height.max(1) as i64);
        let s = glam::Vec2::new(uv.x.fract() * w as f32, uv.y.fract() * h as f32)
            - glam::Vec2::splat(0.5);
        let s = if s.is_finite() { s } else { glam::Vec2::ZERO };
        let base = s.floor();
        let f = s - base;
        let texel = |x: i64, y: i64| {
            let (x, y) = (x.rem_euclid(w), y.rem_euclid(h));
            let k = 4 * (y * w + x) as usize;
            Vec3::new(
                srgb_to_linear(self.rgba8[k] as f32 / 255.0),
                srgb_to_linear(self.rgba8[k + 1] as f32 / 255.0),
                srgb_to_linear(self.rgba8[k + 2] as f32 / 255.0),
            )
        };
        let (x0, y0) = (base.x as i64, base.y as i64);
        let a = texel(x0, y0).lerp(texel(x0 + 1, y0), f.x);
        let b = texel(x0, y0 + 1).lerp(texel(x0 + 1, y0 + 1), f.x);
        a.lerp(b, f.y)
    }
}

impl Texture {
    /// Loads a PNG or JPEG file.
    pub fn load(path: &Path) -> Result<Texture, SceneError> {
        let img = image::open(path)
            .map_err(|e| SceneError::Parse { path: path.into(), message: format!("image: {e}") })?;
        let rgba = img.to_rgba8();
        Ok(Texture {
            name: path.display().to_string(),
            width: rgba.width(),
            height: rgba.height(),
            rgba8: rgba.into_raw(),
        })
    }
}

/// An indexed triangle mesh in object space. `material[t]` indexes [`Scene::materials`].
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub name: String,
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
    pub material: Vec<u32>,
    /// Texture coordinates per vertex (empty when the mesh has none).
    pub uvs: Vec<glam::Vec2>,
    /// Unit shading normals per vertex (empty: shaded with its faces' normals). Loaders keep a
    /// file's normals; [`normals::smooth`] makes them by a smoothing angle.
    pub normals: Vec<Vec3>,
}

/// The largest coordinate magnitude, in object and in world space: cross products and squared
/// lengths of edges up to 2·10⁸ stay finite in f32 (and below it the BVH builders' bounds do).
pub const MAX_COORDINATE: f32 = 1e8;

/// The smallest scale an instance transform may apply along an axis (and 1/`MIN_SCALE` the
/// largest): subnormal sizes make the BVH builders' bounds degenerate.
pub const MIN_SCALE: f32 = 1e-8;

impl Mesh {
    /// Checks that every index is in range and every position finite; `path` names the source.
    pub fn validate(&self, path: &Path) -> Result<(), SceneError> {
        let invalid = |element: String, message: String| SceneError::Invalid {
            path: path.into(),
            element,
            message,
        };
        if self.triangles.is_empty() {
            return Err(invalid(format!("mesh `{}`", self.name), "has no triangles".into()));
        }
        if let Some((i, p)) = self.positions.iter().enumerate().find(|(_, p)| !p.is_finite()) {
            return Err(invalid(
                format!("mesh `{}` vertex {i}", self.name),
                format!("is not finite: {p}"),
            ));
        }
        if let Some((i, p)) =
            self.positions.iter().enumerate().find(|(_, p)| p.abs().max_element() > MAX_COORDINATE)
        {
            return Err(invalid(
                format!("mesh `{}` vertex {i}", self.name),
                format!(
                    "{p} lies beyond ±{MAX_COORDINATE:e}: areas and normals would overflow f32"
                ),
            ));
        }
        let n = self.positions.len() as u32;
        if let Some((t, tri)) =
            self.triangles.iter().enumerate().find(|(_, t)| t.iter().any(|&i| i >= n))
        {
            return Err(invalid(
                format!("mesh `{}` triangle {t}", self.name),
                format!("index {tri:?} out of range (mesh has {n} vertices)"),
            ));
        }
        if self.material.len() != self.triangles.len() {
            return Err(invalid(
                format!("mesh `{}`", self.name),
                "material list does not match triangle count".into(),
            ));
        }
        if !self.uvs.is_empty() && self.uvs.len() != self.positions.len() {
            return Err(invalid(
                format!("mesh `{}`", self.name),
                "texture coordinates do not match vertex count".into(),
            ));
        }
        if let Some((i, _)) = self.uvs.iter().enumerate().find(|(_, t)| !t.is_finite()) {
            return Err(invalid(
                format!("mesh `{}` texture coordinate {i}", self.name),
                "is not finite".into(),
            ));
        }
        if !self.normals.is_empty() && self.normals.len() != self.positions.len() {
            return Err(invalid(
                format!("mesh `{}`", self.name),
                "normals do not match vertex count".into(),
            ));
        }
        // Loaders normalize what they read and repair zero normals (`normals::repair`): what
        // is left here is a mesh built in code.
        if let Some((i, n)) = self
            .normals
            .iter()
            .enumerate()
            .find(|(_, n)| !n.is_finite() || (n.length_squared() - 1.0).abs() > 1e-3)
        {
            return Err(invalid(
                format!("mesh `{}` normal {i}", self.name),
                format!("{n} is not a finite unit vector"),
            ));
        }
        Ok(())
    }

    /// The unit shading normal of triangle `t` at barycentrics (1 − b1 − b2, b1, b2): its
    /// vertices' normals interpolated, in object space. `None` where the mesh has no normals
    /// or they cancel. Twin of `shading_normal` in `objects.glsl`.
    pub fn normal_at(&self, t: usize, b1: f32, b2: f32) -> Option<Vec3> {
        if self.normals.is_empty() {
            return None;
        }
        let [a, b, c] = self.triangles[t].map(|i| self.normals[i as usize]);
        let n = a * (1.0 - b1 - b2) + b * b1 + c * b2;
        let n = n.normalize_or_zero();
        (n != Vec3::ZERO).then_some(n)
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

/// How [`Scene::load_with`] completes what the files leave out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadOptions {
    /// Meshes without normals are smoothed up to this many degrees ([`normals::smooth`]; 0:
    /// flat); a scene file's `smooth_angle` on an object overrides it.
    pub smooth_angle: f32,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions { smooth_angle: normals::DEFAULT_SMOOTH_ANGLE }
    }
}

/// A placed mesh.
#[derive(Clone, Debug)]
pub struct Instance {
    pub mesh: u32,
    pub transform: Mat4,
    /// Htex texels per world unit along a level-0 quad, when the scene file sets one for this
    /// object (`texel_density = …`); else the bake's rule decides.
    pub texel_density: Option<f32>,
}

/// Everything a frame needs: geometry, materials, camera and render settings.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    pub name: String,
    pub meshes: Vec<Mesh>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    pub instances: Vec<Instance>,
    pub camera: Camera,
    pub settings: RenderSettings,
    /// Per-instance motion (empty when the scene is static).
    pub animation: Vec<Animation>,
    /// Keyframes of a moving camera, by increasing frame (empty: `camera` at every frame).
    pub camera_path: Vec<CameraKey>,
    /// Light from every direction no surface blocks (escaping rays and shadow rays to infinity).
    pub sky: Option<Sky>,
    /// Lights that are not emissive triangles: suns and point lights, in world space.
    pub lights: Vec<Light>,
    /// What loading decided on the user's behalf (a default sky, say), for the front end to say.
    pub notes: Vec<String>,
    /// What loading found and left out (a glTF material's metallic or normal maps, say), for the
    /// front end to warn about ([`Scene::warnings`]).
    pub load_warnings: Vec<String>,
}

/// The sky a glTF asset rendered by itself gets when it brings no light.
pub const DEFAULT_SKY_RADIANCE: Vec3 = Vec3::ONE;

/// The sky: a constant radiance, or an environment map. It lights surfaces by next-event
/// estimation (a map by importance; BSDF-sampled rays that leave the scene find it too, weighted
/// by MIS), and camera rays that leave the scene see it.
#[derive(Clone, Debug, PartialEq)]
pub struct Sky {
    /// W/(m²·sr), linear RGB, from every direction; with a map, the map's mean (for reports).
    pub radiance: Vec3,
    /// An equirectangular map of the radiance by direction.
    pub map: Option<std::sync::Arc<EnvMap>>,
    /// Sample the map by cosine around the normal, not by its radiance (the baseline the
    /// harness compares importance sampling with; `[sky] sampling = "cosine"`).
    pub cosine_sampling: bool,
}

impl Sky {
    /// A sky of constant radiance.
    pub fn constant(radiance: Vec3) -> Sky {
        Sky { radiance, map: None, cosine_sampling: false }
    }

    /// A sky from an environment map.
    pub fn from_map(map: EnvMap) -> Sky {
        Sky {
            radiance: map.mean_radiance(),
            map: Some(std::sync::Arc::new(map)),
            cosine_sampling: false,
        }
    }

    /// Radiance arriving from direction `d` (unit, towards the sky).
    pub fn radiance_from(&self, d: Vec3) -> Vec3 {
        match &self.map {
            Some(m) => m.radiance(d),
            None => self.radiance,
        }
    }
}

/// A light that is not a surface of the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Light {
    /// A distant disc of uniform radiance: `irradiance` (W/m², linear RGB) at normal incidence
    /// from the cone of half-angle `angular_diameter_deg / 2` around `direction` (unit, towards
    /// the light), so its shadows are soft.
    Sun { direction: Vec3, irradiance: Vec3, angular_diameter_deg: f32 },
    /// An isotropic point of `intensity` (W/sr, linear RGB) at `position`.
    Point { position: Vec3, intensity: Vec3 },
    /// A point at `position` shining `intensity` along unit `direction`, full within
    /// `inner_angle_deg` of it, nothing beyond `outer_angle_deg`, and in between glTF's falloff
    /// (the square of a linear ramp in the cosine).
    Spot {
        position: Vec3,
        direction: Vec3,
        intensity: Vec3,
        inner_angle_deg: f32,
        outer_angle_deg: f32,
    },
}

impl Light {
    /// The light moved by `m` (an object's placement in a scene): positions as points,
    /// directions as vectors (renormalized); intensities and angles unchanged.
    pub fn transformed(&self, m: Mat4) -> Light {
        let direction = |d: Vec3| m.transform_vector3(d).normalize_or(d);
        match *self {
            Light::Sun { direction: d, irradiance, angular_diameter_deg } => {
                Light::Sun { direction: direction(d), irradiance, angular_diameter_deg }
            }
            Light::Point { position, intensity } => {
                Light::Point { position: m.transform_point3(position), intensity }
            }
            Light::Spot { position, direction: d, intensity, inner_angle_deg, outer_angle_deg } => {
                Light::Spot {
                    position: m.transform_point3(position),
                    direction: direction(d),
                    intensity,
                    inner_angle_deg,
                    outer_angle_deg,
                }
            }
        }
    }
}

/// The sun's angular diameter when a scene does not give one (the sun seen from the earth).
pub const DEFAULT_SUN_DIAMETER_DEG: f32 = 0.53;

impl Scene {
    /// Everything a front end should say when it loads this scene, one line each: the
    /// [`Scene::notes`] as `note: …`, the [`Scene::warnings`] as `warning: …`.
    pub fn notices(&self) -> Vec<String> {
        let notes = self.notes.iter().map(|n| format!("note: {n}"));
        notes.chain(self.warnings().into_iter().map(|w| format!("warning: {w}"))).collect()
    }

    /// What a user should hear before rendering this scene: that nothing lights it.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = self.load_warnings.clone();
        if !self.has_light() {
            w.push(format!(
                "scene `{}` has no light (no emissive material, no [sky], no [[light]]): every image of it will be black",
                self.name
            ));
        }
        w
    }

    /// Whether anything lights the scene: an emissive material, the sky or another light.
    pub fn has_light(&self) -> bool {
        self.sky.as_ref().is_some_and(|s| s.radiance.max_element() > 0.0)
            || self.lights.iter().any(|l| match *l {
                Light::Sun { irradiance, .. } => irradiance.max_element() > 0.0,
                Light::Point { intensity, .. } | Light::Spot { intensity, .. } => {
                    intensity.max_element() > 0.0
                }
            })
            || self.materials.iter().any(|m| m.emission.max_element() > 0.0)
    }
}

/// A keyframe of the camera path: between keys eye, target, up and field of view are
/// interpolated linearly; before the first and after the last the camera holds still.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraKey {
    pub frame: u32,
    pub camera: Camera,
}

impl Scene {
    /// The camera at `frame`: the path's, or the scene's camera when it has no path.
    pub fn camera_at(&self, frame: u32) -> Camera {
        let keys = &self.camera_path;
        let (Some(first), Some(last)) = (keys.first(), keys.last()) else { return self.camera };
        if frame <= first.frame {
            return first.camera;
        }
        if frame >= last.frame {
            return last.camera;
        }
        let k = keys.windows(2).find(|w| frame < w[1].frame).expect("frame lies between two keys");
        let (a, b) = (k[0], k[1]);
        let t = (frame - a.frame) as f32 / (b.frame - a.frame) as f32;
        Camera {
            eye: a.camera.eye.lerp(b.camera.eye, t),
            target: a.camera.target.lerp(b.camera.target, t),
            up: a.camera.up.lerp(b.camera.up, t).normalize_or(a.camera.up),
            fov_y_deg: a.camera.fov_y_deg + t * (b.camera.fov_y_deg - a.camera.fov_y_deg),
        }
    }

    /// Whether anything moves from frame to frame (an animated instance or a camera path).
    pub fn is_dynamic(&self) -> bool {
        !self.animation.is_empty() || !self.camera_path.is_empty()
    }
}

/// Motion of one instance over frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Animation {
    /// Moves instance `instance` on a circle of `radius` around `center` in the plane spanned by
    /// `axis_u` and `axis_v`, one turn every `period` frames (its own transform's translation is
    /// replaced).
    Circle { instance: u32, center: Vec3, radius: f32, axis_u: Vec3, axis_v: Vec3, period: f32 },
    /// Places instance `instance` at `a` for `every` frames, then at `b` for `every`, and so on
    /// (its own translation is replaced): a light that jumps, or, with `b` where it lights
    /// nothing the camera sees, one that switches off and on. The harness's lag counts frames
    /// from each jump.
    Jump { instance: u32, a: Vec3, b: Vec3, every: u32 },
}

impl Animation {
    /// The instance's transform at `frame`, given its rest transform.
    pub fn transform(&self, rest: Mat4, frame: u32) -> Mat4 {
        match *self {
            Animation::Circle { center, radius, axis_u, axis_v, period, .. } => {
                let a = std::f32::consts::TAU * frame as f32 / period.max(1e-6);
                let p = center + radius * (a.cos() * axis_u + a.sin() * axis_v);
                let (s, r, _) = rest.to_scale_rotation_translation();
                Mat4::from_scale_rotation_translation(s, r, p)
            }
            Animation::Jump { a, b, every, .. } => {
                let p = if (frame / every.max(1)).is_multiple_of(2) { a } else { b };
                let (s, r, _) = rest.to_scale_rotation_translation();
                Mat4::from_scale_rotation_translation(s, r, p)
            }
        }
    }

    pub fn instance(&self) -> u32 {
        match *self {
            Animation::Circle { instance, .. } | Animation::Jump { instance, .. } => instance,
        }
    }

    /// Whether the instance jumps (rather than moves a little) between `frame − 1` and `frame`.
    ///
    /// ```
    /// use shadel_scene::Animation;
    /// let j = Animation::Jump { instance: 0, a: glam::Vec3::ZERO, b: glam::Vec3::X, every: 8 };
    /// assert!(j.jumps_at(8) && j.jumps_at(16) && !j.jumps_at(9) && !j.jumps_at(0));
    /// ```
    pub fn jumps_at(&self, frame: u32) -> bool {
        match *self {
            Animation::Circle { .. } => false,
            Animation::Jump { every, .. } => frame > 0 && frame.is_multiple_of(every.max(1)),
        }
    }

    /// How far from the origin the animation may carry the instance's origin, at most.
    fn reach(&self) -> f32 {
        match *self {
            Animation::Circle { center, radius, .. } => center.abs().max_element() + radius.abs(),
            Animation::Jump { a, b, .. } => a.abs().max_element().max(b.abs().max_element()),
        }
    }
}

impl Material {
    /// The one material rule, for every format: base colour finite and ≥ 0 (components above 1
    /// would create energy: clamped to 1 with a warning), emission finite and ≥ 0. `path` names
    /// the file the material came from.
    pub fn validate(&mut self, path: &Path) -> Result<(), SceneError> {
        let invalid = |message: String| SceneError::Invalid {
            path: path.into(),
            element: format!("material `{}`", self.name),
            message,
        };
        if !self.base_color.is_finite() || self.base_color.min_element() < 0.0 {
            return Err(invalid(format!(
                "base colour {:?} must be finite and in [0, 1]",
                self.base_color.to_array()
            )));
        }
        if !self.emission.is_finite() || self.emission.min_element() < 0.0 {
            return Err(invalid(format!(
                "emission {:?} must be finite and ≥ 0",
                self.emission.to_array()
            )));
        }
        if self.base_color.max_element() > 1.0 {
            log::warn!(
                "{}: material `{}`: base colour {:?} reflects more than it receives; clamped to 1",
                path.display(),
                self.name,
                self.base_color.to_array()
            );
            self.base_color = self.base_color.min(Vec3::ONE);
        }
        Ok(())
    }
}

impl Scene {
    /// Loads a TOML scene file (ARCHITECTURE §7), or a mesh file as a scene by itself: glTF
    /// (.gltf, .glb) with its nodes, or OBJ (.obj) with every group an object at the identity
    /// transform (camera framing the bounds). Every material passes [`Material::validate`].
    pub fn load(path: impl AsRef<Path>) -> Result<Scene, SceneError> {
        Self::load_with(path, &LoadOptions::default())
    }

    /// [`Scene::load`] with `options` (the CLI's `--smooth-angle`).
    pub fn load_with(path: impl AsRef<Path>, options: &LoadOptions) -> Result<Scene, SceneError> {
        let path = path.as_ref();
        if !normals::SMOOTH_ANGLES.contains(&options.smooth_angle) {
            return Err(SceneError::Invalid {
                path: path.into(),
                element: "smooth angle".into(),
                message: format!("{} must be within 0..=180 degrees", options.smooth_angle),
            });
        }
        let mut scene = Self::load_unchecked(path, options)?;
        for m in &mut scene.materials {
            m.validate(path)?;
        }
        scene.check_world_extent(path)?;
        Ok(scene)
    }

    /// Every instance's transform scales by [`MIN_SCALE`]..=1/[`MIN_SCALE`], every instance (at
    /// rest and along its animation) and the camera stay within [`MAX_COORDINATE`] in world space.
    pub fn check_world_extent(&self, path: &Path) -> Result<(), SceneError> {
        let too_far = |p: Vec3| !p.is_finite() || p.abs().max_element() > MAX_COORDINATE;
        for (k, a) in self.animation.iter().enumerate() {
            let fine = (a.instance() as usize) < self.instances.len()
                && match *a {
                    Animation::Circle { center, radius, axis_u, axis_v, period, .. } => {
                        !too_far(center)
                            && radius.is_finite()
                            && radius.abs() <= MAX_COORDINATE
                            && axis_u.is_finite()
                            && axis_v.is_finite()
                            && period.is_finite()
                            && period > 0.0
                    }
                    Animation::Jump { a, b, every, .. } => !too_far(a) && !too_far(b) && every > 0,
                };
            if !fine {
                return Err(SceneError::Invalid { path: path.into(), element: format!("animation {k}"), message: format!("{a:?}: needs an existing instance, a finite centre and radius within ±{MAX_COORDINATE:e}, finite axes and a positive period") });
            }
        }
        for (k, inst) in self.instances.iter().enumerate() {
            let mesh = &self.meshes[inst.mesh as usize];
            let scales = [inst.transform.x_axis, inst.transform.y_axis, inst.transform.z_axis]
                .map(|c| c.truncate().length());
            if scales.iter().any(|s| !(MIN_SCALE..=1.0 / MIN_SCALE).contains(s)) {
                return Err(SceneError::Invalid {
                    path: path.into(),
                    element: format!("object {k} (`{}`)", mesh.name),
                    message: format!("transform scales its axes by {scales:?}; each must be within [{MIN_SCALE:e}, {:e}] (f32 geometry below that collapses)", 1.0 / MIN_SCALE),
                });
            }
            let (lo, hi) = mesh
                .positions
                .iter()
                .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), &p| {
                    (lo.min(p), hi.max(p))
                });
            let reach = self
                .animation
                .iter()
                .filter(|a| a.instance() == k as u32)
                .map(Animation::reach)
                .fold(0.0f32, f32::max);
            for c in 0..8u32 {
                let corner = Vec3::new(
                    if c & 1 == 0 { lo.x } else { hi.x },
                    if c & 2 == 0 { lo.y } else { hi.y },
                    if c & 4 == 0 { lo.z } else { hi.z },
                );
                let w = inst.transform.transform_point3(corner);
                if too_far(w) || too_far(w + Vec3::splat(reach)) {
                    return Err(SceneError::Invalid {
                        path: path.into(),
                        element: format!("object {k} (`{}`)", mesh.name),
                        message: format!("reaches {w} in world space, beyond ±{MAX_COORDINATE:e}: scale or move it closer"),
                    });
                }
            }
        }
        let cameras = std::iter::once(("camera".to_string(), self.camera)).chain(
            self.camera_path
                .iter()
                .enumerate()
                .map(|(i, k)| (format!("camera.key[{i}]"), k.camera)),
        );
        for (element, c) in cameras {
            if too_far(c.eye) || too_far(c.target) {
                return Err(SceneError::Invalid {
                    path: path.into(),
                    element,
                    message: format!(
                        "eye {} or target {} beyond ±{MAX_COORDINATE:e}",
                        c.eye, c.target
                    ),
                });
            }
        }
        Ok(())
    }

    fn load_unchecked(path: &Path, options: &LoadOptions) -> Result<Scene, SceneError> {
        let smoothed = |meshes: Vec<Mesh>| -> Vec<Mesh> {
            meshes.iter().map(|m| normals::smooth(m, options.smooth_angle)).collect()
        };
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("gltf") | Some("glb") => {
                let g = load_gltf(path)?;
                if g.instances.is_empty() {
                    return Err(SceneError::Invalid {
                        path: path.into(),
                        element: "scene".into(),
                        message: "has no mesh nodes".into(),
                    });
                }
                let camera = g.camera;
                let mut scene = Scene {
                    name: path
                        .file_stem()
                        .map(|s| s.to_string_lossy().into_owned())
                        .unwrap_or_default(),
                    meshes: smoothed(g.meshes),
                    materials: g.materials,
                    textures: g.textures,
                    instances: g.instances,
                    lights: g.lights,
                    load_warnings: g.warnings,
                    ..Default::default()
                };
                scene.camera = camera.unwrap_or_else(|| scene.framing_camera());
                if !scene.has_light() {
                    // Most glTF assets carry no emitters: engines light them with a sky.
                    scene.sky = Some(Sky::constant(DEFAULT_SKY_RADIANCE));
                    scene.notes.push(format!(
                        "{} has no lights: lit by the default sky (radiance {:?}; give a scene file a [sky] or [[light]] to change it)",
                        path.display(),
                        DEFAULT_SKY_RADIANCE.to_array()
                    ));
                }
                Ok(scene)
            }
            Some("obj") => {
                let (meshes, materials, textures) = load_obj(path)?;
                let meshes = smoothed(meshes);
                let instances = (0..meshes.len() as u32)
                    .map(|mesh| Instance { mesh, transform: Mat4::IDENTITY, texel_density: None })
                    .collect();
                let name =
                    path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
                let mut scene =
                    Scene { name, meshes, materials, textures, instances, ..Default::default() };
                scene.camera = scene.framing_camera();
                Ok(scene)
            }
            _ => file::load_scene(path, options),
        }
    }

    /// A camera on +z looking at the centre of the world-space bounds, framing everything.
    pub fn framing_camera(&self) -> Camera {
        let pts: Vec<Vec3> = self
            .instances
            .iter()
            .flat_map(|i| {
                self.meshes[i.mesh as usize]
                    .positions
                    .iter()
                    .map(move |p| i.transform.transform_point3(*p))
            })
            .collect();
        let (lo, hi) = bounds(&pts);
        let center = (lo + hi) * 0.5;
        let radius = ((hi - lo).length() * 0.5).max(1e-6);
        let fov_y = 40.0f32;
        let dist = radius / (fov_y.to_radians() * 0.5).sin();
        Camera {
            eye: center + Vec3::new(0.0, 0.0, dist),
            target: center,
            up: Vec3::Y,
            fov_y_deg: fov_y,
        }
    }

    /// A scene holding one mesh with an identity transform and a camera that frames it.
    pub fn from_mesh(mesh: Mesh, materials: Vec<Material>) -> Scene {
        let mut scene = Scene {
            name: mesh.name.clone(),
            meshes: vec![mesh],
            materials,
            instances: vec![Instance { mesh: 0, transform: Mat4::IDENTITY, texel_density: None }],
            ..Default::default()
        };
        scene.camera = scene.framing_camera();
        scene
    }

    /// Base colour and emission of triangle `t` of mesh `mesh` at barycentrics (1 − b1 − b2, b1,
    /// b2): the material's factors times its textures at the interpolated texture coordinates.
    pub fn surface(&self, mesh: u32, t: u32, b1: f32, b2: f32) -> (Vec3, Vec3, bool) {
        let m = &self.meshes[mesh as usize];
        let mat = &self.materials[m.material[t as usize] as usize];
        let uv = if m.uvs.is_empty() {
            glam::Vec2::ZERO
        } else {
            let [a, b, c] = m.triangles[t as usize].map(|v| m.uvs[v as usize]);
            a * (1.0 - b1 - b2) + b * b1 + c * b2
        };
        let tex = |i: Option<u32>| {
            i.and_then(|i| self.textures.get(i as usize)).map_or(Vec3::ONE, |t| t.sample(uv))
        };
        (
            mat.base_color * tex(mat.base_color_texture),
            mat.emission * tex(mat.emission_texture),
            mat.double_sided,
        )
    }

    /// The scene with every animated instance moved to `frame`.
    pub fn at_frame(&self, frame: u32) -> Vec<Mat4> {
        let mut t: Vec<Mat4> = self.instances.iter().map(|i| i.transform).collect();
        for a in &self.animation {
            if let Some(x) = t.get_mut(a.instance() as usize) {
                *x = a.transform(self.instances[a.instance() as usize].transform, frame);
            }
        }
        t
    }

    /// Appends meshes with their materials and textures (indices local to the arguments) and
    /// instances `(local mesh, transform)`.
    pub fn add(
        &mut self,
        meshes: Vec<Mesh>,
        materials: Vec<Material>,
        textures: Vec<Texture>,
        instances: Vec<(u32, Mat4)>,
    ) {
        let (mesh_base, material_base, texture_base) =
            (self.meshes.len() as u32, self.materials.len() as u32, self.textures.len() as u32);
        self.textures.extend(textures);
        self.materials.extend(materials.into_iter().map(|mut m| {
            m.base_color_texture = m.base_color_texture.map(|t| t + texture_base);
            m.emission_texture = m.emission_texture.map(|t| t + texture_base);
            m
        }));
        self.meshes.extend(meshes.into_iter().map(|mut m| {
            m.material.iter_mut().for_each(|x| *x += material_base);
            m
        }));
        self.instances.extend(instances.into_iter().map(|(m, transform)| Instance {
            mesh: mesh_base + m,
            transform,
            texel_density: None,
        }));
    }

    /// Triangles over all instances.
    pub fn triangle_count(&self) -> usize {
        self.instances.iter().map(|i| self.meshes[i.mesh as usize].triangles.len()).sum()
    }

    /// Each instance's run of the scene's triangles, in instance order, as (first, count): the
    /// numbering the raster draw and the instances' `draw_offset` share. A hidden instance keeps
    /// its run, so the other ids do not move.
    pub fn triangle_runs(&self) -> impl Iterator<Item = (u64, u64)> + '_ {
        self.instances.iter().scan(0u64, |first, i| {
            let count = self.meshes[i.mesh as usize].triangles.len() as u64;
            let run = (*first, count);
            *first += count;
            Some(run)
        })
    }
}

/// Axis-aligned bounds of a point set (zero box for an empty set).
pub fn bounds(points: &[Vec3]) -> (Vec3, Vec3) {
    if points.is_empty() {
        return (Vec3::ZERO, Vec3::ZERO);
    }
    points.iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| {
        (lo.min(*p), hi.max(*p))
    })
}
