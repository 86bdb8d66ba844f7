//! The path-tracing baseline on the GPU (`shaders_glsl/pt.comp`): one graph node, `samples`
//! paths per pixel per frame with next-event estimation, accumulated by the caller. Its CPU twin
//! is [`crate::reference::render_path`], which draws the same random streams.
//!
//! ```no_run
//! use shadel_engine::{gpu::{GpuConfig, GpuContext}, scene::Scene, pt::PathTracer};
//! let ctx = GpuContext::new(&GpuConfig::from_env()).unwrap();
//! let scene = Scene::load("scenes/cornell.toml").unwrap();
//! let mut pt = PathTracer::new(&ctx, &scene, 64, 64, 2, 1).unwrap();
//! let frame = pt.render_frame().unwrap();
//! assert_eq!(frame.image.len(), 64 * 64);
//! ```

use std::collections::HashMap;

use ash::vk;
use shadel_rg::{compile, Access, BufferDesc as RgBuffer, Dispatch, Executor, ExternalSet, FrameTimings, GraphBuilder, Imported, Lifetime, Shader};

use crate::gpu::{Buffer, GpuContext, GpuError};
use crate::os_htex::{FramePush, OsHtexOptions, Plan, SceneData};
use crate::scene::Scene;
use crate::shaders;
use crate::visibility::GpuCameraFrame;

/// One frame of the baseline.
pub struct PtFrame {
    pub image: Vec<[f32; 4]>,
    pub sanitized: u32,
    pub timings: FrameTimings,
}

/// The GPU path tracer for one scene.
pub struct PathTracer {
    ctx: GpuContext,
    scene_data: SceneData,
    executor: Executor,
    image: Buffer,
    stats: Buffer,
    push: FramePush,
    /// Kept for animated scenes: instances move every frame.
    scene: Option<Scene>,
}

impl PathTracer {
    /// `bounces` indirect bounces after direct lighting; `samples` paths per pixel per frame.
    pub fn new(ctx: &GpuContext, scene: &Scene, width: u32, height: u32, bounces: u32, samples: u32) -> Result<Self, GpuError> {
        // The scene tables are os-htex's (the Htex part is unused here and cheap to make).
        let plan = Plan::new(scene, &OsHtexOptions { width, height, max_quad_resolution: 2, ..Default::default() })?;
        let scene_data = SceneData::build(ctx, scene, &scene.at_frame(0), &plan.baked, &plan.vt)?;
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        let image = ctx.zeroed_buffer("pt image", storage, 16 * width as u64 * height as u64)?;
        let stats = ctx.zeroed_buffer("pt stats", storage, 64)?;
        let mut g = GraphBuilder::new();
        let out = Lifetime::Imported { before: Access::None, after: Access::Transfer };
        let mut img = g.buffer("image", RgBuffer { size: 16 * width as u64 * height as u64 }, out);
        let mut st = g.buffer("stats", RgBuffer { size: 64 }, Lifetime::Imported { before: Access::Transfer, after: Access::Transfer });
        g.node("pt", Shader { name: "pt", spirv: shaders::PT })
            .push_constants(&[0u8; std::mem::size_of::<FramePush>()])
            .write(&mut img)
            .read_write(&mut st)
            .external()
            .dispatch(Dispatch::Fixed([width.div_ceil(8), height.div_ceil(8), 1]));
        g.output(&img);
        g.output(&st);
        let compiled = compile(&g.build(), &[]).map_err(|e| GpuError::Invalid(format!("pt graph: {e}")))?;
        let imports = HashMap::from([("image".to_string(), Imported::Buffer(image.raw())), ("stats".to_string(), Imported::Buffer(stats.raw()))]);
        let external = ExternalSet { layout: scene_data.bind_group.layout(), set: scene_data.bind_group.set() };
        let executor = Executor::new(ctx.rg_device(), compiled, &imports, Some(external)).map_err(|e| GpuError::Invalid(format!("pt graph: {e}")))?;
        let push = FramePush {
            cam: GpuCameraFrame::new(&scene.camera.frame(width, height), [0.0, 0.0]),
            frame: 0,
            capacity: 0,
            extent: plan.vt.extent,
            light_count: scene_data.lights.lights.len() as u32,
            samples: samples.max(1),
            group_count: 0,
            rounds: 0,
            flags: bounces,
        };
        let scene = (!scene.animation.is_empty()).then(|| scene.clone());
        Ok(PathTracer { ctx: ctx.clone(), scene_data, executor, image, stats, push, scene })
    }

    /// Renders the next frame (`samples` fresh paths per pixel).
    pub fn render_frame(&mut self) -> Result<PtFrame, GpuError> {
        self.push.frame = self.executor.frame() as u32;
        if let Some(scene) = &self.scene {
            if self.push.frame > 0 {
                self.scene_data.move_instances(&self.ctx, scene, &scene.at_frame(self.push.frame))?;
            }
        }
        self.executor.set_all_push_constants(bytemuck::bytes_of(&self.push));
        self.ctx.write_buffer(&mut self.stats, 0, &[0u8; 64])?;
        let ex = &mut self.executor;
        self.ctx.submit_once(|cmd| ex.record(cmd))?;
        let timings = self.executor.timings().map_err(|e| GpuError::Invalid(e.to_string()))?;
        let stats: Vec<u32> = self.ctx.read_pod(&self.stats)?;
        Ok(PtFrame { image: self.ctx.read_pod(&self.image)?, sanitized: stats[5], timings })
    }
}
