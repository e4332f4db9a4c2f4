//! PNG writing with errors that name the file.

use std::path::Path;

use anyhow::Context;

pub fn write_rgb_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> anyhow::Result<()> {
    image::save_buffer(path, rgb, width, height, image::ExtendedColorType::Rgb8)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// 16-bit greyscale, the lossless form of a depth image (values in millimetres).
pub fn write_gray16_png(path: &Path, width: u32, height: u32, values: &[u16]) -> anyhow::Result<()> {
    // `image` takes native-endian samples and writes them big-endian as PNG requires.
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_ne_bytes()).collect();
    image::save_buffer(path, &bytes, width, height, image::ExtendedColorType::L16)
        .with_context(|| format!("cannot write {}", path.display()))
}
