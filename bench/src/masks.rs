//! The method-independent pixel regions every method is scored in: **disoccluded** pixels (the
//! surface under the pixel was not visible in the previous frame: off screen, behind the camera,
//! or hidden by other geometry, decided by a ray from last frame's camera through last frame's
//! scene) and **seams** (the pixel's footprint touches a chart boundary of os-uv's UV
//! parameterization, computed with os-uv's own Rust twins: its mip level and bilinear taps).

use shadel_engine::object_space::OsHtexOptions;
use shadel_engine::os_uv::{self, UvLayout};
use shadel_engine::reference::CpuScene;
use shadel_engine::scene::Scene;
use shadel_engine::virtual_texture::texel_lod;
use shadel_engine::visibility::VisHit;

pub use shadel_engine::reference::{disocclusion, disocclusion_since};

/// The primary hits of `frame` traced on the CPU (the twin of the GPU visibility buffer).
pub fn primary_hits(scene: &Scene, frame: u32, (w, h): (u32, u32), cpu: &CpuScene) -> Vec<VisHit> {
    shadel_engine::reference::trace_visibility(cpu, &scene.camera_at(frame).frame(w, h), [0.0, 0.0])
}

/// Seam pixels of `frame`: the covered pixels whose os-uv gather footprint (its mip level from
/// the pixel's ray differentials with `vt`'s lod bias, anisotropy and level rule) touches
/// anything but chart texels of the pixel's own chart.
pub fn seams(
    scene: &Scene,
    layout: &UvLayout,
    frame: u32,
    size: (u32, u32),
    hits: &[VisHit],
    vt: &OsHtexOptions,
) -> Vec<bool> {
    seam_footprints(scene, layout, frame, size, hits, vt)
        .iter()
        .map(|s| s.is_some_and(|(seam, _)| seam))
        .collect()
}

/// Per pixel: whether its footprint touches a seam, and its os-uv mip level (None: no hit).
pub fn seam_footprints(
    scene: &Scene,
    layout: &UvLayout,
    frame: u32,
    (w, h): (u32, u32),
    hits: &[VisHit],
    vt: &OsHtexOptions,
) -> Vec<Option<(bool, f32)>> {
    let transforms = scene.at_frame(frame);
    let cam = scene.camera_at(frame).frame(w, h);
    let dir_at = |px: f32, py: f32| {
        (cam.forward
            + (2.0 * px / w as f32 - 1.0) * cam.right
            + (1.0 - 2.0 * py / h as f32) * cam.up)
            .normalize()
    };
    hits.iter()
        .enumerate()
        .map(|(i, v)| {
            if !v.is_hit() {
                return None;
            }
            let inst = &scene.instances[v.instance as usize];
            let mesh = &scene.meshes[inst.mesh as usize];
            let o = &layout.objects[v.instance as usize];
            let t = transforms[v.instance as usize];
            let tri = mesh.triangles[v.triangle as usize]
                .map(|k| t.transform_point3(mesh.positions[k as usize]));
            let (x, y) = ((i as u32 % w) as f32 + 0.5, (i as u32 / w) as f32 + 0.5);
            let d = dir_at(x, y);
            let lod = os_uv::pixel_lod(
                tri,
                o.atlas.triangle_uv[v.triangle as usize],
                cam.origin,
                cam.origin + d * v.t,
                [dir_at(x + 1.0, y), dir_at(x, y + 1.0)],
                o.levels(),
                vt.max_anisotropy,
            ) + vt.lod_bias;
            let lod = texel_lod(lod, vt.trilinear);
            Some((os_uv::touches_seam(o, v.triangle, v.b1, v.b2, lod), lod))
        })
        .collect()
}
