//! Procedural meshes for the repository's own scenes and tests.

use std::f32::consts::PI;

use glam::{Mat4, Vec3};
use serde::Deserialize;

use super::{Material, Mesh};

/// One object a generator makes: a mesh, its own material (or None: the scene object's), and
/// its placement relative to the scene object.
#[derive(Clone, Debug)]
pub struct GeneratedObject {
    pub mesh: Mesh,
    pub material: Option<Material>,
    pub transform: Mat4,
}

impl GeneratedObject {
    fn plain(mesh: Mesh) -> Self {
        GeneratedObject { mesh, material: None, transform: Mat4::IDENTITY }
    }
}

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
    /// A torus around +y: ring radius 1, tube radius `minor`, `resolution` × 2·`resolution` quads.
    Torus { resolution: u32, minor: f32 },
    /// An axis-aligned box [−1, 1]³ (12 triangles, outward).
    Cube,
    /// The Cornell box of ARCHITECTURE §7 (McGuire's CornellBox-Original numbers, light included).
    CornellBox,
    /// A table with plates, cups and fruit (several objects, as in Li & Guo's Figure 1).
    TableSet,
}

impl Generator {
    /// Builds the objects, or says why the parameters are out of range.
    pub fn generate(&self) -> Result<Vec<GeneratedObject>, String> {
        Ok(match *self {
            Generator::CornellBox => cornell_box(),
            Generator::TableSet => table_set(),
            _ => vec![GeneratedObject::plain(self.generate_mesh()?)],
        })
    }

    /// Builds the mesh of a single-mesh generator.
    fn generate_mesh(&self) -> Result<Mesh, String> {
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
            Generator::Torus { resolution, minor } => {
                check(resolution, 3)?;
                if !(minor > 0.0 && minor < 1.0) {
                    return Err(format!("minor radius {minor} is not within (0, 1)"));
                }
                Ok(torus(resolution, 2 * resolution, minor))
            }
            Generator::Cube => Ok(cuboid("cube", Vec3::splat(-1.0), Vec3::ONE)),
            Generator::CornellBox | Generator::TableSet => Err("makes several objects".into()),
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
    Mesh {
        name: name.into(),
        material: vec![0; triangles.len()],
        positions,
        triangles,
        uvs: Vec::new(),
        normals: Vec::new(),
    }
}

/// A bumpy sphere with about 2·resolution² triangles: many small triangles at varying depth,
/// for ray-throughput tests.
pub fn blob(resolution: u32) -> Mesh {
    let segments = resolution;
    // 2·segments·(rings−1) ≈ 2·resolution² triangles.
    let rings = resolution + 1;
    sphere("blob", rings, segments, |d| {
        1.0 + 0.08 * (7.0 * d.x).sin() * (5.0 * d.y).cos() * (6.0 * d.z + 1.0).sin()
    })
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
    Mesh {
        name: "plane".into(),
        material: vec![0; triangles.len()],
        positions,
        triangles,
        uvs: Vec::new(),
        normals: Vec::new(),
    }
}

/// A torus around +y with ring radius 1 and tube radius `minor`.
pub fn torus(rings: u32, segments: u32, minor: f32) -> Mesh {
    let mut positions = Vec::with_capacity((rings * segments) as usize);
    for s in 0..segments {
        let phi = 2.0 * PI * s as f32 / segments as f32;
        for r in 0..rings {
            let theta = 2.0 * PI * r as f32 / rings as f32;
            let radial = 1.0 + minor * theta.cos();
            positions.push(Vec3::new(radial * phi.cos(), minor * theta.sin(), -radial * phi.sin()));
        }
    }
    let v = |s: u32, r: u32| (s % segments) * rings + (r % rings);
    let mut triangles = Vec::with_capacity((2 * rings * segments) as usize);
    for s in 0..segments {
        for r in 0..rings {
            let (a, b, c, d) = (v(s, r), v(s + 1, r), v(s, r + 1), v(s + 1, r + 1));
            triangles.push([a, b, d]);
            triangles.push([a, d, c]);
        }
    }
    Mesh {
        name: "torus".into(),
        material: vec![0; triangles.len()],
        positions,
        triangles,
        uvs: Vec::new(),
        normals: Vec::new(),
    }
}

/// An axis-aligned box from `lo` to `hi`, faces outward, 8 shared vertices.
pub fn cuboid(name: &str, lo: Vec3, hi: Vec3) -> Mesh {
    let positions: Vec<Vec3> = (0..8)
        .map(|i| {
            Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        })
        .collect();
    // Quads (counter-clockwise seen from outside): −x, +x, −y, +y, −z, +z.
    let quads =
        [[0, 4, 6, 2], [1, 3, 7, 5], [0, 1, 5, 4], [2, 6, 7, 3], [0, 2, 3, 1], [4, 5, 7, 6]];
    let triangles: Vec<[u32; 3]> =
        quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
    Mesh {
        name: name.into(),
        material: vec![0; triangles.len()],
        positions,
        triangles,
        uvs: Vec::new(),
        normals: Vec::new(),
    }
}

/// A closed cylinder along +y from y = 0 to `height`, radius `radius`, with an optional open top
/// (cups).
pub fn cylinder(name: &str, segments: u32, radius: f32, height: f32, open_top: bool) -> Mesh {
    let mut positions = vec![Vec3::ZERO, Vec3::new(0.0, height, 0.0)];
    for s in 0..segments {
        let a = 2.0 * PI * s as f32 / segments as f32;
        let (x, z) = (radius * a.cos(), -radius * a.sin());
        positions.push(Vec3::new(x, 0.0, z));
        positions.push(Vec3::new(x, height, z));
    }
    let lo = |s: u32| 2 + 2 * (s % segments);
    let hi = |s: u32| 3 + 2 * (s % segments);
    let mut triangles = Vec::new();
    for s in 0..segments {
        triangles.push([0, lo(s + 1), lo(s)]);
        triangles.push([lo(s), lo(s + 1), hi(s + 1)]);
        triangles.push([lo(s), hi(s + 1), hi(s)]);
        if !open_top {
            triangles.push([1, hi(s), hi(s + 1)]);
        }
    }
    Mesh {
        name: name.into(),
        material: vec![0; triangles.len()],
        positions,
        triangles,
        uvs: Vec::new(),
        normals: Vec::new(),
    }
}

/// A closed prism over a convex footprint in the xz plane, from y = 0 to `height`, outward.
pub fn prism(name: &str, footprint: [[f32; 2]; 4], height: f32) -> Mesh {
    let mut f: Vec<[f32; 2]> = footprint.to_vec();
    // Counter-clockwise seen from +y: (x, z) turning towards −z.
    let area: f32 = (0..4).map(|k| f[k][0] * f[(k + 1) % 4][1] - f[(k + 1) % 4][0] * f[k][1]).sum();
    if area > 0.0 {
        f.reverse();
    }
    let mut positions: Vec<Vec3> = f.iter().map(|p| Vec3::new(p[0], 0.0, p[1])).collect();
    positions.extend(f.iter().map(|p| Vec3::new(p[0], height, p[1])));
    let mut triangles = vec![[4, 5, 6], [4, 6, 7], [0, 2, 1], [0, 3, 2]];
    for k in 0..4u32 {
        let n = (k + 1) % 4;
        triangles.push([k, n, 4 + n]);
        triangles.push([k, 4 + n, 4 + k]);
    }
    Mesh {
        name: name.into(),
        material: vec![0; triangles.len()],
        positions,
        triangles,
        uvs: Vec::new(),
        normals: Vec::new(),
    }
}

fn quad_mesh(name: &str, corners: [[f32; 3]; 4]) -> Mesh {
    Mesh {
        name: name.into(),
        positions: corners.iter().map(|c| Vec3::from(*c)).collect(),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        material: vec![0; 2],
        uvs: Vec::new(),
        normals: Vec::new(),
    }
}

fn lambert(name: &str, rgb: [f32; 3]) -> Material {
    Material { name: name.into(), base_color: Vec3::from(rgb), ..Default::default() }
}

/// The Cornell box: McGuire's CornellBox-Original geometry (public domain), one object per part.
pub fn cornell_box() -> Vec<GeneratedObject> {
    let white = [0.725, 0.71, 0.68];
    let mut out = vec![
        (
            "floor",
            [[-1.01, 0.0, 0.99], [1.0, 0.0, 0.99], [1.0, 0.0, -1.04], [-0.99, 0.0, -1.04]],
            lambert("floor", white),
        ),
        (
            "ceiling",
            [[-1.02, 1.99, 0.99], [-1.02, 1.99, -1.04], [1.0, 1.99, -1.04], [1.0, 1.99, 0.99]],
            lambert("ceiling", white),
        ),
        (
            "backWall",
            [[-0.99, 0.0, -1.04], [1.0, 0.0, -1.04], [1.0, 1.99, -1.04], [-1.02, 1.99, -1.04]],
            lambert("backWall", white),
        ),
        (
            "rightWall",
            [[1.0, 0.0, -1.04], [1.0, 0.0, 0.99], [1.0, 1.99, 0.99], [1.0, 1.99, -1.04]],
            lambert("rightWall", [0.14, 0.45, 0.091]),
        ),
        (
            "leftWall",
            [[-1.01, 0.0, 0.99], [-0.99, 0.0, -1.04], [-1.02, 1.99, -1.04], [-1.02, 1.99, 0.99]],
            lambert("leftWall", [0.63, 0.065, 0.05]),
        ),
        (
            "light",
            [[-0.24, 1.98, 0.16], [-0.24, 1.98, -0.22], [0.23, 1.98, -0.22], [0.23, 1.98, 0.16]],
            Material {
                emission: Vec3::new(17.0, 12.0, 4.0),
                ..lambert("light", [0.78, 0.78, 0.78])
            },
        ),
    ]
    .into_iter()
    .map(|(n, c, m)| GeneratedObject {
        mesh: quad_mesh(n, c),
        material: Some(m),
        transform: Mat4::IDENTITY,
    })
    .collect::<Vec<_>>();
    // The boxes: prisms over the OBJ's footprints.
    let short = [[0.53, 0.75], [0.70, 0.17], [0.13, 0.0], [-0.05, 0.57]];
    let tall = [[-0.53, 0.09], [0.04, -0.09], [-0.14, -0.67], [-0.71, -0.49]];
    for (name, footprint, height) in [("shortBox", short, 0.6), ("tallBox", tall, 1.2)] {
        out.push(GeneratedObject {
            mesh: prism(name, footprint, height),
            material: Some(lambert(name, white)),
            transform: Mat4::IDENTITY,
        });
    }
    out
}

/// A table with two plates, two cups and three pieces of fruit.
pub fn table_set() -> Vec<GeneratedObject> {
    let mut out = Vec::new();
    let mut add = |mesh: Mesh, rgb: [f32; 3], t: Mat4| {
        let m = lambert(&mesh.name.clone(), rgb);
        out.push(GeneratedObject { mesh, material: Some(m), transform: t });
    };
    add(
        cuboid("tabletop", Vec3::new(-1.2, -0.05, -0.8), Vec3::new(1.2, 0.0, 0.8)),
        [0.55, 0.35, 0.2],
        Mat4::IDENTITY,
    );
    for (k, x) in [-0.55f32, 0.55].into_iter().enumerate() {
        add(
            cylinder(&format!("plate{k}"), 48, 0.32, 0.03, false),
            [0.9, 0.9, 0.88],
            Mat4::from_translation(Vec3::new(x, 0.0, 0.1)),
        );
        add(
            cylinder(&format!("cup{k}"), 32, 0.09, 0.2, true),
            [0.2, 0.35, 0.7],
            Mat4::from_translation(Vec3::new(x + 0.38, 0.0, -0.35)),
        );
    }
    let fruit = [
        ([-0.6, 0.13, 0.1], 0.1, [0.85, 0.15, 0.1]),
        ([0.5, 0.12, 0.05], 0.09, [0.95, 0.6, 0.1]),
        ([0.65, 0.11, 0.2], 0.08, [0.4, 0.75, 0.15]),
    ];
    for (k, (c, r, rgb)) in fruit.into_iter().enumerate() {
        add(
            sphere(&format!("fruit{k}"), 16, 32, |_| 1.0),
            rgb,
            Mat4::from_translation(Vec3::from(c) + Vec3::new(0.0, 0.03, 0.0))
                * Mat4::from_scale(Vec3::splat(r)),
        );
    }
    out
}
