//! Shading normals: made by a smoothing angle where a mesh has none ([`smooth`]), and repaired
//! where a file's are zero or not finite ([`repair`]).
//!
//! Two faces that share an edge are smooth across it when their normals differ by no more than
//! the angle; around a vertex, the faces joined through smooth edges share one normal (their
//! normals weighted by the corner angles), and a vertex whose faces fall into several such fans
//! is split, one copy per fan. Positions are compared exactly, so a mesh unwelded at its UV
//! seams is smoothed across them. An edge with split normals is a crease, which is also what the
//! Htex filter reads (`shadel_htex::texture::edge_cos`).
//!
//! ```
//! use glam::Vec3;
//! use shadel_scene::{normals, Mesh};
//! // Two triangles folded by 20° along the y axis: smooth at 30°, flat at 10°.
//! let (c, s) = (20f32.to_radians().cos(), 20f32.to_radians().sin());
//! let mesh = Mesh {
//!     positions: vec![Vec3::ZERO, Vec3::Y, Vec3::X, Vec3::new(-c, 0.0, -s)],
//!     triangles: vec![[0, 2, 1], [0, 1, 3]],
//!     material: vec![0, 0],
//!     ..Default::default()
//! };
//! let smooth = normals::smooth(&mesh, 30.0);
//! assert_eq!(smooth.positions.len(), 4);
//! let flat = normals::smooth(&mesh, 10.0);
//! assert_eq!(flat.positions.len(), 6); // the shared edge's two vertices split
//! ```

use glam::Vec3;

use crate::hashing::FastMap;
use crate::union_find::DisjointSets;
use crate::Mesh;

/// The smoothing angle, in degrees, for meshes that bring no normals (the scene file's
/// `smooth_angle`, the CLI's `--smooth-angle`); 0 shades them flat. 60° (Unity's importer default)
/// smooths a 12-sided cylinder or sphere (30° between faces) and keeps a box's edges sharp.
pub const DEFAULT_SMOOTH_ANGLE: f32 = 60.0;

/// The smoothing angles accepted, in degrees (a scene file's, [`crate::LoadOptions`]', the
/// CLI's).
pub const SMOOTH_ANGLES: std::ops::RangeInclusive<f32> = 0.0..=180.0;

/// `mesh` with normals made by smoothing across edges whose faces' normals differ by at most
/// `angle_deg` (vertices split where fans meet at a crease). At 0 (or below) the mesh comes back
/// without normals: flat shading needs none. A mesh that has normals keeps them.
pub fn smooth(mesh: &Mesh, angle_deg: f32) -> Mesh {
    if !mesh.normals.is_empty() || angle_deg.is_nan() || angle_deg <= 0.0 {
        return mesh.clone();
    }
    let cos = angle_deg.min(180.0).to_radians().cos();
    let tris = &mesh.triangles;
    let face: Vec<Vec3> = (0..tris.len()).map(|t| mesh.face_normal(t)).collect();
    let position_id = position_ids(&mesh.positions);
    // Corner 3t + k is vertex k of triangle t; corners joined through smooth edges form a fan.
    let mut fans = DisjointSets::new(3 * tris.len());
    let mut first_use: FastMap<(u32, u32), (usize, [u32; 2])> = FastMap::default();
    for (t, tri) in tris.iter().enumerate() {
        for k in 0..3 {
            let (ka, kb) = (k, (k + 1) % 3);
            let (a, b) = (position_id[tri[ka] as usize], position_id[tri[kb] as usize]);
            if a == b {
                continue;
            }
            // The corners at the edge's lower and higher position id.
            let (key, corners) = if a < b {
                ((a, b), [3 * t + ka, 3 * t + kb])
            } else {
                ((b, a), [3 * t + kb, 3 * t + ka])
            };
            let corners = corners.map(|c| c as u32);
            match first_use.entry(key) {
                std::collections::hash_map::Entry::Vacant(e) => {
                    e.insert((t, corners));
                }
                std::collections::hash_map::Entry::Occupied(e) => {
                    let (t0, c0) = *e.get();
                    let (n0, n1) = (face[t0], face[t]);
                    if n0 != Vec3::ZERO && n1 != Vec3::ZERO && n0.dot(n1) >= cos {
                        fans.union(c0[0], corners[0]);
                        fans.union(c0[1], corners[1]);
                    }
                }
            }
        }
    }
    let mut sum = vec![Vec3::ZERO; 3 * tris.len()];
    let root: Vec<u32> = (0..3 * tris.len() as u32).map(|c| fans.find(c)).collect();
    for (t, tri) in tris.iter().enumerate() {
        let p = tri.map(|i| mesh.positions[i as usize]);
        for k in 0..3 {
            sum[root[3 * t + k] as usize] += face[t] * corner_angle(p, k);
        }
    }
    // One output vertex per (input vertex, fan).
    let mut vertex_of: FastMap<(u32, u32), u32> = FastMap::default();
    let mut out = Mesh {
        name: mesh.name.clone(),
        material: mesh.material.clone(),
        triangles: Vec::with_capacity(tris.len()),
        ..Default::default()
    };
    for (t, tri) in tris.iter().enumerate() {
        let mut new = [0u32; 3];
        for k in 0..3 {
            let r = root[3 * t + k];
            new[k] = *vertex_of.entry((tri[k], r)).or_insert_with(|| {
                let v = tri[k] as usize;
                out.positions.push(mesh.positions[v]);
                if !mesh.uvs.is_empty() {
                    out.uvs.push(mesh.uvs[v]);
                }
                let n = sum[r as usize].normalize_or_zero();
                out.normals.push(if n != Vec3::ZERO { n } else { face[t].normalize_or(Vec3::Y) });
                out.positions.len() as u32 - 1
            });
        }
        out.triangles.push(new);
    }
    out
}

/// [`repair`], with a warning naming the file, the element and what the format calls the
/// normals (`vn`, `NORMAL`) when any was replaced.
pub fn repair_with_warning(mesh: &mut Mesh, path: &std::path::Path, element: &str, what: &str) {
    let repaired = repair(mesh);
    if repaired > 0 {
        log::warn!(
            "{}: {element}: {repaired} {what} of zero length or not finite replaced by their faces' normal",
            path.display()
        );
    }
}

/// Normalizes `mesh`'s normals and replaces those of zero length or not finite with the
/// angle-weighted normal of the vertex's faces; returns how many it replaced.
pub fn repair(mesh: &mut Mesh) -> usize {
    let bad: Vec<bool> = mesh
        .normals
        .iter()
        .map(|n| !n.is_finite() || n.normalize_or_zero() == Vec3::ZERO)
        .collect();
    let count = bad.iter().filter(|&&b| b).count();
    if count > 0 {
        let mut sum = vec![Vec3::ZERO; mesh.positions.len()];
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let (p, face) = (tri.map(|i| mesh.positions[i as usize]), mesh.face_normal(t));
            for k in 0..3 {
                sum[tri[k] as usize] += face * corner_angle(p, k);
            }
        }
        for (v, n) in mesh.normals.iter_mut().enumerate() {
            if bad[v] {
                *n = sum[v];
            }
        }
    }
    for n in &mut mesh.normals {
        // A vertex no face reaches keeps some unit vector: validation wants every one unit.
        *n = n.normalize_or(Vec3::Y);
    }
    count
}

/// The interior angle of triangle `p` at corner `k` (0 where an adjacent edge is degenerate).
fn corner_angle(p: [Vec3; 3], k: usize) -> f32 {
    let (a, b) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
    let (a, b) = (a.normalize_or_zero(), b.normalize_or_zero());
    if a == Vec3::ZERO || b == Vec3::ZERO {
        return 0.0;
    }
    a.dot(b).clamp(-1.0, 1.0).acos()
}

/// One id per distinct position (exact bits, −0 as +0), in order of first use.
fn position_ids(positions: &[Vec3]) -> Vec<u32> {
    let mut ids: FastMap<[u32; 3], u32> = FastMap::default();
    positions
        .iter()
        .map(|p| {
            let key = (*p + Vec3::ZERO).to_array().map(f32::to_bits);
            let next = ids.len() as u32;
            *ids.entry(key).or_insert(next)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate;

    #[test]
    fn a_sphere_smooths_to_its_radial_normals() {
        let flat = generate::sphere("s", 6, 12, |_| 1.0);
        let s = smooth(&Mesh { normals: Vec::new(), ..flat.clone() }, 45.0);
        assert_eq!(s.triangles.len(), flat.triangles.len());
        for (p, n) in s.positions.iter().zip(&s.normals) {
            // The fan average of a vertex of a UV sphere tilts from the radius by less than
            // its faces do; the poles' fans are symmetric.
            assert!(p.normalize().dot(*n) > 0.97, "{p} {n}");
        }
    }

    #[test]
    fn a_cube_stays_flat_below_ninety_degrees() {
        let cube = generate::cuboid("c", Vec3::ZERO, Vec3::ONE);
        let cube = Mesh { normals: Vec::new(), ..cube };
        let s = smooth(&cube, 60.0);
        for (t, tri) in s.triangles.iter().enumerate() {
            let f = cube.face_normal(t);
            for &v in tri {
                assert!((s.normals[v as usize] - f).length() < 1e-6);
            }
        }
        // 8 corners × 3 faces each.
        assert_eq!(s.positions.len(), 24);
    }

    #[test]
    fn degenerate_and_huge_valence_stay_finite() {
        // A fan of 10 000 slivers around one vertex plus a zero-area triangle.
        let n = 10_000;
        let mut positions = vec![Vec3::ZERO];
        positions.extend((0..=n).map(|i| {
            let a = i as f32 / n as f32 * std::f32::consts::TAU;
            Vec3::new(a.cos(), a.sin(), 0.0)
        }));
        let mut triangles: Vec<[u32; 3]> = (1..=n as u32).map(|i| [0, i, i + 1]).collect();
        triangles.push([1, 1, 2]);
        let mesh =
            Mesh { material: vec![0; triangles.len()], positions, triangles, ..Default::default() };
        let s = smooth(&mesh, 30.0);
        assert!(s.normals.iter().all(|n| n.is_finite() && (n.length() - 1.0).abs() < 1e-4));
        assert!((s.normals[0] - Vec3::Z).length() < 1e-4);
    }

    #[test]
    fn repair_replaces_zero_normals() {
        let mut mesh = Mesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            triangles: vec![[0, 1, 2]],
            material: vec![0],
            normals: vec![Vec3::ZERO, Vec3::new(0.0, 0.0, 2.0), Vec3::NAN],
            ..Default::default()
        };
        assert_eq!(repair(&mut mesh), 2);
        assert!(mesh.normals.iter().all(|n| (*n - Vec3::Z).length() < 1e-6));
    }
}
