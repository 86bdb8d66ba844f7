//! One renderer for every method. Options are resolved from a scene in one place
//! ([`RenderOptions::for_scene`]); [`RenderPlan`] decides everything that needs no GPU (the
//! method's plan, the frame graph, the features it compiles with), so `shadel graph`, `shadel
//! render`, the benchmarks and the tests see the same graph; [`Renderer`] makes it real on a
//! [`GpuContext`] (its own, or one that wraps an engine's device) and records frames into a
//! command buffer.
//!
//! A frame graph is assembled in one function, [`frame_graph`]: it declares the frame's inputs and
//! outputs ([`FrameIo`]: the image and the stats words), lets the method declare its nodes
//! (`object_space::declare`, `pt::declare`), and, when the caller gave a storage image to render into,
//! adds the node that writes it.
//!
//! ```no_run
//! use shadel_engine::{gpu::{GpuConfig, GpuContext}, render::{Method, RenderOptions, Renderer}, scene::Scene};
//! let ctx = GpuContext::new(&GpuConfig::from_env()).unwrap();
//! let scene = Scene::load("scenes/cornell.toml").unwrap();
//! let options = RenderOptions { width: 64, height: 64, ..RenderOptions::for_scene(&scene, Method::OsHtex) };
//! let mut r = Renderer::new(&ctx, &scene, &options).unwrap();
//! let frame = r.render_frame().unwrap();
//! println!("{} shadels allocated, {:.2} ms", frame.stats.allocated, frame.timings.total_ms);
//! ```

use std::cell::{Cell, RefCell};
use std::collections::HashMap;

use ash::vk;
use glam::Mat4;
use shadel_rg::{
    compile, Access, BufferDesc as RgBuffer, CompiledGraph, Dispatch, Executor, FrameTimings,
    Graph, GraphBuilder, ImageDesc, Imported, Lifetime, Shader,
};

use crate::frame::{FramePush, FrameStats, STATS_BYTES};
use crate::gpu::{Buffer, GpuContext, GpuError};
use crate::method::RESERVOIR_BYTES;
use crate::method::{FrameIo, FEATURE_GI, SHADING_PHASE};
use crate::object_space::{pool_ceiling, PoolDemand};
pub use crate::options::{
    FrameTiming, Method, OptionsError, OsHtexOptions, OsUvOptions, Primary, RenderOptions,
    RestirOptions,
};
use crate::os_uv;
use crate::scene_data::{SceneBytes, SceneData, SurfaceSpace};
use crate::shaders;
use crate::shading::LightList;
use crate::visibility::{GpuCameraFrame, VisHit};
use crate::{object_space, os_htex};
use shadel_scene::{Camera, Scene};

/// What a method decided before the GPU.
#[derive(Clone)]
pub enum MethodPlan {
    OsHtex(os_htex::Plan),
    /// `gi`: ReSTIR GI runs (bounces > 0 and the scene has lights).
    SsRestir {
        gi: bool,
    },
    Pt,
    OsUv(os_uv::Plan),
}

impl MethodPlan {
    /// The engine-owned per-pixel outputs the method's graph writes (imported by name), with
    /// their bytes per pixel: readable after a frame through [`Renderer::read_output`].
    pub fn outputs(&self) -> Vec<(&'static str, u64)> {
        match self {
            MethodPlan::OsHtex(_) => vec![("visibility", std::mem::size_of::<VisHit>() as u64)],
            MethodPlan::SsRestir { .. } => crate::ss_restir::OUTPUTS.to_vec(),
            MethodPlan::Pt => Vec::new(),
            MethodPlan::OsUv(_) => {
                vec![
                    ("visibility", std::mem::size_of::<VisHit>() as u64),
                    (object_space::SEAM_MASK, 4),
                ]
            }
        }
    }

    /// What the object-space methods (os-htex, os-uv) plan alike; None for the others.
    pub fn object_space(&self) -> Option<ObjectSpace<'_>> {
        match self {
            MethodPlan::OsHtex(p) => Some(ObjectSpace {
                frame: p.frame(),
                persistent: &p.pool.persistent,
                persistent_slots: p.pool.persistent_slots,
                resident_slots: p.pool.resident_slots,
                resident_bytes: p.resident_bytes(),
            }),
            MethodPlan::OsUv(p) => Some(ObjectSpace {
                frame: p.frame(),
                persistent: &p.pool.persistent,
                persistent_slots: p.pool.persistent_slots,
                resident_slots: p.pool.resident_slots,
                resident_bytes: p.resident_bytes(),
            }),
            _ => None,
        }
    }
}

/// The plan of an object-space method, whatever its parameterization.
#[derive(Clone, Copy, Debug)]
pub struct ObjectSpace<'a> {
    /// Virtual texture, pool, GI, parameterization.
    pub frame: object_space::VtFrame,
    /// The persistent layer's group masks and the slots it takes.
    pub persistent: &'a [u64],
    pub persistent_slots: u32,
    /// Slots of every shadel of every level at once (the most a pool can use).
    pub resident_slots: u32,
    /// Bytes of a fully resident texture at the pool's 16 B per texel.
    pub resident_bytes: u64,
}

/// A storage image of the caller's that the renderer writes each frame (`R32G32B32A32_SFLOAT`,
/// usage `STORAGE`). It must be in `GENERAL` layout or `UNDEFINED` (contents discarded) when a
/// frame starts; the frame leaves it in `GENERAL`, written by compute-shader storage writes
/// that are made visible to transfers (an engine that changes its layout waits on
/// `COMPUTE_SHADER` / `SHADER_STORAGE_WRITE`).
#[derive(Clone, Copy, Debug)]
pub struct TargetImage {
    pub image: vk::Image,
    pub view: vk::ImageView,
}

/// Name of the imported target image in the frame graph.
const TARGET: &str = "target image";

/// Assembles the frame graph: shared inputs and outputs, the rasterized visibility (a draw of
/// `draw_triangles`, [`crate::raster::draw_triangles`]) when the method reads one, the method's
/// nodes, and the node that writes the caller's image when there is one.
pub fn frame_graph(
    options: &RenderOptions,
    method: &MethodPlan,
    target: bool,
    draw_triangles: u32,
) -> Graph {
    let (w, h) = (options.width, options.height);
    let mut g = GraphBuilder::new();
    let mut io = FrameIo {
        size: (w, h),
        image: g.buffer(
            "image",
            RgBuffer { size: 16 * w as u64 * h as u64 },
            Lifetime::Imported { before: Access::None, after: Access::Transfer },
        ),
        stats: g.buffer(
            "stats",
            RgBuffer { size: STATS_BYTES },
            Lifetime::Imported { before: Access::Transfer, after: Access::Transfer },
        ),
        raster: None,
    };
    if options.primary == Primary::Raster && !matches!(method, MethodPlan::Pt) {
        io.raster = Some(crate::raster::declare(
            &mut g,
            (w, h),
            draw_triangles,
            options.raster_small_pixels,
        ));
    }
    match method {
        MethodPlan::OsHtex(_) | MethodPlan::OsUv(_) => {
            let space = method.object_space().expect("an object-space method");
            object_space::declare(&mut g, &mut io, &space.frame, &options.os_htex, &options.restir);
        }
        MethodPlan::SsRestir { gi } => {
            crate::ss_restir::declare(&mut g, &mut io, &options.restir, *gi)
        }
        MethodPlan::Pt => crate::pt::declare(&mut g, &mut io),
    }
    if target {
        let mut image = g.image(
            TARGET,
            ImageDesc { width: w, height: h, format: vk::Format::R32G32B32A32_SFLOAT },
            Lifetime::Imported { before: Access::None, after: Access::Transfer },
        );
        g.node("write target", Shader { name: "to_image", spirv: shaders::TO_IMAGE })
            .phase(SHADING_PHASE)
            .read(&io.image)
            .write(&mut image)
            .spec(&[("WIDTH", w), ("HEIGHT", h)])
            .dispatch(Dispatch::Threads([w, h, 1]));
        g.output(&image);
    }
    g.output(&io.image);
    g.output(&io.stats);
    g.build()
}

/// The triangles the frame's draw covers: every instance's where the primary hits are
/// rasterized (resolved options), none where they are traced.
fn draw_triangles_for(scene: &Scene, options: &RenderOptions) -> Result<u32, OptionsError> {
    match options.primary {
        Primary::Raster => crate::raster::draw_triangles(scene),
        Primary::Ray | Primary::Auto => Ok(0),
    }
}

/// Everything decided before touching the GPU, for `shadel graph` and for [`Renderer::new`].
pub struct RenderPlan {
    pub options: RenderOptions,
    pub method: MethodPlan,
    pub graph: Graph,
    pub features: Vec<String>,
    /// Lights of the scene at frame 0 (the features depend on whether there are any).
    pub lights: usize,
}

impl RenderPlan {
    pub fn new(scene: &Scene, options: &RenderOptions) -> Result<Self, OptionsError> {
        Self::with_target(scene, options, false)
    }

    fn with_target(
        scene: &Scene,
        options: &RenderOptions,
        target: bool,
    ) -> Result<Self, OptionsError> {
        options.validate()?;
        // The plan (and the renderer, and stats.json) carry the resolved choice.
        let mut resolved = options.clone();
        resolved.primary = options.primary.resolve(
            scene.triangle_count() as u64,
            options.width as u64 * options.height as u64,
            options.raster_small_pixels,
        );
        let options = &resolved;
        let lights = LightList::build(scene, &scene.at_frame(0)).lights.len();
        // ReSTIR GI runs for either method exactly when there are bounces and something emits.
        let gi = options.bounces > 0 && lights > 0;
        // Without lights the pool holds nothing to denoise.
        let denoise = options.denoise && lights > 0;
        let (method, features) = match options.method {
            Method::OsHtex => {
                let plan = os_htex::Plan::new(
                    scene,
                    &options.os_htex,
                    (options.width, options.height),
                    gi,
                    denoise,
                )?;
                let features = plan.features(lights);
                (MethodPlan::OsHtex(plan), features)
            }
            Method::SsRestir => (
                MethodPlan::SsRestir { gi },
                if gi { vec![FEATURE_GI.to_string()] } else { Vec::new() },
            ),
            Method::Pt => (MethodPlan::Pt, Vec::new()),
            Method::OsUv => {
                let plan = os_uv::Plan::new(
                    scene,
                    &options.os_htex,
                    &options.os_uv,
                    (options.width, options.height),
                    gi,
                )?;
                let features = plan.features(lights);
                (MethodPlan::OsUv(plan), features)
            }
        };
        let graph = frame_graph(options, &method, target, draw_triangles_for(scene, options)?);
        Ok(RenderPlan { options: options.clone(), method, graph, features, lights })
    }

    /// Compiles the frame graph with the scene's features.
    pub fn compile(&self) -> Result<CompiledGraph, shadel_rg::CompileError> {
        let features: Vec<&str> = self.features.iter().map(String::as_str).collect();
        compile(&self.graph, &features)
    }
}

/// One rendered frame.
pub struct FrameOutput {
    /// Linear RGB per pixel, row 0 at the top (empty from [`Renderer::finish_frame`], which
    /// does not read the image back).
    pub image: Vec<[f32; 4]>,
    pub stats: FrameStats,
    pub timings: FrameTimings,
}

/// Bytes a renderer holds on the GPU, by resource class.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct MemoryReport {
    pub scene: SceneBytes,
    /// Every resource the compiled graph allocates (both copies of a resource with history),
    /// and the engine-owned ones it imports, by name.
    pub graph: Vec<(String, u64)>,
    /// Transient bytes the graph saved by aliasing.
    pub aliased_bytes_saved: u64,
}

impl MemoryReport {
    /// Bytes of the graph resource `name` (0 when the graph has none).
    pub fn resource(&self, name: &str) -> u64 {
        self.graph.iter().filter(|(n, _)| n == name).map(|(_, b)| b).sum()
    }
}

/// Every graph buffer (the imported image and outputs too) is bound whole as a storage buffer:
/// one larger than the device's maxStorageBufferRange would be read out of range, so it is
/// refused by name.
fn check_buffer_ranges(
    ctx: &GpuContext,
    compiled: &CompiledGraph,
    options: &RenderOptions,
) -> Result<(), GpuError> {
    let max_range = ctx.report().limits.max_storage_buffer_range as u64;
    let too_big = (0..compiled.graph.resources.len())
        .filter(|&i| compiled.allocates_id(i))
        .map(|i| &compiled.graph.resources[i])
        .map(|r| (r.name.as_str(), r.desc.bytes()))
        .find(|(_, bytes)| *bytes > max_range);
    match too_big {
        Some((name, bytes)) => Err(GpuError::Invalid(format!(
            "{} at {}×{}: buffer `{name}` needs {bytes} bytes, more than this device's largest storage buffer ({max_range} bytes, maxStorageBufferRange); use a smaller --size (or, for the virtual texture's tables, a smaller virtual extent)",
            options.method, options.width, options.height
        ))),
        None => Ok(()),
    }
}

/// A method rendering one scene on one device.
pub struct Renderer {
    ctx: GpuContext,
    options: RenderOptions,
    method: MethodPlan,
    scene: Scene,
    pub scene_data: SceneData,
    executor: Executor,
    image: Buffer,
    stats: Buffer,
    /// The method's engine-owned outputs ([`MethodPlan::outputs`]).
    outputs: Vec<(&'static str, Buffer)>,
    _persistent: Option<Buffer>,
    push: FramePush,
    camera: Camera,
    /// The camera follows the scene's camera path (until [`Renderer::set_camera`]).
    follow_path: bool,
    /// Instances left out of the TLAS and the lights (removed, for now or for good).
    visible: Vec<bool>,
    /// Transforms or visibility must be uploaded before the next frame.
    moved: bool,
    /// The animation (instances and camera path) held at this frame (None: it plays).
    held_at: Option<u32>,
    /// Per mesh, its object bounds where the draw may cull its back faces (`raster::cullable_bounds`;
    /// empty: no culling, or no draw).
    raster_cullable: Vec<Option<(glam::Vec3, glam::Vec3)>>,
    /// Triangles the next frame draws with back faces culled.
    culled_triangles: u64,
    /// Last frame's camera, and whether it took direct light per pixel (`DirectLight::Auto`
    /// follows whether the view holds still; last frame's transforms are the scene data's).
    last_view: Option<(Camera, bool)>,
    /// Frames in a row, this one included, in which every instance held still (0: one moved
    /// this frame): how long the denoiser's averages may be (`denoise::max_frames`).
    lit_still_frames: u32,
    /// The graph's imports, for an executor built again (a resized pool).
    imports: HashMap<String, Imported>,
    /// Lights the plan counted (its compile features depend on them).
    plan_lights: usize,
    /// The default pool follows the frames' requests (None: `--pool` fixed it, or the method
    /// has none); [`Renderer::finish_frame`] observes, the next [`Renderer::prepare_frame`]
    /// resizes.
    pool_demand: Option<RefCell<PoolDemand>>,
    pool_request: Cell<Option<u32>>,
    /// The plan's pool capacity and how often the pool was resized since.
    pool_first: u32,
    pool_resizes: u32,
}

impl Renderer {
    /// Plans, uploads the scene at its frame-0 transforms and compiles the graph; the image is
    /// the renderer's own (read it back with [`Renderer::render_frame`]).
    pub fn new(ctx: &GpuContext, scene: &Scene, options: &RenderOptions) -> Result<Self, GpuError> {
        Self::build(ctx, scene, options, None)
    }

    /// Like [`Renderer::new`], and each frame also writes the caller's storage image.
    ///
    /// # Safety
    ///
    /// `target.image` and `target.view` are live handles made on `ctx`'s device, of the format,
    /// usage and size [`TargetImage`] names, and stay alive (not destroyed, not rebound) until the
    /// renderer is dropped: the frame graph binds them as a descriptor and writes them each frame.
    pub unsafe fn with_target(
        ctx: &GpuContext,
        scene: &Scene,
        options: &RenderOptions,
        target: TargetImage,
    ) -> Result<Self, GpuError> {
        Self::build(ctx, scene, options, Some(target))
    }

    fn build(
        ctx: &GpuContext,
        scene: &Scene,
        options: &RenderOptions,
        target: Option<TargetImage>,
    ) -> Result<Self, GpuError> {
        // A compute-only queue cannot draw: the default traces there.
        let mut options = options.clone();
        if options.primary == Primary::Auto && !ctx.queue_has_graphics() {
            options.primary = Primary::Ray;
        }
        let options = &options;
        let plan = RenderPlan::with_target(scene, options, target.is_some())
            .map_err(|e| GpuError::Invalid(e.0))?;
        let compiled = plan
            .compile()
            .map_err(|e| GpuError::Invalid(format!("{} graph: {e}", options.method)))?;
        if compiled.runs("rasterize") && !ctx.queue_has_graphics() {
            return Err(GpuError::Invalid(format!("{}: the rasterized visibility needs a queue with graphics; this one has compute only (use --primary ray)", options.method)));
        }
        check_buffer_ranges(ctx, &compiled, options)?;
        let pixels = options.width as u64 * options.height as u64;
        let transforms = scene.at_frame(0);
        // Which meshes the draw may cull the back faces of (none when nothing is drawn).
        let raster_cullable = if compiled.runs("rasterize") && options.raster_cull {
            scene.meshes.iter().map(crate::raster::cullable_bounds).collect()
        } else {
            Vec::new()
        };
        let space = match &plan.method {
            MethodPlan::OsHtex(p) => SurfaceSpace::Htex(&p.baked, &p.vt),
            MethodPlan::OsUv(p) => SurfaceSpace::Uv(&p.layout),
            _ => SurfaceSpace::None,
        };
        let scene_data = SceneData::build(ctx, scene, &transforms, space)?;
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let image = ctx.zeroed_buffer("image", storage, 16 * pixels)?;
        let stats = ctx.zeroed_buffer("stats", storage, STATS_BYTES)?;
        let mut imports = HashMap::from([
            ("image".to_string(), Imported::Buffer(image.raw())),
            ("stats".to_string(), Imported::Buffer(stats.raw())),
        ]);
        if let Some(t) = target {
            imports.insert(TARGET.to_string(), Imported::Image { image: t.image, view: t.view });
        }
        let mut outputs = Vec::new();
        for (name, bytes) in plan.method.outputs() {
            let b = ctx.zeroed_buffer(name, storage, bytes * pixels)?;
            imports.insert(name.to_string(), Imported::Buffer(b.raw()));
            outputs.push((name, b));
        }
        let mut persistent = None;
        let object_space = plan.method.object_space();
        if let Some(space) = object_space {
            let l = ctx.upload_buffer(
                "persistent layer",
                storage,
                bytemuck::cast_slice(space.persistent),
            )?;
            imports.insert("persistent layer".into(), Imported::Buffer(l.raw()));
            persistent = Some(l);
        }
        // SAFETY: the context's device and allocator; the imports are buffers made on that
        // device above and the external sets the scene's, both owned by the renderer with the
        // executor; the renderer's users keep the executor alive while the device runs its
        // frames (`Renderer::record`'s contract, or `render_frame`, which waits).
        let mut executor = unsafe {
            Executor::new(ctx.rg_device(), compiled, &imports, scene_data.external_sets())
        }
        .map_err(|e| GpuError::Invalid(format!("{} graph: {e}", options.method)))?;
        executor.set_timing(options.timing.graph_timing());
        if options.warm_up {
            // SAFETY: `submit_once` hands in a recording command buffer of this device and waits
            // for it; nothing of this executor ran before.
            ctx.submit_once(|cmd| unsafe { executor.record_warm_up(cmd) })?;
        }
        let plan_lights = plan.lights;
        let pool_demand = match (&plan.method, options.os_htex.pool_slots) {
            (MethodPlan::OsHtex(_) | MethodPlan::OsUv(_), None) => {
                let o = object_space.expect("an object-space method");
                let max = pool_ceiling(o.resident_slots, o.persistent_slots);
                Some(RefCell::new(PoolDemand::new(o.frame.capacity, o.persistent_slots, max)))
            }
            _ => None,
        };
        let (capacity, extent, group_count, rounds) = match object_space {
            Some(ObjectSpace { frame: f, .. }) => {
                (f.capacity, f.vt.extent, f.groups, object_space::REMAP_ROUNDS)
            }
            None => (0, 0, 0, 0),
        };
        let push = FramePush {
            cam: GpuCameraFrame::new(
                &scene.camera.frame(options.width, options.height),
                [0.0, 0.0],
            ),
            frame: 0,
            capacity,
            extent,
            light_count: scene_data.lights.lights.len() as u32,
            samples: options.samples,
            group_count,
            rounds,
            flags: options.flags(false, 0).pack(),
            bounces: options.bounces,
            crease_cos: options.os_htex.crease().cos,
            offset_scale: scene_data.lights.offsets.scene,
        };
        Ok(Renderer {
            ctx: ctx.clone(),
            options: plan.options.clone(),
            method: plan.method,
            scene: scene.clone(),
            scene_data,
            executor,
            image,
            stats,
            outputs,
            _persistent: persistent,
            push,
            camera: scene.camera_at(0),
            follow_path: !scene.camera_path.is_empty(),
            visible: vec![true; scene.instances.len()],
            moved: false,
            held_at: None,
            raster_cullable,
            culled_triangles: 0,
            last_view: None,
            lit_still_frames: 0,
            imports,
            plan_lights,
            pool_demand,
            pool_request: Cell::new(None),
            pool_first: capacity,
            pool_resizes: 0,
        })
    }

    /// The plan's pool capacity (what `shadel graph` shows) and how many times the pool was
    /// resized since.
    pub fn pool_history(&self) -> (u32, u32) {
        (self.pool_first, self.pool_resizes)
    }

    /// The pool's capacity in shadel slots now (0: the method has none). The default follows
    /// what the frames allocate ([`PoolDemand`]).
    pub fn pool_capacity(&self) -> u32 {
        self.method.object_space().map_or(0, |s| s.frame.capacity)
    }

    /// Builds the frame graph again with a pool of `capacity` slots and carries every persistent
    /// buffer's contents into it (the slots the history refers to lie below the last frame's
    /// allocation, which the new capacity holds: [`PoolDemand`]).
    fn resize_pool(&mut self, capacity: u32) -> Result<(), GpuError> {
        let mut method = self.method.clone();
        let features = match &mut method {
            MethodPlan::OsHtex(p) => {
                p.pool.capacity = capacity;
                p.features(self.plan_lights)
            }
            MethodPlan::OsUv(p) => {
                p.pool.capacity = capacity;
                p.features(self.plan_lights)
            }
            MethodPlan::SsRestir { .. } | MethodPlan::Pt => return Ok(()),
        };
        let options = &self.options;
        let triangles =
            draw_triangles_for(&self.scene, options).map_err(|e| GpuError::Invalid(e.0))?;
        let graph = frame_graph(options, &method, self.imports.contains_key(TARGET), triangles);
        let f: Vec<&str> = features.iter().map(String::as_str).collect();
        let compiled = compile(&graph, &f)
            .map_err(|e| GpuError::Invalid(format!("{} graph: {e}", options.method)))?;
        check_buffer_ranges(&self.ctx, &compiled, options)?;
        // SAFETY: as in `build`: the imports and external sets are the renderer's own, alive as
        // long as it is.
        let mut executor = unsafe {
            Executor::new(
                self.ctx.rg_device(),
                compiled,
                &self.imports,
                self.scene_data.external_sets(),
            )
        }
        .map_err(|e| GpuError::Invalid(format!("{} graph: {e}", options.method)))?;
        executor.set_timing(options.timing.graph_timing());
        // Every frame of the old executor finishes before its contents are read and it is
        // dropped (the embedder may submit on a queue of its own).
        self.ctx.wait_idle()?;
        let (old, warm_up) = (&self.executor, options.warm_up);
        // SAFETY: `submit_once` hands in a recording command buffer of this device and waits for
        // it; nothing of the new executor ran; the device is idle, so `old`'s frames are done,
        // and `old` lives until `submit_once` returns.
        self.ctx.submit_once(|cmd| unsafe {
            executor.record_carry_from(cmd, old);
            if warm_up {
                executor.record_warm_up(cmd);
            }
        })?;
        self.executor = executor;
        self.method = method;
        self.push.capacity = capacity;
        self.pool_resizes += 1;
        Ok(())
    }

    /// Triangles the prepared frame draws with their back faces culled (`RenderOptions::raster_cull`;
    /// 0 when it traces its primary hits).
    pub fn raster_culled_triangles(&self) -> u64 {
        self.culled_triangles
    }

    /// The options this renderer was made with.
    pub fn options(&self) -> &RenderOptions {
        &self.options
    }

    /// What the method planned (os-htex: layout, pool).
    pub fn method_plan(&self) -> &MethodPlan {
        &self.method
    }

    /// The os-uv plan, if this is os-uv.
    pub fn os_uv(&self) -> Option<&os_uv::Plan> {
        match &self.method {
            MethodPlan::OsUv(p) => Some(p),
            _ => None,
        }
    }

    /// The os-htex plan, if this is os-htex.
    pub fn os_htex(&self) -> Option<&os_htex::Plan> {
        match &self.method {
            MethodPlan::OsHtex(p) => Some(p),
            _ => None,
        }
    }

    /// The compiled graph (for export and stats).
    pub fn compiled(&self) -> &CompiledGraph {
        self.executor.compiled()
    }

    /// Frames recorded so far.
    pub fn frame(&self) -> u64 {
        self.executor.frame()
    }

    pub fn size(&self) -> (u32, u32) {
        (self.options.width, self.options.height)
    }

    /// Moves the camera from the next frame on (and stops following the scene's camera path).
    pub fn set_camera(&mut self, camera: &Camera) {
        self.camera = *camera;
        self.follow_path = false;
    }

    /// Places instance `instance` at `transform` (its base transform, under any animation of
    /// the scene) from the next frame on: the TLAS, object transforms and lights are updated in
    /// [`Renderer::prepare_frame`]; nothing else is rebuilt.
    pub fn set_instance_transform(
        &mut self,
        instance: usize,
        transform: Mat4,
    ) -> Result<(), GpuError> {
        let n = self.scene.instances.len();
        let inst = self.scene.instances.get_mut(instance).ok_or_else(|| {
            GpuError::Invalid(format!("instance {instance} does not exist (the scene has {n})"))
        })?;
        if !transform.is_finite() {
            return Err(GpuError::Invalid(format!(
                "instance {instance}: the transform is not finite"
            )));
        }
        inst.transform = transform;
        self.moved = true;
        Ok(())
    }

    /// Removes instance `instance` from the frame (`false`) or puts it back (`true`) from the next
    /// frame on: only the TLAS and the light list are rebuilt; its mesh, tables and (os-htex)
    /// layout stay, so putting it back costs the same.
    pub fn set_instance_visible(&mut self, instance: usize, visible: bool) -> Result<(), GpuError> {
        let n = self.visible.len();
        let v = self.visible.get_mut(instance).ok_or_else(|| {
            GpuError::Invalid(format!("instance {instance} does not exist (the scene has {n})"))
        })?;
        if *v != visible {
            *v = visible;
            self.moved = true;
        }
        Ok(())
    }

    /// Holds the scene's animation (instance transforms and camera path) at scene frame `at`, or
    /// lets it play again from the renderer's frame count (`None`, the default). Frames still
    /// advance, so temporal reuse and random streams go on.
    pub fn hold_animation(&mut self, at: Option<u32>) {
        if self.held_at != at {
            self.held_at = at;
            self.moved = true;
        }
    }

    /// Whether the last prepared frame took direct light per pixel (`DirectLight::Auto` follows
    /// the view; None before the first frame). Only the object-space methods read it.
    pub fn direct_light_per_pixel(&self) -> Option<bool> {
        self.last_view.as_ref().map(|v| v.1)
    }

    /// The scene frame the next frame shows (the held one, or the frame count).
    pub fn scene_frame(&self) -> u32 {
        self.held_at.unwrap_or(self.executor.frame() as u32)
    }

    /// CPU-side work before recording the next frame: moves animated or re-placed instances
    /// (TLAS rebuild, submitted and waited for on the context's queue) and sets the push
    /// constants. Call while the GPU does not use this renderer's scene.
    pub fn prepare_frame(&mut self) -> Result<(), GpuError> {
        if let Some(capacity) = self.pool_request.take() {
            self.resize_pool(capacity)?;
        }
        let frame = self.executor.frame() as u32;
        let scene_frame = self.held_at.unwrap_or(frame);
        // After a change through the API (an instance moved, removed or put back, the
        // animation held or released) nothing is carried from last frame.
        let mut shade_all = self.moved;
        let transforms = self.scene.at_frame(scene_frame);
        // Before the move: where the last frame drew the instances.
        let instances_held = transforms == self.scene_data.transforms();
        if (!self.scene.animation.is_empty() && frame > 0 && self.held_at.is_none()) || self.moved {
            self.scene_data.move_instances(&self.ctx, &self.scene, &transforms, &self.visible)?;
            self.moved = false;
        } else {
            self.scene_data.hold_still(&self.ctx)?;
        }
        if self.follow_path {
            self.camera = self.scene.camera_at(scene_frame);
        }
        if !self.raster_cullable.is_empty() {
            let cull = crate::raster::cull_modes(
                &self.scene,
                &self.raster_cullable,
                &self.scene_data.transforms(),
                &self.visible,
                self.camera.eye,
            );
            let triangles = self.scene.triangle_runs().map(|(_, n)| n);
            self.culled_triangles = cull
                .iter()
                .zip(triangles)
                .filter(|(c, _)| **c != shadel_rg::FaceCull::None)
                .map(|(_, n)| n)
                .sum();
            self.scene_data.set_raster_cull(&self.ctx, &cull)?;
        }
        // The shaders use the frame number only to seed their random streams.
        self.push.frame = frame.wrapping_add(self.options.seed.wrapping_mul(0x9e37_79b9));
        self.push.cam = GpuCameraFrame::new(
            &self.camera.frame(self.options.width, self.options.height),
            [0.0, 0.0],
        );
        self.push.light_count = self.scene_data.lights.lights.len() as u32;
        // The light holds still where the instances are last frame's (the first frame: where the
        // scene's own animation would keep them so); in object space a camera move changes no
        // texel's light, a moved instance may change all.
        let lit_still = !shade_all
            && match &self.last_view {
                Some(_) => instances_held,
                None => {
                    self.held_at.is_some() || self.scene.at_frame(scene_frame + 1) == transforms
                }
            };
        // The view holds still where the camera does too (the first frame: where its path would
        // keep it).
        let still = lit_still
            && match &self.last_view {
                Some((camera, _)) => *camera == self.camera,
                None => {
                    self.held_at.is_some()
                        || !self.follow_path
                        || self.scene.camera_at(scene_frame + 1) == self.camera
                }
            };
        self.lit_still_frames = if lit_still { self.lit_still_frames.saturating_add(1) } else { 0 };
        let flags = self.options.flags(still, self.lit_still_frames);
        // What the pool carries holds direct light or not by last frame's choice: a frame that
        // switches carries nothing, and the denoiser's histories, averages of the other kind of
        // estimate, start over.
        let switched = self.last_view.as_ref().is_some_and(|v| v.1 != flags.pixel_direct);
        shade_all |= switched;
        self.last_view = Some((self.camera, flags.pixel_direct));
        let mut flags = flags.pack();
        if switched {
            flags |= crate::frame::flags::DENOISE_RESET;
        }
        self.push.flags = if shade_all { flags | crate::frame::flags::SHADE_ALL } else { flags };
        self.executor.set_all_push_constants(bytemuck::bytes_of(&self.push));
        Ok(())
    }

    /// Records the frame into `cmd`. Call [`Renderer::prepare_frame`] first and
    /// [`Renderer::finish_frame`] once the submission completed.
    ///
    /// # Safety
    ///
    /// `cmd` is a command buffer of the renderer's device in the recording state, from a pool
    /// whose queue family runs compute (and graphics, when the frame rasterizes); the previous
    /// frame's submission has completed, or runs before this one on the same queue; and the
    /// renderer is dropped only once the device has finished every frame recorded with it.
    pub unsafe fn record(&mut self, cmd: vk::CommandBuffer) {
        self.ctx.cmd_zero_buffer(cmd, &self.stats);
        // SAFETY: this function's contract is the executor's.
        unsafe { self.executor.record(cmd) };
    }

    /// After the recorded frame completed on the GPU: its timings and stats (not the image).
    /// The default pool follows what the finished frames allocated: call it after every frame.
    pub fn finish_frame(&self) -> Result<FrameOutput, GpuError> {
        let timings = self.executor.timings().map_err(|e| GpuError::Invalid(e.to_string()))?;
        let stats = FrameStats::from_words(&self.ctx.read_pod::<u32>(&self.stats)?);
        if let Some(d) = &self.pool_demand {
            if let Some(c) = d.borrow_mut().observe(stats.allocated, stats.overflows > 0) {
                self.pool_request.set(Some(c));
            }
        }
        Ok(FrameOutput { image: Vec::new(), stats, timings })
    }

    /// Prepares, records, submits and waits for one frame, then reads back image and stats.
    pub fn render_frame(&mut self) -> Result<FrameOutput, GpuError> {
        self.prepare_frame()?;
        let ctx = self.ctx.clone();
        // SAFETY: `submit_once` hands in a recording command buffer of this device on its
        // compute and graphics queue and waits for it, so no frame is in flight after it.
        ctx.submit_once(|cmd| unsafe { self.record(cmd) })?;
        let mut out = self.finish_frame()?;
        out.image = self.ctx.read_pod(&self.image)?;
        Ok(out)
    }

    /// Reads a graph-owned buffer after a frame: the copy the frame wrote, or (`previous`) the
    /// one it read as history. A buffer without history has one copy, which `previous` reads too.
    pub fn read_graph_buffer(&self, name: &str, previous: bool) -> Result<Vec<u8>, GpuError> {
        let g = &self.executor.compiled().graph;
        let id = g
            .resources
            .iter()
            .position(|r| r.name == name)
            .ok_or_else(|| GpuError::Invalid(format!("no graph resource `{name}`")))?;
        let size = g.resources[id].desc.bytes();
        // After a frame the executor's "current" copy is the next frame's: the one just written
        // is its history view.
        let history =
            g.history_of(shadel_rg::ResourceId(id as u32)).map(|h| g.resource(h).name.as_str());
        let which = history.filter(|_| !previous).unwrap_or(name);
        let buf = self
            .executor
            .buffer(which)
            .ok_or_else(|| GpuError::Invalid(format!("`{which}` has no buffer")))?;
        self.ctx.read_raw(buf, size)
    }

    /// The frame number the last frame's shaders saw (`FramePush::frame`: the frame index mixed
    /// with the seed), which seeds their random streams ([`crate::frame::pixel_random`]).
    pub fn frame_seed(&self) -> u32 {
        self.push.frame
    }

    /// The visibility buffer of the last frame (os-htex's prez, with the mip level in `lod`).
    pub fn visibility(&self) -> Result<Vec<VisHit>, GpuError> {
        self.read_output("visibility")
    }

    /// One of the method's per-pixel outputs of the last frame ([`MethodPlan::outputs`]: os-htex
    /// `visibility`; ss-restir `motion`, `disocclusion`).
    pub fn read_output<T: bytemuck::Pod>(&self, name: &str) -> Result<Vec<T>, GpuError> {
        match self.outputs.iter().find(|(n, _)| *n == name) {
            Some((_, b)) => self.ctx.read_pod(b),
            None => {
                Err(GpuError::Invalid(format!("{} has no output `{name}`", self.options.method)))
            }
        }
    }

    /// Bytes on the GPU by resource class.
    pub fn memory(&self) -> MemoryReport {
        let c = self.executor.compiled();
        let g = &c.graph;
        let mut graph: Vec<(String, u64)> = Vec::new();
        for (r, res) in g.resources.iter().enumerate() {
            let live = c.allocates(&res.name)
                || matches!(res.lifetime, Lifetime::Imported { .. })
                    && c.order
                        .iter()
                        .any(|&n| g.nodes[n].uses.iter().any(|u| u.resource.0 as usize == r));
            if !live {
                continue;
            }
            let name = res.name.strip_suffix(".history").unwrap_or(&res.name);
            match graph.iter_mut().find(|(n, _)| n == name) {
                Some((_, b)) => *b += res.desc.bytes(),
                None => graph.push((name.to_string(), res.desc.bytes())),
            }
        }
        MemoryReport {
            scene: self.scene_data.bytes(),
            graph,
            aliased_bytes_saved: c.aliasing.bytes_saved(),
        }
    }

    /// Bytes of the ReSTIR GI reservoirs (both copies; 0 without GI).
    pub fn reservoir_bytes(&self) -> u64 {
        self.memory().resource("reservoirs")
    }

    /// Bytes per reservoir.
    pub const RESERVOIR_BYTES: u64 = RESERVOIR_BYTES;

    /// The GPU context.
    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }
}
