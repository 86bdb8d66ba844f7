//! The `shadel` command-line tool.

/// `println!` that returns a failed write (a full disk) as an error instead of panicking; a
/// closed pipe (`| head`) ends the output quietly.
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        match writeln!(std::io::stdout().lock(), $($t)*) {
            Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
            r => anyhow::Context::context(r, "cannot write to standard output"),
        }
    }};
}

/// `eprintln!` that never panics: when standard error cannot be written there is nowhere left
/// to report it.
macro_rules! errln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($t)*);
    }};
}

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::builder::TypedValueParser as _;
use clap::{Parser, Subcommand, ValueEnum};
use shadel_engine::accel::{GpuScene, TriangleOrder};
use shadel_engine::gpu::{probe_devices, GpuConfig, GpuContext};
use shadel_engine::options::{Method as EngineMethod, RenderOverrides};
use shadel_engine::scene::{LoadOptions, Scene};
use shadel_engine::visibility::{VisHit, VisibilityPass};

#[derive(Parser)]
#[command(
    name = "shadel",
    version,
    about = "Object-space shading on a virtualized per-halfedge texture"
)]
struct Cli {
    /// Turn on Vulkan validation (also SHADEL_VALIDATION=1).
    #[arg(long, global = true)]
    validation: bool,
    /// Smooth meshes that bring no normals up to this many degrees between faces (0: flat); an
    /// object's `smooth_angle` in a scene file wins.
    #[arg(long, global = true, value_name = "DEG", default_value_t = shadel_engine::scene::normals::DEFAULT_SMOOTH_ANGLE)]
    smooth_angle: f32,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the Markdown reference of every command and flag (what `docs/cli.md` holds).
    #[command(hide = true)]
    CliReference,
    /// Print every Vulkan device: driver, version, ray-query support and the limits that matter.
    Info,
    /// Bake the Htex layout (or, with `--param uv`, the UV layout) of a mesh or scene into a
    /// layout file.
    Bake(BakeArgs),
    /// Print what a layout file holds (Htex or UV).
    Inspect {
        layout: PathBuf,
        /// Draw the atlas into this PNG.
        #[arg(long)]
        png: Option<PathBuf>,
    },
    /// Print the compiled frame graph of a scene and method (nodes in order, culled nodes and
    /// why, barriers, resources with their bytes, aliasing), exactly as `render` would run it.
    Graph {
        scene: PathBuf,
        #[arg(long, value_enum, default_value_t = EngineMethod::OsHtex)]
        method: EngineMethod,
        /// Graphviz dot instead of JSON.
        #[arg(long)]
        dot: bool,
        /// JSON (the default).
        #[arg(long, conflicts_with = "dot")]
        json: bool,
        #[command(flatten)]
        flags: RenderOverrides,
    },
    /// Render the CPU reference (path tracing with next-event estimation, all cores); cached by
    /// a hash of scene and settings.
    Reference {
        scene: PathBuf,
        /// Paths per pixel.
        #[arg(long, default_value_t = 256)]
        spp: u32,
        /// Indirect bounces after direct lighting (default: the scene's).
        #[arg(long, value_parser = shadel_engine::options::parse_bounces)]
        bounces: Option<u32>,
        /// Image size WxH (default: the scene's).
        #[arg(long, value_parser = shadel_engine::options::parse_size, value_name = "WxH")]
        size: Option<[u32; 2]>,
        #[arg(long, default_value_t = 1)]
        seed: u32,
        /// Output EXR.
        #[arg(short, long)]
        out: PathBuf,
        /// Render even when a cached result exists.
        #[arg(long)]
        no_cache: bool,
    },
    /// Run a benchmark suite (scenes × methods × seeds against CPU references) and write
    /// results.csv, report.md, plots, image strips and EXRs into --out. With --shard I/N, only
    /// that shard's runs, for `shadel bench merge`.
    #[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
    Bench {
        #[command(subcommand)]
        merge: Option<BenchCommand>,
        /// The suite (see benches/suite.toml).
        #[arg(required = true)]
        suite: Option<PathBuf>,
        /// The suite's `[quick]` settings: a smoke run.
        #[arg(long)]
        quick: bool,
        /// Run shard I of N (a deterministic share of the runs, balanced by cost: each scene's
        /// seed with all its methods, interleaved in one process as unsharded) and write a shard
        /// folder (results.csv, shard.json, EXRs) for `bench merge`.
        #[arg(long, value_name = "I/N")]
        shard: Option<shadel_bench::shard::Shard>,
        /// Output folder (written as a unit).
        #[arg(long, default_value = "out/bench")]
        out: PathBuf,
    },
    /// Open a window on the live render: switch method, settings and debug views in the panel;
    /// orbit (drag, scroll) or fly (W/A/S/D/Q/E); F12 saves a screenshot. With `--frames N
    /// --screenshot FILE` it renders N frames, saves the window (panel included) and closes.
    View {
        /// A scene file (TOML, see scenes/).
        scene: PathBuf,
        #[arg(long, value_enum, default_value_t = EngineMethod::OsHtex)]
        method: EngineMethod,
        /// Internal render width, upscaled to the window (default: 256 on a CPU device, 512 on
        /// a GPU); the height follows the scene's aspect.
        #[arg(long)]
        size: Option<u32>,
        /// Window size WxH in pixels.
        #[arg(long, default_value = "1280x720")]
        window: String,
        /// Close after this many frames.
        #[arg(long)]
        frames: Option<u32>,
        /// With --frames: save the last frame's window contents (PNG) and its layout (.json).
        #[arg(long, requires = "frames")]
        screenshot: Option<PathBuf>,
        /// `FRAME:KEY=VALUE`: before frame FRAME, change a setting as the panel does: the viewer's
        /// own (method, view, camera, accumulate, play, exposure) or any render option under its
        /// flag's name (`lod-bias=-1`, `trilinear=true`, `pool=default` to take a change back).
        /// Repeatable.
        #[arg(long = "at", value_parser = parse_at)]
        at: Vec<(u32, shadel_viewer::state::Action)>,
    },
    /// Render a scene and write images and stats.
    Render {
        /// A scene file (TOML, see scenes/).
        scene: PathBuf,
        /// visibility (primary visibility only: false-colour normals), os-htex, ss-restir, pt
        /// (accumulated) or os-uv (also writes the seam mask).
        #[arg(long, default_value = "visibility", value_parser = render::method_parser())]
        method: render::RenderMethod,
        /// Output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        #[command(flatten)]
        flags: RenderOverrides,
    },
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Merge the folders of `shadel bench SUITE --shard I/N` (every shard of one run, in any
    /// order) and write the report, plots and EXRs the unsharded run would: the same errors,
    /// times as each shard measured them.
    Merge {
        /// The shard folders.
        #[arg(required = true, num_args = 1..)]
        shards: Vec<PathBuf>,
        /// Output folder (written as a unit).
        #[arg(long, default_value = "out/bench")]
        out: PathBuf,
    },
}

#[derive(clap::Args, Clone)]
struct BakeArgs {
    /// Meshes (OBJ, glTF) or scenes (TOML); several are baked in one process.
    #[arg(required = true, num_args = 1..)]
    inputs: Vec<PathBuf>,
    /// The layout file to write; with several inputs (or a path ending in `/`) a folder that
    /// gets one `NAME.htexl` (`.uvl` with `--param uv`) per input.
    #[arg(short, long)]
    out: PathBuf,
    /// Bake smooth test signals and report the largest seam discontinuity.
    #[arg(long)]
    verify: bool,
    /// Texels per world unit along a quad at level 0 (default: 1024 along the scene's diagonal).
    #[arg(long)]
    density: Option<f32>,
    /// Side of the virtual texture in texels.
    #[arg(long, default_value_t = shadel_engine::htex::atlas::DEFAULT_VIRTUAL_EXTENT)]
    extent: u32,
    /// Largest quad resolution.
    #[arg(long, default_value_t = 64)]
    max_res: u32,
    /// Weld tolerance relative to the bounding-box diagonal (0: exact matches only; negative
    /// or not a number: refused).
    #[arg(long, default_value_t = 1e-6, allow_negative_numbers = true)]
    weld: f32,
    /// What to bake: the Htex layout or UV atlases (at the Htex layout's texels per unit area).
    #[arg(long, value_enum, default_value_t = Param::Htex)]
    param: Param,
    /// `--param uv`: where the charts come from.
    #[arg(long, default_value = "auto", value_parser = clap::builder::PossibleValuesParser::new(["auto", "mesh", "unwrap"]).map(|s| s.parse::<shadel_engine::uv::charts::UvSource>().expect("a listed source")))]
    uv_source: shadel_engine::uv::charts::UvSource,
    /// `--param uv`: gutter texels around each chart.
    #[arg(long, default_value_t = 2)]
    gutter: u32,
}

/// The parameterization `shadel bake` writes.
#[derive(Clone, Copy, ValueEnum, PartialEq, Eq, Debug)]
pub enum Param {
    /// The Htex layout (os-htex).
    Htex,
    /// UV atlases at the Htex layout's texel density (os-uv), with their texel → surface tables.
    Uv,
}

mod bake;
mod cli_doc;
mod render;

fn main() {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = Cli::parse();
    if let Err(e) = run(cli) {
        errln!("error: {e:#}");
        std::process::exit(1);
    }
}

/// How every command completes the scenes it loads (`--smooth-angle`), set once in [`run`].
static LOAD_OPTIONS: std::sync::OnceLock<LoadOptions> = std::sync::OnceLock::new();

pub fn load_options() -> LoadOptions {
    LOAD_OPTIONS.get().copied().unwrap_or_default()
}

fn run(cli: Cli) -> Result<()> {
    let mut config = GpuConfig::from_env();
    config.validation |= cli.validation;
    if !shadel_engine::scene::normals::SMOOTH_ANGLES.contains(&cli.smooth_angle) {
        bail!("--smooth-angle {}: must be within 0..=180 degrees", cli.smooth_angle);
    }
    let _ = LOAD_OPTIONS.set(LoadOptions { smooth_angle: cli.smooth_angle });
    match cli.command {
        Command::CliReference => {
            use clap::CommandFactory;
            outln!("{}", cli_doc::markdown(&Cli::command()).trim_end())
        }
        Command::Info => info(),
        Command::Bake(args) => bake::bake(&args),
        Command::Inspect { layout, png } => bake::inspect(&layout, png.as_deref()),
        Command::Graph { scene, method, dot, json: _, flags } => {
            render::graph(&scene, method, dot, &flags)
        }
        Command::Reference { scene, spp, bounces, size, seed, out, no_cache } => {
            render::reference(&scene, spp, bounces, size, seed, &out, no_cache)
        }
        Command::Bench { merge: Some(BenchCommand::Merge { shards, out }), .. } => {
            bench_merge(&shards, &out)
        }
        Command::Bench { merge: None, suite, quick, shard, out } => {
            let suite = suite.context("bench needs a suite file (or `bench merge`)")?;
            bench(&config, &suite, quick, shard, &out)
        }
        Command::View { scene, method, size, window, frames, screenshot, at } => {
            let (w, h) = window
                .split_once('x')
                .and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)))
                .filter(|&(w, h): &(u32, u32)| w > 0 && h > 0)
                .with_context(|| format!("--window {window:?}: expected WxH, e.g. 1280x720"))?;
            let mut o = shadel_viewer::ViewOptions::new(scene);
            o.method = method;
            o.size = size;
            o.window = [w, h];
            o.frames = frames;
            o.screenshot = screenshot;
            o.script = at;
            o.gpu = config;
            o.load = load_options();
            Ok(shadel_viewer::run(o)?)
        }
        Command::Render { scene, method, out, flags } => match method {
            render::RenderMethod::Visibility => render(&config, &scene, flags.size, &out),
            render::RenderMethod::Frame(m) => render::render(&config, &scene, m, &flags, &out),
        },
    }
}

/// `FRAME:KEY=VALUE` of `shadel view --at`.
fn parse_at(s: &str) -> Result<(u32, shadel_viewer::state::Action), String> {
    let (frame, action) = s
        .split_once(':')
        .ok_or_else(|| format!("{s:?}: expected FRAME:KEY=VALUE, e.g. 2:method=ss-restir"))?;
    let frame = frame.parse().map_err(|_| format!("{s:?}: `{frame}` is not a frame number"))?;
    Ok((frame, action.parse()?))
}

/// `shadel bench`: the suite (or one shard of it) with a progress bar, outputs staged and moved
/// in as a unit.
fn bench(
    config: &GpuConfig,
    suite_path: &Path,
    quick: bool,
    shard: Option<shadel_bench::shard::Shard>,
    out: &Path,
) -> Result<()> {
    let t0 = Instant::now();
    let mut suite = shadel_bench::suite::Suite::load(suite_path, quick)?;
    suite.load = load_options();
    let ctx = GpuContext::new(config)?;
    let dir = shadel_engine::atomic_file::OutputDir::new(out)
        .with_context(|| format!("cannot prepare output folder {}", out.display()))?;
    let bar = progress(1, "bench");
    let mut show = |done, total, what: &str| {
        bar.set_length(total);
        bar.set_position(done);
        bar.set_message(what.to_string());
    };
    let device = ctx.report().name.clone();
    let wrote = if let Some(shard) = shard {
        let runs = shard.runs(&suite);
        let results =
            shadel_bench::run::run_selected(&ctx, &suite, &|k| runs.contains(&k), &mut show)?;
        bar.finish_and_clear();
        shadel_bench::shard::write(&dir.file(""), &suite, shard, &results, &device)?;
        format!("shard {shard} ({} runs): {{results.csv, shard.json, EXRs}}", runs.len())
    } else {
        let results = shadel_bench::run::run_suite(&ctx, &suite, &mut show)?;
        bar.finish_and_clear();
        shadel_bench::report::write(&dir.file(""), &suite, &results, &device)?;
        "{results.csv, report.md, plots, strips, EXRs}".to_string()
    };
    ctx.canary().check()?;
    dir.commit(&[]).with_context(|| format!("cannot move the outputs into {}", out.display()))?;
    errln!("shadel: wrote {}/{wrote} in {:.0} s", out.display(), t0.elapsed().as_secs_f64());
    Ok(())
}

/// `shadel bench merge`: the shards' folders into one report, written as a unit.
fn bench_merge(shards: &[PathBuf], out: &Path) -> Result<()> {
    let (suite, results, device) = shadel_bench::shard::merge(shards)?;
    let dir = shadel_engine::atomic_file::OutputDir::new(out)
        .with_context(|| format!("cannot prepare output folder {}", out.display()))?;
    shadel_bench::report::write(&dir.file(""), &suite, &results, &device)?;
    dir.commit(&[]).with_context(|| format!("cannot move the outputs into {}", out.display()))?;
    errln!(
        "shadel: merged {} shards of {} into {}/{{results.csv, report.md, plots, strips, EXRs}}",
        shards.len(),
        suite.path.display(),
        out.display()
    );
    Ok(())
}

fn info() -> Result<()> {
    let devices = probe_devices().context("cannot enumerate Vulkan devices")?;
    if devices.is_empty() {
        bail!("no Vulkan device found; on Debian run scripts/setup.sh to install lavapipe");
    }
    let mib = |b: u64| b as f64 / (1024.0 * 1024.0);
    for (i, d) in devices.iter().enumerate() {
        let (a, b, c) = d.api_version;
        let l = &d.limits;
        outln!("device {i}: {}", d.name)?;
        outln!("  type: {}", d.device_type)?;
        outln!("  driver: {}", d.driver)?;
        outln!("  vulkan: {a}.{b}.{c}")?;
        outln!("  ray_query: {}", if d.ray_query { "yes" } else { "no" })?;
        outln!(
            "  acceleration_structure: {}",
            if d.acceleration_structure { "yes" } else { "no" }
        )?;
        outln!(
            "  qualifies: {}",
            if d.qualifies() {
                "yes".to_string()
            } else {
                format!("no (lacks {})", d.missing.join(", "))
            }
        )?;
        outln!("  max_compute_workgroup_count: {:?}", l.max_compute_workgroup_count)?;
        outln!("  max_compute_workgroup_invocations: {}", l.max_compute_workgroup_invocations)?;
        outln!("  max_compute_shared_memory: {} B", l.max_compute_shared_memory)?;
        outln!("  max_storage_buffer_range: {:.0} MiB", mib(l.max_storage_buffer_range as u64))?;
        outln!("  max_push_constants: {} B", l.max_push_constants)?;
        outln!("  timestamp_period: {} ns", l.timestamp_period_ns)?;
        outln!("  max_instance_count: {}", l.max_instance_count)?;
        outln!("  max_primitive_count: {}", l.max_primitive_count)?;
        outln!(
            "  device_local_memory: {:.0} MiB (host-visible: {})",
            mib(l.device_local_bytes),
            l.host_visible_device_local
        )?;
    }
    Ok(())
}

/// A progress bar on stderr for `len` steps of long work; indicatif draws nothing (and writes no
/// escape codes) when stderr is not a terminal, such as a log file.
pub(crate) fn progress(len: u64, what: &'static str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(len),
        indicatif::ProgressDrawTarget::stderr(),
    );
    let style = indicatif::ProgressStyle::with_template(
        "[{prefix}] {bar:30} {pos}/{len} {msg} ({elapsed}, about {eta} left)",
    )
    .expect("a valid template");
    bar.set_style(style);
    bar.set_prefix(what);
    bar
}

/// Every file `shadel render` may write into its `--out` folder: a run removes those of an
/// earlier run that it does not write itself, so the folder always describes one run.
pub(crate) const OUTPUT_FILES: &[&str] = &[
    "frame.exr",
    "frame.png",
    "accum.exr",
    "accum.png",
    "stats.json",
    "visibility.png",
    "seam.png",
];

/// Writes `bytes` to `path` through a temporary file and a rename, so a failure never leaves a
/// half-written output.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    shadel_engine::atomic_file::write(path, bytes)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Loads a scene and says what loading decided (a default sky) and what the user should know
/// before rendering it (that nothing lights it).
pub fn load_scene(path: &Path) -> Result<Scene> {
    let scene = Scene::load_with(path, &load_options())?;
    for notice in scene.notices() {
        errln!("shadel: {notice}");
    }
    Ok(scene)
}

fn render(config: &GpuConfig, scene_path: &Path, size: Option<[u32; 2]>, out: &Path) -> Result<()> {
    let t0 = Instant::now();
    let mut scene = load_scene(scene_path)?;
    if let Some([w, h]) = size {
        scene.settings.width = w;
        scene.settings.height = h;
    }
    // Animated instances at frame 0.
    let frame0 = scene.at_frame(0);
    for (inst, t) in scene.instances.iter_mut().zip(frame0) {
        inst.transform = t;
    }
    let (w, h) = (scene.settings.width, scene.settings.height);
    let dir = shadel_engine::atomic_file::OutputDir::new(out)
        .with_context(|| format!("cannot prepare output folder {}", out.display()))?;
    let ctx = GpuContext::new(config)?;
    errln!(
        "shadel: {} on {} ({} triangles, {w}x{h})",
        scene.name,
        ctx.report().name,
        scene.triangle_count()
    );

    let t_build = Instant::now();
    let gpu_scene = GpuScene::build(&ctx, &scene, TriangleOrder::Morton)?;
    let build_ms = t_build.elapsed().as_secs_f64() * 1e3;
    let pass = VisibilityPass::new(&ctx)?;
    let frame = scene.camera.frame(w, h);
    let vis = pass.run(&ctx, &gpu_scene, &frame, [0.0, 0.0])?;

    let png = normals_png(&scene, &vis.hits, w, h)?;
    write_atomic(&dir.file("visibility.png"), &png)?;
    let covered = vis.hits.iter().filter(|h| h.is_hit()).count();
    let stats = serde_json::json!({
        "scene": scene_path.display().to_string(),
        "method": "visibility",
        "device": ctx.report().name,
        "driver": ctx.report().driver,
        "size": [w, h],
        "triangles": scene.triangle_count(),
        "instances": scene.instances.len(),
        "covered_pixels": covered,
        "passes": { "visibility": { "gpu_ms": vis.gpu_ms } },
        "total_gpu_ms": vis.gpu_ms,
        "accel_build_ms_wall": build_ms,
        "wall_ms": t0.elapsed().as_secs_f64() * 1e3,
    });
    write_atomic(&dir.file("stats.json"), serde_json::to_string_pretty(&stats)?.as_bytes())?;
    ctx.canary().check()?;
    dir.commit(OUTPUT_FILES)
        .with_context(|| format!("cannot move the outputs into {}", out.display()))?;
    errln!(
        "shadel: wrote {}/visibility.png and stats.json (visibility {:.2} ms GPU, {covered} of {} pixels covered)",
        out.display(),
        vis.gpu_ms,
        w * h
    );
    Ok(())
}

/// False-colour world-space normals (0.5 + 0.5·n); black where the ray missed.
fn normals_png(scene: &Scene, hits: &[VisHit], w: u32, h: u32) -> Result<Vec<u8>> {
    let mut img = image::RgbImage::new(w, h);
    for (i, hit) in hits.iter().enumerate() {
        if !hit.is_hit() {
            continue;
        }
        let inst = &scene.instances[hit.instance as usize];
        let mesh = &scene.meshes[inst.mesh as usize];
        let [a, b, c] = mesh.triangles[hit.triangle as usize]
            .map(|v| inst.transform.transform_point3(mesh.positions[v as usize]));
        let n = (b - a).cross(c - a).normalize_or_zero();
        let rgb = (n * 0.5 + 0.5).clamp(glam::Vec3::ZERO, glam::Vec3::ONE) * 255.0;
        img.put_pixel(
            i as u32 % w,
            i as u32 / w,
            image::Rgb([rgb.x as u8, rgb.y as u8, rgb.z as u8]),
        );
    }
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)?;
    Ok(bytes)
}
