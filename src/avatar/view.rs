//! The avatar's source view: the render camera, the source render (the avatar image the animation model
//! sees), its depth range, and where each controller appears in it.

use glam::{Vec2, Vec3};
use vfa_geometry::camera::{Camera, CameraError, FaceFraming};
use vfa_geometry::render::{render, RenderError, RenderMesh, RenderOutput, RenderSettings, BACKGROUND};
use vfa_geometry::AvatarMesh;

use super::rig::DepthRange;

/// The direction the avatar faces (DESIGN.md: +Z front, +Y up); the camera looks along −Z.
pub const AVATAR_FRONT: Vec3 = Vec3::Z;

/// The depth range is the foreground's view-depth span padded by this fraction of the span on each side,
/// so the rest surface maps strictly inside (−1, 1) and the animated face can come a little nearer or
/// farther before it clips.
pub const DEPTH_MARGIN_FRACTION: f32 = 0.1;

/// A controller whose projected depth lies behind the rendered surface by more than this many mean edge
/// lengths is occluded.
const OCCLUSION_TOLERANCE_EDGES: f32 = 1.0;

/// Render size at which [`SourceView::locate`] searches a 3×3 pixel neighbourhood; larger renders search
/// proportionally more pixels, so visibility does not depend on the resolution.
const LOCATE_REFERENCE_SIZE: u32 = 256;

/// Why a controller cannot be seen in the source render.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Hidden {
    /// Behind the camera or outside the image.
    OffScreen,
    /// Another part of the avatar is in front of it.
    Occluded,
}

impl std::fmt::Display for Hidden {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Hidden::OffScreen => "off screen",
            Hidden::Occluded => "occluded",
        })
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error("cannot frame the avatar: {0}")]
    Camera(#[from] CameraError),
    #[error("cannot render the avatar: {0}")]
    Render(#[from] RenderError),
    #[error("the source render of the avatar is empty (no foreground pixel at {size}×{size})")]
    EmptyRender { size: u32 },
}

/// The source view of an avatar at one render size.
pub struct SourceView {
    pub camera: Camera,
    pub render: RenderOutput,
    pub depth_range: DepthRange,
    occlusion_tolerance: f32,
}

impl SourceView {
    /// Frames the avatar with [`Camera::frame_face`] (default framing) on a `size`² image and renders it.
    pub fn new(avatar: &AvatarMesh, size: u32) -> Result<SourceView, ViewError> {
        let camera = Camera::frame_face(&avatar.bounding_box(), AVATAR_FRONT, size, size, &FaceFraming::default())?;
        let render = render(&RenderMesh::from_avatar(avatar), &camera, &RenderSettings::default())?;
        let depth_range = foreground_depth_range(&render).ok_or(ViewError::EmptyRender { size })?;
        let occlusion_tolerance = OCCLUSION_TOLERANCE_EDGES * avatar.source.mean_edge_length();
        Ok(SourceView { camera, render, depth_range, occlusion_tolerance })
    }

    /// Where a point on the avatar appears in the source render (pixels, centres at +0.5), or why it
    /// cannot be seen. A point counts as visible when one of the pixels around its projection (3×3 at
    /// 256², scaled with the render size) shows the surface no nearer than the point minus the occlusion
    /// tolerance: points on the silhouette (whose own pixel may be background) stay visible, points behind
    /// another part do not.
    pub fn locate(&self, position: Vec3) -> Result<Vec2, Hidden> {
        let projected = self.camera.project(position).ok_or(Hidden::OffScreen)?;
        let pixel = projected.pixel;
        let (w, h) = (self.render.width as f32, self.render.height as f32);
        if !(pixel.x >= 0.0 && pixel.y >= 0.0 && pixel.x < w && pixel.y < h) {
            return Err(Hidden::OffScreen);
        }
        let (px, py) = (pixel.x as i64, pixel.y as i64);
        let r = i64::from((self.render.width.max(self.render.height) / LOCATE_REFERENCE_SIZE).max(1));
        for dy in -r..=r {
            for dx in -r..=r {
                let (x, y) = (px + dx, py + dy);
                if x < 0 || y < 0 || x >= i64::from(self.render.width) || y >= i64::from(self.render.height) {
                    continue;
                }
                let i = self.render.index(x as u32, y as u32);
                if self.render.triangle[i] != BACKGROUND
                    && self.render.depth[i] >= projected.view_depth - self.occlusion_tolerance
                {
                    return Ok(pixel);
                }
            }
        }
        Err(Hidden::Occluded)
    }
}

/// Foreground view-depth min/max padded by [`DEPTH_MARGIN_FRACTION`]; `None` without foreground.
pub fn foreground_depth_range(render: &RenderOutput) -> Option<DepthRange> {
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for (&d, &t) in render.depth.iter().zip(&render.triangle) {
        if t != BACKGROUND && d.is_finite() {
            lo = lo.min(d);
            hi = hi.max(d);
        }
    }
    if lo > hi {
        return None;
    }
    // A flat-on view of a plane has zero span; pad by a sliver of its depth instead.
    let margin = (DEPTH_MARGIN_FRACTION * (hi - lo)).max(1e-3 * hi.abs()).max(f32::MIN_POSITIVE);
    Some(DepthRange { near: (lo - margin).max(f32::MIN_POSITIVE), far: hi + margin })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_range_pads_the_foreground_span() {
        let mut r = RenderOutput::new(2, 1);
        r.depth = vec![2.0, 3.0];
        r.triangle = vec![0, 0];
        let range = foreground_depth_range(&r).unwrap();
        assert!((range.near - 1.9).abs() < 1e-6 && (range.far - 3.1).abs() < 1e-6, "{range:?}");
        // The surface maps strictly inside (−1, 1), nearest point towards +1.
        let (d_near, d_far) = (range.normalized_from_view(2.0), range.normalized_from_view(3.0));
        assert!((d_near - (1.0 - 2.0 * 0.1 / 1.2)).abs() < 1e-5 && d_near < 1.0);
        assert!(d_far > -1.0 && d_far < d_near);
        r.triangle = vec![BACKGROUND; 2];
        assert!(foreground_depth_range(&r).is_none());
    }
}
