//! An RGB8 texture with bilinear sampling.

use std::path::Path;

use glam::{Vec2, Vec3};

/// A row-major RGB8 image, row 0 at the top. UV (0, 0) is the top-left corner of pixel (0, 0) and
/// (1, 1) the bottom-right corner of the last pixel (glTF convention); texel centres sit at
/// ((i + 0.5)/width, (j + 0.5)/height). Sampling wraps (repeat), the glTF default.
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<[u8; 3]>,
}

#[derive(Debug, thiserror::Error)]
pub enum TextureError {
    #[error("texture {path}: {source}")]
    Decode {
        path: String,
        source: image::ImageError,
    },
    #[error("texture {what}: {width}×{height} needs {expected} pixels, got {got}")]
    Size {
        what: String,
        width: u32,
        height: u32,
        expected: usize,
        got: usize,
    },
}

impl Texture {
    pub fn new(width: u32, height: u32, rgb: Vec<[u8; 3]>) -> Result<Texture, TextureError> {
        let expected = width as usize * height as usize;
        if rgb.len() != expected || expected == 0 {
            return Err(TextureError::Size {
                what: "buffer".into(),
                width,
                height,
                expected,
                got: rgb.len(),
            });
        }
        Ok(Texture { width, height, rgb })
    }

    /// Decodes a PNG or JPEG file (any channel layout; alpha is dropped).
    pub fn load(path: &Path) -> Result<Texture, TextureError> {
        let img = image::open(path).map_err(|source| TextureError::Decode {
            path: path.display().to_string(),
            source,
        })?;
        Ok(Texture::from_image(img))
    }

    pub fn from_image(img: image::DynamicImage) -> Texture {
        let rgb = img.into_rgb8();
        let (width, height) = rgb.dimensions();
        let pixels = rgb.pixels().map(|p| p.0).collect();
        Texture {
            width,
            height,
            rgb: pixels,
        }
    }

    fn texel(&self, x: i64, y: i64) -> Vec3 {
        let (w, h) = (i64::from(self.width), i64::from(self.height));
        let i = (y.rem_euclid(h) * w + x.rem_euclid(w)) as usize;
        let [r, g, b] = self.rgb.get(i).copied().unwrap_or([0, 0, 0]);
        Vec3::new(f32::from(r), f32::from(g), f32::from(b)) / 255.0
    }

    /// Bilinear sample at `uv`, RGB in [0, 1] (the stored values, no colour-space conversion).
    pub fn sample_bilinear(&self, uv: Vec2) -> Vec3 {
        if self.width == 0 || self.height == 0 || !uv.is_finite() {
            return Vec3::ZERO;
        }
        let x = uv.x * self.width as f32 - 0.5;
        let y = uv.y * self.height as f32 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (xi, yi) = (x0 as i64, y0 as i64);
        let top = self.texel(xi, yi).lerp(self.texel(xi + 1, yi), fx);
        let bottom = self.texel(xi, yi + 1).lerp(self.texel(xi + 1, yi + 1), fx);
        top.lerp(bottom, fy)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort on unexpected failures
mod tests {
    use super::*;

    #[test]
    fn bilinear_hits_texel_centres_and_interpolates() {
        // 2×1 texture: black, white.
        let t = Texture::new(2, 1, vec![[0, 0, 0], [255, 255, 255]]).unwrap();
        assert!((t.sample_bilinear(Vec2::new(0.25, 0.5)) - Vec3::ZERO).length() < 1e-6);
        assert!((t.sample_bilinear(Vec2::new(0.75, 0.5)) - Vec3::ONE).length() < 1e-6);
        // Halfway between centres.
        assert!((t.sample_bilinear(Vec2::new(0.5, 0.5)) - Vec3::splat(0.5)).length() < 1e-6);
        // u = 0.625 lies three quarters of the way from texel centre 0 (u 0.25) to centre 1 (u 0.75).
        assert!((t.sample_bilinear(Vec2::new(0.625, 0.5)).x - 0.75).abs() < 1e-6);
        // Wrap: u = 0 is halfway between the last and first texel.
        assert!((t.sample_bilinear(Vec2::new(0.0, 0.5)).x - 0.5).abs() < 1e-6);
    }

    #[test]
    fn wrong_buffer_size_is_an_error() {
        assert!(Texture::new(2, 2, vec![[0; 3]; 3]).is_err());
    }
}
