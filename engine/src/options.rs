//! Everything a render is set up with, in one place: [`RenderOptions`] and the option types
//! of every method ([`OsHtexOptions`], [`OsUvOptions`], [`RestirOptions`], [`Primary`],
//! [`FrameTiming`]), their defaults and why they are what they are, and their validation. The
//! methods, the renderer and every front end (CLI, harness, viewer) read options from here;
//! nothing here depends on a method.
//!
//! ```
//! use shadel_engine::options::{Method, RenderOptions};
//! let scene = shadel_engine::scene::Scene::default();
//! let mut options = RenderOptions::for_scene(&scene, Method::OsHtex);
//! options.restir.spatial = 9;
//! assert!(options.validate().unwrap_err().to_string().contains("--spatial 9"));
//! ```

use std::fmt;

use shadel_htex::{bake_scene, AtlasConfig, BakedLayout, CreaseRule, DensityRule, MeshOptions};
use shadel_scene::Scene;

use crate::frame::FrameFlags;
use shadel_uv::charts::UvSource;
use shadel_uv::layout::UvLayout;

/// A shading method.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Object-space shading on the virtualized Htex with ReSTIR GI.
    OsHtex,
    /// Screen-space ReSTIR GI with motion-vector reprojection (the RTXDI-style baseline).
    SsRestir,
    /// Plain path tracing, `samples` paths per pixel per frame.
    Pt,
    /// Object-space shading in conventional UV (lightmap) atlases with ReSTIR GI: the baseline
    /// os-htex improves on.
    OsUv,
}

impl Method {
    pub const ALL: [Method; 4] = [Method::OsHtex, Method::SsRestir, Method::Pt, Method::OsUv];

    /// The name the CLI and `stats.json` use.
    pub fn name(self) -> &'static str {
        match self {
            Method::OsHtex => "os-htex",
            Method::SsRestir => "ss-restir",
            Method::Pt => "pt",
            Method::OsUv => "os-uv",
        }
    }
}

impl std::str::FromStr for Method {
    type Err = OptionsError;
    fn from_str(s: &str) -> Result<Self, OptionsError> {
        Method::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| {
            OptionsError(format!(
                "method `{s}`: expected one of {}",
                Method::ALL.map(|m| m.name()).join(", ")
            ))
        })
    }
}

impl Method {
    /// Whether `--denoise` can denoise this method's frames (today os-htex's only).
    pub fn has_denoiser(self) -> bool {
        self == Method::OsHtex
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Options that are out of range or do not fit the scene.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct OptionsError(pub String);

/// Everything a render is set up with. Make it with [`RenderOptions::for_scene`], then change
/// what the caller overrides.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    pub method: Method,
    pub width: u32,
    pub height: u32,
    /// Frames a driver renders (the scene's by default).
    pub frames: u32,
    /// Indirect bounces after direct lighting (0: direct lighting only; os-htex runs ReSTIR GI
    /// when > 0).
    pub bounces: u32,
    /// Light samples per texel (os-htex) or paths per pixel (pt) per frame.
    pub samples: u32,
    /// Frames at the start that means leave out (the first shades every shadel: nothing is
    /// carried yet); reported on their own as `warmup_ms`.
    pub warmup_frames: u32,
    /// Warm up when the renderer is made (default): every pipeline dispatched once with zero
    /// workgroups, so a driver that compiles at the first dispatch (lavapipe) compiles then and
    /// not in the first frame, and the histories zeroed. Off: the first frame pays for both.
    pub warm_up: bool,
    /// Seeds every random stream of a render (0: the streams the CPU twins draw); renders with
    /// different seeds are independent samples (the benchmark harness' seeds).
    pub seed: u32,
    /// ReSTIR GI settings shared by the methods that run it.
    pub restir: RestirOptions,
    /// How the frame finds each pixel's primary hit (os-htex, os-uv, ss-restir; pt traces its
    /// paths from the eye): rasterized, one ray query per pixel, or (default) whichever costs
    /// less for the scene at this size ([`Primary::resolve`]).
    pub primary: Primary,
    /// Rasterized visibility: cull the back faces of closed, outward meshes while the eye is
    /// outside their bounds (default; `raster::closed_outward`), which leaves every pixel's
    /// nearest triangle as it is and spares the draw about half of their triangles.
    pub raster_cull: bool,
    /// Rasterized visibility: triangles with at most this many pixel centres in their screen
    /// bounds are rasterized by a compute pass (`raster small`) instead of the draw (default
    /// [`SMALL_TRIANGLE_PIXELS`]; 0: the draw rasterizes every triangle). The
    /// visibility is the same either way, but for pixel centres within 1/64 pixel of an edge.
    pub raster_small_pixels: u32,
    /// os-htex's settings; the virtual-texture ones (pool, lod bias, anisotropy, fallback,
    /// density, extent) apply to os-uv too.
    pub os_htex: OsHtexOptions,
    pub os_uv: OsUvOptions,
    /// Denoise what the frame displays (os-htex: temporal accumulation per virtual texel, then
    /// à-trous iterations across texels; `object_space::denoise`).
    pub denoise: bool,
    /// What each frame's GPU timings break down: the frame's phases (default) or every node.
    pub timing: FrameTiming,
}

/// What `render::FrameOutput::timings` holds (`RenderOptions::timing`).
///
/// On lavapipe every timestamp after the draw costs a pass of the rasterizer's threads, so
/// timing every node adds 3–15 % to an os-htex frame and next to nothing to a
/// ss-restir one (`shadel_rg::Timing`). Frame times that are compared come from `Phases`.
///
/// ```
/// use shadel_engine::options::FrameTiming;
/// assert_eq!(FrameTiming::default(), FrameTiming::Phases);
/// assert_eq!(FrameTiming::Nodes.name(), "nodes");
/// ```
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    Hash,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum FrameTiming {
    /// The frame's phases, as its nodes declare them: the draw, the rest of the front, shading
    /// (three or four timestamps per frame; `phases_ms_mean` in `stats.json`).
    #[default]
    Phases,
    /// Every node, and the time between nodes (three timestamps per node).
    Nodes,
    /// The frame alone (two timestamps): what the other two cost is measured against it.
    Frame,
}

impl FrameTiming {
    /// The name the CLI takes.
    pub fn name(self) -> &'static str {
        match self {
            FrameTiming::Phases => "phases",
            FrameTiming::Nodes => "nodes",
            FrameTiming::Frame => "frame",
        }
    }

    /// What the render graph's executor times.
    pub fn graph_timing(self) -> shadel_rg::Timing {
        match self {
            FrameTiming::Phases => shadel_rg::Timing::Phases,
            FrameTiming::Nodes => shadel_rg::Timing::EveryNode,
            FrameTiming::Frame => shadel_rg::Timing::Frame,
        }
    }
}

/// ReSTIR GI settings with one meaning in every method that runs it.
#[derive(Clone, Debug, PartialEq)]
pub struct RestirOptions {
    /// Spatial neighbours per receiver (at most 8).
    pub spatial: u32,
    /// Radius of the spatial search (os-htex: random walks in texels of the texel's level;
    /// ss-restir: pixels). None: the method's default (6 texels, 32 pixels).
    pub spatial_radius: Option<u32>,
    /// Cap on a reservoir's M through temporal reuse.
    pub m_cap: u32,
    /// Bias correction: `basic` (normalization over the candidates whose receiver could have
    /// produced the sample, visibility-checked) when true, `none` (1/M) when false.
    pub bias_basic: bool,
    /// With `basic`: trace the visibility of the chosen sample from the receiver it came from
    /// too. Off by default: that receiver saw the sample when it made it, and the ray costs
    /// ~0.6 of spatial reuse's ~4.8 rays per texel (`BENCHMARKS.md`).
    pub retrace_chosen: bool,
}

impl Default for RestirOptions {
    fn default() -> Self {
        RestirOptions {
            spatial: 3,
            spatial_radius: None,
            m_cap: 20,
            bias_basic: true,
            retrace_chosen: false,
        }
    }
}

impl RestirOptions {
    /// The spatial radius for `method` (its default when none was given).
    pub fn radius(&self, method: Method) -> u32 {
        self.spatial_radius.unwrap_or(match method {
            Method::SsRestir => 32,
            _ => 6,
        })
    }
}

impl RenderOptions {
    /// The scene's own settings (size, frames, bounces) and every other option at its default.
    pub fn for_scene(scene: &Scene, method: Method) -> Self {
        RenderOptions {
            method,
            width: scene.settings.width,
            height: scene.settings.height,
            frames: scene.settings.frames.max(1),
            bounces: scene.settings.bounces,
            samples: 2,
            warmup_frames: 1,
            warm_up: true,
            seed: 0,
            restir: RestirOptions::default(),
            primary: Primary::default(),
            raster_cull: true,
            raster_small_pixels: SMALL_TRIANGLE_PIXELS,
            os_htex: OsHtexOptions::default(),
            os_uv: OsUvOptions::default(),
            denoise: false,
            timing: FrameTiming::default(),
        }
    }

    /// [`RenderOptions::for_scene`] as a user looks at it: denoised where the method has a
    /// denoiser ([`Method::has_denoiser`]). `shadel render` and `shadel view` start here; the
    /// library's and the harness's default stays raw, so a benchmark compares estimates unless a
    /// method asks for `denoise = true`.
    ///
    /// ```
    /// use shadel_engine::options::{Method, RenderOptions};
    /// let scene = shadel_engine::scene::Scene::default();
    /// assert!(RenderOptions::for_display(&scene, Method::OsHtex).denoise);
    /// assert!(!RenderOptions::for_display(&scene, Method::Pt).denoise);
    /// assert!(!RenderOptions::for_scene(&scene, Method::OsHtex).denoise);
    /// ```
    pub fn for_display(scene: &Scene, method: Method) -> Self {
        RenderOptions { denoise: method.has_denoiser(), ..Self::for_scene(scene, method) }
    }

    /// Checks every option's range, naming the CLI flag.
    pub fn validate(&self) -> Result<(), OptionsError> {
        let err = |m: String| Err(OptionsError(m));
        if !(1..=16384).contains(&self.width) || !(1..=16384).contains(&self.height) {
            return err(format!(
                "--size {}x{}: width and height must be in 1..=16384",
                self.width, self.height
            ));
        }
        if !(1..=4096).contains(&self.samples) {
            return err(format!("--samples {}: must be in 1..=4096", self.samples));
        }
        let r = &self.restir;
        if r.spatial > 8 {
            return err(format!("--spatial {}: at most 8 neighbours", r.spatial));
        }
        let radius = r.radius(self.method);
        if !(1..=255).contains(&radius) {
            return err(format!("--spatial-radius {radius}: must be in 1..=255"));
        }
        if r.m_cap == 0 || r.m_cap > 65504 {
            return err(format!(
                "--m-cap {}: must be in 1..=65504 (reservoir M is stored as f16)",
                r.m_cap
            ));
        }
        let o = &self.os_htex;
        if !(o.max_anisotropy.is_finite() && o.max_anisotropy >= 1.0) {
            return err(format!("max anisotropy {}: must be at least 1", o.max_anisotropy));
        }
        if !(0.0..=180.0).contains(&o.crease_angle) {
            return err(format!("--crease-angle {}: must be in 0..=180 degrees", o.crease_angle));
        }
        if !(o.lod_bias.is_finite()
            && o.lod_bias.abs() <= shadel_htex::virtual_texture::MAX_LOD_BIAS)
        {
            return err(format!(
                "--lod-bias {}: must be within ±{} levels",
                o.lod_bias,
                shadel_htex::virtual_texture::MAX_LOD_BIAS
            ));
        }
        if !(1..=16).contains(&o.shade_interval) {
            return err(format!("--shade-interval {}: must be in 1..=16 frames", o.shade_interval));
        }
        if self.denoise && !self.method.has_denoiser() {
            return err(format!(
                "--denoise: {} has no denoiser yet (os-htex has; --denoise=false renders raw)",
                self.method
            ));
        }
        if !(1..=MAX_PERSISTENT_INTERVAL).contains(&o.persistent_interval) {
            return err(format!(
                "--persistent-interval {}: must be in 1..=64 frames",
                o.persistent_interval
            ));
        }
        Ok(())
    }

    /// The frame flags of a frame whose view is (`still`) or is not the last frame's, and whose
    /// instances have held still for `lit_still_frames` frames in a row, this one included (0:
    /// one moved this frame).
    pub(crate) fn flags(&self, still: bool, lit_still_frames: u32) -> FrameFlags {
        FrameFlags {
            fallback: self.os_htex.fallback,
            bias_basic: self.restir.bias_basic,
            retrace_chosen: self.restir.retrace_chosen,
            coarse_stochastic: self.os_htex.coarse_stochastic,
            // Denoised, `auto` keeps direct light in the texels: the temporal average then holds
            // it too, and a displayed frame had half the error of per-pixel light's (BENCHMARKS,
            // "The object-space denoiser").
            pixel_direct: self.os_htex.direct_light.per_pixel(still && !self.denoise),
            spatial: self.restir.spatial,
            spatial_radius: self.restir.radius(self.method),
            denoise_frames: crate::object_space::denoise::max_frames(lit_still_frames),
        }
    }
}

/// How a frame finds each pixel's primary hit.
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    Hash,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum Primary {
    /// Rasterize where the scene has at most 16 triangles per pixel (triangles of up to 16 pixels
    /// in a compute pass, the rest by the draw), else one ray query per pixel (`Primary::resolve`).
    #[default]
    Auto,
    /// Rasterize the instances (no rays).
    Raster,
    /// One ray query per pixel.
    Ray,
}

/// Pixels per triangle below which [`Primary::Auto`] traces instead of rasterizing when the draw
/// rasterizes every triangle (`raster_small_pixels` 0). On lavapipe the draw costs about 1 µs
/// per triangle (setup and binning, one thread) and a primary ray 0.2–2 µs per pixel: 100 k
/// triangles took 97 ms to draw at 128² against 10–50 ms of rays.
pub const PIXELS_PER_RASTER_TRIANGLE: u64 = 4;

/// Triangles per pixel above which [`Primary::Auto`] traces instead of rasterizing when small
/// triangles are rasterized in compute (the default): `raster small` costs about 0.1 µs per
/// triangle on lavapipe, so 100 k triangles cost what 64² primary rays through their BVH do
/// (12.6 against 15.7 ms, 24 triangles per pixel), and 0.2× at 256².
pub const RASTER_TRIANGLES_PER_PIXEL: u64 = 16;

impl Primary {
    /// The name the CLI, the suites and `stats.json` use.
    pub fn name(self) -> &'static str {
        match self {
            Primary::Auto => "auto",
            Primary::Raster => "raster",
            Primary::Ray => "ray",
        }
    }

    /// The choice for a scene drawing `triangles` triangles into `pixels` pixels, small
    /// triangles rasterized in compute unless `small_pixels` is 0
    /// (`RenderOptions::raster_small_pixels`): `Auto` rasterizes when there are at most
    /// [`RASTER_TRIANGLES_PER_PIXEL`] triangles per pixel (with `small_pixels` 0: at least
    /// [`PIXELS_PER_RASTER_TRIANGLE`] pixels per triangle) and traces otherwise; the others stay
    /// as they are.
    ///
    /// ```
    /// use shadel_engine::options::Primary;
    /// assert_eq!(Primary::Auto.resolve(36, 128 * 128, 16), Primary::Raster); // the Cornell box
    /// assert_eq!(Primary::Auto.resolve(100_000, 128 * 128, 16), Primary::Raster); // a scanned bust
    /// assert_eq!(Primary::Auto.resolve(100_000, 32 * 32, 16), Primary::Ray); // ... in a thumbnail
    /// assert_eq!(Primary::Auto.resolve(100_000, 128 * 128, 0), Primary::Ray); // ... drawn whole
    /// assert_eq!(Primary::Raster.resolve(100_000, 32 * 32, 16), Primary::Raster);
    /// ```
    pub fn resolve(self, triangles: u64, pixels: u64, small_pixels: u32) -> Primary {
        let raster = match small_pixels {
            0 => triangles.saturating_mul(PIXELS_PER_RASTER_TRIANGLE) <= pixels,
            _ => triangles <= pixels.saturating_mul(RASTER_TRIANGLES_PER_PIXEL),
        };
        match self {
            Primary::Auto if raster => Primary::Raster,
            Primary::Auto => Primary::Ray,
            chosen => chosen,
        }
    }
}

/// Pixel centres in a triangle's screen bounds up to which `raster small` rasterizes it in
/// compute rather than the draw (`RenderOptions::raster_small_pixels`'s default): on lavapipe
/// the draw's per-triangle setup runs on one thread, the compute pass on all of them.
pub const SMALL_TRIANGLE_PIXELS: u32 = 16;

/// Settings of os-htex (the method-independent ones live in [`RenderOptions`]); the
/// virtual-texture ones apply to os-uv too.
#[derive(Clone, Debug)]
pub struct OsHtexOptions {
    /// Physical shadel slots; None: the persistent layer plus 4 per 64 pixels (4× that per level
    /// of negative lod bias), at most the atlas fully resident and `object_space::MAX_POOL_SLOTS`
    /// (`object_space::pool_size`).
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
    /// On flat-shaded meshes, edges whose faces' normals differ by more than this many degrees
    /// are creases: the Htex filter (gather) and prez's footprint do not blend across them
    /// ([`CreaseRule`]). On meshes with normals the creases are where the normals split. 180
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
    /// Whether direct light is shaded per texel or per pixel at the gather
    /// ([`DEFAULT_DIRECT_LIGHT`]).
    pub direct_light: DirectLight,
}

/// Default [`OsHtexOptions::direct_light`]: chosen with the harness (`benches/direct_light.toml`,
/// BENCHMARKS.md): per pixel cuts the table's accumulated relMSE 17× and loses 1.5× per frame on
/// the moving scene, so each view gets the one that wins for it.
pub const DEFAULT_DIRECT_LIGHT: DirectLight = DirectLight::Auto;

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
/// use shadel_engine::options::persistent_interval_for;
/// assert_eq!(persistent_interval_for(8, Some(0.5), 100, 64 * 64), 8);
/// // 512 shadels of 64 texels against 0.5 × 4096 pixels: once every 16 frames.
/// assert_eq!(persistent_interval_for(8, Some(0.5), 512, 64 * 64), 16);
/// assert_eq!(persistent_interval_for(1, None, 512, 64 * 64), 1);
/// ```
pub fn persistent_interval_for(
    requested: u32,
    refresh_per_pixel: Option<f64>,
    persistent_shadels: u32,
    pixels: u64,
) -> u32 {
    let Some(per_pixel) = refresh_per_pixel else { return requested.max(1) };
    let budget = (per_pixel * pixels as f64).max(1.0);
    let needed = (64.0 * persistent_shadels as f64 / budget)
        .ceil()
        .min(MAX_PERSISTENT_INTERVAL as f64) as u32;
    requested.max(1).max(needed)
}

/// Default [`OsHtexOptions::trilinear`]: nearest-level marking and filtering wins at equal time
/// on every scene of the harness' sweep (BENCHMARKS.md) and lowers the static Cornell box's
/// converged error too (0.0020 → 0.0017); per-frame error on moving scenes rises 1.1–1.5×.
pub const DEFAULT_TRILINEAR: bool = false;

/// Default [`OsHtexOptions::crease_angle`] in degrees, for meshes shaded flat (without normals;
/// a mesh with normals creases where they split, whatever this says, unless it is 180). With
/// face normals irradiance is discontinuous at every edge between faces that are not coplanar, and blending across any
/// of them only adds error: on meshes lit in a box (64², direct light, `cargo bench --bench
/// error_split`) the interpolation error falls steadily from 180° to 1° (bunny 0.00135 → 0.00019,
/// spot 0.00094 → 0.00011, torus 0.0026 → 0.00001, fandisk 0.011 → none measurable). 1° leaves
/// numerically noisy triangulations of one plane smooth.
pub const DEFAULT_CREASE_ANGLE: f32 = 1.0;

impl OsHtexOptions {
    /// The persistent interval a frame of `pixels` pixels runs with, for a persistent layer of
    /// `persistent_shadels` ([`persistent_interval_for`]).
    pub fn persistent_interval_at(&self, persistent_shadels: u32, pixels: u64) -> u32 {
        persistent_interval_for(
            self.persistent_interval,
            self.persistent_refresh_per_pixel,
            persistent_shadels,
            pixels,
        )
    }

    pub fn crease(&self) -> CreaseRule {
        CreaseRule::from_degrees(self.crease_angle)
    }

    /// How prez marks and the gather reads each pixel's texels.
    pub fn pixel_filter(&self) -> shadel_htex::texture::PixelFilter {
        shadel_htex::texture::PixelFilter {
            crease: self.crease(),
            coarse_stochastic: self.coarse_stochastic,
        }
    }

    /// The Htex layout these options give `scene`: the baked one, else one built now (the
    /// scene file's or the per-object density, fitted to the virtual extent). os-uv matches its
    /// density.
    pub fn layout_for(&self, scene: &Scene) -> Result<BakedLayout, shadel_htex::AtlasError> {
        if let Some(b) = &self.layout {
            return Ok(b.clone());
        }
        let config = AtlasConfig {
            virtual_extent: self.virtual_extent,
            texel_density: self.texel_density.unwrap_or(AtlasConfig::default().texel_density),
            max_quad_resolution: self.max_quad_resolution,
            ..Default::default()
        };
        let rule =
            if self.texel_density.is_some() { DensityRule::Fixed } else { DensityRule::PerObject };
        bake_scene(scene, &MeshOptions::default(), &config, rule, |_, _, _| {})
    }
}

impl Default for OsHtexOptions {
    fn default() -> Self {
        OsHtexOptions {
            pool_slots: None,
            layout: None,
            virtual_extent: shadel_htex::atlas::DEFAULT_VIRTUAL_EXTENT,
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
            direct_light: DEFAULT_DIRECT_LIGHT,
        }
    }
}

/// Settings of os-uv's parameterization. The virtual-texture settings (pool, lod bias, max
/// anisotropy, fallback, density, virtual extent) are os-htex's ([`OsHtexOptions`]), so both
/// methods run at the same ones.
#[derive(Clone, Debug, Default)]
pub struct OsUvOptions {
    /// A layout baked by `shadel bake --param uv` (else one is built at load time).
    pub layout: Option<UvLayout>,
    /// Where the charts come from (`--uv-source`).
    pub source: UvSource,
    /// Gutter texels around each chart (`--gutter`; None: 2).
    pub gutter: Option<u32>,
}

impl OsUvOptions {
    pub fn gutter(&self) -> u32 {
        self.gutter.unwrap_or(2)
    }
}

/// ReSTIR GI bias correction (`RestirOptions::bias_basic`).
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum Bias {
    /// MIS-like normalization over the candidates that could have produced the sample (RTXDI).
    Basic,
    /// 1/M normalization (as in the paper).
    None,
}

/// Where an object-space method takes its direct light (`OsHtexOptions::direct_light`).
#[derive(
    Clone,
    Copy,
    Debug,
    Default,
    PartialEq,
    Eq,
    Hash,
    clap::ValueEnum,
    serde::Serialize,
    serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum DirectLight {
    /// Per pixel while the view holds still (the camera and every instance as in the last
    /// frame), per texel while anything moves: a still view converges to sharp shadows, a
    /// moving one keeps the texels' lower noise per frame (BENCHMARKS.md, "Direct light per
    /// pixel"). Denoised (`RenderOptions::denoise`), per texel always: the texels' temporal
    /// average then holds it.
    #[default]
    Auto,
    /// Each shaded texel takes next-event samples and the gather filters them with its indirect
    /// light: less noise per frame, but a texel's footprint blurs a shadow boundary within it
    /// and an accumulated image keeps that blur.
    Texel,
    /// The gather takes next-event samples at each pixel's own surface point; texels carry
    /// indirect light only: sharp shadows and an accumulated image that converges per pixel.
    Pixel,
}

impl DirectLight {
    /// Whether a frame takes direct light per pixel; `still`: its view is the last frame's.
    ///
    /// ```
    /// use shadel_engine::options::DirectLight;
    /// assert!(DirectLight::Auto.per_pixel(true) && !DirectLight::Auto.per_pixel(false));
    /// assert!(DirectLight::Pixel.per_pixel(false) && !DirectLight::Texel.per_pixel(true));
    /// ```
    pub fn per_pixel(self, still: bool) -> bool {
        match self {
            DirectLight::Auto => still,
            DirectLight::Texel => false,
            DirectLight::Pixel => true,
        }
    }
}

/// `--bounces N` or `--bounces inf`.
///
/// ```
/// use shadel_engine::options::parse_bounces;
/// assert_eq!(parse_bounces("3"), Ok(3));
/// assert_eq!(parse_bounces("inf"), Ok(shadel_engine::shading::BOUNCES_UNBOUNDED));
/// assert!(parse_bounces("-1").is_err());
/// ```
pub fn parse_bounces(s: &str) -> Result<u32, String> {
    match s.trim() {
        "inf" | "infinite" | "unbounded" => Ok(crate::shading::BOUNCES_UNBOUNDED),
        v => match v.parse::<u32>() {
            Ok(n) if n < crate::shading::BOUNCES_UNBOUNDED => Ok(n),
            _ => Err(format!("{s:?}: expected a number of bounces or `inf`")),
        },
    }
}

/// `--size WxH`, each side in 1..=16384.
///
/// ```
/// use shadel_engine::options::parse_size;
/// assert_eq!(parse_size("256x128"), Ok([256, 128]));
/// assert!(parse_size("0x8").is_err() && parse_size("big").is_err());
/// ```
pub fn parse_size(s: &str) -> Result<[u32; 2], String> {
    let (w, h) =
        s.split_once(['x', 'X']).ok_or_else(|| format!("{s:?}: expected WxH, e.g. 256x256"))?;
    let side = |v: &str| v.trim().parse::<u32>().ok().filter(|n| (1..=16384).contains(n));
    match (side(w), side(h)) {
        (Some(w), Some(h)) => Ok([w, h]),
        _ => Err(format!("{s:?}: width and height must be whole numbers in 1..=16384")),
    }
}

fn parse_uv_source(s: &str) -> Result<UvSource, String> {
    s.parse()
}

/// The options a caller changes, each `None` where it keeps the scene's value or the default:
/// the one description of every render option's name, type and help. The CLI takes it as
/// flags (`--lod-bias -1`, `--trilinear`, `--fallback=false`), a bench suite's `[[method]]` and
/// the viewer's `--at` lines as keys (`lod_bias = -1.0`, `lod-bias=-1`), and `stats.json` echoes
/// it resolved ([`RenderOverrides::resolved`]). [`RenderOverrides::apply`] is the only place
/// that writes them into [`RenderOptions`].
///
/// ```
/// use shadel_engine::options::{Method, RenderOptions, RenderOverrides};
/// let scene = shadel_engine::scene::Scene::default();
/// let given: RenderOverrides = toml::from_str("lod_bias = -1.0\ntrilinear = true").unwrap();
/// let given = given.with("shade-interval", "4").unwrap();
/// let mut options = RenderOptions::for_scene(&scene, Method::OsHtex);
/// given.apply(&mut options).unwrap();
/// assert_eq!((options.os_htex.lod_bias, options.os_htex.trilinear, options.os_htex.shade_interval), (-1.0, true, 4));
/// assert!(given.with("lod-bais", "1").unwrap_err().to_string().contains("unknown option `lod_bais`"));
/// ```
#[derive(Clone, Debug, Default, PartialEq, clap::Args, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderOverrides {
    /// Image size WxH (default: the scene's).
    #[arg(long, value_parser = parse_size, value_name = "WxH")]
    pub size: Option<[u32; 2]>,
    /// Frames to render (default: the scene's).
    #[arg(long)]
    pub frames: Option<u32>,
    /// Indirect bounces after direct lighting, or `inf` (paths end by Russian roulette)
    /// (default: the scene's; os-htex, os-uv and ss-restir run ReSTIR GI when > 0).
    #[arg(long, value_parser = parse_bounces, value_name = "N|inf")]
    pub bounces: Option<u32>,
    /// Light samples per texel per frame (os-htex, os-uv, ss-restir per pixel), paths per pixel
    /// per frame (pt) (default 2).
    #[arg(long)]
    pub samples: Option<u32>,
    /// Seeds every random stream; renders with different seeds are independent (default 0).
    #[arg(long)]
    pub seed: Option<u32>,
    /// Frames left out of every mean as warm-up: the first shades every shadel (default 1).
    #[arg(long)]
    pub warmup_frames: Option<u32>,
    /// Warm up when the renderer is made, so the first frame compiles no pipeline (default
    /// true; false: the first frame also compiles and zeroes the histories).
    #[arg(long, num_args = 0..=1, require_equals = true, default_missing_value = "true", value_name = "BOOL")]
    pub warm_up: Option<bool>,
    /// What the GPU times in `stats.json` break down (default phases).
    #[arg(long, value_enum)]
    pub timing: Option<FrameTiming>,
    /// os-htex, os-uv, ss-restir: how each pixel's primary hit is found (pt traces its paths from
    /// the eye either way) (default auto).
    #[arg(long, value_enum)]
    pub primary: Option<Primary>,
    /// Rasterized visibility: cull the back faces of closed meshes while the eye is outside
    /// their bounds, which changes no pixel (default true).
    #[arg(long, num_args = 0..=1, require_equals = true, default_missing_value = "true", value_name = "BOOL")]
    pub raster_cull: Option<bool>,
    /// Rasterized visibility: triangles with at most this many pixel centres in their screen
    /// bounds are rasterized in a compute pass rather than by the draw (default 16; 0: the draw
    /// rasterizes every triangle).
    #[arg(long)]
    pub raster_small: Option<u32>,
    /// ReSTIR GI spatial neighbours per receiver, at most 8 (default 3).
    #[arg(long)]
    pub spatial: Option<u32>,
    /// ReSTIR GI spatial radius: texels of the random walks (os-htex, default 6), pixels
    /// (ss-restir, default 32).
    #[arg(long)]
    pub spatial_radius: Option<u32>,
    /// ReSTIR GI temporal M cap (default 20).
    #[arg(long)]
    pub m_cap: Option<u32>,
    /// ReSTIR GI bias correction (default basic).
    #[arg(long, value_enum)]
    pub bias: Option<Bias>,
    /// With `--bias basic`: also trace the visibility of the chosen sample from the receiver it
    /// came from (that receiver saw it when it made it; default false, which saves about one
    /// ray in eight).
    #[arg(long, num_args = 0..=1, require_equals = true, default_missing_value = "true", value_name = "BOOL")]
    pub retrace_chosen: Option<bool>,
    /// os-htex, os-uv: physical pool size in shadel slots (default: the persistent layer plus 4
    /// per 64 pixels, 4× that per level of negative lod bias, at most the atlas fully resident and
    /// 65 535).
    #[arg(long)]
    pub pool: Option<u32>,
    /// os-htex: a layout baked by `shadel bake` (default: built at load time).
    #[arg(long, value_name = "FILE.htexl")]
    pub layout: Option<std::path::PathBuf>,
    /// os-htex, os-uv: take the persistent layer's reservoir where a texel has no history
    /// (default true).
    #[arg(long, num_args = 0..=1, require_equals = true, default_missing_value = "true", value_name = "BOOL")]
    pub fallback: Option<bool>,
    /// os-htex, os-uv: added to every pixel's mip level (default 0: one texel per pixel
    /// footprint; −1: 2×2 texels, for 2–4× the shadels).
    #[arg(long, allow_negative_numbers = true)]
    pub lod_bias: Option<f32>,
    /// os-htex: how far the pixel footprint's major axis may coarsen the mip level beyond its
    /// minor axis (default 1: the major axis; 2 shades finer texels at grazing views, at about
    /// twice the shadels).
    #[arg(long)]
    pub max_anisotropy: Option<f32>,
    /// os-htex: on meshes shaded flat, edges sharper than this many degrees are creases the texel
    /// filter does not blend across (default 1; meshes with normals crease where they split;
    /// 180: blend across every edge).
    #[arg(long)]
    pub crease_angle: Option<f32>,
    /// os-htex, os-uv: shade each shadel once every N frames (staggered), carrying its texels
    /// from last frame in between (default 2; 1: every frame).
    #[arg(long)]
    pub shade_interval: Option<u32>,
    /// os-htex, os-uv: shade a shadel only the persistent layer holds (no pixel reads it this
    /// frame) once every N frames (default 8, longer where the layer is large against the image).
    #[arg(long)]
    pub persistent_interval: Option<u32>,
    /// os-htex, os-uv: mark and filter the two mip levels around each pixel's level (default
    /// false: only the nearest level).
    #[arg(long, num_args = 0..=1, require_equals = true, default_missing_value = "true", value_name = "BOOL")]
    pub trilinear: Option<bool>,
    /// os-htex, os-uv: shade every texel of a shadel a pixel reads (default false: only the
    /// texels the pixels' filters read).
    #[arg(long, num_args = 0..=1, require_equals = true, default_missing_value = "true", value_name = "BOOL")]
    pub whole_shadels: Option<bool>,
    /// os-htex: where a pixel's footprint is past an object's coarsest level, read one of the
    /// filter's taps drawn by weight each frame (default true; false: filter every pixel).
    #[arg(long, num_args = 0..=1, require_equals = true, default_missing_value = "true", value_name = "BOOL")]
    pub coarse_stochastic: Option<bool>,
    /// os-htex, os-uv: where direct light is shaded: texel (next-event samples per shaded
    /// texel, filtered by the gather), pixel (per pixel at the gather; texels carry indirect
    /// light only) or auto (per pixel while the camera and every instance hold still, else per
    /// texel; always per texel when denoised) (default auto).
    #[arg(long, value_enum, value_name = "auto|texel|pixel")]
    pub direct_light: Option<DirectLight>,
    /// Denoise the displayed frame: os-htex accumulates each virtual texel over frames (no
    /// reprojection) and filters across texels through the mesh adjacency (default false; the
    /// other methods have no denoiser yet).
    #[arg(long, num_args = 0..=1, require_equals = true, default_missing_value = "true", value_name = "BOOL")]
    pub denoise: Option<bool>,
    /// os-uv: a UV layout baked by `shadel bake --param uv` (default: built at load time).
    #[arg(long, value_name = "FILE.uvl")]
    pub uv_layout: Option<std::path::PathBuf>,
    /// os-uv: where the charts come from, for a layout built at load time: auto (the mesh's UVs
    /// when valid, else an unwrap), mesh, unwrap (default auto).
    #[arg(long, value_parser = parse_uv_source, value_name = "auto|mesh|unwrap")]
    pub uv_source: Option<UvSource>,
    /// os-uv: gutter texels around each chart, for a layout built at load time (default 2).
    #[arg(long)]
    pub gutter: Option<u32>,
}

impl RenderOverrides {
    /// Writes every option given into `o` (the layout files are read here), then validates the
    /// result.
    pub fn apply(&self, o: &mut RenderOptions) -> Result<(), OptionsError> {
        fn set<T: Copy>(to: &mut T, from: &Option<T>) {
            if let Some(v) = from {
                *to = *v;
            }
        }
        if let Some([w, h]) = self.size {
            (o.width, o.height) = (w, h);
        }
        if self.frames == Some(0) {
            return Err(OptionsError("--frames 0: at least 1".into()));
        }
        set(&mut o.frames, &self.frames);
        set(&mut o.bounces, &self.bounces);
        set(&mut o.samples, &self.samples);
        set(&mut o.seed, &self.seed);
        set(&mut o.warmup_frames, &self.warmup_frames);
        set(&mut o.warm_up, &self.warm_up);
        set(&mut o.timing, &self.timing);
        set(&mut o.primary, &self.primary);
        set(&mut o.raster_cull, &self.raster_cull);
        set(&mut o.raster_small_pixels, &self.raster_small);
        let r = &mut o.restir;
        set(&mut r.spatial, &self.spatial);
        r.spatial_radius = self.spatial_radius.or(r.spatial_radius);
        set(&mut r.m_cap, &self.m_cap);
        if let Some(b) = self.bias {
            r.bias_basic = b == Bias::Basic;
        }
        set(&mut r.retrace_chosen, &self.retrace_chosen);
        let h = &mut o.os_htex;
        h.pool_slots = self.pool.or(h.pool_slots);
        if let Some(p) = &self.layout {
            h.layout =
                Some(BakedLayout::load(p).map_err(|e| OptionsError(format!("--layout: {e}")))?);
        }
        set(&mut h.fallback, &self.fallback);
        set(&mut h.lod_bias, &self.lod_bias);
        set(&mut h.max_anisotropy, &self.max_anisotropy);
        set(&mut h.crease_angle, &self.crease_angle);
        set(&mut h.shade_interval, &self.shade_interval);
        set(&mut h.persistent_interval, &self.persistent_interval);
        set(&mut h.trilinear, &self.trilinear);
        set(&mut h.whole_shadels, &self.whole_shadels);
        set(&mut h.coarse_stochastic, &self.coarse_stochastic);
        set(&mut h.direct_light, &self.direct_light);
        set(&mut o.denoise, &self.denoise);
        let u = &mut o.os_uv;
        if let Some(p) = &self.uv_layout {
            if o.method != Method::OsUv {
                return Err(OptionsError("--uv-layout is for --method os-uv".into()));
            }
            u.layout =
                Some(UvLayout::load(p).map_err(|e| OptionsError(format!("--uv-layout: {e}")))?);
        }
        set(&mut u.source, &self.uv_source);
        u.gutter = self.gutter.or(u.gutter);
        o.validate()
    }

    /// Every option as `o` resolved it (what `stats.json` echoes): all `Some`, but the layout
    /// files, which `RenderOptions` holds loaded, not by name.
    pub fn resolved(o: &RenderOptions) -> Self {
        let (r, h, u) = (&o.restir, &o.os_htex, &o.os_uv);
        RenderOverrides {
            size: Some([o.width, o.height]),
            frames: Some(o.frames),
            bounces: Some(o.bounces),
            samples: Some(o.samples),
            seed: Some(o.seed),
            warmup_frames: Some(o.warmup_frames),
            warm_up: Some(o.warm_up),
            timing: Some(o.timing),
            primary: Some(o.primary),
            raster_cull: Some(o.raster_cull),
            raster_small: Some(o.raster_small_pixels),
            spatial: Some(r.spatial),
            spatial_radius: Some(r.radius(o.method)),
            m_cap: Some(r.m_cap),
            bias: Some(if r.bias_basic { Bias::Basic } else { Bias::None }),
            retrace_chosen: Some(r.retrace_chosen),
            pool: h.pool_slots,
            layout: None,
            fallback: Some(h.fallback),
            lod_bias: Some(h.lod_bias),
            max_anisotropy: Some(h.max_anisotropy),
            crease_angle: Some(h.crease_angle),
            shade_interval: Some(h.shade_interval),
            persistent_interval: Some(h.persistent_interval),
            trilinear: Some(h.trilinear),
            whole_shadels: Some(h.whole_shadels),
            coarse_stochastic: Some(h.coarse_stochastic),
            direct_light: Some(h.direct_light),
            denoise: Some(o.denoise),
            uv_layout: None,
            uv_source: Some(u.source),
            gutter: Some(u.gutter()),
        }
    }

    /// These overrides with `other`'s given ones on top.
    pub fn merged(&self, other: &RenderOverrides) -> RenderOverrides {
        let mut table = self.to_table();
        table.extend(other.to_table());
        Self::from_table(table).expect("two valid overrides merge into a valid one")
    }

    /// These overrides with option `key` (its flag's name, `lod-bias`, or its suite key,
    /// `lod_bias`) set to `value` as text (`-1`, `true`, `raster`); `default` takes the
    /// override away. An unknown key or a value of the wrong type is an error naming both.
    pub fn with(&self, key: &str, value: &str) -> Result<RenderOverrides, OptionsError> {
        let key = key.trim().replace('-', "_");
        if !Self::names().contains(&key) {
            return Err(OptionsError(format!(
                "unknown option `{key}` (one of {})",
                Self::names().join(", ")
            )));
        }
        let mut table = self.to_table();
        if value.trim() == "default" {
            table.remove(&key);
        } else {
            // A number, a boolean or an array as TOML reads it; anything else is a string.
            let v = value.trim();
            let parsed = match key.as_str() {
                "size" => parse_size(v)
                    .map(|[w, h]| toml::Value::Array(vec![(w as i64).into(), (h as i64).into()]))
                    .map_err(OptionsError)?,
                "bounces" => toml::Value::Integer(parse_bounces(v).map_err(OptionsError)? as i64),
                _ => toml::from_str::<toml::Table>(&format!("v = {v}"))
                    .ok()
                    .and_then(|mut t| t.remove("v"))
                    .unwrap_or_else(|| toml::Value::String(v.to_string())),
            };
            table.insert(key.clone(), parsed);
        }
        Self::from_table(table)
            .map_err(|e| OptionsError(format!("option `{key}` = `{value}`: {e}")))
    }

    /// Every option's name as a suite key (`lod_bias`; the flag is `--lod-bias`), in the
    /// order `--help` lists them.
    pub fn names() -> Vec<String> {
        use clap::Args;
        Self::augment_args(clap::Command::new("options"))
            .get_arguments()
            .map(|a| a.get_id().to_string())
            .collect()
    }

    fn to_table(&self) -> toml::Table {
        toml::Table::try_from(self).expect("overrides serialize to a table")
    }

    fn from_table(table: toml::Table) -> Result<Self, toml::de::Error> {
        toml::Value::Table(table).try_into()
    }
}
