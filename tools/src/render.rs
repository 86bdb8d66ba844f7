//! `shadel render --method os-htex`: frames, the accumulated mean, images and stats.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use shadel_engine::gpu::{GpuConfig, GpuContext};
use shadel_engine::htex::BakedLayout;
use shadel_engine::os_htex::{OsHtex, OsHtexOptions};
use shadel_engine::scene::Scene;

pub struct RenderArgs {
    pub scene: PathBuf,
    pub size: Option<String>,
    pub out: PathBuf,
    pub frames: Option<u32>,
    pub bounces: Option<u32>,
    pub samples: u32,
    pub pool: Option<u32>,
    pub layout: Option<PathBuf>,
    pub bias_basic: bool,
    pub spatial: u32,
    pub spatial_radius: u32,
    pub m_cap: u32,
    pub fallback: bool,
}

/// Writes an RGB EXR through a temporary file and a rename.
pub fn write_exr(path: &Path, w: u32, h: u32, rgb: &[[f32; 4]]) -> Result<()> {
    let tmp = path.with_extension("exr.tmp.exr");
    exr::prelude::write_rgb_file(&tmp, w as usize, h as usize, |x, y| {
        let p = rgb[y * w as usize + x];
        (p[0], p[1], p[2])
    })
    .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))
}

/// Linear → sRGB-encoded 8-bit PNG (clamped).
pub fn write_png(path: &Path, w: u32, h: u32, rgb: &[[f32; 4]]) -> Result<()> {
    let enc = |c: f32| {
        let c = if c.is_finite() { c.clamp(0.0, 1.0) } else { 0.0 };
        let s = if c <= 0.0031308 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
        (s * 255.0 + 0.5) as u8
    };
    let img = image::RgbImage::from_fn(w, h, |x, y| {
        let p = rgb[(y * w + x) as usize];
        image::Rgb([enc(p[0]), enc(p[1]), enc(p[2])])
    });
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)?;
    crate::write_atomic(path, &bytes)
}

/// The scene, image size and frame count of a render, with the output folder made.
fn prepare(args: &RenderArgs) -> Result<(Scene, u32, u32, u32)> {
    let scene = Scene::load(&args.scene)?;
    let (w, h) = match &args.size {
        Some(s) => crate::parse_size(s)?,
        None => (scene.settings.width, scene.settings.height),
    };
    let frames = args.frames.unwrap_or(scene.settings.frames).max(1);
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create output folder {}", args.out.display()))?;
    Ok((scene, w, h, frames))
}

/// Adds an image to the running sum.
fn accumulate(accum: &mut [[f64; 4]], image: &[[f32; 4]]) {
    for (a, p) in accum.iter_mut().zip(image) {
        for c in 0..3 {
            a[c] += p[c] as f64;
        }
    }
}

/// frame.exr/png (the last frame) and accum.exr/png (the mean).
fn write_frames(out: &Path, w: u32, h: u32, last: &[[f32; 4]], mean: &[[f32; 4]]) -> Result<()> {
    write_exr(&out.join("frame.exr"), w, h, last)?;
    write_png(&out.join("frame.png"), w, h, last)?;
    write_exr(&out.join("accum.exr"), w, h, mean)?;
    write_png(&out.join("accum.png"), w, h, mean)
}

pub fn os_htex(config: &GpuConfig, args: &RenderArgs) -> Result<()> {
    let t0 = Instant::now();
    let (scene, w, h, frames) = prepare(args)?;
    let bounces = args.bounces.unwrap_or(scene.settings.bounces);
    let layout = match &args.layout {
        Some(p) => Some(BakedLayout::load(p)?),
        None => None,
    };
    let ctx = GpuContext::new(config)?;
    let options = OsHtexOptions {
        width: w,
        height: h,
        samples: args.samples,
        pool_slots: args.pool,
        layout,
        bounces,
        spatial: args.spatial,
        spatial_radius: args.spatial_radius,
        m_cap: args.m_cap,
        bias_basic: args.bias_basic,
        fallback: args.fallback,
        ..Default::default()
    };
    let mut r = OsHtex::new(&ctx, &scene, &options)?;
    eprintln!("shadel: {} on {} ({} triangles, {w}x{h}, {frames} frames, pool {} slots)", scene.name, ctx.report().name, scene.triangle_count(), r.capacity);
    let mut accum = vec![[0.0f64; 4]; (w * h) as usize];
    let mut last = None;
    let mut node_ms: Vec<(String, f64)> = Vec::new();
    let mut max_bias = 0;
    let mut sanitized = 0u64;
    let mut misses = 0u64;
    for f in 0..frames {
        let out = r.render_frame()?;
        accumulate(&mut accum, &out.image);
        if node_ms.is_empty() {
            node_ms = out.timings.nodes.iter().map(|(n, _)| (n.clone(), 0.0)).collect();
        }
        for ((_, acc), (_, ms)) in node_ms.iter_mut().zip(&out.timings.nodes) {
            *acc += ms / frames as f64;
        }
        max_bias = max_bias.max(out.stats.bias);
        sanitized += out.stats.sanitized as u64;
        misses += out.stats.gather_misses as u64;
        eprint!("\r[render] frame {}/{frames}: {:.1} ms GPU\x1b[K", f + 1, out.timings.total_ms);
        last = Some(out);
    }
    eprintln!();
    let last = last.unwrap();
    write_frames(&args.out, w, h, &last.image, &mean_of(&accum, frames))?;
    let s = last.stats;
    let (pt_bytes, pool_bytes) = r.memory();
    let total_ms: f64 = node_ms.iter().map(|(_, ms)| ms).sum();
    let front: f64 = node_ms.iter().filter(|(n, _)| n == "prez" || n.contains("allocate") || n.contains("mark")).map(|(_, ms)| ms).sum();
    let stats = serde_json::json!({
        "scene": args.scene.display().to_string(),
        "method": "os-htex",
        "device": ctx.report().name,
        "size": [w, h],
        "frames": frames,
        "bounces": bounces,
        "samples_per_texel": args.samples,
        "nodes_ms_mean": node_ms.iter().map(|(n, ms)| (n.clone(), serde_json::json!(ms))).collect::<serde_json::Map<_, _>>(),
        "frame_ms_mean": total_ms,
        "prez_allocate_remap_share": if total_ms > 0.0 { front / total_ms } else { 0.0 },
        "covered_pixels": s.covered_pixels,
        "shadels_marked": s.marked_shadels,
        "shadels_allocated": s.allocated,
        "shadels_shaded": s.shaded_shadels,
        "pool_capacity": r.capacity,
        "pool_use": s.allocated as f64 / r.capacity as f64,
        "persistent_slots": r.persistent_slots,
        "overshading": if s.covered_pixels > 0 { 64.0 * s.marked_shadels as f64 / s.covered_pixels as f64 } else { 0.0 },
        "remap_bias": s.bias,
        "remap_bias_max": max_bias,
        "overflow_rounds_last_frame": s.overflows,
        "sanitized": sanitized,
        "gather_misses": misses,
        "page_table_bytes": pt_bytes,
        "pool_bytes": pool_bytes,
        "reservoir_bytes": r.reservoir_bytes(),
        "reservoir_bytes_per_texel": shadel_engine::os_htex::RESERVOIR_BYTES,
        "restir": {
            "bounces": bounces,
            "spatial": args.spatial,
            "spatial_radius_texels": args.spatial_radius,
            "m_cap": args.m_cap,
            "bias": if args.bias_basic { "basic" } else { "none" },
            "fallback": args.fallback
        },
        "fully_resident_bytes": r.resident_bytes(),
        "graph": { "nodes": r.compiled().order.len(), "culled": r.compiled().culling.culled.len(), "barriers": r.compiled().barrier_count() },
        "wall_ms": t0.elapsed().as_secs_f64() * 1e3,
    });
    crate::write_atomic(&args.out.join("stats.json"), serde_json::to_string_pretty(&stats)?.as_bytes())?;
    if ctx.validation() {
        let msgs = ctx.canary().messages();
        if !msgs.is_empty() {
            bail!("{} validation message(s):\n{}", msgs.len(), msgs.join("\n"));
        }
    }
    eprintln!("shadel: wrote {}/{{frame.exr, frame.png, accum.exr, accum.png, stats.json}} ({total_ms:.1} ms GPU per frame)", args.out.display());
    Ok(())
}

/// `shadel graph`: compiles the os-htex graph for a scene, without a GPU.
pub fn graph(scene_path: &Path, dot: bool, size: Option<&str>) -> Result<()> {
    let scene = Scene::load(scene_path)?;
    let (w, h) = match size {
        Some(s) => crate::parse_size(s)?,
        None => (scene.settings.width, scene.settings.height),
    };
    let plan = shadel_engine::os_htex::Plan::new(&scene, &OsHtexOptions { width: w, height: h, ..Default::default() })?;
    let features: Vec<&str> = plan.features.iter().map(String::as_str).collect();
    let compiled = shadel_engine::rg::compile(&plan.graph, &features)?;
    if dot {
        print!("{}", shadel_engine::rg::export::to_dot(&compiled));
    } else {
        println!("{}", serde_json::to_string_pretty(&shadel_engine::rg::export::to_json(&compiled))?);
    }
    Ok(())
}

/// Where cached references live: $SHADEL_CACHE_DIR, else $XDG_CACHE_HOME/shadel, else
/// ~/.cache/shadel.
fn cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("SHADEL_CACHE_DIR") {
        return PathBuf::from(d);
    }
    let base = std::env::var_os("XDG_CACHE_HOME").map(PathBuf::from).or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")));
    base.unwrap_or_else(std::env::temp_dir).join("shadel")
}

/// `shadel reference`: the CPU path-traced ground truth, with a progress bar and a cache.
pub fn reference(scene_path: &Path, spp: u32, bounces: Option<u32>, size: Option<&str>, seed: u32, out: &Path, no_cache: bool) -> Result<()> {
    use shadel_engine::reference::{cache_key, render_path, PathSettings};
    let scene = Scene::load(scene_path)?;
    let (width, height) = match size {
        Some(s) => crate::parse_size(s)?,
        None => (scene.settings.width, scene.settings.height),
    };
    let settings = PathSettings { width, height, spp: spp.max(1), bounces: bounces.unwrap_or(scene.settings.bounces), seed, frame: 0 };
    let key = cache_key(&scene, &settings);
    let cached = cache_dir().join(format!("reference-{key:016x}.exr"));
    if !no_cache && cached.exists() {
        std::fs::copy(&cached, out).with_context(|| format!("cannot copy {} to {}", cached.display(), out.display()))?;
        if let Ok(img) = exr::prelude::read_first_rgba_layer_from_file(
            &cached,
            |r, _| vec![[0.0f32; 4]; r.width() * r.height()],
            move |px: &mut Vec<[f32; 4]>, p, (r, g, b, a): (f32, f32, f32, f32)| px[p.y() * width as usize + p.x()] = [r, g, b, a],
        ) {
            write_png(&out.with_extension("png"), width, height, &img.layer_data.channel_data.pixels)?;
        }
        eprintln!("shadel: {} from the cache ({})", out.display(), cached.display());
        return Ok(());
    }
    let t0 = Instant::now();
    let image = render_path(&scene, &settings, |done, rows| {
        let el = t0.elapsed().as_secs_f64();
        let eta = el / done as f64 * (rows - done) as f64;
        eprint!("\r[reference] {done}/{rows} rows ({:.0} %), {el:.0} s, about {eta:.0} s left\x1b[K", 100.0 * done as f64 / rows as f64);
    });
    eprintln!();
    write_exr(out, width, height, &image)?;
    write_png(&out.with_extension("png"), width, height, &image)?;
    if std::fs::create_dir_all(cache_dir()).is_ok() {
        let tmp = cached.with_extension("tmp.exr");
        if std::fs::copy(out, &tmp).is_ok() {
            let _ = std::fs::rename(&tmp, &cached);
        }
    }
    eprintln!(
        "shadel: wrote {} ({width}x{height}, {} spp, {} bounces) in {:.1} s",
        out.display(),
        settings.spp,
        settings.bounces,
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

/// The mean of `frames` images.
fn mean_of(accum: &[[f64; 4]], frames: u32) -> Vec<[f32; 4]> {
    accum.iter().map(|a| [(a[0] / frames as f64) as f32, (a[1] / frames as f64) as f32, (a[2] / frames as f64) as f32, 1.0]).collect()
}

/// `shadel render --method pt`: the GPU path-tracing baseline, accumulated over frames.
pub fn pt(config: &GpuConfig, args: &RenderArgs) -> Result<()> {
    let t0 = Instant::now();
    let (scene, w, h, frames) = prepare(args)?;
    let bounces = args.bounces.unwrap_or(scene.settings.bounces);
    let ctx = GpuContext::new(config)?;
    let mut tracer = shadel_engine::pt::PathTracer::new(&ctx, &scene, w, h, bounces, args.samples)?;
    eprintln!("shadel: {} on {} (pt, {w}x{h}, {frames} frames × {} paths, {bounces} bounces)", scene.name, ctx.report().name, args.samples);
    let mut accum = vec![[0.0f64; 4]; (w * h) as usize];
    let (mut gpu_ms, mut sanitized, mut last) = (0.0, 0u64, Vec::new());
    for f in 0..frames {
        let out = tracer.render_frame()?;
        accumulate(&mut accum, &out.image);
        gpu_ms += out.timings.total_ms / frames as f64;
        sanitized += out.sanitized as u64;
        eprint!("\r[render] frame {}/{frames}: {:.1} ms GPU\x1b[K", f + 1, out.timings.total_ms);
        last = out.image;
    }
    eprintln!();
    write_frames(&args.out, w, h, &last, &mean_of(&accum, frames))?;
    let stats = serde_json::json!({
        "scene": args.scene.display().to_string(),
        "method": "pt",
        "device": ctx.report().name,
        "size": [w, h],
        "frames": frames,
        "bounces": bounces,
        "paths_per_pixel_per_frame": args.samples,
        "frame_ms_mean": gpu_ms,
        "sanitized": sanitized,
        "wall_ms": t0.elapsed().as_secs_f64() * 1e3,
    });
    crate::write_atomic(&args.out.join("stats.json"), serde_json::to_string_pretty(&stats)?.as_bytes())?;
    if ctx.validation() && !ctx.canary().messages().is_empty() {
        bail!("validation messages:\n{}", ctx.canary().messages().join("\n"));
    }
    eprintln!("shadel: wrote {}/{{frame.exr, frame.png, accum.exr, accum.png, stats.json}} ({gpu_ms:.1} ms GPU per frame)", args.out.display());
    Ok(())
}
