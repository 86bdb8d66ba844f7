//! What a run of frames measured, in one implementation for every method and every driver (the
//! CLI, tests, benchmarks): the accumulated image, per-node GPU milliseconds with the warm-up
//! frames left out of every mean (the first frame shades everything: nothing is carried yet), the
//! summed and extreme per-frame counters, memory by resource, and one `stats.json` schema in
//! which a field that does not apply to a method is absent rather than zero.
//!
//! ```no_run
//! use shadel_engine::{gpu::{GpuConfig, GpuContext}, render::{Method, RenderOptions, Renderer}, report::RenderLog, scene::Scene};
//! let ctx = GpuContext::new(&GpuConfig::from_env()).unwrap();
//! let scene = Scene::load("scenes/cornell.toml").unwrap();
//! let options = RenderOptions { width: 64, height: 64, ..RenderOptions::for_scene(&scene, Method::Pt) };
//! let mut r = Renderer::new(&ctx, &scene, &options).unwrap();
//! let mut log = RenderLog::new(&options);
//! for _ in 0..4 {
//!     log.push(&r.render_frame().unwrap());
//! }
//! println!("{:.1} ms per steady frame, warm-up {:.1} ms", log.frame_ms_mean().unwrap(), log.warmup_ms());
//! let stats = log.stats_json(&r);
//! ```

use serde_json::{json, Map, Value};

use crate::frame::FrameStats;
use crate::render::{FrameOutput, MethodPlan, RenderOptions, Renderer};

/// The phases a frame's nodes declare: where `stats.json`'s `phases_ms_*` keys come from.
pub use crate::method::{is_front_phase, DENOISE_PHASE, DRAW_PHASE, FRONT_PHASE, SHADING_PHASE};

/// The median of `v` (the mean of the middle two for an even count); None when empty.
///
/// ```
/// use shadel_engine::report::median;
/// assert_eq!(median(&[3.0, 1.0, 40.0]), Some(3.0));
/// assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), Some(2.5));
/// assert_eq!(median(&[]), None);
/// ```
pub fn median(v: &[f64]) -> Option<f64> {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    (n > 0).then(|| if n % 2 == 1 { s[n / 2] } else { 0.5 * (s[n / 2 - 1] + s[n / 2]) })
}

/// Frames of one render, summarized as they arrive.
#[derive(Clone, Debug)]
pub struct RenderLog {
    warmup_frames: u32,
    frames: u32,
    accum: Vec<[f64; 3]>,
    last: Vec<[f32; 4]>,
    /// Each steady frame's time, by node (or phase) name, in execution order.
    node_ms: Vec<(String, Vec<f64>)>,
    /// The steady frames' front time together (the draw and the front phase, as the nodes
    /// declared them).
    steady_front_ms: f64,
    timing: crate::options::FrameTiming,
    /// Each steady frame's time (its mean, and its median, which a few frames stretched by a busy
    /// host do not move).
    steady_frame_ms: Vec<f64>,
    /// Of the steady frames' time, the time between nodes (FrameTimings::between_ms; None where a frame did
    /// not measure it).
    steady_between_ms: Option<f64>,
    warmup_ms: f64,
    sanitized: u64,
    gather_misses: u64,
    max_bias: u32,
    /// Rays and disoccluded pixels over the steady frames.
    steady_rays: u64,
    steady_disoccluded: u64,
    steady_seam: u64,
    last_stats: FrameStats,
}

impl RenderLog {
    pub fn new(options: &RenderOptions) -> Self {
        RenderLog {
            warmup_frames: options.warmup_frames,
            frames: 0,
            accum: vec![[0.0; 3]; options.width as usize * options.height as usize],
            last: Vec::new(),
            node_ms: Vec::new(),
            steady_front_ms: 0.0,
            timing: options.timing,
            steady_frame_ms: Vec::new(),
            steady_between_ms: Some(0.0),
            warmup_ms: 0.0,
            sanitized: 0,
            gather_misses: 0,
            max_bias: 0,
            steady_rays: 0,
            steady_disoccluded: 0,
            steady_seam: 0,
            last_stats: FrameStats::default(),
        }
    }

    /// Adds a frame: its image to the accumulation, its timings to the means (or to the warm-up),
    /// its counters to the totals.
    pub fn push(&mut self, frame: &FrameOutput) {
        for (a, p) in self.accum.iter_mut().zip(&frame.image) {
            for c in 0..3 {
                a[c] += p[c] as f64;
            }
        }
        if self.frames < self.warmup_frames {
            self.warmup_ms += frame.timings.total_ms;
        } else {
            self.steady_frame_ms.push(frame.timings.total_ms);
            self.steady_between_ms =
                self.steady_between_ms.zip(frame.timings.between_ms).map(|(a, b)| a + b);
            self.steady_rays += frame.stats.rays as u64;
            self.steady_disoccluded += frame.stats.disoccluded as u64;
            self.steady_seam += frame.stats.seam_pixels as u64;
            self.steady_front_ms += frame
                .timings
                .phases
                .iter()
                .filter(|(p, _)| is_front_phase(p))
                .map(|(_, ms)| ms)
                .sum::<f64>();
            for (name, ms) in &frame.timings.nodes {
                match self.node_ms.iter_mut().find(|(n, _)| n == name) {
                    Some((_, runs)) => runs.push(*ms),
                    None => self.node_ms.push((name.clone(), vec![*ms])),
                }
            }
        }
        self.frames += 1;
        self.sanitized += frame.stats.sanitized as u64;
        self.gather_misses += frame.stats.gather_misses as u64;
        self.max_bias = self.max_bias.max(frame.stats.bias);
        self.last_stats = frame.stats;
        self.last = frame.image.clone();
    }

    /// Frames pushed so far.
    pub fn frames(&self) -> u32 {
        self.frames
    }

    /// Frames that count in the means.
    pub fn steady_frames(&self) -> u32 {
        self.frames.saturating_sub(self.warmup_frames)
    }

    /// The last frame's image.
    pub fn last_image(&self) -> &[[f32; 4]] {
        &self.last
    }

    /// The mean of every frame's image.
    pub fn mean_image(&self) -> Vec<[f32; 4]> {
        let n = self.frames.max(1) as f64;
        self.accum
            .iter()
            .map(|a| [(a[0] / n) as f32, (a[1] / n) as f32, (a[2] / n) as f32, 1.0])
            .collect()
    }

    /// GPU milliseconds of the warm-up frames together.
    pub fn warmup_ms(&self) -> f64 {
        self.warmup_ms
    }

    /// Mean GPU milliseconds of a steady frame (None until one was pushed).
    pub fn frame_ms_mean(&self) -> Option<f64> {
        (self.steady_frames() > 0)
            .then(|| self.steady_frame_ms.iter().sum::<f64>() / self.steady_frames() as f64)
    }

    /// Mean GPU milliseconds of each node (or phase, with `FrameTiming::Phases`) over the steady
    /// frames, in execution order.
    pub fn node_ms_mean(&self) -> Vec<(String, f64)> {
        let n = self.steady_frames().max(1) as f64;
        self.node_ms.iter().map(|(name, ms)| (name.clone(), ms.iter().sum::<f64>() / n)).collect()
    }

    /// Median GPU milliseconds of a steady frame (None until one was pushed). On a shared host
    /// a few frames can take several times the others; the median leaves them out.
    pub fn frame_ms_median(&self) -> Option<f64> {
        median(&self.steady_frame_ms)
    }

    /// Median GPU milliseconds of each node (or phase) over the steady frames that ran it, in
    /// execution order.
    pub fn node_ms_median(&self) -> Vec<(String, f64)> {
        self.node_ms.iter().filter_map(|(name, ms)| Some((name.clone(), median(ms)?))).collect()
    }

    /// The front's share of the steady frames: the time of the nodes that declared the draw or
    /// the front phase ([`is_front_phase`]) over the frames'. None before a steady frame, or when
    /// frames are timed whole.
    pub fn front_share(&self) -> Option<f64> {
        let ms: f64 = self.steady_frame_ms.iter().sum();
        (ms > 0.0 && self.timing != crate::options::FrameTiming::Frame)
            .then(|| self.steady_front_ms / ms)
    }

    /// Mean rays traced per steady frame (counted on the GPU).
    pub fn rays_per_frame(&self) -> Option<f64> {
        (self.steady_frames() > 0).then(|| self.steady_rays as f64 / self.steady_frames() as f64)
    }

    /// Sanitized (non-finite) values over all frames.
    pub fn sanitized(&self) -> u64 {
        self.sanitized
    }

    /// The `stats.json` object of this render (without the caller's `scene`, `device` or
    /// `wall_ms`, which it adds).
    pub fn stats_json(&self, r: &Renderer) -> Value {
        let o = r.options();
        let compiled = r.compiled();
        let mut m = Map::new();
        let mut put = |k: &str, v: Value| {
            m.insert(k.to_string(), v);
        };
        put("method", json!(o.method.name()));
        put("size", json!([o.width, o.height]));
        // pt traces its paths from the eye whatever the option says.
        put(
            "primary",
            json!(if o.method == crate::render::Method::Pt { "ray" } else { o.primary.name() }),
        );
        // Triangles of the last frame's instances whose back faces were culled (raster::cull_modes).
        if compiled.runs("rasterize") {
            put("raster_culled_triangles", json!(r.raster_culled_triangles()));
        }
        // Every option as the render resolved it, under the names the CLI, the suites and the
        // viewer's `--at` take (`RenderOverrides`).
        put(
            "options",
            serde_json::to_value(crate::options::RenderOverrides::resolved(o))
                .expect("options serialize"),
        );
        put("frames", json!(self.frames));
        put("warmup_frames", json!(self.frames.min(self.warmup_frames)));
        put(
            "bounces",
            if o.bounces == crate::shading::BOUNCES_UNBOUNDED {
                json!("inf")
            } else {
                json!(o.bounces)
            },
        );
        put("samples", json!(o.samples));
        if let Some(ms) = self.frame_ms_mean() {
            put("frame_ms_mean", json!(ms));
            put("timing", json!(self.timing.name()));
            if let Some(between) = self.steady_between_ms {
                put("between_nodes_ms_mean", json!(between / self.steady_frames() as f64));
            }
            let (mean_key, median_key) = match self.timing {
                crate::render::FrameTiming::Nodes => ("nodes_ms_mean", "nodes_ms_median"),
                crate::render::FrameTiming::Phases | crate::render::FrameTiming::Frame => {
                    ("phases_ms_mean", "phases_ms_median")
                }
            };
            let by_name = |v: Vec<(String, f64)>| {
                Value::Object(v.into_iter().map(|(n, ms)| (n, json!(ms))).collect())
            };
            put(mean_key, by_name(self.node_ms_mean()));
            put("frame_ms_median", json!(self.frame_ms_median()));
            put(median_key, by_name(self.node_ms_median()));
        }
        put("warmup_ms", json!(self.warmup_ms));
        if let Some(rays) = self.rays_per_frame() {
            put("rays_per_frame", json!(rays));
            put("rays_per_pixel", json!(rays / (o.width as f64 * o.height as f64)));
        }
        put("sanitized", json!(self.sanitized));
        put("tlas_builds", json!(r.scene_data.tlas_builds));
        let memory = r.memory();
        put(
            "memory_bytes",
            json!({
                "scene": memory.scene,
                "graph": Value::Object(memory.graph.iter().map(|(n, b)| (n.clone(), json!(b))).collect()),
                "graph_aliasing_saved": memory.aliased_bytes_saved,
            }),
        );
        put(
            "graph",
            json!({
                "nodes": compiled.order.iter().map(|&n| compiled.graph.nodes[n].name.clone()).collect::<Vec<_>>(),
                "culled": compiled.culling.culled.iter().map(|(n, why)| json!({"name": compiled.graph.nodes[*n].name, "reason": why.to_string()})).collect::<Vec<_>>(),
                "barriers": compiled.barrier_count(),
            }),
        );
        // Both ReSTIR methods: coverage, reservoir memory and, with GI on, the ReSTIR settings
        // (receivers are texels in os-htex, pixels in ss-restir).
        let (gi, receiver) = match (r.method_plan(), r.method_plan().object_space()) {
            (_, Some(space)) => (space.frame.gi, "texel"),
            (MethodPlan::SsRestir { gi }, _) => (*gi, "pixel"),
            _ => (false, ""),
        };
        let mut restir = Map::new();
        if !receiver.is_empty() {
            put("covered_pixels", json!(self.last_stats.covered_pixels));
            put("reservoir_bytes", json!(memory.resource("reservoirs")));
            let rs = &o.restir;
            restir.insert("spatial".into(), json!(rs.spatial));
            restir.insert(format!("spatial_radius_{receiver}s"), json!(rs.radius(o.method)));
            restir.insert("m_cap".into(), json!(rs.m_cap));
            restir.insert("bias".into(), json!(if rs.bias_basic { "basic" } else { "none" }));
            restir.insert(
                format!("reservoir_bytes_per_{receiver}"),
                json!(Renderer::RESERVOIR_BYTES),
            );
        }
        if let MethodPlan::SsRestir { .. } = r.method_plan() {
            put("disoccluded_pixels_last_frame", json!(self.last_stats.disoccluded));
            if self.steady_frames() > 0 {
                put(
                    "disoccluded_pixels_mean",
                    json!(self.steady_disoccluded as f64 / self.steady_frames() as f64),
                );
            }
            restir.insert("depth_threshold".into(), json!(crate::ss_restir::DEPTH_THRESHOLD));
            restir.insert("normal_threshold".into(), json!(crate::ss_restir::NORMAL_THRESHOLD));
        }
        if let MethodPlan::OsUv(p) = r.method_plan() {
            let l = &p.layout;
            put("seam_pixels_last_frame", json!(self.last_stats.seam_pixels));
            if self.steady_frames() > 0 {
                put(
                    "seam_pixels_mean",
                    json!(self.steady_seam as f64 / self.steady_frames() as f64),
                );
            }
            let u = l.summary();
            put(
                "uv_atlas",
                json!({
                    "charts": u.charts,
                    "level0_texels": u.page_texels,
                    "chart_texels": u.chart_texels,
                    "gutter_texels": u.gutter_texels,
                    "utilization": u.utilization(),
                    "gutter_share": u.gutter_share(),
                    "gutter": l.gutter,
                }),
            );
        }
        if let Some(space) = r.method_plan().object_space() {
            let (capacity, persistent_slots, resident_bytes) =
                (space.frame.capacity, space.persistent_slots, space.resident_bytes);
            let s = self.last_stats;
            restir.insert("fallback".into(), json!(o.os_htex.fallback));
            put("shadels_marked", json!(s.marked_shadels));
            put("shadels_allocated", json!(s.allocated));
            put("shadels_shaded", json!(s.shaded_shadels));
            put("texels_carried", json!(s.carried));
            put("shade_interval", json!(o.os_htex.shade_interval));
            put(
                "persistent_interval",
                json!(o.os_htex.persistent_interval_at(
                    space.frame.persistent_shadels,
                    o.width as u64 * o.height as u64
                )),
            );
            put("whole_shadels", json!(o.os_htex.whole_shadels));
            put("coarse_stochastic", json!(o.os_htex.coarse_stochastic));
            put("direct_light", json!(o.os_htex.direct_light));
            put("pool_capacity", json!(capacity));
            let (first, resizes) = r.pool_history();
            put("pool_capacity_first", json!(first));
            put("pool_resizes", json!(resizes));
            put("groups_used", json!(space.frame.groups));
            put("groups_virtual", json!(space.frame.vt.group_count()));
            put("pool_use", json!(s.allocated as f64 / capacity as f64));
            put("persistent_slots", json!(persistent_slots));
            // Texels of the shadels the footprints marked (what is resident for the pixels), the
            // texels the pixels' filters read (what is shaded once per shade interval: the
            // over-shading), and the texels shaded this frame (the rest are carried or wait).
            if let Some(r) = s.resident_texels_per_pixel() {
                put("resident_texels_per_pixel", json!(r));
                put(
                    "shaded_texels_per_pixel",
                    json!(s.shaded_texels as f64 / s.covered_pixels as f64),
                );
            }
            if let Some(o) = s.over_shading() {
                put("overshading", json!(o));
            }
            put("remap_bias", json!(s.bias));
            put("remap_bias_max", json!(self.max_bias));
            put("overflow_rounds_last_frame", json!(s.overflows));
            put("gather_misses", json!(self.gather_misses));
            put("page_table_bytes", json!(memory.resource("page table")));
            put("pool_bytes", json!(memory.resource("pool")));
            put("fully_resident_bytes", json!(resident_bytes));
            if let Some(share) = self.front_share() {
                put("prez_allocate_remap_share", json!(share));
            }
        }
        if gi {
            put("restir", Value::Object(restir));
        }
        Value::Object(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shadel_rg::FrameTimings;

    /// A steady frame the host stretched moves the means but not the medians; the warm-up frame
    /// is in neither.
    #[test]
    fn medians_leave_out_a_stretched_frame() {
        let scene = shadel_scene::Scene::default();
        let options = RenderOptions {
            width: 1,
            height: 1,
            warmup_frames: 1,
            ..RenderOptions::for_scene(&scene, crate::render::Method::Pt)
        };
        let mut log = RenderLog::new(&options);
        for (k, prez) in [50.0, 2.0, 2.2, 9.0, 1.8].into_iter().enumerate() {
            let nodes = vec![("prez".into(), prez), ("shade".into(), 10.0)];
            let phases = vec![(FRONT_PHASE.into(), prez), (SHADING_PHASE.into(), 10.0)];
            let timings =
                FrameTimings { nodes, phases, total_ms: prez + 10.0, between_ms: Some(0.0) };
            log.push(&FrameOutput { image: vec![[0.0; 4]], stats: FrameStats::default(), timings });
            assert_eq!(log.frames(), k as u32 + 1);
        }
        assert_eq!(log.frame_ms_median(), Some(12.1));
        assert_eq!(
            log.node_ms_median(),
            vec![("prez".to_string(), 2.1), ("shade".to_string(), 10.0)]
        );
        let mean = log.node_ms_mean();
        assert!((mean[0].1 - 3.75).abs() < 1e-12, "{mean:?}");
        assert!((log.frame_ms_mean().unwrap() - 13.75).abs() < 1e-12);
        // The front's share: the front phase's steady time over the steady frames' (15 / 55).
        assert!(
            (log.front_share().unwrap() - 15.0 / 55.0).abs() < 1e-12,
            "{:?}",
            log.front_share()
        );
    }
}
