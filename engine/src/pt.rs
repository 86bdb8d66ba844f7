//! The path-tracing baseline (`shaders_glsl/pt.comp`): one node, `samples` paths per pixel per
//! frame with next-event estimation, accumulated by the caller. It reads only the shared scene
//! (set 1): nothing is baked. Its CPU twin is [`crate::reference::render_path`], which draws the
//! same random streams.
//!
//! ```no_run
//! use shadel_engine::{gpu::{GpuConfig, GpuContext}, render::{Method, RenderOptions, Renderer}, scene::Scene};
//! let ctx = GpuContext::new(&GpuConfig::from_env()).unwrap();
//! let scene = Scene::load("scenes/cornell.toml").unwrap();
//! let options = RenderOptions { width: 64, height: 64, ..RenderOptions::for_scene(&scene, Method::Pt) };
//! let mut pt = Renderer::new(&ctx, &scene, &options).unwrap();
//! let frame = pt.render_frame().unwrap();
//! assert_eq!(frame.image.len(), 64 * 64);
//! ```

use shadel_rg::{Dispatch, GraphBuilder, Shader};

use crate::frame::FramePush;
use crate::method::{FrameIo, SHADING_PHASE};
use crate::shaders;

/// Declares the path tracer's one node into `g`: it reads the scene (set 1), writes `io.image`
/// and counts sanitized samples into `io.stats`.
pub fn declare(g: &mut GraphBuilder, io: &mut FrameIo) {
    let (width, height) = io.size;
    g.node("pt", Shader { name: "pt", spirv: shaders::PT })
        .phase(SHADING_PHASE)
        .push_constants(&[0u8; std::mem::size_of::<FramePush>()])
        .write(&mut io.image)
        .read_write(&mut io.stats)
        .external()
        .dispatch(Dispatch::Threads([width, height, 1]));
}
