//! Baking a scene's Htex layout: one halfedge mesh and one atlas rectangle set per instance.

use super::atlas::{layout, quad_log2_for, AtlasConfig, AtlasError};
use super::layout_file::{BakedLayout, BakedObject};
use super::mesh::{HalfedgeMesh, MeshOptions};
use crate::scene::Scene;

/// Builds the halfedge mesh and atlas layout of every instance of `scene`. `progress(done,
/// total, name)` is called after each object.
pub fn bake_scene(
    scene: &Scene,
    mesh_options: &MeshOptions,
    config: &AtlasConfig,
    mut progress: impl FnMut(usize, usize, &str),
) -> Result<BakedLayout, AtlasError> {
    let mut objects = Vec::with_capacity(scene.instances.len());
    let mut log2s = Vec::with_capacity(scene.instances.len());
    for (i, inst) in scene.instances.iter().enumerate() {
        let mesh = &scene.meshes[inst.mesh as usize];
        let faces: Vec<Vec<u32>> = mesh.triangles.iter().map(|t| t.to_vec()).collect();
        let (he, report) = HalfedgeMesh::build(&mesh.positions, &faces, mesh_options);
        log2s.push(quad_log2_for(&he, inst.transform, config));
        objects.push((mesh.name.clone(), he, report));
        progress(i + 1, scene.instances.len(), &mesh.name);
    }
    let pairs: Vec<(&HalfedgeMesh, u32)> = objects.iter().zip(&log2s).map(|((_, m, _), &l)| (m, l)).collect();
    let atlas = layout(&pairs, config)?;
    let objects = objects
        .into_iter()
        .zip(&atlas.objects)
        .map(|((name, mesh, report), l)| BakedObject { name, mesh, report, layout: l.clone() })
        .collect();
    Ok(BakedLayout { atlas, objects })
}
