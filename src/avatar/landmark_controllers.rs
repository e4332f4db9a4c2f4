//! Controllers found on the avatar itself: the face landmarker runs on the avatar's source render and each
//! landmark is bound to the mesh vertex under it, through the renderer's triangle ids (VFA's `get_keypoints`,
//! shared/notes/network.md §2.3).
//!
//! Kept, in VFA's order: the outer-lip landmarks whenever they land on the avatar (the mouth drives the most
//! visible motion), then every other landmark unless it is off the avatar (background pixel), next to a depth
//! jump (a silhouette or a nostril, where a one-pixel error moves it to another surface), or closer than the
//! minimum spacing to a controller already kept (too many controllers in one spot add cost, not motion).
//! VFA's extra rule that drops landmarks right of x = 205 px is left out: it is tied to that project's
//! renders and would drop one side of a frontal face.

use glam::Vec2;
use serde::Serialize;
use vfa_geometry::render::BACKGROUND;
use vfa_geometry::AvatarMesh;

use super::controllers::{ControllerBinding, ControllerSet};
use super::view::SourceView;
use crate::color::RgbImage;
use crate::face::landmarks::LIPS_OUTER;
use crate::face::{find_face, roi_from_landmarks, FaceError, FaceLandmarks, FaceModels, RotatedRect, MIN_PRESENCE};

/// Thresholds, at a 256-pixel render (VFA's size); pixel distances scale with the render size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LandmarkControllerParams {
    /// Minimum L1 distance between two kept controllers, pixels at 256².
    pub min_spacing_px: f32,
    /// Neighbours this far away (pixels at 256², 4-neighbourhood) are probed for a depth jump.
    pub jump_probe_px: f32,
    /// A depth difference above this share of the foreground depth span is a jump.
    pub jump_fraction: f32,
}

impl Default for LandmarkControllerParams {
    fn default() -> Self {
        LandmarkControllerParams { min_spacing_px: 10.0, jump_probe_px: 3.0, jump_fraction: 0.05 }
    }
}

/// Why a landmark did not become a controller.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case", tag = "reason")]
pub enum LandmarkRejection {
    /// Its pixel is background or outside the render.
    OffAvatar,
    /// A neighbour lies on another surface.
    DepthJump,
    /// Within the minimum spacing of the controller on `landmark`.
    TooClose { landmark: u32 },
    /// The vertex under it already carries the controller of `landmark`.
    SameVertex { landmark: u32 },
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RejectedLandmark {
    pub landmark: u32,
    pub pixel: [f32; 2],
    #[serde(flatten)]
    pub why: LandmarkRejection,
}

/// What the landmarker found on the avatar and what became of each landmark.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LandmarkControllerReport {
    pub face_found: bool,
    /// The landmarker's presence score (0 when it never ran).
    pub presence: f32,
    /// How the face region was found: "detector" or "render bounds" (the detector does not fire on every
    /// stylised avatar; the avatar is framed by us, so its render bounds are a face region too).
    pub region_from: &'static str,
    pub landmarks: usize,
    pub kept: usize,
    pub rejected: Vec<RejectedLandmark>,
}

impl LandmarkControllerReport {
    pub fn count(&self, matches: impl Fn(&LandmarkRejection) -> bool) -> usize {
        self.rejected.iter().filter(|r| matches(&r.why)).count()
    }
}

fn render_image(view: &SourceView) -> RgbImage {
    RgbImage {
        width: view.render.width,
        height: view.render.height,
        data: view.render.color.iter().flatten().copied().collect(),
    }
}

/// A square region around the render's foreground: the whole avatar as the face.
fn foreground_region(view: &SourceView) -> Option<RotatedRect> {
    let (mut min, mut max) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
    let w = view.render.width as usize;
    for (i, &t) in view.render.triangle.iter().enumerate() {
        if t != BACKGROUND {
            let p = Vec2::new((i % w) as f32 + 0.5, (i / w) as f32 + 0.5);
            min = min.min(p);
            max = max.max(p);
        }
    }
    // The render bounds run ear to ear and hairline to chin, a little more than the detector's face box,
    // so the region is enlarged less than ROI_SCALE does.
    let side = (max - min).max_element() * 1.2;
    (side > 0.0).then(|| RotatedRect { center: (min + max) * 0.5, width: side, height: side, rotation: 0.0 })
}

/// Landmarks on the render: the detector's region first, else the render bounds; then once more in the
/// region the first landmarks give (MediaPipe's tracking step), which centres the face in the crop.
fn find_landmarks(models: &mut FaceModels, image: &RgbImage, view: &SourceView) -> Result<(Option<FaceLandmarks>, f32, &'static str), FaceError> {
    let still = find_face(models, image)?;
    let (first, from) = match still.face {
        Some(face) => (Some(face.landmarks), "detector"),
        None => match foreground_region(view) {
            Some(region) => {
                let landmarks = models.landmarker.landmarks(image, &region)?;
                let present = landmarks.presence > MIN_PRESENCE;
                (present.then_some(landmarks), "render bounds")
            }
            None => (None, "render bounds"),
        },
    };
    let Some(first) = first else {
        return Ok((None, still.presence.unwrap_or(0.0), from));
    };
    let Some(region) = roi_from_landmarks(&first) else { return Ok((Some(first.clone()), first.presence, from)) };
    let refined = models.landmarker.landmarks(image, &region)?;
    if refined.presence > MIN_PRESENCE {
        let presence = refined.presence;
        Ok((Some(refined), presence, from))
    } else {
        let presence = first.presence;
        Ok((Some(first), presence, from))
    }
}

/// The source vertex shown at render pixel (x, y): the vertex of the covering triangle with the largest
/// barycentric weight.
fn vertex_at(avatar: &AvatarMesh, view: &SourceView, x: u32, y: u32) -> Option<u32> {
    let i = view.render.index(x, y);
    let t = *view.render.triangle.get(i)?;
    if t == BACKGROUND {
        return None;
    }
    let corners = avatar.render_triangles.get(t as usize)?;
    let bary = view.render.bary.get(i)?;
    let k = (0..3).max_by(|&a, &b| bary[a].total_cmp(&bary[b]))?;
    avatar.render_to_source.get(corners[k] as usize).copied()
}

/// Whether the surface breaks near (x, y): along x or y, the depth `probe` pixels either side departs from the
/// straight line through them by more than `threshold`. A second difference, unlike VFA's first difference,
/// does not mistake a steep but smooth slope (the side of the nose, a cheek turning away) for a jump; a
/// background neighbour is always a jump (the landmark sits on the silhouette).
fn depth_jump(view: &SourceView, x: u32, y: u32, probe: u32, threshold: f32) -> bool {
    let (w, h) = (view.render.width, view.render.height);
    let depth_at = |px: u32, py: u32| -> Option<f32> {
        let i = view.render.index(px, py);
        (view.render.triangle[i] != BACKGROUND).then(|| view.render.depth[i])
    };
    let Some(here) = depth_at(x, y) else { return true };
    let axes = [
        (x.checked_sub(probe).map(|a| (a, y)), x.checked_add(probe).filter(|&a| a < w).map(|a| (a, y))),
        (y.checked_sub(probe).map(|b| (x, b)), y.checked_add(probe).filter(|&b| b < h).map(|b| (x, b))),
    ];
    axes.into_iter().any(|(before, after)| {
        let before = before.map(|(a, b)| depth_at(a, b));
        let after = after.map(|(a, b)| depth_at(a, b));
        match (before, after) {
            (Some(None), _) | (_, Some(None)) => true,
            (Some(Some(d0)), Some(Some(d1))) => (d0 + d1 - 2.0 * here).abs() > threshold,
            // At the image border only one side exists: fall back to the first difference.
            (Some(Some(d)), None) | (None, Some(Some(d))) => (d - here).abs() > threshold,
            (None, None) => false,
        }
    })
}

/// Runs the landmarker on `view`'s render and binds the surviving landmarks to vertices.
pub fn controllers_from_landmarks(
    models: &mut FaceModels,
    avatar: &AvatarMesh,
    view: &SourceView,
    params: &LandmarkControllerParams,
) -> Result<(ControllerSet, LandmarkControllerReport), FaceError> {
    let image = render_image(view);
    let (landmarks, presence, region_from) = find_landmarks(models, &image, view)?;
    let vertex_count = avatar.source.positions.len();
    let mut report = LandmarkControllerReport {
        face_found: landmarks.is_some(),
        presence,
        region_from,
        landmarks: 0,
        kept: 0,
        rejected: Vec::new(),
    };
    let note = format!("face landmarker on the {}² source render", view.render.width);
    let Some(landmarks) = landmarks else {
        return Ok((ControllerSet::new(vertex_count, note, Vec::new()), report));
    };
    report.landmarks = landmarks.points.len();
    let scale = view.render.width.max(view.render.height) as f32 / 256.0;
    let spacing = params.min_spacing_px * scale;
    let probe = (params.jump_probe_px * scale).round().max(1.0) as u32;
    let jump = params.jump_fraction * (view.depth_range.far - view.depth_range.near);

    let lips: Vec<usize> = LIPS_OUTER.to_vec();
    let order = lips.iter().copied().chain((0..landmarks.points.len()).filter(|i| !lips.contains(i)));
    let mut kept: Vec<(u32, Vec2, u32)> = Vec::new(); // landmark, pixel, vertex
    for landmark in order {
        let pixel = landmarks.points[landmark].truncate();
        let reject = |why| RejectedLandmark { landmark: landmark as u32, pixel: pixel.to_array(), why };
        let inside = pixel.x >= 0.0 && pixel.y >= 0.0 && pixel.x < view.render.width as f32 && pixel.y < view.render.height as f32;
        let Some(vertex) = inside.then(|| vertex_at(avatar, view, pixel.x as u32, pixel.y as u32)).flatten() else {
            report.rejected.push(reject(LandmarkRejection::OffAvatar));
            continue;
        };
        if let Some(&(other, _, _)) = kept.iter().find(|(_, _, v)| *v == vertex) {
            report.rejected.push(reject(LandmarkRejection::SameVertex { landmark: other }));
            continue;
        }
        let is_lip = lips.contains(&landmark);
        if !is_lip {
            if depth_jump(view, pixel.x as u32, pixel.y as u32, probe, jump) {
                report.rejected.push(reject(LandmarkRejection::DepthJump));
                continue;
            }
            if let Some(&(other, _, _)) = kept.iter().find(|(_, p, _)| (*p - pixel).abs().element_sum() < spacing) {
                report.rejected.push(reject(LandmarkRejection::TooClose { landmark: other }));
                continue;
            }
        }
        kept.push((landmark as u32, pixel, vertex));
    }
    report.kept = kept.len();
    let bindings = kept.into_iter().map(|(landmark, _, vertex)| ControllerBinding { landmark, vertex }).collect();
    Ok((ControllerSet::new(vertex_count, note, bindings), report))
}
