//! ss-restir: screen-space ReSTIR GI (Ouyang et al. 2021, as NVIDIA RTXDI ships it), the
//! baseline os-htex is measured against. Its frame ([`declare`]):
//!
//! ```text
//! ss gbuffer ──► ss shade ──► ss spatial ──► ss resolve ──► image
//!   │ gbuffer (history) ─┘ reservoirs (history)  irradiance
//!   └► motion, disocclusion (engine-owned outputs), camera (history)
//! ```
//!
//! The G-buffer pass writes per pixel position, depth, normal, albedo, emission and ids, the
//! motion vector (last frame's camera and instance transforms) and whether the history pixel
//! survives RTXDI's depth (0.1 relative) and normal (0.6) test; shade runs the same next-event
//! estimation as os-htex per receiver, the same initial path sample and the same temporal and
//! spatial combination (`include/restir.glsl`, shared with os-htex); resolve applies the albedo.
//! Without GI the spatial node, the reservoirs and the motion are left out of the graph.
//! [`reproject`] is the CPU twin of the reprojection and rejection.
//!
//! ```
//! use shadel_engine::{render::{Method, RenderOptions, RenderPlan}, scene::Scene};
//! let scene = Scene::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/cornell.toml")).unwrap();
//! let plan = RenderPlan::new(&scene, &RenderOptions::for_scene(&scene, Method::SsRestir)).unwrap();
//! let compiled = plan.compile().unwrap();
//! assert!(compiled.runs("ss gbuffer") && compiled.runs("ss spatial") && compiled.runs("ss resolve"));
//! ```

use glam::{Mat4, Vec2, Vec3};
use shadel_rg::{Access, BufferDesc as RgBuffer, Dispatch, GraphBuilder, Lifetime, Shader};

use crate::frame::FramePush;
use crate::method::{FrameIo, RESERVOIR_BYTES, SHADING_PHASE};
use crate::options::RestirOptions;
use crate::shaders;
use crate::visibility::GpuCameraFrame;
use shadel_scene::{CameraFrame, Scene};

pub use crate::method::FEATURE_GI;

/// RTXDI's history rejection: relative depth difference and normal agreement.
pub const DEPTH_THRESHOLD: f32 = 0.1;
pub const NORMAL_THRESHOLD: f32 = 0.6;

/// One G-buffer pixel. Mirrors `GPixel` in `shaders_glsl/include/gbuffer.glsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GPixel {
    /// World position; w: distance along the primary ray (−1: miss).
    pub position_depth: [f32; 4],
    /// Shading (x) and geometric (y) normal facing the camera, octahedral ([`oct_encode`]); z: 1
    /// where the surface reflects (front or two-sided); w: its object's ray offset scale (bits,
    /// [`crate::shading::RayOffsets`]).
    ///
    /// [`oct_encode`]: crate::shading::octahedral::oct_encode
    pub normals_shaded: [u32; 4],
    /// Albedo; w: the instance id's bits.
    pub albedo_instance: [f32; 4],
    /// Radiance emitted towards the camera; w: the triangle id's bits.
    pub emission_tri: [f32; 4],
}

const _: () = assert!(std::mem::size_of::<GPixel>() == 64);

impl GPixel {
    pub fn covered(&self) -> bool {
        self.position_depth[3] >= 0.0
    }
    pub fn shaded(&self) -> bool {
        self.covered() && self.normals_shaded[2] != 0
    }
    pub fn instance(&self) -> u32 {
        self.albedo_instance[3].to_bits()
    }
    pub fn triangle(&self) -> u32 {
        self.emission_tri[3].to_bits()
    }
    fn position(&self) -> Vec3 {
        Vec3::from_slice(&self.position_depth[..3])
    }
    /// The shading normal.
    pub fn normal(&self) -> Vec3 {
        crate::shading::octahedral::oct_decode(self.normals_shaded[0])
    }
}

/// The engine-owned outputs of the frame, by graph resource name, and their bytes per pixel.
pub const OUTPUTS: [(&str, u64); 2] = [("motion", 8), ("disocclusion", 4)];

fn sh(name: &'static str, spirv: &'static [u8]) -> Shader {
    Shader { name, spirv }
}

/// Declares ss-restir's nodes into `g`: they read the scene (set 1), write `io.image` and count
/// into `io.stats`; `gi`: ReSTIR GI runs (bounces > 0 and the scene has lights).
pub fn declare(g: &mut GraphBuilder, io: &mut FrameIo, restir: &RestirOptions, gi: bool) {
    let (w, h) = io.size;
    let pixels = w as u64 * h as u64;
    let import_out = Lifetime::Imported { before: Access::None, after: Access::Transfer };
    let mut gbuffer = g.buffer(
        "gbuffer",
        RgBuffer { size: std::mem::size_of::<GPixel>() as u64 * pixels },
        Lifetime::Persistent { history: true },
    );
    let gbuffer_prev = g.history(&gbuffer).expect("the G-buffer keeps history");
    let mut camera = g.buffer(
        "camera",
        RgBuffer { size: std::mem::size_of::<GpuCameraFrame>() as u64 },
        Lifetime::Persistent { history: true },
    );
    let camera_prev = g.history(&camera).expect("the camera keeps history");
    let mut motion = g.buffer("motion", RgBuffer { size: OUTPUTS[0].1 * pixels }, import_out);
    let mut disocclusion =
        g.buffer("disocclusion", RgBuffer { size: OUTPUTS[1].1 * pixels }, import_out);
    let mut irradiance =
        g.buffer("irradiance", RgBuffer { size: 16 * pixels }, Lifetime::Transient);
    let push = [0u8; std::mem::size_of::<FramePush>()];
    let per_pixel = Dispatch::Threads([w, h, 1]);
    let shader = if io.raster.is_some() {
        sh("ss_gbuffer_raster", shaders::SS_GBUFFER_RASTER)
    } else {
        sh("ss_gbuffer", shaders::SS_GBUFFER)
    };
    let mut n = g
        .node("ss gbuffer", shader)
        .phase(SHADING_PHASE)
        .push_constants(&push)
        .write(&mut gbuffer)
        .write(&mut camera)
        .read(&camera_prev)
        .read(&gbuffer_prev)
        .write(&mut motion)
        .write(&mut disocclusion)
        .read_write(&mut io.stats);
    if let Some(raster) = &io.raster {
        n = raster.read_by(n);
    }
    n.external().dispatch(per_pixel);
    if gi {
        let mut reservoirs = g.buffer(
            "reservoirs",
            RgBuffer { size: RESERVOIR_BYTES * pixels },
            Lifetime::Persistent { history: true },
        );
        let reservoirs_prev = g.history(&reservoirs).expect("reservoirs keep history");
        g.node("ss shade", sh("ss_shade", shaders::SS_SHADE))
            .phase(SHADING_PHASE)
            .push_constants(&push)
            .spec(&[("M_CAP", restir.m_cap.max(1))])
            .read(&gbuffer)
            .write(&mut irradiance)
            .read_write(&mut io.stats)
            .read(&motion)
            .read(&disocclusion)
            .write(&mut reservoirs)
            .read(&reservoirs_prev)
            .read(&gbuffer_prev)
            .external()
            .dispatch(per_pixel);
        g.node("ss spatial", sh("ss_spatial", shaders::SS_SPATIAL))
            .phase(SHADING_PHASE)
            .feature(FEATURE_GI)
            .push_constants(&push)
            .read(&gbuffer)
            .read(&reservoirs)
            .read_write(&mut irradiance)
            .read_write(&mut io.stats)
            .external()
            .dispatch(per_pixel);
    } else {
        g.node("ss shade", sh("ss_shade_direct", shaders::SS_SHADE_DIRECT))
            .phase(SHADING_PHASE)
            .push_constants(&push)
            .read(&gbuffer)
            .write(&mut irradiance)
            .read_write(&mut io.stats)
            .external()
            .dispatch(per_pixel);
    }
    g.node("ss resolve", sh("ss_resolve", shaders::SS_RESOLVE))
        .phase(SHADING_PHASE)
        .push_constants(&push)
        .read(&gbuffer)
        .read(&irradiance)
        .write(&mut io.image)
        .dispatch(per_pixel);
    g.output(&motion);
    g.output(&disocclusion);
}

/// Continuous pixel coordinates (centres at +0.5) where `cam` sees world point `x`; None behind
/// the camera or outside the image. Twin of `camera_project` in `gbuffer.glsl`.
pub fn camera_project(cam: &CameraFrame, x: Vec3) -> Option<Vec2> {
    let d = x - cam.origin;
    let z = d.dot(cam.forward);
    if z.is_nan() || z <= 0.0 {
        return None;
    }
    let sx = d.dot(cam.right) / (z * cam.right.dot(cam.right));
    let sy = d.dot(cam.up) / (z * cam.up.dot(cam.up));
    let p = Vec2::new((sx + 1.0) * 0.5 * cam.width as f32, (1.0 - sy) * 0.5 * cam.height as f32);
    (p.x >= 0.0 && p.y >= 0.0 && p.x < cam.width as f32 && p.y < cam.height as f32).then_some(p)
}

/// RTXDI's test of a history pixel for a receiver at `expected_depth` with normal `n`.
pub fn history_matches(prev: &GPixel, expected_depth: f32, n: Vec3) -> bool {
    prev.shaded()
        && (prev.position_depth[3] - expected_depth).abs() <= DEPTH_THRESHOLD * expected_depth
        && prev.normal().dot(n) >= NORMAL_THRESHOLD
}

/// What the reprojection decided for one pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reprojected {
    /// No surface under the pixel.
    Empty,
    /// The history pixel (row-major index) survives the depth and normal test.
    History(u32),
    /// Off screen last frame, or rejected: the pixel is disoccluded.
    Disoccluded,
}

/// CPU twin of the G-buffer pass's reprojection and rejection: each pixel of `current` (the
/// G-buffer of a frame whose instances were at `transforms`) through last frame's transforms
/// `prev_transforms` and camera `prev_cam` into last frame's G-buffer `previous`.
pub fn reproject(
    scene: &Scene,
    transforms: &[Mat4],
    prev_transforms: &[Mat4],
    current: &[GPixel],
    previous: &[GPixel],
    prev_cam: &CameraFrame,
) -> Vec<Reprojected> {
    current
        .iter()
        .map(|g| {
            if !g.covered() {
                return Reprojected::Empty;
            }
            let i = g.instance() as usize;
            let mesh = &scene.meshes[scene.instances[i].mesh as usize];
            let local = mesh.triangles[g.triangle() as usize].map(|v| mesh.positions[v as usize]);
            // The G-buffer keeps the world position, not the barycentrics: recover them.
            let [a, b, c] = local.map(|p| transforms[i].transform_point3(p));
            let (b1, b2) = barycentrics(g.position(), a, b, c);
            let p_prev = prev_transforms[i]
                .transform_point3(local[0] * (1.0 - b1 - b2) + local[1] * b1 + local[2] * b2);
            let Some(q) = camera_project(prev_cam, p_prev) else { return Reprojected::Disoccluded };
            let qi = q.y as u32 * prev_cam.width + q.x as u32;
            if g.shaded()
                && history_matches(
                    &previous[qi as usize],
                    (p_prev - prev_cam.origin).length(),
                    g.normal(),
                )
            {
                Reprojected::History(qi)
            } else {
                Reprojected::Disoccluded
            }
        })
        .collect()
}

/// Barycentric weights (b1, b2) of `p` in triangle (a, b, c), by least squares in its plane.
fn barycentrics(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> (f32, f32) {
    let (e1, e2, d) = (b - a, c - a, p - a);
    let (g11, g12, g22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let det = g11 * g22 - g12 * g12;
    if det.abs() < f32::MIN_POSITIVE {
        return (0.0, 0.0);
    }
    let (r1, r2) = (e1.dot(d), e2.dot(d));
    ((g22 * r1 - g12 * r2) / det, (g11 * r2 - g12 * r1) / det)
}
