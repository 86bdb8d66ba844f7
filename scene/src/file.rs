//! The TOML scene format (ARCHITECTURE §7).
//!
//! ```toml
//! [camera]
//! eye = [0.0, 1.0, 3.9]
//! target = [0.0, 1.0, 0.0]
//! up = [0.0, 1.0, 0.0]
//! fov_y = 39.3
//!
//! [[camera.key]]                              # optional camera path: linear between keys
//! frame = 16
//! eye = [0.5, 1.0, 3.9]
//! target = [0.0, 1.0, 0.0]
//!
//! [render]
//! size = [256, 256]
//! frames = 16
//! bounces = 2
//!
//! [[object]]
//! mesh = "cornell/CornellBox-Original.obj"   # relative to the scene file
//!
//! [[object]]
//! generator = { kind = "blob", resolution = 224 }
//! translate = [0.0, 1.0, 0.0]
//! rotate_y = 30.0                             # degrees (also rotate_x, rotate_z: x, then y, then z)
//! animation = { circle = { center = [0.0, 1.0, 0.0], radius = 0.5, period = 32 } }  # in the xy plane
//! # or: animation = { jump = { a = [0.0, 2.0, 0.0], b = [0.0, 9.0, 0.0], every = 12 } }
//! scale = 0.5
//! base_color = [0.8, 0.8, 0.8]                # a generator's; on a mesh it replaces its materials'
//! emission = [0.0, 0.0, 0.0]                  # colours and textures (likewise)
//! texel_density = 256.0                       # Htex texels per world unit (default: per object)
//! smooth_angle = 60.0                         # degrees: meshes without normals smoothed (0: flat)
//!
//! [sky]                                       # optional: constant radiance from every direction
//! radiance = [1.0, 1.0, 1.0]                  # or: map = "sky.hdr" (equirect .hdr/.exr, +y up),
//!                                             #     rotate_y = 90.0 (degrees), scale = 1.0
//!
//! [[light]]                                   # optional: a sun (directional, soft shadows) …
//! kind = "sun"
//! direction = [0.3, 1.0, 0.2]                 # towards the light
//! irradiance = [3.0, 3.0, 3.0]                # W/m² at normal incidence
//! angular_diameter = 0.53                     # degrees (default 0.53)
//!
//! [[light]]                                   # … or a point light
//! kind = "point"
//! position = [0.0, 2.0, 0.0]
//! intensity = [5.0, 5.0, 5.0]                 # W/sr
//!
//! [[light]]                                   # … or a spot light
//! kind = "spot"
//! position = [0.0, 2.0, 0.0]
//! direction = [0.0, -1.0, 0.0]                # where it shines
//! intensity = [5.0, 5.0, 5.0]                 # W/sr on its axis
//! inner_angle = 20.0                          # degrees from the axis: full (default 0)
//! outer_angle = 30.0                          # degrees: nothing beyond (default 45)
//! ```

use std::path::Path;

use glam::{Mat4, Quat, Vec3};
use serde::Deserialize;

use super::{generate, obj, Animation, Camera, Material, Scene, SceneError};

/// Image size, frame count and bounces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    pub frames: u32,
    pub bounces: u32,
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings { width: 256, height: 256, frames: 16, bounces: 2 }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    camera: CameraFile,
    #[serde(default)]
    render: RenderFile,
    #[serde(default)]
    object: Vec<ObjectFile>,
    sky: Option<SkyFile>,
    #[serde(default)]
    light: Vec<LightFile>,
}

/// `[sky] radiance = [r, g, b]`, or `map = "sky.hdr"` with optional `rotate_y` (degrees) and
/// `scale`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SkyFile {
    radiance: Option<[f32; 3]>,
    map: Option<String>,
    #[serde(default)]
    rotate_y: f32,
    #[serde(default = "one")]
    scale: f32,
    /// `"map"` (by radiance, the default) or `"cosine"` (the baseline).
    sampling: Option<String>,
}

/// `[[light]] kind = "sun", direction = [..], irradiance = [..], angular_diameter = 0.53` or
/// `kind = "point", position = [..], intensity = [..]`.
#[derive(Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
enum LightFile {
    Sun {
        direction: [f32; 3],
        irradiance: [f32; 3],
        angular_diameter: Option<f32>,
    },
    Point {
        position: [f32; 3],
        intensity: [f32; 3],
    },
    Spot {
        position: [f32; 3],
        direction: [f32; 3],
        intensity: [f32; 3],
        inner_angle: Option<f32>,
        outer_angle: Option<f32>,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraFile {
    eye: [f32; 3],
    target: [f32; 3],
    #[serde(default = "default_up")]
    up: [f32; 3],
    fov_y: f32,
    /// Keyframes of a camera path (`[[camera.key]]`).
    #[serde(default)]
    key: Vec<CameraKeyFile>,
}

/// `[[camera.key]] frame = 8, eye = [..], target = [..]` (`up` and `fov_y` default to the
/// camera's).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraKeyFile {
    frame: u32,
    eye: [f32; 3],
    target: [f32; 3],
    up: Option<[f32; 3]>,
    fov_y: Option<f32>,
}

fn default_up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RenderFile {
    size: Option<[u32; 2]>,
    frames: Option<u32>,
    bounces: Option<u32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectFile {
    mesh: Option<String>,
    generator: Option<generate::Generator>,
    #[serde(default)]
    translate: [f32; 3],
    /// Degrees about x, then y, then z.
    #[serde(default)]
    rotate_x: f32,
    #[serde(default)]
    rotate_y: f32,
    #[serde(default)]
    rotate_z: f32,
    #[serde(default = "one")]
    scale: f32,
    base_color: Option<[f32; 3]>,
    emission: Option<[f32; 3]>,
    animation: Option<AnimationFile>,
    /// Htex texels per world unit along a level-0 quad for this object (default: the bake's
    /// per-object rule).
    texel_density: Option<f32>,
    /// Degrees up to which this object's meshes without normals are smoothed (0: flat; default:
    /// the loader's, [`crate::normals::DEFAULT_SMOOTH_ANGLE`]).
    smooth_angle: Option<f32>,
}

#[derive(Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
enum AnimationFile {
    /// `animation = { circle = { center = [x, y, z], radius = r, period = frames } }` — a circle in
    /// the xy plane (optionally `axis_u`, `axis_v`).
    Circle {
        center: [f32; 3],
        radius: f32,
        period: f32,
        axis_u: Option<[f32; 3]>,
        axis_v: Option<[f32; 3]>,
    },
    /// `animation = { jump = { a = [x, y, z], b = [x, y, z], every = frames } }` — at `a` for
    /// `every` frames, then at `b`, and so on.
    Jump { a: [f32; 3], b: [f32; 3], every: u32 },
}

fn one() -> f32 {
    1.0
}

pub(super) fn load_scene(path: &Path, options: &super::LoadOptions) -> Result<Scene, SceneError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| SceneError::Io { path: path.into(), source })?;
    let file: SceneFile = toml::from_str(&text)
        .map_err(|e| SceneError::Parse { path: path.into(), message: e.to_string() })?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let invalid = |element: String, message: String| SceneError::Invalid {
        path: path.into(),
        element,
        message,
    };

    let c = &file.camera;
    if !(c.fov_y > 0.0 && c.fov_y < 180.0) {
        return Err(invalid(
            "camera.fov_y".into(),
            format!("{} is not in (0, 180) degrees", c.fov_y),
        ));
    }
    let camera =
        Camera { eye: c.eye.into(), target: c.target.into(), up: c.up.into(), fov_y_deg: c.fov_y };
    if [camera.eye, camera.target, camera.up].iter().any(|v| !v.is_finite())
        || camera.eye == camera.target
    {
        return Err(invalid(
            "camera".into(),
            "eye, target and up must be finite, with eye != target".into(),
        ));
    }
    let mut camera_path = Vec::with_capacity(c.key.len());
    for (i, k) in c.key.iter().enumerate() {
        let cam = Camera {
            eye: k.eye.into(),
            target: k.target.into(),
            up: k.up.unwrap_or(c.up).into(),
            fov_y_deg: k.fov_y.unwrap_or(c.fov_y),
        };
        let element = format!("camera.key[{i}]");
        if [cam.eye, cam.target, cam.up].iter().any(|v| !v.is_finite())
            || cam.eye == cam.target
            || !(cam.fov_y_deg > 0.0 && cam.fov_y_deg < 180.0)
        {
            return Err(invalid(
                element,
                "eye, target and up must be finite, with eye != target, and fov_y in (0, 180)"
                    .into(),
            ));
        }
        if camera_path.last().is_some_and(|p: &super::CameraKey| p.frame >= k.frame) {
            return Err(invalid(
                element,
                format!("frame {} does not follow the previous key's", k.frame),
            ));
        }
        camera_path.push(super::CameraKey { frame: k.frame, camera: cam });
    }
    let d = RenderSettings::default();
    let [width, height] = file.render.size.unwrap_or([d.width, d.height]);
    if width == 0 || height == 0 || width > 16384 || height > 16384 {
        return Err(invalid(
            "render.size".into(),
            format!("{width}x{height} is not within 1..=16384"),
        ));
    }
    let settings = RenderSettings {
        width,
        height,
        frames: file.render.frames.unwrap_or(d.frames).max(1),
        bounces: file.render.bounces.unwrap_or(d.bounces),
    };

    let mut scene = Scene {
        name: path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
        camera,
        camera_path,
        settings,
        ..Default::default()
    };
    let colour = |element: String, c: [f32; 3]| {
        let v = Vec3::from(c);
        if v.is_finite() && v.min_element() >= 0.0 {
            Ok(v)
        } else {
            Err(invalid(element, format!("{c:?} must be finite and non-negative")))
        }
    };
    if let Some(sky) = &file.sky {
        scene.sky = Some(match (&sky.radiance, &sky.map) {
            (Some(r), None) => super::Sky::constant(colour("sky.radiance".into(), *r)?),
            (None, Some(m)) => {
                if !(sky.rotate_y.is_finite() && sky.scale.is_finite() && sky.scale >= 0.0) {
                    return Err(invalid(
                        "sky.scale".into(),
                        format!(
                            "rotate_y {} and scale {} must be finite, the scale non-negative",
                            sky.rotate_y, sky.scale
                        ),
                    ));
                }
                let mut s = super::Sky::from_map(super::EnvMap::load(
                    &dir.join(m),
                    sky.rotate_y,
                    sky.scale,
                )?);
                s.cosine_sampling = match sky.sampling.as_deref() {
                    None | Some("map") => false,
                    Some("cosine") => true,
                    Some(other) => {
                        return Err(invalid(
                            "sky.sampling".into(),
                            format!("{other:?}: expected \"map\" or \"cosine\""),
                        ))
                    }
                };
                s
            }
            _ => {
                return Err(invalid(
                    "sky".into(),
                    "needs exactly one of `radiance` or `map`".into(),
                ))
            }
        });
    }
    for (i, l) in file.light.iter().enumerate() {
        let element = format!("light[{i}]");
        let unit = |direction: [f32; 3]| {
            let d = Vec3::from(direction);
            let length = d.length();
            if length.is_finite() && length > 0.0 {
                Ok(d / length)
            } else {
                Err(invalid(
                    format!("{element}.direction"),
                    format!("{direction:?} is not a direction (finite, not zero)"),
                ))
            }
        };
        let position = |p: [f32; 3]| {
            if Vec3::from(p).is_finite() {
                Ok(Vec3::from(p))
            } else {
                Err(invalid(format!("{element}.position"), format!("{p:?} is not finite")))
            }
        };
        scene.lights.push(match *l {
            LightFile::Sun { direction, irradiance, angular_diameter } => {
                let d = unit(direction)?;
                let diameter = angular_diameter.unwrap_or(super::DEFAULT_SUN_DIAMETER_DEG);
                if !(diameter > 0.0 && diameter < 90.0) {
                    return Err(invalid(
                        format!("{element}.angular_diameter"),
                        format!("{diameter} is not in (0, 90) degrees"),
                    ));
                }
                super::Light::Sun {
                    direction: d,
                    irradiance: colour(format!("{element}.irradiance"), irradiance)?,
                    angular_diameter_deg: diameter,
                }
            }
            LightFile::Point { position: p, intensity } => super::Light::Point {
                position: position(p)?,
                intensity: colour(format!("{element}.intensity"), intensity)?,
            },
            LightFile::Spot { position: p, direction, intensity, inner_angle, outer_angle } => {
                let (inner, outer) = (inner_angle.unwrap_or(0.0), outer_angle.unwrap_or(45.0));
                if !(inner >= 0.0 && inner < outer && outer <= 90.0) {
                    return Err(invalid(
                        format!("{element}.inner_angle"),
                        format!("{inner}° and outer_angle {outer}° need 0 <= inner < outer <= 90"),
                    ));
                }
                super::Light::Spot {
                    position: position(p)?,
                    direction: unit(direction)?,
                    intensity: colour(format!("{element}.intensity"), intensity)?,
                    inner_angle_deg: inner,
                    outer_angle_deg: outer,
                }
            }
        });
    }
    if file.object.is_empty() {
        return Err(invalid("object".into(), "the scene has no [[object]]".into()));
    }
    for (i, o) in file.object.iter().enumerate() {
        let element = format!("object[{i}]");
        let transform = Mat4::from_scale_rotation_translation(
            Vec3::splat(o.scale),
            Quat::from_rotation_z(o.rotate_z.to_radians())
                * Quat::from_rotation_y(o.rotate_y.to_radians())
                * Quat::from_rotation_x(o.rotate_x.to_radians()),
            o.translate.into(),
        );
        if !transform.is_finite() || o.scale == 0.0 {
            return Err(invalid(element, "transform is not finite or has zero scale".into()));
        }
        let (first_instance, first_material, first_mesh) =
            (scene.instances.len(), scene.materials.len(), scene.meshes.len());
        let override_material = || Material {
            name: format!("{element} material"),
            base_color: o.base_color.map(Vec3::from).unwrap_or(Vec3::splat(0.8)),
            emission: o.emission.map(Vec3::from).unwrap_or(Vec3::ZERO),
            ..Default::default()
        };
        match (&o.mesh, &o.generator) {
            (Some(m), None) => {
                let mesh_path = dir.join(m);
                let ext =
                    mesh_path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
                if matches!(ext.as_deref(), Some("gltf") | Some("glb")) {
                    let g = super::gltf::load_gltf(&mesh_path)?;
                    scene.lights.extend(g.lights.iter().map(|l| l.transformed(transform)));
                    scene.load_warnings.extend(g.warnings);
                    scene.add(
                        g.meshes,
                        g.materials,
                        g.textures,
                        g.instances.iter().map(|i| (i.mesh, transform * i.transform)).collect(),
                    );
                } else {
                    let (meshes, materials, textures) = obj::load_obj(&mesh_path)?;
                    let placed = (0..meshes.len() as u32).map(|k| (k, transform)).collect();
                    scene.add(meshes, materials, textures, placed);
                }
            }
            (None, Some(g)) => {
                let objects =
                    g.generate().map_err(|m| invalid(format!("{element}.generator"), m))?;
                for obj in objects {
                    let material = obj.material.unwrap_or_else(override_material);
                    scene.add(
                        vec![obj.mesh],
                        vec![material],
                        Vec::new(),
                        vec![(0, transform * obj.transform)],
                    );
                }
            }
            _ => return Err(invalid(element, "needs exactly one of `mesh` or `generator`".into())),
        }
        let angle = o.smooth_angle.unwrap_or(options.smooth_angle);
        if !crate::normals::SMOOTH_ANGLES.contains(&angle) {
            return Err(invalid(
                format!("{element}.smooth_angle"),
                format!("{angle} must be within 0..=180 degrees"),
            ));
        }
        for m in &mut scene.meshes[first_mesh..] {
            *m = crate::normals::smooth(m, angle);
        }
        // On a mesh, `base_color` and `emission` override what its own materials say (factor and
        // texture), for this object only.
        if o.mesh.is_some() {
            for m in &mut scene.materials[first_material..] {
                if let Some(c) = o.base_color {
                    (m.base_color, m.base_color_texture) = (c.into(), None);
                }
                if let Some(e) = o.emission {
                    (m.emission, m.emission_texture) = (e.into(), None);
                }
            }
        }
        if let Some(d) = o.texel_density {
            if !(d.is_finite() && d > 0.0) {
                return Err(invalid(
                    format!("{element}.texel_density"),
                    format!("{d} must be a positive number"),
                ));
            }
            for inst in &mut scene.instances[first_instance..] {
                inst.texel_density = Some(d);
            }
        }
        if let Some(file) = &o.animation {
            // The object's animation, checked once; each of its instances gets a copy.
            let animation = match *file {
                AnimationFile::Circle { center, radius, period, axis_u, axis_v } => {
                    if !(period > 0.0 && radius.is_finite()) {
                        return Err(invalid(
                            format!("{element}.animation"),
                            "needs a positive period and a finite radius".into(),
                        ));
                    }
                    Animation::Circle {
                        instance: 0,
                        center: center.into(),
                        radius,
                        axis_u: axis_u.map(Vec3::from).unwrap_or(Vec3::X),
                        axis_v: axis_v.map(Vec3::from).unwrap_or(Vec3::Y),
                        period,
                    }
                }
                AnimationFile::Jump { a, b, every } => {
                    if every == 0 {
                        return Err(invalid(
                            format!("{element}.animation.jump.every"),
                            "must be at least 1 frame".into(),
                        ));
                    }
                    Animation::Jump { instance: 0, a: a.into(), b: b.into(), every }
                }
            };
            for instance in first_instance..scene.instances.len() {
                let mut a = animation;
                match &mut a {
                    Animation::Circle { instance: i, .. } | Animation::Jump { instance: i, .. } => {
                        *i = instance as u32
                    }
                }
                scene.animation.push(a);
            }
        }
    }
    Ok(scene)
}
