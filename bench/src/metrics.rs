//! Error metrics per region: relMSE (ARCHITECTURE §9) and FLIP (NVIDIA's perceptual difference,
//! through the `nv-flip` crate, on images tone-mapped by an exposure multiplier and sRGB-encoded
//! to 8 bits).

use shadel_engine::reference::rel_mse;

/// The regions every method is scored in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Region {
    All,
    Disoccluded,
    Seams,
    /// Neither disoccluded nor on a seam.
    Rest,
}

impl Region {
    pub const ALL: [Region; 4] = [Region::All, Region::Disoccluded, Region::Seams, Region::Rest];

    pub fn name(self) -> &'static str {
        match self {
            Region::All => "all",
            Region::Disoccluded => "disoccluded",
            Region::Seams => "seams",
            Region::Rest => "rest",
        }
    }

    /// Whether pixel `i` is in this region.
    pub fn contains(self, i: usize, disoccluded: &[bool], seams: &[bool]) -> bool {
        match self {
            Region::All => true,
            Region::Disoccluded => disoccluded[i],
            Region::Seams => seams[i],
            Region::Rest => !disoccluded[i] && !seams[i],
        }
    }
}

/// relMSE over the pixels of a region, None when the region is empty.
pub fn rel_mse_in(x: &[[f32; 4]], r: &[[f32; 4]], keep: impl Fn(usize) -> bool) -> Option<f64> {
    let (a, b): (Vec<[f32; 4]>, Vec<[f32; 4]>) =
        (0..x.len()).filter(|&i| keep(i)).map(|i| (x[i], r[i])).unzip();
    (!a.is_empty()).then(|| rel_mse(&a, &b))
}

/// Flicker over the pixels of a region: per pixel and channel the frame-to-frame change of the
/// method (`x` − `x_prev`) less the reference's (`r` − `r_prev`), squared and relative to the
/// reference as relMSE takes it (`(Δx − Δr)² / (r² + 0.01)`), averaged. A method whose frames
/// change only as the reference's do has none, whatever its error; None for an empty region.
///
/// ```
/// use shadel_bench::metrics::flicker_in;
/// let (a, b) = ([1.0f32, 1.0, 1.0, 1.0], [2.0f32, 2.0, 2.0, 1.0]);
/// // The same change as the reference: no flicker, though every pixel is wrong.
/// assert_eq!(flicker_in(&[b], &[a], &[a], &[[0.0; 4]], |_| true), Some(0.0));
/// assert!(flicker_in(&[b], &[a], &[a], &[a], |_| true).unwrap() > 0.9);
/// ```
pub fn flicker_in(
    x: &[[f32; 4]],
    x_prev: &[[f32; 4]],
    r: &[[f32; 4]],
    r_prev: &[[f32; 4]],
    keep: impl Fn(usize) -> bool,
) -> Option<f64> {
    let (mut sum, mut n) = (0.0f64, 0usize);
    for i in (0..x.len()).filter(|&i| keep(i)) {
        for c in 0..3 {
            let d = (x[i][c] - x_prev[i][c]) as f64 - (r[i][c] - r_prev[i][c]) as f64;
            sum += d * d / ((r[i][c] as f64).powi(2) + 0.01);
        }
        n += 1;
    }
    (n > 0).then(|| sum / (3 * n) as f64)
}

/// A region's mean luminance over the reference's (1: as bright), None when the region is empty
/// or the reference black there.
///
/// ```
/// use shadel_bench::metrics::mean_ratio_in;
/// let r = [[1.0f32, 1.0, 1.0, 1.0]; 4];
/// let x = [[2.0f32, 2.0, 2.0, 1.0], [0.0; 4], [1.0; 4], [1.0; 4]];
/// assert_eq!(mean_ratio_in(&x, &r, |_| true), Some(1.0));
/// ```
pub fn mean_ratio_in(x: &[[f32; 4]], r: &[[f32; 4]], keep: impl Fn(usize) -> bool) -> Option<f64> {
    let lum = |p: &[f32; 4]| 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64;
    let (mut a, mut b) = (0.0, 0.0);
    for i in (0..x.len()).filter(|&i| keep(i)) {
        a += lum(&x[i]);
        b += lum(&r[i]);
    }
    (b > 0.0).then(|| a / b)
}

/// The share of a region's squared relative error (relMSE's terms) that its worst `fraction`
/// of pixels hold (at least one pixel), None when the region is empty or has no error: near
/// `fraction` for error spread evenly, near 1 for error in a few pixels (a blurred shadow
/// boundary, a firefly).
///
/// ```
/// use shadel_bench::metrics::worst_share;
/// let r = vec![[1.0f32, 1.0, 1.0, 1.0]; 100];
/// let mut x = r.clone();
/// x[7] = [2.0, 2.0, 2.0, 1.0];
/// assert_eq!(worst_share(&x, &r, |_| true, 0.01), Some(1.0));
/// let even: Vec<_> = r.iter().map(|p| [p[0] * 1.1, p[1] * 1.1, p[2] * 1.1, 1.0]).collect();
/// assert!((worst_share(&even, &r, |_| true, 0.01).unwrap() - 0.01).abs() < 1e-9);
/// ```
pub fn worst_share(
    x: &[[f32; 4]],
    r: &[[f32; 4]],
    keep: impl Fn(usize) -> bool,
    fraction: f64,
) -> Option<f64> {
    let mut e: Vec<f64> = (0..x.len())
        .filter(|&i| keep(i))
        .map(|i| rel_mse(&x[i..=i], &r[i..=i]))
        .map(|v| if v.is_finite() { v } else { f64::MAX })
        .collect();
    let total: f64 = e.iter().sum();
    if e.is_empty() || total <= 0.0 {
        return None;
    }
    let worst = ((e.len() as f64 * fraction).ceil() as usize).clamp(1, e.len());
    e.sort_unstable_by(|a, b| b.total_cmp(a));
    Some(e[..worst].iter().sum::<f64>() / total)
}

/// Linear radiance × `exposure`, clamped, sRGB-encoded to 8 bits (the tone mapping of FLIP and
/// of the image strips).
pub fn tonemap(x: &[[f32; 4]], exposure: f32) -> Vec<u8> {
    x.iter()
        .flat_map(|p| {
            [p[0], p[1], p[2]].map(|c| {
                let c = if c.is_finite() { (c * exposure).clamp(0.0, 1.0) } else { 0.0 };
                let s = if c <= 0.0031308 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
                (s * 255.0 + 0.5) as u8
            })
        })
        .collect()
}

/// The FLIP error map of `x` against the reference `r` (both `w`×`h`, tone-mapped with
/// `exposure`), one value in [0, 1] per pixel.
pub fn flip_map(x: &[[f32; 4]], r: &[[f32; 4]], (w, h): (u32, u32), exposure: f32) -> Vec<f32> {
    let test = nv_flip::FlipImageRgb8::with_data(w, h, &tonemap(x, exposure));
    let reference = nv_flip::FlipImageRgb8::with_data(w, h, &tonemap(r, exposure));
    nv_flip::flip(reference, test, nv_flip::DEFAULT_PIXELS_PER_DEGREE).to_vec()
}

/// Mean of a per-pixel map over a region, None when the region is empty.
pub fn mean_in(map: &[f32], keep: impl Fn(usize) -> bool) -> Option<f64> {
    let (sum, n) = (0..map.len())
        .filter(|&i| keep(i))
        .fold((0.0f64, 0usize), |(s, n), i| (s + map[i] as f64, n + 1));
    (n > 0).then(|| sum / n as f64)
}
