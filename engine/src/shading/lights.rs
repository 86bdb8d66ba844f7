//! The scene's lights (emissive triangles, suns, point lights and the sky) sampled by power,
//! and the next-event estimator of irradiance.

use glam::{Mat4, Vec3};

use shadel_scene::{EnvMap, Light, Scene};

/// Rec.709 luminance.
#[inline]
pub fn luminance(c: Vec3) -> f32 {
    c.dot(Vec3::new(0.2126, 0.7152, 0.0722))
}

/// One light as the shaders see it. Mirrors `Light` in `objects.glsl`. Its kind is
/// `le_two_sided.w` ([`LightKind`]); the other fields by kind:
///
/// | kind | `p0_cdf.xyz` | `e1_pmf.xyz` | `e2_area` | `le_two_sided.xyz` |
/// |---|---|---|---|---|
/// | triangle | p0 | p1 − p0 | p2 − p0, area | radiance |
/// | sun | unit direction towards it | (cos of the half-angle, 0, 0) | 0, 1 | radiance within the cone |
/// | sky | (map width, height, rotation in radians) or 0 | (1 with a map, 1 sampled by cosine, 0) | 0, 1 | radiance (1 with a map: `EnvTexels` hold it) |
/// | point | position | 0 | 0, 1 | intensity (W/sr) |
/// | spot | position | unit axis it shines along | (cos outer, cos inner, 0), 1 | intensity on the axis |
///
/// `p0_cdf.w` is the cumulative probability up to and including this light, `e1_pmf.w` its
/// probability.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuLight {
    pub p0_cdf: [f32; 4],
    pub e1_pmf: [f32; 4],
    pub e2_area: [f32; 4],
    pub le_two_sided: [f32; 4],
}

/// What a [`GpuLight`] is (its `le_two_sided.w`); `LIGHT_*` in `objects.glsl`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightKind {
    Triangle = 0,
    TwoSidedTriangle = 1,
    Sun = 2,
    Sky = 3,
    Point = 4,
    Spot = 5,
}

impl GpuLight {
    /// Its kind (an unknown code reads as a one-sided triangle, as in the shaders).
    pub fn kind(&self) -> LightKind {
        match (self.le_two_sided[3] + 0.5) as u32 {
            1 => LightKind::TwoSidedTriangle,
            2 => LightKind::Sun,
            3 => LightKind::Sky,
            4 => LightKind::Point,
            5 => LightKind::Spot,
            _ => LightKind::Triangle,
        }
    }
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
    /// The scales of the shadow rays' offsets ([`super::RayOffsets`]).
    pub offsets: super::RayOffsets,
    /// The sky's map, however it is sampled: what rays that leave the scene see. The sky's
    /// [`GpuLight`] says whether it is sampled by importance ([`LightList::importance_map`]).
    pub sky_map: Option<std::sync::Arc<EnvMap>>,
}

/// The length of a shadow ray towards a light at infinity (a sun, the sky): far beyond any
/// scene a float can hold at useful precision. `SHADOW_TO_INFINITY` in `sampling.glsl`.
pub const SHADOW_TO_INFINITY: f32 = 1e30;

/// `x > 0`, false for NaN: the test a sample's pdf, distance or weight must pass.
fn positive(x: f32) -> bool {
    x > 0.0
}

/// A uniform point (`u1`, `u2`) on triangle light `l`. Twin of the triangle branch of
/// `nee_sample` in `sampling.glsl`.
fn triangle_point(l: &GpuLight, u1: f32, u2: f32) -> LightSample {
    let su = u1.sqrt();
    let (b1, b2) = (su * (1.0 - u2), su * u2);
    let p0 = Vec3::from_slice(&l.p0_cdf[..3]);
    let e1 = Vec3::from_slice(&l.e1_pmf[..3]);
    let e2 = Vec3::from_slice(&l.e2_area[..3]);
    LightSample {
        position: p0 + b1 * e1 + b2 * e2,
        normal: e1.cross(e2).normalize_or_zero(),
        le: Vec3::from_slice(&l.le_two_sided[..3]),
        two_sided: l.kind() == LightKind::TwoSidedTriangle,
        pdf_area: l.e1_pmf[3] / l.e2_area[3],
    }
}

/// How much of a spot light's intensity leaves it along unit `w` (from the light): glTF's
/// falloff, the square of a linear ramp from the outer cone's cosine to the inner's. Twin of
/// `spot_falloff` in `sampling.glsl`.
fn spot_falloff(l: &GpuLight, w: Vec3) -> f32 {
    let (cos_outer, cos_inner) = (l.e2_area[0], l.e2_area[1]);
    let cd = Vec3::from_slice(&l.e1_pmf[..3]).dot(w);
    let ramp = ((cd - cos_outer) / (cos_inner - cos_outer).max(1e-3)).clamp(0.0, 1.0);
    ramp * ramp
}

/// A unit direction uniformly distributed in the cone of `cos_max` around unit `axis`.
/// Twin of `cone_direction` in `sampling.glsl`.
pub fn cone_direction(axis: Vec3, cos_max: f32, u1: f32, u2: f32) -> Vec3 {
    // 1 − cos θ and sin² θ without the cancellation of 1 − cos² for a small cone.
    let one_minus = u1 * (1.0 - cos_max);
    let sin2 = (one_minus * (2.0 - one_minus)).max(0.0);
    let (sin, cos) = (sin2.sqrt(), 1.0 - one_minus);
    let phi = std::f32::consts::TAU * u2;
    let (t, b) = axis.any_orthonormal_pair();
    (t * (sin * phi.cos()) + b * (sin * phi.sin()) + axis * cos).normalize_or(axis)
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
            super::RayOffsets::of(scene),
        )
    }

    /// Like [`LightList::build`], leaving out the emitters of instances that are not `visible`,
    /// with the scene's ray offsets already known (they are fixed for a renderer's life: the
    /// scene's bounds at frame 0).
    pub fn build_visible(
        scene: &Scene,
        transforms: &[Mat4],
        visible: &[bool],
        offsets: super::RayOffsets,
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
        // Suns, point lights and the sky, by a power that is comparable with a triangle's
        // radiance × area: what each would deliver onto the scene's bounding sphere, over π.
        let radius = 0.5 * offsets.scene;
        let others = scene.lights.iter().map(|l| match *l {
            Light::Sun { direction, irradiance, angular_diameter_deg } => {
                let cos_max = (0.5 * angular_diameter_deg).to_radians().cos();
                let sin2 = 1.0 - cos_max * cos_max;
                let le = irradiance / (std::f32::consts::PI * sin2);
                let light = GpuLight {
                    p0_cdf: direction.extend(0.0).to_array(),
                    e1_pmf: [cos_max, 0.0, 0.0, 0.0],
                    e2_area: [0.0, 0.0, 0.0, 1.0],
                    le_two_sided: le.extend(LightKind::Sun as u32 as f32).to_array(),
                };
                (light, luminance(irradiance) * radius * radius)
            }
            Light::Point { position, intensity } => {
                let light = GpuLight {
                    p0_cdf: position.extend(0.0).to_array(),
                    e1_pmf: [0.0; 4],
                    e2_area: [0.0, 0.0, 0.0, 1.0],
                    le_two_sided: intensity.extend(LightKind::Point as u32 as f32).to_array(),
                };
                (light, 4.0 * luminance(intensity))
            }
            Light::Spot { position, direction, intensity, inner_angle_deg, outer_angle_deg } => {
                let (cos_outer, cos_inner) =
                    (outer_angle_deg.to_radians().cos(), inner_angle_deg.to_radians().cos());
                let light = GpuLight {
                    p0_cdf: position.extend(0.0).to_array(),
                    e1_pmf: direction.extend(0.0).to_array(),
                    e2_area: [cos_outer, cos_inner, 0.0, 1.0],
                    le_two_sided: intensity.extend(LightKind::Spot as u32 as f32).to_array(),
                };
                // A point light's, for the share of the sphere its cone covers.
                (light, 4.0 * luminance(intensity) * 0.5 * (1.0 - cos_outer))
            }
        });
        let sky = scene.sky.as_ref().map(|s| {
            let light = match &s.map {
                None => GpuLight {
                    p0_cdf: [0.0; 4],
                    e1_pmf: [0.0; 4],
                    e2_area: [0.0, 0.0, 0.0, 1.0],
                    le_two_sided: s.radiance.extend(LightKind::Sky as u32 as f32).to_array(),
                },
                Some(m) => GpuLight {
                    p0_cdf: [m.width as f32, m.height as f32, m.rotate_y_deg.to_radians(), 0.0],
                    e1_pmf: [1.0, if s.cosine_sampling { 1.0 } else { 0.0 }, 0.0, 0.0],
                    e2_area: [0.0, 0.0, 0.0, 1.0],
                    le_two_sided: [1.0, 1.0, 1.0, LightKind::Sky as u32 as f32],
                },
            };
            // With a map, `radiance` is its mean over the sphere.
            (light, std::f32::consts::PI * luminance(s.radiance) * radius * radius)
        });
        let sky_map = scene.sky.as_ref().and_then(|s| s.map.clone());
        for (light, p) in others.chain(sky) {
            if p > 0.0 && p.is_finite() {
                lights.push(light);
                power.push(p);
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
        LightList { lights, total_power: total, triangle_light, offsets, sky_map }
    }

    /// The light `u0` picks by power (binary search of the CDF, as `pick_light` in
    /// `sampling.glsl`); `None` without lights.
    pub fn pick(&self, u0: f32) -> Option<usize> {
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
        Some(lo)
    }

    /// One next-event sample of irradiance at `p` with geometric normal `ng` and shading normal
    /// `n` (on the side the light must be on; a light below either horizon gives nothing): the
    /// unshadowed contribution and the shadow ray (origin, unit direction, distance) the caller
    /// must test. `scale` is the receiver's object's offset scale ([`super::RayOffsets::object`]),
    /// which offsets both ends of the shadow ray.
    ///
    /// A sun, a point light or the sky is sampled by direction (the sun uniformly in its cone,
    /// the sky by cosine around `n`) with a shadow ray to infinity, or to the point. None of
    /// them is ever found by a BSDF-sampled ray, so their samples carry an infinite pdf: full
    /// weight under MIS.
    pub fn nee(&self, p: Vec3, ng: Vec3, n: Vec3, u: [f32; 3], scale: f32) -> Option<NeeSample> {
        let l = &self.lights[self.pick(u[0])?];
        let (le, pmf) = (Vec3::from_slice(&l.le_two_sided[..3]), l.e1_pmf[3]);
        let far = |w: Vec3, contribution: Vec3| {
            let origin = super::offset_ray(p, ng, scale);
            Some(NeeSample {
                contribution,
                origin,
                dir: w,
                tmax: SHADOW_TO_INFINITY,
                pdf: f32::INFINITY,
            })
        };
        match l.kind() {
            LightKind::Triangle | LightKind::TwoSidedTriangle => {}
            LightKind::Sun => {
                let w = cone_direction(Vec3::from_slice(&l.p0_cdf[..3]), l.e1_pmf[0], u[1], u[2]);
                let cos_x = n.dot(w);
                let solid = std::f32::consts::TAU * (1.0 - l.e1_pmf[0]);
                if cos_x <= 0.0 || ng.dot(w) <= 0.0 || !positive(pmf) {
                    return None;
                }
                return far(w, le * (cos_x * solid / pmf));
            }
            LightKind::Sky => {
                if let Some(map) = self.importance_map(l) {
                    // The map by importance mixed half and half with cosine sampling (a smooth
                    // sky is mostly its cosine, a bright spot mostly the map): a finite pdf, MIS
                    // against rays that leave.
                    let w = if u[1] < 0.5 {
                        super::cosine_hemisphere(n, 2.0 * u[1], u[2])
                    } else {
                        map.sample_direction(2.0 * u[1] - 1.0, u[2])
                    };
                    let i = map.texel_of(w);
                    let pdf_dir = Self::sky_mixture_pdf(map, i, n, w);
                    let cos_x = n.dot(w);
                    if cos_x <= 0.0 || ng.dot(w) <= 0.0 || !positive(pmf) || !positive(pdf_dir) {
                        return None;
                    }
                    return Some(NeeSample {
                        contribution: map.texel_radiance(i) * (cos_x / (pmf * pdf_dir)),
                        origin: super::offset_ray(p, ng, scale),
                        dir: w,
                        tmax: SHADOW_TO_INFINITY,
                        pdf: pmf * pdf_dir,
                    });
                }
                let w = super::cosine_hemisphere(n, u[1], u[2]);
                if n.dot(w) <= 0.0 || ng.dot(w) <= 0.0 || !positive(pmf) {
                    return None;
                }
                let le = self.sky_map.as_ref().map_or(le, |m| m.radiance(w));
                return far(w, le * (std::f32::consts::PI / pmf));
            }
            LightKind::Point | LightKind::Spot => {
                let lp = Vec3::from_slice(&l.p0_cdf[..3]);
                let d = lp - p;
                let dist2 = d.length_squared();
                let cos_x = n.dot(d) / dist2.sqrt();
                let le = match l.kind() {
                    LightKind::Spot => le * spot_falloff(l, -d / dist2.sqrt()),
                    _ => le,
                };
                if !positive(dist2)
                    || cos_x <= 0.0
                    || ng.dot(d) <= 0.0
                    || !positive(pmf)
                    || le.max_element() <= 0.0
                {
                    return None;
                }
                let origin = super::offset_ray(p, ng, scale);
                let seg = lp - origin;
                let tmax = seg.length();
                if !positive(tmax) {
                    return None;
                }
                return Some(NeeSample {
                    contribution: le * (cos_x / (dist2 * pmf)),
                    origin,
                    dir: seg / tmax,
                    tmax,
                    pdf: f32::INFINITY,
                });
            }
        }
        let s = triangle_point(l, u[1], u[2]);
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
        if cos_x <= 0.0
            || ng.dot(w) <= 0.0
            || cos_l <= 0.0
            || s.pdf_area.is_nan()
            || s.pdf_area <= 0.0
        {
            return None;
        }
        let contribution = s.le * (cos_x * cos_l / (dist2 * s.pdf_area));
        // Both ends offset (twin of `nee_sample` in sampling.glsl).
        let origin = super::offset_ray(p, ng, scale);
        let target = super::offset_ray(
            s.position,
            if s.normal.dot(w) < 0.0 { s.normal } else { -s.normal },
            scale,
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
    /// The sky's radiance from unit direction `d` (the list keeps the sky last), or zero without
    /// a sky: what a camera ray that leaves the scene sees. Twin of `sky_radiance` in
    /// `sampling.glsl`.
    pub fn sky_radiance(&self, d: Vec3) -> Vec3 {
        match self.lights.last() {
            Some(l) if l.kind() == LightKind::Sky => match &self.sky_map {
                Some(m) => m.radiance(d),
                None => Vec3::from_slice(&l.le_two_sided[..3]),
            },
            _ => Vec3::ZERO,
        }
    }

    /// The sky's map where light `l` is the sky and samples it by importance (`sky_by_importance`
    /// in `sampling.glsl`); `None` for any other light, a constant or a cosine-sampled sky.
    pub fn importance_map(&self, l: &GpuLight) -> Option<&EnvMap> {
        let by_importance = l.kind() == LightKind::Sky && l.e1_pmf[0] > 0.5 && l.e1_pmf[1] < 0.5;
        self.sky_map.as_deref().filter(|_| by_importance)
    }

    /// What a BSDF-sampled ray (solid-angle pdf `pdf_bsdf`) that leaves the scene along `d` from
    /// a vertex with shading normal `n` brings of the sky, under the power heuristic against the
    /// vertex's `nee_samples` next-event samples: only a map sampled by importance is found this
    /// way (a constant or cosine-sampled sky is next-event estimation's alone). Twin of
    /// `sky_escape` in `sampling.glsl`.
    pub fn sky_escape(&self, d: Vec3, n: Vec3, pdf_bsdf: f32, nee_samples: u32) -> Vec3 {
        let Some((l, map)) = self.lights.last().and_then(|l| Some((l, self.importance_map(l)?)))
        else {
            return Vec3::ZERO;
        };
        let i = map.texel_of(d);
        let p_nee = nee_samples as f32 * l.e1_pmf[3] * Self::sky_mixture_pdf(map, i, n, d);
        map.texel_radiance(i) * mis_power(pdf_bsdf, p_nee)
    }

    /// The solid-angle pdf of next-event estimation's direction `d` (looking up texel `i`) on a
    /// map sampled by importance from a receiver with shading normal `n`: half cosine, half the
    /// map. Twin of `sky_mixture_pdf` in `sampling.glsl`.
    pub fn sky_mixture_pdf(map: &EnvMap, i: u32, n: Vec3, d: Vec3) -> f32 {
        0.5 * n.dot(d).max(0.0) / std::f32::consts::PI + 0.5 * map.texel_pdf(i, d)
    }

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
