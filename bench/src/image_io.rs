//! EXR and PNG files of linear RGBA images (row 0 at the top), written atomically.

use std::path::Path;

use anyhow::{Context, Result};

/// Writes an RGB EXR through a temporary file and a rename. The same pixels make the same bytes:
/// its blocks are stored in increasing order (the encoder compresses them in parallel and, left
/// to choose, would store them in the order they finish).
pub fn write_exr(path: &Path, w: u32, h: u32, rgb: &[[f32; 4]]) -> Result<()> {
    use exr::prelude::*;
    let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
        let p = rgb[y * w as usize + x];
        (p[0], p[1], p[2])
    });
    let mut image = Image::from_channels((w as usize, h as usize), channels);
    image.layer_data.encoding =
        Encoding { line_order: LineOrder::Increasing, ..Encoding::FAST_LOSSLESS };
    shadel_engine::atomic_file::write_with(path, |tmp| {
        image.write().to_file(tmp).map_err(|e| anyhow::anyhow!("{e}"))
    })
    .with_context(|| format!("cannot write {}", path.display()))
}

/// Reads an RGB(A) EXR: (width, height, pixels row by row).
pub fn read_exr(path: &Path) -> Result<(u32, u32, Vec<[f32; 4]>)> {
    shadel_engine::scene::exr_file::read_rgba(path)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("cannot read {}", path.display()))
}

/// Writes 8-bit sRGB bytes (3 per pixel) as a PNG, atomically.
pub fn write_png_rgb8(path: &Path, w: u32, h: u32, rgb: Vec<u8>) -> Result<()> {
    let img = image::RgbImage::from_raw(w, h, rgb).context("image size")?;
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)?;
    shadel_engine::atomic_file::write(path, &bytes)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Linear → sRGB-encoded 8-bit PNG (clamped).
pub fn write_png(path: &Path, w: u32, h: u32, rgb: &[[f32; 4]]) -> Result<()> {
    write_png_rgb8(path, w, h, crate::metrics::tonemap(rgb, 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_pixels_write_the_same_exr_bytes_and_read_back() {
        let (w, h) = (300u32, 130u32); // several 64×64 blocks, partial ones at the edges
        let rgb: Vec<[f32; 4]> = (0..w * h)
            .map(|i| [(i % 97) as f32 * 0.37, (i % 13) as f32 * 1e-3, (i / w) as f32, 1.0])
            .collect();
        let dir = std::env::temp_dir().join(format!("shadel-exr-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let files: Vec<Vec<u8>> = (0..4)
            .map(|k| {
                let p = dir.join(format!("{k}.exr"));
                write_exr(&p, w, h, &rgb).unwrap();
                std::fs::read(&p).unwrap()
            })
            .collect();
        assert!(
            files.iter().all(|f| *f == files[0]),
            "the bytes of an EXR changed between writes of the same pixels"
        );
        let (rw, rh, back) = read_exr(&dir.join("0.exr")).unwrap();
        assert_eq!((rw, rh), (w, h));
        assert!(back.iter().zip(&rgb).all(|(a, b)| a[..3] == b[..3]));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
