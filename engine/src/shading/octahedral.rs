//! Unit vectors in 32 bits: the octahedral map in two 16-bit snorms, as reservoirs and the
//! scene's vertex and corner normals store them. Mirrors `octahedral.glsl` (tests compare).
//!
//! ```
//! use shadel_engine::shading::octahedral::{oct_decode, oct_encode};
//! let n = glam::Vec3::new(0.3, -0.8, 0.52).normalize();
//! assert!((oct_decode(oct_encode(n)) - n).length() < 1e-4);
//! ```

use glam::{Vec2, Vec3};

fn snorm16(c: f32) -> u32 {
    ((c.clamp(-1.0, 1.0) * 32767.0).round() as i16) as u16 as u32
}

fn unsnorm16(u: u32) -> f32 {
    ((u as u16) as i16 as f32 / 32767.0).clamp(-1.0, 1.0)
}

fn oct_wrap(v: Vec2) -> Vec2 {
    (Vec2::ONE - Vec2::new(v.y.abs(), v.x.abs()))
        * Vec2::new(if v.x >= 0.0 { 1.0 } else { -1.0 }, if v.y >= 0.0 { 1.0 } else { -1.0 })
}

/// Octahedral encoding of a unit vector in two 16-bit snorms (`oct_encode`); the zero vector
/// encodes as +z.
pub fn oct_encode(n: Vec3) -> u32 {
    let n = n / (n.x.abs() + n.y.abs() + n.z.abs() + 1e-30);
    let e = if n.z >= 0.0 { Vec2::new(n.x, n.y) } else { oct_wrap(Vec2::new(n.x, n.y)) };
    snorm16(e.x) | snorm16(e.y) << 16
}

/// Inverse of [`oct_encode`] (`oct_decode`).
pub fn oct_decode(u: u32) -> Vec3 {
    let e = Vec2::new(unsnorm16(u & 0xffff), unsnorm16(u >> 16));
    let mut n = Vec3::new(e.x, e.y, 1.0 - e.x.abs() - e.y.abs());
    if n.z < 0.0 {
        let w = oct_wrap(Vec2::new(n.x, n.y));
        n.x = w.x;
        n.y = w.y;
    }
    n.normalize()
}
