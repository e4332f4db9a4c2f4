//! Drawing marks on an RGB8 buffer: dots, lines and polygons for overlays people look at.

use glam::Vec2;

/// A view of a tightly packed RGB8 image to draw on. Marks outside the image are clipped.
pub struct Canvas<'a> {
    rgb: &'a mut [u8],
    width: usize,
    height: usize,
    /// Row stride in pixels (a canvas may be the left part of a wider image).
    stride: usize,
}

impl<'a> Canvas<'a> {
    /// A canvas over `rgb`, which must hold `stride × height` pixels; `width ≤ stride` of each row are drawn on.
    pub fn new(rgb: &'a mut [u8], width: usize, height: usize, stride: usize) -> Option<Canvas<'a>> {
        (width <= stride && rgb.len() >= stride * height * 3).then_some(Canvas { rgb, width, height, stride })
    }

    pub fn set(&mut self, x: i64, y: i64, color: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let at = (y as usize * self.stride + x as usize) * 3;
            self.rgb[at..at + 3].copy_from_slice(&color);
        }
    }

    /// A filled square of side 2·radius + 1 centred on the pixel containing `center`.
    pub fn dot(&mut self, center: Vec2, radius: i64, color: [u8; 3]) {
        if !center.is_finite() {
            return;
        }
        let (cx, cy) = (center.x.floor() as i64, center.y.floor() as i64);
        for y in cy - radius..=cy + radius {
            for x in cx - radius..=cx + radius {
                self.set(x, y, color);
            }
        }
    }

    /// A one-pixel line from `a` to `b`.
    pub fn line(&mut self, a: Vec2, b: Vec2, color: [u8; 3]) {
        if !(a.is_finite() && b.is_finite()) {
            return;
        }
        let steps = (b - a).abs().max_element().ceil().clamp(1.0, 1e5) as usize;
        for i in 0..=steps {
            let p = a + (b - a) * (i as f32 / steps as f32);
            self.set(p.x.floor() as i64, p.y.floor() as i64, color);
        }
    }

    /// A closed polygon through `points`.
    pub fn polygon(&mut self, points: &[Vec2], color: [u8; 3]) {
        for (i, &p) in points.iter().enumerate() {
            self.line(p, points[(i + 1) % points.len()], color);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marks_land_on_the_right_pixels_and_clip_at_the_edges() {
        let mut rgb = vec![0u8; 4 * 3 * 3];
        let mut canvas = Canvas::new(&mut rgb, 3, 3, 4).unwrap();
        canvas.dot(Vec2::new(0.5, 0.5), 1, [9, 9, 9]);
        canvas.line(Vec2::new(0.5, 2.5), Vec2::new(2.5, 2.5), [1, 2, 3]);
        // Column 3 is outside the canvas width (but inside the stride): never drawn.
        canvas.set(3, 0, [7, 7, 7]);
        let px = |x: usize, y: usize| &rgb[(y * 4 + x) * 3..(y * 4 + x) * 3 + 3];
        assert_eq!(px(0, 0), &[9, 9, 9]);
        assert_eq!(px(1, 1), &[9, 9, 9]);
        assert_eq!(px(2, 1), &[0, 0, 0]);
        assert_eq!(px(2, 2), &[1, 2, 3]);
        assert_eq!(px(3, 0), &[0, 0, 0]);
        assert!(Canvas::new(&mut [0u8; 5], 3, 3, 4).is_none());
    }
}
