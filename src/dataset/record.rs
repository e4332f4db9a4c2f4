//! One line of a clip's `frames.jsonl`: what the front-end produced for a frame and the synthetic ground
//! truth expressed in the same crop pixels, with the landmark error between them.

use glam::{Vec2, Vec3};
use serde::Serialize;
use vfa_backend::calibration::Intrinsics;

use crate::frames::{AlignedFrame, CropBox};

/// Landmarks 0..468 are the face mesh (the error is measured on them); 468..478 are the irises.
pub const MESH_LANDMARKS: usize = 468;

/// The ground truth of one frame, as the synthetic actor knows it.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameGroundTruth {
    /// The actor's expression (any serialisable value: the dataset module does not depend on the actor).
    pub expression: serde_json::Value,
    /// Head frame → colour camera frame (metres), row-major 4×4.
    pub camera_from_head: [f32; 16],
    /// The 478 landmarks in the colour camera frame, metres.
    pub landmarks_camera_m: Vec<Vec3>,
    /// Whether each landmark is seen by the colour camera (inside the image, not hidden).
    pub landmarks_visible: Vec<bool>,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CropRecord {
    /// Top-left corner in colour-image pixels (continuous: pixel (i, j) covers [i, i+1) × [j, j+1)).
    pub origin: [f32; 2],
    pub side: f32,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DepthRecord {
    pub near_mm: f32,
    pub far_mm: f32,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct QualityRecord {
    pub depth_present: bool,
    pub locked_here: bool,
    pub landmarks_inside: f32,
    pub foreground: f32,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroundTruthRecord {
    pub expression: serde_json::Value,
    pub camera_from_head: [f32; 16],
    /// 478 × [u, v] in crop pixels (same convention as `landmarks`), null per point that does not project;
    /// the whole field is null before the first crop.
    pub landmarks_crop_px: Option<Vec<Option<[f32; 2]>>>,
    pub landmarks_camera_m: Vec<[f32; 3]>,
    pub landmarks_visible: Vec<bool>,
}

/// One line of `frames.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameRecord {
    pub index: u64,
    pub device_timestamp_ns: u64,
    pub face_found: bool,
    pub crop: Option<CropRecord>,
    pub depth: Option<DepthRecord>,
    /// 478 × [u, v, z] in crop pixels (z scaled like u), when the face was found.
    pub landmarks: Option<Vec<[f32; 3]>>,
    pub blendshapes: Option<Vec<f32>>,
    pub quality: QualityRecord,
    pub ground_truth: GroundTruthRecord,
    /// Mean distance (crop px) over the 468 mesh landmarks between `landmarks` and the ground truth; null
    /// when the face was not found.
    pub landmark_error_px: Option<f32>,
}

/// A point in OpenCV pixel coordinates ((0, 0) = centre of the top-left pixel, what
/// `Intrinsics::project` returns) → crop pixels of a `size` crop (continuous, like the front-end's).
pub fn crop_px_from_opencv_px(opencv_px: [f32; 2], crop: &CropBox, size: u32) -> [f32; 2] {
    let continuous = Vec2::from(opencv_px) + Vec2::splat(0.5);
    crop.crop_from_image(continuous, size).to_array()
}

/// The ground-truth landmarks projected through the colour lens into the crop.
pub fn ground_truth_crop_px(intrinsics: &Intrinsics, crop: &CropBox, size: u32, landmarks_camera_m: &[Vec3]) -> Vec<Option<[f32; 2]>> {
    landmarks_camera_m
        .iter()
        .map(|p| intrinsics.project((*p * 1000.0).to_array()).map(|px| crop_px_from_opencv_px(px, crop, size)))
        .collect()
}

/// Mean 2-D distance over the mesh landmarks present in both; `None` when none are.
pub fn mean_landmark_error_px(found: &[Vec3], truth: &[Option<[f32; 2]>]) -> Option<f32> {
    let (mut sum, mut count) = (0.0f64, 0usize);
    for (p, t) in found.iter().zip(truth).take(MESH_LANDMARKS) {
        if let Some(t) = t {
            sum += f64::from(p.truncate().distance(Vec2::from(*t)));
            count += 1;
        }
    }
    (count > 0).then(|| (sum / count as f64) as f32)
}

impl FrameRecord {
    pub fn new(frame: &AlignedFrame, intrinsics: &Intrinsics, truth: FrameGroundTruth) -> FrameRecord {
        let gt_crop = frame.crop.map(|crop| ground_truth_crop_px(intrinsics, &crop, frame.size, &truth.landmarks_camera_m));
        let landmark_error_px = match (&frame.landmarks, &gt_crop) {
            (Some(found), Some(gt)) => mean_landmark_error_px(found, gt),
            _ => None,
        };
        FrameRecord {
            index: frame.frame_id,
            device_timestamp_ns: frame.timestamp_ns,
            face_found: frame.quality.face_found,
            crop: frame.crop.map(|c| CropRecord { origin: c.origin.to_array(), side: c.side }),
            depth: frame.depth.map(|d| DepthRecord { near_mm: d.near_mm, far_mm: d.far_mm }),
            landmarks: frame.landmarks.as_ref().map(|l| l.iter().map(|p| p.to_array()).collect()),
            blendshapes: frame.blendshapes.map(|b| b.to_vec()),
            quality: QualityRecord {
                depth_present: frame.quality.depth_present,
                locked_here: frame.quality.locked_here,
                landmarks_inside: frame.quality.landmarks_inside,
                foreground: frame.quality.foreground,
            },
            ground_truth: GroundTruthRecord {
                expression: truth.expression,
                camera_from_head: truth.camera_from_head,
                landmarks_crop_px: gt_crop,
                landmarks_camera_m: truth.landmarks_camera_m.iter().map(|p| p.to_array()).collect(),
                landmarks_visible: truth.landmarks_visible,
            },
            landmark_error_px,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opencv_pixels_map_into_the_crop() {
        // Crop origin (100, 50), side 512, 256 px: crop pixel (u, v) centre = (100 + (u + 0.5)·2, 50 + (v + 0.5)·2).
        let crop = CropBox { origin: Vec2::new(100.0, 50.0), side: 512.0 };
        // The OpenCV centre of image pixel (101, 51) is continuous (101.5, 51.5) → crop (0.75, 0.75).
        assert_eq!(crop_px_from_opencv_px([101.0, 51.0], &crop, 256), [0.75, 0.75]);
        // Crop pixel (10, 20)'s centre, (10.5, 20.5), shows image (121, 91) continuous = OpenCV (120.5, 90.5).
        assert_eq!(crop_px_from_opencv_px([120.5, 90.5], &crop, 256), [10.5, 20.5]);
    }

    #[test]
    fn landmark_error_is_the_mean_over_mesh_points_present() {
        let found: Vec<Vec3> = (0..478).map(|i| Vec3::new(i as f32, 0.0, 5.0)).collect();
        let mut truth: Vec<Option<[f32; 2]>> = (0..478).map(|i| Some([i as f32 + 3.0, 4.0])).collect();
        // Each mesh point is 5 px away; iris points (ignored) 100 px away; one mesh point missing.
        for t in truth.iter_mut().skip(MESH_LANDMARKS) {
            *t = Some([1000.0, 0.0]);
        }
        truth[7] = None;
        assert!((mean_landmark_error_px(&found, &truth).unwrap() - 5.0).abs() < 1e-6);
        truth[0] = Some([0.0, 0.0]); // one point exact: (466·5 + 0)/467
        let want = 466.0 * 5.0 / 467.0;
        assert!((mean_landmark_error_px(&found, &truth).unwrap() - want).abs() < 1e-5);
        assert_eq!(mean_landmark_error_px(&found, &vec![None; 478]), None);
    }
}
