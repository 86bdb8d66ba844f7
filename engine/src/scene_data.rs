//! The scene on the GPU, shared by every method: acceleration structures, render meshes,
//! materials, textures, lights and per-object transforms, bound as set 1
//! (`shaders_glsl/include/objects.glsl`). The tables of an object-space method are an optional
//! second part ([`SurfaceTables`], set 2): Htex topology for os-htex, the UV atlases for os-uv,
//! each with the virtual texture's shadel owners; the path tracer neither bakes nor uploads them.
//!
//! ```no_run
//! use shadel_engine::{gpu::{GpuConfig, GpuContext}, scene::Scene, scene_data::{SceneData, SurfaceSpace}};
//! let ctx = GpuContext::new(&GpuConfig::from_env()).unwrap();
//! let scene = Scene::load("scenes/cornell.toml").unwrap();
//! let data = SceneData::build(&ctx, &scene, &scene.at_frame(0), SurfaceSpace::None).unwrap();
//! assert!(data.surface.is_none());
//! println!("{:?}", data.bytes());
//! ```

use ash::vk;
use glam::{Mat4, Vec3};

use crate::accel::{GpuScene, TriangleOrder};
use crate::gpu::{BindGroup, Binding, Buffer, GpuContext, GpuError};
use crate::os_uv::UvLayout;
use crate::shading::octahedral::oct_encode;
use crate::shading::LightList;
use shadel_htex::virtual_texture::{htex_rects, shadel_owners, VtGeometry};
use shadel_htex::{BakedLayout, NONE};
use shadel_scene::Scene;

/// One object as the shaders see it. Mirrors `ObjectInfo` in `objects.glsl`. The Htex fields
/// are zero when the scene has no Htex tables (set 2).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuObjectInfo {
    pub to_world: [[f32; 4]; 4],
    /// [`normal_matrix`] of `to_world`.
    pub normal_to_world: [[f32; 4]; 4],
    pub he_offset: u32,
    pub vertex_offset: u32,
    pub edge_offset: u32,
    pub source_offset: u32,
    pub face_offset: u32,
    pub tri_offset: u32,
    pub rvertex_offset: u32,
    pub edge_count: u32,
    pub quad_log2: u32,
    pub levels: u32,
    pub cols: u32,
    /// [`winding`] of `to_world`.
    pub winding: f32,
    pub level_origin: [[u32; 2]; 8],
    /// 1 where the render mesh has vertex normals (`RenderNormals`, and for Htex `HeNormals`):
    /// the shaders interpolate them; 0: the faces' own normals.
    pub normals: u32,
    /// The scale of the offsets of rays that leave this object ([`crate::shading::RayOffsets`]).
    pub offset_scale: f32,
    pub pad: [u32; 2],
}

impl GpuObjectInfo {
    /// Sets the object's levels and their virtual-texture origins, for any
    /// parameterization; more than the 8 the shaders hold is an error naming the object.
    fn set_levels(&mut self, name: &str, origins: &[[u32; 2]]) -> Result<(), GpuError> {
        if origins.len() > shadel_htex::virtual_texture::MAX_LEVELS as usize {
            return Err(GpuError::Invalid(format!(
                "object `{name}` has {} levels; at most {} are supported",
                origins.len(),
                shadel_htex::virtual_texture::MAX_LEVELS
            )));
        }
        self.level_origin[..origins.len()].copy_from_slice(origins);
        self.levels = origins.len() as u32;
        Ok(())
    }
}

/// A material as the shaders see it. Mirrors `MaterialInfo`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuMaterial {
    pub base_color: [f32; 4],
    pub emission_two_sided: [f32; 4],
    /// Base-colour and emission texture ids (`u32::MAX`: none).
    pub textures: [u32; 4],
}

/// A texture as the shaders see it: offset of its first texel in the texel buffer, and size.
/// Mirrors `TextureInfo`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuTexture {
    pub offset: u32,
    pub width: u32,
    pub height: u32,
    pub pad: u32,
}

// The std430 layouts the shaders declare (objects.glsl): a change on either side must show here.
const _: () = {
    use std::mem::{offset_of, size_of};
    assert!(size_of::<GpuObjectInfo>() == 256);
    assert!(offset_of!(GpuObjectInfo, normals) == 240);
    assert!(offset_of!(GpuObjectInfo, he_offset) == 128);
    assert!(offset_of!(GpuObjectInfo, tri_offset) == 148);
    assert!(offset_of!(GpuObjectInfo, level_origin) == 176);
    assert!(size_of::<GpuMaterial>() == 48);
    assert!(offset_of!(GpuMaterial, textures) == 32);
    assert!(size_of::<GpuTexture>() == 16);
};

/// Set 1's bindings, in binding order, by the block names `objects.glsl` gives them.
pub const SCENE_BINDINGS: [&str; 18] = [
    "tlas",
    "TrianglePerm",
    "Instances",
    "Objects",
    "RenderIndices",
    "RenderPositions",
    "TriMaterial",
    "Materials",
    "Lights",
    "RenderUvs",
    "Textures",
    "Texels",
    "PrevTransforms",
    "TriLight",
    "RasterCull",
    "RenderNormals",
    "EnvTexels",
    "EnvCdf",
];
const OBJECTS: usize = 0; // first buffer after the acceleration-structure tables
const LIGHTS: usize = 5;
const TEXTURES: usize = 7;
const TEXELS: usize = 8;
const PREV_TRANSFORMS: usize = 9;
const TRI_LIGHT: usize = 10;
const RASTER_CULL: usize = 11;

/// Set 2's bindings of os-uv, in binding order, by block name.
pub const UV_BINDINGS: [&str; 8] = [
    "UvObjects",
    "UvCorners",
    "UvChart",
    "UvSurface0",
    "UvSurface1",
    "UvSurface2",
    "UvSurface3",
    "ShadelOwner",
];

/// Entries per chunk of os-uv's surface table: 2^25 × 4 B = 128 MiB, the least
/// `maxStorageBufferRange` Vulkan guarantees (`UV_CHUNK_LOG2` in `objects.glsl`).
pub const UV_TABLE_CHUNK: usize = 1 << 25;
/// Chunks of the surface table (`UvSurface0..3`).
pub const UV_TABLE_CHUNKS: usize = 4;

/// Set 2's bindings (Htex methods only), in binding order, by block name.
pub const HTEX_BINDINGS: [&str; 11] = [
    "HeVert",
    "HeTwin",
    "HeEdge",
    "EdgeOwner",
    "HePositions",
    "SourceFace",
    "SourceCorner",
    "FaceFlip",
    "ShadelOwner",
    "EdgeCos",
    "HeNormals",
];

/// The matrix that takes an object-space winding normal to world space: the inverse transpose.
/// Under a mirroring transform (det < 0) that is the *opposite* of the world-space winding, as
/// glTF defines it (the determinant decides the winding), so a mirrored object keeps its front
/// faces; methods that take normals from world-space edges multiply by [`winding`].
pub fn normal_matrix(t: &Mat4) -> [[f32; 4]; 4] {
    t.inverse().transpose().to_cols_array_2d()
}

pub use crate::shading::winding;

/// The shaders' `he_edge` words: each halfedge's edge in bits 0..30 and, in bit 31, whether the
/// halfedge owns the edge (`HTEX_IS_OWNER` in objects.glsl: one read gives both). None where
/// the mesh has 2^31 edges or more.
pub fn edge_words(mesh: &shadel_htex::HalfedgeMesh) -> Option<Vec<u32>> {
    if mesh.edge_count() >= 1 << 31 {
        return None;
    }
    Some(
        mesh.edge
            .iter()
            .enumerate()
            .map(|(h, &e)| e | u32::from(mesh.is_edge_owner(h as u32)) << 31)
            .collect(),
    )
}

/// The sky map's texels as `EnvTexels` holds them (radiance × scale, probability), or one zero
/// entry without a map.
pub fn env_texels(scene: &Scene) -> Vec<[f32; 4]> {
    match scene.sky.as_ref().and_then(|s| s.map.as_ref()) {
        Some(m) => m
            .texels
            .iter()
            .zip(&m.probability)
            .map(|(t, &p)| (*t * m.scale).extend(p).to_array())
            .collect(),
        None => vec![[0.0; 4]],
    }
}

/// The sky map's CDFs as `EnvCdf` holds them, or one zero entry without a map.
pub fn env_cdf(scene: &Scene) -> Vec<f32> {
    match scene.sky.as_ref().and_then(|s| s.map.as_ref()) {
        Some(m) => m.cdf.clone(),
        None => vec![0.0],
    }
}

/// The shading normal of every halfedge's corner (its face at its origin vertex), from the
/// render mesh the Htex mesh was built from: `face_source` names each face's render triangle
/// and `source_corner` which halfedge starts at each of its corners.
pub fn corner_normals(m: &shadel_htex::HalfedgeMesh, render: &shadel_scene::Mesh) -> Vec<Vec3> {
    let mut out = vec![Vec3::Y; m.halfedge_count()];
    for (f, &src) in m.face_source.iter().enumerate() {
        let (tri, slots) = (render.triangles[src as usize], m.source_corner[src as usize]);
        for k in 0..3 {
            out[3 * f + slots[k] as usize] = render.normals[tri[k] as usize];
        }
    }
    out
}

/// The Htex crease table of a mesh with shading normals (`EdgeCos`, read as
/// `shadel_htex::texture::edge_cos`): an edge whose two faces share their normals at both ends
/// is smooth whatever its dihedral angle (1), an edge with split normals is a crease at any
/// crease angle (−∞); a boundary is no crease.
pub fn normal_crease_table(m: &shadel_htex::HalfedgeMesh, corners: &[Vec3]) -> Vec<f32> {
    let same = |a: Vec3, b: Vec3| a.dot(b) >= SAME_NORMAL_COS;
    m.edge_halfedge
        .iter()
        .map(|&h| match m.twin(h) {
            NONE => 1.0,
            t => {
                let (hn, tn) = (m.next(h), m.next(t));
                // h runs a → b, its twin b → a.
                if same(corners[h as usize], corners[tn as usize])
                    && same(corners[hn as usize], corners[t as usize])
                {
                    1.0
                } else {
                    f32::NEG_INFINITY
                }
            }
        })
        .collect()
}

/// Corner normals closer than this cosine are one normal (a file's normals of one vertex
/// written with rounding; 0.26°).
const SAME_NORMAL_COS: f32 = 0.99999;

/// Whether a corner map is an odd permutation (the face runs against its source triangle).
fn is_odd(c: [u8; 3]) -> bool {
    !matches!(c, [0, 1, 2] | [1, 2, 0] | [2, 0, 1])
}

/// Bytes the scene takes on the GPU, by class.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct SceneBytes {
    /// BLASes, TLAS and their id tables.
    pub acceleration: u64,
    /// Objects, render meshes, materials and lights.
    pub geometry: u64,
    /// Texture descriptors and texels (0 for a scene without textures).
    pub textures: u64,
    /// Htex topology and virtual-texture tables (os-htex; 0 otherwise).
    pub htex: u64,
    /// UV corners, chart ids, texel → surface tables and shadel owners (os-uv; 0 otherwise).
    pub uv: u64,
}

/// Which object-space tables set 2 holds.
#[derive(Clone, Copy)]
pub enum SurfaceSpace<'a> {
    None,
    /// Halfedge topology, the render-triangle → Htex-face maps and the shadel owners.
    Htex(&'a BakedLayout, &'a VtGeometry),
    /// The UV atlases ([`UV_BINDINGS`]) and the shadel owners.
    Uv(&'a UvLayout),
}

/// The object-space part of the scene (set 2).
pub struct SurfaceTables {
    pub bind_group: BindGroup,
    /// True for os-uv's tables, false for Htex's.
    pub uv: bool,
    buffers: Vec<Buffer>,
}

impl SurfaceTables {
    pub fn bytes(&self) -> u64 {
        self.buffers.iter().map(Buffer::size).sum()
    }
}

/// Everything set 1 binds (and set 2 where asked for), and the sets themselves.
pub struct SceneData {
    pub gpu_scene: GpuScene,
    pub objects: Vec<GpuObjectInfo>,
    pub lights: LightList,
    pub bind_group: BindGroup,
    pub surface: Option<SurfaceTables>,
    /// TLAS builds since creation (1: the scene never moved).
    pub tlas_builds: u32,
    /// Bound by the bind group, in binding order from binding 3 (objects first).
    buffers: Vec<Buffer>,
    has_textures: bool,
    /// Whether `prev_transforms` equals the objects' current transforms (nothing moved last frame).
    prev_is_current: bool,
    /// Per instance, the faces the raster culls ([`SceneData::set_raster_cull`]).
    raster_cull: Vec<u32>,
}

/// Uploads `bytes` as a storage buffer; an empty array still gets a 16-byte buffer to bind.
fn upload(ctx: &GpuContext, name: &str, bytes: &[u8]) -> Result<Buffer, GpuError> {
    ctx.upload_buffer(
        name,
        vk::BufferUsageFlags::STORAGE_BUFFER,
        if bytes.is_empty() { &[0u8; 16] } else { bytes },
    )
}

impl SceneData {
    /// Each instance's transform as last placed ([`SceneData::build`], [`SceneData::move_instances`]).
    pub fn transforms(&self) -> Vec<Mat4> {
        self.objects.iter().map(|o| Mat4::from_cols_array_2d(&o.to_world)).collect()
    }

    /// Uploads the scene with instances at `transforms`, and `space`'s tables (one layout object
    /// per instance, in instance order) as set 2.
    pub fn build(
        ctx: &GpuContext,
        scene: &Scene,
        transforms: &[Mat4],
        space: SurfaceSpace,
    ) -> Result<Self, GpuError> {
        let htex = match space {
            SurfaceSpace::Htex(b, vt) => Some((b, vt)),
            _ => None,
        };
        let uv = match space {
            SurfaceSpace::Uv(u) => Some(u),
            _ => None,
        };
        if let Some(u) = uv {
            let counts_match = u.objects.len() == scene.instances.len()
                && u.objects.iter().zip(&scene.instances).all(|(o, inst)| {
                    o.atlas.triangle_uv.len() == scene.meshes[inst.mesh as usize].triangles.len()
                });
            if !counts_match {
                return Err(GpuError::Invalid("the UV layout does not match the scene's instances and triangles: bake it from this scene".into()));
            }
        }
        // What indexing below relies on; the layout's identity (a geometry hash) is checked once,
        // by the os-htex plan that chose the layout.
        if let Some((baked, _)) = htex {
            let counts_match = baked.objects.len() == scene.instances.len()
                && baked.objects.iter().zip(&scene.instances).all(|(b, inst)| {
                    b.mesh.source_face.len() == scene.meshes[inst.mesh as usize].triangles.len()
                });
            if !counts_match {
                return Err(GpuError::Invalid("the layout does not match the scene's instances and triangles: bake the layout from this scene".into()));
            }
        }
        let mut placed = scene.clone();
        for (inst, t) in placed.instances.iter_mut().zip(transforms) {
            inst.transform = *t;
        }
        let gpu_scene = GpuScene::build(ctx, &placed, TriangleOrder::Morton)?;
        let (mut vert, mut twin, mut edge, mut owner, mut hpos) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::<[f32; 4]>::new());
        let mut edge_cos: Vec<f32> = Vec::new();
        let mut he_normal: Vec<u32> = Vec::new();
        let mut rnormal: Vec<u32> = Vec::new();
        let (mut source_face, mut source_corner, mut face_flip) =
            (Vec::new(), Vec::new(), Vec::new());
        let (mut rindex, mut rpos, mut tri_material) =
            (Vec::<u32>::new(), Vec::<[f32; 4]>::new(), Vec::new());
        let mut ruv: Vec<[f32; 2]> = Vec::new();
        let mut objects = Vec::with_capacity(scene.instances.len());
        for (o, (inst, t)) in scene.instances.iter().zip(transforms).enumerate() {
            let render = &scene.meshes[inst.mesh as usize];
            let mut info = GpuObjectInfo {
                normals: u32::from(!render.normals.is_empty()),
                to_world: t.to_cols_array_2d(),
                normal_to_world: normal_matrix(t),
                winding: winding(t),
                tri_offset: tri_material.len() as u32,
                rvertex_offset: rpos.len() as u32,
                ..bytemuck::Zeroable::zeroed()
            };
            if let Some((baked, _)) = htex {
                let b = &baked.objects[o];
                let m = &b.mesh;
                let l = &b.layout;
                info.set_levels(&b.name, &l.level_origin)?;
                info.he_offset = vert.len() as u32;
                info.vertex_offset = hpos.len() as u32;
                info.edge_offset = owner.len() as u32;
                info.source_offset = source_face.len() as u32;
                info.face_offset = face_flip.len() as u32;
                info.edge_count = m.edge_count() as u32;
                info.quad_log2 = l.quad_log2;
                info.cols = l.cols;
                vert.extend_from_slice(&m.vert);
                twin.extend_from_slice(&m.twin);
                let words = edge_words(m).ok_or_else(|| {
                    GpuError::Invalid(format!(
                        "object `{}`: {} edges, more than the 2^31 a halfedge's edge word holds",
                        b.name,
                        m.edge_count()
                    ))
                })?;
                edge.extend(words);
                owner.extend_from_slice(&m.edge_halfedge);
                if render.normals.is_empty() {
                    edge_cos.extend(shadel_htex::texture::edge_cos_table(m));
                    he_normal.extend(std::iter::repeat_n(0, m.halfedge_count()));
                } else {
                    let corners = corner_normals(m, render);
                    edge_cos.extend(normal_crease_table(m, &corners));
                    he_normal.extend(corners.iter().map(|&n| oct_encode(n)));
                }
                hpos.extend(m.positions.iter().map(|p| p.extend(0.0).to_array()));
                source_face.extend_from_slice(&m.source_face);
                source_corner.extend(
                    m.source_corner
                        .iter()
                        .map(|c| c[0] as u32 | (c[1] as u32) << 2 | (c[2] as u32) << 4),
                );
                face_flip.extend(m.face_source.iter().map(|&src| {
                    let f = m.source_face[src as usize];
                    (f != NONE && is_odd(m.source_corner[src as usize])) as u32
                }));
            }
            if let Some(u) = uv {
                let obj = &u.objects[o];
                info.set_levels(&obj.name, &obj.level_origin)?;
            }
            objects.push(info);
            rindex.extend(render.triangles.iter().flatten());
            rpos.extend(render.positions.iter().map(|p| p.extend(0.0).to_array()));
            if render.normals.is_empty() {
                rnormal.extend(std::iter::repeat_n(0, render.positions.len()));
            } else {
                rnormal.extend(render.normals.iter().map(|&n| oct_encode(n)));
            }
            if render.uvs.len() == render.positions.len() {
                ruv.extend(render.uvs.iter().map(|t| t.to_array()));
            } else {
                ruv.extend(std::iter::repeat_n([0.0, 0.0], render.positions.len()));
            }
            tri_material.extend_from_slice(&render.material);
        }
        let materials: Vec<GpuMaterial> = scene
            .materials
            .iter()
            .map(|m| GpuMaterial {
                base_color: m.base_color.extend(1.0).to_array(),
                emission_two_sided: m
                    .emission
                    .extend(if m.double_sided { 1.0 } else { 0.0 })
                    .to_array(),
                textures: [
                    m.base_color_texture.unwrap_or(u32::MAX),
                    m.emission_texture.unwrap_or(u32::MAX),
                    0,
                    0,
                ],
            })
            .collect();
        let mut texels: Vec<u8> = Vec::new();
        let textures: Vec<GpuTexture> = scene
            .textures
            .iter()
            .map(|t| {
                let offset = (texels.len() / 4) as u32;
                texels.extend_from_slice(&t.rgba8);
                GpuTexture { offset, width: t.width, height: t.height, pad: 0 }
            })
            .collect();
        let lights = LightList::build(scene, transforms);
        for (o, &scale) in objects.iter_mut().zip(&lights.offsets.objects) {
            o.offset_scale = scale;
        }
        let buffers = vec![
            upload(ctx, "objects", bytemuck::cast_slice(&objects))?,
            upload(ctx, "render_indices", bytemuck::cast_slice(&rindex))?,
            upload(ctx, "render_positions", bytemuck::cast_slice(&rpos))?,
            upload(ctx, "tri_material", bytemuck::cast_slice(&tri_material))?,
            upload(ctx, "materials", bytemuck::cast_slice(&materials))?,
            upload(ctx, "lights", bytemuck::cast_slice(&lights.lights))?,
            upload(ctx, "render_uvs", bytemuck::cast_slice(&ruv))?,
            upload(ctx, "textures", bytemuck::cast_slice(&textures))?,
            upload(ctx, "texels", &texels)?,
            upload(
                ctx,
                "prev_transforms",
                bytemuck::cast_slice(
                    &transforms.iter().map(|t| t.to_cols_array_2d()).collect::<Vec<_>>(),
                ),
            )?,
            upload(ctx, "tri_light", bytemuck::cast_slice(&lights.triangle_light))?,
            upload(ctx, "raster_cull", bytemuck::cast_slice(&vec![0u32; scene.instances.len()]))?,
            upload(ctx, "render_normals", bytemuck::cast_slice(&rnormal))?,
            upload(ctx, "env_texels", bytemuck::cast_slice(&env_texels(scene)))?,
            upload(ctx, "env_cdf", bytemuck::cast_slice(&env_cdf(scene)))?,
        ];
        debug_assert_eq!(buffers.len() + 3, SCENE_BINDINGS.len());
        let bind_group = BindGroup::new(ctx, "scene (set 1)", &bindings_of(&gpu_scene, &buffers))?
            .with_names(&SCENE_BINDINGS);
        let surface = match (htex, uv) {
            (None, None) => None,
            (None, Some(u)) => Some(upload_uv_tables(ctx, u)?),
            (Some((baked, vt)), _) => {
                let owners = shadel_owners(&htex_rects(&baked.atlas), vt);
                let buffers = vec![
                    upload(ctx, "he_vert", bytemuck::cast_slice(&vert))?,
                    upload(ctx, "he_twin", bytemuck::cast_slice(&twin))?,
                    upload(ctx, "he_edge", bytemuck::cast_slice(&edge))?,
                    upload(ctx, "edge_owner", bytemuck::cast_slice(&owner))?,
                    upload(ctx, "he_positions", bytemuck::cast_slice(&hpos))?,
                    upload(ctx, "source_face", bytemuck::cast_slice(&source_face))?,
                    upload(ctx, "source_corner", bytemuck::cast_slice(&source_corner))?,
                    upload(ctx, "face_flip", bytemuck::cast_slice(&face_flip))?,
                    upload(ctx, "shadel_owner", bytemuck::cast_slice(&owners))?,
                    upload(ctx, "edge_cos", bytemuck::cast_slice(&edge_cos))?,
                    upload(ctx, "he_normals", bytemuck::cast_slice(&he_normal))?,
                ];
                debug_assert_eq!(buffers.len(), HTEX_BINDINGS.len());
                let bindings: Vec<Binding> = buffers.iter().map(Binding::Storage).collect();
                let bind_group = BindGroup::new(ctx, "Htex tables (set 2)", &bindings)?
                    .with_names(&HTEX_BINDINGS);
                Some(SurfaceTables { bind_group, uv: false, buffers })
            }
        };
        Ok(SceneData {
            gpu_scene,
            objects,
            lights,
            bind_group,
            surface,
            tlas_builds: 1,
            buffers,
            has_textures: !scene.textures.is_empty(),
            prev_is_current: true,
            raster_cull: vec![0; scene.instances.len()],
        })
    }

    /// Moves the instances to `transforms` and leaves the hidden ones out: rebuilds the TLAS
    /// (BLASes, meshes and every id table stay), updates object transforms and world-space lights
    /// (a hidden instance's emitters go too), and rewrites set 1. Call between frames, while the
    /// GPU does not use the scene.
    pub fn move_instances(
        &mut self,
        ctx: &GpuContext,
        scene: &Scene,
        transforms: &[Mat4],
        visible: &[bool],
    ) -> Result<(), GpuError> {
        if transforms.len() != self.objects.len() || visible.len() != self.objects.len() {
            return Err(GpuError::Invalid(format!(
                "{} transforms and {} visibility flags for {} instances",
                transforms.len(),
                visible.len(),
                self.objects.len()
            )));
        }
        self.gpu_scene.move_instances(ctx, scene, transforms, visible)?;
        self.tlas_builds += 1;
        // Last frame's transforms, for motion vectors.
        self.write_prev_transforms(ctx)?;
        self.prev_is_current = false;
        for (o, t) in self.objects.iter_mut().zip(transforms) {
            o.to_world = t.to_cols_array_2d();
            o.normal_to_world = normal_matrix(t);
            o.winding = winding(t);
        }
        ctx.write_buffer(&mut self.buffers[OBJECTS], 0, bytemuck::cast_slice(&self.objects))?;
        let lights =
            LightList::build_visible(scene, transforms, visible, self.lights.offsets.clone());
        ctx.write_buffer(
            &mut self.buffers[TRI_LIGHT],
            0,
            bytemuck::cast_slice(&lights.triangle_light),
        )?;
        let bytes: &[u8] = bytemuck::cast_slice(&lights.lights);
        if bytes.len() as u64 > self.buffers[LIGHTS].size() {
            self.buffers[LIGHTS] = upload(ctx, "lights", bytes)?;
        } else if !bytes.is_empty() {
            ctx.write_buffer(&mut self.buffers[LIGHTS], 0, bytes)?;
        }
        self.lights = lights;
        self.bind_group.rewrite(&bindings_of(&self.gpu_scene, &self.buffers))
    }

    /// Sets the faces the raster culls per instance (`raster_cull` in `objects.glsl`: 0 none, 1
    /// back faces, 2 front faces; [`crate::raster::cull_modes`]), writing only when they changed.
    pub fn set_raster_cull(
        &mut self,
        ctx: &GpuContext,
        cull: &[shadel_rg::FaceCull],
    ) -> Result<(), GpuError> {
        let words: Vec<u32> = cull.iter().map(|c| crate::raster::cull_word(*c)).collect();
        if words.len() != self.raster_cull.len() {
            return Err(GpuError::Invalid(format!(
                "{} cull modes for {} instances",
                words.len(),
                self.raster_cull.len()
            )));
        }
        if words != self.raster_cull {
            ctx.write_buffer(&mut self.buffers[RASTER_CULL], 0, bytemuck::cast_slice(&words))?;
            self.raster_cull = words;
        }
        Ok(())
    }

    /// Called for a frame in which nothing moved: last frame's transforms become the current
    /// ones (once), so motion vectors of a scene that stopped moving are zero.
    pub fn hold_still(&mut self, ctx: &GpuContext) -> Result<(), GpuError> {
        if !self.prev_is_current {
            self.write_prev_transforms(ctx)?;
            self.prev_is_current = true;
        }
        Ok(())
    }

    /// Writes the objects' transforms as they are now into `prev_transforms`.
    fn write_prev_transforms(&mut self, ctx: &GpuContext) -> Result<(), GpuError> {
        let now: Vec<[[f32; 4]; 4]> = self.objects.iter().map(|o| o.to_world).collect();
        ctx.write_buffer(&mut self.buffers[PREV_TRANSFORMS], 0, bytemuck::cast_slice(&now))
    }

    /// The render graph's external sets: set 1, and set 2 where the Htex tables exist.
    pub fn external_sets(&self) -> Vec<shadel_rg::ExternalSet> {
        let mut sets = vec![self.bind_group.external_set()];
        if let Some(h) = &self.surface {
            sets.push(h.bind_group.external_set());
        }
        sets
    }

    /// Bytes on the GPU, by class.
    pub fn bytes(&self) -> SceneBytes {
        let g = &self.gpu_scene;
        let acceleration = g.blas.iter().map(|b| b.bytes()).sum::<u64>()
            + g.tlas.bytes()
            + g.triangle_perm.size()
            + g.instance_info.size();
        let texture_buffers = self.buffers[TEXTURES].size() + self.buffers[TEXELS].size();
        let textures = if self.has_textures { texture_buffers } else { 0 };
        let geometry = self.buffers.iter().map(Buffer::size).sum::<u64>() - texture_buffers;
        let (mut htex, mut uv) = (0, 0);
        if let Some(t) = &self.surface {
            *(if t.uv { &mut uv } else { &mut htex }) = t.bytes();
        }
        SceneBytes { acceleration, geometry, textures, htex, uv }
    }
}

/// One object's atlas as the os-uv shaders see it. Mirrors `UvObjectInfo` in `objects.glsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuUvObject {
    /// Level-0 width and height.
    pub size: [u32; 4],
    /// First entry of levels 0..7 in the surface table.
    pub table_offset: [u32; 8],
}

const _: () = assert!(std::mem::size_of::<GpuUvObject>() == 48);

/// os-uv's set 2 ([`UV_BINDINGS`]): per object its size and table offsets, per render triangle
/// its UV corners (level-0 texels) and chart, every level's surface table, the shadel owners.
fn upload_uv_tables(ctx: &GpuContext, u: &UvLayout) -> Result<SurfaceTables, GpuError> {
    let (mut infos, mut corners, mut charts, mut table) =
        (Vec::new(), Vec::<[f32; 2]>::new(), Vec::new(), Vec::new());
    for o in &u.objects {
        let mut info =
            GpuUvObject { size: [o.atlas.width, o.atlas.height, 0, 0], table_offset: [0; 8] };
        for (l, t) in o.tables.iter().enumerate() {
            info.table_offset[l] = u32::try_from(table.len())
                .map_err(|_| GpuError::Invalid("the UV surface tables exceed 2³² texels".into()))?;
            table.extend_from_slice(t);
        }
        infos.push(info);
        corners.extend(o.atlas.triangle_uv.iter().flat_map(|t| t.map(|c| c.to_array())));
        charts.extend_from_slice(&o.atlas.triangle_chart);
    }
    if table.len() > UV_TABLE_CHUNK * UV_TABLE_CHUNKS {
        return Err(GpuError::Invalid(format!(
            "the UV layout's surface tables hold {} texels, more than os-uv's {} ({} buffers of {} MiB): lower the texel density",
            table.len(),
            UV_TABLE_CHUNK * UV_TABLE_CHUNKS,
            UV_TABLE_CHUNKS,
            (UV_TABLE_CHUNK * 4) >> 20
        )));
    }
    let owners = shadel_owners(&u.vt_rects(), &u.vt());
    let mut buffers = vec![
        upload(ctx, "uv_objects", bytemuck::cast_slice(&infos))?,
        upload(ctx, "uv_corners", bytemuck::cast_slice(&corners))?,
        upload(ctx, "uv_chart", bytemuck::cast_slice(&charts))?,
    ];
    for c in 0..UV_TABLE_CHUNKS {
        let chunk =
            table.get(c * UV_TABLE_CHUNK..table.len().min((c + 1) * UV_TABLE_CHUNK)).unwrap_or(&[]);
        buffers.push(upload(ctx, &format!("uv_surface{c}"), bytemuck::cast_slice(chunk))?);
    }
    buffers.push(upload(ctx, "shadel_owner", bytemuck::cast_slice(&owners))?);
    debug_assert_eq!(buffers.len(), UV_BINDINGS.len());
    let bindings: Vec<Binding> = buffers.iter().map(Binding::Storage).collect();
    let bind_group =
        BindGroup::new(ctx, "UV atlas tables (set 2)", &bindings)?.with_names(&UV_BINDINGS);
    Ok(SurfaceTables { bind_group, uv: true, buffers })
}

/// Set 1 in binding order (`objects.glsl`): the TLAS and id tables, then the scene buffers.
fn bindings_of<'a>(gpu_scene: &'a GpuScene, buffers: &'a [Buffer]) -> Vec<Binding<'a>> {
    let mut b = vec![
        Binding::Accel(&gpu_scene.tlas),
        Binding::Storage(&gpu_scene.triangle_perm),
        Binding::Storage(&gpu_scene.instance_info),
    ];
    b.extend(buffers.iter().map(Binding::Storage));
    b
}

#[cfg(test)]
mod tests {
    use super::*;
    use shadel_htex::{HalfedgeMesh, MeshOptions};
    use shadel_scene::{generate, normals};

    /// A cube smoothed below 90° keeps its face normals: every Htex corner carries its own
    /// face's normal, its 12 edges are creases and its 6 diagonals are not.
    #[test]
    fn corner_normals_follow_the_render_mesh() {
        let cube = normals::smooth(&generate::cuboid("c", -Vec3::ONE, Vec3::ONE), 60.0);
        let (m, _) = HalfedgeMesh::build(
            &cube.positions,
            &cube.triangles.iter().map(|t| t.to_vec()).collect::<Vec<_>>(),
            &MeshOptions::default(),
        );
        let corners = corner_normals(&m, &cube);
        for f in 0..m.face_count() {
            let src = m.face_source[f] as usize;
            let face = cube.face_normal(src);
            for k in 0..3 {
                assert!((corners[3 * f + k] - face).length() < 1e-6, "face {f}: {corners:?}");
            }
        }
        let table = normal_crease_table(&m, &corners);
        assert_eq!(table.iter().filter(|c| c.is_infinite()).count(), 12);
        assert_eq!(table.iter().filter(|&&c| c == 1.0).count(), 6);
    }
}
