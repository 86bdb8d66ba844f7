//! `shadel render` and `shadel graph`: options resolved from the scene and the flags (the
//! engine's [`RenderOverrides`], flattened into both commands), frames through the engine's one
//! [`RenderLog`], images and `stats.json`; and the CPU reference.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::builder::TypedValueParser as _;
use shadel_bench::image_io::{write_exr, write_png};
use shadel_engine::atomic_file::OutputDir;
use shadel_engine::gpu::{GpuConfig, GpuContext};
use shadel_engine::options::{Method as EngineMethod, RenderOptions, RenderOverrides};
use shadel_engine::render::{RenderPlan, Renderer};
use shadel_engine::report::RenderLog;
use shadel_engine::scene::Scene;

/// What `--method` names: a frame-graph method, or the standalone visibility pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RenderMethod {
    /// Primary visibility only: false-colour normals (no frame graph).
    Visibility,
    Frame(EngineMethod),
}

/// `--method`: `visibility` or an engine method's name (`os-htex`, `ss-restir`, `pt`, `os-uv`).
pub fn method_parser() -> impl clap::builder::TypedValueParser<Value = RenderMethod> {
    let names: Vec<&'static str> =
        std::iter::once("visibility").chain(EngineMethod::ALL.map(|m| m.name())).collect();
    clap::builder::PossibleValuesParser::new(names).map(|s| match s.as_str() {
        "visibility" => RenderMethod::Visibility,
        m => RenderMethod::Frame(m.parse().expect("a listed method")),
    })
}

/// The render options for `scene` and `method`: the scene's own settings as a user looks at
/// them (denoised where the method can be), then the flags.
pub fn options(
    scene: &Scene,
    method: EngineMethod,
    flags: &RenderOverrides,
) -> Result<RenderOptions> {
    let mut o = RenderOptions::for_display(scene, method);
    flags.apply(&mut o)?;
    Ok(o)
}

/// frame.exr/png (the last frame) and accum.exr/png (the mean).
fn write_frames(
    out: &OutputDir,
    w: u32,
    h: u32,
    last: &[[f32; 4]],
    mean: &[[f32; 4]],
) -> Result<()> {
    write_exr(&out.file("frame.exr"), w, h, last)?;
    write_png(&out.file("frame.png"), w, h, last)?;
    write_exr(&out.file("accum.exr"), w, h, mean)?;
    write_png(&out.file("accum.png"), w, h, mean)
}

/// `shadel reference`: the CPU path-traced ground truth, with a progress bar and a cache.
pub fn reference(
    scene_path: &Path,
    spp: u32,
    bounces: Option<u32>,
    size: Option<[u32; 2]>,
    seed: u32,
    out: &Path,
    no_cache: bool,
) -> Result<()> {
    use shadel_engine::reference::PathSettings;
    let scene = crate::load_scene(scene_path)?;
    let [width, height] = size.unwrap_or([scene.settings.width, scene.settings.height]);
    let settings = PathSettings {
        width,
        height,
        spp: spp.max(1),
        bounces: bounces.unwrap_or(scene.settings.bounces),
        seed,
        frame: 0,
    };
    if !out.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr")) {
        anyhow::bail!(
            "-o {}: the reference is written as EXR (and a PNG beside it); name the output *.exr",
            out.display()
        );
    }
    let t0 = Instant::now();
    let bar = crate::progress(height as u64, "reference");
    bar.set_message("rows");
    let (image, cached) =
        shadel_bench::run::reference(&scene, &settings, !no_cache, &|done, _| {
            bar.set_position(done as u64)
        })?;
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
pub fn render(
    config: &GpuConfig,
    scene_path: &Path,
    method: EngineMethod,
    flags: &RenderOverrides,
    out: &Path,
) -> Result<()> {
    let t0 = Instant::now();
    let scene = crate::load_scene(scene_path)?;
    let options = options(&scene, method, flags)?;
    let ctx = GpuContext::new(config)?;
    let mut r = Renderer::new(&ctx, &scene, &options)?;
    let (w, h, frames) = (options.width, options.height, options.frames);
    let dir = OutputDir::new(out)
        .with_context(|| format!("cannot prepare output folder {}", out.display()))?;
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
    if method == EngineMethod::OsUv {
        // The seam mask of the last frame: white where the gather's footprint touches a chart boundary.
        let seam: Vec<u32> = r.read_output(shadel_engine::object_space::SEAM_MASK)?;
        let px: Vec<[f32; 4]> =
            seam.iter().map(|&s| if s != 0 { [1.0; 4] } else { [0.0, 0.0, 0.0, 1.0] }).collect();
        write_png(&dir.file("seam.png"), w, h, &px)?;
    }
    let mut stats = log.stats_json(&r);
    let m = stats.as_object_mut().expect("stats are an object");
    m.insert("scene".into(), serde_json::json!(scene_path.display().to_string()));
    m.insert("device".into(), serde_json::json!(ctx.report().name));
    m.insert("wall_ms".into(), serde_json::json!(t0.elapsed().as_secs_f64() * 1e3));
    crate::write_atomic(&dir.file("stats.json"), serde_json::to_string_pretty(&stats)?.as_bytes())?;
    ctx.canary().check()?;
    dir.commit(crate::OUTPUT_FILES)
        .with_context(|| format!("cannot move the outputs into {}", out.display()))?;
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
pub fn graph(
    scene_path: &Path,
    method: EngineMethod,
    dot: bool,
    flags: &RenderOverrides,
) -> Result<()> {
    use std::io::Write;
    let scene = crate::load_scene(scene_path)?;
    let plan = RenderPlan::new(&scene, &options(&scene, method, flags)?)?;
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
