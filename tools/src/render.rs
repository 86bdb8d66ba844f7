//! `shadel render` and `shadel graph`: options resolved from the scene and the flags in one
//! place ([`RenderFlags::options`]), frames through the engine's one [`RenderLog`], images and
//! `stats.json`; and the CPU reference.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use clap::ValueEnum;
use shadel_bench::image_io::{write_exr, write_png};
use shadel_engine::atomic_file::OutputDir;
use shadel_engine::gpu::{GpuConfig, GpuContext};
use shadel_engine::htex::BakedLayout;
use shadel_engine::os_uv::UvLayout;
use shadel_engine::uv_atlas::UvSource;
use shadel_engine::render::{FrameTiming, Method as EngineMethod, RenderOptions, RenderPlan, Renderer, RestirOptions};
use shadel_engine::report::RenderLog;
use shadel_engine::scene::Scene;

use crate::Method;

/// ReSTIR GI bias correction.
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum Bias {
    /// 1/M normalization (as in the paper).
    None,
    /// MIS-like normalization over the candidates that could have produced the sample (RTXDI).
    Basic,
}

/// What `stats.json`'s GPU times break down (`--timing`).
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum TimingArg {
    /// The frame's phases: the draw, prez + allocate + remap, shading (three or four
    /// timestamps per frame, `phases_ms_mean`)
    Phases,
    /// Every node (`nodes_ms_mean`) and the time between nodes: on lavapipe the timestamps add
    /// 3–15 % to an os-htex frame
    Nodes,
    /// The frame alone (two timestamps)
    Frame,
}

impl TimingArg {
    pub fn engine(self) -> FrameTiming {
        match self {
            TimingArg::Phases => FrameTiming::Phases,
            TimingArg::Nodes => FrameTiming::Nodes,
            TimingArg::Frame => FrameTiming::Frame,
        }
    }
}

/// How a frame finds each pixel's primary hit (`--primary`).
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum PrimaryArg {
    /// Rasterize when the scene has at least 4 pixels per triangle, else trace (on lavapipe a
    /// drawn triangle costs about what 4 primary rays do).
    Auto,
    /// Rasterize the instances: no primary rays.
    Raster,
    /// One ray query per pixel.
    Ray,
}

impl PrimaryArg {
    pub fn engine(self) -> shadel_engine::raster::Primary {
        match self {
            PrimaryArg::Auto => shadel_engine::raster::Primary::Auto,
            PrimaryArg::Raster => shadel_engine::raster::Primary::Raster,
            PrimaryArg::Ray => shadel_engine::raster::Primary::Ray,
        }
    }
}

/// Where os-uv's charts come from (`--uv-source`).
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum UvSourceArg {
    /// The mesh's own UVs when valid and non-overlapping (repacked), else an automatic unwrap.
    Auto,
    /// The mesh's own UVs (an error when missing, degenerate or overlapping).
    Mesh,
    /// Always an automatic unwrap (uvunwrap).
    Unwrap,
}

impl UvSourceArg {
    pub fn engine(self) -> UvSource {
        match self {
            UvSourceArg::Auto => UvSource::Auto,
            UvSourceArg::Mesh => UvSource::Mesh,
            UvSourceArg::Unwrap => UvSource::Unwrap,
        }
    }
}

/// The flags `render` and `graph` share; each left out takes the scene's value or the default.
#[derive(clap::Args, Clone, Debug)]
pub struct RenderFlags {
    /// Image size WxH (default: the scene's).
    #[arg(long)]
    pub size: Option<String>,
    /// Frames to render (default: the scene's).
    #[arg(long)]
    pub frames: Option<u32>,
    /// Indirect bounces after direct lighting, or `inf` (paths end by Russian roulette) (default:
    /// the scene's; os-htex and ss-restir run ReSTIR GI when > 0).
    #[arg(long, value_parser = parse_bounces)]
    pub bounces: Option<u32>,
    /// Light samples per texel per frame (os-htex), paths per pixel per frame (pt).
    #[arg(long, default_value_t = 2)]
    pub samples: u32,
    /// Physical pool size in shadel slots (os-htex; default: persistent layer + 16 per 64 pixels, at most 65 535).
    #[arg(long)]
    pub pool: Option<u32>,
    /// A layout baked by `shadel bake` (os-htex; default: built at load time).
    #[arg(long)]
    pub layout: Option<PathBuf>,
    /// ReSTIR GI bias correction (os-htex, ss-restir).
    #[arg(long, value_enum, default_value_t = Bias::Basic)]
    pub bias: Bias,
    /// With `--bias basic`: also trace the visibility of the chosen sample from the receiver it
    /// came from (that receiver saw it when it made it; off saves about one ray in eight).
    #[arg(long)]
    pub retrace_chosen: bool,
    /// ReSTIR GI spatial neighbours per receiver (os-htex, ss-restir; at most 8).
    #[arg(long, default_value_t = 3)]
    pub spatial: u32,
    /// No persistent-layer fallback for texels without history (os-htex).
    #[arg(long)]
    pub no_fallback: bool,
    /// ReSTIR GI spatial radius: texels of the random walks (os-htex, default 6), pixels
    /// (ss-restir, default 32).
    #[arg(long)]
    pub spatial_radius: Option<u32>,
    /// ReSTIR GI temporal M cap (os-htex, ss-restir).
    #[arg(long, default_value_t = 20)]
    pub m_cap: u32,
    /// os-htex, os-uv: added to every pixel's mip level (0: one texel per pixel footprint; −1:
    /// 2×2 texels, for 2–4× the shadels).
    #[arg(long, default_value_t = shadel_engine::os_htex::DEFAULT_LOD_BIAS, allow_negative_numbers = true)]
    pub lod_bias: f32,
    /// os-htex: how far the pixel footprint's major axis may coarsen the mip level beyond its
    /// minor axis (1: major axis; 2 shades finer texels at grazing views, at about twice the
    /// shadels).
    #[arg(long, default_value_t = 1.0)]
    pub max_anisotropy: f32,
    /// os-htex: edges sharper than this many degrees are creases the texel filter does not blend
    /// across (180: blend across every edge).
    #[arg(long, default_value_t = shadel_engine::os_htex::DEFAULT_CREASE_ANGLE)]
    pub crease_angle: f32,
    /// os-uv: a UV layout baked by `shadel bake --param uv` (default: built at load time).
    #[arg(long)]
    pub uv_layout: Option<PathBuf>,
    /// os-uv: where the charts come from, for a layout built at load time.
    #[arg(long, value_enum, default_value_t = UvSourceArg::Auto)]
    pub uv_source: UvSourceArg,
    /// os-uv: gutter texels around each chart, for a layout built at load time.
    #[arg(long, default_value_t = 2)]
    pub gutter: u32,
    /// os-htex, os-uv: shade each shadel once every N frames (staggered), carrying its texels
    /// from last frame in between (1: every frame).
    #[arg(long, default_value_t = shadel_engine::os_htex::DEFAULT_SHADE_INTERVAL)]
    pub shade_interval: u32,
    /// os-htex, os-uv: shade each shadel only the persistent layer holds (no pixel reads it this
    /// frame) once every N frames.
    #[arg(long, default_value_t = shadel_engine::os_htex::DEFAULT_PERSISTENT_INTERVAL)]
    pub persistent_interval: u32,
    /// os-htex, os-uv: mark and filter the two mip levels around each pixel's level (default:
    /// only the nearest level).
    #[arg(long)]
    pub trilinear: bool,
    /// os-htex, os-uv: shade every texel of a shadel a pixel reads (default: only the texels the
    /// pixels' filters read).
    #[arg(long)]
    pub whole_shadels: bool,
    /// os-htex: filter every pixel, also where its footprint is past an object's coarsest level
    /// (default: such a pixel reads one of the filter's taps, drawn by weight each frame).
    #[arg(long)]
    pub no_coarse_stochastic: bool,
    /// os-htex, os-uv, ss-restir: how each pixel's primary hit is found (pt traces its paths
    /// from the eye either way).
    #[arg(long, value_enum, default_value_t = PrimaryArg::Auto)]
    pub primary: PrimaryArg,
    /// Rasterized visibility: draw the back faces of closed meshes too (default: culled while
    /// the eye is outside the mesh's bounds, which changes no pixel).
    #[arg(long)]
    pub no_raster_cull: bool,
    /// Rasterized visibility: triangles with at most this many pixel centres in their screen
    /// bounds are rasterized in a compute pass rather than by the draw (0: the draw rasterizes
    /// every triangle).
    #[arg(long, default_value_t = shadel_engine::raster::SMALL_TRIANGLE_PIXELS)]
    pub raster_small: u32,
    /// Frames left out of every mean as warm-up (the first shades every shadel).
    #[arg(long, default_value_t = 1)]
    pub warmup: u32,
    /// Do not warm up when the renderer is made: the first frame then also compiles the
    /// pipelines (on drivers that compile at the first dispatch) and zeroes the histories.
    #[arg(long)]
    pub no_warm_up: bool,
    /// What the GPU times in `stats.json` break down.
    #[arg(long, value_enum, default_value_t = TimingArg::Phases)]
    pub timing: TimingArg,
}

impl RenderFlags {
    /// The render options for `scene`: its own settings, then these flags.
    pub fn options(&self, scene: &Scene, method: EngineMethod) -> Result<RenderOptions> {
        let mut o = RenderOptions::for_scene(scene, method);
        if let Some(s) = &self.size {
            (o.width, o.height) = crate::parse_size(s)?;
        }
        if let Some(f) = self.frames {
            anyhow::ensure!(f >= 1, "--frames {f}: at least 1");
            o.frames = f;
        }
        o.bounces = self.bounces.unwrap_or(o.bounces);
        o.samples = self.samples;
        o.warmup_frames = self.warmup;
        o.warm_up = !self.no_warm_up;
        o.timing = self.timing.engine();
        o.primary = self.primary.engine();
        o.raster_cull = !self.no_raster_cull;
        o.raster_small_pixels = self.raster_small;
        let h = &mut o.os_htex;
        h.pool_slots = self.pool;
        if let Some(p) = &self.layout {
            h.layout = Some(BakedLayout::load(p)?);
        }
        h.fallback = !self.no_fallback;
        h.max_anisotropy = self.max_anisotropy;
        h.lod_bias = self.lod_bias;
        h.crease_angle = self.crease_angle;
        h.shade_interval = self.shade_interval;
        h.persistent_interval = self.persistent_interval;
        h.trilinear = self.trilinear || shadel_engine::os_htex::DEFAULT_TRILINEAR;
        h.whole_shadels = self.whole_shadels || shadel_engine::os_htex::DEFAULT_WHOLE_SHADELS;
        h.coarse_stochastic = !self.no_coarse_stochastic && shadel_engine::os_htex::DEFAULT_COARSE_STOCHASTIC;
        let u = &mut o.os_uv;
        if let Some(p) = &self.uv_layout {
            anyhow::ensure!(method == EngineMethod::OsUv, "--uv-layout is for --method os-uv");
            u.layout = Some(UvLayout::load(p)?);
        }
        u.source = self.uv_source.engine();
        u.gutter = Some(self.gutter);
        o.restir = RestirOptions { spatial: self.spatial, spatial_radius: self.spatial_radius, m_cap: self.m_cap, bias_basic: self.bias == Bias::Basic, retrace_chosen: self.retrace_chosen };
        o.validate()?;
        Ok(o)
    }
}

/// `--bounces N` or `--bounces inf`.
pub fn parse_bounces(s: &str) -> Result<u32, String> {
    match s.trim() {
        "inf" | "infinite" | "unbounded" => Ok(shadel_engine::shading::BOUNCES_UNBOUNDED),
        v => match v.parse::<u32>() {
            Ok(n) if n < shadel_engine::shading::BOUNCES_UNBOUNDED => Ok(n),
            _ => Err(format!("{s:?}: expected a number of bounces or `inf`")),
        },
    }
}

pub(crate) fn engine_method(m: Method) -> EngineMethod {
    match m {
        Method::OsHtex => EngineMethod::OsHtex,
        Method::SsRestir => EngineMethod::SsRestir,
        Method::Pt => EngineMethod::Pt,
        Method::OsUv => EngineMethod::OsUv,
        Method::Visibility => unreachable!("the visibility pass is not a frame-graph method"),
    }
}

/// frame.exr/png (the last frame) and accum.exr/png (the mean).
fn write_frames(out: &OutputDir, w: u32, h: u32, last: &[[f32; 4]], mean: &[[f32; 4]]) -> Result<()> {
    write_exr(&out.file("frame.exr"), w, h, last)?;
    write_png(&out.file("frame.png"), w, h, last)?;
    write_exr(&out.file("accum.exr"), w, h, mean)?;
    write_png(&out.file("accum.png"), w, h, mean)
}

/// `shadel reference`: the CPU path-traced ground truth, with a progress bar and a cache.
pub fn reference(scene_path: &Path, spp: u32, bounces: Option<u32>, size: Option<&str>, seed: u32, out: &Path, no_cache: bool) -> Result<()> {
    use shadel_engine::reference::PathSettings;
    let scene = Scene::load(scene_path)?;
    let (width, height) = match size {
        Some(s) => crate::parse_size(s)?,
        None => (scene.settings.width, scene.settings.height),
    };
    let settings = PathSettings { width, height, spp: spp.max(1), bounces: bounces.unwrap_or(scene.settings.bounces), seed, frame: 0 };
    if !out.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr")) {
        anyhow::bail!("-o {}: the reference is written as EXR (and a PNG beside it); name the output *.exr", out.display());
    }
    let t0 = Instant::now();
    let bar = crate::progress(height as u64, "reference");
    bar.set_message("rows");
    let (image, cached) = shadel_bench::run::reference(&scene, &settings, !no_cache, &|done, _| bar.set_position(done as u64))?;
    bar.finish_and_clear();
    write_exr(out, width, height, &image)?;
    write_png(&out.with_extension("png"), width, height, &image)?;
    if let Some(entry) = cached {
        errln!("shadel: {} from the cache ({})", out.display(), entry.display());
        return Ok(());
    }
    errln!(
        "shadel: wrote {} ({width}x{height}, {} spp, {} bounces) in {:.1} s",
        out.display(),
        settings.spp,
        settings.bounces,
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

/// `shadel render --method os-htex|pt`: frames, the accumulated mean, images and stats.
pub fn render(config: &GpuConfig, scene_path: &Path, method: Method, flags: &RenderFlags, out: &Path) -> Result<()> {
    let t0 = Instant::now();
    let scene = Scene::load(scene_path)?;
    let options = flags.options(&scene, engine_method(method))?;
    let ctx = GpuContext::new(config)?;
    let mut r = Renderer::new(&ctx, &scene, &options)?;
    let (w, h, frames) = (options.width, options.height, options.frames);
    let dir = OutputDir::new(out).with_context(|| format!("cannot prepare output folder {}", out.display()))?;
    errln!(
        "shadel: {} on {} ({}, {} triangles, {w}x{h}, {frames} frames, {} bounces)",
        scene.name,
        ctx.report().name,
        options.method,
        scene.triangle_count(),
        options.bounces
    );
    let mut log = RenderLog::new(&options);
    let bar = crate::progress(frames as u64, "render");
    for _ in 0..frames {
        let frame = r.render_frame()?;
        bar.inc(1);
        bar.set_message(format!("frames, last {:.1} ms GPU", frame.timings.total_ms));
        log.push(&frame);
    }
    bar.finish_and_clear();
    write_frames(&dir, w, h, log.last_image(), &log.mean_image())?;
    if method == Method::OsUv {
        // The seam mask of the last frame: white where the gather's footprint touches a chart boundary.
        let seam: Vec<u32> = r.read_output(shadel_engine::os_htex::SEAM_MASK)?;
        let px: Vec<[f32; 4]> = seam.iter().map(|&s| if s != 0 { [1.0; 4] } else { [0.0, 0.0, 0.0, 1.0] }).collect();
        write_png(&dir.file("seam.png"), w, h, &px)?;
    }
    let mut stats = log.stats_json(&r);
    let m = stats.as_object_mut().expect("stats are an object");
    m.insert("scene".into(), serde_json::json!(scene_path.display().to_string()));
    m.insert("device".into(), serde_json::json!(ctx.report().name));
    m.insert("wall_ms".into(), serde_json::json!(t0.elapsed().as_secs_f64() * 1e3));
    crate::write_atomic(&dir.file("stats.json"), serde_json::to_string_pretty(&stats)?.as_bytes())?;
    ctx.canary().check()?;
    dir.commit(crate::OUTPUT_FILES).with_context(|| format!("cannot move the outputs into {}", out.display()))?;
    let steady = match log.frame_ms_mean() {
        Some(ms) => format!("{ms:.1} ms GPU per steady frame over {} frames", log.steady_frames()),
        None => "no steady frame (raise --frames above --warmup)".into(),
    };
    errln!(
        "shadel: wrote {}/{{frame.exr, frame.png, accum.exr, accum.png, stats.json}} ({steady}; warm-up {:.1} ms)",
        out.display(),
        log.warmup_ms()
    );
    Ok(())
}

/// `shadel graph`: the compiled frame graph of a scene and method, without a GPU, from the same
/// options `render` would use.
pub fn graph(scene_path: &Path, method: Method, dot: bool, flags: &RenderFlags) -> Result<()> {
    use std::io::Write;
    anyhow::ensure!(method != Method::Visibility, "--method visibility has no frame graph; use os-htex or pt");
    let scene = Scene::load(scene_path)?;
    let plan = RenderPlan::new(&scene, &flags.options(&scene, engine_method(method))?)?;
    let compiled = plan.compile()?;
    let text = if dot {
        shadel_engine::rg::export::to_dot(&compiled)
    } else {
        serde_json::to_string_pretty(&shadel_engine::rg::export::to_json(&compiled))? + "\n"
    };
    // A closed pipe (`| head`) is not an error worth a panic.
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => r.context("cannot write to standard output"),
    }
}
