//! os-uv: the UV-atlas object-space baseline (shading in conventional lightmap atlases, in the
//! manner of Baker & Jarzynski's object-space shading). It runs os-htex's frame — clear → prez →
//! allocate → remap → shade → spatial → gather, the same page table, binned allocator,
//! persistent layer, shading and ReSTIR GI code ([`crate::object_space::declare`] with
//! [`crate::object_space::Surface::Uv`]) — on a different parameterization: each instance's UV atlas
//! ([`layout`]), where prez marks and gather filters bilinear/trilinear taps in UV, and spatial
//! reuse takes neighbours at random offsets in UV. Across a chart seam those taps and neighbours
//! land wherever the atlas put them; the gather's seam mask marks the pixels where that happens.
//!
//! The functions here are the CPU twins of `shaders_glsl/include/uv_surface.glsl` and the
//! `_uv` kernel variants.
//!
//! ```
//! use shadel_engine::{render::{Method, RenderOptions, RenderPlan}, scene::Scene};
//! let scene = Scene::load(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/cornell.toml")).unwrap();
//! let options = RenderOptions::for_scene(&scene, Method::OsUv);
//! let plan = RenderPlan::new(&scene, &options).unwrap();
//! let compiled = plan.compile().unwrap();
//! assert!(compiled.runs("prez") && compiled.runs("spatial"));
//! ```

pub use shadel_uv::layout;

use glam::{Vec2, Vec3};

pub use layout::{UvLayout, UvLayoutError, UvLayoutOptions, UvObject, UvSummary};

use crate::object_space::{features_for, PoolPlan, Surface, VtFrame};
pub use crate::options::OsUvOptions;
use crate::options::{OptionsError, OsHtexOptions};
use shadel_htex::texture::filter_levels;
use shadel_htex::virtual_texture::{used_groups, VtGeometry};
use shadel_scene::Scene;
use shadel_uv::charts::{TABLE_EMPTY, TABLE_GUTTER};

/// Everything os-uv decides before touching the GPU.
#[derive(Clone)]
pub struct Plan {
    pub layout: UvLayout,
    pub vt: VtGeometry,
    /// The persistent layer, the pool's first capacity (the renderer's may follow the
    /// request after) and the slots of the atlas fully resident.
    pub pool: PoolPlan,
    pub gi: bool,
}

impl Plan {
    /// Takes (or builds, at the density of the Htex layout os-htex would use) the UV layout and
    /// sizes the pool as os-htex does.
    pub fn new(
        scene: &Scene,
        vt_options: &OsHtexOptions,
        options: &OsUvOptions,
        (width, height): (u32, u32),
        gi: bool,
    ) -> Result<Self, OptionsError> {
        let err = |e: String| OptionsError(format!("os-uv: {e}"));
        let layout = match &options.layout {
            Some(l) => l.clone(),
            None => {
                let htex = htex_layout_for(scene, vt_options).map_err(err)?;
                let opts = UvLayoutOptions {
                    source: options.source,
                    gutter: options.gutter(),
                    virtual_extent: vt_options.virtual_extent,
                };
                UvLayout::build(scene, &htex, &opts, |_, _| {}).map_err(|e| err(error_chain(&e)))?
            }
        };
        layout.check_scene(scene).map_err(err)?;
        let vt = layout.vt();
        let pool = PoolPlan::new(&layout.vt_rects(), &vt, vt_options, (width, height), "os-uv")?;
        Ok(Plan { layout, vt, pool, gi })
    }

    /// The frame this plan declares (os-htex's nodes with the UV kernels).
    pub fn frame(&self) -> VtFrame {
        VtFrame {
            vt: self.vt,
            groups: used_groups(&self.layout.vt_rects(), &self.vt),
            capacity: self.pool.capacity,
            persistent_shadels: self.pool.persistent.iter().map(|m| m.count_ones()).sum(),
            gi: self.gi,
            denoise: false,
            surface: Surface::Uv,
        }
    }

    /// Bytes a fully resident atlas (every level of every object) would take at the pool's 16 B
    /// per texel.
    pub fn resident_bytes(&self) -> u64 {
        self.layout.table_texels() * 16
    }

    /// Lights, GI, and the remap rounds where a frame can overflow the pool.
    pub fn features(&self, lights: usize) -> Vec<String> {
        features_for(self.pool.can_overflow(), lights, self.gi)
    }
}

/// An error and its sources, joined by ": " (an [`OptionsError`] is one string).
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        s = format!("{s}: {c}");
        cause = c.source();
    }
    s
}

/// The Htex layout whose density os-uv matches: the one os-htex would use with `options`.
pub fn htex_layout_for(
    scene: &Scene,
    options: &OsHtexOptions,
) -> Result<shadel_htex::BakedLayout, String> {
    options.layout_for(scene).map_err(|e| e.to_string())
}

/// The mip level of a pixel (prez's `uv_pixel_lod`): the footprint of the rays through the
/// neighbouring pixels on the hit triangle's plane, in barycentrics by least squares, mapped to
/// level-0 texels by the triangle's UVs; log2 of max(major / `max_anisotropy`, minor).
/// Degenerate cases give `levels` (the coarsest).
pub fn pixel_lod(
    triangle: [Vec3; 3],
    uv: [Vec2; 3],
    origin: Vec3,
    hit: Vec3,
    neighbours: [Vec3; 2],
    levels: u32,
    max_anisotropy: f32,
) -> f32 {
    let [a, b, c] = triangle;
    let (e1, e2) = (b - a, c - a);
    let n = e1.cross(e2);
    let (g11, g12, g22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let det = g11 * g22 - g12 * g12;
    let (t1, t2) = (uv[1] - uv[0], uv[2] - uv[0]);
    let (mut major, mut minor) = (0.0f32, f32::INFINITY);
    for d in neighbours {
        let dn = d.dot(n);
        if dn.abs() < 1e-30 {
            return levels as f32;
        }
        let dp = origin + d * ((hit - origin).dot(n) / dn) - hit;
        let r = Vec2::new(e1.dot(dp), e2.dot(dp));
        let db = if det > 0.0 {
            Vec2::new(g22 * r.x - g12 * r.y, g11 * r.y - g12 * r.x) / det
        } else {
            Vec2::splat(1e30)
        };
        let l = (db.x * t1 + db.y * t2).length();
        major = major.max(l);
        minor = minor.min(l);
    }
    let texels = (major / max_anisotropy.max(1.0)).max(minor);
    if texels.is_nan() || texels > 1e30 {
        levels as f32
    } else {
        texels.max(1e-8).log2()
    }
}

/// One bilinear tap: texel within its level and weight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tap {
    pub texel: [u32; 2],
    pub weight: f32,
}

/// The bilinear taps at `level` of level-0 texel position `p0` on a triangle of chart `chart`
/// (`uv_bilinear_taps`): taps of positive weight with a surface point; whether the footprint
/// touches anything but chart texels of `chart`.
pub fn bilinear_taps(object: &UvObject, level: u32, p0: Vec2, chart: u32) -> (Vec<Tap>, bool) {
    let p = p0 / (1u32 << level) as f32 - 0.5;
    let base = p.floor();
    let f = p - base;
    let mut taps = Vec::with_capacity(4);
    let mut seam = false;
    for k in 0..4u32 {
        let (dx, dy) = (k & 1, k >> 1);
        let w = (if dx == 1 { f.x } else { 1.0 - f.x }) * (if dy == 1 { f.y } else { 1.0 - f.y });
        if w.is_nan() || w <= 0.0 {
            continue;
        }
        let (x, y) = (base.x as i32 + dx as i32, base.y as i32 + dy as i32);
        let e = if x < 0 || y < 0 { TABLE_EMPTY } else { object.entry(level, x as u32, y as u32) };
        if e == TABLE_EMPTY {
            seam = true;
            continue;
        }
        if e & TABLE_GUTTER != 0
            || object.atlas.triangle_chart[(e & !TABLE_GUTTER) as usize] != chart
        {
            seam = true;
        }
        taps.push(Tap { texel: [x as u32, y as u32], weight: w });
    }
    (taps, seam)
}

/// Calls `mark(group, bit)` for every shadel the gather reads for a pixel on `triangle` at
/// barycentrics (b1, b2) with `lod` (twin of `uv_mark_footprint`).
pub fn footprint(
    object: &UvObject,
    vt: &VtGeometry,
    triangle: u32,
    b1: f32,
    b2: f32,
    lod: f32,
    mut mark: impl FnMut(u32, u32),
) {
    let chart = object.atlas.triangle_chart[triangle as usize];
    if chart == u32::MAX {
        return;
    }
    let p0 = object.atlas.uv_of(triangle, b1, b2);
    let (l0, l1) = filter_levels(lod, object.levels());
    for level in std::iter::once(l0).chain(l1) {
        let [ox, oy] = object.level_origin[level as usize];
        for t in bilinear_taps(object, level, p0, chart).0 {
            let (g, b) = vt.locate(ox + t.texel[0], oy + t.texel[1]);
            mark(g, b);
        }
    }
}

/// Whether the gather's footprint for a pixel on `triangle` at (b1, b2) with `lod` touches a
/// chart boundary (the seam mask, without the fetches).
pub fn touches_seam(object: &UvObject, triangle: u32, b1: f32, b2: f32, lod: f32) -> bool {
    filter(object, triangle, b1, b2, lod, |_, _| None).2
}

/// The trilinear UV filter of the gather (`uv_filter_trilinear`): irradiance (already divided
/// by the resident weight), the resident share of the weight, and whether the footprint touches
/// a chart boundary. `fetch(level, texel)` is a texel's irradiance, None when not resident.
pub fn filter(
    object: &UvObject,
    triangle: u32,
    b1: f32,
    b2: f32,
    lod: f32,
    fetch: impl Fn(u32, [u32; 2]) -> Option<Vec3>,
) -> (Vec3, f32, bool) {
    let chart = object.atlas.triangle_chart[triangle as usize];
    if chart == u32::MAX {
        return (Vec3::ZERO, 0.0, true);
    }
    let p0 = object.atlas.uv_of(triangle, b1, b2);
    let mut seam = false;
    let mut level_filter = |level: u32| -> (Vec3, f32) {
        let (taps, s) = bilinear_taps(object, level, p0, chart);
        seam |= s;
        let (mut sum, mut resident, mut total) = (Vec3::ZERO, 0.0f32, 0.0f32);
        for t in taps {
            if let Some(e) = fetch(level, t.texel) {
                sum += t.weight * e;
                resident += t.weight;
            }
            total += t.weight;
        }
        if total > 0.0 {
            (sum / total, resident / total)
        } else {
            (Vec3::ZERO, 0.0)
        }
    };
    let levels = object.levels();
    let max = levels.max(1) as f32 - 1.0;
    let lod = if lod.is_finite() { lod.clamp(0.0, max) } else { 0.0 };
    let l0 = lod.floor() as u32;
    let t = lod - l0 as f32;
    let (mut e, mut w) = level_filter(l0);
    if t > 0.0 && l0 + 1 < levels {
        let (e1, w1) = level_filter(l0 + 1);
        e += t * (e1 - e);
        w += t * (w1 - w);
    }
    let irradiance = if w > 0.0 { e / w } else { Vec3::ZERO };
    (irradiance, w, seam)
}
