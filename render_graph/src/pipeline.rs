//! Pipeline objects (set-0 layout, pipeline layout with push constants, pipeline with
//! specialization constants): the one place that builds them, for the graph's executor and for
//! the engine's standalone passes. Compute pipelines, and the graph's raster pipelines: a vertex
//! and a fragment shader drawing triangles with no attachments and no vertex input.

use std::ffi::CString;

use ash::vk;

/// A compute pipeline and its layouts. Plain handles: call [`PipelineParts::destroy`] once.
#[derive(Clone, Copy, Debug)]
pub struct PipelineParts {
    pub set_layout: vk::DescriptorSetLayout,
    pub layout: vk::PipelineLayout,
    pub pipeline: vk::Pipeline,
}

/// Why a pipeline could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error("`{name}`: invalid SPIR-V: {reason}")]
    Spirv { name: String, reason: String },
    #[error("`{name}`: {call} failed: {result}")]
    Vk { name: String, call: &'static str, result: vk::Result },
    /// A node sets a specialization constant its shader does not declare.
    #[error("`{name}` sets the specialization constant `{constant}`, which its shader `{shader}` does not declare (it declares: {declared})")]
    SpecConstant { name: String, shader: String, constant: String, declared: String },
    /// The bindings a node (or pass) declares disagree with what its shader uses.
    #[error("`{name}` and its shader `{shader}` disagree on set {set}, binding {binding}: {declared}, but the shader {found}")]
    Binding {
        name: String,
        shader: String,
        set: u32,
        binding: u32,
        declared: String,
        found: String,
    },
}

/// What makes a pipeline a raster one: its fragment shader and the render area.
#[derive(Clone, Copy, Debug)]
pub struct RasterDesc<'a> {
    pub fragment: &'a [u8],
    /// The fragment shader's name, for error messages.
    pub fragment_shader: &'a str,
    pub extent: [u32; 2],
}

/// A descriptor set beyond set 0 whose layout the caller owns.
#[derive(Clone, Copy, Debug)]
pub struct ExtraSet<'a> {
    pub layout: vk::DescriptorSetLayout,
    /// The descriptor type of each binding.
    pub types: &'a [vk::DescriptorType],
    /// The shader-side name of each binding (a block's or a variable's, exactly); empty: not
    /// checked.
    pub names: &'a [&'a str],
}

/// Whether a shader's name for a binding (its block's or variable's, as reflected) names the
/// graph resource bound there: equal once case, spaces and underscores are dropped (`page
/// table` ↔ `PageTable`), and a resource's previous-frame version `x.history` is the shader's
/// `PrevX`. A shader that uses a resource under another name fails pipeline creation, so two
/// buffers of one type bound the wrong way round cannot pass unnoticed.
///
/// ```
/// use shadel_rg::pipeline::binding_name_matches;
/// assert!(binding_name_matches("page table", "PageTable"));
/// assert!(binding_name_matches("reservoirs.history", "PrevReservoirs"));
/// assert!(!binding_name_matches("reservoirs", "PrevReservoirs"));
/// ```
pub fn binding_name_matches(resource: &str, shader: &str) -> bool {
    let squash = |s: &str| -> String {
        s.chars().filter(char::is_ascii_alphanumeric).map(|c| c.to_ascii_lowercase()).collect()
    };
    match resource.strip_suffix(".history") {
        Some(base) => squash(shader) == format!("prev{}", squash(base)),
        None => squash(shader) == squash(resource),
    }
}

/// What a pipeline is made of.
#[derive(Clone, Copy, Debug)]
pub struct PipelineDesc<'a> {
    pub name: &'a str,
    /// The compute shader, or the vertex shader of a raster pipeline.
    pub spirv: &'a [u8],
    /// Set for a raster pipeline (the `spirv` is then its vertex shader).
    pub raster: Option<RasterDesc<'a>>,
    pub entry: &'a str,
    /// Set 0: one binding of each type, in order.
    pub bindings: &'a [vk::DescriptorType],
    /// The graph resource each binding of set 0 holds, checked against the shader's name for
    /// it ([`binding_name_matches`]); empty: not checked.
    pub binding_names: &'a [&'a str],
    /// Sets 1, 2, …: layouts owned by the caller.
    pub extra_sets: &'a [ExtraSet<'a>],
    /// The shader's name, for error messages.
    pub shader: &'a str,
    pub push_size: u32,
    /// Specialization constants by the shader's name (see [`spec_entries`]).
    pub spec: &'a [(&'a str, u32)],
}

impl PipelineDesc<'_> {
    /// The stages that see set 0 and the push constants.
    pub fn stages(&self) -> vk::ShaderStageFlags {
        match self.raster {
            Some(_) => vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
            None => vk::ShaderStageFlags::COMPUTE,
        }
    }
}

impl PipelineParts {
    /// Creates the pipeline `desc` describes through `cache` (may be null). Nothing leaks on
    /// failure.
    pub fn create(
        device: &ash::Device,
        cache: vk::PipelineCache,
        desc: &PipelineDesc<'_>,
    ) -> Result<Self, PipelineError> {
        let PipelineDesc { name, spirv, entry, bindings, extra_sets, push_size, .. } = *desc;
        check_bindings(desc)?;
        let (entries, spec_bytes) = spec_entries(desc)?;
        let read = |spirv: &[u8]| {
            ash::util::read_spv(&mut std::io::Cursor::new(spirv))
                .map_err(|e| PipelineError::Spirv { name: name.into(), reason: e.to_string() })
        };
        let words = read(spirv)?;
        let fragment_words = desc.raster.map(|r| read(r.fragment)).transpose()?;
        let vkerr = |call: &'static str| {
            move |result| PipelineError::Vk { name: name.into(), call, result }
        };
        let stages = desc.stages();
        let layout_bindings: Vec<vk::DescriptorSetLayoutBinding> = bindings
            .iter()
            .enumerate()
            .map(|(i, t)| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(i as u32)
                    .descriptor_type(*t)
                    .descriptor_count(1)
                    .stage_flags(stages)
            })
            .collect();
        let entry = CString::new(entry).map_err(|_| PipelineError::Spirv {
            name: name.into(),
            reason: "entry point contains NUL".into(),
        })?;
        let mut parts = PipelineParts {
            set_layout: vk::DescriptorSetLayout::null(),
            layout: vk::PipelineLayout::null(),
            pipeline: vk::Pipeline::null(),
        };
        // SAFETY: every create call gets valid, fully initialised info structs; on any failure the
        // objects made so far are destroyed before returning.
        let result = unsafe {
            (|| {
                parts.set_layout = device
                    .create_descriptor_set_layout(
                        &vk::DescriptorSetLayoutCreateInfo::default().bindings(&layout_bindings),
                        None,
                    )
                    .map_err(vkerr("vkCreateDescriptorSetLayout"))?;
                let ranges = [vk::PushConstantRange::default().stage_flags(stages).size(push_size)];
                let set_layouts: Vec<vk::DescriptorSetLayout> = std::iter::once(parts.set_layout)
                    .chain(extra_sets.iter().map(|x| x.layout))
                    .collect();
                let mut li = vk::PipelineLayoutCreateInfo::default().set_layouts(&set_layouts);
                if push_size > 0 {
                    li = li.push_constant_ranges(&ranges);
                }
                parts.layout = device
                    .create_pipeline_layout(&li, None)
                    .map_err(vkerr("vkCreatePipelineLayout"))?;
                let spec_info =
                    vk::SpecializationInfo::default().map_entries(&entries).data(&spec_bytes);
                let module = device
                    .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&words), None)
                    .map_err(vkerr("vkCreateShaderModule"))?;
                let stage = |stage, module| {
                    vk::PipelineShaderStageCreateInfo::default()
                        .stage(stage)
                        .module(module)
                        .name(&entry)
                        .specialization_info(&spec_info)
                };
                let made = match (desc.raster, &fragment_words) {
                    (Some(r), Some(fw)) => match device
                        .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(fw), None)
                    {
                        Ok(fragment) => {
                            let made = create_raster(
                                device,
                                cache,
                                parts.layout,
                                r.extent,
                                [
                                    stage(vk::ShaderStageFlags::VERTEX, module),
                                    stage(vk::ShaderStageFlags::FRAGMENT, fragment),
                                ],
                            );
                            device.destroy_shader_module(fragment, None);
                            made.map_err(vkerr("vkCreateGraphicsPipelines"))
                        }
                        Err(e) => Err(vkerr("vkCreateShaderModule")(e)),
                    },
                    _ => {
                        let info = [vk::ComputePipelineCreateInfo::default()
                            .stage(stage(vk::ShaderStageFlags::COMPUTE, module))
                            .layout(parts.layout)];
                        device
                            .create_compute_pipelines(cache, &info, None)
                            .map(|p| p[0])
                            .map_err(|(_, r)| vkerr("vkCreateComputePipelines")(r))
                    }
                };
                device.destroy_shader_module(module, None);
                parts.pipeline = made?;
                Ok(())
            })()
        };
        match result {
            Ok(()) => Ok(parts),
            Err(e) => {
                parts.destroy(device);
                Err(e)
            }
        }
    }

    /// Destroys the pipeline and its layouts (null handles are skipped).
    pub fn destroy(&self, device: &ash::Device) {
        // SAFETY: the caller no longer uses these handles; destroying null handles is valid.
        unsafe {
            device.destroy_pipeline(self.pipeline, None);
            device.destroy_pipeline_layout(self.layout, None);
            device.destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}

/// A triangle-list pipeline with no vertex input, one sample and no attachments (dynamic
/// rendering): its fragment shader's storage writes are its only output. The cull mode is dynamic
/// state, set per draw by the executor (`RasterDraw`).
///
/// # Safety
/// `layout` and the stages' modules are valid.
unsafe fn create_raster(
    device: &ash::Device,
    cache: vk::PipelineCache,
    layout: vk::PipelineLayout,
    extent: [u32; 2],
    stages: [vk::PipelineShaderStageCreateInfo<'_>; 2],
) -> Result<vk::Pipeline, vk::Result> {
    let vertex_input = vk::PipelineVertexInputStateCreateInfo::default();
    let assembly = vk::PipelineInputAssemblyStateCreateInfo::default()
        .topology(vk::PrimitiveTopology::TRIANGLE_LIST);
    let viewports = [vk::Viewport {
        x: 0.0,
        y: 0.0,
        width: extent[0] as f32,
        height: extent[1] as f32,
        min_depth: 0.0,
        max_depth: 1.0,
    }];
    let scissors = [vk::Rect2D {
        offset: vk::Offset2D::default(),
        extent: vk::Extent2D { width: extent[0], height: extent[1] },
    }];
    let viewport =
        vk::PipelineViewportStateCreateInfo::default().viewports(&viewports).scissors(&scissors);
    let raster = vk::PipelineRasterizationStateCreateInfo::default()
        .polygon_mode(vk::PolygonMode::FILL)
        .cull_mode(vk::CullModeFlags::NONE)
        .front_face(vk::FrontFace::COUNTER_CLOCKWISE)
        .line_width(1.0);
    let multisample = vk::PipelineMultisampleStateCreateInfo::default()
        .rasterization_samples(vk::SampleCountFlags::TYPE_1);
    let blend = vk::PipelineColorBlendStateCreateInfo::default();
    let dynamic = vk::PipelineDynamicStateCreateInfo::default()
        .dynamic_states(&[vk::DynamicState::CULL_MODE]);
    let mut rendering = vk::PipelineRenderingCreateInfo::default();
    let info = [vk::GraphicsPipelineCreateInfo::default()
        .stages(&stages)
        .vertex_input_state(&vertex_input)
        .input_assembly_state(&assembly)
        .viewport_state(&viewport)
        .rasterization_state(&raster)
        .multisample_state(&multisample)
        .color_blend_state(&blend)
        .dynamic_state(&dynamic)
        .layout(layout)
        .push_next(&mut rendering)];
    device.create_graphics_pipelines(cache, &info, None).map(|p| p[0]).map_err(|(_, r)| r)
}

fn type_name(t: vk::DescriptorType) -> &'static str {
    match t {
        vk::DescriptorType::STORAGE_BUFFER => "a storage buffer",
        vk::DescriptorType::UNIFORM_BUFFER => "a uniform buffer",
        vk::DescriptorType::STORAGE_IMAGE => "a storage image",
        vk::DescriptorType::ACCELERATION_STRUCTURE_KHR => "an acceleration structure",
        vk::DescriptorType::COMBINED_IMAGE_SAMPLER => "a combined image sampler",
        _ => "another descriptor type",
    }
}

/// The specialization map of a pipeline: each `(name, value)` of `desc.spec` at the
/// `constant_id` its shaders (the compute shader, or a raster pipeline's two) declare for that
/// name, so that constants are matched by name, never by position. Empty SPIR-V (layout-only
/// tests) takes the values at ids 0, 1, … in order.
pub fn spec_entries(
    desc: &PipelineDesc<'_>,
) -> Result<(Vec<vk::SpecializationMapEntry>, Vec<u8>), PipelineError> {
    let reflect = |spirv: &[u8]| {
        crate::reflect::spec_constants(spirv).map_err(|reason| PipelineError::Spirv {
            name: desc.name.into(),
            reason: format!("cannot reflect specialization constants: {reason}"),
        })
    };
    let mut declared =
        if desc.spirv.is_empty() { Default::default() } else { reflect(desc.spirv)? };
    if let Some(r) = desc.raster {
        declared.extend(reflect(r.fragment)?);
    }
    let mut entries = Vec::with_capacity(desc.spec.len());
    let mut bytes = Vec::with_capacity(4 * desc.spec.len());
    for (i, (constant, value)) in desc.spec.iter().enumerate() {
        let constant_id = match declared.get(*constant) {
            Some(c) => c.id,
            None if desc.spirv.is_empty() => i as u32,
            None => {
                return Err(PipelineError::SpecConstant {
                    name: desc.name.into(),
                    shader: desc.shader.into(),
                    constant: constant.to_string(),
                    declared: match declared.keys().cloned().collect::<Vec<_>>().join(", ") {
                        none if none.is_empty() => "none".into(),
                        names => names,
                    },
                })
            }
        };
        entries.push(vk::SpecializationMapEntry { constant_id, offset: 4 * i as u32, size: 4 });
        bytes.extend_from_slice(&value.to_ne_bytes());
    }
    Ok((entries, bytes))
}

/// Checks the declared bindings against the SPIR-V's own (reflected): set 0 must match binding
/// for binding (a node's declared uses are its whole set 0); sets 1, 2, … must provide every
/// binding the shader uses, with its type. Empty SPIR-V (layout-only tests) is not checked.
pub fn check_bindings(desc: &PipelineDesc<'_>) -> Result<(), PipelineError> {
    if desc.spirv.is_empty() {
        return Ok(());
    }
    let reflect = |spirv| {
        crate::reflect::descriptor_bindings(spirv).map_err(|reason| PipelineError::Spirv {
            name: desc.name.into(),
            reason: format!("cannot reflect descriptor bindings: {reason}"),
        })
    };
    // A raster pipeline's stages share the layout: what either uses must be there.
    let mut flat = reflect(desc.spirv)?;
    if let Some(r) = desc.raster {
        flat.extend(reflect(r.fragment)?);
    }
    let mut reflected: std::collections::BTreeMap<
        u32,
        std::collections::BTreeMap<u32, crate::reflect::ReflectedBinding>,
    > = Default::default();
    for ((set, b), info) in flat {
        reflected.entry(set).or_default().insert(b, info);
    }
    let mismatch =
        |set: u32, binding: u32, declared: String, found: String| PipelineError::Binding {
            name: desc.name.into(),
            shader: desc.shader.into(),
            set,
            binding,
            declared,
            found,
        };
    let shader_set = |s: u32| reflected.get(&s).cloned().unwrap_or_default();
    let what = |set: u32, b: u32| {
        if set == 0 {
            desc.binding_names.get(b as usize).map(|n| format!(" `{n}`")).unwrap_or_default()
        } else {
            String::new()
        }
    };
    // Set 0: exactly the declared bindings.
    let set0 = shader_set(0);
    for (i, t) in desc.bindings.iter().enumerate() {
        let b = i as u32;
        match set0.get(&b) {
            None => {
                return Err(mismatch(
                    0,
                    b,
                    format!("it binds {}{}", type_name(*t), what(0, b)),
                    "declares no such binding".into(),
                ))
            }
            Some(info) if info.ty != *t => {
                return Err(mismatch(
                    0,
                    b,
                    format!("it binds {}{}", type_name(*t), what(0, b)),
                    format!("declares {} (`{}`)", type_name(info.ty), info.name),
                ))
            }
            Some(info) => {
                if let Some(resource) = desc.binding_names.get(i) {
                    if !binding_name_matches(resource, &info.name) {
                        return Err(mismatch(
                            0,
                            b,
                            format!("it binds `{resource}`"),
                            format!("names it `{}`", info.name),
                        ));
                    }
                }
            }
        }
    }
    if let Some((&b, info)) = set0.iter().find(|(b, _)| **b as usize >= desc.bindings.len()) {
        return Err(mismatch(
            0,
            b,
            format!("it declares only {} binding(s)", desc.bindings.len()),
            format!("uses `{}` there", info.name),
        ));
    }
    // Sets 1…: everything the shader uses must be there.
    for (&set, bindings) in reflected.iter().filter(|(s, _)| **s > 0) {
        let provided = desc.extra_sets.get(set as usize - 1);
        for (&b, info) in bindings {
            let Some(extra) = provided else {
                return Err(mismatch(
                    set,
                    b,
                    format!("it provides {} set(s) beyond set 0", desc.extra_sets.len()),
                    format!("uses `{}` in set {set}", info.name),
                ));
            };
            match extra.types.get(b as usize) {
                None => {
                    return Err(mismatch(
                        set,
                        b,
                        format!("set {set} has {} binding(s)", extra.types.len()),
                        format!("uses `{}` there", info.name),
                    ))
                }
                Some(t) if *t != info.ty => {
                    return Err(mismatch(
                        set,
                        b,
                        format!("set {set} has {} there", type_name(*t)),
                        format!("declares {} (`{}`)", type_name(info.ty), info.name),
                    ))
                }
                _ => {}
            }
            if let Some(name) = extra.names.get(b as usize) {
                if *name != info.name {
                    return Err(mismatch(
                        set,
                        b,
                        format!("set {set} has `{name}` there"),
                        format!("names it `{}`", info.name),
                    ));
                }
            }
        }
    }
    Ok(())
}
