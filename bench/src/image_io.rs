//! EXR and PNG files of linear RGBA images (row 0 at the top), written atomically.

use std::path::Path;

use anyhow::{Context, Result};

/// Writes an RGB EXR through a temporary file and a rename.
pub fn write_exr(path: &Path, w: u32, h: u32, rgb: &[[f32; 4]]) -> Result<()> {
    shadel_engine::atomic_file::write_with(path, |tmp| {
        exr::prelude::write_rgb_file(tmp, w as usize, h as usize, |x, y| {
            let p = rgb[y * w as usize + x];
            (p[0], p[1], p[2])
        })
        .map_err(|e| anyhow::anyhow!("{e}"))
    })
    .with_context(|| format!("cannot write {}", path.display()))
}

/// Reads an RGB(A) EXR: (width, height, pixels row by row).
pub fn read_exr(path: &Path) -> Result<(u32, u32, Vec<[f32; 4]>)> {
    let img = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |r, _| (r.width(), vec![[0.0f32; 4]; r.width() * r.height()]),
        |(w, px): &mut (usize, Vec<[f32; 4]>), p, (r, g, b, a): (f32, f32, f32, f32)| px[p.y() * *w + p.x()] = [r, g, b, a],
    )
    .map_err(|e| anyhow::anyhow!("{e}"))
    .with_context(|| format!("cannot read {}", path.display()))?;
    let size = img.layer_data.size;
    Ok((size.width() as u32, size.height() as u32, img.layer_data.channel_data.pixels.1))
}

/// Writes 8-bit sRGB bytes (3 per pixel) as a PNG, atomically.
pub fn write_png_rgb8(path: &Path, w: u32, h: u32, rgb: Vec<u8>) -> Result<()> {
    let img = image::RgbImage::from_raw(w, h, rgb).context("image size")?;
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)?;
    shadel_engine::atomic_file::write(path, &bytes).with_context(|| format!("cannot write {}", path.display()))
}

/// Linear → sRGB-encoded 8-bit PNG (clamped).
pub fn write_png(path: &Path, w: u32, h: u32, rgb: &[[f32; 4]]) -> Result<()> {
    write_png_rgb8(path, w, h, crate::metrics::tonemap(rgb, 1.0))
}
