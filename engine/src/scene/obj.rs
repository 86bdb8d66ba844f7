//! Wavefront OBJ + MTL loading through tobj: one [`Mesh`] per OBJ object or group, with Kd and Ke
//! materials. Polygons are fan-triangulated by tobj; line and point elements are skipped with a
//! warning, faces with fewer than 3 corners and out-of-range indices are errors naming the line.

use std::path::Path;

use glam::Vec3;

use super::{Material, Mesh, SceneError, Texture};

/// Meshes (one per OBJ object or group), the materials they index and the textures those use.
pub type ObjContent = (Vec<Mesh>, Vec<Material>, Vec<Texture>);

/// Loads an OBJ file into meshes (one per object/group), the materials they index and the
/// textures those use.
pub fn load_obj(path: &Path) -> Result<ObjContent, SceneError> {
    if !path.exists() {
        return Err(SceneError::Io {
            path: path.into(),
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
        });
    }
    let bytes = std::fs::read(path).map_err(|source| SceneError::Io { path: path.into(), source })?;
    // A stray non-UTF-8 byte (a Latin-1 comment, a name) must not fail the whole file.
    let text = String::from_utf8_lossy(&bytes);
    if let Some((line, what)) = find_obj_problem(&text) {
        return Err(SceneError::Parse { path: path.into(), message: format!("line {line}: {what}") });
    }
    // Line and point elements are not surfaces: tobj would turn `l a b c` into a triangle.
    let (text, skipped) = surfaces_only(&text);
    if skipped > 0 {
        log::warn!("{}: {skipped} line or point elements (`l`, `p`) ignored: only faces are shaded", path.display());
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    let options = tobj::LoadOptions { triangulate: true, single_index: true, ..Default::default() };
    let (models, materials) = tobj::load_obj_buf(&mut text.as_bytes(), &options, |mtl| tobj::load_mtl(dir.join(mtl)))
        .map_err(|e| SceneError::Parse { path: path.into(), message: format!("OBJ: {e}") })?;
    let mut textures: Vec<Texture> = Vec::new();
    let mut out_materials: Vec<Material> = match materials {
        Ok(ms) => ms
            .iter()
            .map(|m| -> Result<Material, SceneError> { Ok(Material {
                name: m.name.clone(),
                base_color: m.diffuse.map(Vec3::from).unwrap_or(Vec3::splat(0.8)),
                emission: match m.emissive {
                    Some(e) if e.iter().all(|c| c.is_finite()) => Vec3::from(e),
                    Some(e) => {
                        return Err(SceneError::Invalid {
                            path: path.into(),
                            element: format!("material `{}` Ke", m.name),
                            message: format!("{e:?} is not finite"),
                        })
                    }
                    None => Vec3::ZERO,
                },
                double_sided: false,
                base_color_texture: match &m.diffuse_texture {
                    Some(file) => {
                        textures.push(Texture::load(&dir.join(file))?);
                        Some(textures.len() as u32 - 1)
                    }
                    None => None,
                },
                emission_texture: None,
            }) })
            .collect::<Result<_, _>>()?,
        Err(e) => {
            log::warn!("{}: materials not loaded ({e}); using the default material", path.display());
            Vec::new()
        }
    };
    let default_material = out_materials.len() as u32;
    out_materials.push(Material::default());

    let mut meshes = Vec::new();
    for model in models {
        let m = &model.mesh;
        if m.indices.is_empty() {
            continue;
        }
        let positions: Vec<Vec3> = m.positions.chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])).collect();
        let triangles: Vec<[u32; 3]> = m.indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
        let material = m.material_id.map(|id| id as u32).filter(|&id| id < default_material).unwrap_or(default_material);
        let uvs: Vec<glam::Vec2> = if m.texcoords.len() == 2 * positions.len() {
            // OBJ's v runs up; images' rows run down.
            m.texcoords.chunks_exact(2).map(|t| glam::Vec2::new(t[0], 1.0 - t[1])).collect()
        } else {
            Vec::new()
        };
        let mesh = Mesh { name: model.name.clone(), material: vec![material; triangles.len()], positions, triangles, uvs };
        mesh.validate(path)?;
        meshes.push(mesh);
    }
    if meshes.is_empty() {
        return Err(SceneError::Invalid { path: path.into(), element: "mesh".into(), message: "contains no faces".into() });
    }
    Ok((meshes, out_materials, textures))
}

/// The text without its `l` and `p` statements, and how many there were.
fn surfaces_only(text: &str) -> (String, usize) {
    let mut out = String::with_capacity(text.len());
    let mut skipped = 0;
    for line in text.lines() {
        if matches!(line.split_whitespace().next(), Some("l") | Some("p")) {
            skipped += 1;
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    (out, skipped)
}

/// The first line of an OBJ file whose `v` or `f` statement is malformed, and what is wrong.
fn find_obj_problem(text: &str) -> Option<(usize, String)> {
    let mut vertices = 0i64;
    for (n, line) in text.lines().enumerate() {
        let mut tok = line.split_whitespace();
        match tok.next() {
            Some("v") => {
                let coords: Vec<&str> = tok.collect();
                if coords.len() < 3 || coords.iter().take(3).any(|c| c.parse::<f32>().is_err()) {
                    return Some((n + 1, format!("vertex `{}` needs three numbers", line.trim())));
                }
                vertices += 1;
            }
            Some("f") => {
                let corners: Vec<&str> = tok.collect();
                if corners.len() < 3 {
                    return Some((n + 1, format!("face `{}` has fewer than 3 corners", line.trim())));
                }
                for c in corners {
                    let idx = c.split('/').next().unwrap_or("");
                    match idx.parse::<i64>() {
                        Ok(i) if i > 0 && i <= vertices => {}
                        Ok(i) if i < 0 && -i <= vertices => {}
                        Ok(i) => return Some((n + 1, format!("face index {i} out of range ({vertices} vertices so far)"))),
                        Err(_) => return Some((n + 1, format!("face corner `{c}` is not an index"))),
                    }
                }
            }
            _ => {}
        }
    }
    None
}
