//! Rasterized primary visibility, the frame's first nodes under [`Primary::Raster`] (the
//! default): `clear raster` zeroes one 64-bit word per pixel and `rasterize` draws every
//! instance's triangles into them (`raster_visibility.vert` / `.frag`), each pixel keeping its
//! nearest fragment as (1/w) << 32 | draw triangle. The methods' first pass (os-htex's and os-uv's
//! prez, ss-restir's G-buffer) then reads each pixel's hit from there (`raster.glsl`) instead of
//! tracing a primary ray: on lavapipe a ray costs the same in every pass, and a primary ray per
//! pixel was a third of all the rays of a frame.
//!
//! The draw's triangles are the instances' in instance order ([`crate::accel::GpuInstanceInfo`]'s
//! `draw_offset`); the barycentrics and distance come from intersecting the pixel's ray with the
//! kept triangle, as the ray query would report them. The CPU twins: [`instance_of`] and
//! [`resolve_hit`].
//!
//! ```
//! use shadel_engine::raster::{instance_of, resolve_hit};
//! // Instances of 4, 0 and 6 triangles: draw triangle 5 is the third one's second.
//! assert_eq!(instance_of(&[0, 4, 4], 5), 2);
//! let ([b1, b2], t) = resolve_hit([0.0, 0.0, -2.0], [1.0, 0.0, -2.0], [0.0, 1.0, -2.0], [0.0; 3], [0.0, 0.0, -1.0]);
//! assert_eq!((b1, b2, t), (0.0, 0.0, 2.0));
//! ```

use glam::Vec3;
use shadel_rg::{BufferDesc as RgBuffer, BufferHandle, Dispatch, GraphBuilder, Lifetime, Shader};

use crate::frame::FramePush;
use crate::render::{FrameIo, OptionsError};
use crate::scene::Scene;
use crate::shaders;

/// How a frame finds each pixel's primary hit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Primary {
    /// Whichever of the two costs less for the scene at the frame's size ([`Primary::resolve`]).
    #[default]
    Auto,
    /// Rasterize the instances (no rays).
    Raster,
    /// One ray query per pixel.
    Ray,
}

/// Pixels per drawn triangle below which [`Primary::Auto`] traces instead of rasterizing. On
/// lavapipe the draw costs about 1 µs per triangle (setup and binning, one thread) and a primary
/// ray 0.2–0.6 µs per pixel: 100 k triangles took 97 ms to draw at 128² against 10 ms of rays.
pub const PIXELS_PER_RASTER_TRIANGLE: u64 = 4;

impl Primary {
    /// The name the CLI, the suites and `stats.json` use.
    pub fn name(self) -> &'static str {
        match self {
            Primary::Auto => "auto",
            Primary::Raster => "raster",
            Primary::Ray => "ray",
        }
    }

    /// The choice for a scene drawing `triangles` triangles into `pixels` pixels: `Auto`
    /// rasterizes when there are at least [`PIXELS_PER_RASTER_TRIANGLE`] pixels per triangle and
    /// traces otherwise; the others stay as they are.
    ///
    /// ```
    /// use shadel_engine::raster::Primary;
    /// assert_eq!(Primary::Auto.resolve(36, 128 * 128), Primary::Raster); // the Cornell box
    /// assert_eq!(Primary::Auto.resolve(100_000, 128 * 128), Primary::Ray); // a scanned bust
    /// assert_eq!(Primary::Raster.resolve(100_000, 128 * 128), Primary::Raster);
    /// ```
    pub fn resolve(self, triangles: u64, pixels: u64) -> Primary {
        match self {
            Primary::Auto if triangles.saturating_mul(PIXELS_PER_RASTER_TRIANGLE) <= pixels => Primary::Raster,
            Primary::Auto => Primary::Ray,
            chosen => chosen,
        }
    }
}

/// Triangles the raster draw would hold: every instance's mesh, hidden ones too.
pub fn scene_triangles(scene: &Scene) -> u64 {
    scene.instances.iter().map(|i| scene.meshes[i.mesh as usize].triangles.len() as u64).sum()
}

/// Triangles of the raster draw: every instance's mesh, hidden instances too (they draw nothing
/// but keep their run, so the draw's triangle ids do not move).
pub fn draw_triangles(scene: &Scene) -> Result<u32, OptionsError> {
    let n = scene_triangles(scene);
    // Three vertices each in one draw, and ids in the visibility word's low 32 bits.
    if 3 * n > u32::MAX as u64 {
        return Err(OptionsError(format!("the scene's instances hold {n} triangles; rasterized visibility draws at most {} (use --primary ray)", u32::MAX / 3)));
    }
    Ok(n as u32)
}

/// Declares `clear raster` and `rasterize` for a `triangles`-triangle draw at the frame's size;
/// returns the visibility words the methods' first pass reads.
pub fn declare(g: &mut GraphBuilder, io: &FrameIo, triangles: u32) -> BufferHandle {
    let (w, h) = io.size;
    let mut hits = g.buffer("raster visibility", RgBuffer { size: 8 * w as u64 * h as u64 }, Lifetime::Transient);
    let push = [0u8; std::mem::size_of::<FramePush>()];
    // A few workgroups, each invocation clearing a strided run (a CPU driver pays per workgroup).
    let groups = (2 * w as u64 * h as u64).div_ceil(64).clamp(1, crate::os_htex::CLEAR_WORKGROUPS as u64) as u32;
    g.node("clear raster", Shader { name: "clear_raster", spirv: shaders::CLEAR_RASTER }).push_constants(&push).write(&mut hits).dispatch(Dispatch::Fixed([groups, 1, 1]));
    g.node("rasterize", Shader { name: "raster_visibility_vert", spirv: shaders::RASTER_VISIBILITY_VERT })
        .push_constants(&push)
        .read_write(&mut hits)
        .external()
        .draw(Shader { name: "raster_visibility_frag", spirv: shaders::RASTER_VISIBILITY_FRAG }, 3 * triangles, [w, h]);
    hits
}

/// Twin of `raster_instance` (raster.glsl): the instance whose run of the draw holds draw
/// triangle `g`, given each instance's first draw triangle (non-decreasing).
pub fn instance_of(draw_offsets: &[u32], g: u32) -> usize {
    let (mut lo, mut hi) = (0usize, draw_offsets.len());
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if draw_offsets[mid] <= g {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// Twin of `raster_resolve` (raster.glsl): the barycentrics (of the second and third corner)
/// and distance a ray query would report for the ray `o + t·dir` (unit `dir`) on triangle
/// (a, b, c), clamped into the triangle; the centroid for a triangle seen edge-on.
pub fn resolve_hit(a: [f32; 3], b: [f32; 3], c: [f32; 3], o: [f32; 3], dir: [f32; 3]) -> ([f32; 2], f32) {
    let (a, b, c, o, dir) = (Vec3::from(a), Vec3::from(b), Vec3::from(c), Vec3::from(o), Vec3::from(dir));
    let (e1, e2, s) = (b - a, c - a, o - a);
    let (p, q) = (dir.cross(e2), s.cross(e1));
    let inv = 1.0 / e1.dot(p);
    let (mut u, mut v, mut t) = (s.dot(p) * inv, dir.dot(q) * inv, e2.dot(q) * inv);
    if !(u.is_finite() && v.is_finite() && t.is_finite()) {
        (u, v) = (1.0 / 3.0, 1.0 / 3.0);
        t = ((a + b + c) / 3.0 - o).length();
    }
    let (u, v) = (u.max(0.0), v.max(0.0));
    let sum = u + v;
    let bary = if sum > 1.0 { [u / sum, v / sum] } else { [u, v] };
    (bary, t)
}
