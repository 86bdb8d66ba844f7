//! `shadel view`: an interactive window over the live render of any method, with an egui
//! panel for its settings, statistics and debug views.
//!
//! - [`state`]: the viewer without a window ([`state::Viewer`]): settings, renderer, camera,
//!   accumulation, statistics, and the image of the current view; every change is an
//!   [`state::Action`].
//! - [`views`]: the render region's views (render, mip level, shadels, page table, reservoir M,
//!   disocclusion, seams, charts) and their colours.
//! - [`camera`]: scene / path presets, orbit and fly.
//! - `ui`: the egui panel and render region, which turn input into actions.
//! - `app`: the winit window, the swapchain ([`shadel_engine::gpu::Presenter`]) and the
//!   headless screenshot mode.
//!
//! ```no_run
//! use shadel_viewer::{run, ViewOptions};
//! let mut options = ViewOptions::new("scenes/cornell.toml");
//! options.frames = Some(8);
//! options.screenshot = Some("viewer.png".into());
//! options.script.push((2, "method=ss-restir".parse().unwrap()));
//! run(options).unwrap();
//! ```

mod app;
pub mod camera;
pub mod state;
mod ui;
pub mod views;

pub use app::{run, ScreenshotReport, ViewError, ViewOptions};
