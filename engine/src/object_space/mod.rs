//! The object-space frame os-htex and os-uv both run: virtualized object-space shading with
//! ReSTIR GI in texture space. This module declares the frame's nodes ([`declare`]): clear →
//! prez → allocate → (remap: mark + allocate, run only after an overflow) × rounds → shade →
//! spatial → gather, over the kernels of Htex or of UV atlases ([`Surface`]), and sizes the pool
//! ([`pool_size`]). What each method decides before any GPU work is its own plan
//! (`os_htex::Plan`, `os_uv::Plan`); the renderer that runs the frame is `render::Renderer`.
//!
//! ```
//! use shadel_engine::{render::{Method, RenderOptions, RenderPlan}, scene::Scene};
//! let scene = Scene::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/cornell.toml")).unwrap();
//! let options = RenderOptions::for_scene(&scene, Method::OsHtex);
//! let plan = RenderPlan::new(&scene, &options).unwrap();
//! let compiled = plan.compile().unwrap();
//! assert!(compiled.runs("prez") && compiled.runs("spatial")); // the scene's 2 bounces: GI on
//! ```

pub mod denoise;
pub mod restir;

use shadel_rg::{
    Access, BufferDesc as RgBuffer, BufferHandle, Dispatch, GraphBuilder, Lifetime, Shader,
};

use crate::frame::{args, denoise_list, shade_list, FramePush, CLEAR_WORKGROUPS};
use crate::method::{FrameIo, DENOISE_PHASE, FRONT_PHASE, SHADING_PHASE};
pub use crate::options::{
    persistent_interval_for, OsHtexOptions, DEFAULT_COARSE_STOCHASTIC, DEFAULT_CREASE_ANGLE,
    DEFAULT_LOD_BIAS, DEFAULT_PERSISTENT_INTERVAL, DEFAULT_SHADE_INTERVAL, DEFAULT_TRILINEAR,
    DEFAULT_WHOLE_SHADELS, MAX_PERSISTENT_INTERVAL, PERSISTENT_REFRESH_PER_PIXEL,
};
use crate::options::{OptionsError, RestirOptions};
use crate::shaders;
use crate::visibility::VisHit;
use shadel_htex::virtual_texture::{allocate, full_occupancy, VtGeometry, VtRect};
/// Remap rounds unrolled in the graph (each runs only after the allocation before it overflowed):
/// the first raises the mip bias by as many levels as the overflow asks for
/// ([`shadel_htex::virtual_texture::remap_bias`]), the second, should that still not fit, moves every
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
/// use shadel_engine::object_space::can_overflow;
/// use shadel_engine::virtual_texture::{VtGeometry, VtRect};
/// let vt = VtGeometry { extent: 1024 };
/// let fine = VtRect { object: 0, level: 0, origin: [0, 0], size: [256, 256], coarsest: false }; // 32 × 32 shadels
/// let coarse = VtRect { object: 0, level: 1, origin: [256, 0], size: [128, 128], coarsest: true };
/// assert!(!can_overflow(&[fine, coarse], &vt, 1280));
/// assert!(can_overflow(&[fine, coarse], &vt, 1100));
/// assert!(!can_overflow(&[coarse], &vt, 256)); // one level: only the persistent layer
/// ```
pub fn can_overflow(rects: &[VtRect], vt: &VtGeometry, capacity: u32) -> bool {
    resident_slots(rects, vt) > capacity
}

/// The features of an object-space frame: the remap rounds where a frame can overflow the pool
/// ([`can_overflow`]), lights if the scene has emitters, GI when ReSTIR GI runs.
///
/// ```
/// use shadel_engine::object_space::features_for;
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

fn sh(name: &'static str, spirv: &'static [u8]) -> Shader {
    Shader { name, spirv }
}

pub use crate::method::{FEATURE_GI, RESERVOIR_BYTES};

/// Handles of what os-htex's nodes produce that a caller may read after a frame.
pub struct FrameOutputs {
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
    /// The groups the atlas uses ([`shadel_htex::virtual_texture::used_groups`]): what the clear and the allocator visit, and
    /// what the occupancy, the footprint mask and the group ranks hold.
    pub groups: u32,
    pub capacity: u32,
    /// Shadels of the persistent layer.
    pub persistent_shadels: u32,
    pub gi: bool,
    /// The denoiser's nodes run ([`denoise`]); the gather then reads their output.
    pub denoise: bool,
    pub surface: Surface,
}

/// Name of os-uv's seam-mask output (u32 per pixel).
pub const SEAM_MASK: &str = "seam mask";

/// Declares the object-space frame's nodes into `g`: they read the scene (external sets 1 and
/// 2), write `io.image` and count into `io.stats`. Without GI (`frame.gi` false) neither the
/// spatial node nor any reservoir exists in the graph.
pub fn declare(
    g: &mut GraphBuilder,
    io: &mut FrameIo,
    frame: &VtFrame,
    options: &OsHtexOptions,
    restir: &RestirOptions,
) -> FrameOutputs {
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
    let mut footprint_mask = g.buffer(
        "footprint mask",
        RgBuffer { size: 512 * used },
        Lifetime::Persistent { history: false },
    );
    // The footprint mask of each allocated slot: the texels shade traces rays for.
    let mut texel_mask =
        g.buffer("texel mask", RgBuffer { size: 8 * capacity as u64 }, Lifetime::Transient);
    let persistent = g.buffer(
        "persistent layer",
        RgBuffer { size: 8 * groups as u64 },
        Lifetime::Imported { before: Access::Transfer, after: Access::None },
    );
    let mut scratch = g.buffer("group ranks", RgBuffer { size: 4 * used }, Lifetime::Transient);
    // The mip bias and allocation round; across frames, since a frame starts from the last
    // one's bias (`virtual_texture::start_bias`).
    let mut frame_state =
        g.buffer("frame state", RgBuffer { size: 16 }, Lifetime::Persistent { history: false });
    // Engine-owned, so tests and tools can read what prez saw.
    let mut vis = g.buffer(
        "visibility",
        RgBuffer { size: pixels * std::mem::size_of::<VisHit>() as u64 },
        import_out,
    );
    let mut page_table = g.buffer(
        "page table",
        RgBuffer { size: 16 * groups as u64 },
        Lifetime::Persistent { history: true },
    );
    let mut slots =
        g.buffer("slot list", RgBuffer { size: 4 * capacity as u64 }, Lifetime::Transient);
    let mut pool = g.buffer(
        "pool",
        RgBuffer { size: 64 * 16 * capacity as u64 },
        Lifetime::Persistent { history: true },
    );
    let page_table_history = g.history(&page_table).expect("the page table keeps history");
    let pool_history = g.history(&pool).expect("the pool keeps history");
    let interval = options.shade_interval.max(1);
    let persistent_interval = options.persistent_interval_at(frame.persistent_shadels, pixels);
    let mut args = g.buffer(
        "dispatch args",
        RgBuffer { size: args::bytes(REMAP_ROUNDS) },
        Lifetime::Transient,
    );
    let stats = &mut io.stats;

    let per_pixel = Dispatch::Threads([width, height, 1]);
    // Every node takes the frame's push constants (set per frame by the renderer).
    let push = [0u8; std::mem::size_of::<FramePush>()];
    g.node("clear", sh("clear", shaders::CLEAR))
        .phase(FRONT_PHASE)
        .push_constants(&push)
        .write(&mut occupancy)
        .read_write(&mut frame_state)
        .write(stats)
        .dispatch(Dispatch::Fixed([
            (2 * frame.groups).max(16).div_ceil(64).min(CLEAR_WORKGROUPS),
            1,
            1,
        ]));
    let prez = match (io.raster.is_some(), frame.surface) {
        (false, _) => k.prez,
        (true, Surface::Htex) => sh("prez_raster", shaders::PREZ_RASTER),
        (true, Surface::Uv) => sh("prez_uv_raster", shaders::PREZ_UV_RASTER),
    };
    let mut n = g
        .node("prez", prez)
        .phase(FRONT_PHASE)
        .push_constants(&push)
        .spec(&[
            ("LOD_BIAS", options.lod_bias.to_bits()),
            ("MAX_ANISOTROPY", options.max_anisotropy.to_bits()),
            ("TRILINEAR", options.trilinear as u32),
        ])
        .write(&mut vis)
        .read_write(&mut occupancy)
        .read_write(&mut footprint_mask)
        .read_write(stats)
        .read(&frame_state);
    if let Some(raster) = &io.raster {
        n = raster.read_by(n);
    }
    n.external().dispatch(per_pixel);
    // Round 0 always runs; remap round r runs (indirectly) only after round r overflowed.
    for round in 0..=REMAP_ROUNDS {
        let name = if round == 0 {
            "allocate".to_string()
        } else {
            format!("remap{} allocate", round - 1)
        };
        let feature = (round > 0).then(|| remap_feature(round - 1));
        if round > 0 {
            g.node(&format!("remap{} mark", round - 1), k.remap_mark)
                .phase(FRONT_PHASE)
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
        let mut n = g
            .node(&name, sh("allocate", shaders::ALLOCATE))
            .phase(FRONT_PHASE)
            .push_constants(&push)
            .spec(&[("WHOLE_SHADELS", options.whole_shadels as u32)])
            .read_write(&mut occupancy)
            .read(&persistent);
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
    let mut shade_list =
        g.buffer("shade list", RgBuffer { size: shade_list::bytes(capacity) }, Lifetime::Transient);
    // The denoiser's list of texels to filter, cleared with the shade list (a node costs about
    // 0.3 ms on lavapipe however little it does).
    let mut denoise_list = frame.denoise.then(|| {
        g.buffer(
            "denoise list",
            RgBuffer { size: denoise_list::bytes(capacity) },
            Lifetime::Transient,
        )
    });
    let clear = match denoise_list {
        Some(_) => sh("clear_shade_lists", shaders::CLEAR_SHADE_LISTS),
        None => sh("clear_shade_list", shaders::CLEAR_SHADE_LIST),
    };
    let mut n = g
        .node("clear shade list", clear)
        .phase(SHADING_PHASE)
        .feature(FEATURE_LIGHTS)
        .push_constants(&push)
        .write(&mut shade_list);
    if let Some(list) = &mut denoise_list {
        n = n.write(list);
    }
    n.dispatch(Dispatch::Fixed([1, 1, 1]));
    let select = if frame.gi {
        sh("shade_select", shaders::SHADE_SELECT)
    } else {
        sh("shade_select_direct", shaders::SHADE_SELECT_DIRECT)
    };
    let shade = if frame.gi { k.shade } else { k.shade_direct };
    let mut reservoirs = frame.gi.then(|| {
        g.buffer(
            "reservoirs",
            RgBuffer { size: 64 * RESERVOIR_BYTES * capacity as u64 },
            Lifetime::Persistent { history: true },
        )
    });
    let reservoirs_history =
        reservoirs.as_ref().map(|r| g.history(r).expect("reservoirs keep history"));
    // Carries or parks every texel not shaded this frame and lists the others for shade.
    let mut n = g
        .node("shade select", select)
        .phase(SHADING_PHASE)
        .feature(FEATURE_LIGHTS)
        .push_constants(&push)
        .spec(&[("SHADE_INTERVAL", interval), ("PERSISTENT_INTERVAL", persistent_interval)])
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
    let mut n = g
        .node("shade", shade)
        .phase(SHADING_PHASE)
        .feature(FEATURE_LIGHTS)
        .push_constants(&push)
        .read(&slots)
        .read_write(&mut pool)
        .read_write(stats);
    if let (Some(r), Some(h)) = (&mut reservoirs, &reservoirs_history) {
        n = n
            .spec(&[("M_CAP", restir.m_cap.max(1))])
            .read_write(r)
            .read(h)
            .read(&page_table_history);
    }
    n.read(&shade_list).external().dispatch_indirect(&shade_list, shade_list::SHADE_ARGS);
    if let Some(r) = &reservoirs {
        g.node("spatial", k.spatial)
            .phase(SHADING_PHASE)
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
    // What the gather filters: the pool, or the denoiser's last iteration.
    let (shown, gather_kernel) = match denoise_list {
        Some(list) => {
            let last = declare_denoise(
                g,
                &push,
                capacity,
                list,
                DenoiseInputs {
                    slots: &slots,
                    texel_mask: &texel_mask,
                    page_table: &page_table,
                    page_table_history: &page_table_history,
                    pool_history: &pool_history,
                    args: &args,
                },
                &mut pool,
            );
            (last, sh("gather_denoised", shaders::GATHER_DENOISED))
        }
        None => (pool, k.gather),
    };
    let mut seam_mask = (frame.surface == Surface::Uv)
        .then(|| g.buffer(SEAM_MASK, RgBuffer { size: pixels * 4 }, import_out));
    let mut gather = g
        .node("gather", gather_kernel)
        .phase(SHADING_PHASE)
        .push_constants(&push)
        .read(&vis)
        .read(&page_table)
        .read(&shown)
        .read(&frame_state)
        .write(&mut io.image)
        .read_write(&mut io.stats);
    if let Some(m) = &mut seam_mask {
        gather = gather.write(m);
    }
    gather.external().dispatch(per_pixel);
    g.output(&vis);
    if let Some(m) = &seam_mask {
        g.output(m);
    }
    FrameOutputs { visibility: vis, seam_mask }
}

/// What the denoiser's nodes read of the frame before them.
struct DenoiseInputs<'a> {
    slots: &'a BufferHandle,
    texel_mask: &'a BufferHandle,
    page_table: &'a BufferHandle,
    page_table_history: &'a BufferHandle,
    pool_history: &'a BufferHandle,
    args: &'a BufferHandle,
}

/// Declares the denoiser's nodes after shading ([`denoise`]): `denoise temporal` blends each
/// texel shaded this frame into its history (the pool keeps the average; the moments live
/// across frames) and lists the texels pixels read, then [`denoise::ITERATIONS`] à-trous
/// iterations filter those, one invocation each; returns the buffer the last iteration writes,
/// which the gather reads.
fn declare_denoise(
    g: &mut GraphBuilder,
    push: &[u8],
    capacity: u32,
    mut list: BufferHandle,
    inputs: DenoiseInputs<'_>,
    pool: &mut BufferHandle,
) -> BufferHandle {
    let DenoiseInputs { slots, texel_mask, page_table, page_table_history, pool_history, args } =
        inputs;
    let texels = RgBuffer { size: 64 * 16 * capacity as u64 };
    let mut moments = g.buffer("denoise moments", texels, Lifetime::Persistent { history: true });
    let moments_history = g.history(&moments).expect("the moments keep history");
    let mut ping = [
        g.buffer("denoised a", texels, Lifetime::Transient),
        g.buffer("denoised b", texels, Lifetime::Transient),
    ];
    let [a, b] = &mut ping;
    g.node("denoise temporal", sh("denoise_temporal", shaders::DENOISE_TEMPORAL))
        .phase(DENOISE_PHASE)
        .feature(FEATURE_LIGHTS)
        .push_constants(push)
        .read(slots)
        .read_write(pool)
        .read(page_table_history)
        .read(pool_history)
        .write(&mut moments)
        .read(&moments_history)
        .write(a)
        .write(b)
        .read(texel_mask)
        .read_write(&mut list)
        .external()
        .dispatch_indirect(args, args::shade(REMAP_ROUNDS));
    for i in 0..denoise::ITERATIONS {
        let [a, b] = &mut ping;
        // Counted back from the last, which writes `denoised b` for the gather; the first reads
        // either buffer (denoise temporal filled both).
        let (source, target, shader) = if (denoise::ITERATIONS - 1 - i).is_multiple_of(2) {
            (&*a, b, sh("denoise_atrous", shaders::DENOISE_ATROUS))
        } else {
            (&*b, a, sh("denoise_atrous_ba", shaders::DENOISE_ATROUS_BA))
        };
        g.node(&format!("denoise atrous {i}"), shader)
            .phase(DENOISE_PHASE)
            .feature(FEATURE_LIGHTS)
            .push_constants(push)
            .spec(&[("STEP", 1 << i)])
            .read(slots)
            .read(page_table)
            .read(&moments)
            .read(source)
            .write(target)
            .read(&list)
            .external()
            .dispatch_indirect(&list, denoise_list::ARGS);
    }
    // The last iteration writes `denoised b`, which `gather_denoised` reads.
    let [_, b] = ping;
    b
}

/// The most slots a pool may have on any Vulkan device: shade select dispatches a workgroup per
/// allocated slot (`maxComputeWorkGroupCount[0]` is at least 65535), and the reservoirs take
/// 2 KiB per slot in one storage buffer (`maxStorageBufferRange` is at least 2^27 bytes).
pub const MAX_POOL_SLOTS: u32 = 65535;

/// Slots per 64 pixels the default pool gives beyond the persistent layer at lod bias 0. A pixel
/// reads one texel of its level (two levels trilinear), held in slots of 8×8 texels with a texel
/// mask: over the suite's scenes and the table, a frame beyond the persistent layer allocates
/// 0.3–1.4 slots per 64 pixels at 256², 0.4–1.8 at 128² and 0.4–2.7 at 64² (the smallest
/// images have the most partly used shadels), so 4 leaves at least 1.5× headroom; a request
/// beyond it is coarsened by remap for that frame. The rule before, 16, left 5–9 % of the pool in
/// use at 256² (BENCHMARKS, "The pool follows the request").
pub const POOL_SLOTS_PER_64_PIXELS: u64 = 4;

/// The persistent layer's slots and the pool's capacity: `pool_slots`, or the persistent layer
/// plus [`POOL_SLOTS_PER_64_PIXELS`] per 64 pixels, 4× that per level of negative `lod_bias`
/// (each level finer asks for four times the texels), never more than `resident_slots` (every
/// shadel of every level at once: a larger pool could never fill) nor [`MAX_POOL_SLOTS`] (remap
/// coarsens what does not fit); too small a pool for the persistent layer, or too large a one for
/// any device, is an error.
///
/// ```
/// use shadel_engine::object_space::{pool_size, MAX_POOL_SLOTS};
/// // 256²: the persistent layer (8 slots) and 4 slots per 64 pixels.
/// assert_eq!(pool_size(&[0xff], u32::MAX, None, (256, 256), 0.0, "os-htex").unwrap(), (8, 8 + 4096));
/// // A level finer asks for four times as many; the atlas fully resident caps it.
/// assert_eq!(pool_size(&[0xff], u32::MAX, None, (256, 256), -1.0, "os-htex").unwrap().1, 8 + 16384);
/// assert_eq!(pool_size(&[0xff], 3000, None, (256, 256), -1.0, "os-htex").unwrap().1, 3000);
/// // 3840×2160 would ask for 518 400 slots: the pool stops at the limit.
/// assert_eq!(pool_size(&[0xff], u32::MAX, None, (3840, 2160), 0.0, "os-htex").unwrap().1, MAX_POOL_SLOTS);
/// assert!(pool_size(&[0xff], u32::MAX, Some(100_000), (64, 64), 0.0, "os-htex").is_err());
/// ```
pub fn pool_size(
    persistent: &[u64],
    resident_slots: u32,
    pool_slots: Option<u32>,
    (width, height): (u32, u32),
    lod_bias: f32,
    method: &str,
) -> Result<(u32, u32), OptionsError> {
    let persistent_slots = allocate(persistent, u32::MAX).total;
    if persistent_slots > MAX_POOL_SLOTS {
        return Err(OptionsError(format!(
            "{method}'s persistent layer needs {persistent_slots} shadel slots, more than a pool can have ({MAX_POOL_SLOTS}); lower the scene's texel density"
        )));
    }
    // Finer levels (negative bias) ask for 4× the texels each; a fraction of a level, partly.
    let finer = 4f64.powf((-lod_bias as f64).max(0.0));
    let per_pixels = (POOL_SLOTS_PER_64_PIXELS as f64
        * finer
        * (width as u64 * height as u64).div_ceil(64) as f64)
        .ceil() as u64;
    let by_pixels = (persistent_slots as u64 + per_pixels)
        .min(pool_ceiling(resident_slots, persistent_slots) as u64) as u32;
    let capacity = pool_slots.unwrap_or(by_pixels);
    if capacity > MAX_POOL_SLOTS {
        return Err(OptionsError(format!(
            "--pool {capacity}: more shadel slots than a pool can have ({MAX_POOL_SLOTS})"
        )));
    }
    if capacity < persistent_slots {
        return Err(OptionsError(format!(
            "--pool {capacity}: a pool of {capacity} shadel slots cannot hold {method}'s persistent layer ({persistent_slots} slots); raise the pool size"
        )));
    }
    Ok((persistent_slots, capacity))
}

/// How the default pool follows what the frames allocate (the renderer resizes it between
/// frames, carrying every slot's contents: [`shadel_rg::Executor::record_carry_from`]). The
/// persistent layer (`base`) is resident every frame; the rules size the rest, the part that
/// follows the view. A frame that overflows doubles that part (up to `max` in all), one that
/// fills more than [`PoolDemand::HIGH_USE`] of it grows it to hold the frame at
/// [`PoolDemand::TARGET_USE`]; once the most any frame of a [`PoolDemand::WINDOW`]-frame window
/// allocated stays under [`PoolDemand::LOW_USE`] of it, it shrinks to hold that peak at
/// [`PoolDemand::TARGET_USE`] (never below [`PoolDemand::MIN_SPARE`] slots). The allocator packs
/// each frame's slots from 0, so a pool at least last frame's allocation keeps every slot the
/// history refers to.
///
/// ```
/// use shadel_engine::object_space::PoolDemand;
/// // 96 persistent slots and room for 4000 more.
/// let mut d = PoolDemand::new(4096, 96, 65535);
/// // A still view allocating 1000 beyond the persistent layer: after one window the pool holds
/// // them at 62.5 % use.
/// let changes: Vec<u32> =
///     (0..PoolDemand::WINDOW).filter_map(|_| d.observe(96 + 1000, false)).collect();
/// assert_eq!(changes, [96 + 1600]);
/// // The camera comes close: a frame overflows and the part beyond the persistent layer doubles.
/// assert_eq!(d.observe(96 + 1600, true), Some(96 + 3200));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct PoolDemand {
    capacity: u32,
    base: u32,
    max: u32,
    /// The most slots a frame allocated in this window, and the window's frames so far.
    peak: u32,
    frames: u32,
}

impl PoolDemand {
    /// Frames the pool must stay under-used before it shrinks.
    pub const WINDOW: u32 = 16;
    /// Fill (of the part beyond the persistent layer) past which a frame grows the pool before
    /// it overflows.
    pub const HIGH_USE: f64 = 0.9;
    /// Peak fill under which a window shrinks the pool.
    pub const LOW_USE: f64 = 0.4;
    /// Fill a resize leaves the frame, or the window's peak, at.
    pub const TARGET_USE: f64 = 0.625;
    /// Slots beyond the persistent layer the pool always keeps.
    pub const MIN_SPARE: u32 = 64;

    /// A pool of `capacity` slots, `base` of them the persistent layer's, at most `max`.
    pub fn new(capacity: u32, base: u32, max: u32) -> Self {
        PoolDemand { capacity, base: base.min(max), max, peak: 0, frames: 0 }
    }

    /// The pool's capacity now.
    pub fn capacity(&self) -> u32 {
        self.capacity
    }

    /// `spare` slots beyond the persistent layer, within the bounds, where that grows the pool
    /// (`grow`) or shrinks it; a new window starts either way.
    fn resize(&mut self, spare: u64, grow: bool) -> Option<u32> {
        let c = (self.base as u64 + spare.max(Self::MIN_SPARE as u64)).min(self.max as u64) as u32;
        (self.peak, self.frames) = (0, 0);
        let changes = if grow { c > self.capacity } else { c < self.capacity };
        changes.then(|| {
            self.capacity = c;
            c
        })
    }

    /// A finished frame's allocated slots and whether it overflowed: the new capacity where the
    /// pool should change before the next frame.
    pub fn observe(&mut self, allocated: u32, overflowed: bool) -> Option<u32> {
        let room = self.capacity.saturating_sub(self.base) as f64;
        let beyond = allocated.saturating_sub(self.base) as f64;
        let held = |n: f64| (n / Self::TARGET_USE).ceil() as u64;
        if overflowed {
            return self.resize(2 * room as u64, true);
        }
        if beyond > Self::HIGH_USE * room {
            return self.resize(held(beyond), true);
        }
        self.peak = self.peak.max(allocated);
        self.frames += 1;
        if self.frames < Self::WINDOW {
            return None;
        }
        let peak = self.peak.saturating_sub(self.base) as f64;
        if peak >= Self::LOW_USE * room {
            (self.peak, self.frames) = (0, 0);
            return None;
        }
        self.resize(held(peak), false)
    }
}

/// What an object-space plan decides about its pool from its virtual-texture rectangles: the
/// persistent layer's group masks and slots, the first capacity ([`pool_size`]) and the slots of
/// the atlas fully resident.
#[derive(Clone, Debug)]
pub struct PoolPlan {
    pub persistent: Vec<u64>,
    pub persistent_slots: u32,
    pub capacity: u32,
    pub resident_slots: u32,
}

impl PoolPlan {
    /// The pool for `rects` in `vt` at a `width`×`height` image under `options` (its pool size
    /// and lod bias); `method` names the method in errors.
    pub fn new(
        rects: &[VtRect],
        vt: &VtGeometry,
        options: &crate::options::OsHtexOptions,
        size: (u32, u32),
        method: &str,
    ) -> Result<Self, OptionsError> {
        let persistent = shadel_htex::virtual_texture::persistent_occupancy(rects, vt);
        let resident = resident_slots(rects, vt);
        let (persistent_slots, capacity) =
            pool_size(&persistent, resident, options.pool_slots, size, options.lod_bias, method)?;
        Ok(PoolPlan { persistent, persistent_slots, capacity, resident_slots: resident })
    }

    /// Whether a frame can ask for more than the capacity ([`can_overflow`], from the resident
    /// slots counted once).
    pub fn can_overflow(&self) -> bool {
        self.resident_slots > self.capacity
    }

    /// The most slots the pool grows to ([`pool_ceiling`]).
    pub fn ceiling(&self) -> u32 {
        pool_ceiling(self.resident_slots, self.persistent_slots)
    }
}

/// The most slots a pool grows to: the atlas fully resident (a larger pool could never fill),
/// and no more than any device can have ([`MAX_POOL_SLOTS`]).
pub fn pool_ceiling(resident_slots: u32, persistent_slots: u32) -> u32 {
    resident_slots.max(persistent_slots).min(MAX_POOL_SLOTS)
}

/// Slots the atlas takes fully resident (every shadel of every level at once), as the allocator
/// packs them: a pool this large never overflows ([`can_overflow`]).
pub fn resident_slots(rects: &[VtRect], vt: &VtGeometry) -> u32 {
    allocate(&full_occupancy(rects, vt), u32::MAX).total
}

#[cfg(test)]
mod tests {
    use super::PoolDemand;
    use rand::{Rng, SeedableRng};

    /// A pool mostly of persistent layer (the courtyard at 64²: 2 552 persistent slots, 83 more
    /// asked for) shrinks towards its spare part's need, not to 1.6× the whole.
    #[test]
    fn the_persistent_layer_is_not_counted_as_headroom() {
        let mut d = PoolDemand::new(2552 + 256, 2552, 65535);
        let changes: Vec<u32> =
            (0..PoolDemand::WINDOW).filter_map(|_| d.observe(2552 + 83, false)).collect();
        assert_eq!(changes, [2552 + 133]);
        // Steady there: nothing more changes.
        assert!((0..4 * PoolDemand::WINDOW).all(|_| d.observe(2552 + 83, false).is_none()));
    }

    /// Over random requests: after every frame the pool holds what that frame allocated (so the
    /// history's slots stay inside it), stays within its bounds, and a steady request settles.
    #[test]
    fn random_requests_stay_held_and_in_bounds() {
        let mut rng = rand::rngs::SmallRng::seed_from_u64(7);
        for _ in 0..200 {
            let base = rng.gen_range(0..3000u32);
            let max = base + rng.gen_range(64..60000u32);
            let mut d =
                PoolDemand::new(rng.gen_range(base + PoolDemand::MIN_SPARE..=max), base, max);
            let mut level = rng.gen_range(0..=max - base);
            for _ in 0..300 {
                if rng.gen_bool(0.05) {
                    level = rng.gen_range(0..=max - base);
                }
                let want = base + (level as f64 * rng.gen_range(0.8..1.0)) as u32;
                let overflowed = want > d.capacity();
                let allocated = want.min(d.capacity());
                d.observe(allocated, overflowed);
                assert!(
                    d.capacity() >= allocated && d.capacity() <= max,
                    "{d:?} after {allocated}"
                );
                assert!(d.capacity() >= (base + PoolDemand::MIN_SPARE).min(max), "{d:?}");
            }
        }
    }
}
