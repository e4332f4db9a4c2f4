//! Face detection with MediaPipe's short-range BlazeFace model (`face_detector.onnx` from the face-landmarker
//! bundle): letterbox the image to 128×128 in [-1, 1], decode the 896 SSD anchors, threshold, weighted NMS.

use std::path::Path;

use glam::Vec2;

use super::anchors::{face_detector_anchors, DETECTOR_INPUT_SIZE};
use super::crop::{sample_rect, Border, RotatedRect};
use super::nms::weighted_nms;
use super::FaceError;
use crate::color::RgbImage;
use crate::inference::{Dim, Graph, GraphContract, GraphInput, Runtime, TensorContract};

pub const FACE_DETECTOR_FILE: &str = "face_detector.onnx";

const ANCHOR_COUNT: i64 = 896;
/// Per anchor: box centre x, y, width, height, then six (x, y) keypoints — all in input pixels, relative to the
/// anchor centre for positions.
const VALUES_PER_ANCHOR: usize = 16;
const KEYPOINT_OFFSET: usize = 4;
const KEYPOINT_COUNT: usize = 6;
/// Logits are clipped before the sigmoid, as MediaPipe does, so a saturated output cannot give NaN/inf.
const SCORE_CLIP: f32 = 100.0;

pub static FACE_DETECTOR_CONTRACT: GraphContract = GraphContract {
    role: "face detector",
    inputs: &[TensorContract {
        name: "input",
        dims: &[Dim::Fixed(1), Dim::Fixed(DETECTOR_INPUT_SIZE as i64), Dim::Fixed(DETECTOR_INPUT_SIZE as i64), Dim::Fixed(3)],
    }],
    outputs: &[
        TensorContract {
            name: "regressors",
            dims: &[Dim::Fixed(1), Dim::Fixed(ANCHOR_COUNT), Dim::Fixed(VALUES_PER_ANCHOR as i64)],
        },
        TensorContract { name: "classificators", dims: &[Dim::Fixed(1), Dim::Fixed(ANCHOR_COUNT), Dim::Fixed(1)] },
    ],
};

/// The detector's six keypoints, in output order. "Right" is the subject's right (the left of a frontal image).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DetectorKeypoint {
    RightEye = 0,
    LeftEye = 1,
    NoseTip = 2,
    MouthCenter = 3,
    RightEarTragion = 4,
    LeftEarTragion = 5,
}

/// One detected face in image pixels: an axis-aligned box and six keypoints.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceDetection {
    /// Sigmoid score in (0, 1).
    pub score: f32,
    pub box_min: Vec2,
    pub box_max: Vec2,
    pub keypoints: [Vec2; KEYPOINT_COUNT],
}

impl FaceDetection {
    pub fn keypoint(&self, which: DetectorKeypoint) -> Vec2 {
        self.keypoints[which as usize]
    }

    pub fn center(&self) -> Vec2 {
        (self.box_min + self.box_max) * 0.5
    }

    pub fn size(&self) -> Vec2 {
        self.box_max - self.box_min
    }
}

/// Detection thresholds. The defaults are MediaPipe's face-landmarker (tasks API) settings; its older FaceMesh
/// graph, which VFA used, suppressed at IoU 0.3.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectorParams {
    pub min_score: f32,
    /// The score a face found in the windowed search must reach: 24 windows are 24 chances of a false
    /// positive, and the landmarker's presence score does not reject them (a cat's eye found at 0.59 gets a
    /// presence of 0.99999 and a face mesh drawn inside it).
    pub min_window_score: f32,
    pub iou_threshold: f32,
}

impl Default for DetectorParams {
    fn default() -> Self {
        DetectorParams { min_score: 0.5, min_window_score: 0.7, iou_threshold: 0.5 }
    }
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x.clamp(-SCORE_CLIP, SCORE_CLIP)).exp())
}

/// Decodes raw detector outputs into faces in image pixels. `letterbox` is the image rectangle that was
/// sampled into the input (see [`RotatedRect::letterbox`]).
pub fn decode_detections(
    regressors: &[f32],
    classificators: &[f32],
    anchors: &[Vec2],
    letterbox: &RotatedRect,
    params: &DetectorParams,
) -> Vec<FaceDetection> {
    let input = DETECTOR_INPUT_SIZE as f32;
    let mut candidates = Vec::new();
    for (i, anchor) in anchors.iter().enumerate() {
        let (Some(&logit), Some(raw)) = (
            classificators.get(i),
            regressors.get(i * VALUES_PER_ANCHOR..(i + 1) * VALUES_PER_ANCHOR),
        ) else {
            break;
        };
        let score = sigmoid(logit);
        // MediaPipe keeps a score equal to the threshold.
        if score < params.min_score {
            continue;
        }
        let centre = *anchor + Vec2::new(raw[0], raw[1]) / input;
        let half = Vec2::new(raw[2], raw[3]) / input * 0.5;
        if !(half.x > 0.0 && half.y > 0.0) {
            continue;
        }
        let to_image = |unit: Vec2| letterbox.to_image(unit);
        let mut keypoints = [Vec2::ZERO; KEYPOINT_COUNT];
        for (k, keypoint) in keypoints.iter_mut().enumerate() {
            let o = KEYPOINT_OFFSET + 2 * k;
            *keypoint = to_image(*anchor + Vec2::new(raw[o], raw[o + 1]) / input);
        }
        candidates.push(FaceDetection {
            score,
            box_min: to_image(centre - half),
            box_max: to_image(centre + half),
            keypoints,
        });
    }
    weighted_nms(candidates, params.iou_threshold)
}

/// The face detector graph, its anchors and a reusable input buffer.
#[derive(Debug)]
pub struct FaceDetector {
    graph: Graph,
    anchors: Vec<Vec2>,
    params: DetectorParams,
    input: Vec<f32>,
}

impl FaceDetector {
    pub fn open(runtime: &Runtime, file: &Path, params: DetectorParams) -> Result<FaceDetector, FaceError> {
        let graph = runtime.open(file, &FACE_DETECTOR_CONTRACT)?;
        Ok(FaceDetector { graph, anchors: face_detector_anchors(), params, input: Vec::new() })
    }

    pub fn params(&self) -> &DetectorParams {
        &self.params
    }

    /// Faces in one square window of `image`, in image pixels.
    fn detect_in(&mut self, image: &RgbImage, window: &RotatedRect) -> Result<Vec<FaceDetection>, FaceError> {
        sample_rect(image, window, DETECTOR_INPUT_SIZE, (-1.0, 1.0), Border::Black, &mut self.input);
        let shape = [1, DETECTOR_INPUT_SIZE, DETECTOR_INPUT_SIZE, 3];
        let outputs = self.graph.run(&[GraphInput { name: "input", shape: &shape, data: &self.input }])?;
        let regressors = outputs.values("regressors").unwrap_or_default();
        let classificators = outputs.values("classificators").unwrap_or_default();
        Ok(decode_detections(regressors, classificators, &self.anchors, window, &self.params))
    }

    /// All faces in `image`, best first (empty when there is none): the whole frame, and when that finds
    /// nothing, the windowed search ([`FaceDetector::detect_windowed`]).
    pub fn detect(&mut self, image: &RgbImage) -> Result<Vec<FaceDetection>, FaceError> {
        let found = self.detect_whole(image)?;
        if !found.is_empty() {
            return Ok(found);
        }
        self.detect_windowed(image)
    }

    /// Faces in the whole frame, letterboxed into one detector run.
    pub fn detect_whole(&mut self, image: &RgbImage) -> Result<Vec<FaceDetection>, FaceError> {
        if image.width == 0 || image.height == 0 {
            return Err(FaceError::EmptyImage);
        }
        self.detect_in(image, &RotatedRect::letterbox(image.width, image.height))
    }

    /// Faces too small for the whole-frame run. The short-range model finds faces that fill at least ~15 %
    /// of its input, so on the whole letterboxed frame it misses — or worse, mislocates — a face at 1 m in a
    /// 1280×720 image (≈ 90–130 px, 9–13 px after letterboxing). Overlapping windows of the frame's short
    /// side, then of half of it, are searched (3, then 21 runs at 720p); the first scale that finds a face
    /// ends the search.
    pub fn detect_windowed(&mut self, image: &RgbImage) -> Result<Vec<FaceDetection>, FaceError> {
        if image.width == 0 || image.height == 0 {
            return Err(FaceError::EmptyImage);
        }
        let short = image.width.min(image.height) as f32;
        for side in [short, short / 2.0] {
            if side < MIN_WINDOW_SIDE {
                break;
            }
            let mut found = Vec::new();
            for window in windows(image.width as f32, image.height as f32, side) {
                let min_score = self.params.min_window_score;
                found.extend(self.detect_in(image, &window)?.into_iter().filter(|d| d.score >= min_score));
            }
            if !found.is_empty() {
                // A face in the overlap of two windows is found twice: merge across windows too.
                return Ok(weighted_nms(found, self.params.iou_threshold));
            }
        }
        Ok(Vec::new())
    }
}

/// Windows smaller than this would upsample the image for the detector: nothing new to find.
const MIN_WINDOW_SIDE: f32 = DETECTOR_INPUT_SIZE as f32;

/// Square windows of `side` covering a `width × height` image with half-window overlap, the last row and
/// column flush with the image edge.
fn windows(width: f32, height: f32, side: f32) -> Vec<RotatedRect> {
    let starts = |extent: f32| -> Vec<f32> {
        if extent <= side {
            return vec![(extent - side) / 2.0];
        }
        let count = ((extent - side) / (side / 2.0)).ceil() as usize + 1;
        (0..count).map(|i| (i as f32 * side / 2.0).min(extent - side)).collect()
    };
    let (xs, ys) = (starts(width), starts(height));
    ys.iter()
        .flat_map(|&y| {
            xs.iter().map(move |&x| RotatedRect {
                center: Vec2::new(x + side / 2.0, y + side / 2.0),
                width: side,
                height: side,
                rotation: 0.0,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_confident_anchor_decodes_to_its_box_in_image_pixels() {
        let anchors = face_detector_anchors();
        let mut regressors = vec![0.0; 896 * 16];
        let mut classificators = vec![-20.0; 896];
        // Anchor 600 is in the 8×8 grid; offset its box by (+4, -2) input pixels, 32×40 px big.
        let i = 600;
        classificators[i] = 3.0;
        regressors[i * 16..i * 16 + 4].copy_from_slice(&[4.0, -2.0, 32.0, 40.0]);
        regressors[i * 16 + 4] = -8.0; // right eye 8 px left of the anchor
        // A 640×480 image letterboxed into a 640×640 square: 5 image pixels per input pixel, 80 px padding on top.
        let letterbox = RotatedRect::letterbox(640, 480);
        let faces = decode_detections(&regressors, &classificators, &anchors, &letterbox, &DetectorParams::default());
        assert_eq!(faces.len(), 1);
        let face = &faces[0];
        assert!((face.score - sigmoid(3.0)).abs() < 1e-6);
        let anchor_px = anchors[i] * 640.0 - Vec2::new(0.0, 80.0);
        let expected_centre = anchor_px + Vec2::new(4.0, -2.0) * 5.0;
        assert!((face.center() - expected_centre).length() < 1e-3, "{} vs {expected_centre}", face.center());
        assert!((face.size() - Vec2::new(160.0, 200.0)).length() < 1e-3);
        let eye = face.keypoint(DetectorKeypoint::RightEye);
        assert!((eye - (anchor_px + Vec2::new(-40.0, 0.0))).length() < 1e-3);
    }

    #[test]
    fn search_windows_cover_the_frame_with_overlap() {
        let full = windows(1280.0, 720.0, 720.0);
        assert_eq!(full.len(), 3);
        assert_eq!(full[0].center, Vec2::new(360.0, 360.0));
        assert_eq!(full[2].center, Vec2::new(920.0, 360.0), "last window flush with the right edge");
        let half = windows(1280.0, 720.0, 360.0);
        assert_eq!(half.len(), 7 * 3);
        assert_eq!(half[6].center.x, 1280.0 - 180.0, "last column flush with the right edge");
        // Every pixel of the frame lies in some window.
        for (x, y) in [(0.0, 0.0), (1279.0, 719.0), (640.0, 360.0), (1100.0, 10.0)] {
            assert!(half.iter().any(|w| {
                let u = w.to_unit(Vec2::new(x, y));
                (0.0..=1.0).contains(&u.x) && (0.0..=1.0).contains(&u.y)
            }));
        }
    }

    #[test]
    fn low_scores_and_saturated_logits_are_handled() {
        let anchors = face_detector_anchors();
        let mut regressors = vec![0.0; 896 * 16];
        for i in 0..896 {
            regressors[i * 16 + 2] = 10.0;
            regressors[i * 16 + 3] = 10.0;
        }
        let none = decode_detections(&regressors, &vec![-1.0; 896], &anchors, &RotatedRect::letterbox(128, 128), &DetectorParams::default());
        assert!(none.is_empty());
        let mut classificators = vec![-1.0; 896];
        classificators[0] = f32::INFINITY;
        let one = decode_detections(&regressors, &classificators, &anchors, &RotatedRect::letterbox(128, 128), &DetectorParams::default());
        assert_eq!(one.len(), 1);
        assert!(one[0].score.is_finite() && one[0].score <= 1.0);
    }
}
