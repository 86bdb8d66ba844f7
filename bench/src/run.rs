//! Running a suite: per scene the references (CPU path tracer, cached) and the method-independent
//! masks, then per seed every method for the scene's frames (interleaved frame by frame, so
//! that the machine's drift falls on every method alike), recording cost (GPU time from
//! timestamps with the warm-up frame left out, rays counted on the GPU, memory) and error per
//! frame and region.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use shadel_engine::gpu::GpuContext;
use shadel_engine::os_uv::{htex_layout_for, UvLayout, UvLayoutOptions};
use shadel_engine::reference::{cache_key, render_path, CpuScene, PathSettings};
use shadel_engine::render::Renderer;
use shadel_engine::scene::Scene;

use crate::image_io::{read_exr, write_exr};
use crate::masks;
use crate::metrics::{
    flicker_in, flip_map, mean_in, mean_ratio_in, rel_mse_in, worst_share, Region,
};
use crate::suite::Suite;

/// The error metrics recorded per frame and region.
/// `worst1_accum`: the share of the accumulated image's squared error in its worst 1 % of pixels
/// (static scenes; [`crate::metrics::worst_share`]).
pub const METRICS: [&str; 5] = ["relmse", "flip", "relmse_accum", "flip_accum", "worst1_accum"];

/// One frame of one run.
#[derive(Clone, Debug, Default)]
pub struct FrameRecord {
    /// GPU milliseconds (the warm-up frame: the steady mean, its own time is `warmup_ms`).
    pub ms: f64,
    /// GPU milliseconds of the front (the nodes in [`shadel_engine::method::DRAW_PHASE`] and
    /// [`shadel_engine::method::FRONT_PHASE`]: the draw, prez, allocate and remap) and of the
    /// draw alone.
    pub front_ms: f64,
    pub draw_ms: f64,
    pub rays: u64,
    /// (region, metric) → value; a region with no pixel has no value.
    pub errors: BTreeMap<(&'static str, &'static str), f64>,
}

/// One run of a suite by its indices: the scene, the method and the seed, each in the suite's
/// order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct RunKey {
    pub scene: usize,
    pub method: usize,
    pub seed: usize,
}

/// One method and seed on one scene.
#[derive(Clone, Debug)]
pub struct Run {
    pub label: String,
    pub seed: u32,
    pub frames: Vec<FrameRecord>,
    pub warmup_ms: f64,
    pub memory_bytes: u64,
    /// Shaded texels per covered pixel (object-space methods).
    pub overshading: Option<f64>,
    /// Allocated over capacity of the pool, mean over the frames at its final size (object-space
    /// methods; the default pool follows the request, so these are the steady frames).
    pub pool_use: Option<f64>,
    /// The final image: accumulated (static scenes) or the last frame (dynamic ones).
    pub image: Vec<[f32; 4]>,
}

impl Run {
    /// Cumulative GPU ms and rays after each frame.
    pub fn cumulative(&self) -> Vec<(f64, f64)> {
        let (mut t, mut r) = (0.0, 0.0);
        self.frames
            .iter()
            .map(|f| {
                t += f.ms;
                r += f.rays as f64;
                (t, r)
            })
            .collect()
    }

    /// The front's and the draw's shares of the frame time over the steady frames (the first
    /// left out, unless it is the only one): (Σ front ms / Σ ms, Σ draw ms / Σ ms).
    pub fn front_share(&self) -> (f64, f64) {
        let steady = &self.frames[(self.frames.len() > 1) as usize..];
        let ms: f64 = steady.iter().map(|f| f.ms).sum::<f64>().max(1e-9);
        (
            steady.iter().map(|f| f.front_ms).sum::<f64>() / ms,
            steady.iter().map(|f| f.draw_ms).sum::<f64>() / ms,
        )
    }

    /// The mean of `f` over the run's frames.
    pub fn frame_mean(&self, f: impl Fn(&FrameRecord) -> f64) -> f64 {
        self.frames.iter().map(f).sum::<f64>() / self.frames.len() as f64
    }

    /// The mean of `metric` in `region` over frames 1… (the first shades every shadel), where
    /// the region had pixels; None where it never had.
    pub fn steady_mean(&self, region: Region, metric: &str) -> Option<f64> {
        let v: Vec<f64> = self.series(region, metric).into_iter().skip(1).flatten().collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    }

    /// `metric` in `region` per frame (None where the region was empty).
    pub fn series(&self, region: Region, metric: &str) -> Vec<Option<f64>> {
        self.frames
            .iter()
            .map(|f| {
                f.errors
                    .iter()
                    .find(|((r, m), _)| *r == region.name() && *m == metric)
                    .map(|(_, v)| *v)
            })
            .collect()
    }
}

/// Everything measured on one scene.
#[derive(Clone, Debug)]
pub struct SceneResult {
    pub name: String,
    pub path: PathBuf,
    pub size: (u32, u32),
    pub frames: u32,
    /// Anything moves (camera path or animation): errors are per frame, not accumulated.
    pub dynamic: bool,
    pub runs: Vec<Run>,
    /// The last frame's reference and masks.
    pub reference: Vec<[f32; 4]>,
    pub disoccluded: Vec<bool>,
    pub seams: Vec<bool>,
    /// Mean over frames of the share of covered pixels in each mask.
    pub disoccluded_share: f64,
    pub seam_share: f64,
    /// The scene's triangles (every instance's) and instances.
    pub triangles: u64,
    pub instances: usize,
    /// The growth series it belongs to (`series` in the suite).
    pub series: Option<crate::suite::Series>,
    /// Frames at which an instance jumps (`Animation::jumps_at`: a light switched off, on or
    /// moved at once): where the report's lag counts from.
    pub events: Vec<u32>,
}

/// Where cached references live: $SHADEL_CACHE_DIR, else $XDG_CACHE_HOME/shadel, else
/// ~/.cache/shadel (the same cache `shadel reference` uses).
pub fn cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("SHADEL_CACHE_DIR") {
        return PathBuf::from(d);
    }
    let base = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")));
    base.unwrap_or_else(std::env::temp_dir).join("shadel")
}

/// The CPU reference for `settings`, and the cache entry it came from (None: rendered now, with
/// `progress(rows_done, rows)`, and stored in the cache). With `use_cache` false it is always
/// rendered. An entry is used only when it decodes to an image of the right size with finite
/// pixels; a truncated or foreign one is reported and rendered again.
pub fn reference(
    scene: &Scene,
    settings: &PathSettings,
    use_cache: bool,
    progress: &(dyn Fn(u32, u32) + Sync),
) -> Result<(Vec<[f32; 4]>, Option<PathBuf>)> {
    let cached = cache_dir().join(format!("reference-{:016x}.exr", cache_key(scene, settings)));
    if use_cache && cached.exists() {
        let (width, height) = (settings.width, settings.height);
        match read_exr(&cached).and_then(|(w, h, px)| {
            if (w, h) != (width, height) || px.iter().any(|p| p.iter().any(|c| !c.is_finite())) {
                anyhow::bail!("{w}×{h}, expected {width}×{height} with finite pixels");
            }
            Ok(px)
        }) {
            Ok(image) => return Ok((image, Some(cached))),
            Err(e) => {
                log::warn!("{}: damaged cache entry ({e:#}); rendering again", cached.display())
            }
        }
    }
    let image = render_path(scene, settings, progress);
    if std::fs::create_dir_all(cache_dir()).is_ok() {
        // Best effort: a cache that cannot be written only costs the next run its time.
        let _ = write_exr(&cached, settings.width, settings.height, &image);
    }
    Ok((image, None))
}

/// Progress of a suite: (step done, steps, what).
pub type Progress<'a> = &'a mut dyn FnMut(u64, u64, &str);

/// Runs every scene, method and seed of `suite` on `ctx`.
pub fn run_suite(ctx: &GpuContext, suite: &Suite, progress: Progress) -> Result<Vec<SceneResult>> {
    run_selected(ctx, suite, &|_| true, progress)
}

/// Runs the runs of `suite` that `keep` selects (those of one shard, for `shadel bench --shard`).
/// A scene with none is left out; a static scene's equal-time probe still runs every method,
/// since each method's frame count depends on the slowest.
pub fn run_selected(
    ctx: &GpuContext,
    suite: &Suite,
    keep: &dyn Fn(RunKey) -> bool,
    progress: Progress,
) -> Result<Vec<SceneResult>> {
    let kept = |scene: usize| {
        (0..suite.methods.len())
            .flat_map(|method| {
                (0..suite.seeds.len()).map(move |seed| RunKey { scene, method, seed })
            })
            .filter(|&k| keep(k))
            .count() as u64
    };
    let total: u64 = suite
        .scenes
        .iter()
        .enumerate()
        .filter(|&(i, _)| kept(i) > 0)
        .map(|(i, s)| (s.frames.unwrap_or(suite.frames) as u64) * (1 + kept(i)))
        .sum();
    let mut done = 0u64;
    let mut results = Vec::new();
    for (scene_index, entry) in suite.scenes.iter().enumerate() {
        if kept(scene_index) == 0 {
            continue;
        }
        let scene = Scene::load_with(&entry.path, &suite.load)
            .with_context(|| format!("suite {}", suite.path.display()))?;
        let name = entry.name();
        let frames = entry.frames.unwrap_or(suite.frames);
        let size = entry.size.map_or(suite.size, |s| (s[0], s[1]));
        let dynamic = scene.is_dynamic();
        let bounces = suite.bounces.unwrap_or(scene.settings.bounces);
        // The seam mask is os-uv's, whatever other methods run: its layout at the suite's
        // settings. A suite without os-uv has no seams region (building an atlas of a
        // million-triangle mesh takes minutes).
        let vt = shadel_engine::object_space::OsHtexOptions::default();
        let htex = htex_layout_for(&scene, &vt).map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
        let uv = if suite.methods.iter().any(|m| m.method == shadel_engine::options::Method::OsUv) {
            Some(
                UvLayout::build(&scene, &htex, &UvLayoutOptions::default(), |_, _| {})
                    .with_context(|| format!("{name}: the UV layout of the seam mask"))?,
            )
        } else {
            None
        };
        // References and masks per frame (one reference for a static scene).
        let mut refs: Vec<Vec<[f32; 4]>> = Vec::new();
        let mut disocc: Vec<Vec<bool>> = Vec::new();
        let mut seams: Vec<Vec<bool>> = Vec::new();
        let mut previous: Option<CpuScene> = None;
        let (mut d_share, mut s_share) = (0.0, 0.0);
        for f in 0..if dynamic { frames } else { 1 } {
            progress(done, total, &format!("{name}: reference and masks, frame {f}"));
            if f == 0 || dynamic {
                let settings = PathSettings {
                    width: size.0,
                    height: size.1,
                    spp: suite.reference_spp,
                    bounces,
                    seed: 1,
                    frame: f,
                };
                refs.push(reference(&scene, &settings, true, &|_, _| {})?.0);
            }
            let cpu = CpuScene::at_frame(&scene, f);
            let hits = masks::primary_hits(&scene, f, size, &cpu);
            let covered = hits.iter().filter(|h| h.is_hit()).count().max(1) as f64;
            // Frame 0 has no previous frame (`disocclusion` does not trace then).
            let d = if dynamic {
                masks::disocclusion(&scene, f, size, &hits, previous.as_ref().unwrap_or(&cpu))
            } else {
                vec![false; hits.len()]
            };
            let s = match &uv {
                Some(uv) => masks::seams(&scene, uv, f, size, &hits, &vt),
                None => vec![false; hits.len()],
            };
            let n = if dynamic { frames as f64 } else { 1.0 };
            d_share += d.iter().filter(|&&x| x).count() as f64 / covered / n;
            s_share += s.iter().filter(|&&x| x).count() as f64 / covered / n;
            disocc.push(d);
            seams.push(s);
            previous = Some(cpu);
            done += 1;
        }
        // Equal time needs every method to run as long: on a static scene each method runs as
        // many frames as take it the time (and the rays) the most expensive one spends in
        // `frames` frames, measured by a short probe (at least `frames`, at most 64× as many).
        let mut frame_counts = vec![frames; suite.methods.len()];
        if !dynamic && !suite.same_frames {
            // Interleaved like the runs: 4 frames each, the first left out.
            progress(done, total, &format!("{name}: probing"));
            let mut probers = Vec::new();
            for m in &suite.methods {
                let options = m.options(&scene, size, 4, Some(bounces), suite.seeds[0])?;
                probers.push(
                    Renderer::new(ctx, &scene, &options)
                        .with_context(|| format!("{name}: {}", m.label()))?,
                );
            }
            let mut probes = vec![(0.0f64, 0.0f64); probers.len()];
            for f in 0..4 {
                for k in 0..probers.len() {
                    let i = turn(k, f, probers.len());
                    let o = probers[i].render_frame()?;
                    if f > 0 {
                        probes[i].0 += o.timings.total_ms / 3.0;
                        probes[i].1 += o.stats.rays as f64 / 3.0;
                    }
                }
            }
            drop(probers);
            let (max_ms, max_rays) =
                probes.iter().fold((0.0f64, 0.0f64), |(t, r), p| (t.max(p.0), r.max(p.1)));
            for (k, p) in probes.iter().enumerate() {
                let need = (frames as f64 * max_ms / p.0.max(1e-6))
                    .max(frames as f64 * max_rays / p.1.max(1.0));
                frame_counts[k] = (need.ceil() as u32).clamp(frames, 64 * frames);
            }
        }
        // Per seed, every method's renderer at once, their frames interleaved (the order turning
        // each frame): the machine's speed drifts within a run (±20 % over minutes on a shared
        // CPU), and interleaving spreads the drift over every method alike.
        let mut runs_by_method: Vec<Vec<Run>> = vec![Vec::new(); suite.methods.len()];
        for (seed_index, &seed) in suite.seeds.iter().enumerate() {
            let mut live = Vec::with_capacity(suite.methods.len());
            for (method, (m, &frames)) in suite.methods.iter().zip(&frame_counts).enumerate() {
                if !keep(RunKey { scene: scene_index, method, seed: seed_index }) {
                    continue;
                }
                let mut options = m.options(&scene, size, frames, Some(bounces), seed)?;
                // The layouts made for the masks are the ones these methods would build (same
                // settings): build them once per scene, not once per seed.
                if m.options.gutter.is_none() {
                    options.os_uv.layout = uv.clone();
                }
                options.os_htex.layout = Some(htex.clone());
                let renderer = Renderer::new(ctx, &scene, &options)
                    .with_context(|| format!("{name}: {}", m.label()))?;
                live.push(Live {
                    method,
                    renderer,
                    frames,
                    records: Vec::with_capacity(frames as usize),
                    accum: vec![[0.0f32; 4]; (size.0 * size.1) as usize],
                    warmup_ms: 0.0,
                    last_image: Vec::new(),
                    overshading: None,
                    pool_use: Vec::new(),
                });
            }
            let most = live.iter().map(|l| l.frames).max().unwrap_or(0);
            for f in 0..most {
                progress(done, total, &format!("{name}: seed {seed}, frame {}/{most}", f + 1));
                let n = live.len();
                for k in 0..n {
                    let l = &mut live[turn(k, f as usize, n)];
                    if f >= l.frames {
                        continue;
                    }
                    let out = l.renderer.render_frame()?;
                    let i = if dynamic { f as usize } else { 0 };
                    let before = if dynamic { (f as usize).saturating_sub(1) } else { 0 };
                    l.record(
                        f,
                        out,
                        Truth {
                            reference: &refs[i],
                            reference_before: &refs[before],
                            disoccluded: &disocc[i],
                            seams: &seams[i],
                        },
                        size,
                        suite.exposure,
                        dynamic,
                    );
                    done += 1;
                }
            }
            for mut l in live {
                let (k, m) = (l.method, &suite.methods[l.method]);
                // The first frame's time (it shades every shadel; without the renderer's warm-up
                // it also compiles) is not the method's steady cost: it counts as a steady frame.
                let steady: Vec<f64> = l.records.iter().skip(1).map(|r| r.ms).collect();
                l.records[0].ms = steady.iter().sum::<f64>() / steady.len().max(1) as f64;
                let memory = l.renderer.memory();
                let memory_bytes = memory.graph.iter().map(|(_, b)| b).sum::<u64>()
                    + memory.scene.acceleration
                    + memory.scene.geometry
                    + memory.scene.textures
                    + memory.scene.htex
                    + memory.scene.uv;
                ctx.canary()
                    .check()
                    .with_context(|| format!("{name}: {} seed {seed}", m.label()))?;
                let image = if dynamic { l.last_image } else { l.accum };
                runs_by_method[k].push(Run {
                    label: m.label(),
                    seed,
                    frames: l.records,
                    warmup_ms: l.warmup_ms,
                    memory_bytes,
                    overshading: l.overshading,
                    pool_use: {
                        // The frames at the final size (the default pool follows the request).
                        let last = l.pool_use.last().map(|u| u.0);
                        let at_last: Vec<f64> = l
                            .pool_use
                            .iter()
                            .rev()
                            .take_while(|u| Some(u.0) == last)
                            .map(|u| u.1)
                            .collect();
                        (!at_last.is_empty())
                            .then(|| at_last.iter().sum::<f64>() / at_last.len() as f64)
                    },
                    image,
                });
            }
        }
        let runs: Vec<Run> = runs_by_method.into_iter().flatten().collect();
        results.push(SceneResult {
            name,
            path: entry.path.clone(),
            size,
            frames,
            dynamic,
            runs,
            reference: refs.pop().unwrap_or_default(),
            disoccluded: disocc.pop().unwrap_or_default(),
            seams: seams.pop().unwrap_or_default(),
            disoccluded_share: d_share,
            seam_share: s_share,
            triangles: scene.triangle_count() as u64,
            instances: scene.instances.len(),
            series: entry.series,
            events: (1..frames)
                .filter(|&f| scene.animation.iter().any(|a| a.jumps_at(f)))
                .collect(),
        });
    }
    progress(total, total, "done");
    Ok(results)
}

/// What a frame is scored against: its reference, the last frame's (flicker compares the
/// changes) and its masks.
struct Truth<'a> {
    reference: &'a [[f32; 4]],
    reference_before: &'a [[f32; 4]],
    disoccluded: &'a [bool],
    seams: &'a [bool],
}

/// One method's renderer and what its frames recorded so far, while a seed's methods run
/// interleaved.
struct Live {
    /// Its index in the suite's methods.
    method: usize,
    renderer: Renderer,
    frames: u32,
    records: Vec<FrameRecord>,
    accum: Vec<[f32; 4]>,
    warmup_ms: f64,
    last_image: Vec<[f32; 4]>,
    overshading: Option<f64>,
    /// Per frame: the capacity it ran with, and allocated over that capacity.
    pool_use: Vec<(u32, f64)>,
}

impl Live {
    /// Records frame `f`'s cost and its error per region against `truth`.
    fn record(
        &mut self,
        f: u32,
        out: shadel_engine::render::FrameOutput,
        truth: Truth<'_>,
        size: (u32, u32),
        exposure: f32,
        dynamic: bool,
    ) {
        for (a, p) in self.accum.iter_mut().zip(&out.image) {
            for c in 0..4 {
                a[c] += (p[c] - a[c]) / (f + 1) as f32;
            }
        }
        use shadel_engine::method::{DRAW_PHASE, FRONT_PHASE};
        let draw_ms = out.timings.phase_ms(DRAW_PHASE);
        let front_ms = draw_ms + out.timings.phase_ms(FRONT_PHASE);
        let mut rec = FrameRecord {
            ms: out.timings.total_ms,
            front_ms,
            draw_ms,
            rays: out.stats.rays as u64,
            ..Default::default()
        };
        if f == 0 {
            self.warmup_ms = out.timings.total_ms;
        }
        let Truth { reference, reference_before, disoccluded: d, seams: s } = truth;
        let flip = flip_map(&out.image, reference, size, exposure);
        let flip_acc = (!dynamic).then(|| flip_map(&self.accum, reference, size, exposure));
        for region in Region::ALL {
            let keep = |i: usize| region.contains(i, d, s);
            let mut put = |metric: &'static str, v: Option<f64>| {
                if let Some(v) = v {
                    rec.errors.insert((region.name(), metric), v);
                }
            };
            put("relmse", rel_mse_in(&out.image, reference, keep));
            put("flip", mean_in(&flip, keep));
            put("mean_ratio", mean_ratio_in(&out.image, reference, keep));
            if f > 0 {
                put(
                    "flicker",
                    flicker_in(&out.image, &self.last_image, reference, reference_before, keep),
                );
            }
            if let Some(fa) = &flip_acc {
                put("relmse_accum", rel_mse_in(&self.accum, reference, keep));
                put("flip_accum", mean_in(fa, keep));
                put("worst1_accum", worst_share(&self.accum, reference, keep, 0.01));
            }
        }
        self.overshading = out.stats.over_shading().or(self.overshading);
        // The capacity the frame ran with (a resize waits for the next frame's prepare).
        let capacity = self.renderer.pool_capacity();
        if capacity > 0 {
            self.pool_use.push((capacity, out.stats.allocated as f64 / capacity as f64));
        }
        self.last_image = out.image;
        self.records.push(rec);
    }
}

/// Which of `n` interleaved renderers runs `k`-th in frame `f`: the order turns by one each
/// frame, so that no method always runs first (after the harness's own work on the CPU) or last.
fn turn(k: usize, f: usize, n: usize) -> usize {
    (k + f) % n
}

/// The reference of `scene`, as the report saves it.
pub fn reference_path(dir: &Path, scene: &str) -> PathBuf {
    dir.join(format!("{scene}_reference.exr"))
}

/// The first seed's final image of `label`, as the report saves it.
pub fn image_path(dir: &Path, scene: &str, label: &str) -> PathBuf {
    dir.join(format!("{scene}_{label}.exr"))
}

#[cfg(test)]
mod tests {
    /// Over n frames every renderer runs in every position once, and every frame runs each once.
    #[test]
    fn the_order_turns_through_every_position() {
        let n = 4;
        for k in 0..n {
            let mut who: Vec<usize> = (0..n).map(|f| super::turn(k, f, n)).collect();
            who.sort();
            assert_eq!(who, (0..n).collect::<Vec<_>>(), "position {k}");
        }
        for f in 0..n {
            let mut who: Vec<usize> = (0..n).map(|k| super::turn(k, f, n)).collect();
            who.sort();
            assert_eq!(who, (0..n).collect::<Vec<_>>(), "frame {f}");
        }
    }
}
