//! Decodes a colour [`Image`] into RGB8, reusing the output buffer from frame to frame.
//!
//! JPEG goes through `zune-jpeg` (pure Rust, SIMD, handles the Huffman-table-less MJPEG some UVC cameras
//! send). YUV formats use BT.601 limited-range coefficients, which is what the Azure Kinect colour camera
//! (and libk4a's libyuv conversion) uses for NV12 and YUY2.

use vfa_backend::{Image, PixelFormat};
use zune_core::bytestream::ZCursor;
use zune_core::colorspace::ColorSpace;
use zune_core::options::DecoderOptions;
use zune_jpeg::JpegDecoder;

/// 8-bit RGB, rows tightly packed.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    pub data: Vec<u8>,
}

impl RgbImage {
    pub fn pixel(&self, x: u32, y: u32) -> Option<[u8; 3]> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = 3 * (y as usize * self.width as usize + x as usize);
        Some([self.data[i], self.data[i + 1], self.data[i + 2]])
    }

    fn reset(&mut self, width: u32, height: u32) {
        self.width = width;
        self.height = height;
        self.data.resize(width as usize * height as usize * 3, 0);
    }
}

#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    #[error("{format} image is not a colour format")]
    NotColor { format: &'static str },
    #[error("JPEG {width}x{height} (from the stream header) could not be decoded: {reason}")]
    Jpeg { width: u32, height: u32, reason: String },
    #[error("JPEG decodes to {got_width}x{got_height} but the stream says {width}x{height}")]
    JpegSize { width: u32, height: u32, got_width: u32, got_height: u32 },
    #[error("{format} image {width}x{height} must be {expected} bytes, got {got}")]
    Size { format: &'static str, width: u32, height: u32, expected: usize, got: usize },
    #[error("{format} image {width}x{height}: odd width, 4:2:x chroma needs an even width")]
    OddWidth { format: &'static str, width: u32, height: u32 },
}

/// Decodes colour images into RGB8. Holds no state between frames except the caller's output buffer, so
/// one decoder per thread is enough.
#[derive(Debug, Default)]
pub struct ColorDecoder;

impl ColorDecoder {
    pub fn new() -> ColorDecoder {
        ColorDecoder
    }

    /// Decodes into a fresh buffer.
    pub fn decode(&self, image: &Image) -> Result<RgbImage, DecodeError> {
        let mut out = RgbImage::default();
        self.decode_into(image, &mut out)?;
        Ok(out)
    }

    /// Decodes into `out`, growing its buffer only when the size changes.
    pub fn decode_into(&self, image: &Image, out: &mut RgbImage) -> Result<(), DecodeError> {
        let (w, h) = (image.width, image.height);
        // `Image`'s fields are public, so its size check can be bypassed; the converters below slice by
        // width × height and must not see a short buffer.
        if let Some(expected) = image.format.expected_len(w, h) {
            if image.data.len() != expected {
                let format = image.format.name();
                return Err(DecodeError::Size { format, width: w, height: h, expected, got: image.data.len() });
            }
        }
        match image.format {
            PixelFormat::Mjpeg => decode_jpeg(&image.data, w, h, out),
            PixelFormat::Nv12 => {
                check_even_width("nv12", w, h)?;
                out.reset(w, h);
                nv12_to_rgb(&image.data, w as usize, h as usize, &mut out.data);
                Ok(())
            }
            PixelFormat::Yuy2 => {
                check_even_width("yuy2", w, h)?;
                out.reset(w, h);
                yuy2_to_rgb(&image.data, &mut out.data);
                Ok(())
            }
            PixelFormat::Bgra => {
                out.reset(w, h);
                for (dst, src) in out.data.chunks_exact_mut(3).zip(image.data.chunks_exact(4)) {
                    dst.copy_from_slice(&[src[2], src[1], src[0]]);
                }
                Ok(())
            }
            PixelFormat::Rgb8 => {
                out.reset(w, h);
                out.data.copy_from_slice(&image.data);
                Ok(())
            }
            PixelFormat::Depth16 | PixelFormat::Ir16 => Err(DecodeError::NotColor { format: image.format.name() }),
        }
    }
}

fn check_even_width(format: &'static str, width: u32, height: u32) -> Result<(), DecodeError> {
    if width % 2 == 1 {
        return Err(DecodeError::OddWidth { format, width, height });
    }
    Ok(())
}

fn decode_jpeg(data: &[u8], width: u32, height: u32, out: &mut RgbImage) -> Result<(), DecodeError> {
    let options = DecoderOptions::default().jpeg_set_out_colorspace(ColorSpace::RGB);
    let mut decoder = JpegDecoder::new_with_options(ZCursor::new(data), options);
    let jpeg_error = |reason: String| DecodeError::Jpeg { width, height, reason };
    decoder.decode_headers().map_err(|e| jpeg_error(e.to_string()))?;
    let (got_w, got_h) = decoder.dimensions().ok_or_else(|| jpeg_error("no frame header".into()))?;
    if got_w as u32 != width || got_h as u32 != height {
        return Err(DecodeError::JpegSize { width, height, got_width: got_w as u32, got_height: got_h as u32 });
    }
    out.reset(width, height);
    decoder.decode_into(&mut out.data).map_err(|e| jpeg_error(e.to_string()))
}

/// BT.601 limited range, fixed point with 8 fractional bits (the same integer maths libyuv uses, to
/// within rounding).
#[inline(always)]
fn yuv_to_rgb(y: u8, u: u8, v: u8) -> [u8; 3] {
    let c = (i32::from(y) - 16).max(0) * 298;
    let d = i32::from(u) - 128;
    let e = i32::from(v) - 128;
    let clamp = |x: i32| ((x + 128) >> 8).clamp(0, 255) as u8;
    [clamp(c + 409 * e), clamp(c - 100 * d - 208 * e), clamp(c + 516 * d)]
}

fn nv12_to_rgb(data: &[u8], width: usize, height: usize, out: &mut [u8]) {
    let (luma, chroma) = data.split_at(width * height);
    for row in 0..height {
        let y_row = &luma[row * width..(row + 1) * width];
        let uv_row = &chroma[(row / 2) * width..(row / 2) * width + width];
        let out_row = &mut out[row * width * 3..(row + 1) * width * 3];
        for (pair, (ys, uv)) in out_row.chunks_exact_mut(6).zip(y_row.chunks_exact(2).zip(uv_row.chunks_exact(2))) {
            pair[..3].copy_from_slice(&yuv_to_rgb(ys[0], uv[0], uv[1]));
            pair[3..].copy_from_slice(&yuv_to_rgb(ys[1], uv[0], uv[1]));
        }
    }
}

fn yuy2_to_rgb(data: &[u8], out: &mut [u8]) {
    for (pair, yuyv) in out.chunks_exact_mut(6).zip(data.chunks_exact(4)) {
        pair[..3].copy_from_slice(&yuv_to_rgb(yuyv[0], yuyv[1], yuyv[3]));
        pair[3..].copy_from_slice(&yuv_to_rgb(yuyv[2], yuyv[1], yuyv[3]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vfa_backend::Timestamp;

    fn image(format: PixelFormat, w: u32, h: u32, data: Vec<u8>) -> Image {
        Image::new(format, w, h, data, Timestamp::default()).expect("valid test image")
    }

    #[test]
    fn yuv_reference_colours() {
        // Limited-range black, white and the BT.601 primaries (values from the standard's 8-bit table).
        assert_eq!(yuv_to_rgb(16, 128, 128), [0, 0, 0]);
        assert_eq!(yuv_to_rgb(235, 128, 128), [255, 255, 255]);
        let red = yuv_to_rgb(81, 90, 240);
        assert!(red[0] >= 253 && red[1] <= 2 && red[2] <= 2, "{red:?}");
        let blue = yuv_to_rgb(41, 240, 110);
        assert!(blue[2] >= 253 && blue[0] <= 2 && blue[1] <= 2, "{blue:?}");
    }

    #[test]
    fn nv12_uses_one_chroma_sample_per_2x2_block() {
        // 4x2: left 2x2 block red chroma, right block blue chroma, all luma of the primary.
        let y = vec![81, 81, 41, 41, 81, 81, 41, 41];
        let uv = vec![90, 240, 240, 110];
        let rgb = ColorDecoder::new().decode(&image(PixelFormat::Nv12, 4, 2, [y, uv].concat())).expect("nv12");
        assert!(rgb.pixel(1, 1).expect("in image")[0] > 250);
        assert!(rgb.pixel(2, 0).expect("in image")[2] > 250);
    }

    #[test]
    fn yuy2_and_bgra() {
        let rgb = ColorDecoder::new().decode(&image(PixelFormat::Yuy2, 2, 1, vec![235, 128, 16, 128])).expect("yuy2");
        assert_eq!(rgb.data, vec![255, 255, 255, 0, 0, 0]);
        let rgb = ColorDecoder::new().decode(&image(PixelFormat::Bgra, 1, 1, vec![1, 2, 3, 255])).expect("bgra");
        assert_eq!(rgb.data, vec![3, 2, 1]);
    }

    #[test]
    fn jpeg_round_trip_through_an_encoder() {
        // Encode a known gradient with the `image` crate's encoder, decode with ours.
        let (w, h) = (64u32, 48u32);
        let mut rgb = Vec::new();
        for y in 0..h {
            for x in 0..w {
                rgb.extend_from_slice(&[(x * 4) as u8, (y * 5) as u8, 128]);
            }
        }
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 95)
            .encode(&rgb, w, h, image::ExtendedColorType::Rgb8)
            .expect("encode");
        let out = ColorDecoder::new().decode(&image(PixelFormat::Mjpeg, w, h, jpeg)).expect("decode");
        let max_err = out.data.iter().zip(&rgb).map(|(a, b)| (i32::from(*a) - i32::from(*b)).abs()).max();
        assert!(max_err.expect("pixels") <= 12, "max error {max_err:?}");
    }

    #[test]
    fn bad_jpeg_and_wrong_size_are_errors() {
        let err = ColorDecoder::new().decode(&image(PixelFormat::Mjpeg, 8, 8, vec![0xFF, 0xD8, 0x00])).unwrap_err();
        assert!(matches!(err, DecodeError::Jpeg { .. }), "{err}");
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new(&mut jpeg).encode(&[0u8; 16 * 8 * 3], 16, 8, image::ExtendedColorType::Rgb8).expect("encode");
        let err = ColorDecoder::new().decode(&image(PixelFormat::Mjpeg, 8, 8, jpeg)).unwrap_err();
        assert!(matches!(err, DecodeError::JpegSize { got_width: 16, .. }), "{err}");
        let depth = image(PixelFormat::Depth16, 1, 1, vec![0, 0]);
        assert!(ColorDecoder::new().decode(&depth).is_err());
    }

    #[test]
    fn short_uncompressed_buffer_is_an_error_not_a_panic() {
        for format in [PixelFormat::Nv12, PixelFormat::Yuy2, PixelFormat::Bgra, PixelFormat::Rgb8] {
            let mut img = image(format, 4, 2, vec![0; format.expected_len(4, 2).expect("uncompressed")]);
            img.data.pop();
            let err = ColorDecoder::new().decode(&img).unwrap_err();
            assert!(matches!(err, DecodeError::Size { got, expected, .. } if got + 1 == expected), "{err}");
        }
    }
}
