//! The visibility pass: one primary ray query per pixel (`shaders_glsl/visibility.comp`),
//! writing a [`VisHit`] per pixel. Its CPU twin is `reference::trace_visibility`.
//!
//! ```no_run
//! use shadel_engine::{accel::{GpuScene, TriangleOrder}, gpu::{GpuConfig, GpuContext}, scene::Scene,
//!                     visibility::VisibilityPass};
//! let ctx = GpuContext::new(&GpuConfig::from_env()).unwrap();
//! let scene = Scene::load("scenes/cornell.toml").unwrap();
//! let gpu_scene = GpuScene::build(&ctx, &scene, TriangleOrder::Morton).unwrap();
//! let pass = VisibilityPass::new(&ctx).unwrap();
//! let frame = scene.camera.frame(64, 64);
//! let out = pass.run(&ctx, &gpu_scene, &frame, [0.0, 0.0]).unwrap();
//! assert_eq!(out.hits.len(), 64 * 64);
//! ```

use ash::vk;

use crate::accel::GpuScene;
use crate::gpu::{Binding, BindingKind, ComputePipeline, GpuContext, GpuError, TimestampPool};
use crate::shaders;
use shadel_scene::CameraFrame;

/// Marks a miss in [`VisHit::instance`].
pub const NO_HIT: u32 = u32::MAX;

/// One pixel of the visibility buffer. Mirrors `VisHit` in `shaders_glsl/include/scene.glsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct VisHit {
    /// Scene instance id, or [`NO_HIT`].
    pub instance: u32,
    /// The mesh's own triangle id.
    pub triangle: u32,
    /// Barycentric weights of the triangle's second and third vertex.
    pub b1: f32,
    pub b2: f32,
    /// Distance along the unit-length primary ray (−1 on a miss).
    pub t: f32,
    /// Htex mip level of the pixel footprint (written by prez; 0 from the visibility pass).
    pub lod: f32,
}

// `VisHit` in scene.glsl: six 4-byte words, std430.
const _: () = {
    use std::mem::{offset_of, size_of};
    assert!(size_of::<VisHit>() == 24);
    assert!(offset_of!(VisHit, triangle) == 4);
    assert!(offset_of!(VisHit, b1) == 8 && offset_of!(VisHit, b2) == 12);
    assert!(offset_of!(VisHit, t) == 16 && offset_of!(VisHit, lod) == 20);
};

impl VisHit {
    pub const MISS: VisHit =
        VisHit { instance: NO_HIT, triangle: NO_HIT, b1: 0.0, b2: 0.0, t: -1.0, lod: 0.0 };

    pub fn is_hit(&self) -> bool {
        self.instance != NO_HIT
    }
}

/// [`CameraFrame`] as the shaders see it. Mirrors `CameraFrame` in `camera.glsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuCameraFrame {
    pub origin: [f32; 4],
    pub forward: [f32; 4],
    pub right: [f32; 4],
    pub up: [f32; 4],
    pub size: [u32; 2],
    pub jitter: [f32; 2],
}

impl GpuCameraFrame {
    pub fn new(f: &CameraFrame, jitter: [f32; 2]) -> Self {
        GpuCameraFrame {
            origin: f.origin.extend(0.0).to_array(),
            forward: f.forward.extend(0.0).to_array(),
            right: f.right.extend(0.0).to_array(),
            up: f.up.extend(0.0).to_array(),
            size: [f.width, f.height],
            jitter,
        }
    }
}

/// The visibility buffer of one frame and the GPU time it took.
pub struct VisibilityOutput {
    pub hits: Vec<VisHit>,
    pub gpu_ms: f64,
}

/// The compiled visibility pipeline.
pub struct VisibilityPass {
    pipeline: ComputePipeline,
}

impl VisibilityPass {
    pub fn new(ctx: &GpuContext) -> Result<Self, GpuError> {
        let kinds = [
            BindingKind::AccelerationStructure,
            BindingKind::StorageBuffer,
            BindingKind::StorageBuffer,
            BindingKind::StorageBuffer,
        ];
        let pipeline = ComputePipeline::new(
            ctx,
            "visibility",
            shaders::VISIBILITY,
            &kinds,
            std::mem::size_of::<GpuCameraFrame>() as u32,
            &[],
        )?;
        Ok(VisibilityPass { pipeline })
    }

    /// Traces one primary ray per pixel of `frame` and reads the visibility buffer back.
    pub fn run(
        &self,
        ctx: &GpuContext,
        scene: &GpuScene,
        frame: &CameraFrame,
        jitter: [f32; 2],
    ) -> Result<VisibilityOutput, GpuError> {
        let n = frame.width as u64 * frame.height as u64;
        let out = ctx.create_buffer(
            "visibility buffer",
            crate::gpu::BufferDesc::gpu(
                n * std::mem::size_of::<VisHit>() as u64,
                vk::BufferUsageFlags::STORAGE_BUFFER,
            ),
        )?;
        let set = self.pipeline.descriptor_set(&[
            Binding::Accel(&scene.tlas),
            Binding::Storage(&scene.triangle_perm),
            Binding::Storage(&scene.instance_info),
            Binding::Storage(&out),
        ])?;
        let timestamps = TimestampPool::new(ctx, 1)?;
        let push = GpuCameraFrame::new(frame, jitter);
        ctx.submit_once(|cmd| {
            ctx.begin_label(cmd, "visibility");
            timestamps.write(cmd, 0, false);
            self.pipeline.dispatch(
                cmd,
                set,
                bytemuck::bytes_of(&push),
                self.pipeline.workgroups([frame.width, frame.height, 1]),
            );
            timestamps.write(cmd, 0, true);
            ctx.end_label(cmd);
            ctx.full_barrier(cmd);
        })?;
        let gpu_ms = if ctx.has_timestamps() { timestamps.read_ms(1)?[0] } else { f64::NAN };
        Ok(VisibilityOutput { hits: ctx.read_pod(&out)?, gpu_ms })
    }
}
