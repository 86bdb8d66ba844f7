//! The window: winit's event loop, egui-winit's input, the presenter, and the loop that renders
//! a frame, lays out the panel, presents, and (when asked) saves what was presented.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use shadel_engine::gpu::{GpuConfig, GpuError, Presenter, Screenshot};
use shadel_engine::render::{Method, RenderOptions};
use shadel_engine::scene::{Scene, SceneError};
use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::raw_window_handle::{HasDisplayHandle, HasWindowHandle};
use winit::window::{Window, WindowId};

use crate::state::{Action, Settings, StateError, Viewer};
use crate::ui;
use crate::views::View;

/// How `shadel view` runs.
#[derive(Clone, Debug)]
pub struct ViewOptions {
    pub scene: PathBuf,
    pub method: Method,
    /// Internal render width (None: 256 on a CPU device, 512 on a GPU); the height follows the
    /// scene's aspect.
    pub size: Option<u32>,
    /// Window size in pixels.
    pub window: [u32; 2],
    /// Headless use: close after this many frames.
    pub frames: Option<u32>,
    /// Save the last frame's window contents here (PNG), and its layout next to it (`.json`).
    pub screenshot: Option<PathBuf>,
    /// Actions applied before the given frame (0-based), exactly as the panel applies them.
    pub script: Vec<(u32, Action)>,
    /// Device choice and validation.
    pub gpu: GpuConfig,
    /// How the scene is completed at load (the smoothing angle of meshes without normals).
    pub load: shadel_engine::scene::LoadOptions,
}

impl ViewOptions {
    pub fn new(scene: impl Into<PathBuf>) -> Self {
        ViewOptions {
            scene: scene.into(),
            method: Method::OsHtex,
            size: None,
            window: [1280, 720],
            frames: None,
            screenshot: None,
            script: Vec::new(),
            gpu: GpuConfig::from_env(),
            load: Default::default(),
        }
    }
}

/// Why the viewer stopped.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error("no display to open a window on: {0}")]
    NoDisplay(String),
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error(transparent)]
    State(#[from] StateError),
    #[error("window: {0}")]
    Window(String),
    #[error("{path}: cannot write the screenshot: {message}")]
    Screenshot { path: PathBuf, message: String },
}

/// What a screenshot shows, written as JSON next to it: the regions in pixels ([x0, y0, x1, y1])
/// and the state the frame was rendered in.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct ScreenshotReport {
    pub size: [u32; 2],
    pub render_region: [u32; 4],
    pub panel_region: [u32; 4],
    pub method: String,
    pub view: String,
    pub frame: u32,
    pub rays: u32,
    pub error: Option<String>,
    /// Every text the frame drew, as shown (its rectangle cut to its clip rectangle), in pixels.
    pub text_rects: Vec<[i32; 4]>,
    /// Texts cut off at the left or right of where they were drawn (a label wider than its
    /// column, a panel wider than the window): none when the layout fits.
    pub clipped_texts: Vec<String>,
}

/// The shown rectangles of every text shape and the texts cut off sideways.
fn text_layout(shapes: &[egui::epaint::ClippedShape], ppp: f32) -> (Vec<[i32; 4]>, Vec<String>) {
    fn walk(
        shape: &egui::Shape,
        clip: egui::Rect,
        ppp: f32,
        out: &mut (Vec<[i32; 4]>, Vec<String>),
    ) {
        match shape {
            egui::Shape::Vec(v) => v.iter().for_each(|s| walk(s, clip, ppp, out)),
            egui::Shape::Text(t) if !t.galley.text().trim().is_empty() => {
                let rect = t.galley.rect.translate(t.pos.to_vec2());
                let shown = rect.intersect(clip);

                if shown.is_positive() {
                    let px = |v: f32| (v * ppp).round() as i32;
                    out.0.push([
                        px(shown.min.x),
                        px(shown.min.y),
                        px(shown.max.x),
                        px(shown.max.y),
                    ]);
                    // Cut sideways by more than a pixel (a scrolled-away row is cut vertically).
                    if rect.min.x < clip.min.x - 1.0 || rect.max.x > clip.max.x + 1.0 {
                        out.1.push(t.galley.text().to_string());
                    }
                }
            }
            _ => {}
        }
    }
    let mut out = (Vec::new(), Vec::new());
    for c in shapes {
        walk(&c.shape, c.clip_rect, ppp, &mut out);
    }
    out
}

/// Opens the window and runs until it is closed (or, with `frames`, for that many frames).
pub fn run(options: ViewOptions) -> Result<(), ViewError> {
    if std::env::var_os("DISPLAY").is_none_or(|d| d.is_empty()) {
        return Err(ViewError::NoDisplay("DISPLAY is not set (run from a desktop session, or headless under `xvfb-run -a shadel view …`)".into()));
    }
    let scene = Scene::load_with(&options.scene, &options.load)?;
    for notice in scene.notices() {
        eprintln!("shadel: {notice}");
    }
    if let Some((frame, a)) =
        options.script.iter().find(|(f, _)| options.frames.is_some_and(|n| *f >= n))
    {
        return Err(ViewError::State(StateError::Setting(format!(
            "--at {frame}:{a:?} is at or after the last frame"
        ))));
    }
    let event_loop = EventLoop::new().map_err(|e| {
        ViewError::NoDisplay(format!(
            "{e} (DISPLAY={:?})",
            std::env::var("DISPLAY").unwrap_or_default()
        ))
    })?;
    let mut app =
        App { options, scene: Some(scene), live: None, error: None, frame: 0, screenshots: 0 };
    event_loop.run_app(&mut app).map_err(|e| ViewError::Window(e.to_string()))?;
    match app.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// What exists while the window is open; fields drop in order (the window last).
struct Live {
    viewer: Viewer,
    texture: egui::TextureHandle,
    egui: egui_winit::State,
    presenter: Presenter,
    window: Arc<Window>,
}

struct App {
    options: ViewOptions,
    scene: Option<Scene>,
    live: Option<Live>,
    error: Option<ViewError>,
    /// Frames the loop has shown.
    frame: u32,
    screenshots: u32,
}

impl App {
    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<(), ViewError> {
        let scene = self.scene.take().expect("opened once");
        let [w, h] = self.options.window;
        let attrs = Window::default_attributes()
            .with_title(format!("shadel view — {}", scene.name))
            .with_inner_size(winit::dpi::PhysicalSize::new(w, h));
        let window = Arc::new(
            event_loop.create_window(attrs).map_err(|e| ViewError::Window(e.to_string()))?,
        );
        let display =
            window.display_handle().map_err(|e| ViewError::Window(e.to_string()))?.as_raw();
        let handle = window.window_handle().map_err(|e| ViewError::Window(e.to_string()))?.as_raw();
        let size = window.inner_size();
        let presenter =
            Presenter::new(&self.options.gpu, display, handle, [size.width, size.height])?;
        let ctx = presenter.context().clone();
        let width =
            self.options.size.unwrap_or(if ctx.report().device_type == "cpu" { 256 } else { 512 });
        let o = RenderOptions::for_scene(&scene, self.options.method);
        let height =
            ((width as f64 * o.height as f64 / o.width.max(1) as f64).round() as u32).max(1);
        let settings = Settings::for_scene(&scene, self.options.method, [width, height]);
        let viewer = Viewer::new(&ctx, scene, settings)?;
        let egui_ctx = egui::Context::default();
        let egui = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            None,
        );
        let texture = egui_ctx.load_texture(
            "render",
            egui::ColorImage::new([1, 1], vec![egui::Color32::BLACK]),
            egui::TextureOptions::NEAREST,
        );
        self.live = Some(Live { viewer, texture, egui, presenter, window });
        Ok(())
    }

    /// One frame: scripted actions, render, panel, present, screenshot.
    fn redraw(&mut self, event_loop: &ActiveEventLoop) -> Result<(), ViewError> {
        let Some(live) = self.live.as_mut() else { return Ok(()) };
        for (_, action) in self.options.script.iter().filter(|(f, _)| *f == self.frame) {
            // A scripted setting the renderer refuses fails the run (the panel would show it).
            live.viewer.apply(action.clone())?;
        }
        live.viewer.step()?;
        let d = &live.viewer.display;
        let rgba: Vec<u8> = d.rgba.iter().flatten().copied().collect();
        let filter = if live.viewer.settings().view == View::Render {
            egui::TextureOptions::LINEAR
        } else {
            egui::TextureOptions::NEAREST
        };
        live.texture.set(
            egui::ColorImage::from_rgba_unmultiplied([d.width as usize, d.height as usize], &rgba),
            filter,
        );

        let input = live.egui.take_egui_input(&live.window);
        let egui_ctx = live.egui.egui_ctx().clone();
        let mut requests = ui::PanelRequests::default();
        let mut render_rect = egui::Rect::NOTHING;
        let full = egui_ctx.run_ui(input, |root| {
            requests = ui::panel(root, &live.viewer);
            render_rect = ui::render_region(root, &live.viewer, &live.texture, &mut requests);
        });
        live.egui.handle_platform_output(&live.window, full.platform_output);
        let ppp = full.pixels_per_point;
        let (text_rects, clipped_texts) = text_layout(&full.shapes, ppp);
        let primitives = egui_ctx.tessellate(full.shapes, ppp);
        let last = self.options.frames.is_some_and(|n| self.frame + 1 >= n);
        let capture = requests.screenshot || (last && self.options.screenshot.is_some());
        let shot = live.presenter.draw(full.textures_delta, &primitives, ppp, capture)?;
        live.presenter.context().canary().check()?;
        if let Some(shot) = shot {
            let path = match (&self.options.screenshot, requests.screenshot) {
                (Some(p), false) => p.clone(),
                _ => {
                    self.screenshots += 1;
                    PathBuf::from(format!("shadel-view-{}.png", self.screenshots))
                }
            };
            let px = |r: egui::Rect| {
                [
                    (r.min.x * ppp).round() as u32,
                    (r.min.y * ppp).round() as u32,
                    (r.max.x * ppp).round() as u32,
                    (r.max.y * ppp).round() as u32,
                ]
            };
            let panel = egui::Rect::from_min_max(
                egui::pos2(shot.width as f32 / ppp - ui::PANEL_WIDTH, 0.0),
                egui::pos2(shot.width as f32 / ppp, shot.height as f32 / ppp),
            );
            let st = &live.viewer.stats;
            let report = ScreenshotReport {
                size: [shot.width, shot.height],
                render_region: px(render_rect),
                panel_region: px(panel),
                method: live.viewer.settings().method.name().into(),
                view: live.viewer.settings().view.name().into(),
                frame: self.frame,
                rays: st.rays,
                error: live.viewer.error.clone(),
                text_rects,
                clipped_texts,
            };
            save_screenshot(&path, &shot, &report)?;
            eprintln!("screenshot: {} ({}×{})", path.display(), shot.width, shot.height);
        } else if capture && last {
            // Nothing was presented (the swapchain was remade): try again next frame.
            self.options.frames = Some(self.frame + 2);
        }
        for action in requests.actions {
            // A refused change is shown in the panel; the viewer keeps running as it was.
            if let Err(e) = live.viewer.apply(action) {
                log::warn!("{e}");
            }
        }
        self.frame += 1;
        if self.options.frames.is_some_and(|n| self.frame >= n) {
            event_loop.exit();
        }
        Ok(())
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, e: ViewError) {
        self.error.get_or_insert(e);
        // The window and device go before the loop ends.
        self.live = None;
        event_loop.exit();
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.live.is_none() && self.scene.is_some() {
            if let Err(e) = self.open(event_loop) {
                self.fail(event_loop, e);
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        let Some(live) = self.live.as_mut() else { return };
        let _ = live.egui.on_window_event(&live.window, &event);
        match event {
            WindowEvent::CloseRequested => {
                self.live = None;
                event_loop.exit();
            }
            WindowEvent::Resized(size) => live.presenter.resize([size.width, size.height]),
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.redraw(event_loop) {
                    self.fail(event_loop, e);
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _: &ActiveEventLoop) {
        if let Some(live) = &self.live {
            live.window.request_redraw();
        }
    }
}

/// Writes the PNG and its report, each atomically (a temporary file renamed into place).
fn save_screenshot(
    path: &Path,
    shot: &Screenshot,
    report: &ScreenshotReport,
) -> Result<(), ViewError> {
    let err = |m: String| ViewError::Screenshot { path: path.to_path_buf(), message: m };
    let img = image::RgbaImage::from_raw(shot.width, shot.height, shot.rgba.to_vec())
        .ok_or_else(|| err("wrong pixel count".into()))?;
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|e| err(e.to_string()))?;
    shadel_engine::atomic_file::write(path, &png).map_err(|e| err(e.to_string()))?;
    let json = serde_json::to_string_pretty(report).map_err(|e| err(e.to_string()))?;
    shadel_engine::atomic_file::write(&path.with_extension("json"), json.as_bytes())
        .map_err(|e| err(e.to_string()))?;
    Ok(())
}
