//! Lifting image positions to 3-D: sample the animated depth, de-normalise it with the rig's depth range,
//! unproject through P⁻¹.
//!
//! A controller's translation is `new − old`, both unprojected: `new` at its pixel in the animated image
//! with the predicted depth there, `old` at its source pixel with the *source render's* depth sampled the
//! same way (when the retargeter is given the source render; otherwise its rest position, which is the
//! same point up to the depth sampler's bias). Using the same sampler on both ends cancels that bias
//! (bilinear depth across a curved or steep surface, pixel quantisation), so an animated frame that
//! reproduces the source gives exactly zero motion instead of a sub-pixel drift on the nose and rim.

use glam::{Mat4, Vec2, Vec3, Vec4};
use vfa_geometry::camera::Camera;

use crate::avatar::DepthRange;

/// Normalised depths at or below this are background (the convention says background is exactly −1;
/// the slack absorbs float noise in network output).
pub const BACKGROUND_DEPTH_MAX: f32 = -1.0 + 1e-4;

/// [`Camera::unproject`] with P⁻¹ and the inverse view computed once (they are 4×4 inverses, too dear to
/// redo per controller), and multiplied together: one 4×4 product per point (the source-surface tracking
/// lifts 9 pixels per controller).
#[derive(Debug, Clone, Copy)]
pub struct Lifter {
    clip_from_camera: Mat4,
    world_from_clip: Mat4,
    width: f32,
    height: f32,
    /// Image pixels per animated-frame pixel (1 when the frame is at the render size).
    pub image_from_frame: f32,
}

impl Lifter {
    pub fn new(camera: &Camera, frame_size: u32) -> Lifter {
        Lifter {
            clip_from_camera: camera.clip_from_camera,
            world_from_clip: camera.world_from_camera() * camera.camera_from_clip(),
            width: camera.width as f32,
            height: camera.height as f32,
            image_from_frame: camera.width as f32 / frame_size.max(1) as f32,
        }
    }

    /// The world point at a camera-image pixel and view depth (same maths as [`Camera::unproject`]).
    pub fn unproject(&self, pixel: Vec2, view_depth: f32) -> Vec3 {
        // Only P's z and w rows act on a point on the axis (0, 0, −d, 1).
        let (p, v) = (&self.clip_from_camera, Vec4::new(0.0, 0.0, -view_depth, 1.0));
        let ndc_z = p.row(2).dot(v) / p.row(3).dot(v);
        self.at_ndc_depth(pixel, ndc_z)
    }

    /// The world point at a pixel and NDC depth (−1 near, 1 far): a point on the pixel's ray for any depth.
    pub fn at_ndc_depth(&self, pixel: Vec2, ndc_z: f32) -> Vec3 {
        let ndc = Vec2::new(2.0 * pixel.x / self.width - 1.0, 1.0 - 2.0 * pixel.y / self.height);
        let h = self.world_from_clip * Vec4::new(ndc.x, ndc.y, ndc_z, 1.0);
        h.truncate() / h.w
    }
}

/// Bilinear depth at a continuous pixel position over the *foreground* samples only (weights
/// renormalised over the corners that are not background), so a controller next to a silhouette or the
/// open mouth does not average in the background's −1. `None` when all four corners are background or
/// the position is outside the image.
pub fn sample_foreground(depth: &[f32], size: u32, p: Vec2, is_foreground: impl Fn(f32) -> bool) -> Option<f32> {
    let n = size as usize;
    let s = size as f32;
    if n == 0 || depth.len() != n * n || !(p.x >= 0.0 && p.y >= 0.0 && p.x < s && p.y < s) {
        return None;
    }
    let max = (size - 1) as f32;
    let u = (p.x - 0.5).clamp(0.0, max);
    let v = (p.y - 0.5).clamp(0.0, max);
    let (x0, y0) = (u.floor() as usize, v.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(n - 1), (y0 + 1).min(n - 1));
    let (fx, fy) = (u - x0 as f32, v - y0 as f32);
    let corners = [(x0, y0, (1.0 - fx) * (1.0 - fy)), (x1, y0, fx * (1.0 - fy)), (x0, y1, (1.0 - fx) * fy), (x1, y1, fx * fy)];
    let (mut sum, mut weight) = (0.0f32, 0.0f32);
    for (x, y, w) in corners {
        let d = depth[y * n + x];
        if is_foreground(d) && w > 0.0 {
            sum += w * d;
            weight += w;
        }
    }
    // A corner at exactly zero weight still counts when it is the only foreground one (p on a centre).
    if weight <= 0.0 {
        let d = depth[(v.round() as usize).min(n - 1) * n + (u.round() as usize).min(n - 1)];
        return is_foreground(d).then_some(d);
    }
    Some(sum / weight)
}

/// The view depth of an animated frame at a frame pixel: foreground-bilinear normalised depth,
/// de-normalised with the rig's range.
pub fn animated_view_depth(depth: &[f32], size: u32, p: Vec2, range: &DepthRange) -> Option<f32> {
    sample_foreground(depth, size, p, |d| d > BACKGROUND_DEPTH_MAX).map(|d| range.view_from_normalized(d))
}

/// The view depth of a source render (view depth, 0 = background) at a pixel.
pub fn render_view_depth(depth: &[f32], size: u32, p: Vec2) -> Option<f32> {
    sample_foreground(depth, size, p, |d| d > 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use vfa_geometry::camera::look_at;

    #[test]
    fn lifter_matches_camera_unproject() {
        let view = look_at(Vec3::new(0.5, 1.0, 30.0), Vec3::new(0.0, 0.5, 0.0), Vec3::Y);
        let cam = Camera::perspective(0.3, 256, 256, 10.0, 80.0, view).unwrap();
        let lifter = Lifter::new(&cam, 256);
        for (px, d) in [(Vec2::new(10.5, 200.25), 25.0), (Vec2::new(128.0, 128.0), 31.0), (Vec2::new(250.0, 3.0), 40.0)] {
            let a = lifter.unproject(px, d);
            let b = cam.unproject(px, d);
            assert!((a - b).length() < 1e-5 * b.length(), "{a} vs {b}");
            let back = cam.project(a).unwrap();
            assert!((back.pixel - px).length() < 1e-2 && (back.view_depth - d).abs() < 1e-3);
        }
        assert_eq!(Lifter::new(&cam, 128).image_from_frame, 2.0);
    }

    #[test]
    fn foreground_bilinear_skips_background() {
        // 2×2 image: depths 1, 3 on top, background −1 below.
        let depth = [0.2, 0.6, -1.0, -1.0];
        let fg = |d: f32| d > BACKGROUND_DEPTH_MAX;
        // Halfway between the top centres: (0.2 + 0.6)/2.
        let top = sample_foreground(&depth, 2, Vec2::new(1.0, 0.5), fg).unwrap();
        assert!((top - 0.4).abs() < 1e-6);
        // At the image centre the background corners are dropped, not averaged in.
        let mid = sample_foreground(&depth, 2, Vec2::new(1.0, 1.0), fg).unwrap();
        assert!((mid - 0.4).abs() < 1e-6, "{mid}");
        assert!(sample_foreground(&depth, 2, Vec2::new(0.5, 1.5), fg).is_none());
        assert!(sample_foreground(&depth, 2, Vec2::new(-0.1, 0.5), fg).is_none());
        let range = DepthRange { near: 10.0, far: 20.0 };
        let view = animated_view_depth(&depth, 2, Vec2::new(0.5, 0.5), &range).unwrap();
        assert!((view - 14.0).abs() < 1e-5, "{view}");
    }
}
