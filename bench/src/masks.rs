//! The method-independent pixel regions every method is scored in: **disoccluded** pixels (the
//! surface under the pixel was not visible in the previous frame: off screen, behind the camera,
//! or hidden by other geometry, decided by a ray from last frame's camera through last frame's
//! scene) and **seams** (the pixel's footprint touches a chart boundary of os-uv's UV
//! parameterization, computed with os-uv's own Rust twins: its mip level and bilinear taps).

use glam::Vec3;
use shadel_engine::os_htex::OsHtexOptions;
use shadel_engine::os_uv::{self, UvLayout};
use shadel_engine::reference::CpuScene;
use shadel_engine::scene::{CameraFrame, Scene};
use shadel_engine::virtual_texture::texel_lod;
use shadel_engine::visibility::VisHit;

/// The world-space point of a hit at the instances' `transforms`.
fn hit_point(scene: &Scene, transforms: &[glam::Mat4], hit: &VisHit) -> Vec3 {
    let inst = &scene.instances[hit.instance as usize];
    let mesh = &scene.meshes[inst.mesh as usize];
    let [a, b, c] = mesh.triangles[hit.triangle as usize].map(|k| mesh.positions[k as usize]);
    transforms[hit.instance as usize].transform_point3(a + hit.b1 * (b - a) + hit.b2 * (c - a))
}

/// Whether world point `p` projects into `cam`'s image (in front of the camera).
fn on_screen(cam: &CameraFrame, p: Vec3) -> bool {
    let d = p - cam.origin;
    let a = d.dot(cam.forward);
    if a.is_nan() || a <= 0.0 {
        return false;
    }
    let sx = d.dot(cam.right) / (cam.right.length_squared() * a);
    let sy = d.dot(cam.up) / (cam.up.length_squared() * a);
    sx.abs() <= 1.0 && sy.abs() <= 1.0
}

/// Disoccluded pixels of `frame` (> 0) of a `w`×`h` render, from the frame's primary hits
/// (`hits`, row by row: the GPU's visibility buffer, or [`primary_hits`]): a covered pixel is
/// disoccluded when its surface point, moved to where its instance was in the previous frame,
/// was off that frame's screen or hidden from its camera. Frame 0 has no previous frame: every
/// covered pixel is disoccluded.
pub fn disocclusion(
    scene: &Scene,
    frame: u32,
    (w, h): (u32, u32),
    hits: &[VisHit],
    previous: &CpuScene,
) -> Vec<bool> {
    if frame == 0 {
        return hits.iter().map(|v| v.is_hit()).collect();
    }
    disocclusion_since(
        scene,
        &scene.at_frame(frame - 1),
        &scene.camera_at(frame - 1).frame(w, h),
        hits,
        previous,
    )
}

/// [`disocclusion`] against any earlier view: the instances at `previous_transforms` (as in
/// `previous`, the CPU scene built at them) seen by `previous_camera` (for an interactive
/// camera that follows no path).
pub fn disocclusion_since(
    scene: &Scene,
    previous_transforms: &[glam::Mat4],
    previous_camera: &CameraFrame,
    hits: &[VisHit],
    previous: &CpuScene,
) -> Vec<bool> {
    let cam = previous_camera;
    hits.iter()
        .map(|v| {
            if !v.is_hit() {
                return false;
            }
            let p = hit_point(scene, previous_transforms, v);
            if !on_screen(cam, p) {
                return true;
            }
            let d = p - cam.origin;
            let dist = d.length();
            // The surface itself lies at `dist`: anything before it (with a relative margin for
            // the intersection's rounding) hid it.
            previous.occluded(cam.origin, d / dist, dist * (1.0 - 1e-4))
        })
        .collect()
}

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
