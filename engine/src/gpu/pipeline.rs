//! Compute pipelines with one descriptor set (set 0) and push constants.

use std::sync::{Arc, Mutex};

use ash::vk;

use super::accel::Tlas;
use super::buffer::Buffer;
use shadel_rg::pipeline::{PipelineDesc, PipelineError, PipelineParts};
use shadel_rg::vkutil::DescriptorResource;

use super::context::{GpuContext, GpuError, Shared, VkResultExt};

/// The type of one binding of set 0, in binding order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BindingKind {
    StorageBuffer,
    UniformBuffer,
    AccelerationStructure,
}

impl BindingKind {
    fn vk(self) -> vk::DescriptorType {
        match self {
            BindingKind::StorageBuffer => vk::DescriptorType::STORAGE_BUFFER,
            BindingKind::UniformBuffer => vk::DescriptorType::UNIFORM_BUFFER,
            BindingKind::AccelerationStructure => vk::DescriptorType::ACCELERATION_STRUCTURE_KHR,
        }
    }
}

/// A resource bound to one binding of set 0.
#[derive(Clone, Copy)]
pub enum Binding<'a> {
    Storage(&'a Buffer),
    Uniform(&'a Buffer),
    Accel(&'a Tlas),
}

/// Sets one descriptor pool holds; each [`ComputePipeline::descriptor_set`] call takes one.
const SETS_PER_POOL: u32 = 64;

/// A compute pipeline, its layouts, and a pool for its descriptor sets. Destroyed on drop.
pub struct ComputePipeline {
    shared: Arc<Shared>,
    name: String,
    kinds: Vec<BindingKind>,
    parts: PipelineParts,
    pools: Mutex<(Vec<vk::DescriptorPool>, u32)>,
    push_size: u32,
    /// The shader's `local_size`, from its SPIR-V.
    local_size: [u32; 3],
}

impl Drop for ComputePipeline {
    fn drop(&mut self) {
        let d = &self.shared.device;
        // SAFETY: the objects were created on this live device by this owner, are destroyed once,
        // and the device no longer uses them (the owner waits for its work before it drops).
        unsafe {
            for p in self.pools.get_mut().unwrap().0.drain(..) {
                d.destroy_descriptor_pool(p, None);
            }
        }
        self.parts.destroy(d);
    }
}

impl ComputePipeline {
    /// Creates a pipeline from SPIR-V (entry point `main`) with set 0 laid out as `kinds`,
    /// `push_size` bytes of push constants and specialization constants `spec` (ids 0, 1, …).
    pub fn new(
        ctx: &GpuContext,
        name: &str,
        spirv: &[u8],
        kinds: &[BindingKind],
        push_size: u32,
        spec: &[(&str, u32)],
    ) -> Result<Self, GpuError> {
        let types: Vec<vk::DescriptorType> = kinds.iter().map(|k| k.vk()).collect();
        let local_size = shadel_rg::reflect::local_size(spirv)
            .map_err(|reason| GpuError::Spirv { name: name.into(), reason })?
            .unwrap_or([1, 1, 1]);
        let desc = PipelineDesc {
            name,
            spirv,
            raster: None,
            entry: "main",
            bindings: &types,
            binding_names: &[],
            extra_sets: &[],
            push_size,
            spec,
            shader: name,
        };
        let parts = PipelineParts::create(&ctx.shared.device, ctx.shared.pipeline_cache, &desc)
            .map_err(|e| match e {
                PipelineError::Spirv { name, reason } => GpuError::Spirv { name, reason },
                PipelineError::Vk { call, result, .. } => GpuError::Vk { call, result },
                e @ (PipelineError::Binding { .. } | PipelineError::SpecConstant { .. }) => {
                    GpuError::Invalid(e.to_string())
                }
            })?;
        ctx.name_object(parts.pipeline, name);
        Ok(ComputePipeline {
            shared: ctx.shared.clone(),
            name: name.to_string(),
            kinds: kinds.to_vec(),
            parts,
            pools: Mutex::new((Vec::new(), 0)),
            push_size,
            local_size,
        })
    }

    /// The workgroups that cover `threads` invocations at the shader's own `local_size`.
    pub fn workgroups(&self, threads: [u32; 3]) -> [u32; 3] {
        shadel_rg::desc::workgroups(threads, self.local_size)
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    fn new_pool(&self) -> Result<vk::DescriptorPool, GpuError> {
        let mut sizes: Vec<vk::DescriptorPoolSize> = Vec::new();
        for k in &self.kinds {
            match sizes.iter_mut().find(|s| s.ty == k.vk()) {
                Some(s) => s.descriptor_count += SETS_PER_POOL,
                None => sizes
                    .push(vk::DescriptorPoolSize { ty: k.vk(), descriptor_count: SETS_PER_POOL }),
            }
        }
        if sizes.is_empty() {
            sizes.push(vk::DescriptorPoolSize {
                ty: vk::DescriptorType::STORAGE_BUFFER,
                descriptor_count: 1,
            });
        }
        // SAFETY: the parent device (or instance) is live and the create info is complete and
        // outlives the call; the new object is owned and destroyed by the value made here.
        unsafe {
            self.shared.device.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default().max_sets(SETS_PER_POOL).pool_sizes(&sizes),
                None,
            )
        }
        .vk("vkCreateDescriptorPool")
    }

    /// Allocates a descriptor set for set 0 and writes `bindings` into it (one per binding, in
    /// order). The set lives as long as the pipeline.
    pub fn descriptor_set(&self, bindings: &[Binding<'_>]) -> Result<vk::DescriptorSet, GpuError> {
        if bindings.len() != self.kinds.len() {
            return Err(GpuError::Invalid(format!(
                "pipeline `{}` has {} bindings, got {}",
                self.name,
                self.kinds.len(),
                bindings.len()
            )));
        }
        for (i, (b, k)) in bindings.iter().zip(&self.kinds).enumerate() {
            let ok = matches!(
                (b, k),
                (Binding::Storage(_), BindingKind::StorageBuffer)
                    | (Binding::Uniform(_), BindingKind::UniformBuffer)
                    | (Binding::Accel(_), BindingKind::AccelerationStructure)
            );
            if !ok {
                return Err(GpuError::Invalid(format!(
                    "pipeline `{}` binding {i} expects {k:?}",
                    self.name
                )));
            }
        }
        let d = &self.shared.device;
        let set = {
            let mut pools = self.pools.lock().unwrap();
            if pools.0.is_empty() || pools.1 == SETS_PER_POOL {
                let p = self.new_pool()?;
                pools.0.push(p);
                pools.1 = 0;
            }
            pools.1 += 1;
            let layouts = [self.parts.set_layout];
            // SAFETY: the parent device (or instance) is live and the create info is complete and
            // outlives the call; the new object is owned and destroyed by the value made here.
            unsafe {
                d.allocate_descriptor_sets(
                    &vk::DescriptorSetAllocateInfo::default()
                        .descriptor_pool(*pools.0.last().unwrap())
                        .set_layouts(&layouts),
                )
            }
            .vk("vkAllocateDescriptorSets")?[0]
        };
        write_set(d, set, bindings);
        Ok(set)
    }

    /// Binds the pipeline and `set`, pushes `push` and dispatches `groups` workgroups.
    pub fn dispatch(
        &self,
        cmd: vk::CommandBuffer,
        set: vk::DescriptorSet,
        push: &[u8],
        groups: [u32; 3],
    ) {
        let d = &self.shared.device;
        assert!(
            push.len() as u32 <= self.push_size,
            "push constants of `{}` exceed its {} bytes",
            self.name,
            self.push_size
        );
        // SAFETY: `cmd` is a recording command buffer of this device (the one `submit_once` or the
        // caller's contract hands in); every handle recorded belongs to this context.
        unsafe {
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, self.parts.pipeline);
            d.cmd_bind_descriptor_sets(
                cmd,
                vk::PipelineBindPoint::COMPUTE,
                self.parts.layout,
                0,
                &[set],
                &[],
            );
            if !push.is_empty() {
                d.cmd_push_constants(
                    cmd,
                    self.parts.layout,
                    vk::ShaderStageFlags::COMPUTE,
                    0,
                    push,
                );
            }
            d.cmd_dispatch(cmd, groups[0], groups[1], groups[2]);
        }
    }
}

/// Writes `bindings` into binding 0, 1, … of `set`.
fn write_set(d: &ash::Device, set: vk::DescriptorSet, bindings: &[Binding<'_>]) {
    let resources: Vec<DescriptorResource> = bindings
        .iter()
        .map(|b| match b {
            Binding::Storage(buf) => DescriptorResource::StorageBuffer(buf.raw()),
            Binding::Uniform(buf) => DescriptorResource::UniformBuffer(buf.raw()),
            Binding::Accel(t) => DescriptorResource::AccelerationStructure(t.raw()),
        })
        .collect();
    // SAFETY: the set's layout was made from the same kinds, and it is not in use.
    unsafe { shadel_rg::vkutil::write_descriptor_set(d, set, &resources) };
}

fn kind_of(b: &Binding<'_>) -> BindingKind {
    match b {
        Binding::Storage(_) => BindingKind::StorageBuffer,
        Binding::Uniform(_) => BindingKind::UniformBuffer,
        Binding::Accel(_) => BindingKind::AccelerationStructure,
    }
}

/// A standalone descriptor set with its own layout and pool: scene data bound as the render
/// graph's external set 1. Destroyed on drop; the resources it names must outlive its use.
pub struct BindGroup {
    shared: Arc<Shared>,
    kinds: Vec<BindingKind>,
    layout: vk::DescriptorSetLayout,
    pool: vk::DescriptorPool,
    set: vk::DescriptorSet,
    /// The shaders' name for each binding ([`BindGroup::with_names`]); empty: not checked.
    names: &'static [&'static str],
}

impl Drop for BindGroup {
    fn drop(&mut self) {
        // SAFETY: the objects were created on this live device by this owner, are destroyed once,
        // and the device no longer uses them (the owner waits for its work before it drops).
        unsafe {
            self.shared.device.destroy_descriptor_pool(self.pool, None);
            self.shared.device.destroy_descriptor_set_layout(self.layout, None);
        }
    }
}

/// The stages a [`BindGroup`]'s bindings are visible to.
const SET_STAGES: vk::ShaderStageFlags = vk::ShaderStageFlags::from_raw(
    vk::ShaderStageFlags::COMPUTE.as_raw()
        | vk::ShaderStageFlags::VERTEX.as_raw()
        | vk::ShaderStageFlags::FRAGMENT.as_raw(),
);

impl BindGroup {
    /// A set whose binding k holds `bindings[k]`, visible to compute shaders and to the raster
    /// nodes' vertex and fragment shaders.
    pub fn new(ctx: &GpuContext, name: &str, bindings: &[Binding<'_>]) -> Result<Self, GpuError> {
        let d = &ctx.shared.device;
        let kinds: Vec<BindingKind> = bindings.iter().map(kind_of).collect();
        let layout_bindings: Vec<vk::DescriptorSetLayoutBinding> = kinds
            .iter()
            .enumerate()
            .map(|(i, k)| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(i as u32)
                    .descriptor_type(k.vk())
                    .descriptor_count(1)
                    .stage_flags(SET_STAGES)
            })
            .collect();
        let mut sizes: Vec<vk::DescriptorPoolSize> = Vec::new();
        for k in &kinds {
            match sizes.iter_mut().find(|s| s.ty == k.vk()) {
                Some(s) => s.descriptor_count += 1,
                None => sizes.push(vk::DescriptorPoolSize { ty: k.vk(), descriptor_count: 1 }),
            }
        }
        // SAFETY: the parent device (or instance) is live and the create info is complete and
        // outlives the call; the new object is owned and destroyed by the value made here.
        unsafe {
            let layout = d
                .create_descriptor_set_layout(
                    &vk::DescriptorSetLayoutCreateInfo::default().bindings(&layout_bindings),
                    None,
                )
                .vk("vkCreateDescriptorSetLayout")?;
            let pool = match d
                .create_descriptor_pool(
                    &vk::DescriptorPoolCreateInfo::default().max_sets(1).pool_sizes(&sizes),
                    None,
                )
                .vk("vkCreateDescriptorPool")
            {
                Ok(p) => p,
                Err(e) => {
                    d.destroy_descriptor_set_layout(layout, None);
                    return Err(e);
                }
            };
            let group = BindGroup {
                shared: ctx.shared.clone(),
                kinds,
                layout,
                pool,
                set: vk::DescriptorSet::null(),
                names: &[],
            };
            let layouts = [layout];
            let set = d
                .allocate_descriptor_sets(
                    &vk::DescriptorSetAllocateInfo::default()
                        .descriptor_pool(pool)
                        .set_layouts(&layouts),
                )
                .vk("vkAllocateDescriptorSets")?[0];
            let mut group = group;
            group.set = set;
            write_set(d, set, bindings);
            ctx.name_object(set, name);
            Ok(group)
        }
    }

    /// Rewrites every binding (same kinds, new resources), e.g. after a TLAS rebuild.
    pub fn rewrite(&self, bindings: &[Binding<'_>]) -> Result<(), GpuError> {
        if bindings.iter().map(kind_of).ne(self.kinds.iter().copied()) {
            return Err(GpuError::Invalid("bind group rewritten with other binding kinds".into()));
        }
        write_set(&self.shared.device, self.set, bindings);
        Ok(())
    }

    pub fn layout(&self) -> vk::DescriptorSetLayout {
        self.layout
    }

    /// Names binding k `names[k]` as the shaders declare it (a block's or a variable's name),
    /// so that pipeline creation checks each shader uses this set's bindings by those names.
    pub fn with_names(mut self, names: &'static [&'static str]) -> Self {
        assert_eq!(names.len(), self.kinds.len(), "one name per binding");
        self.names = names;
        self
    }

    /// This set as an external set of the render graph (layout, set, binding types and names).
    pub fn external_set(&self) -> shadel_rg::ExternalSet {
        shadel_rg::ExternalSet {
            layout: self.layout,
            set: self.set,
            bindings: self.kinds.iter().map(|k| k.vk()).collect(),
            names: self.names.to_vec(),
        }
    }
    pub fn set(&self) -> vk::DescriptorSet {
        self.set
    }
}
