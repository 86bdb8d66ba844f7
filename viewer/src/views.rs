//! What the render region shows: the tone-mapped render or one of the debug views, and the
//! colour rules they share (a perceptual ramp for scalars, hashed colours for ids, red overlays
//! for masks). Everything here is CPU work on what the renderer read back.

use std::fmt;
use std::str::FromStr;

use shadel_engine::render::Method;

/// One view of the render region.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum View {
    /// The frame, exposure-scaled and sRGB-encoded.
    Render,
    /// The mip level prez chose per pixel (0 blue … coarsest yellow).
    MipLevel,
    /// The physical slot of the shadel under each pixel, one colour per slot (red: the
    /// pixel's shadel is not resident).
    Shadels,
    /// The page table: the virtual texture's shadels, resident ones coloured by their group's
    /// size class, the persistent layer tinted blue.
    PageTable,
    /// ReSTIR GI reservoir M (os methods: mean over the pixel's shadel) over the M cap.
    ReservoirM,
    /// Pixels whose surface was not visible last frame (ss-restir: its own rejection mask).
    Disocclusion,
    /// os-uv's seam mask: pixels whose footprint touches a chart boundary.
    Seams,
    /// One colour per chart (os-uv: UV charts; os-htex: halfedge quads).
    Charts,
}

impl View {
    pub const ALL: [View; 8] = [
        View::Render,
        View::MipLevel,
        View::Shadels,
        View::PageTable,
        View::ReservoirM,
        View::Disocclusion,
        View::Seams,
        View::Charts,
    ];

    /// The name the `--at FRAME:view=NAME` script and the screenshot report use.
    pub fn name(self) -> &'static str {
        match self {
            View::Render => "render",
            View::MipLevel => "mip",
            View::Shadels => "shadels",
            View::PageTable => "page-table",
            View::ReservoirM => "reservoir-m",
            View::Disocclusion => "disocclusion",
            View::Seams => "seams",
            View::Charts => "charts",
        }
    }

    /// The label the panel shows.
    pub fn label(self) -> &'static str {
        match self {
            View::Render => "render",
            View::MipLevel => "mip level",
            View::Shadels => "allocated shadels",
            View::PageTable => "page-table occupancy",
            View::ReservoirM => "reservoir M",
            View::Disocclusion => "disocclusion mask",
            View::Seams => "seam mask",
            View::Charts => "chart ids",
        }
    }

    /// Whether `method` has what the view shows (with `gi`: ReSTIR GI runs), and why not.
    pub fn available(self, method: Method, gi: bool) -> Result<(), &'static str> {
        let object_space = matches!(method, Method::OsHtex | Method::OsUv);
        match self {
            View::Render | View::Disocclusion => Ok(()),
            View::MipLevel | View::Shadels | View::PageTable | View::Charts if !object_space => {
                Err("object-space methods only")
            }
            View::ReservoirM
                if !matches!(method, Method::OsHtex | Method::OsUv | Method::SsRestir) =>
            {
                Err("ReSTIR methods only")
            }
            View::ReservoirM if !gi => Err("needs ReSTIR GI (bounces > 0 and lights)"),
            View::Seams if method != Method::OsUv => Err("os-uv only"),
            _ => Ok(()),
        }
    }
}

impl fmt::Display for View {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for View {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        View::ALL.into_iter().find(|v| v.name() == s).ok_or_else(|| {
            format!("unknown view `{s}` (one of {})", View::ALL.map(View::name).join(", "))
        })
    }
}

/// An RGBA8 (sRGB) image to show in the render region.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DisplayImage {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<[u8; 4]>,
}

impl DisplayImage {
    pub fn filled(width: u32, height: u32, c: [u8; 4]) -> Self {
        DisplayImage { width, height, rgba: vec![c; (width * height) as usize] }
    }
}

/// Background of pixels a view has nothing for (misses).
pub const BACKGROUND: [u8; 4] = [24, 24, 28, 255];

/// sRGB encoding of a linear value in [0, 1].
pub fn srgb8(linear: f32) -> u8 {
    let c = if linear.is_finite() { linear.clamp(0.0, 1.0) } else { 0.0 };
    let s = if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0 + 0.5) as u8
}

/// The render, scaled by `exposure`, clamped and sRGB-encoded (non-finite pixels black).
pub fn tonemap(image: &[[f32; 4]], exposure: f32) -> Vec<[u8; 4]> {
    image
        .iter()
        .map(|p| [srgb8(p[0] * exposure), srgb8(p[1] * exposure), srgb8(p[2] * exposure), 255])
        .collect()
}

/// A blue → green → yellow ramp for t ∈ [0, 1] (clamped; NaN at 0), monotone in brightness.
pub fn ramp(t: f32) -> [u8; 4] {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    // Three stops of a viridis-like ramp, linearly blended.
    const STOPS: [[f32; 3]; 3] = [[68.0, 1.0, 84.0], [33.0, 145.0, 140.0], [253.0, 231.0, 37.0]];
    let x = t * 2.0;
    let (a, b, f) = if x < 1.0 { (STOPS[0], STOPS[1], x) } else { (STOPS[1], STOPS[2], x - 1.0) };
    let c = |i: usize| (a[i] + (b[i] - a[i]) * f).round() as u8;
    [c(0), c(1), c(2), 255]
}

/// A bright colour for an id; neighbouring ids get unrelated colours.
pub fn id_colour(id: u32) -> [u8; 4] {
    let mut h = id.wrapping_mul(0x9e37_79b9) ^ 0x85eb_ca6b;
    h ^= h >> 15;
    h = h.wrapping_mul(0x2c1b_3c6d);
    h ^= h >> 12;
    let ch = |s: u32| 64 + ((h >> s) & 0xff) as u8 % 192;
    [ch(0), ch(8), ch(16), 255]
}

/// `base` dimmed to a third, red where `mask` is set.
pub fn overlay(base: &[[u8; 4]], mask: &[bool]) -> Vec<[u8; 4]> {
    base.iter()
        .zip(mask)
        .map(|(p, &m)| if m { [230, 40, 40, 255] } else { [p[0] / 3, p[1] / 3, p[2] / 3, 255] })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn luma(c: [u8; 4]) -> f32 {
        0.2126 * c[0] as f32 + 0.7152 * c[1] as f32 + 0.0722 * c[2] as f32
    }

    #[test]
    fn ramp_is_monotone_in_brightness_and_clamped() {
        let mut last = -1.0;
        for i in 0..=64 {
            let l = luma(ramp(i as f32 / 64.0));
            assert!(l > last, "ramp not increasing at {i}: {l} after {last}");
            last = l;
        }
        assert_eq!(ramp(-3.0), ramp(0.0));
        assert_eq!(ramp(7.0), ramp(1.0));
        assert_eq!(ramp(f32::NAN), ramp(0.0));
    }

    #[test]
    fn tonemap_is_srgb_and_finite() {
        let px = tonemap(
            &[[0.0, 0.5, 1.0, 1.0], [f32::NAN, f32::INFINITY, -1.0, 1.0], [0.25, 0.25, 0.25, 1.0]],
            2.0,
        );
        assert_eq!(px[0], [0, 255, 255, 255]);
        assert_eq!(px[1], [0, 0, 0, 255]);
        // 0.5 linear is 188 in sRGB.
        assert_eq!(px[2][0], 188);
    }

    #[test]
    fn ids_get_distinct_colours() {
        let colours: std::collections::HashSet<[u8; 4]> = (0..1000).map(id_colour).collect();
        assert!(colours.len() > 990, "{} distinct of 1000", colours.len());
    }

    #[test]
    fn views_parse_and_say_what_they_need() {
        for v in View::ALL {
            assert_eq!(v.name().parse::<View>().unwrap(), v);
        }
        assert!("nope".parse::<View>().unwrap_err().contains("page-table"));
        assert!(View::Seams.available(Method::OsHtex, true).is_err());
        assert!(View::Seams.available(Method::OsUv, false).is_ok());
        assert!(View::ReservoirM.available(Method::OsHtex, false).is_err());
        assert!(View::ReservoirM.available(Method::SsRestir, true).is_ok());
        assert!(View::MipLevel.available(Method::Pt, true).is_err());
        for m in Method::ALL {
            assert!(
                View::Render.available(m, false).is_ok()
                    && View::Disocclusion.available(m, false).is_ok()
            );
        }
    }

    #[test]
    fn overlay_marks_only_masked_pixels() {
        let base = vec![[90, 90, 90, 255]; 3];
        let o = overlay(&base, &[false, true, false]);
        assert_eq!(o[1], [230, 40, 40, 255]);
        assert_eq!(o[0], [30, 30, 30, 255]);
    }
}
