//! os-htex: virtualized object-space shading on Htex with ReSTIR GI. This module declares its
//! frame's nodes ([`declare`]): clear → prez → allocate → (remap: mark + allocate, run only
//! after an overflow) × rounds → shade → spatial → gather, and plans what they need before any
//! GPU work ([`Plan`]: the layout, the virtual texture, the pool). The renderer that runs it is
//! [`crate::render::Renderer`].
//!
//! ```
//! use shadel_engine::{render::{Method, RenderOptions, RenderPlan}, scene::Scene};
//! let scene = Scene::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/cornell.toml")).unwrap();
//! let options = RenderOptions::for_scene(&scene, Method::OsHtex);
//! let plan = RenderPlan::new(&scene, &options).unwrap();
//! let compiled = plan.compile().unwrap();
//! assert!(compiled.runs("prez") && compiled.runs("spatial")); // the scene's 2 bounces: GI on
//! ```

pub mod restir;

use shadel_rg::{Access, BufferDesc as RgBuffer, BufferHandle, Dispatch, GraphBuilder, Lifetime, Shader};

use crate::frame::{args, shade_list, FramePush};
use crate::htex::{bake_scene, AtlasConfig, BakedLayout, CreaseRule, DensityRule, MeshOptions};
use crate::render::{FrameIo, OptionsError, RestirOptions};
use crate::scene::Scene;
use crate::shaders;
use crate::virtual_texture::{allocate, full_occupancy, htex_rects, persistent_occupancy, used_groups, VtGeometry, VtRect};
use crate::visibility::VisHit;
/// Remap rounds unrolled in the graph (each runs only after the allocation before it overflowed):
/// the first raises the mip bias by as many levels as the overflow asks for
/// ([`crate::virtual_texture::remap_bias`]), the second, should that still not fit, moves every
/// pixel to its object's coarsest level, where only the always-resident persistent layer is
/// marked. Two rounds bound the remap work whatever the mip chain; a round costs two nodes even
/// when it dispatches nothing (0.15–0.2 ms each on lavapipe, barrier waits included), so the
/// rounds are culled where no frame can overflow the pool ([`can_overflow`]).
pub const REMAP_ROUNDS: u32 = 2;

/// Feature of the shade node: the scene has emissive triangles (without, irradiance is zero and
/// the pool keeps its cleared contents).
pub const FEATURE_LIGHTS: &str = "lights";

/// Feature of remap round `r`: a frame can mark more shadels than the pool holds
/// ([`can_overflow`]), so raising the bias may be needed to free memory.
pub fn remap_feature(r: u32) -> String {
    format!("remap-round-{r}")
}

/// Whether a frame can mark more shadels than a pool of `capacity` slots holds: not when every
/// shadel of every level of `rects` fits at once (the allocator's slot count only grows with the
/// marks), as when every object has one level, whose persistent layer always fits. Where it
/// cannot, the remap rounds would never dispatch anything and their nodes are culled.
///
/// ```
/// use shadel_engine::os_htex::can_overflow;
/// use shadel_engine::virtual_texture::{VtGeometry, VtRect};
/// let vt = VtGeometry { extent: 1024 };
/// let fine = VtRect { object: 0, level: 0, origin: [0, 0], size: [256, 256], coarsest: false }; // 32 × 32 shadels
/// let coarse = VtRect { object: 0, level: 1, origin: [256, 0], size: [128, 128], coarsest: true };
/// assert!(!can_overflow(&[fine, coarse], &vt, 1280));
/// assert!(can_overflow(&[fine, coarse], &vt, 1100));
/// assert!(!can_overflow(&[coarse], &vt, 256)); // one level: only the persistent layer
/// ```
pub fn can_overflow(rects: &[VtRect], vt: &VtGeometry, capacity: u32) -> bool {
    allocate(&full_occupancy(rects, vt), u32::MAX).total > capacity
}

/// The features of an object-space frame: the remap rounds where a frame can overflow the pool
/// ([`can_overflow`]), lights if the scene has emitters, GI when ReSTIR GI runs.
///
/// ```
/// use shadel_engine::os_htex::features_for;
/// assert!(features_for(false, 0, false).is_empty()); // nothing can overflow, no lights: nothing to add
/// assert_eq!(features_for(true, 2, true), ["remap-round-0", "remap-round-1", "lights", "gi"]);
/// ```
pub fn features_for(remap: bool, lights: usize, gi: bool) -> Vec<String> {
    let rounds = if remap { REMAP_ROUNDS } else { 0 };
    let mut f: Vec<String> = (0..rounds).map(remap_feature).collect();
    if lights > 0 {
        f.push(FEATURE_LIGHTS.into());
    }
    if gi {
        f.push(FEATURE_GI.into());
    }
    f
}

/// Settings of os-htex (the method-independent ones live in [`crate::render::RenderOptions`]).
#[derive(Clone, Debug)]
pub struct OsHtexOptions {
    /// Physical shadel slots; None: the persistent layer plus 16 per 64 pixels, at most
    /// [`MAX_POOL_SLOTS`].
    pub pool_slots: Option<u32>,
    /// A layout baked by `shadel bake` (else one is built at load time).
    pub layout: Option<BakedLayout>,
    /// Atlas settings for a layout built at load time (density None: per object, `htex::object_density`).
    pub virtual_extent: u32,
    pub texel_density: Option<f32>,
    pub max_quad_resolution: u32,
    /// Take the persistent layer's co-located reservoir where a texel has no history.
    pub fallback: bool,
    /// Added to every pixel's Htex mip level ([`DEFAULT_LOD_BIAS`]: one texel per pixel
    /// footprint; −1 shades 2×2 texels per footprint, for 2–4× the shadels).
    pub lod_bias: f32,
    /// How far the pixel footprint's major axis may coarsen the mip level beyond its minor axis
    /// (1, the default: the major axis alone). 2 also keeps a thin object's two sides from
    /// blending at grazing views (thin-slab test: relMSE 0.0069 → 0.00004), but the crease rule
    /// does that already at 1, and 2 more than doubles the shadels the repository's scenes
    /// request at 64² (the default pool then overflows and remap coarsens the image again).
    pub max_anisotropy: f32,
    /// Edges whose faces' normals differ by more than this many degrees are creases: the Htex
    /// filter (gather) and prez's footprint do not blend across them ([`CreaseRule`]). 180
    /// blends across every edge.
    pub crease_angle: f32,
    /// Frames between two shadings of a shadel ([`DEFAULT_SHADE_INTERVAL`]; 1: every frame).
    /// With N > 1 each frame shades about 1/N of the resident shadels (staggered per shadel) and
    /// carries the others' texels from last frame through last frame's page table (shadels not
    /// resident last frame are always shaded): about 1/N of the shading rays, with irradiance up
    /// to N − 1 frames old.
    pub shade_interval: u32,
    /// Frames between two shadings of a texel of the persistent layer no pixel reads this frame
    /// (it serves disocclusions and temporal fallback) ([`DEFAULT_PERSISTENT_INTERVAL`]); longer
    /// where the layer is large against the image ([`persistent_interval_for`]).
    pub persistent_interval: u32,
    /// The most texels of the persistent layer per image pixel a frame refreshes
    /// ([`PERSISTENT_REFRESH_PER_PIXEL`]); None: `persistent_interval` as it is.
    pub persistent_refresh_per_pixel: Option<f64>,
    /// Mark and filter the two mip levels around each pixel's level (true), or only the nearest
    /// whole level ([`DEFAULT_TRILINEAR`]): 0.55–0.8× the shadels, with steps where the level
    /// changes.
    pub trilinear: bool,
    /// Shade every texel of a shadel a pixel reads (true), or only the texels the pixels'
    /// filters read ([`DEFAULT_WHOLE_SHADELS`]: the texel masks prez marks and allocate moves into
    /// the slots).
    pub whole_shadels: bool,
    /// Where a pixel's footprint spans at least one of an object's coarsest texels along every
    /// axis, read one of the filter's taps, drawn by weight per pixel and frame, instead of all
    /// of them ([`DEFAULT_COARSE_STOCHASTIC`]; stochastic filtering: its mean over frames is the
    /// filter's; `htex::texture::coarse_one_tap`, `virtual_texture::stored_lod`): a mesh of
    /// triangles smaller than a pixel then shades about one texel per pixel.
    pub coarse_stochastic: bool,
}

/// Default [`OsHtexOptions::coarse_stochastic`] (BENCHMARKS.md, issue 15).
pub const DEFAULT_COARSE_STOCHASTIC: bool = true;

/// Default [`OsHtexOptions::whole_shadels`] (BENCHMARKS.md, issue 15).
pub const DEFAULT_WHOLE_SHADELS: bool = false;

/// Default [`OsHtexOptions::shade_interval`]: chosen with the harness at equal time
/// (`benches/shade_interval.toml`, BENCHMARKS.md): shading each shadel every 2 frames lowers
/// relMSE × ms per frame by 0.6–0.7× on the moving scenes and the error at equal time on the
/// static Cornell box at budgets up to 400 ms, and ties at longer budgets.
pub const DEFAULT_SHADE_INTERVAL: u32 = 2;

/// Default [`OsHtexOptions::lod_bias`]: chosen with the harness at equal time
/// (`benches/lod_bias.toml`, BENCHMARKS.md): against −1, at 128² and 256², 0.5–0.7× the frame
/// time and 0.35–0.6× the rays on the Cornell box and the moving scene, a lower error at equal
/// time on the Cornell box (and a lower converged error: 0.0046 → 0.0038 at 256²), 0.47–0.52×
/// the relMSE × ms on the moving scene, with 1.08–1.10× its per-frame relMSE; a tie on the table.
pub const DEFAULT_LOD_BIAS: f32 = 0.0;

/// Default [`OsHtexOptions::persistent_interval`] (BENCHMARKS.md, issue 15).
pub const DEFAULT_PERSISTENT_INTERVAL: u32 = 8;

/// The longest [`OsHtexOptions::persistent_interval`].
pub const MAX_PERSISTENT_INTERVAL: u32 = 64;

/// Default [`OsHtexOptions::persistent_refresh_per_pixel`]: at most this many texels of the
/// persistent layer per image pixel get their reservoirs in a frame, so a persistent layer large
/// against the image is refreshed less often than `persistent_interval` (the table at 64²: 15
/// layer texels per covered pixel, which at interval 8 cost more rays than everything else in
/// the frame; BENCHMARKS.md, issue 15).
pub const PERSISTENT_REFRESH_PER_PIXEL: f64 = 0.5;

/// The persistent interval a frame of `pixels` pixels runs with: `requested`, or longer where
/// the layer's `persistent_shadels` would refresh more than `refresh_per_pixel` texels per pixel
/// per frame (at most [`MAX_PERSISTENT_INTERVAL`]).
///
/// ```
/// use shadel_engine::os_htex::persistent_interval_for;
/// assert_eq!(persistent_interval_for(8, Some(0.5), 100, 64 * 64), 8);
/// // 512 shadels of 64 texels against 0.5 × 4096 pixels: once every 16 frames.
/// assert_eq!(persistent_interval_for(8, Some(0.5), 512, 64 * 64), 16);
/// assert_eq!(persistent_interval_for(1, None, 512, 64 * 64), 1);
/// ```
pub fn persistent_interval_for(requested: u32, refresh_per_pixel: Option<f64>, persistent_shadels: u32, pixels: u64) -> u32 {
    let Some(per_pixel) = refresh_per_pixel else { return requested.max(1) };
    let budget = (per_pixel * pixels as f64).max(1.0);
    let needed = (64.0 * persistent_shadels as f64 / budget).ceil().min(MAX_PERSISTENT_INTERVAL as f64) as u32;
    requested.max(1).max(needed)
}

/// Default [`OsHtexOptions::trilinear`]: nearest-level marking and filtering wins at equal time
/// on every scene of the harness' sweep (BENCHMARKS.md) and lowers the static Cornell box's
/// converged error too (0.0020 → 0.0017); per-frame error on moving scenes rises 1.1–1.5×.
pub const DEFAULT_TRILINEAR: bool = false;

/// Default [`OsHtexOptions::crease_angle`] in degrees. Shading uses face normals, so irradiance
/// is discontinuous at every edge between faces that are not coplanar, and blending across any
/// of them only adds error: on meshes lit in a box (64², direct light, `cargo bench --bench
/// error_split`) the interpolation error falls steadily from 180° to 1° (bunny 0.00135 → 0.00019,
/// spot 0.00094 → 0.00011, torus 0.0026 → 0.00001, fandisk 0.011 → none measurable). 1° leaves
/// numerically noisy triangulations of one plane smooth.
pub const DEFAULT_CREASE_ANGLE: f32 = 1.0;

impl OsHtexOptions {
    /// The persistent interval a frame of `pixels` pixels runs with, for a persistent layer of
    /// `persistent_shadels` ([`persistent_interval_for`]).
    pub fn persistent_interval_at(&self, persistent_shadels: u32, pixels: u64) -> u32 {
        persistent_interval_for(self.persistent_interval, self.persistent_refresh_per_pixel, persistent_shadels, pixels)
    }

    pub fn crease(&self) -> CreaseRule {
        CreaseRule::from_degrees(self.crease_angle)
    }

    /// How prez marks and the gather reads each pixel's texels.
    pub fn pixel_filter(&self) -> crate::htex::texture::PixelFilter {
        crate::htex::texture::PixelFilter { crease: self.crease(), coarse_stochastic: self.coarse_stochastic }
    }

    /// The Htex layout these options give `scene`: the baked one, else one built now (the
    /// scene file's or the per-object density, fitted to the virtual extent). os-uv matches its
    /// density.
    pub fn layout_for(&self, scene: &Scene) -> Result<BakedLayout, crate::htex::AtlasError> {
        if let Some(b) = &self.layout {
            return Ok(b.clone());
        }
        let config = AtlasConfig {
            virtual_extent: self.virtual_extent,
            texel_density: self.texel_density.unwrap_or(AtlasConfig::default().texel_density),
            max_quad_resolution: self.max_quad_resolution,
            ..Default::default()
        };
        let rule = if self.texel_density.is_some() { DensityRule::Fixed } else { DensityRule::PerObject };
        bake_scene(scene, &MeshOptions::default(), &config, rule, |_, _, _| {})
    }
}

impl Default for OsHtexOptions {
    fn default() -> Self {
        OsHtexOptions {
            pool_slots: None,
            layout: None,
            virtual_extent: crate::htex::atlas::DEFAULT_VIRTUAL_EXTENT,
            texel_density: None,
            max_quad_resolution: 64,
            fallback: true,
            lod_bias: DEFAULT_LOD_BIAS,
            max_anisotropy: 1.0,
            crease_angle: DEFAULT_CREASE_ANGLE,
            shade_interval: DEFAULT_SHADE_INTERVAL,
            persistent_interval: DEFAULT_PERSISTENT_INTERVAL,
            persistent_refresh_per_pixel: Some(PERSISTENT_REFRESH_PER_PIXEL),
            trilinear: DEFAULT_TRILINEAR,
            whole_shadels: DEFAULT_WHOLE_SHADELS,
            coarse_stochastic: DEFAULT_COARSE_STOCHASTIC,
        }
    }
}

fn sh(name: &'static str, spirv: &'static [u8]) -> Shader {
    Shader { name, spirv }
}

pub use crate::render::FEATURE_GI;

/// Bytes of one ReSTIR GI reservoir (`reservoir.glsl`).
pub const RESERVOIR_BYTES: u64 = 32;

/// Handles of what os-htex's nodes produce that a caller may read after a frame.
pub struct OsHtexOutputs {
    pub visibility: BufferHandle,
    /// os-uv only: 1 per pixel whose footprint touches a chart boundary.
    pub seam_mask: Option<BufferHandle>,
}

/// The parameterization an object-space frame shades in: the same nodes, with the kernels of
/// Htex (os-htex) or of UV atlases (os-uv, the `_uv` variants).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Surface {
    Htex,
    Uv,
}

/// The kernels of each node for a [`Surface`].
struct Kernels {
    prez: Shader,
    remap_mark: Shader,
    shade: Shader,
    shade_direct: Shader,
    spatial: Shader,
    gather: Shader,
}

impl Surface {
    fn kernels(self) -> Kernels {
        match self {
            Surface::Htex => Kernels {
                prez: sh("prez", shaders::PREZ),
                remap_mark: sh("remap_mark", shaders::REMAP_MARK),
                shade: sh("shade", shaders::SHADE),
                shade_direct: sh("shade_direct", shaders::SHADE_DIRECT),
                spatial: sh("spatial", shaders::SPATIAL),
                gather: sh("gather", shaders::GATHER),
            },
            Surface::Uv => Kernels {
                prez: sh("prez_uv", shaders::PREZ_UV),
                remap_mark: sh("remap_mark_uv", shaders::REMAP_MARK_UV),
                shade: sh("shade_uv", shaders::SHADE_UV),
                shade_direct: sh("shade_direct_uv", shaders::SHADE_DIRECT_UV),
                spatial: sh("spatial_uv", shaders::SPATIAL_UV),
                gather: sh("gather_uv", shaders::GATHER_UV),
            },
        }
    }
}

/// What [`declare`] needs of a method's plan: the virtual texture, the pool and whether ReSTIR
/// GI runs, and the parameterization.
#[derive(Clone, Copy, Debug)]
pub struct VtFrame {
    pub vt: VtGeometry,
    /// The groups the atlas uses ([`used_groups`]): what the clear and the allocator visit, and
    /// what the occupancy, the footprint mask and the group ranks hold.
    pub groups: u32,
    pub capacity: u32,
    /// Shadels of the persistent layer.
    pub persistent_shadels: u32,
    pub gi: bool,
    pub surface: Surface,
}

impl Plan {
    /// The frame this plan declares.
    pub fn frame(&self) -> VtFrame {
        VtFrame {
            vt: self.vt,
            groups: used_groups(&htex_rects(&self.baked.atlas), &self.vt),
            capacity: self.capacity,
            persistent_shadels: self.persistent.iter().map(|m| m.count_ones()).sum(),
            gi: self.gi,
            surface: Surface::Htex,
        }
    }
}

/// Workgroups of 64 that the clear nodes run at most, each invocation clearing a strided run of
/// words: lavapipe pays per workgroup (512 of them for the occupancy took 0.25–0.35 ms).
pub(crate) const CLEAR_WORKGROUPS: u32 = 16;

/// Name of os-uv's seam-mask output (u32 per pixel).
pub const SEAM_MASK: &str = "seam mask";

/// Declares the object-space frame's nodes into `g`: they read the scene (external sets 1 and
/// 2), write `io.image` and count into `io.stats`. Without GI (`frame.gi` false) neither the
/// spatial node nor any reservoir exists in the graph.
pub fn declare(g: &mut GraphBuilder, io: &mut FrameIo, frame: &VtFrame, options: &OsHtexOptions, restir: &RestirOptions) -> OsHtexOutputs {
    let k = frame.surface.kernels();
    let (width, height) = io.size;
    let (groups, capacity) = (frame.vt.group_count(), frame.capacity);
    // What prez, remap and the allocator touch: the groups of the atlas's rows.
    let used = frame.groups.max(1) as u64;
    let pixels = width as u64 * height as u64;
    let import_out = Lifetime::Imported { before: Access::None, after: Access::Transfer };
    let mut occupancy = g.buffer("occupancy", RgBuffer { size: 8 * used }, Lifetime::Transient);
    // Prez's texel bits per virtual shadel (64 shadels of 64 bits per group). It lives across
    // frames because allocate zeroes only what was marked: clearing all of it would cost a frame
    // 512 bytes per group the atlas uses.
    let mut footprint_mask = g.buffer("footprint mask", RgBuffer { size: 512 * used }, Lifetime::Persistent { history: false });
    // The footprint mask of each allocated slot: the texels shade traces rays for.
    let mut texel_mask = g.buffer("texel mask", RgBuffer { size: 8 * capacity as u64 }, Lifetime::Transient);
    let persistent = g.buffer("persistent layer", RgBuffer { size: 8 * groups as u64 }, Lifetime::Imported { before: Access::Transfer, after: Access::None });
    let mut scratch = g.buffer("group ranks", RgBuffer { size: 4 * used }, Lifetime::Transient);
    // The mip bias and allocation round; across frames, since a frame starts from the last
    // one's bias (`virtual_texture::start_bias`).
    let mut frame_state = g.buffer("frame state", RgBuffer { size: 16 }, Lifetime::Persistent { history: false });
    // Engine-owned, so tests and tools can read what prez saw.
    let mut vis = g.buffer("visibility", RgBuffer { size: pixels * std::mem::size_of::<VisHit>() as u64 }, import_out);
    let mut page_table = g.buffer("page table", RgBuffer { size: 16 * groups as u64 }, Lifetime::Persistent { history: true });
    let mut slots = g.buffer("slot list", RgBuffer { size: 4 * capacity as u64 }, Lifetime::Transient);
    let mut pool = g.buffer("pool", RgBuffer { size: 64 * 16 * capacity as u64 }, Lifetime::Persistent { history: true });
    let page_table_history = g.history(&page_table).expect("the page table keeps history");
    let pool_history = g.history(&pool).expect("the pool keeps history");
    let interval = options.shade_interval.max(1);
    let persistent_interval = options.persistent_interval_at(frame.persistent_shadels, pixels);
    let mut args = g.buffer("dispatch args", RgBuffer { size: args::bytes(REMAP_ROUNDS) }, Lifetime::Transient);
    let stats = &mut io.stats;

    let pixel_groups = Dispatch::Fixed([width.div_ceil(8), height.div_ceil(8), 1]);
    // Every node takes the frame's push constants (set per frame by the renderer).
    let push = [0u8; std::mem::size_of::<FramePush>()];
    g.node("clear", sh("clear", shaders::CLEAR))
        .push_constants(&push)
        .write(&mut occupancy)
        .read_write(&mut frame_state)
        .write(stats)
        .dispatch(Dispatch::Fixed([(2 * frame.groups).max(16).div_ceil(64).min(CLEAR_WORKGROUPS), 1, 1]));
    let prez = match (io.raster.is_some(), frame.surface) {
        (false, _) => k.prez,
        (true, Surface::Htex) => sh("prez_raster", shaders::PREZ_RASTER),
        (true, Surface::Uv) => sh("prez_uv_raster", shaders::PREZ_UV_RASTER),
    };
    let mut n = g.node("prez", prez).push_constants(&push).spec(&[options.lod_bias.to_bits(), options.max_anisotropy.to_bits(), options.trilinear as u32]).write(&mut vis).read_write(&mut occupancy).read_write(&mut footprint_mask).read_write(stats).read(&frame_state);
    if let Some(raster) = &io.raster {
        n = raster.read_by(n);
    }
    n.external().dispatch(pixel_groups);
    // Round 0 always runs; remap round r runs (indirectly) only after round r overflowed.
    for round in 0..=REMAP_ROUNDS {
        let name = if round == 0 { "allocate".to_string() } else { format!("remap{} allocate", round - 1) };
        let feature = (round > 0).then(|| remap_feature(round - 1));
        if round > 0 {
            g.node(&format!("remap{} mark", round - 1), k.remap_mark)
                .feature(feature.as_deref().unwrap())
                .push_constants(&push)
                .read(&vis)
                .read(&frame_state)
                .read_write(&mut occupancy)
                .read_write(&mut footprint_mask)
                .read_write(stats)
                .external()
                .dispatch_indirect(&args, args::mark(round - 1));
        }
        let mut n = g.node(&name, sh("allocate", shaders::ALLOCATE)).push_constants(&push).spec(&[options.whole_shadels as u32]).read_write(&mut occupancy).read(&persistent);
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
            n.dispatch_indirect(&args, args::allocate(round - 1)).read_write(&mut args)
        };
        n = n.read_write(stats).read_write(&mut footprint_mask);
        n = if round == 0 { n.write(&mut texel_mask) } else { n.read_write(&mut texel_mask) };
        if let Some(f) = &feature {
            n.feature(f);
        }
    }
    // The list of texels to shade; culled with shade when the scene has no lights.
    let mut shade_list = g.buffer("shade list", RgBuffer { size: shade_list::bytes(capacity) }, Lifetime::Transient);
    g.node("clear shade list", sh("clear_shade_list", shaders::CLEAR_SHADE_LIST))
        .feature(FEATURE_LIGHTS)
        .push_constants(&push)
        .write(&mut shade_list)
        .dispatch(Dispatch::Fixed([1, 1, 1]));
    let select = if frame.gi { sh("shade_select", shaders::SHADE_SELECT) } else { sh("shade_select_direct", shaders::SHADE_SELECT_DIRECT) };
    let shade = if frame.gi { k.shade } else { k.shade_direct };
    let mut reservoirs = frame.gi.then(|| g.buffer("reservoirs", RgBuffer { size: 64 * RESERVOIR_BYTES * capacity as u64 }, Lifetime::Persistent { history: true }));
    let reservoirs_history = reservoirs.as_ref().map(|r| g.history(r).expect("reservoirs keep history"));
    // Carries or parks every texel not shaded this frame and lists the others for shade.
    let mut n = g.node("shade select", select)
        .feature(FEATURE_LIGHTS)
        .push_constants(&push)
        .spec(&[interval, persistent_interval])
        .read(&slots)
        // In place: without lights the node is culled and the gather reads the cleared pool.
        .read_write(&mut pool)
        .read_write(stats);
    if let (Some(r), Some(h)) = (&mut reservoirs, &reservoirs_history) {
        n = n.write(r).read(h);
    }
    n.read(&page_table_history)
        .read(&pool_history)
        .read(&texel_mask)
        .read(&persistent)
        .read_write(&mut shade_list)
        .dispatch_indirect(&args, args::shade(REMAP_ROUNDS));
    let mut n = g.node("shade", shade).feature(FEATURE_LIGHTS).push_constants(&push).spec(&[restir.m_cap.max(1)]).read(&slots).read_write(&mut pool).read_write(stats);
    if let (Some(r), Some(h)) = (&mut reservoirs, &reservoirs_history) {
        n = n.read_write(r).read(h).read(&page_table_history);
    }
    n.read(&shade_list).external().dispatch_indirect(&shade_list, shade_list::SHADE_ARGS);
    if let Some(r) = &reservoirs {
        g.node("spatial", k.spatial)
            .feature(FEATURE_GI)
            .push_constants(&push)
            .read(&slots)
            .read(r)
            .read(&page_table)
            .read_write(&mut pool)
            .read_write(stats)
            .read(&shade_list)
            .external()
            .dispatch_indirect(&shade_list, shade_list::SPATIAL_ARGS);
    }
    let mut seam_mask = (frame.surface == Surface::Uv).then(|| g.buffer(SEAM_MASK, RgBuffer { size: pixels * 4 }, import_out));
    let mut gather = g.node("gather", k.gather).push_constants(&push).read(&vis).read(&page_table).read(&pool).read(&frame_state).write(&mut io.image).read_write(&mut io.stats);
    if let Some(m) = &mut seam_mask {
        gather = gather.write(m);
    }
    gather.external().dispatch(pixel_groups);
    g.output(&vis);
    if let Some(m) = &seam_mask {
        g.output(m);
    }
    OsHtexOutputs { visibility: vis, seam_mask }
}

/// The most slots a pool may have on any Vulkan device: shade select dispatches a workgroup per
/// allocated slot (`maxComputeWorkGroupCount[0]` is at least 65535), and the reservoirs take
/// 2 KiB per slot in one storage buffer (`maxStorageBufferRange` is at least 2^27 bytes).
pub const MAX_POOL_SLOTS: u32 = 65535;

/// The persistent layer's slots and the pool's capacity: `pool_slots`, or the persistent layer
/// plus 16 slots per 64 pixels, at most [`MAX_POOL_SLOTS`] (remap coarsens what does not fit);
/// too small a pool for the persistent layer, or too large a one for any device, is an error.
///
/// ```
/// use shadel_engine::os_htex::{pool_size, MAX_POOL_SLOTS};
/// // 1920×1080 would ask for 518 400 slots by the pixel rule: the pool stops at the limit.
/// assert_eq!(pool_size(&[0xff], None, (1920, 1080), "os-htex").unwrap(), (8, MAX_POOL_SLOTS));
/// assert!(pool_size(&[0xff], Some(100_000), (64, 64), "os-htex").is_err());
/// ```
pub fn pool_size(persistent: &[u64], pool_slots: Option<u32>, (width, height): (u32, u32), method: &str) -> Result<(u32, u32), OptionsError> {
    let persistent_slots = allocate(persistent, u32::MAX).total;
    if persistent_slots > MAX_POOL_SLOTS {
        return Err(OptionsError(format!(
            "{method}'s persistent layer needs {persistent_slots} shadel slots, more than a pool can have ({MAX_POOL_SLOTS}); lower the scene's texel density"
        )));
    }
    let by_pixels = persistent_slots as u64 + 16 * (width as u64 * height as u64).div_ceil(64);
    let capacity = pool_slots.unwrap_or(by_pixels.min(MAX_POOL_SLOTS as u64) as u32);
    if capacity > MAX_POOL_SLOTS {
        return Err(OptionsError(format!("--pool {capacity}: more shadel slots than a pool can have ({MAX_POOL_SLOTS})")));
    }
    if capacity < persistent_slots {
        return Err(OptionsError(format!(
            "--pool {capacity}: a pool of {capacity} shadel slots cannot hold {method}'s persistent layer ({persistent_slots} slots); raise the pool size"
        )));
    }
    Ok((persistent_slots, capacity))
}

/// Everything os-htex decides before touching the GPU: the layout, the virtual texture, the pool
/// and whether ReSTIR GI runs.
#[derive(Clone)]
pub struct Plan {
    pub baked: BakedLayout,
    pub vt: VtGeometry,
    pub persistent: Vec<u64>,
    pub persistent_slots: u32,
    pub capacity: u32,
    /// ReSTIR GI runs: bounces > 0 and the scene has lights.
    pub gi: bool,
}

impl Plan {
    /// Bakes (or takes) the layout and sizes the pool for a `width`×`height` image; `gi`: ReSTIR
    /// GI runs ([`crate::render::RenderPlan`] decides).
    pub fn new(scene: &Scene, options: &OsHtexOptions, (width, height): (u32, u32), gi: bool) -> Result<Self, OptionsError> {
        let baked = options.layout_for(scene).map_err(|e| OptionsError(format!("os-htex: {e}")))?;
        baked.check_scene(scene).map_err(|e| OptionsError(format!("os-htex: {e}")))?;
        // Loaded layouts are validated on load; this also covers layouts built in memory.
        baked.atlas.config.validate().map_err(|e| OptionsError(format!("os-htex: {e}")))?;
        let extent = baked.atlas.config.virtual_extent;
        let vt = VtGeometry { extent };
        let persistent = persistent_occupancy(&htex_rects(&baked.atlas), &vt);
        let (persistent_slots, capacity) = pool_size(&persistent, options.pool_slots, (width, height), "os-htex")?;
        Ok(Plan { baked, vt, persistent, persistent_slots, capacity, gi })
    }

    /// The compile features the scene needs: lights, GI, and the remap rounds where a frame can
    /// overflow the pool.
    pub fn features(&self, lights: usize) -> Vec<String> {
        features_for(can_overflow(&htex_rects(&self.baked.atlas), &self.vt, self.capacity), lights, self.gi)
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
}
