//! Execute: owns the physical resources and pipelines of a [`CompiledGraph`] and records a frame
//! into the engine's command buffer, with a debug label per node and timestamps per node or per
//! phase ([`Timing`]).
//!
//! Transients in one aliasing slot share one memory block; a persistent resource with history
//! gets two buffers (or images) that swap roles every frame, so the history view reads last
//! frame's contents. Persistent resources start zeroed. Imported resources are the engine's.

use std::any::Any;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use ash::{ext, vk};
use gpu_allocator::vulkan::{Allocation, Allocator};
use gpu_allocator::MemoryLocation;

use crate::compile::{Barrier, CompiledGraph};
use crate::desc::{Dispatch, Lifetime, ResourceDesc, ResourceId, DEFAULT_PHASE};
use crate::pipeline::{ExtraSet, PipelineDesc, PipelineError, PipelineParts, RasterDesc};
use crate::vkutil::{self, DescriptorResource};

/// What the graph needs of the engine's device.
#[derive(Clone)]
pub struct RgDevice {
    pub device: ash::Device,
    pub allocator: Arc<Mutex<Allocator>>,
    pub debug_utils: Option<ext::debug_utils::Device>,
    pub timestamp_period_ns: f32,
    /// Valid bits of the queue's timestamps (`timestampValidBits`).
    pub timestamp_valid_bits: u32,
    /// Every pipeline is created through it (may be null).
    pub pipeline_cache: vk::PipelineCache,
    /// Keeps the engine's device alive as long as the graph's resources.
    pub keepalive: Arc<dyn Any + Send + Sync>,
}

/// An engine-owned descriptor set. The executor's external sets are bound as sets 1, 2, … of
/// every node marked `external`; `bindings` (the type of each binding) lets pipeline creation
/// check them against what each shader uses.
#[derive(Clone, Debug)]
pub struct ExternalSet {
    pub layout: vk::DescriptorSetLayout,
    pub set: vk::DescriptorSet,
    pub bindings: Vec<vk::DescriptorType>,
    /// The shader-side name of each binding (see [`crate::pipeline::ExtraSet::names`]); empty:
    /// not checked.
    pub names: Vec<&'static str>,
}

/// An engine-owned resource bound to an imported graph resource.
#[derive(Clone, Copy, Debug)]
pub enum Imported {
    Buffer(vk::Buffer),
    Image { image: vk::Image, view: vk::ImageView },
}

/// Errors from creating or running an executor.
#[derive(Debug, thiserror::Error)]
pub enum ExecuteError {
    #[error("{call} failed: {result}")]
    Vk { call: &'static str, result: vk::Result },
    #[error("allocating `{name}`: {source}")]
    Alloc { name: String, source: gpu_allocator::AllocationError },
    #[error("imported resource `{0}` was not provided")]
    MissingImport(String),
    #[error("node `{0}` binds the external set, but none was provided")]
    MissingExternal(String),
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
}

/// Timestamps per node: its start, its end, and one that makes the start resolve on time
/// (see [`Executor::record`]).
const QUERIES_PER_NODE: u32 = 3;

fn vkr<T>(r: Result<T, vk::Result>, call: &'static str) -> Result<T, ExecuteError> {
    r.map_err(|result| ExecuteError::Vk { call, result })
}

/// Which faces a [`RasterDraw`] culls (counter-clockwise in the framebuffer is front).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum FaceCull {
    /// Draw every triangle.
    #[default]
    None,
    /// Drop clockwise triangles.
    Back,
    /// Drop counter-clockwise triangles: the back faces of a mesh placed by a mirroring transform.
    Front,
}

impl FaceCull {
    fn flags(self) -> vk::CullModeFlags {
        match self {
            FaceCull::None => vk::CullModeFlags::NONE,
            FaceCull::Back => vk::CullModeFlags::BACK,
            FaceCull::Front => vk::CullModeFlags::FRONT,
        }
    }
}

/// One draw of a raster node's frame: a run of its declared vertices and the faces it culls. By
/// default a raster node makes one draw of all its vertices, culling nothing;
/// [`Executor::set_draws`] replaces that.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RasterDraw {
    pub first_vertex: u32,
    pub vertex_count: u32,
    pub cull: FaceCull,
}

/// What a raster node's frame draws.
#[derive(Clone, Copy)]
enum Draws<'a> {
    Direct(&'a [RasterDraw]),
    /// One `VkDrawIndirectCommand` at an offset in a buffer, culling nothing.
    Indirect(vk::Buffer, u64),
}

/// GPU milliseconds of one frame, per node (or per phase, see [`Timing`]) in execution order.
///
/// A node's time runs from its start to the next node's start (the last node's to its end), so
/// the node times add up to the frame's. That charges each node with the barrier the next one
/// waits at. On a CPU device (lavapipe) a barrier flushes and waits for the rasterizer's
/// threads, and these waits are a sixth to a half of an object-space frame; timing each node
/// from its own start to its own end would leave them out of every total.
///
/// ```
/// use shadel_rg::FrameTimings;
/// let t = FrameTimings {
///     nodes: vec![("a".into(), 1.5), ("b".into(), 2.0)],
///     phases: vec![("front".into(), 1.5), ("shading".into(), 2.0)],
///     total_ms: 3.5,
///     between_ms: Some(0.25),
/// };
/// assert_eq!(t.nodes.iter().map(|(_, ms)| ms).sum::<f64>(), t.total_ms);
/// assert_eq!(t.phase_ms("front"), 1.5);
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameTimings {
    /// Per node, named as the node, with [`Timing::EveryNode`]; per run of nodes in one phase,
    /// named as the phase, with [`Timing::Phases`]; one entry with [`Timing::Frame`].
    pub nodes: Vec<(String, f64)>,
    /// Per phase the nodes declared ([`crate::Node::phase`]), in the order phases first run:
    /// the sum of its nodes' (or runs') times. Empty with [`Timing::Frame`].
    pub phases: Vec<(String, f64)>,
    /// The first node's start to the last node's end.
    pub total_ms: f64,
    /// The part of `total_ms` between one node's end and the next one's start: barriers and the
    /// device's hand-offs, not any node's own work. Only [`Timing::EveryNode`] measures it.
    pub between_ms: Option<f64>,
}

impl FrameTimings {
    /// Milliseconds of phase `phase` (0 when no node of it ran or the frame was timed whole).
    pub fn phase_ms(&self, phase: &str) -> f64 {
        self.phases.iter().filter(|(p, _)| p == phase).map(|(_, ms)| ms).sum()
    }
}

/// Sums `(phase, ms)` pairs by phase, in the order the phases first appear.
fn sum_by_phase<'a>(parts: impl Iterator<Item = (&'a str, f64)>) -> Vec<(String, f64)> {
    let mut out: Vec<(String, f64)> = Vec::new();
    for (phase, ms) in parts {
        match out.iter_mut().find(|(p, _)| p == phase) {
            Some((_, sum)) => *sum += ms,
            None => out.push((phase.to_string(), ms)),
        }
    }
    out
}

/// What [`Executor::record`] times.
///
/// On lavapipe every timestamp written after a draw joins the rasterizer's bins, so resolving
/// it costs a pass of the rasterizer's threads (0.1–0.4 ms on 2 cores). Timing each node then
/// adds 3–15 % to an object-space frame (15 nodes, 12 after the draw) and next to
/// nothing to a screen-space one (7 nodes): `Phases` keeps that out of frame times that are
/// compared.
///
/// ```
/// use shadel_rg::Timing;
/// assert_eq!(Timing::default(), Timing::EveryNode);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Timing {
    /// Each node: three timestamps per node (its start, its end, and one that makes the start
    /// resolve on time), so [`FrameTimings`] has every node's time and the time between nodes.
    #[default]
    EveryNode,
    /// Runs of consecutive nodes that declared the same phase ([`crate::NodeBuilder::phase`]):
    /// one timestamp where each run starts and one at the end.
    Phases,
    /// The frame as one run: two timestamps.
    Frame,
}

#[derive(Clone, Copy, Default)]
struct Phys {
    buffer: vk::Buffer,
    image: vk::Image,
    view: vk::ImageView,
}

struct NodePipeline {
    parts: PipelineParts,
    /// The compute shader's workgroup size, for [`Dispatch::Threads`].
    local_size: [u32; 3],
    /// One set per frame parity (history buffers swap).
    sets: [vk::DescriptorSet; 2],
}

/// A compiled graph made real on a device.
///
/// Its invariant, which [`Executor::new`]'s contract establishes: every handle it holds (its
/// own buffers, images, memory, pipelines, descriptor pool and sets, query pool, and the
/// imported and external ones) was created on `dev.device` and stays valid as long as the
/// executor lives. The `unsafe` blocks inside rely on it and on the contract of the function
/// they are in.
pub struct Executor {
    dev: RgDevice,
    compiled: CompiledGraph,
    /// `phys[parity][resource]`.
    phys: [Vec<Phys>; 2],
    owned_buffers: Vec<vk::Buffer>,
    owned_images: Vec<(vk::Image, vk::ImageView)>,
    allocations: Vec<Allocation>,
    pipelines: Vec<NodePipeline>,
    pool: vk::DescriptorPool,
    queries: vk::QueryPool,
    frame: u64,
    external: Vec<ExternalSet>,
    /// Per-node push constants set for the next frames (override the graph's).
    push: Vec<Vec<u8>>,
    /// Per-node draws set for the next frames (raster nodes; None: the declared single draw).
    draws: Vec<Option<Vec<RasterDraw>>>,
    /// Resources with contents across frames, zeroed (and images laid out) on the first frame.
    persistent: Vec<ResourceId>,
    /// Whether the persistent resources were initialized (by the warm-up or the first frame).
    initialized: bool,
    /// With [`Timing::Phases`] or [`Timing::Frame`]: where each run of nodes starts (a position
    /// in the order) and its name; the run's timestamp is its index, the end's is the run count.
    /// Empty: every node.
    runs: Vec<(usize, String)>,
    /// With [`Timing::Frame`], the frame is one run and no phases are reported.
    whole_frame: bool,
    /// The runs the last recorded frame was timed by (None: every node) and whether it was timed
    /// whole.
    recorded_runs: Option<(Vec<(usize, String)>, bool)>,
}

impl Drop for Executor {
    fn drop(&mut self) {
        let d = &self.dev.device;
        // SAFETY: every object destroyed here was created on `d` by this executor and is
        // destroyed once; `new`'s contract has the caller drop the executor only after the device
        // finished every command buffer it recorded.
        unsafe {
            for p in &self.pipelines {
                p.parts.destroy(d);
            }
            d.destroy_descriptor_pool(self.pool, None);
            d.destroy_query_pool(self.queries, None);
            for &b in &self.owned_buffers {
                d.destroy_buffer(b, None);
            }
            for &(i, v) in &self.owned_images {
                d.destroy_image_view(v, None);
                d.destroy_image(i, None);
            }
            let mut a = self.dev.allocator.lock().unwrap();
            for al in self.allocations.drain(..) {
                let _ = a.free(al);
            }
        }
    }
}

const BUFFER_USAGE: vk::BufferUsageFlags = vk::BufferUsageFlags::from_raw(
    vk::BufferUsageFlags::STORAGE_BUFFER.as_raw()
        | vk::BufferUsageFlags::INDIRECT_BUFFER.as_raw()
        | vk::BufferUsageFlags::TRANSFER_SRC.as_raw()
        | vk::BufferUsageFlags::TRANSFER_DST.as_raw(),
);
const IMAGE_USAGE: vk::ImageUsageFlags = vk::ImageUsageFlags::from_raw(
    vk::ImageUsageFlags::STORAGE.as_raw()
        | vk::ImageUsageFlags::TRANSFER_SRC.as_raw()
        | vk::ImageUsageFlags::TRANSFER_DST.as_raw(),
);

impl Executor {
    /// Creates every resource the compiled graph allocates and a pipeline per live node.
    /// `imports` binds each imported resource (by name) to an engine resource.
    ///
    /// # Safety
    ///
    /// - `dev.device` is a valid device and `dev.allocator` allocates from it;
    /// - every buffer and image in `imports` and every layout and set in `external` was created on
    ///   that device, matches what the graph declares for it, and outlives the executor;
    /// - the executor is dropped only once the device has finished every command buffer recorded
    ///   with it.
    pub unsafe fn new(
        dev: RgDevice,
        compiled: CompiledGraph,
        imports: &HashMap<String, Imported>,
        external: Vec<ExternalSet>,
    ) -> Result<Self, ExecuteError> {
        let nres = compiled.graph.resources.len();
        let pool_sizes = [
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::STORAGE_BUFFER,
                descriptor_count: 2 * 64 * compiled.order.len().max(1) as u32,
            },
            vk::DescriptorPoolSize {
                ty: vk::DescriptorType::STORAGE_IMAGE,
                descriptor_count: 2 * 64 * compiled.order.len().max(1) as u32,
            },
        ];
        // SAFETY: `dev.device` is valid (this function's contract); the create infos are
        // complete and live across the calls.
        let pool = unsafe {
            dev.device.create_descriptor_pool(
                &vk::DescriptorPoolCreateInfo::default()
                    .max_sets(2 * compiled.order.len().max(1) as u32)
                    .pool_sizes(&pool_sizes),
                None,
            )
        };
        let pool = vkr(pool, "vkCreateDescriptorPool")?;
        // SAFETY: as for the descriptor pool above.
        let queries = unsafe {
            dev.device.create_query_pool(
                &vk::QueryPoolCreateInfo::default()
                    .query_type(vk::QueryType::TIMESTAMP)
                    .query_count(QUERIES_PER_NODE * compiled.order.len().max(1) as u32),
                None,
            )
        };
        let queries = match vkr(queries, "vkCreateQueryPool") {
            Ok(q) => q,
            Err(e) => {
                // SAFETY: the pool was just created on this device and nothing uses it yet.
                unsafe { dev.device.destroy_descriptor_pool(pool, None) };
                return Err(e);
            }
        };
        let push = compiled_push(&compiled);
        let draws = vec![None; compiled.order.len()];
        let mut ex = Executor {
            dev,
            compiled,
            phys: [vec![Phys::default(); nres], vec![Phys::default(); nres]],
            owned_buffers: Vec::new(),
            owned_images: Vec::new(),
            allocations: Vec::new(),
            pipelines: Vec::new(),
            pool,
            queries,
            frame: 0,
            external,
            push,
            draws,
            persistent: Vec::new(),
            initialized: false,
            runs: Vec::new(),
            whole_frame: false,
            recorded_runs: None,
        };
        ex.create_resources(imports)?;
        ex.create_pipelines()?;
        Ok(ex)
    }

    /// Replaces node `name`'s push constants from the next recorded frame on (same size as
    /// declared). Returns false when no live node has that name.
    pub fn set_push_constants(&mut self, name: &str, bytes: &[u8]) -> bool {
        match self.compiled.order.iter().position(|&n| self.compiled.graph.nodes[n].name == name) {
            Some(pos) if self.push[pos].len() == bytes.len() => {
                self.push[pos] = bytes.to_vec();
                true
            }
            _ => false,
        }
    }

    /// Times the next recorded frames as `timing` says ([`Timing::EveryNode`] by default).
    pub fn set_timing(&mut self, timing: Timing) {
        self.runs.clear();
        self.whole_frame = timing == Timing::Frame;
        match timing {
            Timing::EveryNode => {}
            Timing::Frame => self.runs.push((0, DEFAULT_PHASE.to_string())),
            Timing::Phases => {
                for (pos, &n) in self.compiled.order.iter().enumerate() {
                    let p = self.compiled.graph.nodes[n].phase();
                    if self.runs.last().is_none_or(|(_, last)| last != p) {
                        self.runs.push((pos, p.to_string()));
                    }
                }
            }
        }
    }

    /// Replaces raster node `name`'s draws from the next recorded frame on: runs of its declared
    /// vertices, each culling back faces or not (an empty list draws nothing). Returns false,
    /// changing nothing, when no live raster node has that name or a run ends past its vertices.
    ///
    /// ```no_run
    /// # fn f(ex: &mut shadel_rg::Executor) {
    /// use shadel_rg::{FaceCull, RasterDraw};
    /// // Triangles 0–99 as they are, 100–199 without their back faces.
    /// let draws = [RasterDraw { first_vertex: 0, vertex_count: 300, cull: FaceCull::None },
    ///              RasterDraw { first_vertex: 300, vertex_count: 300, cull: FaceCull::Back }];
    /// assert!(ex.set_draws("rasterize", &draws));
    /// # }
    /// ```
    pub fn set_draws(&mut self, name: &str, draws: &[RasterDraw]) -> bool {
        let Some(pos) =
            self.compiled.order.iter().position(|&n| self.compiled.graph.nodes[n].name == name)
        else {
            return false;
        };
        let Dispatch::Draw { vertices, .. } =
            self.compiled.graph.nodes[self.compiled.order[pos]].dispatch
        else {
            return false;
        };
        if draws.iter().any(|d| d.first_vertex as u64 + d.vertex_count as u64 > vertices as u64) {
            return false;
        }
        self.draws[pos] = Some(draws.to_vec());
        true
    }

    /// Replaces the push constants of every live node declared with `bytes.len()` bytes of them
    /// (graphs whose nodes share one per-frame block). Returns how many nodes took them.
    pub fn set_all_push_constants(&mut self, bytes: &[u8]) -> usize {
        let mut n = 0;
        for p in self.push.iter_mut().filter(|p| p.len() == bytes.len()) {
            p.copy_from_slice(bytes);
            n += 1;
        }
        n
    }

    fn allocate(&mut self, name: &str, req: vk::MemoryRequirements) -> Result<usize, ExecuteError> {
        let a = vkutil::allocate(&self.dev.allocator, name, req, MemoryLocation::GpuOnly)
            .map_err(|source| ExecuteError::Alloc { name: name.into(), source })?;
        self.allocations.push(a);
        Ok(self.allocations.len() - 1)
    }

    fn make_object(&mut self, desc: ResourceDesc) -> Result<Phys, ExecuteError> {
        let d = &self.dev.device;
        // SAFETY: creates objects on the executor's device (its invariant) from complete create
        // infos; the caller records each one so that Drop destroys it.
        unsafe {
            Ok(match desc {
                ResourceDesc::Buffer(b) => {
                    let buffer =
                        vkr(vkutil::create_buffer(d, b.size, BUFFER_USAGE), "vkCreateBuffer")?;
                    self.owned_buffers.push(buffer);
                    Phys { buffer, ..Default::default() }
                }
                ResourceDesc::Image(i) => {
                    let info = vk::ImageCreateInfo::default()
                        .image_type(vk::ImageType::TYPE_2D)
                        .format(i.format)
                        .extent(vk::Extent3D { width: i.width, height: i.height, depth: 1 })
                        .mip_levels(1)
                        .array_layers(1)
                        .samples(vk::SampleCountFlags::TYPE_1)
                        .tiling(vk::ImageTiling::OPTIMAL)
                        .usage(IMAGE_USAGE)
                        .initial_layout(vk::ImageLayout::UNDEFINED);
                    let image = vkr(d.create_image(&info, None), "vkCreateImage")?;
                    self.owned_images.push((image, vk::ImageView::null()));
                    Phys { image, ..Default::default() }
                }
            })
        }
    }

    fn bind(&mut self, p: &mut Phys, desc: ResourceDesc, alloc: usize) -> Result<(), ExecuteError> {
        let d = &self.dev.device;
        let a = &self.allocations[alloc];
        // SAFETY: `p`'s object and the allocation's memory belong to the executor's device; the
        // allocation was sized and aligned by this object's requirements and is bound once.
        unsafe {
            match desc {
                ResourceDesc::Buffer(_) => vkr(
                    d.bind_buffer_memory(p.buffer, a.memory(), a.offset()),
                    "vkBindBufferMemory",
                ),
                ResourceDesc::Image(i) => {
                    vkr(d.bind_image_memory(p.image, a.memory(), a.offset()), "vkBindImageMemory")?;
                    let view = vkr(
                        d.create_image_view(
                            &vk::ImageViewCreateInfo::default()
                                .image(p.image)
                                .view_type(vk::ImageViewType::TYPE_2D)
                                .format(i.format)
                                .subresource_range(color_range()),
                            None,
                        ),
                        "vkCreateImageView",
                    )?;
                    p.view = view;
                    if let Some(slot) =
                        self.owned_images.iter_mut().find(|(img, _)| *img == p.image)
                    {
                        slot.1 = view;
                    }
                    Ok(())
                }
            }
        }
    }

    fn requirements(&self, p: &Phys, desc: ResourceDesc) -> vk::MemoryRequirements {
        // SAFETY: `p`'s buffer or image was created on the executor's device (its invariant).
        unsafe {
            match desc {
                ResourceDesc::Buffer(_) => self.dev.device.get_buffer_memory_requirements(p.buffer),
                ResourceDesc::Image(_) => self.dev.device.get_image_memory_requirements(p.image),
            }
        }
    }

    fn create_resources(
        &mut self,
        imports: &HashMap<String, Imported>,
    ) -> Result<(), ExecuteError> {
        let g = self.compiled.graph.clone();
        // Aliasing slots: one memory block for all residents.
        for slot in self.compiled.aliasing.slots.clone() {
            let mut objs = Vec::new();
            let mut req = vk::MemoryRequirements { size: 0, alignment: 1, memory_type_bits: !0 };
            for &(r, _) in &slot.residents {
                let p = self.make_object(g.resources[r].desc)?;
                let q = self.requirements(&p, g.resources[r].desc);
                req.size = req.size.max(q.size);
                req.alignment = req.alignment.max(q.alignment);
                req.memory_type_bits &= q.memory_type_bits;
                objs.push((r, p));
            }
            let alloc = self.allocate(
                &format!("aliasing slot of {}", g.resources[slot.residents[0].0].name),
                req,
            )?;
            for (r, mut p) in objs {
                self.bind(&mut p, g.resources[r].desc, alloc)?;
                self.phys[0][r] = p;
                self.phys[1][r] = p;
            }
        }
        for (r, res) in g.resources.iter().enumerate() {
            match res.lifetime {
                Lifetime::Transient => {}
                Lifetime::Imported { .. } => {
                    let imp = imports
                        .get(&res.name)
                        .ok_or_else(|| ExecuteError::MissingImport(res.name.clone()))?;
                    let p = match *imp {
                        Imported::Buffer(buffer) => Phys { buffer, ..Default::default() },
                        Imported::Image { image, view } => {
                            Phys { image, view, ..Default::default() }
                        }
                    };
                    self.phys[0][r] = p;
                    self.phys[1][r] = p;
                }
                Lifetime::Persistent { .. } if res.history_of.is_some() => {} // made with its owner
                Lifetime::Persistent { .. } if !self.compiled.allocates_id(r) => {} // no live node uses it
                Lifetime::Persistent { history } => {
                    let mut a = self.make_object(res.desc)?;
                    let alloc = self.allocate(&res.name, self.requirements(&a, res.desc))?;
                    self.bind(&mut a, res.desc, alloc)?;
                    self.persistent.push(ResourceId(r as u32));
                    self.phys[0][r] = a;
                    self.phys[1][r] = a;
                    if history {
                        let h =
                            g.history_of(ResourceId(r as u32)).expect("history view").0 as usize;
                        let mut b = self.make_object(res.desc)?;
                        let alloc =
                            self.allocate(&g.resources[h].name, self.requirements(&b, res.desc))?;
                        self.bind(&mut b, res.desc, alloc)?;
                        self.persistent.push(ResourceId(h as u32));
                        // Even frames write `a` and read `b` as history; odd frames swap.
                        self.phys[0][h] = b;
                        self.phys[1][r] = b;
                        self.phys[1][h] = a;
                    }
                }
            }
        }
        Ok(())
    }

    fn create_pipelines(&mut self) -> Result<(), ExecuteError> {
        let d = self.dev.device.clone();
        let external = self.external.clone();
        for (pos, &n) in self.compiled.order.clone().iter().enumerate() {
            let node = self.compiled.graph.nodes[n].clone();
            let types = self.compiled.layouts[pos].clone();
            let extra: Vec<ExtraSet<'_>> = match (node.external, external.is_empty()) {
                (false, _) => Vec::new(),
                (true, false) => external
                    .iter()
                    .map(|x| ExtraSet { layout: x.layout, types: &x.bindings, names: &x.names })
                    .collect(),
                (true, true) => return Err(ExecuteError::MissingExternal(node.name.clone())),
            };
            let names: Vec<String> = node
                .bound_uses()
                .map(|u| self.compiled.graph.resources[u.resource.0 as usize].name.clone())
                .collect();
            let names: Vec<&str> = names.iter().map(String::as_str).collect();
            let spec: Vec<(&str, u32)> =
                node.spec_constants.iter().map(|(n, v)| (n.as_str(), *v)).collect();
            // Compute shaders have one (empty SPIR-V, in layout-only tests, does not).
            let local_size = match node.shader.spirv.is_empty() || node.fragment.is_some() {
                true => [1, 1, 1],
                false => crate::reflect::local_size(node.shader.spirv)
                    .map_err(|reason| PipelineError::Spirv { name: node.name.clone(), reason })?
                    .unwrap_or([1, 1, 1]),
            };
            let parts = PipelineParts::create(
                &d,
                self.dev.pipeline_cache,
                &PipelineDesc {
                    name: &node.name,
                    spirv: node.shader.spirv,
                    raster: match (node.fragment, node.dispatch.draw_extent()) {
                        (Some(f), Some(extent)) => {
                            Some(RasterDesc { fragment: f.spirv, fragment_shader: f.name, extent })
                        }
                        _ => None,
                    },
                    entry: &node.entry_point,
                    bindings: &types,
                    binding_names: &names,
                    extra_sets: &extra,
                    shader: node.shader.name,
                    push_size: node.push_constants.len() as u32,
                    spec: &spec,
                },
            )?;
            // Registered at once, so Drop cleans up whatever fails below.
            self.pipelines.push(NodePipeline {
                parts,
                local_size,
                sets: [vk::DescriptorSet::null(); 2],
            });
            let (set_layout, pipeline) = (parts.set_layout, parts.pipeline);
            // SAFETY: the pool and layout were created on the executor's device; every resource
            // written into the sets is the executor's own or an import `new`'s contract keeps valid.
            unsafe {
                let layouts = [set_layout, set_layout];
                let sets = vkr(
                    d.allocate_descriptor_sets(
                        &vk::DescriptorSetAllocateInfo::default()
                            .descriptor_pool(self.pool)
                            .set_layouts(&layouts),
                    ),
                    "vkAllocateDescriptorSets",
                )?;
                for (parity, &set) in sets.iter().enumerate() {
                    let resources: Vec<DescriptorResource> = node
                        .bound_uses()
                        .zip(&types)
                        .map(|(u, t)| {
                            let p = self.phys[parity][u.resource.0 as usize];
                            if *t == vk::DescriptorType::STORAGE_IMAGE {
                                DescriptorResource::StorageImage(p.view)
                            } else {
                                DescriptorResource::StorageBuffer(p.buffer)
                            }
                        })
                        .collect();
                    vkutil::write_descriptor_set(&d, set, &resources);
                }
                self.pipelines[pos].sets = [sets[0], sets[1]];
                vkutil::name_object(self.dev.debug_utils.as_ref(), pipeline, &node.name);
            }
        }
        Ok(())
    }

    /// The compiled schedule this executor runs.
    pub fn compiled(&self) -> &CompiledGraph {
        &self.compiled
    }

    /// Number of memory allocations the graph made (transient slots and persistent resources).
    pub fn allocation_count(&self) -> usize {
        self.allocations.len()
    }

    /// The buffer currently bound to resource `name` (this frame's copy for persistent ones).
    pub fn buffer(&self, name: &str) -> Option<vk::Buffer> {
        let r = self.compiled.graph.resources.iter().position(|r| r.name == name)?;
        Some(self.phys[(self.frame % 2) as usize][r].buffer).filter(|b| *b != vk::Buffer::null())
    }

    /// # Safety: `cmd` is in the recording state on the executor's device (the contract of
    /// [`Executor::record`] and [`Executor::record_warm_up`], its only callers).
    fn record_barriers(&self, cmd: vk::CommandBuffer, barriers: &[Barrier], parity: usize) {
        if barriers.is_empty() {
            return;
        }
        let mut buffers = Vec::new();
        let mut images = Vec::new();
        for b in barriers {
            let p = self.phys[parity][b.resource.0 as usize];
            match b.layouts {
                Some((old, new)) => images.push(
                    vk::ImageMemoryBarrier2::default()
                        .src_stage_mask(b.src_stage)
                        .src_access_mask(b.src_access)
                        .dst_stage_mask(b.dst_stage)
                        .dst_access_mask(b.dst_access)
                        .old_layout(old)
                        .new_layout(new)
                        .image(p.image)
                        .subresource_range(color_range()),
                ),
                None if p.image != vk::Image::null() => images.push(
                    vk::ImageMemoryBarrier2::default()
                        .src_stage_mask(b.src_stage)
                        .src_access_mask(b.src_access)
                        .dst_stage_mask(b.dst_stage)
                        .dst_access_mask(b.dst_access)
                        .old_layout(vk::ImageLayout::GENERAL)
                        .new_layout(vk::ImageLayout::GENERAL)
                        .image(p.image)
                        .subresource_range(color_range()),
                ),
                None => buffers.push(
                    vk::BufferMemoryBarrier2::default()
                        .src_stage_mask(b.src_stage)
                        .src_access_mask(b.src_access)
                        .dst_stage_mask(b.dst_stage)
                        .dst_access_mask(b.dst_access)
                        .buffer(p.buffer)
                        .offset(0)
                        .size(vk::WHOLE_SIZE),
                ),
            }
        }
        // SAFETY: `cmd` is recording (see above); the barriers name the executor's own resources.
        unsafe {
            self.dev.device.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default()
                    .buffer_memory_barriers(&buffers)
                    .image_memory_barriers(&images),
            )
        };
    }

    /// On the first frame: zero persistent buffers and put persistent images in GENERAL.
    /// # Safety: as [`Executor::record_barriers`]: `cmd` is recording on the executor's device.
    fn initialize_persistent(&self, cmd: vk::CommandBuffer) {
        let d = &self.dev.device;
        let mut barriers = Vec::new();
        let mut images = Vec::new();
        for &r in &self.persistent {
            let p = self.phys[0][r.0 as usize];
            if p.buffer != vk::Buffer::null() {
                // SAFETY: `cmd` is recording; `p.buffer` is the executor's own, created with
                // TRANSFER_DST.
                unsafe { d.cmd_fill_buffer(cmd, p.buffer, 0, vk::WHOLE_SIZE, 0) };
                barriers.push(
                    vk::BufferMemoryBarrier2::default()
                        .src_stage_mask(vk::PipelineStageFlags2::ALL_TRANSFER)
                        .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
                        .dst_stage_mask(vk::PipelineStageFlags2::COMPUTE_SHADER)
                        .dst_access_mask(
                            vk::AccessFlags2::SHADER_STORAGE_READ
                                | vk::AccessFlags2::SHADER_STORAGE_WRITE,
                        )
                        .buffer(p.buffer)
                        .size(vk::WHOLE_SIZE),
                );
            } else {
                images.push(to_general(p.image));
            }
        }
        if !barriers.is_empty() || !images.is_empty() {
            // SAFETY: `cmd` is recording; the barriers name the executor's own resources.
            unsafe {
                d.cmd_pipeline_barrier2(
                    cmd,
                    &vk::DependencyInfo::default()
                        .buffer_memory_barriers(&barriers)
                        .image_memory_barriers(&images),
                )
            };
        }
    }

    /// Records what a first frame would otherwise pay for once: the persistent resources are
    /// zeroed, the other images laid out GENERAL (each frame lays them out again), and every
    /// node's pipeline is dispatched with zero workgroups (sets and push constants bound), so a
    /// driver that compiles at the first dispatch (lavapipe does) compiles here. A closing
    /// barrier orders it before whatever the queue runs next. Submit it once, before the first
    /// frame; without it the first frame does the zeroing and the driver the compiling.
    ///
    /// Imported images whose contents the engine hands in (`before` other than `Access::None`)
    /// are left as they are, and the nodes that bind one are not warmed up (they compile at
    /// their first dispatch).
    ///
    /// # Safety
    ///
    /// As [`Executor::record`]: `cmd` is a command buffer of the executor's device in the
    /// recording state, and the device has finished every earlier submission of this executor's
    /// commands before the one holding `cmd` starts.
    pub unsafe fn record_warm_up(&mut self, cmd: vk::CommandBuffer) {
        let d = self.dev.device.clone();
        if !self.initialized {
            self.initialize_persistent(cmd);
            self.initialized = true;
        }
        let g = &self.compiled.graph;
        let held = |r: ResourceId| {
            let res = g.resource(r);
            matches!(res.desc, ResourceDesc::Image(_))
                && matches!(res.lifetime, Lifetime::Imported { before, .. } if before != crate::desc::Access::None)
        };
        let skip: Vec<vk::Image> = (0..g.resources.len() as u32)
            .map(ResourceId)
            .filter(|&r| held(r) || self.persistent.contains(&r))
            .flat_map(|r| [self.phys[0][r.0 as usize].image, self.phys[1][r.0 as usize].image])
            .collect();
        let mut images: Vec<vk::Image> = self
            .phys
            .iter()
            .flatten()
            .map(|p| p.image)
            .filter(|&i| i != vk::Image::null() && !skip.contains(&i))
            .collect();
        images.sort_unstable_by_key(|i| vk::Handle::as_raw(*i));
        images.dedup();
        let layouts: Vec<vk::ImageMemoryBarrier2> = images.into_iter().map(to_general).collect();
        let all = [vk::MemoryBarrier2::default()
            .src_stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
            .src_access_mask(vk::AccessFlags2::MEMORY_READ | vk::AccessFlags2::MEMORY_WRITE)
            .dst_stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
            .dst_access_mask(vk::AccessFlags2::MEMORY_READ | vk::AccessFlags2::MEMORY_WRITE)];
        // SAFETY: `cmd` is recording (this function's contract); the images, pipelines and sets
        // are the executor's own; zero-workgroup dispatches touch no memory.
        unsafe {
            if !layouts.is_empty() {
                d.cmd_pipeline_barrier2(
                    cmd,
                    &vk::DependencyInfo::default().image_memory_barriers(&layouts),
                );
            }
            for (pos, &ni) in self.compiled.order.iter().enumerate() {
                let node = &g.nodes[ni];
                if node.bound_uses().any(|u| held(u.resource)) {
                    continue;
                }
                self.bind_node(cmd, pos, node, 0);
                match node.dispatch.draw_extent() {
                    Some(extent) => self.draw(cmd, extent, Draws::Direct(&[])),
                    None => d.cmd_dispatch(cmd, 0, 0, 0),
                }
                // Synchronization validation counts a dispatch's bound storage as accessed,
                // workgroups or not.
                d.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().memory_barriers(&all));
            }
        }
    }

    /// Binds node `pos`'s pipeline, its sets for `parity`, the external sets and its push
    /// constants.
    ///
    /// # Safety: `cmd` is recording on the executor's device, outside a rendering pass.
    unsafe fn bind_node(
        &self,
        cmd: vk::CommandBuffer,
        pos: usize,
        node: &crate::desc::Node,
        parity: usize,
    ) {
        let d = &self.dev.device;
        let p = &self.pipelines[pos];
        let point = if node.fragment.is_some() {
            vk::PipelineBindPoint::GRAPHICS
        } else {
            vk::PipelineBindPoint::COMPUTE
        };
        d.cmd_bind_pipeline(cmd, point, p.parts.pipeline);
        d.cmd_bind_descriptor_sets(cmd, point, p.parts.layout, 0, &[p.sets[parity]], &[]);
        if node.external && !self.external.is_empty() {
            let sets: Vec<vk::DescriptorSet> = self.external.iter().map(|x| x.set).collect();
            d.cmd_bind_descriptor_sets(cmd, point, p.parts.layout, 1, &sets, &[]);
        }
        if !self.push[pos].is_empty() {
            d.cmd_push_constants(cmd, p.parts.layout, node.shader_stages(), 0, &self.push[pos]);
        }
    }

    /// `draws` over an `extent` render area with no attachments, in one rendering pass (the
    /// raster node's pipeline is bound).
    ///
    /// # Safety: `cmd` is recording on the executor's device with that raster pipeline bound.
    unsafe fn draw(&self, cmd: vk::CommandBuffer, extent: [u32; 2], draws: Draws) {
        let d = &self.dev.device;
        let area = vk::Rect2D {
            offset: vk::Offset2D::default(),
            extent: vk::Extent2D { width: extent[0], height: extent[1] },
        };
        d.cmd_begin_rendering(cmd, &vk::RenderingInfo::default().render_area(area).layer_count(1));
        match draws {
            Draws::Direct(draws) => {
                let mut culling = None;
                for draw in draws.iter().filter(|d| d.vertex_count > 0) {
                    if culling != Some(draw.cull) {
                        d.cmd_set_cull_mode(cmd, draw.cull.flags());
                        culling = Some(draw.cull);
                    }
                    d.cmd_draw(cmd, draw.vertex_count, 1, draw.first_vertex, 0);
                }
            }
            Draws::Indirect(buffer, offset) => {
                d.cmd_set_cull_mode(cmd, vk::CullModeFlags::NONE);
                d.cmd_draw_indirect(cmd, buffer, offset, 1, 16);
            }
        }
        d.cmd_end_rendering(cmd);
    }

    /// Records one frame into `cmd`. Read the timings with [`Executor::timings`] once the
    /// submission has completed.
    ///
    /// # Safety
    ///
    /// `cmd` is a command buffer of the executor's device in the recording state, from a pool
    /// whose queue family runs compute (and graphics, when the graph has raster nodes); the
    /// device has finished the previous frame's submission before this one starts, or the two
    /// run in submission order on one queue (frames share their resources and query pool).
    pub unsafe fn record(&mut self, cmd: vk::CommandBuffer) {
        let d = self.dev.device.clone();
        let parity = (self.frame % 2) as usize;
        let n = self.compiled.order.len() as u32;
        // SAFETY: `cmd` is recording (this function's contract); the query pool is ours.
        unsafe { d.cmd_reset_query_pool(cmd, self.queries, 0, QUERIES_PER_NODE * n.max(1)) };
        if !self.initialized {
            self.initialize_persistent(cmd);
            self.initialized = true;
        }
        let phases = !self.runs.is_empty();
        for (pos, &ni) in self.compiled.order.iter().enumerate() {
            let node = &self.compiled.graph.nodes[ni];
            vkutil::begin_label(self.dev.debug_utils.as_ref(), cmd, &node.name);
            if let Some(run) = self.runs.iter().position(|(start, _)| *start == pos) {
                // The run's start waits for everything before it; on lavapipe it resolves at the
                // next barrier, so a node without one gets an execution dependency here, or the
                // timestamp would resolve after the node's work.
                // SAFETY: `cmd` is recording; the query index is within the pool's count.
                unsafe {
                    d.cmd_write_timestamp2(
                        cmd,
                        vk::PipelineStageFlags2::ALL_COMMANDS,
                        self.queries,
                        run as u32,
                    );
                    if self.compiled.sync.before[pos].is_empty() {
                        let wait = [vk::MemoryBarrier2::default()
                            .src_stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)
                            .dst_stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)];
                        d.cmd_pipeline_barrier2(
                            cmd,
                            &vk::DependencyInfo::default().memory_barriers(&wait),
                        );
                    }
                }
            }
            self.record_barriers(cmd, &self.compiled.sync.before[pos], parity);
            // SAFETY: `cmd` is recording; every handle bound or dispatched is the executor's own
            // or an import `new`'s contract keeps valid; query indices are within the pool.
            unsafe {
                let q = QUERIES_PER_NODE * pos as u32;
                // Both timestamps wait for everything before them, and a third one right after
                // the first: lavapipe resolves a timestamp only when it next flushes once a draw
                // has bound a framebuffer (its timestamps join the rasterizer's bins), and a
                // timestamp at any stage but the top of the pipe flushes first. So the first is
                // resolved before the node's work starts and the second right after it ends.
                if !phases {
                    d.cmd_write_timestamp2(
                        cmd,
                        vk::PipelineStageFlags2::ALL_COMMANDS,
                        self.queries,
                        q,
                    );
                    d.cmd_write_timestamp2(
                        cmd,
                        vk::PipelineStageFlags2::ALL_COMMANDS,
                        self.queries,
                        q + 2,
                    );
                }
                self.bind_node(cmd, pos, node, parity);
                match node.dispatch {
                    Dispatch::Fixed([x, y, z]) => d.cmd_dispatch(cmd, x, y, z),
                    Dispatch::Threads(threads) => {
                        let [x, y, z] =
                            crate::desc::workgroups(threads, self.pipelines[pos].local_size);
                        d.cmd_dispatch(cmd, x, y, z)
                    }
                    Dispatch::FromExtent { resource, local, element_bytes } => {
                        let (w, h) = match self.compiled.graph.resource(resource).desc {
                            ResourceDesc::Image(i) => (i.width, i.height),
                            ResourceDesc::Buffer(b) => {
                                ((b.size / element_bytes.max(1) as u64) as u32, 1)
                            }
                        };
                        let [x, y, z] = crate::desc::workgroups([w, h, 1], [local[0], local[1], 1]);
                        d.cmd_dispatch(cmd, x, y, z)
                    }
                    Dispatch::Indirect { buffer, offset } => d.cmd_dispatch_indirect(
                        cmd,
                        self.phys[parity][buffer.0 as usize].buffer,
                        offset,
                    ),
                    Dispatch::Draw { vertices, extent } => {
                        let whole = [RasterDraw {
                            first_vertex: 0,
                            vertex_count: vertices,
                            cull: FaceCull::None,
                        }];
                        self.draw(
                            cmd,
                            extent,
                            Draws::Direct(self.draws[pos].as_deref().unwrap_or(&whole)),
                        )
                    }
                    Dispatch::DrawIndirect { buffer, offset, extent } => self.draw(
                        cmd,
                        extent,
                        Draws::Indirect(self.phys[parity][buffer.0 as usize].buffer, offset),
                    ),
                }
                if !phases {
                    d.cmd_write_timestamp2(
                        cmd,
                        vk::PipelineStageFlags2::ALL_COMMANDS,
                        self.queries,
                        q + 1,
                    );
                } else if pos + 1 == n as usize {
                    d.cmd_write_timestamp2(
                        cmd,
                        vk::PipelineStageFlags2::ALL_COMMANDS,
                        self.queries,
                        self.runs.len() as u32,
                    );
                }
            }
            vkutil::end_label(self.dev.debug_utils.as_ref(), cmd);
        }
        self.record_barriers(cmd, &self.compiled.sync.after_all, parity);
        self.recorded_runs = phases.then(|| (self.runs.clone(), self.whole_frame));
        self.frame += 1;
    }

    /// GPU milliseconds per node of the last recorded frame (waits for the results).
    pub fn timings(&self) -> Result<FrameTimings, ExecuteError> {
        let n = self.compiled.order.len();
        if n == 0 {
            return Ok(FrameTimings::default());
        }
        let (bits, period) = (self.dev.timestamp_valid_bits, self.dev.timestamp_period_ns);
        let read = |raw: &mut [u64]| {
            vkr(
                // SAFETY: the query pool is ours and `raw` holds one u64 per query read; WAIT
                // returns once the recorded frame's timestamps are written.
                unsafe {
                    self.dev.device.get_query_pool_results(
                        self.queries,
                        0,
                        raw,
                        vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
                    )
                },
                "vkGetQueryPoolResults",
            )
        };
        if let Some((runs, whole_frame)) = &self.recorded_runs {
            let mut raw = vec![0u64; runs.len() + 1];
            read(&mut raw)?;
            let nodes: Vec<(String, f64)> = runs
                .iter()
                .enumerate()
                .map(|(k, (_, phase))| {
                    (phase.clone(), timestamp_ms(raw[k], raw[k + 1], bits, period))
                })
                .collect();
            let total_ms = nodes.iter().map(|(_, ms)| ms).sum();
            let phases = if *whole_frame {
                Vec::new()
            } else {
                sum_by_phase(nodes.iter().map(|(p, ms)| (p.as_str(), *ms)))
            };
            return Ok(FrameTimings { nodes, phases, total_ms, between_ms: None });
        }
        let mut raw = vec![0u64; QUERIES_PER_NODE as usize * n];
        read(&mut raw)?;
        let start = |pos: usize| raw[QUERIES_PER_NODE as usize * pos];
        let end = |pos: usize| raw[QUERIES_PER_NODE as usize * pos + 1];
        let nodes: Vec<(String, f64)> = self
            .compiled
            .order
            .iter()
            .enumerate()
            .map(|(pos, &ni)| {
                let until = if pos + 1 < n { start(pos + 1) } else { end(pos) };
                (
                    self.compiled.graph.nodes[ni].name.clone(),
                    timestamp_ms(start(pos), until, bits, period),
                )
            })
            .collect();
        let total_ms = nodes.iter().map(|(_, ms)| ms).sum();
        let own_ms: f64 = (0..n).map(|pos| timestamp_ms(start(pos), end(pos), bits, period)).sum();
        let phases = sum_by_phase(
            self.compiled
                .order
                .iter()
                .zip(&nodes)
                .map(|(&ni, (_, ms))| (self.compiled.graph.nodes[ni].phase(), *ms)),
        );
        Ok(FrameTimings { nodes, phases, total_ms, between_ms: Some((total_ms - own_ms).max(0.0)) })
    }

    /// Frames recorded so far.
    pub fn frame(&self) -> u64 {
        self.frame
    }

    /// Records what makes this executor go on where `old` left off: each persistent buffer gets
    /// the contents of `old`'s buffer of the same name (both copies of one with history, each in
    /// the role it has in `old`'s next frame), its first min(old, new) bytes, the rest zeroed;
    /// persistent images are laid out as a first frame would, and the frame count is `old`'s.
    /// What a graph of the same nodes at another size needs where its sizes are prefixes: a pool
    /// of more or fewer slots whose live slots all lie below the smaller count.
    ///
    /// # Safety
    ///
    /// `cmd` is a command buffer of the device both executors were made on, in the recording
    /// state; nothing of this executor ran yet; the device has finished every submission of
    /// `old`'s commands before the one holding `cmd` starts, and `old` lives until that
    /// submission has finished.
    pub unsafe fn record_carry_from(&mut self, cmd: vk::CommandBuffer, old: &Executor) {
        let d = self.dev.device.clone();
        self.frame = old.frame;
        let parity = (self.frame % 2) as usize;
        let g = &self.compiled.graph;
        let mut copies = Vec::new();
        let mut images = Vec::new();
        for &r in &self.persistent {
            let p = self.phys[parity][r.0 as usize];
            if p.buffer == vk::Buffer::null() {
                images.push(to_general(p.image));
                continue;
            }
            let res = g.resource(r);
            let src = old
                .persistent
                .iter()
                .map(|&o| (o, old.compiled.graph.resource(o)))
                .find(|(_, o)| o.name == res.name)
                .map(|(o, desc)| (old.phys[parity][o.0 as usize].buffer, desc.desc.bytes()))
                .filter(|(b, _)| *b != vk::Buffer::null());
            if let Some((src, bytes)) = src {
                copies.push((src, p.buffer, bytes.min(res.desc.bytes())));
            }
            // SAFETY: `cmd` is recording (this function's contract); the buffer is this
            // executor's own, created with TRANSFER_DST.
            unsafe { d.cmd_fill_buffer(cmd, p.buffer, 0, vk::WHOLE_SIZE, 0) };
        }
        let barrier = |src: vk::PipelineStageFlags2,
                       src_access: vk::AccessFlags2,
                       dst: vk::PipelineStageFlags2,
                       dst_access: vk::AccessFlags2| {
            [vk::MemoryBarrier2::default()
                .src_stage_mask(src)
                .src_access_mask(src_access)
                .dst_stage_mask(dst)
                .dst_access_mask(dst_access)]
        };
        let transfer = vk::PipelineStageFlags2::ALL_TRANSFER;
        let write = vk::AccessFlags2::TRANSFER_WRITE;
        // The zeroing before the copies that overwrite part of it.
        let zeroed = barrier(transfer, write, transfer, write);
        // `old`'s buffers were last written by its frames, finished before this submission (the
        // contract); this orders the reads after them on the queue as well.
        let old_frames = barrier(
            vk::PipelineStageFlags2::ALL_COMMANDS,
            vk::AccessFlags2::MEMORY_WRITE,
            transfer,
            vk::AccessFlags2::TRANSFER_READ,
        );
        let done = barrier(
            transfer,
            write,
            vk::PipelineStageFlags2::ALL_COMMANDS,
            vk::AccessFlags2::MEMORY_READ | vk::AccessFlags2::MEMORY_WRITE,
        );
        // SAFETY: `cmd` is recording; every buffer named is `old`'s or this executor's own (both
        // alive until the submission finishes, the contract), sources created with TRANSFER_SRC,
        // destinations with TRANSFER_DST, each copy within both buffers' sizes.
        unsafe {
            let both = [zeroed[0], old_frames[0]];
            d.cmd_pipeline_barrier2(
                cmd,
                &vk::DependencyInfo::default()
                    .memory_barriers(&both)
                    .image_memory_barriers(&images),
            );
            for &(src, dst, size) in &copies {
                if size > 0 {
                    let region = [vk::BufferCopy { src_offset: 0, dst_offset: 0, size }];
                    d.cmd_copy_buffer(cmd, src, dst, &region);
                }
            }
            d.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().memory_barriers(&done));
        }
        self.initialized = true;
    }
}

/// `image` from UNDEFINED (contents discarded) to GENERAL for compute reads and writes.
fn to_general(image: vk::Image) -> vk::ImageMemoryBarrier2<'static> {
    vk::ImageMemoryBarrier2::default()
        .dst_stage_mask(vk::PipelineStageFlags2::COMPUTE_SHADER)
        .dst_access_mask(
            vk::AccessFlags2::SHADER_STORAGE_READ | vk::AccessFlags2::SHADER_STORAGE_WRITE,
        )
        .old_layout(vk::ImageLayout::UNDEFINED)
        .new_layout(vk::ImageLayout::GENERAL)
        .image(image)
        .subresource_range(color_range())
}

fn color_range() -> vk::ImageSubresourceRange {
    vk::ImageSubresourceRange {
        aspect_mask: vk::ImageAspectFlags::COLOR,
        base_mip_level: 0,
        level_count: 1,
        base_array_layer: 0,
        layer_count: 1,
    }
}

fn compiled_push(c: &CompiledGraph) -> Vec<Vec<u8>> {
    c.order.iter().map(|&n| c.graph.nodes[n].push_constants.clone()).collect()
}

/// Milliseconds between two timestamps of a queue with `valid_bits` valid bits (the counter
/// wraps at 2^valid_bits) and a period of `period_ns` nanoseconds per tick.
pub fn timestamp_ms(begin: u64, end: u64, valid_bits: u32, period_ns: f32) -> f64 {
    let mask = if valid_bits >= 64 { u64::MAX } else { (1u64 << valid_bits) - 1 };
    ((end & mask).wrapping_sub(begin & mask) & mask) as f64 * period_ns as f64 * 1e-6
}
