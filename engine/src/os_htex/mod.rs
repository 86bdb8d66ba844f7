//! os-htex: virtualized object-space shading on Htex (DESIGN §1), direct lighting. The whole
//! frame is one render graph, declared in [`graph`] below: clear → prez → allocate →
//! (remap: mark + allocate, run only after an overflow) × rounds → shade → gather.
//!
//! ```no_run
//! use shadel_engine::{gpu::{GpuConfig, GpuContext}, scene::Scene, os_htex::{OsHtex, OsHtexOptions}};
//! let ctx = GpuContext::new(&GpuConfig::from_env()).unwrap();
//! let scene = Scene::load("scenes/cornell.toml").unwrap();
//! let mut r = OsHtex::new(&ctx, &scene, &OsHtexOptions { width: 64, height: 64, ..Default::default() }).unwrap();
//! let frame = r.render_frame().unwrap();
//! println!("{} shadels allocated, {:.2} ms", frame.stats.allocated, frame.timings.total_ms);
//! ```

pub mod restir;
mod scene_data;

use std::collections::HashMap;

use ash::vk;
use shadel_rg::{
    compile, Access, BufferDesc as RgBuffer, Dispatch, Executor, ExternalSet, FrameTimings, Graph, GraphBuilder, Imported, Lifetime, Shader,
};

use crate::gpu::{Buffer, GpuContext, GpuError};
use crate::htex::{auto_density, bake_scene, AtlasConfig, BakedLayout, MeshOptions};
use crate::scene::Scene;
use crate::shaders;
use crate::virtual_texture::{allocate, persistent_occupancy, VtGeometry};
use crate::visibility::{GpuCameraFrame, VisHit};
pub use scene_data::{GpuMaterial, GpuObjectInfo, SceneData};

/// Remap rounds unrolled in the graph: each raises the mip bias by one, so 7 rounds reach the
/// coarsest level of any object (at most 8 levels).
pub const REMAP_ROUNDS: u32 = 7;

/// Feature of the shade node: the scene has emissive triangles (without, irradiance is zero and
/// the pool keeps its cleared contents).
pub const FEATURE_LIGHTS: &str = "lights";

/// Feature of remap round `r`: some object has more than `r + 1` levels, so raising the bias a
/// (r + 1)-th time can still free memory.
pub fn remap_feature(r: u32) -> String {
    format!("remap-round-{r}")
}

/// The features a scene needs: lights if it has emitters, and as many remap rounds as its
/// deepest mip chain can use.
pub fn scene_features(baked: &BakedLayout, lights: usize, bounces: u32) -> Vec<String> {
    let max_levels = baked.objects.iter().map(|o| o.layout.levels).max().unwrap_or(1);
    let mut f: Vec<String> = (0..max_levels.saturating_sub(1).min(REMAP_ROUNDS)).map(remap_feature).collect();
    if lights > 0 {
        f.push(FEATURE_LIGHTS.into());
        if bounces > 0 {
            f.push(FEATURE_GI.into());
        }
    }
    f
}

/// Push constants of every node. Mirrors `Frame` in `shaders_glsl/include/frame.glsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FramePush {
    pub cam: GpuCameraFrame,
    pub frame: u32,
    pub capacity: u32,
    pub extent: u32,
    pub light_count: u32,
    pub samples: u32,
    pub group_count: u32,
    pub rounds: u32,
    pub flags: u32,
}

/// Settings of the os-htex renderer.
#[derive(Clone, Debug)]
pub struct OsHtexOptions {
    pub width: u32,
    pub height: u32,
    /// Light samples per texel per frame.
    pub samples: u32,
    /// Physical shadel slots; None: the persistent layer plus 16 per 64 pixels.
    pub pool_slots: Option<u32>,
    /// A layout baked by `shadel bake` (else one is built at load time).
    pub layout: Option<BakedLayout>,
    /// Atlas settings for a layout built at load time (density None: `auto_density`).
    pub virtual_extent: u32,
    pub texel_density: Option<f32>,
    pub max_quad_resolution: u32,
    /// ReSTIR GI: indirect bounces after direct lighting (0: direct lighting only).
    pub bounces: u32,
    /// Spatial neighbours per texel (at most 8).
    pub spatial: u32,
    /// Radius of the spatial random walks, in texels of the texel's level (1..=255).
    pub spatial_radius: u32,
    /// Cap on a reservoir's M through temporal reuse.
    pub m_cap: u32,
    /// Bias correction: `basic` (MIS-like normalization) when true, `none` (1/M) when false.
    pub bias_basic: bool,
    /// Take the persistent layer's co-located reservoir where a texel has no history.
    pub fallback: bool,
    /// Added to every pixel's Htex mip level. −1 (the default) shades 2×2 texels per pixel
    /// footprint: on the Cornell box at 64² it halves the error of the texel-space
    /// interpolation against the pixel-exact reference (BENCHMARKS.md), for ~4× the shadels.
    pub lod_bias: f32,
}

impl Default for OsHtexOptions {
    fn default() -> Self {
        OsHtexOptions {
            width: 256,
            height: 256,
            samples: 2,
            pool_slots: None,
            layout: None,
            virtual_extent: 4096,
            texel_density: None,
            max_quad_resolution: 64,
            bounces: 0,
            spatial: 3,
            spatial_radius: 6,
            m_cap: 20,
            bias_basic: true,
            fallback: true,
            lod_bias: -1.0,
        }
    }
}

/// What the shaders count per frame. Mirrors the `STAT_*` words of `frame.glsl`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FrameStats {
    pub covered_pixels: u32,
    pub marked_shadels: u32,
    /// Slots allocated, class padding included.
    pub allocated: u32,
    pub bias: u32,
    pub overflows: u32,
    pub sanitized: u32,
    pub gather_misses: u32,
    /// Slots that held a shadel of some object (padding and empty shadels excluded).
    pub shaded_shadels: u32,
    /// Workgroups the remap nodes ran: 0 unless something overflowed.
    pub remap_work: u32,
}

/// One rendered frame.
pub struct FrameOutput {
    /// Linear RGB per pixel, row 0 at the top.
    pub image: Vec<[f32; 4]>,
    pub stats: FrameStats,
    pub timings: FrameTimings,
}

fn sh(name: &'static str, spirv: &'static [u8]) -> Shader {
    Shader { name, spirv }
}

/// Feature of the spatial-reuse node: ReSTIR GI is on (bounces > 0 and the scene has lights).
pub const FEATURE_GI: &str = "gi";

/// Bytes of one ReSTIR GI reservoir (`reservoir.glsl`).
pub const RESERVOIR_BYTES: u64 = 32;

/// Declares the os-htex frame graph. `groups`: shadel groups; `capacity`: pool slots.
/// `lod_bias` is added to every pixel's mip level (prez's specialization constant); `m_cap` caps
/// a reservoir's M through temporal reuse (shade's).
pub fn graph(width: u32, height: u32, groups: u32, capacity: u32, lod_bias: f32, m_cap: u32) -> Graph {
    let pixels = width as u64 * height as u64;
    let mut g = GraphBuilder::new();
    let import_out = Lifetime::Imported { before: Access::None, after: Access::Transfer };
    let mut occupancy = g.buffer("occupancy", RgBuffer { size: 8 * groups as u64 }, Lifetime::Transient);
    let persistent = g.buffer("persistent layer", RgBuffer { size: 8 * groups as u64 }, Lifetime::Imported { before: Access::Transfer, after: Access::None });
    let mut scratch = g.buffer("group ranks", RgBuffer { size: 4 * groups as u64 }, Lifetime::Transient);
    let mut frame_state = g.buffer("frame state", RgBuffer { size: 16 }, Lifetime::Transient);
    let mut stats = g.buffer("stats", RgBuffer { size: 64 }, import_out);
    // Engine-owned, so tests and tools can read what prez saw.
    let mut vis = g.buffer("visibility", RgBuffer { size: pixels * std::mem::size_of::<VisHit>() as u64 }, import_out);
    let mut page_table = g.buffer("page table", RgBuffer { size: 16 * groups as u64 }, Lifetime::Persistent { history: true });
    let mut slots = g.buffer("slot list", RgBuffer { size: 4 * capacity as u64 }, Lifetime::Transient);
    let mut pool = g.buffer("pool", RgBuffer { size: 64 * 16 * capacity as u64 }, Lifetime::Persistent { history: true });
    let mut reservoirs = g.buffer("reservoirs", RgBuffer { size: 64 * RESERVOIR_BYTES * capacity as u64 }, Lifetime::Persistent { history: true });
    let reservoirs_history = g.history(&reservoirs).expect("reservoirs keep history");
    let page_table_history = g.history(&page_table).expect("the page table keeps history");
    let mut args = g.buffer("dispatch args", RgBuffer { size: 4 * (6 * REMAP_ROUNDS as u64 + 4) }, Lifetime::Transient);
    let mut image = g.buffer("image", RgBuffer { size: 16 * pixels }, import_out);

    let pixel_groups = Dispatch::Fixed([width.div_ceil(8), height.div_ceil(8), 1]);
    // Every node takes the frame's push constants (set per frame by `OsHtex::render_frame`).
    let push = [0u8; std::mem::size_of::<FramePush>()];
    g.node("clear", sh("clear", shaders::CLEAR))
        .push_constants(&push)
        .write(&mut occupancy)
        .write(&mut frame_state)
        .write(&mut stats)
        .dispatch(Dispatch::Fixed([(2 * groups).max(16).div_ceil(64), 1, 1]));
    g.node("prez", sh("prez", shaders::PREZ)).push_constants(&push).spec(&[lod_bias.to_bits()]).write(&mut vis).read_write(&mut occupancy).read_write(&mut stats).external().dispatch(pixel_groups);
    // Round 0 always runs; remap round r runs (indirectly) only after round r overflowed.
    for round in 0..=REMAP_ROUNDS {
        let name = if round == 0 { "allocate".to_string() } else { format!("remap{} allocate", round - 1) };
        let feature = (round > 0).then(|| remap_feature(round - 1));
        if round > 0 {
            g.node(&format!("remap{} mark", round - 1), sh("remap_mark", shaders::REMAP_MARK))
                .feature(feature.as_deref().unwrap())
                .push_constants(&push)
                .read(&vis)
                .read(&frame_state)
                .read_write(&mut occupancy)
                .read_write(&mut stats)
                .external()
                .dispatch_indirect(&args, 24 * (round - 1) as u64);
        }
        let mut n = g.node(&name, sh("allocate", shaders::ALLOCATE)).push_constants(&push).read_write(&mut occupancy).read(&persistent);
        // Round 0 makes the allocation; a remap round updates it in place, so when the round is
        // culled its readers see the allocation as the earlier rounds left it.
        n = if round == 0 {
            n.write(&mut scratch).write(&mut page_table).write(&mut slots)
        } else {
            n.read_write(&mut scratch).read_write(&mut page_table).read_write(&mut slots)
        };
        n = n.read_write(&mut frame_state);
        // A remap allocator reads its own dispatch arguments, then rewrites the later rounds'.
        n = if round == 0 {
            n.dispatch(Dispatch::Fixed([1, 1, 1])).write(&mut args)
        } else {
            n.dispatch_indirect(&args, 24 * (round - 1) as u64 + 12).read_write(&mut args)
        };
        n = n.read_write(&mut stats).spec(&[round]);
        if let Some(f) = &feature {
            n.feature(f);
        }
    }
    g.node("shade", sh("shade", shaders::SHADE))
        .feature(FEATURE_LIGHTS)
        .push_constants(&push)
        .spec(&[m_cap.max(1)])
        .read(&slots)
        // In place: without lights the node is culled and the gather reads the cleared pool.
        .read_write(&mut pool)
        .read_write(&mut stats)
        .write(&mut reservoirs)
        .read(&reservoirs_history)
        .read(&page_table_history)
        .external()
        .dispatch_indirect(&args, 24 * REMAP_ROUNDS as u64);
    g.node("spatial", sh("spatial", shaders::SPATIAL))
        .feature(FEATURE_GI)
        .push_constants(&push)
        .read(&slots)
        .read(&reservoirs)
        .read(&page_table)
        .read_write(&mut pool)
        .read_write(&mut stats)
        .external()
        .dispatch_indirect(&args, 24 * REMAP_ROUNDS as u64);
    g.node("gather", sh("gather", shaders::GATHER))
        .push_constants(&push)
        .read(&vis)
        .read(&page_table)
        .read(&pool)
        .read(&frame_state)
        .write(&mut image)
        .read_write(&mut stats)
        .external()
        .dispatch(pixel_groups);
    g.output(&image);
    g.output(&stats);
    g.output(&vis);
    g.build()
}

/// Everything decided before touching the GPU: the layout, the virtual texture, the pool, the
/// graph and the features the scene needs (for `shadel graph` and for [`OsHtex::new`]).
pub struct Plan {
    pub baked: BakedLayout,
    pub vt: VtGeometry,
    pub persistent: Vec<u64>,
    pub persistent_slots: u32,
    pub capacity: u32,
    pub graph: Graph,
    pub features: Vec<String>,
}

impl Plan {
    pub fn new(scene: &Scene, options: &OsHtexOptions) -> Result<Self, GpuError> {
        let baked = match &options.layout {
            Some(b) => b.clone(),
            None => {
                let config = AtlasConfig {
                    virtual_extent: options.virtual_extent,
                    texel_density: options.texel_density.unwrap_or_else(|| auto_density(scene)),
                    max_quad_resolution: options.max_quad_resolution,
                    ..Default::default()
                };
                bake_scene(scene, &MeshOptions::default(), &config, |_, _, _| {}).map_err(|e| GpuError::Invalid(e.to_string()))?
            }
        };
        let extent = baked.atlas.config.virtual_extent;
        if !extent.is_multiple_of(64) {
            return Err(GpuError::Invalid(format!("virtual extent {extent} is not a multiple of 64")));
        }
        let vt = VtGeometry { extent };
        let persistent = persistent_occupancy(&baked.atlas, &vt);
        let persistent_slots = allocate(&persistent, u32::MAX).total;
        let capacity = options.pool_slots.unwrap_or(persistent_slots + 16 * (options.width * options.height).div_ceil(64));
        if capacity < persistent_slots {
            return Err(GpuError::Invalid(format!(
                "a pool of {capacity} shadel slots cannot hold the persistent layer ({persistent_slots} slots); raise the pool size"
            )));
        }
        let lights = crate::shading::LightList::build(scene, &scene.at_frame(0)).lights.len();
        let features = scene_features(&baked, lights, options.bounces);
        let graph = graph(options.width, options.height, vt.group_count(), capacity, options.lod_bias, options.m_cap);
        Ok(Plan { baked, vt, persistent, persistent_slots, capacity, graph, features })
    }
}

/// The os-htex renderer for one scene.
pub struct OsHtex {
    ctx: GpuContext,
    pub baked: BakedLayout,
    pub vt: VtGeometry,
    pub capacity: u32,
    pub persistent_slots: u32,
    pub scene_data: SceneData,
    executor: Executor,
    stats: Buffer,
    image: Buffer,
    visibility: Buffer,
    _persistent: Buffer,
    push: FramePush,
    width: u32,
    height: u32,
    /// Kept for animated scenes: instances move every frame.
    scene: Option<Scene>,
}

impl OsHtex {
    /// Bakes (or takes) the layout, uploads the scene at its frame-0 transforms and compiles
    /// the graph.
    pub fn new(ctx: &GpuContext, scene: &Scene, options: &OsHtexOptions) -> Result<Self, GpuError> {
        let Plan { baked, vt, persistent, persistent_slots, capacity, graph: g, features } = Plan::new(scene, options)?;
        let extent = vt.extent;
        let transforms = scene.at_frame(0);
        let scene_data = SceneData::build(ctx, scene, &transforms, &baked, &vt)?;
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let persistent_buf = ctx.upload_buffer("persistent layer", storage, bytemuck::cast_slice(&persistent))?;
        let stats = ctx.zeroed_buffer("stats", storage, 64)?;
        let image = ctx.zeroed_buffer("image", storage, 16 * options.width as u64 * options.height as u64)?;
        let visibility = ctx.zeroed_buffer("visibility", storage, std::mem::size_of::<VisHit>() as u64 * options.width as u64 * options.height as u64)?;
        let features: Vec<&str> = features.iter().map(String::as_str).collect();
        let compiled = compile(&g, &features).map_err(|e| GpuError::Invalid(format!("os-htex graph: {e}")))?;
        let imports = HashMap::from([
            ("persistent layer".to_string(), Imported::Buffer(persistent_buf.raw())),
            ("stats".to_string(), Imported::Buffer(stats.raw())),
            ("image".to_string(), Imported::Buffer(image.raw())),
            ("visibility".to_string(), Imported::Buffer(visibility.raw())),
        ]);
        let external = ExternalSet { layout: scene_data.bind_group.layout(), set: scene_data.bind_group.set() };
        let executor = Executor::new(ctx.rg_device(), compiled, &imports, Some(external)).map_err(|e| GpuError::Invalid(format!("os-htex graph: {e}")))?;
        let frame = scene.camera.frame(options.width, options.height);
        let push = FramePush {
            cam: GpuCameraFrame::new(&frame, [0.0, 0.0]),
            frame: 0,
            capacity,
            extent,
            light_count: scene_data.lights.lights.len() as u32,
            samples: options.samples.max(1),
            group_count: vt.group_count(),
            rounds: REMAP_ROUNDS,
            flags: options.bounces.min(255)
                | (!options.fallback as u32) << 8
                | (options.bias_basic as u32) << 9
                | options.spatial.min(8) << 16
                | options.spatial_radius.clamp(1, 255) << 24,
        };
        Ok(OsHtex {
            ctx: ctx.clone(),
            baked,
            vt,
            capacity,
            persistent_slots,
            scene_data,
            executor,
            stats,
            image,
            visibility,
            _persistent: persistent_buf,
            push,
            width: options.width,
            height: options.height,
            scene: (!scene.animation.is_empty()).then(|| scene.clone()),
        })
    }

    /// The compiled graph (for export and stats).
    pub fn compiled(&self) -> &shadel_rg::CompiledGraph {
        self.executor.compiled()
    }

    /// Renders the next frame and reads back the image and stats.
    pub fn render_frame(&mut self) -> Result<FrameOutput, GpuError> {
        self.push.frame = self.executor.frame() as u32;
        if let Some(scene) = &self.scene {
            if self.push.frame > 0 {
                let transforms = scene.at_frame(self.push.frame);
                self.scene_data.move_instances(&self.ctx, scene, &transforms)?;
            }
        }
        self.executor.set_all_push_constants(bytemuck::bytes_of(&self.push));
        let ex = &mut self.executor;
        self.ctx.submit_once(|cmd| ex.record(cmd))?;
        let timings = self.executor.timings().map_err(|e| GpuError::Invalid(e.to_string()))?;
        let s: Vec<u32> = self.ctx.read_pod(&self.stats)?;
        let stats = FrameStats {
            covered_pixels: s[0],
            marked_shadels: s[1],
            allocated: s[2],
            bias: s[3],
            overflows: s[4],
            sanitized: s[5],
            gather_misses: s[6],
            shaded_shadels: s[7],
            remap_work: s[8],
        };
        let image: Vec<[f32; 4]> = self.ctx.read_pod(&self.image)?;
        Ok(FrameOutput { image, stats, timings })
    }

    /// Bytes of the page table (both copies) and of the pool (both copies).
    pub fn memory(&self) -> (u64, u64) {
        (2 * 16 * self.vt.group_count() as u64, 2 * 64 * 16 * self.capacity as u64)
    }

    /// Bytes of the reservoirs (both copies; allocated even when GI is off).
    pub fn reservoir_bytes(&self) -> u64 {
        2 * 64 * RESERVOIR_BYTES * self.capacity as u64
    }

    /// Bytes a fully resident atlas would take at the pool's 16 B per texel.
    pub fn resident_bytes(&self) -> u64 {
        self.baked
            .objects
            .iter()
            .map(|o| (0..o.layout.levels).map(|l| (o.layout.cols * o.layout.rows) as u64 * (o.layout.resolution(l) as u64).pow(2)).sum::<u64>())
            .sum::<u64>()
            * 16
    }

    /// Reads a graph-owned buffer (this frame's copy of a persistent one, after a frame).
    pub fn read_graph_buffer(&self, name: &str, previous: bool) -> Result<Vec<u8>, GpuError> {
        let g = &self.executor.compiled().graph;
        let id = g.resources.iter().position(|r| r.name == name).ok_or_else(|| GpuError::Invalid(format!("no graph resource `{name}`")))?;
        let size = g.resources[id].desc.bytes();
        // After a frame the executor's "current" copy is the next frame's: the one just written
        // is its history view.
        let which = if previous { name.to_string() } else { format!("{name}.history") };
        let buf = self.executor.buffer(&which).ok_or_else(|| GpuError::Invalid(format!("`{which}` has no buffer")))?;
        self.ctx.read_raw(buf, size)
    }

    /// The visibility buffer of the last frame (prez's, with the mip level in `lod`).
    pub fn visibility(&self) -> Result<Vec<VisHit>, GpuError> {
        self.ctx.read_pod(&self.visibility)
    }

    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }
}
