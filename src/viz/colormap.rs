//! Depth to colour: a rainbow ramp red → yellow → green → cyan → blue, near = red, far = blue. Simple and
//! exactly defined (four linear segments), so pictures from different versions compare.

/// The depth range mapped onto the colormap; pixels outside are clamped, invalid (0) pixels are black.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthRange {
    pub near_mm: u16,
    pub far_mm: u16,
}

impl DepthRange {
    /// A robust range from the valid pixels: the 2nd and 98th percentiles, so a few outliers do not wash
    /// the picture out.
    pub fn from_percentiles(depth_mm: &[u16]) -> DepthRange {
        let mut valid: Vec<u16> = depth_mm.iter().copied().filter(|&d| d > 0).collect();
        if valid.is_empty() {
            return DepthRange { near_mm: 1, far_mm: 2 };
        }
        valid.sort_unstable();
        let at = |q: f64| valid[((valid.len() - 1) as f64 * q).round() as usize];
        let (near_mm, far_mm) = (at(0.02), at(0.98));
        DepthRange { near_mm, far_mm: far_mm.max(near_mm.saturating_add(1)) }
    }
}

/// The ramp at t ∈ [0, 1]: 0 = red, 0.25 = yellow, 0.5 = green, 0.75 = cyan, 1 = blue.
pub fn rainbow(t: f32) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0) * 4.0;
    let f = |x: f32| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
    match t {
        t if t < 1.0 => [255, f(t), 0],
        t if t < 2.0 => [f(2.0 - t), 255, 0],
        t if t < 3.0 => [0, 255, f(t - 2.0)],
        t => [0, f(4.0 - t), 255],
    }
}

/// Colourises a depth image: near = red, far = blue, no measurement = black.
pub fn colorize_depth(depth_mm: &[u16], range: DepthRange) -> Vec<u8> {
    let span = f32::from(range.far_mm.saturating_sub(range.near_mm)).max(1.0);
    let mut out = Vec::with_capacity(depth_mm.len() * 3);
    for &d in depth_mm {
        if d == 0 {
            out.extend_from_slice(&[0, 0, 0]);
        } else {
            let t = (f32::from(d.saturating_sub(range.near_mm))) / span;
            out.extend_from_slice(&rainbow(t));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn near_is_red_far_is_blue_invalid_is_black() {
        let range = DepthRange { near_mm: 500, far_mm: 1500 };
        let rgb = colorize_depth(&[500, 1500, 0], range);
        assert_eq!(&rgb[0..3], &[255, 0, 0], "near is red");
        assert_eq!(&rgb[3..6], &[0, 0, 255], "far is blue");
        assert_eq!(rainbow(0.5), [0, 255, 0]);
        assert_eq!(&rgb[6..9], &[0, 0, 0]);
    }

    #[test]
    fn percentile_range_ignores_outliers() {
        let mut depth = vec![1000u16; 1000];
        depth[0] = 60000;
        depth[1] = 0;
        let r = DepthRange::from_percentiles(&depth);
        assert_eq!(r.near_mm, 1000);
        assert!(r.far_mm <= 1001);
    }
}
