//! The declarative description: resources, nodes, bindings, dispatch sizes, and the builder
//! that makes versioned handles (writes take `&mut` and bump the version, as in kajiya-rg).

use std::marker::PhantomData;

use ash::vk;

/// Index of a resource in [`Graph::resources`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ResourceId(pub u32);

/// Index of a node in [`Graph::nodes`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeId(pub u32);

/// What a buffer is. `Copy + Hash + Eq`: it doubles as a cache key.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct BufferDesc {
    pub size: u64,
}

/// What a 2D storage image is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ImageDesc {
    pub width: u32,
    pub height: u32,
    pub format: vk::Format,
}

impl ImageDesc {
    /// Bytes per texel of the formats the graph supports.
    pub fn texel_bytes(&self) -> Option<u64> {
        Some(match self.format {
            vk::Format::R32_UINT | vk::Format::R32_SFLOAT | vk::Format::R8G8B8A8_UNORM => 4,
            vk::Format::R32G32_UINT
            | vk::Format::R32G32_SFLOAT
            | vk::Format::R16G16B16A16_SFLOAT => 8,
            vk::Format::R32G32B32A32_UINT | vk::Format::R32G32B32A32_SFLOAT => 16,
            _ => return None,
        })
    }

    /// Size in bytes (an estimate of the allocation; the device may pad).
    pub fn bytes(&self) -> u64 {
        self.width as u64 * self.height as u64 * self.texel_bytes().unwrap_or(16)
    }
}

/// A buffer or an image.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ResourceDesc {
    Buffer(BufferDesc),
    Image(ImageDesc),
}

impl ResourceDesc {
    pub fn bytes(&self) -> u64 {
        match self {
            ResourceDesc::Buffer(b) => b.size,
            ResourceDesc::Image(i) => i.bytes(),
        }
    }
    pub fn kind(&self) -> ResourceKind {
        match self {
            ResourceDesc::Buffer(_) => ResourceKind::Buffer,
            ResourceDesc::Image(_) => ResourceKind::Image,
        }
    }
}

/// Buffer or image, without the description.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ResourceKind {
    Buffer,
    Image,
}

/// How long a resource lives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Lifetime {
    /// Lives within one frame; its memory may alias other transients with disjoint lifetimes.
    Transient,
    /// Lives across frames. With `history`, the graph keeps two copies and ping-pongs them, so
    /// last frame's final contents are readable through [`Graph::history_of`] this frame.
    Persistent { history: bool },
    /// Owned by the engine, which declares the state it is in before the frame and wants it in
    /// after.
    Imported { before: Access, after: Access },
}

/// How a node (or the engine, for imports) uses a resource.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Access {
    /// Read by a compute shader (storage buffer / storage image).
    ShaderRead,
    /// Written by a compute shader, previous contents not needed.
    ShaderWrite,
    /// Read and written by a compute shader (in-place update: reads version v, makes v + 1).
    ShaderReadWrite,
    /// Read as indirect dispatch arguments.
    IndirectRead,
    /// Read or written by transfers, or read by the host (for imports).
    Transfer,
    /// Nothing (an import that is undefined before or unused after).
    None,
}

impl Access {
    pub fn reads(self) -> bool {
        matches!(
            self,
            Access::ShaderRead | Access::ShaderReadWrite | Access::IndirectRead | Access::Transfer
        )
    }
    pub fn writes(self) -> bool {
        matches!(self, Access::ShaderWrite | Access::ShaderReadWrite | Access::Transfer)
    }
}

/// A resource of the graph.
#[derive(Clone, Debug, PartialEq)]
pub struct Resource {
    pub name: String,
    pub desc: ResourceDesc,
    pub lifetime: Lifetime,
    /// For the history view of a persistent resource: the resource it is the history of.
    pub history_of: Option<ResourceId>,
}

/// One use of a resource by a node: which version it reads (versions count writes: version 0 is
/// the contents at the start of the frame) and the access. A writing access produces
/// `version + 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Use {
    pub resource: ResourceId,
    pub version: u32,
    pub access: Access,
}

/// How many workgroups a node dispatches.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Dispatch {
    /// This many workgroups.
    Fixed([u32; 3]),
    /// One invocation per item of a grid this size (pixels, say): as many workgroups as cover it
    /// at the shader's own `local_size`, read from its SPIR-V, so that the workgroup size is
    /// written once, in the shader.
    Threads([u32; 3]),
    /// Enough `local`-sized workgroups to cover an image's extent or a buffer's element count
    /// (`size / element_bytes` along x).
    FromExtent { resource: ResourceId, local: [u32; 2], element_bytes: u32 },
    /// `VkDispatchIndirectCommand` at `offset` in a buffer an earlier node writes (the node must
    /// also list it with [`Access::IndirectRead`]).
    Indirect { buffer: ResourceId, offset: u64 },
    /// A raster node (one with a [`Node::fragment`] shader): one draw of `vertices` vertices as a
    /// triangle list over an `extent`-sized render area with no attachments. The vertex shader
    /// pulls its data from storage buffers and the fragment shader writes its results to them
    /// (a visibility buffer by 64-bit atomics, say), so the graph tracks buffers only.
    Draw { vertices: u32, extent: [u32; 2] },
    /// A raster node whose one draw takes its `VkDrawIndirectCommand` at `offset` in a buffer an
    /// earlier node writes (the node must also list it with [`Access::IndirectRead`]).
    DrawIndirect { buffer: ResourceId, offset: u64, extent: [u32; 2] },
}

/// The workgroups of size `local` that cover `threads` invocations along each axis (what
/// [`Dispatch::Threads`] dispatches).
///
/// ```
/// assert_eq!(shadel_rg::desc::workgroups([65, 8, 1], [8, 8, 1]), [9, 1, 1]);
/// ```
pub fn workgroups(threads: [u32; 3], local: [u32; 3]) -> [u32; 3] {
    [0, 1, 2].map(|i| threads[i].div_ceil(local[i].max(1)))
}

impl Dispatch {
    /// The buffer it reads its arguments from, if indirect.
    pub fn indirect_buffer(&self) -> Option<ResourceId> {
        match *self {
            Dispatch::Indirect { buffer, .. } | Dispatch::DrawIndirect { buffer, .. } => {
                Some(buffer)
            }
            _ => None,
        }
    }

    /// The render area of a draw; None for a dispatch.
    pub fn draw_extent(&self) -> Option<[u32; 2]> {
        match *self {
            Dispatch::Draw { extent, .. } | Dispatch::DrawIndirect { extent, .. } => Some(extent),
            _ => None,
        }
    }
}

/// A compute shader: a name (for errors, labels and caches) and its SPIR-V.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Shader {
    pub name: &'static str,
    pub spirv: &'static [u8],
}

/// A compute node, or a raster node when it has a fragment shader.
#[derive(Clone, Debug, PartialEq)]
pub struct Node {
    pub name: String,
    /// The compute shader, or a raster node's vertex shader.
    pub shader: Shader,
    /// A raster node's fragment shader (its dispatch is [`Dispatch::Draw`]). Both shaders share
    /// set 0, the push constants and the specialization constants.
    pub fragment: Option<Shader>,
    pub entry_point: String,
    /// Specialization constants by the shader's name for them (its `constant_id` is found by
    /// reflection when the pipeline is made); a float constant's value is its bits.
    pub spec_constants: Vec<(String, u32)>,
    pub push_constants: Vec<u8>,
    /// Descriptor bindings of set 0, in binding order (indirect-argument reads are not bound).
    pub uses: Vec<Use>,
    pub dispatch: Dispatch,
    /// Runs only when the compile features contain this name.
    pub feature: Option<String>,
    /// Binds the engine's external descriptor sets (scene data the graph does not own, such as
    /// acceleration structures) as sets 1, 2, ….
    pub external: bool,
    /// The part of the frame the node belongs to ([`crate::Timing::Phases`] times runs of nodes
    /// by it; [`crate::FrameTimings::phases`] sums by it). None: [`DEFAULT_PHASE`].
    pub phase: Option<String>,
}

/// The phase of a node that declares none.
pub const DEFAULT_PHASE: &str = "frame";

impl Node {
    /// The phase the node declared ([`DEFAULT_PHASE`] when none).
    pub fn phase(&self) -> &str {
        self.phase.as_deref().unwrap_or(DEFAULT_PHASE)
    }

    /// The uses that become descriptor bindings (everything but indirect-argument reads).
    pub fn bound_uses(&self) -> impl Iterator<Item = &Use> {
        self.uses.iter().filter(|u| u.access != Access::IndirectRead)
    }

    /// The shader stages that see its bindings and push constants.
    pub fn shader_stages(&self) -> vk::ShaderStageFlags {
        match self.fragment {
            Some(_) => vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
            None => vk::ShaderStageFlags::COMPUTE,
        }
    }

    /// The pipeline stages its shader accesses happen in (for barriers).
    pub fn pipeline_stages(&self) -> vk::PipelineStageFlags2 {
        match self.fragment {
            Some(_) => {
                vk::PipelineStageFlags2::VERTEX_SHADER | vk::PipelineStageFlags2::FRAGMENT_SHADER
            }
            None => vk::PipelineStageFlags2::COMPUTE_SHADER,
        }
    }
}

/// A whole graph: data, nothing more. Build it with [`GraphBuilder`], load it from a file with
/// the `file` module (TOML), or write the fields directly.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Graph {
    pub resources: Vec<Resource>,
    pub nodes: Vec<Node>,
    /// Resource versions the frame must produce (images the engine reads, readback buffers).
    pub outputs: Vec<(ResourceId, u32)>,
}

impl Graph {
    /// The history view (last frame's contents) of a persistent resource, if it has one.
    pub fn history_of(&self, r: ResourceId) -> Option<ResourceId> {
        self.resources.iter().position(|x| x.history_of == Some(r)).map(|i| ResourceId(i as u32))
    }

    pub fn resource(&self, r: ResourceId) -> &Resource {
        &self.resources[r.0 as usize]
    }

    pub fn node(&self, n: NodeId) -> &Node {
        &self.nodes[n.0 as usize]
    }
}

/// Marker types for typed handles.
#[derive(Clone, Copy, Debug)]
pub enum BufferMarker {}
#[derive(Clone, Copy, Debug)]
pub enum ImageMarker {}

/// A typed handle to one version of a resource. Reading takes `&Handle`; writing takes
/// `&mut Handle` and bumps the version, so a later read sees the write.
#[derive(Debug)]
pub struct Handle<T> {
    pub id: ResourceId,
    pub version: u32,
    _marker: PhantomData<T>,
}

/// Handle to a buffer.
pub type BufferHandle = Handle<BufferMarker>;
/// Handle to an image.
pub type ImageHandle = Handle<ImageMarker>;

impl<T> Handle<T> {
    fn new(id: ResourceId) -> Self {
        Handle { id, version: 0, _marker: PhantomData }
    }
}

/// Builds a [`Graph`] in code.
///
/// ```
/// use shadel_rg::*;
/// static SPIRV: [u8; 0] = [];
/// let shader = Shader { name: "fill", spirv: &SPIRV };
/// let mut g = GraphBuilder::new();
/// let mut values = g.buffer("values", BufferDesc { size: 1024 }, Lifetime::Transient);
/// g.node("fill", shader).write(&mut values).dispatch(Dispatch::Fixed([4, 1, 1]));
/// g.output(&values);
/// let graph = g.build();
/// assert_eq!(graph.nodes[0].uses[0].version, 0);
/// assert_eq!(graph.outputs, vec![(values.id, 1)]);
/// ```
#[derive(Default)]
pub struct GraphBuilder {
    graph: Graph,
}

/// A node being declared; finished when dropped (or by [`NodeBuilder::dispatch`]).
pub struct NodeBuilder<'g> {
    graph: &'g mut Graph,
    node: usize,
}

impl GraphBuilder {
    pub fn new() -> Self {
        Self::default()
    }

    fn resource(&mut self, name: &str, desc: ResourceDesc, lifetime: Lifetime) -> ResourceId {
        let id = ResourceId(self.graph.resources.len() as u32);
        self.graph.resources.push(Resource { name: name.into(), desc, lifetime, history_of: None });
        if lifetime == (Lifetime::Persistent { history: true }) {
            self.graph.resources.push(Resource {
                name: format!("{name}.history"),
                desc,
                lifetime: Lifetime::Persistent { history: false },
                history_of: Some(id),
            });
        }
        id
    }

    /// Declares a buffer.
    pub fn buffer(&mut self, name: &str, desc: BufferDesc, lifetime: Lifetime) -> BufferHandle {
        Handle::new(self.resource(name, ResourceDesc::Buffer(desc), lifetime))
    }

    /// Declares a storage image.
    pub fn image(&mut self, name: &str, desc: ImageDesc, lifetime: Lifetime) -> ImageHandle {
        Handle::new(self.resource(name, ResourceDesc::Image(desc), lifetime))
    }

    /// The read-only view of last frame's contents of a persistent resource declared with
    /// `history: true`.
    pub fn history<T>(&self, h: &Handle<T>) -> Option<Handle<T>> {
        self.graph.history_of(h.id).map(Handle::new)
    }

    /// Starts a node running `shader`.
    pub fn node(&mut self, name: &str, shader: Shader) -> NodeBuilder<'_> {
        self.graph.nodes.push(Node {
            name: name.into(),
            shader,
            fragment: None,
            entry_point: "main".into(),
            spec_constants: Vec::new(),
            push_constants: Vec::new(),
            uses: Vec::new(),
            dispatch: Dispatch::Fixed([1, 1, 1]),
            feature: None,
            external: false,
            phase: None,
        });
        let node = self.graph.nodes.len() - 1;
        NodeBuilder { graph: &mut self.graph, node }
    }

    /// Marks the current version of `h` as something the frame must produce.
    pub fn output<T>(&mut self, h: &Handle<T>) {
        self.graph.outputs.push((h.id, h.version));
    }

    pub fn build(self) -> Graph {
        self.graph
    }
}

impl NodeBuilder<'_> {
    fn push(&mut self, id: ResourceId, version: u32, access: Access) {
        self.graph.nodes[self.node].uses.push(Use { resource: id, version, access });
    }

    /// Binds the current version of `h` for reading.
    pub fn read<T>(mut self, h: &Handle<T>) -> Self {
        self.push(h.id, h.version, Access::ShaderRead);
        self
    }

    /// Binds `h` for writing; `h` now names the new version.
    pub fn write<T>(mut self, h: &mut Handle<T>) -> Self {
        self.push(h.id, h.version, Access::ShaderWrite);
        h.version += 1;
        self
    }

    /// Binds `h` for an in-place update; `h` now names the new version.
    pub fn read_write<T>(mut self, h: &mut Handle<T>) -> Self {
        self.push(h.id, h.version, Access::ShaderReadWrite);
        h.version += 1;
        self
    }

    /// Sets specialization constants by name, `(NAME, value)` for the shader's
    /// `layout(constant_id = …) const … NAME`; a float's value is its bits (`f32::to_bits`).
    /// A name the shader does not declare fails pipeline creation; a constant left out keeps
    /// the shader's default.
    pub fn spec(self, constants: &[(&str, u32)]) -> Self {
        self.graph.nodes[self.node].spec_constants =
            constants.iter().map(|(n, v)| (n.to_string(), *v)).collect();
        self
    }

    /// Sets push-constant bytes.
    pub fn push_constants(self, bytes: &[u8]) -> Self {
        self.graph.nodes[self.node].push_constants = bytes.to_vec();
        self
    }

    /// Runs the node only when the compile features contain `feature`.
    pub fn feature(self, feature: &str) -> Self {
        self.graph.nodes[self.node].feature = Some(feature.into());
        self
    }

    /// Puts the node in phase `phase` (what [`crate::Timing::Phases`] times it with).
    pub fn phase(self, phase: &str) -> Self {
        self.graph.nodes[self.node].phase = Some(phase.into());
        self
    }

    /// Binds the engine's external descriptor sets as sets 1, 2, ….
    pub fn external(self) -> Self {
        self.graph.nodes[self.node].external = true;
        self
    }

    /// Sets the dispatch size.
    pub fn dispatch(self, dispatch: Dispatch) -> Self {
        self.graph.nodes[self.node].dispatch = dispatch;
        self
    }

    /// Makes it a raster node: `shader` becomes the vertex shader of one draw of `vertices`
    /// vertices (a triangle list) over an `extent`-sized render area, shaded by `fragment`.
    pub fn draw(self, fragment: Shader, vertices: u32, extent: [u32; 2]) -> Self {
        self.graph.nodes[self.node].fragment = Some(fragment);
        self.dispatch(Dispatch::Draw { vertices, extent })
    }

    /// Makes it a raster node like [`NodeBuilder::draw`], drawing the `VkDrawIndirectCommand` at
    /// `offset` in `args` (adds the indirect-argument read).
    pub fn draw_indirect(
        mut self,
        fragment: Shader,
        args: &BufferHandle,
        offset: u64,
        extent: [u32; 2],
    ) -> Self {
        self.push(args.id, args.version, Access::IndirectRead);
        self.graph.nodes[self.node].fragment = Some(fragment);
        self.dispatch(Dispatch::DrawIndirect { buffer: args.id, offset, extent })
    }

    /// Dispatches indirectly from `args` at `offset` (adds the indirect-argument read).
    pub fn dispatch_indirect(mut self, args: &BufferHandle, offset: u64) -> Self {
        self.push(args.id, args.version, Access::IndirectRead);
        self.dispatch(Dispatch::Indirect { buffer: args.id, offset })
    }
}
