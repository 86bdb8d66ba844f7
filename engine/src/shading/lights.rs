//! Emissive triangles sampled by power, and the next-event estimator of irradiance.

use glam::{Mat4, Vec3};

use shadel_scene::Scene;

/// Rec.709 luminance.
#[inline]
pub fn luminance(c: Vec3) -> f32 {
    c.dot(Vec3::new(0.2126, 0.7152, 0.0722))
}

/// One emissive triangle as the shaders see it. Mirrors `Light` in `sampling.glsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuLight {
    /// p0.xyz, and the cumulative probability up to and including this light in w.
    pub p0_cdf: [f32; 4],
    /// p1 − p0, and this light's probability (pmf) in w.
    pub e1_pmf: [f32; 4],
    /// p2 − p0, and the area in w.
    pub e2_area: [f32; 4],
    /// Emitted radiance, and 1.0 when double-sided.
    pub le_two_sided: [f32; 4],
}

// `Light` in objects.glsl: four vec4s, std430.
const _: () = {
    use std::mem::{offset_of, size_of};
    assert!(size_of::<GpuLight>() == 64);
    assert!(offset_of!(GpuLight, e1_pmf) == 16);
    assert!(offset_of!(GpuLight, e2_area) == 32);
    assert!(offset_of!(GpuLight, le_two_sided) == 48);
};

/// A sampled point on a light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    pub position: Vec3,
    /// The light's unit normal (counter-clockwise side).
    pub normal: Vec3,
    pub le: Vec3,
    pub two_sided: bool,
    /// Probability density per unit area.
    pub pdf_area: f32,
}

/// Every emissive triangle of a scene (world space) with a CDF by power (luminance × area).
#[derive(Clone, Debug, Default)]
pub struct LightList {
    pub lights: Vec<GpuLight>,
    pub total_power: f32,
    /// For every triangle of every instance (instances in order, each instance's triangles in
    /// mesh order: the flattening of the objects' `tri_offset`), its light index, or
    /// [`NO_LIGHT`] (for MIS: the pdf with which light sampling would have picked a triangle
    /// that a BSDF-sampled ray hit).
    pub triangle_light: Vec<u32>,
    /// The scene's [`super::offset_scale`], for the shadow rays' offsets.
    pub offset_scale: f32,
}

/// Marks a triangle that is not a light in [`LightList::triangle_light`].
pub const NO_LIGHT: u32 = u32::MAX;

/// One next-event sample: the unshadowed contribution, the shadow ray, and the solid-angle pdf
/// with which it was drawn (for MIS).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NeeSample {
    pub contribution: Vec3,
    pub origin: Vec3,
    pub dir: Vec3,
    pub tmax: f32,
    pub pdf: f32,
}

/// The power heuristic's weight of a strategy with pdf `a` against one with pdf `b` (both
/// solid angle). Twin of `mis_power` in `sampling.glsl`.
pub fn mis_power(a: f32, b: f32) -> f32 {
    let (a2, b2) = (a * a, b * b);
    if a2 + b2 > 0.0 && (a2 + b2).is_finite() {
        a2 / (a2 + b2)
    } else if a.is_infinite() {
        1.0
    } else {
        0.0
    }
}

impl LightList {
    /// Collects the emissive triangles of `scene` with instances at `transforms`.
    pub fn build(scene: &Scene, transforms: &[Mat4]) -> Self {
        Self::build_visible(
            scene,
            transforms,
            &vec![true; scene.instances.len()],
            super::offset_scale(scene),
        )
    }

    /// Like [`LightList::build`], leaving out the emitters of instances that are not `visible`,
    /// with the scene's `offset_scale` already known (it is fixed for a renderer's life: the
    /// scene's bounds at frame 0).
    pub fn build_visible(
        scene: &Scene,
        transforms: &[Mat4],
        visible: &[bool],
        offset_scale: f32,
    ) -> Self {
        let mut lights = Vec::new();
        let mut power = Vec::new();
        let mut triangle_light = Vec::with_capacity(scene.triangle_count());
        for ((inst, t), &shown) in scene.instances.iter().zip(transforms).zip(visible) {
            let mesh = &scene.meshes[inst.mesh as usize];
            for (k, tri) in mesh.triangles.iter().enumerate() {
                triangle_light.push(NO_LIGHT);
                let m = &scene.materials[mesh.material[k] as usize];
                if !shown || luminance(m.emission) <= 0.0 || !m.emission.is_finite() {
                    continue;
                }
                let [a, mut b, mut c] = tri.map(|v| t.transform_point3(mesh.positions[v as usize]));
                if super::winding(t) < 0.0 {
                    // A mirroring transform keeps front faces (glTF): the emitting side is
                    // cross(c − a, b − a).
                    std::mem::swap(&mut b, &mut c);
                }
                let area = 0.5 * (b - a).cross(c - a).length();
                if !(area > 0.0 && area.is_finite()) {
                    continue;
                }
                let two = m.double_sided;
                *triangle_light.last_mut().expect("pushed above") = lights.len() as u32;
                power.push(luminance(m.emission) * area * if two { 2.0 } else { 1.0 });
                lights.push(GpuLight {
                    p0_cdf: a.extend(0.0).to_array(),
                    e1_pmf: (b - a).extend(0.0).to_array(),
                    e2_area: (c - a).extend(area).to_array(),
                    le_two_sided: m.emission.extend(if two { 1.0 } else { 0.0 }).to_array(),
                });
            }
        }
        let total: f32 = power.iter().sum();
        let mut acc = 0.0;
        for (l, p) in lights.iter_mut().zip(&power) {
            acc += p / total;
            l.p0_cdf[3] = acc;
            l.e1_pmf[3] = p / total;
        }
        if let Some(last) = lights.last_mut() {
            last.p0_cdf[3] = 1.0;
        }
        LightList { lights, total_power: total, triangle_light, offset_scale }
    }

    /// Picks a light by power with `u0` (binary search of the CDF, as in `sampling.glsl`) and a
    /// uniform point on it with (`u1`, `u2`).
    pub fn sample(&self, u0: f32, u1: f32, u2: f32) -> Option<LightSample> {
        if self.lights.is_empty() {
            return None;
        }
        let (mut lo, mut hi) = (0usize, self.lights.len() - 1);
        while lo < hi {
            let mid = (lo + hi) / 2;
            if u0 < self.lights[mid].p0_cdf[3] {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        let l = &self.lights[lo];
        let su = u1.sqrt();
        let (b1, b2) = (su * (1.0 - u2), su * u2);
        let p0 = Vec3::from_slice(&l.p0_cdf[..3]);
        let e1 = Vec3::from_slice(&l.e1_pmf[..3]);
        let e2 = Vec3::from_slice(&l.e2_area[..3]);
        Some(LightSample {
            position: p0 + b1 * e1 + b2 * e2,
            normal: e1.cross(e2).normalize_or_zero(),
            le: Vec3::from_slice(&l.le_two_sided[..3]),
            two_sided: l.le_two_sided[3] > 0.5,
            pdf_area: l.e1_pmf[3] / l.e2_area[3],
        })
    }

    /// One next-event sample of irradiance at `p` with normal `n`: the unshadowed contribution
    /// and the shadow ray (origin, unit direction, distance) the caller must test.
    pub fn nee(&self, p: Vec3, n: Vec3, u: [f32; 3]) -> Option<NeeSample> {
        let s = self.sample(u[0], u[1], u[2])?;
        let d = s.position - p;
        let dist2 = d.length_squared();
        if dist2.is_nan() || dist2 <= 0.0 {
            return None;
        }
        let dist = dist2.sqrt();
        let w = d / dist;
        let cos_x = n.dot(w);
        let cos_l = -s.normal.dot(w);
        let cos_l = if s.two_sided { cos_l.abs() } else { cos_l };
        if cos_x <= 0.0 || cos_l <= 0.0 || s.pdf_area.is_nan() || s.pdf_area <= 0.0 {
            return None;
        }
        let contribution = s.le * (cos_x * cos_l / (dist2 * s.pdf_area));
        // Both ends offset (twin of `nee_sample` in sampling.glsl).
        let origin = super::offset_ray(p, n, self.offset_scale);
        let target = super::offset_ray(
            s.position,
            if s.normal.dot(w) < 0.0 { s.normal } else { -s.normal },
            self.offset_scale,
        );
        let seg = target - origin;
        let tmax = seg.length();
        if tmax.is_nan() || tmax <= 0.0 {
            return None;
        }
        Some(NeeSample {
            contribution,
            origin,
            dir: seg / tmax,
            tmax,
            pdf: s.pdf_area * dist2 / cos_l,
        })
    }
}

impl LightList {
    /// The solid-angle pdf with which next-event estimation from a point at distance `t` along
    /// unit direction `dir` would have sampled the point on light `light` (a BSDF-sampled ray
    /// that hit it). Twin of `light_pdf` in `sampling.glsl`.
    pub fn pdf_solid(&self, light: u32, dir: Vec3, t: f32) -> f32 {
        let l = &self.lights[light as usize];
        let e1 = Vec3::from_slice(&l.e1_pmf[..3]);
        let e2 = Vec3::from_slice(&l.e2_area[..3]);
        let cos_l = e1.cross(e2).normalize_or_zero().dot(dir).abs();
        if cos_l <= 0.0 {
            return f32::INFINITY;
        }
        l.e1_pmf[3] / l.e2_area[3] * t * t / cos_l
    }
}
