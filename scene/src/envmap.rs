//! Environment maps: an equirectangular HDR image of the sky (Radiance `.hdr` or OpenEXR), +y
//! up, and the distribution that samples it in proportion to luminance × solid angle: a
//! marginal CDF over rows and a conditional CDF per row, inverted continuously
//! ([`EnvMap::sample`], [`EnvMap::pdf`]; `env_sample`, `env_pdf` in `sampling.glsl`).
//!
//! A direction d maps to the texel at u = φ / 2π, v = θ / π, with θ = acos(d.y) from +y and
//! φ = atan2(d.z, d.x) in [0, 2π) — before the map's rotation about +y — and row 0 at the top.
//! The map is piecewise constant over its texels: what is sampled is exactly what is looked up.
//!
//! ```
//! use glam::Vec3;
//! use shadel_scene::EnvMap;
//! let map = EnvMap::from_texels(4, 2, vec![Vec3::ONE; 8], 0.0, 2.0).unwrap();
//! assert_eq!(map.radiance(Vec3::Y), Vec3::splat(2.0));
//! ```

use std::path::{Path, PathBuf};

use glam::Vec3;

use crate::SceneError;

/// The largest map side accepted: 16k × 8k is 2 GiB as f32 RGB.
pub const MAX_ENV_MAP_SIDE: u32 = 16384;

/// An equirectangular environment map (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct EnvMap {
    /// Where it was read from (empty when made in code).
    pub path: PathBuf,
    pub width: u32,
    pub height: u32,
    /// Linear RGB radiance, row by row from the top (+y), before `scale`.
    pub texels: Vec<Vec3>,
    /// Degrees about +y the map is turned by (a texel at φ shows towards φ + rotation).
    pub rotate_y_deg: f32,
    /// A factor on every texel.
    pub scale: f32,
    /// Per texel the probability that sampling picks it (summing to 1; all zero for a black map).
    pub probability: Vec<f32>,
    /// The marginal CDF over rows (height + 1 entries, from 0 to 1), then per row its
    /// conditional CDF over columns (width + 1 entries each).
    pub cdf: Vec<f32>,
}

impl EnvMap {
    /// Reads an equirectangular map: `.hdr` (Radiance RGBE) or `.exr`. Errors name the file;
    /// non-finite or negative texels are errors naming the first one.
    pub fn load(path: &Path, rotate_y_deg: f32, scale: f32) -> Result<EnvMap, SceneError> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let io = |e: std::io::Error| SceneError::Io { path: path.into(), source: e };
        let parse = |m: String| SceneError::Parse { path: path.into(), message: m };
        let (width, height, texels) = match ext.as_deref() {
            Some("hdr") => {
                let file = std::fs::File::open(path).map_err(io)?;
                let decoder = image::codecs::hdr::HdrDecoder::new(std::io::BufReader::new(file))
                    .map_err(|e| parse(e.to_string()))?;
                let m = decoder.metadata();
                check_size(path, m.width, m.height)?;
                let img = image::DynamicImage::from_decoder(decoder)
                    .map_err(|e| parse(e.to_string()))?
                    .into_rgb32f();
                let texels = img.pixels().map(|p| Vec3::from(p.0)).collect();
                (m.width, m.height, texels)
            }
            Some("exr") => {
                if !path.exists() {
                    return Err(io(std::io::Error::new(
                        std::io::ErrorKind::NotFound,
                        "no such file",
                    )));
                }
                let (w, h, px) = crate::exr_file::read_rgba(path).map_err(parse)?;
                check_size(path, w, h)?;
                (w, h, px.iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect())
            }
            _ => {
                return Err(SceneError::Invalid {
                    path: path.into(),
                    element: "sky.map".into(),
                    message: "expected an equirectangular .hdr or .exr".into(),
                })
            }
        };
        let mut map =
            EnvMap::from_texels(width, height, texels, rotate_y_deg, scale).map_err(|m| {
                SceneError::Invalid { path: path.into(), element: "sky.map".into(), message: m }
            })?;
        map.path = path.into();
        Ok(map)
    }

    /// A map from texels in code; errors say what is wrong.
    pub fn from_texels(
        width: u32,
        height: u32,
        texels: Vec<Vec3>,
        rotate_y_deg: f32,
        scale: f32,
    ) -> Result<EnvMap, String> {
        if width == 0 || height == 0 || texels.len() != width as usize * height as usize {
            return Err(format!("{width}×{height} with {} texels", texels.len()));
        }
        if let Some((i, t)) =
            texels.iter().enumerate().find(|(_, t)| !t.is_finite() || t.min_element() < 0.0)
        {
            return Err(format!(
                "texel ({}, {}) is {t}: radiance must be finite and non-negative",
                i as u32 % width,
                i as u32 / width
            ));
        }
        if !(rotate_y_deg.is_finite() && scale.is_finite() && scale >= 0.0) {
            return Err(format!(
                "rotation {rotate_y_deg}° and scale {scale} must be finite, the scale non-negative"
            ));
        }
        let mut map = EnvMap {
            path: PathBuf::new(),
            width,
            height,
            texels,
            rotate_y_deg,
            scale,
            probability: Vec::new(),
            cdf: Vec::new(),
        };
        (map.probability, map.cdf) = map.distribution();
        Ok(map)
    }

    /// The texel probabilities and CDFs ([`EnvMap::probability`], [`EnvMap::cdf`]).
    fn distribution(&self) -> (Vec<f32>, Vec<f32>) {
        let (w, h) = (self.width as usize, self.height as usize);
        let weight: Vec<f64> = self
            .texels
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let sin = (std::f64::consts::PI * ((i / w) as f64 + 0.5) / h as f64).sin();
                luminance(*t) as f64 * sin
            })
            .collect();
        let rows: Vec<f64> = weight.chunks(w).map(|r| r.iter().sum()).collect();
        let total: f64 = rows.iter().sum();
        let mut cdf = Vec::with_capacity(h + 1 + h * (w + 1));
        let mut acc = 0.0f64;
        cdf.push(0.0);
        for r in &rows {
            acc += if total > 0.0 { r / total } else { 1.0 / h as f64 };
            cdf.push(acc as f32);
        }
        cdf[h] = 1.0;
        for (row, sum) in weight.chunks(w).zip(&rows) {
            let mut acc = 0.0f64;
            cdf.push(0.0);
            for x in row {
                acc += if *sum > 0.0 { x / sum } else { 1.0 / w as f64 };
                cdf.push(acc as f32);
            }
            *cdf.last_mut().expect("pushed") = 1.0;
        }
        let probability =
            weight.iter().map(|x| if total > 0.0 { (x / total) as f32 } else { 0.0 }).collect();
        (probability, cdf)
    }

    /// A direction drawn by (`u1`, `u2`) in proportion to luminance × solid angle, and its
    /// solid-angle pdf (0 for a black map).
    pub fn sample(&self, u1: f32, u2: f32) -> (Vec3, f32) {
        let d = self.sample_direction(u1, u2);
        (d, self.pdf(d))
    }

    /// The direction of [`EnvMap::sample`]. Its pdf is that of the texel it looks up (at a
    /// texel's far edge rounding can carry it into the next): sampling and lookup agree to the
    /// bit. Twin of `env_sample` in `sampling.glsl`.
    pub fn sample_direction(&self, u1: f32, u2: f32) -> Vec3 {
        let (w, h) = (self.width as usize, self.height as usize);
        let (r, fv) = invert(&self.cdf[..h + 1], u1);
        let (c, fu) = invert(&self.cdf[h + 1 + r * (w + 1)..h + 1 + (r + 1) * (w + 1)], u2);
        self.direction_at((c as f32 + fu) / w as f32, (r as f32 + fv) / h as f32)
    }

    /// The solid-angle pdf with which [`EnvMap::sample`] draws direction `d` (unit).
    pub fn pdf(&self, d: Vec3) -> f32 {
        self.texel_pdf(self.texel_of(d), d)
    }

    /// Texel `i`'s probability over its solid angle at `d` (`i` the texel `d` looks up):
    /// dω = sin θ dθ dφ over a texel of π/height × 2π/width. Twin of `env_texel_pdf` in
    /// `sampling.glsl`.
    pub fn texel_pdf(&self, i: u32, d: Vec3) -> f32 {
        // |d.xz|, not √(1 − y²): no cancellation near the poles.
        let sin = glam::Vec2::new(d.x, d.z).length();
        if sin <= 0.0 {
            return 0.0;
        }
        let area = 2.0 * std::f32::consts::PI * std::f32::consts::PI * sin;
        self.probability[i as usize] * (self.width * self.height) as f32 / area
    }

    /// The texel direction d falls in (nearest, no filtering: the map is piecewise constant).
    pub fn texel_of(&self, d: Vec3) -> u32 {
        let (u, v) = self.uv_of(d);
        let x = ((u * self.width as f32) as u32).min(self.width - 1);
        let y = ((v * self.height as f32) as u32).min(self.height - 1);
        y * self.width + x
    }

    /// (u, v) in [0, 1]² of direction d (unit), the rotation applied.
    pub fn uv_of(&self, d: Vec3) -> (f32, f32) {
        let theta = d.y.clamp(-1.0, 1.0).acos();
        let tau = std::f32::consts::TAU;
        let phi = (d.z.atan2(d.x) - self.rotate_y_deg.to_radians()).rem_euclid(tau);
        ((phi / tau).min(1.0), theta / std::f32::consts::PI)
    }

    /// The unit direction at (u, v) in [0, 1]² (the inverse of [`EnvMap::uv_of`]).
    pub fn direction_at(&self, u: f32, v: f32) -> Vec3 {
        equirect_direction(u, v, self.rotate_y_deg.to_radians())
    }

    /// Radiance towards the scene from direction d (unit), scaled.
    pub fn radiance(&self, d: Vec3) -> Vec3 {
        self.texel_radiance(self.texel_of(d))
    }

    /// Texel `i`'s radiance, scaled.
    pub fn texel_radiance(&self, i: u32) -> Vec3 {
        self.texels[i as usize] * self.scale
    }

    /// Writes the map's texels (unscaled) as a Radiance `.hdr`, atomically.
    pub fn save_hdr(&self, path: &Path) -> Result<(), SceneError> {
        let pixels: Vec<image::Rgb<f32>> =
            self.texels.iter().map(|t| image::Rgb(t.to_array())).collect();
        let mut bytes = Vec::new();
        image::codecs::hdr::HdrEncoder::new(&mut bytes)
            .encode(&pixels, self.width as usize, self.height as usize)
            .map_err(|e| SceneError::Parse { path: path.into(), message: e.to_string() })?;
        crate::atomic_file::write(path, &bytes)
            .map_err(|source| SceneError::Io { path: path.into(), source })
    }

    /// A clear sky made in code: a gradient from a pale horizon to a blue zenith over a dim
    /// ground, and optionally a disc of `sun_radiance` of `sun_radius_deg` around unit
    /// `sun_direction` (towards it). What the repository's `scenes/sky/*.hdr` are made of
    /// (`cargo run --example sky_maps`).
    pub fn clear_sky(width: u32, height: u32, sun: Option<(Vec3, f32, Vec3)>) -> EnvMap {
        let texels = (0..width * height)
            .map(|i| {
                let (x, y) = (i % width, i / width);
                let d = equirect_direction(
                    (x as f32 + 0.5) / width as f32,
                    (y as f32 + 0.5) / height as f32,
                    0.0,
                );
                let up = d.y.max(0.0);
                let sky = Vec3::new(0.75, 0.85, 1.0).lerp(Vec3::new(0.25, 0.45, 0.9), up.sqrt());
                match sun {
                    Some((dir, radius, radiance)) if d.dot(dir) >= radius.to_radians().cos() => {
                        radiance
                    }
                    _ if d.y >= 0.0 => sky,
                    _ => Vec3::new(0.12, 0.11, 0.1),
                }
            })
            .collect();
        EnvMap::from_texels(width, height, texels, 0.0, 1.0).expect("a positive size")
    }

    /// The mean radiance over the sphere (solid-angle weighted), scaled: what the light list's
    /// power of the sky takes.
    pub fn mean_radiance(&self) -> Vec3 {
        let h = self.height as f32;
        let (mut sum, mut weight) = (Vec3::ZERO, 0.0f32);
        for (i, t) in self.texels.iter().enumerate() {
            let row = (i as u32 / self.width) as f32;
            let sin = (std::f32::consts::PI * (row + 0.5) / h).sin();
            sum += *t * sin;
            weight += sin;
        }
        if weight > 0.0 {
            sum / weight * self.scale
        } else {
            Vec3::ZERO
        }
    }
}

/// The bin of a CDF (`cdf[0] = 0`, last 1) that `u` in [0, 1) falls in, and where within it:
/// the last entry not above `u` (so a bin of zero width is never taken). Twin of `env_invert`
/// in `sampling.glsl`.
pub fn invert(cdf: &[f32], u: f32) -> (usize, f32) {
    let n = cdf.len() - 1;
    // The largest i < n with cdf[i] <= u.
    let (mut lo, mut hi) = (0usize, n - 1);
    while lo < hi {
        let mid = (lo + hi).div_ceil(2);
        if cdf[mid] <= u {
            lo = mid;
        } else {
            hi = mid - 1;
        }
    }
    let width = cdf[lo + 1] - cdf[lo];
    let f = if width > 0.0 { ((u - cdf[lo]) / width).clamp(0.0, 0.999_999_9) } else { 0.5 };
    (lo, f)
}

/// The unit direction at (u, v) in [0, 1]² of a map turned by `rotate_y` radians.
fn equirect_direction(u: f32, v: f32, rotate_y: f32) -> Vec3 {
    let theta = v * std::f32::consts::PI;
    let phi = u * std::f32::consts::TAU + rotate_y;
    Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin())
}

/// Rec.709 luminance (the engine's `shading::luminance`).
fn luminance(c: Vec3) -> f32 {
    c.dot(Vec3::new(0.2126, 0.7152, 0.0722))
}

fn check_size(path: &Path, w: u32, h: u32) -> Result<(), SceneError> {
    if w == 0 || h == 0 || w > MAX_ENV_MAP_SIDE || h > MAX_ENV_MAP_SIDE {
        return Err(SceneError::Invalid {
            path: path.into(),
            element: "sky.map".into(),
            message: format!("{w}×{h}: each side must be within 1..={MAX_ENV_MAP_SIDE}"),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directions_and_texels_round_trip_under_rotation() {
        let map = EnvMap::from_texels(16, 8, vec![Vec3::ONE; 128], 37.0, 1.0).unwrap();
        for i in 0..128u32 {
            let (x, y) = (i % 16, i / 16);
            let d = map.direction_at((x as f32 + 0.5) / 16.0, (y as f32 + 0.5) / 8.0);
            assert!((d.length() - 1.0).abs() < 1e-5);
            assert_eq!(map.texel_of(d), i, "texel ({x}, {y})");
        }
        // Row 0 is the top.
        assert!(map.direction_at(0.3, 0.01).y > 0.99);
        let w = &map.probability;
        assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5);
        assert!(w[0] < w[3 * 16], "rows near the poles span less solid angle");
    }

    /// The sampled directions' pdf integrates to one over the sphere and follows the map: a
    /// histogram of samples over the texels matches their probabilities.
    #[test]
    fn sampling_follows_the_map_and_its_pdf() {
        let texels: Vec<Vec3> = (0..32 * 16)
            .map(|i| {
                if i == 5 * 32 + 7 {
                    Vec3::splat(500.0)
                } else {
                    Vec3::splat(0.1 + (i % 5) as f32)
                }
            })
            .collect();
        let map = EnvMap::from_texels(32, 16, texels, 20.0, 1.0).unwrap();
        let n = 400_000;
        let mut hist = vec![0u32; 32 * 16];
        let mut rng = 12345u64;
        let mut next = || {
            rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (rng >> 40) as f32 / (1u64 << 24) as f32
        };
        for _ in 0..n {
            let (d, pdf) = map.sample(next(), next());
            assert!((map.pdf(d) - pdf).abs() <= 1e-3 * pdf, "{} against {pdf}", map.pdf(d));
            hist[map.texel_of(d) as usize] += 1;
        }
        for (i, &k) in hist.iter().enumerate() {
            let want = map.probability[i] as f64 * n as f64;
            assert!(
                (k as f64 - want).abs() <= 5.0 * want.sqrt() + 2.0,
                "texel {i}: {k} against {want:.0}"
            );
        }
        // ∫ pdf dω = 1, by the midpoint rule on a (θ, φ) grid 16 × 16 cells per texel.
        let (gw, gh) = (32 * 16, 16 * 16);
        let (dt, dp) = (std::f64::consts::PI / gh as f64, std::f64::consts::TAU / gw as f64);
        let mut integral = 0.0f64;
        for j in 0..gh {
            let theta = (j as f64 + 0.5) * dt;
            for k in 0..gw {
                let phi = (k as f64 + 0.5) * dp + 20f64.to_radians();
                let d = Vec3::new(
                    (theta.sin() * phi.cos()) as f32,
                    theta.cos() as f32,
                    (theta.sin() * phi.sin()) as f32,
                );
                integral += map.pdf(d) as f64 * theta.sin() * dt * dp;
            }
        }
        assert!((integral - 1.0).abs() < 1e-3, "{integral}");
    }

    #[test]
    fn bad_texels_are_refused() {
        let e = EnvMap::from_texels(2, 1, vec![Vec3::ONE, Vec3::new(0.0, f32::NAN, 0.0)], 0.0, 1.0)
            .unwrap_err();
        assert!(e.contains("texel (1, 0)"), "{e}");
        assert!(EnvMap::from_texels(2, 1, vec![Vec3::ONE], 0.0, 1.0).is_err());
    }
}
