//! Baking a scene's Htex layout: one halfedge mesh and one atlas rectangle set per instance.
//!
//! [`BakeSettings`] are the knobs `shadel bake` has; [`bake`] turns a scene into a
//! [`BakedLayout`] with them, so any program that bakes with the same settings writes the same
//! bytes as the CLI:
//!
//! ```
//! use shadel_htex::bake::{bake, BakeSettings};
//! let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/cornell/CornellBox-Original.obj");
//! let scene = shadel_scene::Scene::load(&path).unwrap();
//! let baked = bake(&scene, &BakeSettings::default(), |_, _, _| {}).unwrap();
//! assert_eq!(baked.objects.len(), scene.instances.len());
//! assert!(BakeSettings { weld_tolerance: -1.0, ..Default::default() }.mesh_options().is_err());
//! ```

use super::atlas::{
    largest_quad, layout, object_density, quad_log2_of, AtlasConfig, AtlasError,
    DEFAULT_VIRTUAL_EXTENT,
};
use super::layout_file::{source_hash, BakedLayout, BakedObject};
use super::mesh::{HalfedgeMesh, MeshOptions};
use shadel_scene::Scene;

/// How the bake picks each object's texel density.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DensityRule {
    /// Per object ([`object_density`]): the scene file's `texel_density`, else 1024 texels along
    /// the object's own bounding-box diagonal.
    PerObject,
    /// The config's `texel_density` for every object without a scene-file override.
    Fixed,
}

/// What a bake is set up with: `shadel bake`'s flags, one for one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BakeSettings {
    /// Side of the square virtual texture, in texels (`--extent`).
    pub virtual_extent: u32,
    /// Texels per world unit along a quad at level 0 for every object without a scene-file
    /// override (`--density`); `None`: per object, 1024 along its own diagonal
    /// ([`DensityRule::PerObject`]).
    pub texel_density: Option<f32>,
    /// The largest quad resolution (`--max-res`).
    pub max_quad_resolution: u32,
    /// Weld tolerance relative to the bounding-box diagonal (`--weld`; 0: no welding).
    pub weld_tolerance: f32,
}

impl Default for BakeSettings {
    fn default() -> Self {
        let atlas = AtlasConfig::default();
        BakeSettings {
            virtual_extent: DEFAULT_VIRTUAL_EXTENT,
            texel_density: None,
            max_quad_resolution: atlas.max_quad_resolution,
            weld_tolerance: MeshOptions::default().weld_tolerance,
        }
    }
}

impl BakeSettings {
    /// The atlas configuration (validated when the layout is built).
    pub fn atlas_config(&self) -> AtlasConfig {
        let defaults = AtlasConfig::default();
        AtlasConfig {
            virtual_extent: self.virtual_extent,
            texel_density: self.texel_density.unwrap_or(defaults.texel_density),
            max_quad_resolution: self.max_quad_resolution,
            ..defaults
        }
    }

    /// How each object's density is chosen.
    pub fn density_rule(&self) -> DensityRule {
        if self.texel_density.is_some() {
            DensityRule::Fixed
        } else {
            DensityRule::PerObject
        }
    }

    /// The halfedge build's options; a weld tolerance that is negative or not finite is an
    /// error naming the flag (a NaN would weld nothing and say nothing).
    pub fn mesh_options(&self) -> Result<MeshOptions, AtlasError> {
        let w = self.weld_tolerance;
        if !(w.is_finite() && w >= 0.0) {
            return Err(AtlasError::Config(format!(
                "--weld {w}: the weld tolerance must be a finite number >= 0 (0: no welding)"
            )));
        }
        Ok(MeshOptions { weld_tolerance: w, weld: w > 0.0, ..Default::default() })
    }
}

/// Bakes `scene` with `settings` (what `shadel bake` does before it writes the file).
/// `progress(done, total, name)` is called after each object.
pub fn bake(
    scene: &Scene,
    settings: &BakeSettings,
    progress: impl FnMut(usize, usize, &str),
) -> Result<BakedLayout, AtlasError> {
    let config = settings.atlas_config();
    config.validate()?;
    bake_scene(scene, &settings.mesh_options()?, &config, settings.density_rule(), progress)
}

/// The texel density each instance of `scene` is baked at.
pub fn densities(scene: &Scene, config: &AtlasConfig, rule: DensityRule) -> Vec<f32> {
    (0..scene.instances.len())
        .map(|i| match (rule, scene.instances[i].texel_density) {
            (_, Some(d)) => d,
            (DensityRule::Fixed, None) => config.texel_density,
            (DensityRule::PerObject, None) => object_density(scene, i),
        })
        .collect()
}

/// Builds the halfedge mesh and atlas layout of every instance of `scene`, each at its
/// [`densities`] value. `progress(done, total, name)` is called after each object.
pub fn bake_scene(
    scene: &Scene,
    mesh_options: &MeshOptions,
    config: &AtlasConfig,
    rule: DensityRule,
    mut progress: impl FnMut(usize, usize, &str),
) -> Result<BakedLayout, AtlasError> {
    let density = densities(scene, config, rule);
    let mut objects: Vec<(String, u64, HalfedgeMesh, super::mesh::MeshReport)> =
        Vec::with_capacity(scene.instances.len());
    // Instances of one mesh share its halfedge build (the first instance's, cloned).
    let mut built: Vec<Option<usize>> = vec![None; scene.meshes.len()];
    for (i, inst) in scene.instances.iter().enumerate() {
        let mesh = &scene.meshes[inst.mesh as usize];
        if let Some(first) = built[inst.mesh as usize] {
            let copy = objects[first].clone();
            objects.push(copy);
            progress(i + 1, scene.instances.len(), &mesh.name);
            continue;
        }
        // The source hash is one sequential pass: it runs beside the (parallel) build.
        let ((he, report), hash) = rayon::join(
            || HalfedgeMesh::build(&mesh.positions, &mesh.triangles, mesh_options),
            || source_hash(&mesh.positions, &mesh.triangles),
        );
        if he.face_count() == 0 {
            let r = &report;
            return Err(AtlasError::Empty {
                object: mesh.name.clone(),
                instance: i,
                input: r.input_faces,
                degenerate: r.degenerate_faces,
                duplicate: r.duplicate_faces,
                invalid: r.invalid_faces,
            });
        }
        built[inst.mesh as usize] = Some(objects.len());
        objects.push((mesh.name.clone(), hash, he, report));
        progress(i + 1, scene.instances.len(), &mesh.name);
    }
    // The automatic densities always fit: halve those that are not the scene file's until the
    // atlas fits the virtual texture (each halving drops a quad resolution by one level).
    let largest: Vec<f64> = scene
        .instances
        .iter()
        .zip(&objects)
        .map(|(inst, o)| largest_quad(&o.2, inst.transform))
        .collect();
    let mut scale = 1.0f32;
    let atlas = loop {
        let log2s: Vec<u32> = scene
            .instances
            .iter()
            .enumerate()
            .map(|(i, inst)| {
                let d = if inst.texel_density.is_some() || rule == DensityRule::Fixed {
                    density[i]
                } else {
                    density[i] * scale
                };
                quad_log2_of(largest[i], config, d)
            })
            .collect();
        let pairs: Vec<(&HalfedgeMesh, u32)> =
            objects.iter().zip(&log2s).map(|((_, _, m, _), &l)| (m, l)).collect();
        match layout(&pairs, config) {
            Err(AtlasError::DoesNotFit { .. })
                if rule == DensityRule::PerObject
                    && scale > 1.0 / 4096.0
                    && log2s.iter().any(|&l| l > config.min_quad_resolution.max(2).ilog2()) =>
            {
                scale *= 0.5
            }
            r => break r?,
        }
    };
    if scale < 1.0 {
        log::warn!(
            "bake: automatic texel densities scaled by {scale} to fit the {0}×{0} virtual texture",
            config.virtual_extent
        );
    }
    let objects = objects
        .into_iter()
        .zip(&atlas.objects)
        .map(|((name, source_hash, mesh, report), l)| BakedObject {
            name,
            source_hash,
            mesh,
            report,
            layout: l.clone(),
        })
        .collect();
    Ok(BakedLayout { atlas, objects })
}
