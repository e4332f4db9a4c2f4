//! What the face front-end hands the animation network: the aligned, normalised RGBD crop of one capture.

use glam::{Vec2, Vec3};

use crate::face::BLENDSHAPE_COUNT;

/// The square of the colour image the crop shows, in colour-image pixels (continuous coordinates: pixel (i, j)
/// covers [i, i+1) × [j, j+1)). Crop pixel (u, v) of a `size`-pixel crop shows image point
/// `origin + ((u, v) + 0.5) · side / size`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CropBox {
    pub origin: Vec2,
    pub side: f32,
}

impl CropBox {
    pub fn image_from_crop(&self, crop_px: Vec2, size: u32) -> Vec2 {
        self.origin + crop_px * (self.side / size as f32)
    }

    pub fn crop_from_image(&self, image_px: Vec2, size: u32) -> Vec2 {
        (image_px - self.origin) * (size as f32 / self.side)
    }

    pub fn contains(&self, image_px: Vec2) -> bool {
        let d = image_px - self.origin;
        d.x >= 0.0 && d.y >= 0.0 && d.x < self.side && d.y < self.side
    }
}

/// How metric depth maps to the depth channel, fixed when the crop is locked so that depth motion (a head
/// moving towards the camera) shows in the frames instead of being normalised away:
/// `d = 1 − 2·(z − near)/(far − near)`, clamped to [−1, 1]: +1 at `near_mm`, −1 at `far_mm` and beyond, the
/// same "bigger = closer" convention as [`super::AnimatedFrame`]. Background (no depth, or outside
/// [near, far]) is exactly −1. The inverse is `z = near + (1 − d)/2 · (far − near)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthNormalization {
    pub near_mm: f32,
    pub far_mm: f32,
}

impl DepthNormalization {
    pub fn normalize(&self, z_mm: f32) -> f32 {
        (1.0 - 2.0 * (z_mm - self.near_mm) / (self.far_mm - self.near_mm)).clamp(-1.0, 1.0)
    }

    pub fn depth_mm(&self, d: f32) -> f32 {
        self.near_mm + (1.0 - d) * 0.5 * (self.far_mm - self.near_mm)
    }
}

/// Per-frame facts the later stages act on.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct AlignedQuality {
    /// The landmarker found the face in this frame.
    pub face_found: bool,
    /// The capture had depth (a colour-only capture gives a depth plane of −1 and no background removal).
    pub depth_present: bool,
    /// The crop and depth window were (re)locked on this frame: it is the new neutral frame.
    pub locked_here: bool,
    /// Share of the landmarks inside the crop (1.0 when the face is well framed; 0 when no face).
    pub landmarks_inside: f32,
    /// Share of the crop's pixels that are foreground (face and head within the depth window).
    pub foreground: f32,
}

/// One capture, aligned: 4 planes (R, G, B, D) of `size × size`, row-major, top row first, each in [−1, 1] with
/// background exactly −1 in all four. Colour is `c/255·2 − 1` on the foreground.
#[derive(Clone, Debug, PartialEq)]
pub struct AlignedFrame {
    pub frame_id: u64,
    /// Device timestamp of the colour image.
    pub timestamp_ns: u64,
    pub size: u32,
    /// Planar R, G, B, D: the network's 1×4×size×size input as is.
    pub rgbd: Vec<f32>,
    /// `None` until a face has been seen (the planes are then all background).
    pub crop: Option<CropBox>,
    pub depth: Option<DepthNormalization>,
    /// 478 landmarks in crop pixels (z scaled like x), when the face was found.
    pub landmarks: Option<Vec<Vec3>>,
    /// The 52 blendshape scores, when the face was found.
    pub blendshapes: Option<[f32; BLENDSHAPE_COUNT]>,
    pub quality: AlignedQuality,
}

impl AlignedFrame {
    pub fn plane(&self, channel: usize) -> &[f32] {
        let n = self.size as usize * self.size as usize;
        self.rgbd.get(channel * n..(channel + 1) * n).unwrap_or(&[])
    }

    /// The colour planes as RGB8 (for looking at).
    pub fn color_rgb8(&self) -> Vec<u8> {
        let n = self.size as usize * self.size as usize;
        let mut rgb = Vec::with_capacity(3 * n);
        for i in 0..n {
            for c in 0..3 {
                let v = self.rgbd.get(c * n + i).copied().unwrap_or(-1.0);
                rgb.push(((v + 1.0) * 127.5).round().clamp(0.0, 255.0) as u8);
            }
        }
        rgb
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_normalisation_round_trips_and_clamps() {
        let n = DepthNormalization { near_mm: 500.0, far_mm: 800.0 };
        assert_eq!(n.normalize(500.0), 1.0);
        assert_eq!(n.normalize(800.0), -1.0);
        assert_eq!(n.normalize(650.0), 0.0);
        assert_eq!(n.normalize(2000.0), -1.0);
        for z in [510.0, 600.0, 777.0] {
            assert!((n.depth_mm(n.normalize(z)) - z).abs() < 1e-3);
        }
    }

    #[test]
    fn crop_box_maps_both_ways() {
        let crop = CropBox { origin: Vec2::new(100.0, 50.0), side: 512.0 };
        assert_eq!(crop.image_from_crop(Vec2::new(128.0, 0.0), 256), Vec2::new(356.0, 50.0));
        assert_eq!(crop.crop_from_image(Vec2::new(356.0, 50.0), 256), Vec2::new(128.0, 0.0));
        assert!(crop.contains(Vec2::new(100.0, 50.0)) && !crop.contains(Vec2::new(612.0, 60.0)));
    }
}
