//! Rotated rectangles in an image and the resampling of one into a square network input.
//!
//! Coordinates are continuous image pixels: pixel (i, j) covers [i, i+1) × [j, j+1), so its centre is at
//! (i + 0.5, j + 0.5). A rectangle of side `s` sampled into an `n × n` tensor maps tensor pixel centre (u + 0.5)
//! to `centre + R(rotation)·((u + 0.5)/n − 0.5)·s`; model outputs given in tensor pixels map back the same way.

use glam::Vec2;

use crate::color::RgbImage;

/// A rectangle in image pixels, rotated by `rotation` radians about its centre (positive turns +x towards +y,
/// i.e. clockwise on screen, as MediaPipe's `NormalizedRect.rotation`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotatedRect {
    pub center: Vec2,
    pub width: f32,
    pub height: f32,
    pub rotation: f32,
}

impl RotatedRect {
    /// The square letterbox of a whole image: what a detector with a square input sees when the aspect ratio is
    /// kept (the padding is sampled as black).
    pub fn letterbox(width: u32, height: u32) -> RotatedRect {
        let side = width.max(height) as f32;
        RotatedRect {
            center: Vec2::new(width as f32 / 2.0, height as f32 / 2.0),
            width: side,
            height: side,
            rotation: 0.0,
        }
    }

    /// Image point of a point given in the rectangle's unit square ((0,0) = top-left corner, (1,1) = bottom-right).
    pub fn to_image(&self, unit: Vec2) -> Vec2 {
        let local = Vec2::new((unit.x - 0.5) * self.width, (unit.y - 0.5) * self.height);
        let (sin, cos) = self.rotation.sin_cos();
        self.center + Vec2::new(cos * local.x - sin * local.y, sin * local.x + cos * local.y)
    }

    /// The inverse of [`RotatedRect::to_image`].
    pub fn to_unit(&self, image: Vec2) -> Vec2 {
        let d = image - self.center;
        let (sin, cos) = self.rotation.sin_cos();
        let local = Vec2::new(cos * d.x + sin * d.y, -sin * d.x + cos * d.y);
        Vec2::new(local.x / self.width + 0.5, local.y / self.height + 0.5)
    }

    /// The four corners, clockwise on screen from the top-left.
    pub fn corners(&self) -> [Vec2; 4] {
        [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), Vec2::new(1.0, 1.0), Vec2::new(0.0, 1.0)].map(|c| self.to_image(c))
    }
}

/// What a sample outside the image reads. MediaPipe pads the detector's letterbox with black and extends the
/// landmarker's crop by repeating edge pixels; matching each keeps results equal to MediaPipe's near borders.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Border {
    Black,
    Replicate,
}

/// Samples `rect` of `image` into an `size × size × 3` f32 tensor (NHWC without the batch axis), bilinear,
/// mapping 0..255 to `range.0..range.1`.
pub fn sample_rect(
    image: &RgbImage,
    rect: &RotatedRect,
    size: usize,
    range: (f32, f32),
    border: Border,
    out: &mut Vec<f32>,
) {
    out.clear();
    out.resize(size * size * 3, 0.0);
    let scale = (range.1 - range.0) / 255.0;
    let offset = range.0;
    let (w, h) = (image.width as i64, image.height as i64);
    let step = 1.0 / size as f32;
    // Image position of tensor pixel (u, v)'s centre is origin + u·du + v·dv: an affine map, so walk it.
    let origin = rect.to_image(Vec2::splat(0.5 * step));
    let du = rect.to_image(Vec2::new(1.5 * step, 0.5 * step)) - origin;
    let dv = rect.to_image(Vec2::new(0.5 * step, 1.5 * step)) - origin;
    let fetch = |x: i64, y: i64| -> [f32; 3] {
        let (x, y) = match border {
            Border::Replicate => (x.clamp(0, w - 1), y.clamp(0, h - 1)),
            Border::Black if x < 0 || y < 0 || x >= w || y >= h => return [0.0; 3],
            Border::Black => (x, y),
        };
        let i = 3 * (y as usize * w as usize + x as usize);
        match image.data.get(i..i + 3) {
            Some(p) => [p[0] as f32, p[1] as f32, p[2] as f32],
            None => [0.0; 3],
        }
    };
    let row_len = w as usize * 3;
    for v in 0..size {
        let row_start = origin + dv * v as f32;
        for u in 0..size {
            // Continuous coordinate → sample grid where integer k is the centre of pixel k.
            let p = row_start + du * u as f32 - Vec2::splat(0.5);
            let (x0, y0) = (p.x.floor(), p.y.floor());
            let (fx, fy) = (p.x - x0, p.y - y0);
            let (x0, y0) = (x0 as i64, y0 as i64);
            let o = 3 * (v * size + u);
            let Some(px) = out.get_mut(o..o + 3) else { continue };
            // Fast path, the common case: all four taps inside the image, read straight from the rows.
            if x0 >= 0 && y0 >= 0 && x0 + 1 < w && y0 + 1 < h {
                let i = y0 as usize * row_len + x0 as usize * 3;
                if let (Some(top), Some(bottom)) = (image.data.get(i..i + 6), image.data.get(i + row_len..i + row_len + 6)) {
                    for ch in 0..3 {
                        let t = f32::from(top[ch]) + (f32::from(top[ch + 3]) - f32::from(top[ch])) * fx;
                        let b = f32::from(bottom[ch]) + (f32::from(bottom[ch + 3]) - f32::from(bottom[ch])) * fx;
                        px[ch] = (t + (b - t) * fy) * scale + offset;
                    }
                    continue;
                }
            }
            let a = fetch(x0, y0);
            let b = fetch(x0 + 1, y0);
            let c = fetch(x0, y0 + 1);
            let d = fetch(x0 + 1, y0 + 1);
            for ch in 0..3 {
                let top = a[ch] + (b[ch] - a[ch]) * fx;
                let bottom = c[ch] + (d[ch] - c[ch]) * fx;
                px[ch] = (top + (bottom - top) * fy) * scale + offset;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gradient(width: u32, height: u32) -> RgbImage {
        let mut data = Vec::new();
        for y in 0..height {
            for x in 0..width {
                data.extend_from_slice(&[x as u8, y as u8, 100]);
            }
        }
        RgbImage { width, height, data }
    }

    #[test]
    fn unit_and_image_coordinates_are_inverse_for_rotated_rects() {
        let rect = RotatedRect { center: Vec2::new(40.0, 30.0), width: 20.0, height: 10.0, rotation: 0.7 };
        for unit in [Vec2::new(0.0, 0.0), Vec2::new(0.3, 0.9), Vec2::new(1.0, 0.5)] {
            let back = rect.to_unit(rect.to_image(unit));
            assert!((back - unit).length() < 1e-5, "{unit} -> {back}");
        }
        // Positive rotation turns the rect's +x axis towards image +y.
        let quarter = RotatedRect { rotation: std::f32::consts::FRAC_PI_2, ..rect };
        let right_middle = quarter.to_image(Vec2::new(1.0, 0.5));
        assert!((right_middle - Vec2::new(40.0, 40.0)).length() < 1e-4, "{right_middle}");
    }

    #[test]
    fn identity_crop_reproduces_pixels_and_maps_the_range() {
        let image = gradient(8, 8);
        let rect = RotatedRect { center: Vec2::new(4.0, 4.0), width: 8.0, height: 8.0, rotation: 0.0 };
        let mut out = Vec::new();
        sample_rect(&image, &rect, 8, (0.0, 255.0), Border::Black, &mut out);
        for y in 0..8 {
            for x in 0..8 {
                let o = 3 * (y * 8 + x);
                assert!((out[o] - x as f32).abs() < 1e-4 && (out[o + 1] - y as f32).abs() < 1e-4);
            }
        }
        sample_rect(&image, &rect, 8, (-1.0, 1.0), Border::Black, &mut out);
        assert!((out[2] - (100.0 / 255.0 * 2.0 - 1.0)).abs() < 1e-5);
    }

    #[test]
    fn half_scale_crop_averages_and_outside_is_black() {
        let image = gradient(8, 8);
        // A 2× downsample: tensor pixel u covers image pixels 2u and 2u+1, its centre at 2u+1 (between them).
        let rect = RotatedRect { center: Vec2::new(4.0, 4.0), width: 8.0, height: 8.0, rotation: 0.0 };
        let mut out = Vec::new();
        sample_rect(&image, &rect, 4, (0.0, 255.0), Border::Black, &mut out);
        assert!((out[3] - 2.5).abs() < 1e-4, "{}", out[3]);
        // A rect hanging off the left edge: its first column is outside the image.
        let off = RotatedRect { center: Vec2::new(0.0, 4.0), width: 8.0, height: 8.0, rotation: 0.0 };
        sample_rect(&image, &off, 8, (0.0, 255.0), Border::Black, &mut out);
        assert_eq!(&out[0..3], &[0.0, 0.0, 0.0]);
        sample_rect(&image, &off, 8, (0.0, 255.0), Border::Replicate, &mut out);
        assert_eq!(&out[0..3], &[0.0, 0.0, 100.0], "edge column repeated");
    }
}
