//! Wavefront OBJ + MTL loading through tobj: one [`Mesh`] per OBJ object or group, with Kd and Ke
//! materials. Polygons are fan-triangulated by tobj.

use std::path::Path;

use glam::Vec3;

use super::{Material, Mesh, SceneError};

/// Loads an OBJ file into meshes (one per object/group) and the materials they index.
pub fn load_obj(path: &Path) -> Result<(Vec<Mesh>, Vec<Material>), SceneError> {
    if !path.exists() {
        return Err(SceneError::Io {
            path: path.into(),
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
        });
    }
    let options = tobj::LoadOptions { triangulate: true, single_index: false, ..Default::default() };
    let (models, materials) =
        tobj::load_obj(path, &options).map_err(|e| SceneError::Parse { path: path.into(), message: format!("OBJ: {e}") })?;
    let mut out_materials: Vec<Material> = match materials {
        Ok(ms) => ms
            .iter()
            .map(|m| -> Result<Material, SceneError> { Ok(Material {
                name: m.name.clone(),
                base_color: m.diffuse.map(Vec3::from).unwrap_or(Vec3::splat(0.8)),
                emission: m
                    .unknown_param
                    .get("Ke")
                    .map(|s| parse_vec3(s).ok_or_else(|| SceneError::Invalid {
                        path: path.into(),
                        element: format!("material `{}` Ke", m.name),
                        message: format!("`{s}` is not three numbers"),
                    }))
                    .transpose()?
                    .unwrap_or(Vec3::ZERO),
                double_sided: false,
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
        let mesh = Mesh { name: model.name.clone(), material: vec![material; triangles.len()], positions, triangles };
        mesh.validate(path)?;
        meshes.push(mesh);
    }
    if meshes.is_empty() {
        return Err(SceneError::Invalid { path: path.into(), element: "mesh".into(), message: "contains no faces".into() });
    }
    Ok((meshes, out_materials))
}

fn parse_vec3(s: &str) -> Option<Vec3> {
    let v: Vec<f32> = s.split_whitespace().map(|x| x.parse().ok()).collect::<Option<_>>()?;
    (v.len() == 3).then(|| Vec3::new(v[0], v[1], v[2]))
}
