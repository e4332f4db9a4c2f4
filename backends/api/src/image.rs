//! One image of a capture, in the pixel format the backend produced it.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use crate::capture::Timestamp;
use crate::error::BackendError;

/// How the bytes of an [`Image`] are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PixelFormat {
    /// A complete JPEG bitstream (Azure Kinect colour, UVC cameras).
    Mjpeg,
    /// 4:2:0: a full-resolution Y plane followed by an interleaved half-resolution UV plane.
    Nv12,
    /// 4:2:2 packed Y0 U Y1 V.
    Yuy2,
    /// 8-bit B, G, R, A.
    Bgra,
    /// 8-bit R, G, B.
    Rgb8,
    /// Depth in millimetres, u16 little-endian; 0 = no measurement.
    Depth16,
    /// Infrared brightness, u16 little-endian.
    Ir16,
}

impl PixelFormat {
    /// Bytes per pixel for uncompressed formats (NV12 counts its average 1.5 as `None` too).
    pub fn bytes_per_pixel(self) -> Option<usize> {
        match self {
            PixelFormat::Mjpeg | PixelFormat::Nv12 => None,
            PixelFormat::Yuy2 | PixelFormat::Depth16 | PixelFormat::Ir16 => Some(2),
            PixelFormat::Rgb8 => Some(3),
            PixelFormat::Bgra => Some(4),
        }
    }

    /// The exact byte length of an uncompressed image, `None` for compressed formats.
    pub fn expected_len(self, width: u32, height: u32) -> Option<usize> {
        let pixels = width as usize * height as usize;
        match self {
            PixelFormat::Mjpeg => None,
            PixelFormat::Nv12 => Some(pixels + 2 * (width as usize).div_ceil(2) * (height as usize).div_ceil(2)),
            other => other.bytes_per_pixel().map(|b| b * pixels),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            PixelFormat::Mjpeg => "mjpeg",
            PixelFormat::Nv12 => "nv12",
            PixelFormat::Yuy2 => "yuy2",
            PixelFormat::Bgra => "bgra",
            PixelFormat::Rgb8 => "rgb8",
            PixelFormat::Depth16 => "depth16",
            PixelFormat::Ir16 => "ir16",
        }
    }

    pub fn from_name(name: &str) -> Option<PixelFormat> {
        Some(match name {
            "mjpeg" => PixelFormat::Mjpeg,
            "nv12" => PixelFormat::Nv12,
            "yuy2" => PixelFormat::Yuy2,
            "bgra" => PixelFormat::Bgra,
            "rgb8" => PixelFormat::Rgb8,
            "depth16" => PixelFormat::Depth16,
            "ir16" => PixelFormat::Ir16,
            _ => return None,
        })
    }
}

/// One image: format, size, the bytes as the device delivered them, and when it was taken.
///
/// Rows are tightly packed (stride = width × bytes per pixel) for every uncompressed format; backends
/// repack padded rows when they build the image, so consumers never deal with strides.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    pub format: PixelFormat,
    pub width: u32,
    pub height: u32,
    pub data: Vec<u8>,
    pub timestamp: Timestamp,
}

impl Image {
    /// Builds an image, checking that uncompressed data has exactly the size its format implies.
    pub fn new(
        format: PixelFormat,
        width: u32,
        height: u32,
        data: Vec<u8>,
        timestamp: Timestamp,
    ) -> Result<Image, BackendError> {
        if width == 0 || height == 0 {
            return Err(BackendError::bad_data(format!("{} image with zero size {width}x{height}", format.name())));
        }
        if let Some(expected) = format.expected_len(width, height) {
            if data.len() != expected {
                return Err(BackendError::bad_data(format!(
                    "{} image {width}x{height} must be {expected} bytes, got {}",
                    format.name(),
                    data.len()
                )));
            }
        }
        Ok(Image { format, width, height, data, timestamp })
    }

    /// Builds a Depth16 or Ir16 image from u16 values.
    pub fn from_u16(
        format: PixelFormat,
        width: u32,
        height: u32,
        values: &[u16],
        timestamp: Timestamp,
    ) -> Result<Image, BackendError> {
        let mut data = Vec::with_capacity(values.len() * 2);
        for v in values {
            data.extend_from_slice(&v.to_le_bytes());
        }
        Image::new(format, width, height, data, timestamp)
    }

    /// The pixels of a 16-bit image (Depth16, Ir16) as u16 values; borrowed when the buffer is aligned.
    pub fn as_u16(&self) -> Option<Cow<'_, [u16]>> {
        if !matches!(self.format, PixelFormat::Depth16 | PixelFormat::Ir16) {
            return None;
        }
        // The data is little-endian; on a little-endian host an aligned buffer can be borrowed directly.
        #[cfg(target_endian = "little")]
        if let Ok(values) = bytemuck::try_cast_slice::<u8, u16>(&self.data) {
            return Some(Cow::Borrowed(values));
        }
        Some(Cow::Owned(self.data.chunks_exact(2).map(|c| u16::from_le_bytes([c[0], c[1]])).collect()))
    }

    /// One 16-bit pixel, `None` outside the image or for other formats.
    pub fn u16_at(&self, x: u32, y: u32) -> Option<u16> {
        if !matches!(self.format, PixelFormat::Depth16 | PixelFormat::Ir16) || x >= self.width || y >= self.height {
            return None;
        }
        // The fields are public, so the buffer may be shorter than width × height says.
        let i = 2 * (y as usize * self.width as usize + x as usize);
        let bytes: [u8; 2] = self.data.get(i..i + 2)?.try_into().ok()?;
        Some(u16::from_le_bytes(bytes))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uncompressed_sizes_are_checked() {
        let ts = Timestamp::default();
        assert!(Image::new(PixelFormat::Depth16, 4, 2, vec![0; 16], ts).is_ok());
        let err = Image::new(PixelFormat::Depth16, 4, 2, vec![0; 15], ts).unwrap_err();
        assert!(err.to_string().contains("must be 16 bytes, got 15"), "{err}");
        assert_eq!(PixelFormat::Nv12.expected_len(4, 2), Some(12));
        assert!(Image::new(PixelFormat::Mjpeg, 4, 2, vec![1, 2, 3], ts).is_ok());
    }

    #[test]
    fn u16_access_is_little_endian() {
        let img = Image::from_u16(PixelFormat::Depth16, 2, 1, &[1939, 7], Timestamp::default()).expect("valid");
        assert_eq!(&img.data[..2], &1939u16.to_le_bytes());
        assert_eq!(img.u16_at(0, 0), Some(1939));
        assert_eq!(img.u16_at(2, 0), None);
        assert_eq!(img.as_u16().expect("16-bit").as_ref(), &[1939, 7]);
    }

    #[test]
    fn format_names_round_trip() {
        for f in [
            PixelFormat::Mjpeg,
            PixelFormat::Nv12,
            PixelFormat::Yuy2,
            PixelFormat::Bgra,
            PixelFormat::Rgb8,
            PixelFormat::Depth16,
            PixelFormat::Ir16,
        ] {
            assert_eq!(PixelFormat::from_name(f.name()), Some(f));
        }
    }
}
