//! glTF 2.0 through the `gltf` crate: meshes and primitives (triangles), the node hierarchy and
//! its transforms, base-colour and emissive factors and textures (with
//! `KHR_materials_emissive_strength`), doubleSided, and the first camera. Embedded (data URI,
//! GLB) and external buffers and images.

use std::path::Path;

use glam::{Mat4, Vec2, Vec3, Vec4Swizzles};

use super::{Camera, Instance, Light, Material, Mesh, SceneError, Texture};

/// What a glTF file contributes to a scene.
pub struct GltfContent {
    pub meshes: Vec<Mesh>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    /// Instances index `meshes`; materials and textures are indexed locally.
    pub instances: Vec<Instance>,
    pub camera: Option<Camera>,
    /// `KHR_lights_punctual` lights in world space (directional → sun, point, spot).
    pub lights: Vec<Light>,
    /// What of the file's materials shading leaves out, once per material (light transport is
    /// diffuse: metallic, roughness, normal and occlusion maps, alpha modes), naming the file.
    pub warnings: Vec<String>,
}

/// Checks that every external buffer and image the file names exists, naming the missing one.
fn check_external_files(path: &Path, doc: &gltf::Document) -> Result<(), SceneError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let missing = |element: String, uri: &str| SceneError::Invalid {
        path: path.into(),
        element,
        message: format!("refers to `{uri}`, which does not exist next to the file"),
    };
    for b in doc.buffers() {
        if let gltf::buffer::Source::Uri(uri) = b.source() {
            if !uri.starts_with("data:") && !dir.join(uri).exists() {
                return Err(missing(format!("buffer {}", b.index()), uri));
            }
        }
    }
    for i in doc.images() {
        if let gltf::image::Source::Uri { uri, .. } = i.source() {
            if !uri.starts_with("data:") && !dir.join(uri).exists() {
                return Err(missing(format!("image {}", i.index()), uri));
            }
        }
    }
    Ok(())
}

fn to_texture(name: String, data: &gltf::image::Data) -> Option<Texture> {
    use gltf::image::Format;
    let px = &data.pixels;
    let n = (data.width * data.height) as usize;
    let rgba: Vec<u8> = match data.format {
        Format::R8G8B8A8 => px.clone(),
        Format::R8G8B8 => px.chunks_exact(3).flat_map(|c| [c[0], c[1], c[2], 255]).collect(),
        Format::R8G8 => px.chunks_exact(2).flat_map(|c| [c[0], c[1], 0, 255]).collect(),
        Format::R8 => px.iter().flat_map(|&c| [c, c, c, 255]).collect(),
        _ => return None,
    };
    (rgba.len() == 4 * n).then_some(Texture {
        name,
        width: data.width,
        height: data.height,
        rgba8: rgba,
    })
}

/// Every mesh primitive's attribute and index accessors exist (gltf-json's validation indexes
/// the POSITION accessor before checking it, and panics on a bad index).
fn check_accessor_indices(path: &Path, bytes: &[u8]) -> Result<(), SceneError> {
    let Ok(g) = gltf::Gltf::from_slice_without_validation(bytes) else { return Ok(()) }; // the validating parse reports it
    let root = g.document.into_json();
    let n = root.accessors.len();
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (k, prim) in mesh.primitives.iter().enumerate() {
            let used = prim.attributes.values().chain(prim.indices.iter());
            if let Some(i) = used.map(|i| i.value()).find(|&i| i >= n) {
                return Err(SceneError::Invalid {
                    path: path.into(),
                    element: format!("mesh {m} primitive {k}"),
                    message: format!("uses accessor {i}, but the file has {n}"),
                });
            }
        }
    }
    Ok(())
}

/// Checks that an accessor's elements lie inside its buffer view and the view inside its buffer
/// (the reader silently yields nothing otherwise).
fn check_accessor(
    what: &str,
    a: &gltf::Accessor,
    buffers: &[gltf::buffer::Data],
) -> Result<(), String> {
    use gltf::accessor::{DataType as T, Dimensions as D};
    // The reader assumes the types the specification allows (and panics on others).
    let ok = match what {
        "POSITION" | "NORMAL" => a.dimensions() == D::Vec3 && a.data_type() == T::F32,
        "indices" => {
            a.dimensions() == D::Scalar && matches!(a.data_type(), T::U8 | T::U16 | T::U32)
        }
        _ => a.dimensions() == D::Vec2 && matches!(a.data_type(), T::F32 | T::U8 | T::U16),
    };
    if !ok {
        return Err(format!(
            "accessor {} is {:?} of {:?}, which glTF does not allow here",
            a.index(),
            a.dimensions(),
            a.data_type()
        ));
    }
    if a.count() == 0 {
        return Err(format!("accessor {} has no elements", a.index()));
    }
    let Some(view) = a.view() else { return Ok(()) }; // sparse-only: no bytes to bound
    let elem = a.size() as u64;
    let stride = view.stride().map_or(elem, |s| s as u64);
    if stride < elem {
        return Err(format!(
            "buffer view {} has stride {stride}, less than accessor {}'s {elem}-byte elements",
            view.index(),
            a.index()
        ));
    }
    let count = a.count() as u64;
    let end = a.offset() as u64 + (count - 1) * stride + elem;
    if end > view.length() as u64 {
        return Err(format!("accessor {} ({count} elements of {elem} bytes) reads {end} bytes of buffer view {} which has {}", a.index(), view.index(), view.length()));
    }
    let buffer = view.buffer();
    let have = buffers.get(buffer.index()).map_or(0, |d| d.0.len() as u64);
    let view_end = view.offset() as u64 + view.length() as u64;
    if view_end > have {
        return Err(format!(
            "buffer view {} ends at byte {view_end} of buffer {} which has {have}",
            view.index(),
            buffer.index()
        ));
    }
    Ok(())
}

/// Loads a glTF (.gltf or .glb) file.
pub fn load_gltf(path: &Path) -> Result<GltfContent, SceneError> {
    if !path.exists() {
        return Err(SceneError::Io {
            path: path.into(),
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
        });
    }
    // Read once; parsed without validation for the checks the library would panic on, then with.
    let bytes =
        std::fs::read(path).map_err(|source| SceneError::Io { path: path.into(), source })?;
    check_accessor_indices(path, &bytes)?;
    let parse =
        |e: gltf::Error| SceneError::Parse { path: path.into(), message: format!("glTF: {e}") };
    let gltf::Gltf { document: doc, blob } = gltf::Gltf::from_slice(&bytes).map_err(parse)?;
    check_external_files(path, &doc)?;
    let base = Some(path.parent().unwrap_or(Path::new(".")));
    let buffers = gltf::import_buffers(&doc, base, blob).map_err(parse)?;
    let images = gltf::import_images(&doc, base, &buffers).map_err(parse)?;

    let textures: Vec<Texture> = images
        .iter()
        .enumerate()
        .map(|(i, d)| {
            to_texture(format!("image {i}"), d).ok_or_else(|| SceneError::Invalid {
                path: path.into(),
                element: format!("image {i}"),
                message: format!(
                    "pixel format {:?} is not supported (8-bit R, RG, RGB, RGBA)",
                    d.format
                ),
            })
        })
        .collect::<Result<_, _>>()?;
    let texture_of =
        |info: Option<gltf::texture::Info>| info.map(|i| i.texture().source().index() as u32);
    let mut materials: Vec<Material> = doc
        .materials()
        .map(|m| {
            let pbr = m.pbr_metallic_roughness();
            let strength = m.emissive_strength().unwrap_or(1.0);
            Material {
                name: m.name().unwrap_or("material").to_string(),
                base_color: Vec3::from_slice(&pbr.base_color_factor()[..3]),
                emission: Vec3::from(m.emissive_factor()) * strength,
                double_sided: m.double_sided(),
                base_color_texture: texture_of(pbr.base_color_texture()),
                emission_texture: texture_of(m.emissive_texture()),
            }
        })
        .collect();
    let default_material = materials.len() as u32;
    materials.push(Material::default());

    // One scene Mesh per (glTF mesh, primitive).
    let mut meshes = Vec::new();
    let mut primitive_meshes: Vec<Vec<u32>> = Vec::new();
    for mesh in doc.meshes() {
        let mut ids = Vec::new();
        for prim in mesh.primitives() {
            let element = format!("mesh {} primitive {}", mesh.index(), prim.index());
            if prim.mode() != gltf::mesh::Mode::Triangles {
                log::warn!(
                    "{}: {element}: mode {:?} skipped (triangles only)",
                    path.display(),
                    prim.mode()
                );
                continue;
            }
            let Some(position_accessor) = prim.get(&gltf::Semantic::Positions) else {
                return Err(SceneError::Invalid {
                    path: path.into(),
                    element,
                    message: "has no POSITION attribute".into(),
                });
            };
            let used = [
                Some(("POSITION", position_accessor)),
                prim.indices().map(|a| ("indices", a)),
                prim.get(&gltf::Semantic::TexCoords(0)).map(|a| ("TEXCOORD_0", a)),
                prim.get(&gltf::Semantic::Normals).map(|a| ("NORMAL", a)),
            ];
            for (what, accessor) in used.into_iter().flatten() {
                check_accessor(what, &accessor, &buffers).map_err(|m| SceneError::Invalid {
                    path: path.into(),
                    element: format!("{element} {what}"),
                    message: m,
                })?;
            }
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let Some(positions) = reader.read_positions() else {
                return Err(SceneError::Invalid {
                    path: path.into(),
                    element,
                    message: "POSITION could not be read".into(),
                });
            };
            let positions: Vec<Vec3> = positions.map(Vec3::from).collect();
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..positions.len() as u32).collect(),
            };
            if !indices.len().is_multiple_of(3) {
                return Err(SceneError::Invalid {
                    path: path.into(),
                    element,
                    message: format!("{} indices is not a multiple of 3", indices.len()),
                });
            }
            let uvs: Vec<Vec2> = reader
                .read_tex_coords(0)
                .map(|t| t.into_f32().map(Vec2::from).collect())
                .unwrap_or_default();
            let normals: Vec<Vec3> =
                reader.read_normals().map(|n| n.map(Vec3::from).collect()).unwrap_or_default();
            let triangles: Vec<[u32; 3]> =
                indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
            let material = prim.material().index().map(|i| i as u32).unwrap_or(default_material);
            let mut m = Mesh {
                name: mesh
                    .name()
                    .map(str::to_string)
                    .unwrap_or_else(|| format!("mesh {}", mesh.index())),
                material: vec![material; triangles.len()],
                uvs: if uvs.len() == positions.len() { uvs } else { Vec::new() },
                normals: if normals.len() == positions.len() { normals } else { Vec::new() },
                positions,
                triangles,
            };
            crate::normals::repair_with_warning(&mut m, path, &element, "NORMAL values");
            m.validate(path).map_err(|e| match e {
                SceneError::Invalid { path, message, element: inner } => {
                    SceneError::Invalid { path, element: format!("{element}: {inner}"), message }
                }
                other => other,
            })?;
            ids.push(meshes.len() as u32);
            meshes.push(m);
        }
        primitive_meshes.push(ids);
    }

    // Walk the default scene's node hierarchy.
    let mut instances = Vec::new();
    let mut camera = None;
    let mut lights = Vec::new();
    let roots: Vec<gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(s) => s.nodes().collect(),
        None => doc.nodes().collect(),
    };
    let mut stack: Vec<(gltf::Node, Mat4)> =
        roots.into_iter().map(|n| (n, Mat4::IDENTITY)).collect();
    // glTF nodes form trees: a node reached twice is a cycle (or a shared child), which would
    // otherwise be walked forever.
    let mut seen = vec![false; doc.nodes().count()];
    while let Some((node, parent)) = stack.pop() {
        if std::mem::replace(&mut seen[node.index()], true) {
            return Err(SceneError::Invalid {
                path: path.into(),
                element: format!("node {}", node.index()),
                message: "is reached twice: the node hierarchy has a cycle or a node with two parents (glTF nodes form trees)".into(),
            });
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if !world.is_finite() {
            return Err(SceneError::Invalid {
                path: path.into(),
                element: format!("node {}", node.index()),
                message: "transform is not finite".into(),
            });
        }
        if let Some(m) = node.mesh() {
            for &mesh in &primitive_meshes[m.index()] {
                instances.push(Instance { mesh, transform: world, texel_density: None });
            }
        }
        if let (None, Some(cam)) = (&camera, node.camera()) {
            if let gltf::camera::Projection::Perspective(p) = cam.projection() {
                if !(p.yfov() > 0.0 && p.yfov() < std::f32::consts::PI) {
                    return Err(SceneError::Invalid {
                        path: path.into(),
                        element: format!("camera {}", cam.index()),
                        message: format!("yfov {} must be in (0, π) radians", p.yfov()),
                    });
                }
                let eye = world.w_axis.xyz();
                let forward = -world.z_axis.xyz().normalize_or(Vec3::Z);
                camera = Some(Camera {
                    eye,
                    target: eye + forward,
                    up: world.y_axis.xyz().normalize_or(Vec3::Y),
                    fov_y_deg: p.yfov().to_degrees(),
                });
            }
        }
        if let Some(light) = node.light() {
            let element = format!("KHR_lights_punctual light {}", light.index());
            let colour = Vec3::from(light.color()) * light.intensity();
            if !(colour.is_finite() && colour.min_element() >= 0.0) {
                return Err(SceneError::Invalid {
                    path: path.into(),
                    element,
                    message: format!(
                        "color {:?} × intensity {} must be finite and non-negative",
                        light.color(),
                        light.intensity()
                    ),
                });
            }
            // A light shines down its node's −z; glTF's units (lux, candela) are taken as
            // shadel's radiometric ones one for one.
            match light.kind() {
                gltf::khr_lights_punctual::Kind::Directional => lights.push(Light::Sun {
                    direction: world.z_axis.xyz().normalize_or(Vec3::Y),
                    irradiance: colour,
                    angular_diameter_deg: super::DEFAULT_SUN_DIAMETER_DEG,
                }),
                gltf::khr_lights_punctual::Kind::Point => {
                    lights.push(Light::Point { position: world.w_axis.xyz(), intensity: colour })
                }
                gltf::khr_lights_punctual::Kind::Spot { inner_cone_angle, outer_cone_angle } => {
                    let (inner, outer) =
                        (inner_cone_angle.to_degrees(), outer_cone_angle.to_degrees());
                    if !(inner >= 0.0 && inner < outer && outer <= 90.0) {
                        return Err(SceneError::Invalid {
                            path: path.into(),
                            element,
                            message: format!("cone angles {inner_cone_angle} and {outer_cone_angle} need 0 <= inner < outer <= π/2"),
                        });
                    }
                    lights.push(Light::Spot {
                        position: world.w_axis.xyz(),
                        direction: -world.z_axis.xyz().normalize_or(Vec3::NEG_Z),
                        intensity: colour,
                        inner_angle_deg: inner,
                        outer_angle_deg: outer,
                    })
                }
            }
        }
        for child in node.children() {
            stack.push((child, world));
        }
    }
    let warnings = doc
        .materials()
        .filter_map(|m| {
            let ignored = ignored_material_features(&m);
            (!ignored.is_empty()).then(|| {
                format!(
                    "{}: material `{}`: {} ignored (shaded as diffuse base colour and emission)",
                    path.display(),
                    m.name().unwrap_or("material"),
                    ignored.join(", ")
                )
            })
        })
        .collect();
    Ok(GltfContent { meshes, materials, textures, instances, camera, lights, warnings })
}

/// The parts of a glTF material the diffuse model does not use, by their glTF names.
fn ignored_material_features(m: &gltf::Material) -> Vec<String> {
    let pbr = m.pbr_metallic_roughness();
    let mut out = Vec::new();
    if pbr.metallic_factor() > 0.0 {
        out.push(format!("metallicFactor {}", pbr.metallic_factor()));
    }
    if pbr.metallic_roughness_texture().is_some() {
        out.push("metallicRoughnessTexture".into());
    }
    if m.normal_texture().is_some() {
        out.push("normalTexture".into());
    }
    if m.occlusion_texture().is_some() {
        out.push("occlusionTexture".into());
    }
    match m.alpha_mode() {
        gltf::material::AlphaMode::Opaque => {}
        mode => out.push(format!("alphaMode {mode:?} (drawn opaque)")),
    }
    out
}
