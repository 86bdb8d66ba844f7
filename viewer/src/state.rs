//! The viewer without its window: the scene, the live settings, the renderer they build, the
//! camera, accumulation, the statistics the panel shows and the image of the current view.
//! Every change, from a widget, a key or a `--at` script line, is an [`Action`] applied by
//! [`Viewer::apply`]: the one code path the UI and the tests share.

use std::fmt;
use std::str::FromStr;

use glam::{Mat4, Vec2, Vec3};
use shadel_engine::gpu::{GpuContext, GpuError};
use shadel_engine::htex::chart::triangle_to_halfedge;
use shadel_engine::object_space::restir::unpack;
use shadel_engine::options::{OptionsError, RenderOverrides};
use shadel_engine::reference::{trace_visibility, CpuScene};
use shadel_engine::render::{
    FrameOutput, MemoryReport, Method, MethodPlan, RenderOptions, Renderer,
};
use shadel_engine::scene::{CameraFrame, Scene};
use shadel_engine::virtual_texture::{class_of, footprint, slot_of, VtGeometry, INVALID};
use shadel_engine::visibility::VisHit;
use shadel_engine::{object_space, os_uv};

use crate::camera::{CameraMode, CameraRig};
use crate::views::{id_colour, overlay, ramp, tonemap, DisplayImage, View, BACKGROUND};

/// The settings the panel changes; a change to any but `exposure`, `accumulate`, `view` and
/// `playing` rebuilds the renderer. The render options are the engine's one options type:
/// whatever the panel or a `--at` line changed, on top of the scene's own settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    pub method: Method,
    /// The render options changed from the scene's and the engine's defaults.
    pub render: RenderOverrides,
    pub accumulate: bool,
    pub exposure: f32,
    pub view: View,
    /// Whether the scene's animation plays.
    pub playing: bool,
    /// The internal render size (upscaled to the window).
    pub size: [u32; 2],
}

impl Settings {
    /// The scene's own render settings for `method` at `size`.
    pub fn for_scene(_scene: &Scene, method: Method, size: [u32; 2]) -> Self {
        Settings {
            method,
            render: RenderOverrides::default(),
            accumulate: false,
            exposure: 1.0,
            view: View::Render,
            playing: true,
            size,
        }
    }

    /// The renderer's options for these settings; an option the scene cannot take is an error.
    pub fn options(&self, scene: &Scene) -> Result<RenderOptions, OptionsError> {
        let mut o = RenderOptions::for_display(scene, self.method);
        // The timings panel shows every node; its frame time pays for their timestamps.
        o.timing = shadel_engine::render::FrameTiming::Nodes;
        // The denoise switch stays as set while a method without a denoiser is shown.
        let mut render = self.render.clone();
        if !self.method.has_denoiser() {
            render.denoise = None;
        }
        render.apply(&mut o)?;
        o.width = self.size[0];
        o.height = self.size[1];
        Ok(o)
    }

    fn rebuilds(&self, other: &Settings) -> bool {
        let strip = |s: &Settings| Settings {
            accumulate: false,
            exposure: 1.0,
            view: View::Render,
            playing: true,
            ..s.clone()
        };
        strip(self) != strip(other)
    }
}

/// One change to the viewer.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    Method(Method),
    /// Render options to change (those given; the others stay as they are).
    Set(RenderOverrides),
    /// A render option back to the scene's value or the default (its name, as in `--at`).
    Reset(String),
    Accumulate(bool),
    Exposure(f32),
    View(View),
    Play(bool),
    Camera(CameraMode),
    /// Drag by a fraction of the render region.
    Drag(Vec2),
    /// Scroll notches.
    Scroll(f32),
    /// Fly along (right, up, forward) for some seconds.
    Fly(Vec3, f32),
}

/// The viewer's own keys of `--at KEY=VALUE` (every other key is a render option).
const VIEWER_KEYS: [&str; 6] = ["method", "view", "camera", "accumulate", "play", "exposure"];

impl FromStr for Action {
    type Err = String;
    /// `KEY=VALUE`: the viewer's own keys (method, view, camera (scene|path|orbit|fly),
    /// accumulate, play (on|off), exposure), or any render option under its flag's name
    /// (`lod-bias=-1`, `trilinear=true`, `primary=ray`; `KEY=default` takes a change back).
    fn from_str(s: &str) -> Result<Self, String> {
        let (k, v) = s.split_once('=').ok_or_else(|| format!("`{s}`: expected KEY=VALUE"))?;
        let real = |v: &str| {
            v.parse::<f32>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("`{s}`: `{v}` is not a number"))
        };
        let flag = |v: &str| match v {
            "on" | "true" | "1" => Ok(true),
            "off" | "false" | "0" => Ok(false),
            _ => Err(format!("`{s}`: `{v}` is not on or off")),
        };
        Ok(match k {
            "method" => {
                Action::Method(v.parse().map_err(|e: shadel_engine::options::OptionsError| e.0)?)
            }
            "view" => Action::View(v.parse()?),
            "camera" => Action::Camera(
                CameraMode::ALL
                    .into_iter()
                    .find(|m| m.name() == v)
                    .ok_or_else(|| format!("unknown camera `{v}` (scene, path, orbit, fly)"))?,
            ),
            "accumulate" => Action::Accumulate(flag(v)?),
            "play" => Action::Play(flag(v)?),
            "exposure" => Action::Exposure(real(v)?),
            _ => {
                // Checked now, so a typo fails before the window opens.
                let unknown = |e: OptionsError| {
                    if e.0.starts_with("unknown option") {
                        format!(
                            "unknown setting `{k}`: the viewer's are {}; {e}",
                            VIEWER_KEYS.join(", ")
                        )
                    } else {
                        e.0
                    }
                };
                let set = RenderOverrides::default().with(k, v).map_err(unknown)?;
                if v.trim() == "default" {
                    Action::Reset(k.to_string())
                } else {
                    Action::Set(set)
                }
            }
        })
    }
}

/// A running mean (per-node GPU times, frame times), warm-up frames left out by the caller.
#[derive(Clone, Copy, Debug, Default)]
pub struct Mean {
    pub sum: f64,
    pub count: u32,
}

impl Mean {
    pub fn add(&mut self, x: f64) {
        self.sum += x;
        self.count += 1;
    }
    pub fn get(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            self.sum / self.count as f64
        }
    }
}

/// What the panel shows about the last frames of the current renderer.
#[derive(Clone, Debug, Default)]
pub struct Statistics {
    /// Frames rendered since the renderer was built.
    pub frames: u32,
    /// The first frame's GPU time (it shades every shadel), kept out of the means.
    pub warmup_ms: Option<f64>,
    /// Per node, in graph order: mean GPU ms over steady frames.
    pub nodes: Vec<(String, Mean)>,
    pub frame_ms: Mean,
    /// The last frame's GPU time, rays, and counters.
    pub last_ms: f64,
    pub rays: u32,
    pub covered_pixels: u32,
    pub allocated: u32,
    pub capacity: u32,
    pub marked_shadels: u32,
    /// Texels the pixels' filters read (the over-shading's numerator).
    pub marked_texels: u32,
    pub bias: u32,
    pub memory: MemoryReport,
}

impl Statistics {
    /// Texels the pixels read (what is shaded once per shade interval) per covered pixel.
    pub fn over_shading(&self) -> f64 {
        if self.covered_pixels == 0 {
            0.0
        } else {
            self.marked_texels as f64 / self.covered_pixels as f64
        }
    }
}

/// The errors of the viewer's state.
#[derive(Debug, thiserror::Error)]
pub enum StateError {
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error("{0}")]
    Setting(String),
}

/// The viewer's state.
pub struct Viewer {
    ctx: GpuContext,
    pub scene: Scene,
    settings: Settings,
    renderer: Option<Renderer>,
    /// The last rebuild's error (the panel shows it; the old renderer keeps running).
    pub error: Option<String>,
    pub camera: CameraRig,
    pub stats: Statistics,
    /// The running sum of accumulated frames and their count.
    accum: (Vec<[f32; 4]>, u32),
    /// The camera and scene frame of the last frame (accumulation restarts on a change;
    /// the disocclusion view compares against it).
    last_view: Option<(CameraFrame, u32)>,
    /// The image of the current view.
    pub display: DisplayImage,
    /// Scene frame the animation was paused at.
    paused_at: u32,
}

impl Viewer {
    /// Builds the renderer for `settings` on `ctx`.
    pub fn new(ctx: &GpuContext, scene: Scene, settings: Settings) -> Result<Self, StateError> {
        let camera = CameraRig::new(&scene);
        let mut v = Viewer {
            ctx: ctx.clone(),
            scene,
            settings,
            renderer: None,
            error: None,
            camera,
            stats: Statistics::default(),
            accum: (Vec::new(), 0),
            last_view: None,
            display: DisplayImage::default(),
            paused_at: 0,
        };
        v.rebuild()?;
        Ok(v)
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    pub fn renderer(&self) -> Option<&Renderer> {
        self.renderer.as_ref()
    }

    /// Whether ReSTIR GI runs in the current renderer.
    /// Whether the renderer's last frame took direct light per pixel (None before it ran one).
    pub fn direct_light_per_pixel(&self) -> Option<bool> {
        self.renderer.as_ref().and_then(|r| r.direct_light_per_pixel())
    }

    pub fn gi(&self) -> bool {
        match self.renderer.as_ref().map(|r| r.method_plan()) {
            Some(MethodPlan::OsHtex(p)) => p.gi,
            Some(MethodPlan::OsUv(p)) => p.gi,
            Some(MethodPlan::SsRestir { gi }) => *gi,
            _ => false,
        }
    }

    /// Frames accumulated into the shown image (1 without accumulation).
    pub fn accumulated(&self) -> u32 {
        self.accum.1
    }

    /// Applies one change. Settings the renderer depends on rebuild it; when that fails (an
    /// option the scene cannot take), the error is kept for the panel and the renderer is made
    /// again with the settings as they were.
    pub fn apply(&mut self, action: Action) -> Result<(), StateError> {
        let mut next = self.settings.clone();
        let scene_frame = self.scene_frame();
        match action {
            Action::Method(m) => next.method = m,
            Action::Set(o) => next.render = next.render.merged(&o),
            Action::Reset(key) => {
                next.render =
                    next.render.with(&key, "default").map_err(|e| StateError::Setting(e.0))?
            }
            Action::Accumulate(a) => next.accumulate = a,
            Action::Exposure(e) => next.exposure = e.max(0.0),
            Action::View(v) => next.view = v,
            Action::Play(p) => {
                if !p && self.settings.playing {
                    self.paused_at = scene_frame;
                }
                next.playing = p;
            }
            Action::Camera(mode) => self.camera.set_mode(mode, &self.scene, scene_frame),
            Action::Drag(d) => self.camera.drag(d, &self.scene, scene_frame),
            Action::Scroll(n) => self.camera.scroll(n, &self.scene, scene_frame),
            Action::Fly(axes, s) => self.camera.fly(axes, s, &self.scene, scene_frame),
        }
        let rebuild = next.rebuilds(&self.settings);
        let old = std::mem::replace(&mut self.settings, next);
        if rebuild {
            if let Err(e) = self.rebuild() {
                // The old renderer went first (a device need not hold two): make it again.
                self.settings = old;
                if self.renderer.is_none() {
                    self.rebuild()?;
                }
                self.error = Some(e.to_string());
                return Err(e);
            }
        }
        Ok(())
    }

    /// The scene frame the next frame shows.
    pub fn scene_frame(&self) -> u32 {
        match &self.renderer {
            Some(r) if self.settings.playing => r.scene_frame(),
            _ => self.paused_at,
        }
    }

    fn rebuild(&mut self) -> Result<(), StateError> {
        let options = self.settings.options(&self.scene).map_err(|e| StateError::Setting(e.0))?;
        // The old renderer's memory goes first: a device may not hold both.
        let scene_frame = self.scene_frame();
        self.renderer = None;
        let mut r = Renderer::new(&self.ctx, &self.scene, &options)?;
        if !self.settings.playing {
            r.hold_animation(Some(scene_frame));
        }
        self.paused_at = scene_frame;
        self.renderer = Some(r);
        self.error = None;
        self.stats = Statistics::default();
        self.accum = (Vec::new(), 0);
        self.last_view = None;
        Ok(())
    }

    /// Renders one frame and makes the image of the current view.
    pub fn step(&mut self) -> Result<(), StateError> {
        let scene_frame = self.scene_frame();
        let camera = self.camera.camera(&self.scene, scene_frame);
        let playing = self.settings.playing;
        let paused_at = self.paused_at;
        let r = self.renderer.as_mut().ok_or_else(|| {
            StateError::Setting(self.error.clone().unwrap_or_else(|| "no renderer".into()))
        })?;
        r.hold_animation((!playing).then_some(paused_at));
        r.set_camera(&camera);
        let out = r.render_frame()?;
        self.ctx.canary().check()?;
        let [w, h] = self.settings.size;
        let cam = camera.frame(w, h);
        let view_key = (cam, scene_frame);
        // A static scene looks the same at every scene frame; an animated one only at the same one.
        let still = self.last_view.is_some_and(|(c, f)| {
            same_camera(&c, &cam) && (self.scene.animation.is_empty() || f == scene_frame)
        });
        let previous_view = self.last_view.replace(view_key);
        self.record_stats(&out);
        // Accumulation: a running mean while neither camera, scene nor settings change.
        if self.settings.accumulate && still && self.accum.0.len() == out.image.len() {
            for (a, p) in self.accum.0.iter_mut().zip(&out.image) {
                for c in 0..4 {
                    a[c] += p[c];
                }
            }
            self.accum.1 += 1;
        } else {
            self.accum = (out.image.clone(), 1);
        }
        let n = self.accum.1 as f32;
        let image: Vec<[f32; 4]> = self.accum.0.iter().map(|p| p.map(|c| c / n)).collect();
        let rendered = tonemap(&image, self.settings.exposure);
        self.display = match self.view_image(&rendered, previous_view) {
            Ok(d) => d,
            Err(e) => {
                self.error = Some(format!("{} view: {e}", self.settings.view.label()));
                DisplayImage { width: w, height: h, rgba: rendered }
            }
        };
        Ok(())
    }

    fn record_stats(&mut self, out: &FrameOutput) {
        let r = self.renderer.as_ref().expect("a renderer");
        let s = &mut self.stats;
        s.frames += 1;
        if s.frames == 1 {
            s.warmup_ms = Some(out.timings.total_ms);
            s.nodes = out.timings.nodes.iter().map(|(n, _)| (n.clone(), Mean::default())).collect();
            s.memory = r.memory();
        } else {
            s.frame_ms.add(out.timings.total_ms);
            for (name, ms) in &out.timings.nodes {
                match s.nodes.iter_mut().find(|(n, _)| n == name) {
                    Some((_, m)) => m.add(*ms),
                    None => s.nodes.push((name.clone(), Mean { sum: *ms, count: 1 })),
                }
            }
        }
        s.last_ms = out.timings.total_ms;
        s.rays = out.stats.rays;
        s.covered_pixels = out.stats.covered_pixels;
        s.allocated = out.stats.allocated;
        s.marked_shadels = out.stats.marked_shadels;
        s.marked_texels = out.stats.marked_texels;
        s.bias = out.stats.bias;
        s.capacity = r.method_plan().object_space().map_or(0, |o| o.frame.capacity);
    }

    /// The image of the current view, from what the renderer wrote this frame.
    fn view_image(
        &self,
        rendered: &[[u8; 4]],
        previous: Option<(CameraFrame, u32)>,
    ) -> Result<DisplayImage, String> {
        let r = self.renderer.as_ref().expect("a renderer");
        let [w, h] = self.settings.size;
        let view = self.settings.view;
        view.available(self.settings.method, self.gi()).map_err(|e| e.to_string())?;
        let image = |rgba: Vec<[u8; 4]>| Ok(DisplayImage { width: w, height: h, rgba });
        let e = |e: GpuError| e.to_string();
        match view {
            View::Render => image(rendered.to_vec()),
            View::MipLevel => {
                let levels = max_levels(r.method_plan()) as f32;
                image(
                    r.visibility()
                        .map_err(e)?
                        .iter()
                        .map(|v| {
                            if v.is_hit() {
                                ramp(v.lod / (levels - 1.0).max(1.0))
                            } else {
                                BACKGROUND
                            }
                        })
                        .collect(),
                )
            }
            View::Shadels => {
                let table = page_table(r)?;
                let vis = r.visibility().map_err(e)?;
                image(
                    vis.iter()
                        .map(|v| match first_shadel(r, v) {
                            None => BACKGROUND,
                            Some((g, bit)) => match slot_of(table[g as usize], bit) {
                                Some(slot) => id_colour(slot),
                                None => [255, 0, 0, 255],
                            },
                        })
                        .collect(),
                )
            }
            View::PageTable => {
                let space = r.method_plan().object_space().expect("an object-space method");
                Ok(page_table_image(space.frame.vt, &page_table(r)?, space.persistent))
            }
            View::ReservoirM => {
                let raw = r.read_graph_buffer("reservoirs", false).map_err(e)?;
                let m: Vec<f32> = raw
                    .chunks_exact(32)
                    .map(|c| unpack(&bytemuck::pod_read_unaligned::<[u32; 8]>(c)).m)
                    .collect();
                let cap = r.options().restir.m_cap.max(1) as f32;
                if self.settings.method == Method::SsRestir {
                    return image(m.iter().map(|&m| ramp(m / cap)).collect());
                }
                let table = page_table(r)?;
                let vis = r.visibility().map_err(e)?;
                image(
                    vis.iter()
                        .map(|v| {
                            match first_shadel(r, v)
                                .and_then(|(g, bit)| slot_of(table[g as usize], bit))
                            {
                                None => BACKGROUND,
                                Some(slot) => {
                                    let texels = m
                                        .get(64 * slot as usize..64 * (slot as usize + 1))
                                        .unwrap_or(&[]);
                                    ramp(
                                        texels.iter().sum::<f32>()
                                            / texels.len().max(1) as f32
                                            / cap,
                                    )
                                }
                            }
                        })
                        .collect(),
                )
            }
            View::Disocclusion => {
                let mask: Vec<bool> = match self.settings.method {
                    Method::SsRestir => r
                        .read_output::<u32>("disocclusion")
                        .map_err(e)?
                        .iter()
                        .map(|&d| d != 0)
                        .collect(),
                    method => {
                        let frame = self.scene_frame();
                        let hits = if method == Method::Pt {
                            let cam = self.camera.camera(&self.scene, frame).frame(w, h);
                            trace_visibility(
                                &CpuScene::at_frame(&self.scene, frame),
                                &cam,
                                [0.0, 0.0],
                            )
                        } else {
                            r.visibility().map_err(e)?
                        };
                        match previous {
                            None => hits.iter().map(VisHit::is_hit).collect(),
                            Some((cam, prev_frame)) => {
                                let transforms: Vec<Mat4> = self.scene.at_frame(prev_frame);
                                shadel_engine::reference::disocclusion_since(
                                    &self.scene,
                                    &transforms,
                                    &cam,
                                    &hits,
                                    &CpuScene::at_frame(&self.scene, prev_frame),
                                )
                            }
                        }
                    }
                };
                image(overlay(rendered, &mask))
            }
            View::Seams => {
                let mask: Vec<bool> = r
                    .read_output::<u32>(object_space::SEAM_MASK)
                    .map_err(e)?
                    .iter()
                    .map(|&s| s != 0)
                    .collect();
                image(overlay(rendered, &mask))
            }
            View::Charts => {
                let vis = r.visibility().map_err(e)?;
                image(
                    vis.iter()
                        .map(|v| {
                            chart_of(r, v).map_or(BACKGROUND, |c| {
                                id_colour(c ^ v.instance.wrapping_mul(0x01000193))
                            })
                        })
                        .collect(),
                )
            }
        }
    }
}

fn same_camera(a: &CameraFrame, b: &CameraFrame) -> bool {
    a.origin == b.origin && a.forward == b.forward && a.right == b.right && a.up == b.up
}

/// The most mip levels any object of the plan has (for the mip view's scale).
fn max_levels(plan: &MethodPlan) -> u32 {
    match plan {
        MethodPlan::OsHtex(p) => p.baked.objects.iter().map(|o| o.layout.levels).max().unwrap_or(1),
        MethodPlan::OsUv(p) => p.layout.objects.iter().map(|o| o.levels()).max().unwrap_or(1),
        _ => 1,
    }
}

/// The page table the last frame wrote: (base slot, mask) per group.
fn page_table(r: &Renderer) -> Result<Vec<(u32, u64)>, String> {
    let raw = r.read_graph_buffer("page table", false).map_err(|e| e.to_string())?;
    Ok(raw
        .chunks_exact(16)
        .map(|c| {
            let e: [u32; 4] = bytemuck::pod_read_unaligned(c);
            (e[0], e[1] as u64 | (e[2] as u64) << 32)
        })
        .collect())
}

/// The first shadel (group, bit) the gather reads for a pixel (the finer level's first tap).
fn first_shadel(r: &Renderer, v: &VisHit) -> Option<(u32, u32)> {
    if !v.is_hit() {
        return None;
    }
    let mut first = None;
    let mut mark = |g: u32, b: u32| {
        first.get_or_insert((g, b));
    };
    match r.method_plan() {
        MethodPlan::OsHtex(p) => {
            let o = p.baked.objects.get(v.instance as usize)?;
            let at = triangle_to_halfedge(&o.mesh, v.triangle, [1.0 - v.b1 - v.b2, v.b1, v.b2])?;
            // u = 0: a coarse pixel's first tap, whatever it draws this frame.
            footprint(
                &o.mesh,
                r.options().os_htex.pixel_filter(),
                &o.layout,
                &p.vt,
                at,
                v.lod,
                0.0,
                &mut mark,
            );
        }
        MethodPlan::OsUv(p) => os_uv::footprint(
            p.layout.objects.get(v.instance as usize)?,
            &p.vt,
            v.triangle,
            v.b1,
            v.b2,
            v.lod,
            &mut mark,
        ),
        _ => {}
    }
    first
}

/// The chart under a pixel: os-uv's UV chart of the triangle, os-htex's halfedge quad.
fn chart_of(r: &Renderer, v: &VisHit) -> Option<u32> {
    if !v.is_hit() {
        return None;
    }
    match r.method_plan() {
        MethodPlan::OsHtex(p) => {
            let o = p.baked.objects.get(v.instance as usize)?;
            triangle_to_halfedge(&o.mesh, v.triangle, [1.0 - v.b1 - v.b2, v.b1, v.b2]).map(|c| c.h)
        }
        MethodPlan::OsUv(p) => p
            .layout
            .objects
            .get(v.instance as usize)?
            .atlas
            .triangle_chart
            .get(v.triangle as usize)
            .copied()
            .filter(|&c| c != INVALID),
        _ => None,
    }
}

/// The virtual texture's shadels as an image, cropped to the square from the origin that holds
/// every resident or persistent shadel (at most 1024² pixels: a larger square shows the most
/// occupied shadel of each block): resident shadels coloured by their group's size class,
/// persistent ones tinted blue, empty ones dark.
pub fn page_table_image(vt: VtGeometry, table: &[(u32, u64)], persistent: &[u64]) -> DisplayImage {
    let used = |g: usize| {
        let (base, mask) = table[g];
        let resident = if base == INVALID { 0 } else { mask };
        (resident, persistent.get(g).copied().unwrap_or(0))
    };
    let mut extent = 1;
    for g in 0..table.len() {
        let (r, p) = used(g);
        for bit in (0..64).filter(|b| (r | p) >> b & 1 == 1) {
            let (sx, sy) = vt.shadel_of(g as u32, bit);
            extent = extent.max(sx.max(sy) + 1);
        }
    }
    let step = extent.div_ceil(1024).max(1);
    let side = extent.div_ceil(step);
    let mut img = DisplayImage::filled(side, side, [12, 12, 14, 255]);
    let mut rank = vec![0u8; (side * side) as usize];
    for g in 0..table.len() {
        let (resident_mask, persistent_mask) = used(g);
        for bit in 0..64 {
            let resident = resident_mask >> bit & 1 == 1;
            let pers = persistent_mask >> bit & 1 == 1;
            if !resident && !pers {
                continue;
            }
            let (sx, sy) = vt.shadel_of(g as u32, bit);
            let i = ((sy / step) * side + sx / step) as usize;
            // Within a block, a frame-resident shadel wins over a persistent-only one.
            let r = if resident { 2 } else { 1 };
            if r <= rank[i] {
                continue;
            }
            rank[i] = r;
            img.rgba[i] = match (resident, pers) {
                (true, false) => ramp(class_of(resident_mask.count_ones()) as f32 / 6.0),
                (true, true) => [80, 140, 255, 255],
                _ => [30, 50, 110, 255],
            };
        }
    }
    img
}

impl fmt::Display for Settings {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {}×{}, view {}", self.method, self.size[0], self.size[1], self.view)?;
        match toml::to_string(&self.render) {
            Ok(t) if !t.is_empty() => write!(f, ", {}", t.trim().replace('\n', ", ")),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actions_parse_with_clear_errors() {
        assert_eq!("method=ss-restir".parse::<Action>().unwrap(), Action::Method(Method::SsRestir));
        assert_eq!("view=seams".parse::<Action>().unwrap(), Action::View(View::Seams));
        assert_eq!("pool=default".parse::<Action>().unwrap(), Action::Reset("pool".into()));
        let set = |o: RenderOverrides| Action::Set(o);
        assert_eq!(
            "spatial-radius=12".parse::<Action>().unwrap(),
            set(RenderOverrides { spatial_radius: Some(12), ..Default::default() })
        );
        assert_eq!("play=off".parse::<Action>().unwrap(), Action::Play(false));
        assert_eq!(
            "coarse-stochastic=false".parse::<Action>().unwrap(),
            set(RenderOverrides { coarse_stochastic: Some(false), ..Default::default() })
        );
        assert_eq!(
            "primary=ray".parse::<Action>().unwrap(),
            set(RenderOverrides {
                primary: Some(shadel_engine::options::Primary::Ray),
                ..Default::default()
            })
        );
        assert!("method=rtx".parse::<Action>().unwrap_err().contains("os-htex"));
        assert!("bounces=two".parse::<Action>().unwrap_err().contains("bounces"));
        assert!("lod-bias=fast".parse::<Action>().unwrap_err().contains("lod_bias"));
        assert!("colour=red".parse::<Action>().unwrap_err().contains("unknown setting"));
        assert!("method".parse::<Action>().unwrap_err().contains("KEY=VALUE"));
    }

    #[test]
    fn only_renderer_settings_rebuild() {
        let s = Settings::for_scene(&Scene::default(), Method::OsHtex, [64, 64]);
        let mut t = s.clone();
        t.exposure = 3.0;
        t.view = View::MipLevel;
        t.accumulate = true;
        t.playing = false;
        assert!(!t.rebuilds(&s));
        t.render.bounces = Some(1);
        assert!(t.rebuilds(&s));
        let mut c = s.clone();
        c.render.coarse_stochastic = Some(false);
        assert!(c.rebuilds(&s), "the filter rule is the renderer's");
    }

    #[test]
    fn page_table_image_marks_resident_and_persistent_shadels() {
        let vt = VtGeometry { extent: 128 };
        // 2×2 groups of 8×8 shadels: group 0 has shadels 0 and 9 resident, group 3's shadel 63
        // is persistent only.
        let table = vec![(0, 1u64 | 1 << 9), (INVALID, 0), (INVALID, 0), (INVALID, 0)];
        let persistent = vec![0, 0, 0, 1u64 << 63];
        let img = page_table_image(vt, &table, &persistent);
        assert_eq!((img.width, img.height), (16, 16));
        let at = |x: u32, y: u32| img.rgba[(y * 16 + x) as usize];
        assert_eq!(at(0, 0), ramp(class_of(2) as f32 / 6.0));
        assert_eq!(at(1, 1), at(0, 0));
        assert_eq!(at(15, 15), [30, 50, 110, 255]);
        let empty = img.rgba.iter().filter(|&&c| c == [12, 12, 14, 255]).count();
        assert_eq!(empty, 256 - 3);
    }
}
