//! The 478-point face landmarker (MediaPipe face-landmarker v2, `face_landmarks_detector.onnx`): a rotated,
//! square region of interest around the face is resampled to 256×256 RGB in [0, 1]; the graph returns 478
//! (x, y, z) points in input pixels (468 mesh points, then 5 per iris) and a face-presence logit.

use std::path::Path;

use glam::{Vec2, Vec3};

use super::crop::{sample_rect, Border, RotatedRect};
use super::FaceError;
use crate::color::RgbImage;
use crate::inference::{Dim, Graph, GraphContract, GraphInput, Runtime, TensorContract};

pub const FACE_LANDMARKER_FILE: &str = "face_landmarks_detector.onnx";
pub const LANDMARK_COUNT: usize = 478;
pub const LANDMARKER_INPUT_SIZE: usize = 256;

pub static FACE_LANDMARKER_CONTRACT: GraphContract = GraphContract {
    role: "face landmarker",
    inputs: &[TensorContract {
        name: "input_12",
        dims: &[Dim::Any, Dim::Fixed(256), Dim::Fixed(256), Dim::Fixed(3)],
    }],
    outputs: &[
        TensorContract { name: "Identity", dims: &[Dim::Any, Dim::Fixed(1), Dim::Fixed(1), Dim::Fixed(1434)] },
        TensorContract { name: "Identity_1", dims: &[Dim::Any, Dim::Fixed(1), Dim::Fixed(1), Dim::Fixed(1)] },
    ],
};

/// 478 landmarks of one face in image pixels, with the region they were found in.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceLandmarks {
    /// x, y in image pixels; z is depth relative to the face centre in the same pixel scale (smaller = nearer
    /// the camera), as the model predicts it — not metric.
    pub points: Vec<Vec3>,
    /// Sigmoid of the face-presence logit: the model's confidence that the region holds a face.
    pub presence: f32,
    /// The region of interest the points were predicted in.
    pub roi: RotatedRect,
}

impl FaceLandmarks {
    pub fn point_2d(&self, index: usize) -> Option<Vec2> {
        self.points.get(index).map(|p| p.truncate())
    }

    /// Axis-aligned bounds of the 2D points.
    pub fn bounds(&self) -> (Vec2, Vec2) {
        let mut min = Vec2::splat(f32::INFINITY);
        let mut max = Vec2::splat(f32::NEG_INFINITY);
        for p in &self.points {
            min = min.min(p.truncate());
            max = max.max(p.truncate());
        }
        (min, max)
    }
}

/// Maps raw graph output (1434 values in input pixels) back to image pixels through the region it came from.
pub fn landmarks_in_image(raw: &[f32], roi: &RotatedRect) -> Vec<Vec3> {
    let size = LANDMARKER_INPUT_SIZE as f32;
    raw.chunks_exact(3)
        .take(LANDMARK_COUNT)
        .map(|p| {
            let xy = roi.to_image(Vec2::new(p[0] / size, p[1] / size));
            // z is predicted in input pixels like x; scale it with the region so it stays in image pixels.
            Vec3::new(xy.x, xy.y, p[2] / size * roi.width)
        })
        .collect()
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x.clamp(-100.0, 100.0)).exp())
}

/// The landmarker graph and a reusable input buffer.
#[derive(Debug)]
pub struct FaceLandmarker {
    graph: Graph,
    input: Vec<f32>,
}

impl FaceLandmarker {
    pub fn open(runtime: &Runtime, file: &Path) -> Result<FaceLandmarker, FaceError> {
        let graph = runtime.open(file, &FACE_LANDMARKER_CONTRACT)?;
        Ok(FaceLandmarker { graph, input: Vec::new() })
    }

    /// Landmarks of the face in `roi`. The presence score says whether there was one; the caller decides.
    pub fn landmarks(&mut self, image: &RgbImage, roi: &RotatedRect) -> Result<FaceLandmarks, FaceError> {
        if image.width == 0 || image.height == 0 {
            return Err(FaceError::EmptyImage);
        }
        sample_rect(image, roi, LANDMARKER_INPUT_SIZE, (0.0, 1.0), Border::Replicate, &mut self.input);
        let shape = [1, LANDMARKER_INPUT_SIZE, LANDMARKER_INPUT_SIZE, 3];
        let outputs = self.graph.run(&[GraphInput { name: "input_12", shape: &shape, data: &self.input }])?;
        let raw = outputs.values("Identity").unwrap_or_default();
        let logit = outputs.values("Identity_1").and_then(|v| v.first().copied()).unwrap_or(f32::NEG_INFINITY);
        let points = landmarks_in_image(raw, roi);
        if points.len() != LANDMARK_COUNT {
            return Err(FaceError::Model(format!("landmarker returned {} values, expected {}", raw.len(), 3 * LANDMARK_COUNT)));
        }
        Ok(FaceLandmarks { points, presence: sigmoid(logit), roi: *roi })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_points_map_through_a_rotated_roi() {
        let roi = RotatedRect {
            center: Vec2::new(300.0, 200.0),
            width: 128.0,
            height: 128.0,
            rotation: std::f32::consts::FRAC_PI_2,
        };
        // Input centre → roi centre; input (256, 128) (middle of the right edge) → 64 px along the rotated
        // +x axis, which points down the image.
        let mut raw = vec![0.0; 1434];
        raw[0..3].copy_from_slice(&[128.0, 128.0, 10.0]);
        raw[3..6].copy_from_slice(&[256.0, 128.0, 0.0]);
        let points = landmarks_in_image(&raw, &roi);
        assert_eq!(points.len(), 478);
        assert!((points[0] - Vec3::new(300.0, 200.0, 5.0)).length() < 1e-3, "{}", points[0]);
        assert!((points[1].truncate() - Vec2::new(300.0, 264.0)).length() < 1e-3, "{}", points[1]);
    }
}
