//! The static scene data of the os-htex graph (its external set 1, `objects.glsl`): the
//! acceleration structure, per-object Htex topology and layout, render meshes, materials, lights
//! and the virtual-texture tables.

use ash::vk;
use glam::Mat4;

use crate::accel::{GpuScene, TriangleOrder};
use crate::gpu::{BindGroup, Binding, Buffer, GpuContext, GpuError};
use crate::htex::{BakedLayout, NONE};
use crate::scene::Scene;
use crate::shading::LightList;
use crate::virtual_texture::{shadel_owners, VtGeometry};

/// One object as the shaders see it. Mirrors `ObjectInfo` in `objects.glsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuObjectInfo {
    pub to_world: [[f32; 4]; 4],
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
    pub pad: u32,
    pub level_origin: [[u32; 4]; 4],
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
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuTexture {
    pub offset: u32,
    pub width: u32,
    pub height: u32,
    pub pad: u32,
}

/// Whether a corner map is an odd permutation (the face runs against its source triangle).
fn is_odd(c: [u8; 3]) -> bool {
    !matches!(c, [0, 1, 2] | [1, 2, 0] | [2, 0, 1])
}

/// Everything set 1 binds, and the set itself.
pub struct SceneData {
    pub gpu_scene: GpuScene,
    pub objects: Vec<GpuObjectInfo>,
    pub lights: LightList,
    pub bind_group: BindGroup,
    /// Bound by the bind group, in binding order from binding 3 (objects first, lights 13th).
    buffers: Vec<Buffer>,
}

const OBJECTS: usize = 0;
const LIGHTS: usize = 13;

impl SceneData {
    /// Uploads the scene with instances at `transforms` and the baked layout (one baked object
    /// per instance, in instance order).
    pub fn build(ctx: &GpuContext, scene: &Scene, transforms: &[Mat4], baked: &BakedLayout, vt: &VtGeometry) -> Result<Self, GpuError> {
        if baked.objects.len() != scene.instances.len() {
            return Err(GpuError::Invalid(format!(
                "the layout has {} objects, the scene {} instances: bake the layout from this scene",
                baked.objects.len(),
                scene.instances.len()
            )));
        }
        let mut placed = scene.clone();
        for (inst, t) in placed.instances.iter_mut().zip(transforms) {
            inst.transform = *t;
        }
        let gpu_scene = GpuScene::build(ctx, &placed, TriangleOrder::Morton)?;
        let (mut vert, mut twin, mut edge, mut owner, mut hpos) = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::<[f32; 4]>::new());
        let (mut source_face, mut source_corner, mut face_flip) = (Vec::new(), Vec::new(), Vec::new());
        let (mut rindex, mut rpos, mut tri_material) = (Vec::<u32>::new(), Vec::<[f32; 4]>::new(), Vec::new());
        let mut ruv: Vec<[f32; 2]> = Vec::new();
        let mut objects = Vec::with_capacity(baked.objects.len());
        for (o, (inst, t)) in scene.instances.iter().zip(transforms).enumerate() {
            let b = &baked.objects[o];
            let m = &b.mesh;
            let render = &scene.meshes[inst.mesh as usize];
            if m.source_face.len() != render.triangles.len() {
                return Err(GpuError::Invalid(format!("layout object {o} `{}` does not match the scene's mesh `{}`", b.name, render.name)));
            }
            let l = &b.layout;
            let mut level_origin = [[0u32; 4]; 4];
            for (k, org) in l.level_origin.iter().enumerate().take(8) {
                level_origin[k / 2][2 * (k % 2)] = org[0];
                level_origin[k / 2][2 * (k % 2) + 1] = org[1];
            }
            objects.push(GpuObjectInfo {
                to_world: t.to_cols_array_2d(),
                normal_to_world: t.inverse().transpose().to_cols_array_2d(),
                he_offset: vert.len() as u32,
                vertex_offset: hpos.len() as u32,
                edge_offset: owner.len() as u32,
                source_offset: source_face.len() as u32,
                face_offset: face_flip.len() as u32,
                tri_offset: tri_material.len() as u32,
                rvertex_offset: rpos.len() as u32,
                edge_count: m.edge_count() as u32,
                quad_log2: l.quad_log2,
                levels: l.levels,
                cols: l.cols,
                pad: 0,
                level_origin,
            });
            if l.levels > 8 {
                return Err(GpuError::Invalid(format!("object `{}` has {} levels; at most 8 are supported", b.name, l.levels)));
            }
            vert.extend_from_slice(&m.vert);
            twin.extend_from_slice(&m.twin);
            edge.extend_from_slice(&m.edge);
            owner.extend_from_slice(&m.edge_halfedge);
            hpos.extend(m.positions.iter().map(|p| p.extend(0.0).to_array()));
            source_face.extend_from_slice(&m.source_face);
            source_corner.extend(m.source_corner.iter().map(|c| c[0] as u32 | (c[1] as u32) << 2 | (c[2] as u32) << 4));
            face_flip.extend(m.face_source.iter().map(|&src| {
                let f = m.source_face[src as usize];
                (f != NONE && is_odd(m.source_corner[src as usize])) as u32
            }));
            rindex.extend(render.triangles.iter().flatten());
            rpos.extend(render.positions.iter().map(|p| p.extend(0.0).to_array()));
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
                emission_two_sided: m.emission.extend(if m.double_sided { 1.0 } else { 0.0 }).to_array(),
                textures: [m.base_color_texture.unwrap_or(u32::MAX), m.emission_texture.unwrap_or(u32::MAX), 0, 0],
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
        let owners = shadel_owners(&baked.atlas, vt);
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        // Empty arrays still need a buffer to bind.
        let up = |name: &str, bytes: &[u8]| ctx.upload_buffer(name, storage, if bytes.is_empty() { &[0u8; 16] } else { bytes });
        let buffers = vec![
            up("objects", bytemuck::cast_slice(&objects))?,
            up("he_vert", bytemuck::cast_slice(&vert))?,
            up("he_twin", bytemuck::cast_slice(&twin))?,
            up("he_edge", bytemuck::cast_slice(&edge))?,
            up("edge_owner", bytemuck::cast_slice(&owner))?,
            up("he_positions", bytemuck::cast_slice(&hpos))?,
            up("source_face", bytemuck::cast_slice(&source_face))?,
            up("source_corner", bytemuck::cast_slice(&source_corner))?,
            up("face_flip", bytemuck::cast_slice(&face_flip))?,
            up("render_indices", bytemuck::cast_slice(&rindex))?,
            up("render_positions", bytemuck::cast_slice(&rpos))?,
            up("tri_material", bytemuck::cast_slice(&tri_material))?,
            up("materials", bytemuck::cast_slice(&materials))?,
            up("lights", bytemuck::cast_slice(&lights.lights))?,
            up("shadel_owner", bytemuck::cast_slice(&owners))?,
            up("render_uvs", bytemuck::cast_slice(&ruv))?,
            up("textures", bytemuck::cast_slice(&textures))?,
            up("texels", &texels)?,
        ];
        let bind_group = BindGroup::new(ctx, "os-htex scene", &bindings_of(&gpu_scene, &buffers))?;
        Ok(SceneData { gpu_scene, objects, lights, bind_group, buffers })
    }

    /// Moves the instances to `transforms`: rebuilds the TLAS, updates object transforms and
    /// world-space lights, and rewrites the set. Call between frames (the GPU must be idle).
    pub fn move_instances(&mut self, ctx: &GpuContext, scene: &Scene, transforms: &[Mat4]) -> Result<(), GpuError> {
        self.gpu_scene.move_instances(ctx, scene, transforms)?;
        for (o, t) in self.objects.iter_mut().zip(transforms) {
            o.to_world = t.to_cols_array_2d();
            o.normal_to_world = t.inverse().transpose().to_cols_array_2d();
        }
        ctx.write_buffer(&mut self.buffers[OBJECTS], 0, bytemuck::cast_slice(&self.objects))?;
        let lights = LightList::build(scene, transforms);
        if lights.lights.len() != self.lights.lights.len() {
            return Err(GpuError::Invalid("the number of emissive triangles changed with the transforms".into()));
        }
        if !lights.lights.is_empty() {
            ctx.write_buffer(&mut self.buffers[LIGHTS], 0, bytemuck::cast_slice(&lights.lights))?;
        }
        self.lights = lights;
        self.bind_group.rewrite(&bindings_of(&self.gpu_scene, &self.buffers))
    }
}

/// Set 1 in binding order (`objects.glsl`): the TLAS and id tables, then the scene buffers.
fn bindings_of<'a>(gpu_scene: &'a GpuScene, buffers: &'a [Buffer]) -> Vec<Binding<'a>> {
    let mut b = vec![Binding::Accel(&gpu_scene.tlas), Binding::Storage(&gpu_scene.triangle_perm), Binding::Storage(&gpu_scene.instance_info)];
    b.extend(buffers.iter().map(Binding::Storage));
    b
}
