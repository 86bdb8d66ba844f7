//! Shared helpers for the GPU integration tests: every context has validation (with
//! synchronization validation) on, and [`finish`] fails the test on any validation message.
#![allow(dead_code)]

use std::path::PathBuf;

use shadel::engine::gpu::{GpuConfig, GpuContext};

/// A random direction, roughly uniform over the cube's directions (the twin checks' normals).
pub fn unit(rng: &mut impl rand::Rng) -> glam::Vec3 {
    glam::Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0))
        .normalize_or(glam::Vec3::Y)
}

/// A validated context on the default device (lavapipe in CI).
pub fn gpu() -> GpuContext {
    gpu_with(GpuConfig { validation: true, ..GpuConfig::from_env() })
}

/// A validated context whose uploads and readbacks always go through staging buffers.
pub fn gpu_staging() -> GpuContext {
    gpu_with(GpuConfig { validation: true, force_staging: true, ..GpuConfig::from_env() })
}

fn gpu_with(config: GpuConfig) -> GpuContext {
    GpuContext::new(&config)
        .unwrap_or_else(|e| panic!("cannot create a Vulkan context (run scripts/setup.sh): {e}"))
}

/// Fails the test if the validation layers reported anything.
pub fn finish(ctx: GpuContext) {
    ctx.canary().assert_clean();
}

/// A path inside the repository.
pub fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(path)
}

use shadel::engine::render::{Method, RenderOptions, Renderer};
use shadel::engine::scene::Scene;

/// os-htex options for a `w`×`h` test render: direct lighting and 2 light samples unless `edit`
/// says otherwise.
pub fn os_htex_options(
    scene: &Scene,
    w: u32,
    h: u32,
    edit: impl FnOnce(&mut RenderOptions),
) -> RenderOptions {
    let mut o = RenderOptions {
        width: w,
        height: h,
        bounces: 0,
        samples: 2,
        ..RenderOptions::for_scene(scene, Method::OsHtex)
    };
    edit(&mut o);
    o
}

/// An os-htex renderer (see [`os_htex_options`]).
pub fn os_htex(
    ctx: &GpuContext,
    scene: &Scene,
    w: u32,
    h: u32,
    edit: impl FnOnce(&mut RenderOptions),
) -> Renderer {
    Renderer::new(ctx, scene, &os_htex_options(scene, w, h, edit))
        .unwrap_or_else(|e| panic!("os-htex on {}: {e}", scene.name))
}

/// A path tracer: `bounces` indirect bounces, `samples` paths per pixel per frame.
pub fn pt(ctx: &GpuContext, scene: &Scene, w: u32, h: u32, bounces: u32, samples: u32) -> Renderer {
    let o = RenderOptions {
        width: w,
        height: h,
        bounces,
        samples,
        ..RenderOptions::for_scene(scene, Method::Pt)
    };
    Renderer::new(ctx, scene, &o).unwrap_or_else(|e| panic!("pt on {}: {e}", scene.name))
}

/// Renders `frames` frames through the engine's one [`RenderLog`]: the mean image, the last
/// frame's stats and the log (warm-up frames out of its means).
pub fn render_mean(
    r: &mut Renderer,
    frames: usize,
) -> (Vec<[f32; 4]>, shadel::engine::frame::FrameStats, shadel::engine::report::RenderLog) {
    let mut log = shadel::engine::report::RenderLog::new(r.options());
    let mut stats = Default::default();
    for _ in 0..frames {
        let f = r.render_frame().unwrap();
        assert!(f.image.iter().all(|p| p.iter().all(|c| c.is_finite())), "non-finite pixel");
        stats = f.stats;
        log.push(&f);
    }
    (log.mean_image(), stats, log)
}

/// A screen-space ReSTIR GI renderer.
pub fn ss_restir(
    ctx: &GpuContext,
    scene: &Scene,
    w: u32,
    h: u32,
    edit: impl FnOnce(&mut RenderOptions),
) -> Renderer {
    let mut o =
        RenderOptions { width: w, height: h, ..RenderOptions::for_scene(scene, Method::SsRestir) };
    edit(&mut o);
    Renderer::new(ctx, scene, &o).unwrap_or_else(|e| panic!("ss-restir on {}: {e}", scene.name))
}

/// Runs a test kernel (a twin check's GLSL side) once: `inputs` uploaded as its storage buffers
/// in binding order, then an output of `out_bytes` bound last, `n` (the query count) as its push
/// constant and one invocation per query, 64 to a workgroup. Returns the output read back.
pub fn run_test_kernel<T: bytemuck::Pod>(
    ctx: &GpuContext,
    name: &str,
    spirv: &[u8],
    inputs: &[&[u8]],
    out_bytes: u64,
    n: usize,
) -> Vec<T> {
    use shadel::engine::gpu::{vk, Binding, BindingKind, BufferDesc, ComputePipeline};
    let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
    let mut buffers: Vec<_> = inputs
        .iter()
        .enumerate()
        .map(|(i, b)| ctx.upload_buffer(&format!("input {i}"), storage, b).unwrap())
        .collect();
    buffers.push(ctx.create_buffer("out", BufferDesc::gpu(out_bytes, storage)).unwrap());
    let pipeline = ComputePipeline::new(
        ctx,
        name,
        spirv,
        &vec![BindingKind::StorageBuffer; buffers.len()],
        4,
        &[],
    )
    .unwrap();
    let set =
        pipeline.descriptor_set(&buffers.iter().map(Binding::Storage).collect::<Vec<_>>()).unwrap();
    ctx.submit_once(|cmd| {
        pipeline.dispatch(cmd, set, &(n as u32).to_ne_bytes(), [(n as u32).div_ceil(64), 1, 1]);
        ctx.full_barrier(cmd);
    })
    .unwrap();
    ctx.read_pod(buffers.last().unwrap()).unwrap()
}
