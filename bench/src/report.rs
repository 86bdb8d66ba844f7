//! What a suite run leaves in its output folder: `results.csv` (tidy: one row per scene,
//! method, seed, frame, region, metric), `report.md` (equal-time and equal-rays tables, time and
//! rays to reach error thresholds, per-region errors, memory, over-shading, rays per pixel, and
//! each method's frame and front times against the first method's frame by frame),
//! `summary.json` (per scene and method: cost, memory and final error, for scripts),
//! SVG plots, image strips of the worst disoccluded and seam regions, and the final images and
//! references as EXR.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use plotters::prelude::*;

use crate::image_io::{write_exr, write_png_rgb8};
use crate::metrics::{tonemap, Region};
use crate::run::{image_path, reference_path, FrameRecord, Run, SceneResult, METRICS};
use crate::suite::{Series, Suite};

/// The CSV's header.
pub const CSV_HEADER: &str = "scene,method,seed,frame,region,metric,value";

/// `results.csv`: errors per (region, metric) and cost (`ms`, `front_ms`, `draw_ms`, `rays`,
/// `cum_ms`, `cum_rays`, region `all`) per frame.
pub fn csv(results: &[SceneResult]) -> String {
    let mut s = String::from(CSV_HEADER);
    s.push('\n');
    for r in results {
        for run in &r.runs {
            for (f, (rec, (cum_ms, cum_rays))) in
                run.frames.iter().zip(run.cumulative()).enumerate()
            {
                let mut row = |region: &str, metric: &str, v: f64| {
                    let _ = writeln!(
                        s,
                        "{},{},{},{f},{region},{metric},{v:e}",
                        r.name, run.label, run.seed
                    );
                };
                row("all", "ms", rec.ms);
                row("all", "front_ms", rec.front_ms);
                row("all", "draw_ms", rec.draw_ms);
                row("all", "rays", rec.rays as f64);
                row("all", "cum_ms", cum_ms);
                row("all", "cum_rays", cum_rays);
                for region in Region::ALL {
                    for metric in METRICS {
                        if let Some(v) = rec.errors.get(&(region.name(), metric)) {
                            row(region.name(), metric, *v);
                        }
                    }
                }
            }
        }
    }
    s
}

/// Log-log interpolation of a decreasing error curve (cost, error) at `budget`; None before the
/// first point or after the last.
pub fn error_at(curve: &[(f64, f64)], budget: f64) -> Option<f64> {
    let k = curve.iter().position(|&(c, _)| c >= budget)?;
    if k == 0 {
        return (curve[0].0 == budget).then_some(curve[0].1);
    }
    let ((c0, e0), (c1, e1)) = (curve[k - 1], curve[k]);
    let t = (budget.ln() - c0.ln()) / (c1.ln() - c0.ln()).max(1e-30);
    Some((e0.max(1e-30).ln() + t * (e1.max(1e-30).ln() - e0.max(1e-30).ln())).exp())
}

/// The cost at which the curve first reaches `threshold` (log-log interpolation), None if never.
pub fn cost_to_reach(curve: &[(f64, f64)], threshold: f64) -> Option<f64> {
    let k = curve.iter().position(|&(_, e)| e <= threshold)?;
    if k == 0 {
        return Some(curve[0].0);
    }
    let ((c0, e0), (c1, e1)) = (curve[k - 1], curve[k]);
    let t = (threshold.ln() - e0.ln()) / (e1.ln() - e0.ln()).min(-1e-30);
    Some((c0.ln() + t * (c1.ln() - c0.ln())).exp())
}

/// Mean and min–max over seeds, or "—" when any seed has none.
/// Lag after the jumps at `events`: per event, the frames until a method's image is within
/// 10 % of the new reference in brightness (`ratios[f]`: frame f's mean luminance over the
/// reference's), for two frames running; the mean over the events. Noise does not count (an
/// unbiased noisy frame has the reference's mean), light left over from before the change does.
/// None without an event.
///
/// ```
/// use shadel_bench::report::lag;
/// // The light went off at frame 4: the image is 3×, 1.5× and 1.2× too bright, then right.
/// let r = [1.0, 1.0, 1.0, 1.0, 3.0, 1.5, 1.2, 1.05, 0.98, 1.0, 1.02, 1.0];
/// assert_eq!(lag(&r, &[4]), Some(3.0));
/// assert_eq!(lag(&r, &[]), None);
/// ```
pub fn lag(ratios: &[f64], events: &[u32]) -> Option<f64> {
    let mut lags = Vec::new();
    for (k, &start) in events.iter().enumerate() {
        let start = start as usize;
        let end = events.get(k + 1).map_or(ratios.len(), |&e| e as usize).min(ratios.len());
        if end <= start {
            continue;
        }
        let within = |f: usize| (ratios[f] - 1.0).abs() <= 0.1;
        let frames = (start..end)
            .find(|&f| within(f) && (f + 1 >= end || within(f + 1)))
            .map_or(end - start, |f| f - start);
        lags.push(frames as f64);
    }
    (!lags.is_empty()).then(|| lags.iter().sum::<f64>() / lags.len() as f64)
}

fn summary(values: &[Option<f64>], fmt: impl Fn(f64) -> String) -> String {
    if values.is_empty() || values.iter().any(Option::is_none) {
        return "—".into();
    }
    let v: Vec<f64> = values.iter().flatten().copied().collect();
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let (lo, hi) = v.iter().fold((f64::MAX, f64::MIN), |(l, h), &x| (l.min(x), h.max(x)));
    if v.len() == 1 {
        fmt(mean)
    } else {
        format!("{} ({}–{})", fmt(mean), fmt(lo), fmt(hi))
    }
}

/// Three significant digits.
fn sig(v: f64) -> String {
    let d = (2 - v.abs().max(1e-30).log10().floor() as i32).max(0) as usize;
    format!("{v:.d$}")
}

fn e(v: f64) -> String {
    format!("{v:.4}")
}

fn labels(r: &SceneResult) -> Vec<String> {
    let mut l: Vec<String> = Vec::new();
    for run in &r.runs {
        if !l.contains(&run.label) {
            l.push(run.label.clone());
        }
    }
    l
}

fn runs_of<'a>(r: &'a SceneResult, label: &str) -> Vec<&'a Run> {
    r.runs.iter().filter(|x| x.label == label).collect()
}

/// The accumulated error curve of a run against cumulative time (`rays` false) or rays.
fn curve(run: &Run, rays: bool) -> Vec<(f64, f64)> {
    run.cumulative()
        .iter()
        .zip(run.series(Region::All, "relmse_accum"))
        .filter_map(|(&(t, r), e)| e.map(|e| (if rays { r } else { t }, e)))
        .collect()
}

/// Frames of `other` set against the frames of `base` rendered beside them: the same seed and
/// frame index (a seed's methods run in one process with their frames interleaved, so the pair
/// saw the same machine speed), the first frame left out. Returns the pairs and the medians of
/// other / base for the frame's time and the front's (None where either has no front).
///
/// ```
/// use shadel_bench::report::paired_ratios;
/// use shadel_bench::run::{FrameRecord, Run};
/// let run = |label: &str, ms: &[f64]| Run {
///     label: label.into(), seed: 1, warmup_ms: 0.0, memory_bytes: 0, overshading: None,
///     pool_use: None, image: Vec::new(),
///     frames: ms.iter().map(|&ms| FrameRecord { ms, front_ms: ms / 10.0, ..Default::default() }).collect(),
/// };
/// // The machine slowed down 3× at frame 2: both methods saw it, the ratio did not.
/// let (a, b) = (run("a", &[9.0, 10.0, 30.0, 10.0]), run("b", &[1.0, 8.0, 24.0, 8.0, 8.0]));
/// let (pairs, ms, front) = paired_ratios(&[&a], &[&b]);
/// assert_eq!(pairs, 3);
/// assert!((ms.unwrap() - 0.8).abs() < 1e-12 && (front.unwrap() - 0.8).abs() < 1e-12);
/// ```
pub fn paired_ratios(base: &[&Run], other: &[&Run]) -> (usize, Option<f64>, Option<f64>) {
    let (mut ms, mut front) = (Vec::new(), Vec::new());
    for o in other {
        let Some(b) = base.iter().find(|b| b.seed == o.seed) else { continue };
        for (fb, fo) in b.frames.iter().zip(&o.frames).skip(1) {
            if fb.ms > 0.0 {
                ms.push(fo.ms / fb.ms);
            }
            // (pt has no front.)
            if fb.front_ms > 0.0 && fo.front_ms > 0.0 {
                front.push(fo.front_ms / fb.front_ms);
            }
        }
    }
    (ms.len(), shadel_engine::report::median(&ms), shadel_engine::report::median(&front))
}

/// `report.md`.
pub fn markdown(suite: &Suite, results: &[SceneResult], device: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# shadel benchmark: `{}`\n", suite.path.display());
    let _ = writeln!(s, "Device: {device} (lavapipe = CPU: its times are CPU times; rays are what carries over to a GPU).");
    let _ = writeln!(
        s,
        "Seeds {:?} (each value: mean over seeds, min–max in parentheses); references: CPU path tracer at {} spp per frame (static scenes: one); FLIP on images × {} exposure, sRGB 8-bit. Times are GPU time per frame, from its first node's start to its last node's end (the waits at barriers between nodes included), timed by phase (a timestamp where the draw, the front and shading start: on lavapipe timing every node would add up to a sixth to an os-htex frame), with the first frame (pipelines compiled before it, but no history to carry: `warm-up ms`, and `warm-up / steady` against the same run's steady mean) counted at the steady mean. relMSE as ARCHITECTURE §9. Regions: all covered and uncovered pixels; disoccluded (the surface under the pixel was not visible in the previous frame); seams (the pixel's footprint touches a chart boundary of os-uv's UV atlas); rest.\n",
        suite.seeds, suite.reference_spp, suite.exposure
    );
    for r in results {
        let ls = labels(r);
        let _ = writeln!(
            s,
            "## {} ({}×{}, {} frames, {})\n",
            r.name,
            r.size.0,
            r.size.1,
            r.frames,
            if r.dynamic {
                "dynamic: errors per frame"
            } else {
                "static: errors of the accumulated image"
            }
        );
        let _ = writeln!(
            s,
            "Disoccluded pixels: {:.1} % of covered per frame; seam pixels: {:.1} %.\n",
            100.0 * r.disoccluded_share,
            100.0 * r.seam_share
        );
        // Cost and memory.
        // The front: the draw, prez, allocate and remap (the draw alone in parentheses, which
        // ss-restir runs too), as a share of the steady frames' time.
        let _ = writeln!(s, "| method | frames | ms / frame | front % (draw %) | rays / frame | rays / pixel | memory MiB | pool use % | over-shading | warm-up ms | warm-up / steady |");
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
        let px = (r.size.0 * r.size.1) as f64;
        for l in &ls {
            let rs = runs_of(r, l);
            let per = |f: &dyn Fn(&Run) -> f64| rs.iter().map(|x| Some(f(x))).collect::<Vec<_>>();
            let ms = per(&|x| x.frame_mean(|f| f.ms));
            let rays = per(&|x| x.frame_mean(|f| f.rays as f64));
            // The first frame against the same run's steady mean: what the frame after a reset costs
            // (no history to carry: with a shade interval N it shades about N× what a steady frame
            // does; its pipelines are compiled before it).
            let warmup_ratio: Vec<Option<f64>> = rs
                .iter()
                .zip(&ms)
                .map(|(x, m)| m.filter(|&m| m > 0.0).map(|m| x.warmup_ms / m))
                .collect();
            // Means over the seeds (the range would crowd the column).
            let (front, draw) =
                rs.iter().map(|x| x.front_share()).fold((0.0, 0.0), |(f, d), (a, b)| {
                    (f + a / rs.len() as f64, d + b / rs.len() as f64)
                });
            let front = if front == 0.0 {
                "—".to_string()
            } else {
                format!("{:.1} ({:.1})", 100.0 * front, 100.0 * draw)
            };
            let _ = writeln!(
                s,
                "| {l} | {} | {} | {front} | {} | {} | {:.1} | {} | {} | {} | {} |",
                rs[0].frames.len(),
                summary(&ms, |v| format!("{v:.1}")),
                summary(&rays, |v| format!("{v:.0}")),
                summary(&rays.iter().map(|v| v.map(|v| v / px)).collect::<Vec<_>>(), |v| format!(
                    "{v:.1}"
                )),
                rs[0].memory_bytes as f64 / (1 << 20) as f64,
                rs[0].pool_use.map_or("—".into(), |u| format!("{:.0}", 100.0 * u)),
                rs[0].overshading.map_or("—".into(), |o| format!("{o:.2}")),
                summary(&per(&|x| x.warmup_ms), |v| format!("{v:.0}")),
                summary(&warmup_ratio, |v| format!("{v:.2}"))
            );
        }
        let _ = writeln!(s);
        // The ratios above compare means of separate runs; a whole process can run up to 2×
        // faster or slower than another on a shared host, but the frames of one seed's methods
        // are interleaved in one process, so frame by frame they saw the same speed.
        if ls.len() > 1 {
            let base = runs_of(r, &ls[0]);
            let _ = writeln!(s, "Against `{}` frame by frame (medians over the pairs of frames rendered beside each other, first frames left out):\n", ls[0]);
            let _ = writeln!(s, "| method | frame pairs | ms / frame ratio | front ms ratio |");
            let _ = writeln!(s, "|---|---|---|---|");
            for l in &ls[1..] {
                let (pairs, ms, front) = paired_ratios(&base, &runs_of(r, l));
                let ratio = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.3}"));
                let _ = writeln!(s, "| {l} | {pairs} | {} | {} |", ratio(ms), ratio(front));
            }
            let _ = writeln!(s);
        }
        // Errors per region.
        let metric = if r.dynamic { "relmse" } else { "relmse_accum" };
        let what = if r.dynamic {
            "mean per-frame relMSE (frames 1…)"
        } else {
            "relMSE of the accumulated image after the last frame"
        };
        let _ = writeln!(s, "{what}, per region:\n");
        // Static scenes: where the error sits (a blurred shadow boundary puts most of it in
        // a few pixels; noise spreads it).
        if r.dynamic {
            let _ = writeln!(s, "| method | all | disoccluded | seams | rest | FLIP all |");
            let _ = writeln!(s, "|---|---|---|---|---|---|");
        } else {
            let _ = writeln!(
                s,
                "| method | all | disoccluded | seams | rest | FLIP all | worst 1 % share |"
            );
            let _ = writeln!(s, "|---|---|---|---|---|---|---|");
        }
        for l in &ls {
            let rs = runs_of(r, l);
            let value = |region: Region, m: &str| -> Vec<Option<f64>> {
                rs.iter()
                    .map(|x| {
                        if r.dynamic {
                            x.steady_mean(region, m)
                        } else {
                            x.series(region, m).last().copied().flatten()
                        }
                    })
                    .collect()
            };
            let flip = if r.dynamic { "flip" } else { "flip_accum" };
            let worst = if r.dynamic {
                String::new()
            } else {
                format!(" {} |", summary(&value(Region::All, "worst1_accum"), e))
            };
            let _ = writeln!(
                s,
                "| {l} | {} | {} | {} | {} | {} |{worst}",
                summary(&value(Region::All, metric), e),
                summary(&value(Region::Disoccluded, metric), e),
                summary(&value(Region::Seams, metric), e),
                summary(&value(Region::Rest, metric), e),
                summary(&value(Region::All, flip), e)
            );
        }
        let _ = writeln!(s);
        // What a viewer sees: each frame as displayed (a still scene's table above scores the
        // accumulated image, which no engine displays), and how much it flickers.
        let _ = writeln!(s, "Displayed frames (frames 1…, means; flicker: the frame-to-frame change less the reference's, squared and relative; lag: frames after an instance jumps until the image's mean is within 10 % of the new reference's):\n");
        let _ =
            writeln!(s, "| method | relMSE per frame | FLIP per frame | flicker | lag (frames) |");
        let _ = writeln!(s, "|---|---|---|---|---|");
        for l in &ls {
            let rs = runs_of(r, l);
            let mean_of = |m: &str| -> Vec<Option<f64>> {
                rs.iter().map(|x| x.steady_mean(Region::All, m)).collect()
            };
            let lags: Vec<Option<f64>> = rs
                .iter()
                .map(|x| {
                    let v: Vec<f64> = x
                        .series(Region::All, "mean_ratio")
                        .into_iter()
                        .map(|v| v.unwrap_or(1.0))
                        .collect();
                    lag(&v, &r.events)
                })
                .collect();
            let _ = writeln!(
                s,
                "| {l} | {} | {} | {} | {} |",
                summary(&mean_of("relmse"), e),
                summary(&mean_of("flip"), e),
                summary(&mean_of("flicker"), e),
                summary(&lags, |v| format!("{v:.1}"))
            );
        }
        let _ = writeln!(s);
        if r.dynamic {
            // Each frame is a new image: a method cannot buy error with more frames, so the
            // comparison at equal cost is error × cost per frame (for noise that falls as 1/cost,
            // the same at any sample count; lower is better).
            let _ = writeln!(s, "Equal cost per frame: mean per-frame relMSE (all pixels) × cost per frame (lower is better):\n");
            let _ =
                writeln!(s, "| method | relMSE × ms | relMSE × rays | disoccluded relMSE × ms |");
            let _ = writeln!(s, "|---|---|---|---|");
            for l in &ls {
                let rs = runs_of(r, l);
                let product = |region: Region, rays: bool| -> Vec<Option<f64>> {
                    rs.iter()
                        .map(|x| {
                            let cost = x.frame_mean(|f| if rays { f.rays as f64 } else { f.ms });
                            x.steady_mean(region, "relmse").map(|e| e * cost)
                        })
                        .collect()
                };
                let _ = writeln!(
                    s,
                    "| {l} | {} | {} | {} |",
                    summary(&product(Region::All, false), |v| format!("{v:.3}")),
                    summary(&product(Region::All, true), |v| format!("{v:.0}")),
                    summary(&product(Region::Disoccluded, false), |v| format!("{v:.3}"))
                );
            }
            let _ = writeln!(s);
        }
        if !r.dynamic {
            for (rays, unit) in [(false, "ms"), (true, "rays")] {
                let budgets: Vec<f64> = {
                    let given = if rays { &suite.ray_budgets } else { &suite.time_budgets_ms };
                    if !given.is_empty() {
                        given.clone()
                    } else {
                        // Fractions of the shortest run (every method runs about as long: see
                        // `run_suite`), so every method has a value at every budget.
                        let shortest = r
                            .runs
                            .iter()
                            .map(|x| curve(x, rays).last().map_or(0.0, |c| c.0))
                            .fold(f64::MAX, f64::min);
                        [0.125, 0.25, 0.5, 1.0].iter().map(|f| f * shortest).collect()
                    }
                };
                let _ = writeln!(
                    s,
                    "Equal {}: accumulated relMSE (all pixels) at a budget of cumulative {unit}:\n",
                    if rays { "rays" } else { "time" }
                );
                let _ = writeln!(
                    s,
                    "| method | {} |",
                    budgets
                        .iter()
                        .map(|b| if rays {
                            format!("{b:.3e} rays")
                        } else {
                            format!("{} ms", sig(*b))
                        })
                        .collect::<Vec<_>>()
                        .join(" | ")
                );
                let _ = writeln!(s, "|---|{}", "---|".repeat(budgets.len()));
                for l in &ls {
                    let cells: Vec<String> = budgets
                        .iter()
                        .map(|&b| {
                            summary(
                                &runs_of(r, l)
                                    .iter()
                                    .map(|x| error_at(&curve(x, rays), b))
                                    .collect::<Vec<_>>(),
                                e,
                            )
                        })
                        .collect();
                    let _ = writeln!(s, "| {l} | {} |", cells.join(" | "));
                }
                let _ = writeln!(s);
                let _ = writeln!(
                    s,
                    "Cumulative {unit} to reach a relMSE threshold (— : not within the run):\n"
                );
                let _ = writeln!(
                    s,
                    "| method | {} |",
                    suite
                        .thresholds
                        .iter()
                        .map(|t| format!("≤ {t}"))
                        .collect::<Vec<_>>()
                        .join(" | ")
                );
                let _ = writeln!(s, "|---|{}", "---|".repeat(suite.thresholds.len()));
                for l in &ls {
                    let cells: Vec<String> = suite
                        .thresholds
                        .iter()
                        .map(|&t| {
                            summary(
                                &runs_of(r, l)
                                    .iter()
                                    .map(|x| cost_to_reach(&curve(x, rays), t))
                                    .collect::<Vec<_>>(),
                                |v| if rays { format!("{v:.3e}") } else { format!("{v:.0}") },
                            )
                        })
                        .collect();
                    let _ = writeln!(s, "| {l} | {} |", cells.join(" | "));
                }
                let _ = writeln!(s);
            }
        }
        let strips: Vec<String> = [(&r.disoccluded, "disoccluded"), (&r.seams, "seams")]
            .iter()
            .filter(|(m, _)| worst_window(m, r.size).is_some())
            .map(|(_, n)| format!("`{}_strip_{n}.png`", r.name))
            .collect();
        let strips = if strips.is_empty() {
            "none (no disoccluded or seam pixel)".to_string()
        } else {
            strips.join(", ")
        };
        let _ = writeln!(s, "Plots: {}. Strips of the worst window (reference, then each method, first seed): {strips}.\n", plot_names(r).join(", "));
    }
    growth(&mut s, results);
    s
}

/// Least-squares slope of ln y against ln x: the exponent k of y ∝ x^k (None without two
/// distinct positive x, or with a y that is not positive).
///
/// ```
/// use shadel_bench::report::log_log_slope;
/// let quadratic: Vec<(f64, f64)> = [1.0, 2.0, 4.0, 8.0].iter().map(|&x| (x, 3.0 * x * x)).collect();
/// assert!((log_log_slope(&quadratic).unwrap() - 2.0).abs() < 1e-12);
/// assert_eq!(log_log_slope(&[(1.0, 1.0), (1.0, 2.0)]), None);
/// ```
pub fn log_log_slope(points: &[(f64, f64)]) -> Option<f64> {
    if points.iter().any(|&(x, y)| !(x > 0.0 && y > 0.0)) {
        return None;
    }
    let n = points.len() as f64;
    let (mx, my) =
        points.iter().fold((0.0, 0.0), |(a, b), &(x, y)| (a + x.ln() / n, b + y.ln() / n));
    let sxx: f64 = points.iter().map(|&(x, _)| (x.ln() - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|&(x, y)| (x.ln() - mx) * (y.ln() - my)).sum();
    (sxx > 1e-12).then(|| sxy / sxx)
}

/// The x of `r` in its growth series.
fn series_x(r: &SceneResult) -> Option<(Series, f64)> {
    let series = r.series?;
    Some((
        series,
        match series {
            Series::Pixels => r.size.0 as f64 * r.size.1 as f64,
            Series::Triangles => r.triangles as f64,
            Series::Instances => r.instances as f64,
        },
    ))
}

/// Per series and method, the log-log slope of each cost against the series' variable over its
/// scenes (means over the seeds), and the costs at its ends.
fn growth(s: &mut String, results: &[SceneResult]) {
    let mut series: Vec<Series> = results.iter().filter_map(|r| r.series).collect();
    series.sort();
    series.dedup();
    for sr in series {
        let mut scenes: Vec<(&SceneResult, f64)> = results
            .iter()
            .filter_map(|r| series_x(r).filter(|(x, _)| *x == sr).map(|(_, v)| (r, v)))
            .collect();
        scenes.sort_by(|a, b| a.1.total_cmp(&b.1));
        let _ = writeln!(s, "## Growth with {} (log-log slopes)\n", sr.name());
        let _ = writeln!(
            s,
            "Scenes: {}. Each cost (means over the seeds: GPU ms per frame, the front's ms, rays per frame, memory) fitted as x^k over them by least squares on log-log axes: k = 1 grows in proportion.\n",
            scenes.iter().map(|(r, x)| format!("{} ({x:.0})", r.name)).collect::<Vec<_>>().join(", ")
        );
        let _ = writeln!(s, "| method | ms / frame k | front ms k | rays k | memory k | ms / frame at the ends | memory MiB at the ends |");
        let _ = writeln!(s, "|---|---|---|---|---|---|---|");
        let ls = labels(scenes[0].0);
        for l in &ls {
            let cost = |f: &dyn Fn(&Run) -> f64| -> Vec<(f64, f64)> {
                scenes
                    .iter()
                    .filter_map(|(r, x)| {
                        let rs = runs_of(r, l);
                        (!rs.is_empty())
                            .then(|| (*x, rs.iter().map(|x| f(x)).sum::<f64>() / rs.len() as f64))
                    })
                    .collect()
            };
            let per_frame = |f: fn(&FrameRecord) -> f64| cost(&move |x: &Run| x.frame_mean(f));
            let ms = per_frame(|f| f.ms);
            let front = per_frame(|f| f.front_ms);
            let rays = per_frame(|f| f.rays as f64);
            let memory = cost(&|x| x.memory_bytes as f64);
            let k = |p: &[(f64, f64)]| log_log_slope(p).map_or("—".into(), |k| format!("{k:.2}"));
            let ends = |p: &[(f64, f64)], scale: f64| match (p.first(), p.last()) {
                (Some(a), Some(b)) => format!("{:.1} → {:.1}", a.1 / scale, b.1 / scale),
                _ => "—".into(),
            };
            let _ = writeln!(
                s,
                "| {l} | {} | {} | {} | {} | {} | {} |",
                k(&ms),
                k(&front),
                k(&rays),
                k(&memory),
                ends(&ms, 1.0),
                ends(&memory, (1 << 20) as f64)
            );
        }
        let _ = writeln!(s);
    }
}

fn plot_names(r: &SceneResult) -> Vec<String> {
    if r.dynamic {
        vec![format!("`{}_error_per_frame.svg`", r.name), format!("`{}_regions.svg`", r.name)]
    } else {
        vec![
            format!("`{}_error_vs_time.svg`", r.name),
            format!("`{}_error_vs_rays.svg`", r.name),
            format!("`{}_regions.svg`", r.name),
        ]
    }
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// A log-log (or, for `log_x` false, lin-log) line plot of one curve per method.
fn line_plot(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
    log_x: bool,
) -> Result<()> {
    let pts: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|(_, c)| c.iter().copied())
        .filter(|&(x, y)| x > 0.0 && y > 0.0)
        .collect();
    if pts.is_empty() {
        return Ok(());
    }
    let (x0, x1) = pts.iter().fold((f64::MAX, f64::MIN), |(l, h), p| (l.min(p.0), h.max(p.0)));
    let (y0, y1) = pts.iter().fold((f64::MAX, f64::MIN), |(l, h), p| (l.min(p.1), h.max(p.1)));
    let root = SVGBackend::new(path, (720, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut b = ChartBuilder::on(&root);
    b.caption(title, ("sans-serif", 20)).margin(12).x_label_area_size(44).y_label_area_size(64);
    let err = |e: &dyn std::fmt::Display| anyhow::anyhow!("{}: {e}", path.display());
    macro_rules! draw {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart.configure_mesh().x_desc(x_label).y_desc(y_label).draw().map_err(|e| err(&e))?;
            for (k, (name, c)) in series.iter().enumerate() {
                let color = COLORS[k % COLORS.len()];
                chart
                    .draw_series(LineSeries::new(
                        c.iter().copied().filter(|&(x, y)| x > 0.0 && y > 0.0),
                        color.stroke_width(2),
                    ))
                    .map_err(|e| err(&e))?
                    .label(name.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|e| err(&e))?;
        }};
    }
    let ys = (y0 * 0.8)..(y1 * 1.25);
    if log_x {
        draw!(b
            .build_cartesian_2d(((x0 * 0.9)..(x1 * 1.1)).log_scale(), ys.log_scale())
            .map_err(|e| err(&e))?);
    } else {
        draw!(b.build_cartesian_2d(x0..x1.max(x0 + 1.0), ys.log_scale()).map_err(|e| err(&e))?);
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// Grouped bars: per region, one bar per method (log scale).
fn region_bars(
    path: &Path,
    title: &str,
    methods: &[String],
    values: &[[Option<f64>; 4]],
) -> Result<()> {
    let all: Vec<f64> = values.iter().flatten().flatten().copied().filter(|v| *v > 0.0).collect();
    if all.is_empty() {
        return Ok(());
    }
    let (lo, hi) = all.iter().fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
    let err = |e: &dyn std::fmt::Display| anyhow::anyhow!("{}: {e}", path.display());
    let root = SVGBackend::new(path, (720, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let n = methods.len().max(1) as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..4.0f64, ((lo * 0.5)..(hi * 2.0)).log_scale())
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(9)
        // A label at each group's centre only.
        .x_label_formatter(&|x| {
            if (x.fract() - 0.5).abs() < 0.01 {
                Region::ALL.get(x.floor() as usize).map_or(String::new(), |r| r.name().to_string())
            } else {
                String::new()
            }
        })
        .x_desc("region")
        .y_desc("relMSE")
        .draw()
        .map_err(|e| err(&e))?;
    for (k, m) in methods.iter().enumerate() {
        let color = COLORS[k % COLORS.len()];
        let bars = (0..4).filter_map(|g| values[k][g].map(|v| (g, v))).map(|(g, v)| {
            let x0 = g as f64 + 0.1 + 0.8 * k as f64 / n;
            Rectangle::new([(x0, lo * 0.5), (x0 + 0.8 / n, v)], color.filled())
        });
        chart
            .draw_series(bars)
            .map_err(|e| err(&e))?
            .label(m.clone())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// Mean over seeds of a run's curve, point by point.
fn mean_curve(runs: &[&Run], f: impl Fn(&Run) -> Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    let curves: Vec<Vec<(f64, f64)>> = runs.iter().map(|r| f(r)).collect();
    let n = curves.iter().map(Vec::len).min().unwrap_or(0);
    (0..n)
        .map(|i| {
            let k = curves.len() as f64;
            (
                curves.iter().map(|c| c[i].0).sum::<f64>() / k,
                curves.iter().map(|c| c[i].1).sum::<f64>() / k,
            )
        })
        .collect()
}

/// The square window (a quarter of the image's shorter side) holding most pixels of `mask`.
fn worst_window(mask: &[bool], (w, h): (u32, u32)) -> Option<(u32, u32, u32)> {
    let side = (w.min(h) / 4).max(4);
    let mut best = (0usize, 0u32, 0u32);
    for y in (0..=h.saturating_sub(side)).step_by((side / 4).max(1) as usize) {
        for x in (0..=w.saturating_sub(side)).step_by((side / 4).max(1) as usize) {
            let n = (y..y + side)
                .flat_map(|yy| (x..x + side).map(move |xx| (yy * w + xx) as usize))
                .filter(|&i| mask[i])
                .count();
            if n > best.0 {
                best = (n, x, y);
            }
        }
    }
    (best.0 > 0).then_some((best.1, best.2, side))
}

/// A strip of crops: the reference, then every method's first-seed final image, 4× enlarged.
fn strip(path: &Path, r: &SceneResult, window: (u32, u32, u32), exposure: f32) -> Result<()> {
    let (x0, y0, side) = window;
    let scale = 4u32;
    let mut images: Vec<&[[f32; 4]]> = vec![&r.reference];
    for l in labels(r) {
        images.push(&runs_of(r, &l)[0].image);
    }
    let tile = side * scale;
    let (w, h) = (images.len() as u32 * (tile + 2), tile);
    let mut out = vec![255u8; (w * h * 3) as usize];
    for (k, img) in images.iter().enumerate() {
        let rgb = tonemap(img, exposure);
        for y in 0..tile {
            for x in 0..tile {
                let (sx, sy) = (x0 + x / scale, y0 + y / scale);
                let src = ((sy * r.size.0 + sx) * 3) as usize;
                let dst = ((y * w + k as u32 * (tile + 2) + x) * 3) as usize;
                out[dst..dst + 3].copy_from_slice(&rgb[src..src + 3]);
            }
        }
    }
    write_png_rgb8(path, w, h, out)
}

/// A scene's images: `{scene}_reference.exr` and, per method, `{scene}_{label}.exr` of its
/// first run (the first seed's).
pub fn write_images(dir: &Path, r: &SceneResult) -> Result<()> {
    write_exr(&reference_path(dir, &r.name), r.size.0, r.size.1, &r.reference)?;
    for l in labels(r) {
        write_exr(&image_path(dir, &r.name, &l), r.size.0, r.size.1, &runs_of(r, &l)[0].image)?;
    }
    Ok(())
}

/// `summary.json`: what a script or a dashboard reads off a run, per scene and method (means over
/// the seeds): frames, ms per frame, the front's share, rays per frame and per pixel, memory, and
/// the final error (static: the accumulated image's relMSE; dynamic: the mean per-frame relMSE
/// from frame 1).
pub fn summary_json(suite: &Suite, results: &[SceneResult], device: &str) -> serde_json::Value {
    use serde_json::json;
    let mean = |v: Vec<f64>| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    let scenes: Vec<serde_json::Value> = results
        .iter()
        .map(|r| {
            let px = (r.size.0 * r.size.1) as f64;
            let methods: Vec<serde_json::Value> = labels(r)
                .iter()
                .map(|l| {
                    let rs = runs_of(r, l);
                    let over = |f: &dyn Fn(&Run) -> f64| mean(rs.iter().map(|x| f(x)).collect());
                    let per_frame = |f: &dyn Fn(&FrameRecord) -> f64| over(&|x| x.frame_mean(f));
                    let rays = per_frame(&|f| f.rays as f64);
                    let error = mean(
                        rs.iter()
                            .filter_map(|x| {
                                if r.dynamic {
                                    x.steady_mean(Region::All, "relmse")
                                } else {
                                    x.series(Region::All, "relmse_accum")
                                        .into_iter()
                                        .flatten()
                                        .last()
                                }
                            })
                            .collect(),
                    );
                    json!({
                        "method": l,
                        "frames": over(&|x| x.frames.len() as f64),
                        "ms_per_frame": per_frame(&|f| f.ms),
                        "front_share": over(&|x| x.front_share().0),
                        "rays_per_frame": rays,
                        "rays_per_pixel": rays.map(|r| r / px),
                        "memory_bytes": rs[0].memory_bytes,
                        "pool_use": rs[0].pool_use,
                        "relmse": error,
                    })
                })
                .collect();
            json!({
                "scene": r.name,
                "size": [r.size.0, r.size.1],
                "dynamic": r.dynamic,
                "frames": r.frames,
                "triangles": r.triangles,
                "instances": r.instances,
                "series": r.series.map(Series::name),
                "methods": methods,
            })
        })
        .collect();
    json!({
        "suite": suite.path.display().to_string(),
        "quick": suite.quick,
        "device": device,
        "seeds": suite.seeds,
        "reference_spp": suite.reference_spp,
        "scenes": scenes,
    })
}

/// Writes everything into `dir` (which exists), flat: `results.csv`, `report.md`, `summary.json`, per scene its
/// plots (`.svg`), strips (`.png`), `{scene}_reference.exr` and `{scene}_{method}.exr`.
pub fn write(dir: &Path, suite: &Suite, results: &[SceneResult], device: &str) -> Result<()> {
    shadel_engine::atomic_file::write(&dir.join("results.csv"), csv(results).as_bytes())?;
    shadel_engine::atomic_file::write(
        &dir.join("report.md"),
        markdown(suite, results, device).as_bytes(),
    )?;
    shadel_engine::atomic_file::write(
        &dir.join("summary.json"),
        serde_json::to_string_pretty(&summary_json(suite, results, device))?.as_bytes(),
    )?;
    for r in results {
        let ls = labels(r);
        if r.dynamic {
            let series: Vec<(String, Vec<(f64, f64)>)> = ls
                .iter()
                .map(|l| {
                    (
                        l.clone(),
                        mean_curve(&runs_of(r, l), |x| {
                            x.series(Region::All, "relmse")
                                .iter()
                                .enumerate()
                                .filter_map(|(f, e)| e.map(|e| (f as f64, e)))
                                .collect()
                        }),
                    )
                })
                .collect();
            line_plot(
                &dir.join(format!("{}_error_per_frame.svg", r.name)),
                &format!("{}: relMSE per frame", r.name),
                "frame",
                "relMSE (all pixels)",
                &series,
                false,
            )?;
        } else {
            for (rays, file, x) in [
                (false, "error_vs_time", "cumulative GPU ms"),
                (true, "error_vs_rays", "cumulative rays"),
            ] {
                let series: Vec<(String, Vec<(f64, f64)>)> = ls
                    .iter()
                    .map(|l| (l.clone(), mean_curve(&runs_of(r, l), |x| curve(x, rays))))
                    .collect();
                line_plot(
                    &dir.join(format!("{}_{file}.svg", r.name)),
                    &format!("{}: accumulated relMSE", r.name),
                    x,
                    "relMSE (all pixels)",
                    &series,
                    true,
                )?;
            }
        }
        let metric = if r.dynamic { "relmse" } else { "relmse_accum" };
        let values: Vec<[Option<f64>; 4]> = ls
            .iter()
            .map(|l| {
                let rs = runs_of(r, l);
                Region::ALL.map(|region| {
                    let v: Vec<f64> = rs
                        .iter()
                        .filter_map(|x| {
                            x.series(region, metric)
                                .into_iter()
                                .skip(r.dynamic as usize)
                                .flatten()
                                .last()
                        })
                        .collect();
                    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
                })
            })
            .collect();
        region_bars(
            &dir.join(format!("{}_regions.svg", r.name)),
            &format!("{}: relMSE per region (last frame)", r.name),
            &ls,
            &values,
        )?;
        for (mask, name) in [(&r.disoccluded, "disoccluded"), (&r.seams, "seams")] {
            if let Some(win) = worst_window(mask, r.size) {
                strip(&dir.join(format!("{}_strip_{name}.png", r.name)), r, win, suite.exposure)?;
            }
        }
        write_images(dir, r)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(name: &str, size: u32, ms: f64, memory: u64) -> SceneResult {
        let run = Run {
            label: "m".into(),
            seed: 1,
            frames: vec![FrameRecord { ms, front_ms: ms / 2.0, rays: 10, ..Default::default() }; 2],
            warmup_ms: ms,
            memory_bytes: memory,
            overshading: None,
            pool_use: None,
            image: Vec::new(),
        };
        SceneResult {
            name: name.into(),
            path: name.into(),
            size: (size, size),
            frames: 2,
            dynamic: false,
            runs: vec![run],
            reference: Vec::new(),
            disoccluded: Vec::new(),
            seams: Vec::new(),
            disoccluded_share: 0.0,
            seam_share: 0.0,
            triangles: 12,
            instances: 1,
            series: Some(Series::Pixels),
            events: Vec::new(),
        }
    }

    /// Time in proportion to the pixels and memory to their square root give slopes 1 and 0.5,
    /// whatever order the suite lists the sizes in; the rays, constant, give 0.
    #[test]
    fn growth_fits_each_cost_against_the_series_variable() {
        let results: Vec<SceneResult> = [256u32, 64, 128]
            .iter()
            .map(|&n| scene(&format!("s{n}"), n, n as f64 * n as f64 / 100.0, n as u64 * 1000))
            .collect();
        let mut s = String::new();
        growth(&mut s, &results);
        assert!(s.contains("## Growth with pixels"), "{s}");
        let row = s.lines().find(|l| l.starts_with("| m |")).unwrap();
        let cols: Vec<&str> = row.split('|').map(str::trim).collect();
        assert_eq!(&cols[2..6], ["1.00", "1.00", "0.00", "0.50"], "{row}");
        assert!(cols[6].starts_with("41.0 → 655.4"), "smallest to largest: {row}");
    }
}
