//! Procedural meshes for the repository's own scenes and tests.

use std::f32::consts::PI;

use glam::Vec3;
use serde::Deserialize;

use super::Mesh;

/// A named generator with its parameters, as written in a scene file
/// (`generator = { kind = "blob", resolution = 224 }`).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Generator {
    /// A UV sphere of radius 1 with `resolution` rings and 2·`resolution` segments.
    Sphere { resolution: u32 },
    /// A sphere displaced by smooth bumps: 2·resolution² triangles (224 → 100 352).
    Blob { resolution: u32 },
    /// A square in the xz plane, facing +y, side 2, `resolution`² quads.
    Plane { resolution: u32 },
}

impl Generator {
    /// Builds the mesh, or says why the parameters are out of range.
    pub fn generate(&self) -> Result<Mesh, String> {
        let check = |r: u32, min: u32| {
            if r < min || r > 4096 {
                Err(format!("resolution {r} is not within {min}..=4096"))
            } else {
                Ok(())
            }
        };
        match *self {
            Generator::Sphere { resolution } => {
                check(resolution, 2)?;
                Ok(sphere("sphere", resolution, 2 * resolution, |_| 1.0))
            }
            Generator::Blob { resolution } => {
                check(resolution, 3)?;
                Ok(blob(resolution))
            }
            Generator::Plane { resolution } => {
                check(resolution, 1)?;
                Ok(plane(resolution))
            }
        }
    }
}

/// A lat-long sphere with radius `radius(direction)`; poles are fans, so there are
/// 2·segments·(rings−1) triangles.
pub fn sphere(name: &str, rings: u32, segments: u32, radius: impl Fn(Vec3) -> f32) -> Mesh {
    let mut positions = vec![Vec3::Y * radius(Vec3::Y)];
    for r in 1..rings {
        let theta = PI * r as f32 / rings as f32;
        for s in 0..segments {
            let phi = 2.0 * PI * s as f32 / segments as f32;
            let d = Vec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin());
            positions.push(d * radius(d));
        }
    }
    positions.push(Vec3::NEG_Y * radius(Vec3::NEG_Y));
    let south = positions.len() as u32 - 1;
    let ring = |r: u32, s: u32| 1 + (r - 1) * segments + (s % segments);
    let mut triangles = Vec::new();
    for s in 0..segments {
        triangles.push([0, ring(1, s), ring(1, s + 1)]);
    }
    for r in 1..rings - 1 {
        for s in 0..segments {
            let (a, b, c, d) = (ring(r, s), ring(r, s + 1), ring(r + 1, s), ring(r + 1, s + 1));
            triangles.push([a, c, d]);
            triangles.push([a, d, b]);
        }
    }
    for s in 0..segments {
        triangles.push([south, ring(rings - 1, s + 1), ring(rings - 1, s)]);
    }
    Mesh { name: name.into(), material: vec![0; triangles.len()], positions, triangles }
}

/// A bumpy sphere with about 2·resolution² triangles: many small triangles at varying depth,
/// for ray-throughput tests.
pub fn blob(resolution: u32) -> Mesh {
    let segments = resolution;
    // 2·segments·(rings−1) ≈ 2·resolution² triangles.
    let rings = resolution + 1;
    sphere("blob", rings, segments, |d| 1.0 + 0.08 * (7.0 * d.x).sin() * (5.0 * d.y).cos() * (6.0 * d.z + 1.0).sin())
}

/// A square [−1, 1]² in the xz plane at y = 0, facing +y.
pub fn plane(resolution: u32) -> Mesh {
    let n = resolution + 1;
    let mut positions = Vec::with_capacity((n * n) as usize);
    for j in 0..n {
        for i in 0..n {
            let f = |k: u32| 2.0 * k as f32 / resolution as f32 - 1.0;
            positions.push(Vec3::new(f(i), 0.0, f(j)));
        }
    }
    let mut triangles = Vec::new();
    for j in 0..resolution {
        for i in 0..resolution {
            let v = |a: u32, b: u32| b * n + a;
            triangles.push([v(i, j), v(i, j + 1), v(i + 1, j + 1)]);
            triangles.push([v(i, j), v(i + 1, j + 1), v(i + 1, j)]);
        }
    }
    Mesh { name: "plane".into(), material: vec![0; triangles.len()], positions, triangles }
}
