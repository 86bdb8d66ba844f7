//! Reading OpenEXR images: the one reader behind environment maps, the harness's images and
//! the tests' references.

use std::path::Path;

/// An RGB(A) EXR's first layer as (width, height, pixels row by row from the top; alpha 1 where
/// the file has none), or the decoder's message.
///
/// ```no_run
/// let (w, h, pixels) = shadel_scene::exr_file::read_rgba("sky.exr").unwrap();
/// assert_eq!(pixels.len(), (w * h) as usize);
/// ```
pub fn read_rgba(path: impl AsRef<Path>) -> Result<(u32, u32, Vec<[f32; 4]>), String> {
    let img = exr::prelude::read_first_rgba_layer_from_file(
        path.as_ref(),
        |r, _| (r.width(), vec![[0.0f32; 4]; r.width() * r.height()]),
        |(w, px): &mut (usize, Vec<[f32; 4]>), p, (r, g, b, a): (f32, f32, f32, f32)| {
            px[p.y() * *w + p.x()] = [r, g, b, a]
        },
    )
    .map_err(|e| e.to_string())?;
    let size = img.layer_data.size;
    Ok((size.width() as u32, size.height() as u32, img.layer_data.channel_data.pixels.1))
}
