//! The scene on the GPU: one BLAS per mesh and one TLAS, with triangles and instances put in
//! Morton order first.
//!
//! Lavapipe's BVH builder splits triangles by index order (ARCHITECTURE §3): shuffled triangles trace
//! ~700× slower than Morton-ordered ones. So each mesh's triangles are sorted by the Morton code of
//! their centroids before the BLAS build, and the permutation is uploaded next to it; shaders map
//! `primitiveIndex` back through it, so every id a shader reports is the mesh's own triangle id.
//!
//! ```no_run
//! use shadel_engine::{accel::{GpuScene, TriangleOrder}, gpu::{GpuConfig, GpuContext}, scene::Scene};
//! let ctx = GpuContext::new(&GpuConfig::from_env()).unwrap();
//! let scene = Scene::load("scenes/cornell.toml").unwrap();
//! let gpu_scene = GpuScene::build(&ctx, &scene, TriangleOrder::Morton).unwrap();
//! assert_eq!(gpu_scene.triangle_count as usize, scene.triangle_count());
//! ```

use ash::vk;
use glam::{Vec3, Vec4Swizzles};
use rand::{seq::SliceRandom, SeedableRng};

use crate::gpu::{Blas, Buffer, GpuContext, GpuError, Tlas, TlasInstance};
use shadel_scene::Scene;

/// The order in which triangles are handed to the BLAS builder.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TriangleOrder {
    /// Sorted by the 30-bit Morton code of the centroid (the default; fastest to trace).
    Morton,
    /// The mesh's own order.
    Mesh,
    /// A random permutation (seeded), to show what ordering costs.
    Shuffled(u64),
}

/// Spreads the low 10 bits of `v` so there are two zero bits between each.
fn spread_bits_10(v: u32) -> u32 {
    let mut x = v & 0x3ff;
    x = (x | (x << 16)) & 0x030000ff;
    x = (x | (x << 8)) & 0x0300f00f;
    x = (x | (x << 4)) & 0x030c30c3;
    x = (x | (x << 2)) & 0x09249249;
    x
}

/// The 30-bit Morton code of `p` quantized to 1024³ cells of the box `[lo, hi]`.
pub fn morton_code(p: Vec3, lo: Vec3, hi: Vec3) -> u32 {
    let extent = (hi - lo).max(Vec3::splat(f32::MIN_POSITIVE));
    let q = ((p - lo) / extent * 1023.0).clamp(Vec3::ZERO, Vec3::splat(1023.0));
    let q = if q.is_finite() { q } else { Vec3::ZERO };
    (spread_bits_10(q.x as u32) << 2)
        | (spread_bits_10(q.y as u32) << 1)
        | spread_bits_10(q.z as u32)
}

/// The permutation that sorts `points` by Morton code (stable for equal codes):
/// `order[k]` is the index of the point that goes to position `k`.
pub fn morton_order(points: &[Vec3]) -> Vec<u32> {
    let (lo, hi) = shadel_scene::bounds(points);
    let mut keyed: Vec<(u32, u32)> =
        points.iter().enumerate().map(|(i, p)| (morton_code(*p, lo, hi), i as u32)).collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// The build order for `n` items with the given centroids.
pub fn triangle_order(centroids: &[Vec3], order: TriangleOrder) -> Vec<u32> {
    match order {
        TriangleOrder::Morton => morton_order(centroids),
        TriangleOrder::Mesh => (0..centroids.len() as u32).collect(),
        TriangleOrder::Shuffled(seed) => {
            let mut p: Vec<u32> = (0..centroids.len() as u32).collect();
            p.shuffle(&mut rand::rngs::SmallRng::seed_from_u64(seed));
            p
        }
    }
}

/// Per-instance data the shaders read, indexed by the TLAS custom index (= scene instance id).
/// Mirrors `InstanceInfo` in `shaders_glsl/include/scene.glsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuInstanceInfo {
    /// Offset of this instance's mesh in the global triangle-permutation buffer.
    pub perm_offset: u32,
    pub mesh: u32,
    /// Triangles the raster draws of it: its mesh's, 0 while it is hidden.
    pub triangle_count: u32,
    /// Its first triangle in the raster draw (the instances' triangles in instance order).
    pub draw_offset: u32,
}

// `InstanceInfo` in scene.glsl: four words, std430.
const _: () = {
    use std::mem::{offset_of, size_of};
    assert!(size_of::<GpuInstanceInfo>() == 16);
    assert!(offset_of!(GpuInstanceInfo, mesh) == 4);
    assert!(offset_of!(GpuInstanceInfo, triangle_count) == 8);
    assert!(offset_of!(GpuInstanceInfo, draw_offset) == 12);
};

/// The scene's acceleration structures and the tables that map GPU ids back to scene ids.
pub struct GpuScene {
    pub blas: Vec<Blas>,
    pub tlas: Tlas,
    /// For each mesh, `perm[offset + k]` = mesh triangle id of the k-th triangle in the BLAS.
    pub triangle_perm: Buffer,
    /// [`GpuInstanceInfo`] per scene instance.
    pub instance_info: Buffer,
    /// The permutation per mesh, as uploaded (for tests and the CPU side).
    pub mesh_perms: Vec<Vec<u32>>,
    /// Where each mesh's permutation starts in `triangle_perm`.
    perm_offsets: Vec<u32>,
    pub triangle_count: u32,
}

impl GpuScene {
    /// Builds every BLAS (triangles in `order`) and the TLAS (instances in Morton order of their
    /// world-space bound centres).
    pub fn build(ctx: &GpuContext, scene: &Scene, order: TriangleOrder) -> Result<Self, GpuError> {
        let mut blas = Vec::with_capacity(scene.meshes.len());
        let mut mesh_perms = Vec::with_capacity(scene.meshes.len());
        let mut perm_offsets = Vec::with_capacity(scene.meshes.len());
        let mut all_perm: Vec<u32> = Vec::new();
        for mesh in &scene.meshes {
            let centroids: Vec<Vec3> =
                (0..mesh.triangles.len()).map(|t| mesh.centroid(t)).collect();
            let perm = triangle_order(&centroids, order);
            let sorted: Vec<[u32; 3]> = perm.iter().map(|&t| mesh.triangles[t as usize]).collect();
            let positions: Vec<[f32; 3]> = mesh.positions.iter().map(|p| p.to_array()).collect();
            blas.push(ctx.build_blas(&format!("BLAS {}", mesh.name), &positions, &sorted)?);
            perm_offsets.push(all_perm.len() as u32);
            all_perm.extend_from_slice(&perm);
            mesh_perms.push(perm);
        }
        let transforms: Vec<glam::Mat4> = scene.instances.iter().map(|i| i.transform).collect();
        let tlas = build_tlas(ctx, scene, &blas, &transforms, &vec![true; transforms.len()])?;
        let infos = instance_infos(scene, &perm_offsets, &vec![true; transforms.len()]);
        let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
        Ok(GpuScene {
            blas,
            tlas,
            triangle_perm: ctx.upload_buffer(
                "triangle permutation",
                storage,
                bytemuck::cast_slice(&all_perm),
            )?,
            instance_info: ctx.upload_buffer(
                "instance info",
                storage,
                bytemuck::cast_slice(&infos),
            )?,
            mesh_perms,
            perm_offsets,
            triangle_count: scene.triangle_count() as u32,
        })
    }
}

/// The TLAS over `scene`'s visible instances placed at `transforms`, instances in Morton order
/// of their world-space bound centres, custom index = scene instance id.
fn build_tlas(
    ctx: &GpuContext,
    scene: &Scene,
    blas: &[Blas],
    transforms: &[glam::Mat4],
    visible: &[bool],
) -> Result<Tlas, GpuError> {
    let centres: Vec<Vec3> = scene
        .instances
        .iter()
        .zip(transforms)
        .map(|(inst, t)| {
            let (lo, hi) = shadel_scene::bounds(&scene.meshes[inst.mesh as usize].positions);
            (*t * ((lo + hi) * 0.5).extend(1.0)).xyz()
        })
        .collect();
    let instances: Vec<TlasInstance> = morton_order(&centres)
        .iter()
        .filter(|&&i| visible[i as usize])
        .map(|&i| {
            let m = transforms[i as usize].transpose(); // rows of the 3×4 matrix
            TlasInstance {
                blas_address: blas[scene.instances[i as usize].mesh as usize].address(),
                transform: [m.x_axis.to_array(), m.y_axis.to_array(), m.z_axis.to_array()],
                custom_index: i,
            }
        })
        .collect();
    ctx.build_tlas("TLAS", &instances)
}

/// The instances' id tables: where each one's mesh starts in the permutation, and its run of the
/// raster draw (empty while hidden; the offsets stay, so draw triangle ids do not move).
fn instance_infos(scene: &Scene, perm_offsets: &[u32], visible: &[bool]) -> Vec<GpuInstanceInfo> {
    // Offsets past u32 only arise where the draw is refused (raster::draw_triangles); traced
    // frames do not read them.
    scene
        .instances
        .iter()
        .zip(scene.triangle_runs())
        .zip(visible)
        .map(|((inst, (first, count)), &shown)| GpuInstanceInfo {
            perm_offset: perm_offsets[inst.mesh as usize],
            mesh: inst.mesh,
            triangle_count: if shown { count as u32 } else { 0 },
            draw_offset: first as u32,
        })
        .collect()
}

impl GpuScene {
    /// Rebuilds the TLAS for new instance transforms over the visible instances (the BLASes and
    /// every id table stay).
    pub fn move_instances(
        &mut self,
        ctx: &GpuContext,
        scene: &Scene,
        transforms: &[glam::Mat4],
        visible: &[bool],
    ) -> Result<(), GpuError> {
        if !visible.iter().any(|&v| v) {
            return Err(GpuError::Invalid(
                "every instance is hidden: at least one must stay visible".into(),
            ));
        }
        self.tlas = build_tlas(ctx, scene, &self.blas, transforms, visible)?;
        // The raster draws no triangles of a hidden instance.
        let infos = instance_infos(scene, &self.perm_offsets, visible);
        ctx.write_buffer(&mut self.instance_info, 0, bytemuck::cast_slice(&infos))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn morton_code_orders_along_z_curve() {
        let lo = Vec3::ZERO;
        let hi = Vec3::ONE;
        assert_eq!(morton_code(lo, lo, hi), 0);
        assert_eq!(morton_code(hi, lo, hi), (1 << 30) - 1);
        // x is the most significant axis of each triple.
        assert!(
            morton_code(Vec3::new(0.6, 0.0, 0.0), lo, hi)
                > morton_code(Vec3::new(0.0, 0.6, 0.6), lo, hi)
        );
        assert_eq!(morton_code(Vec3::splat(f32::NAN), lo, hi), 0);
    }

    #[test]
    fn every_order_is_a_permutation_that_round_trips() {
        let mut rng = rand::rngs::SmallRng::seed_from_u64(7);
        let tris: Vec<[u32; 3]> = (0..5000).map(|_| [rng.gen(), rng.gen(), rng.gen()]).collect();
        let pts: Vec<Vec3> =
            (0..tris.len()).map(|_| Vec3::new(rng.gen(), rng.gen(), rng.gen())).collect();
        for order in [TriangleOrder::Morton, TriangleOrder::Mesh, TriangleOrder::Shuffled(3)] {
            let perm = triangle_order(&pts, order);
            let mut seen = vec![false; tris.len()];
            for &p in &perm {
                assert!(!seen[p as usize], "{order:?}: {p} twice");
                seen[p as usize] = true;
            }
            // Sorted position k holds original triangle perm[k]: mapping back gives the original.
            let sorted: Vec<[u32; 3]> = perm.iter().map(|&t| tris[t as usize]).collect();
            for (k, &orig) in perm.iter().enumerate() {
                assert_eq!(sorted[k], tris[orig as usize]);
            }
        }
        let perm = morton_order(&pts);
        let (lo, hi) = shadel_scene::bounds(&pts);
        let codes: Vec<u32> = perm.iter().map(|&i| morton_code(pts[i as usize], lo, hi)).collect();
        assert!(codes.windows(2).all(|w| w[0] <= w[1]), "Morton order is not sorted");
    }
}
