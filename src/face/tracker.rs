//! Detection + landmarks + blendshapes, for still images and for video (where the previous frame's landmarks
//! place the next region and the detector runs only when the face is lost, as in MediaPipe's stream mode).

use std::path::{Path, PathBuf};

use super::blendshapes::{BlendshapeModel, Blendshapes, FACE_BLENDSHAPES_FILE};
use super::crop::RotatedRect;
use super::detector::{DetectorParams, FaceDetection, FaceDetector, FACE_DETECTOR_FILE};
use super::landmarker::{FaceLandmarker, FaceLandmarks, FACE_LANDMARKER_FILE};
use super::roi::{roi_from_detection, roi_from_landmarks};
use super::FaceError;
use crate::color::RgbImage;
use crate::inference::Runtime;

/// A face counts as present when the landmarker's presence score is above this (MediaPipe's default; strict).
pub const MIN_PRESENCE: f32 = 0.5;

/// The three graphs' files; bare names are looked up in the runtime's models directory.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceModelFiles {
    pub detector: PathBuf,
    pub landmarker: PathBuf,
    pub blendshapes: PathBuf,
}

impl Default for FaceModelFiles {
    fn default() -> Self {
        FaceModelFiles {
            detector: PathBuf::from(FACE_DETECTOR_FILE),
            landmarker: PathBuf::from(FACE_LANDMARKER_FILE),
            blendshapes: PathBuf::from(FACE_BLENDSHAPES_FILE),
        }
    }
}

/// The opened face graphs.
#[derive(Debug)]
pub struct FaceModels {
    pub detector: FaceDetector,
    pub landmarker: FaceLandmarker,
    pub blendshapes: BlendshapeModel,
}

impl FaceModels {
    pub fn open(runtime: &Runtime, files: &FaceModelFiles, params: DetectorParams) -> Result<FaceModels, FaceError> {
        Ok(FaceModels {
            detector: FaceDetector::open(runtime, Path::new(&files.detector), params)?,
            landmarker: FaceLandmarker::open(runtime, Path::new(&files.landmarker))?,
            blendshapes: BlendshapeModel::open(runtime, Path::new(&files.blendshapes))?,
        })
    }
}

/// One face found in one image.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceObservation {
    /// The detection the region came from; `None` when the region was tracked from the previous frame.
    pub detection: Option<FaceDetection>,
    pub landmarks: FaceLandmarks,
    pub blendshapes: Blendshapes,
}

/// What a still image gave: every detection, and the landmarks of the best one when it held a face.
#[derive(Clone, Debug, PartialEq)]
pub struct StillResult {
    pub detections: Vec<FaceDetection>,
    pub face: Option<FaceObservation>,
    /// The best detection's landmarker presence, also when it was too low to count.
    pub presence: Option<f32>,
}

fn landmarks_and_blendshapes(
    models: &mut FaceModels,
    image: &RgbImage,
    roi: &RotatedRect,
) -> Result<(FaceLandmarks, Option<Blendshapes>), FaceError> {
    let landmarks = models.landmarker.landmarks(image, roi)?;
    if landmarks.presence <= MIN_PRESENCE {
        return Ok((landmarks, None));
    }
    let blendshapes = models.blendshapes.scores(&landmarks)?;
    Ok((landmarks, Some(blendshapes)))
}

/// Landmarks in the best detection's region, if the landmarker agrees it holds a face.
fn face_in_best(
    models: &mut FaceModels,
    image: &RgbImage,
    detections: Vec<FaceDetection>,
) -> Result<StillResult, FaceError> {
    let Some(best) = detections.first() else {
        return Ok(StillResult { detections, face: None, presence: None });
    };
    let (landmarks, blendshapes) = landmarks_and_blendshapes(models, image, &roi_from_detection(best))?;
    let presence = Some(landmarks.presence);
    let face = blendshapes.map(|blendshapes| FaceObservation { detection: Some(best.clone()), landmarks, blendshapes });
    Ok(StillResult { detections, face, presence })
}

/// Still-image mode: detect, then landmarks in the best detection's region. When the whole-frame detection
/// is not confirmed by the landmarker (a small face in a wide frame is found at the wrong place or size
/// there), the windowed search gets a second chance.
pub fn find_face(models: &mut FaceModels, image: &RgbImage) -> Result<StillResult, FaceError> {
    let whole = models.detector.detect_whole(image)?;
    let had_whole = !whole.is_empty();
    let result = face_in_best(models, image, whole)?;
    if result.face.is_some() {
        return Ok(result);
    }
    let windowed = models.detector.detect_windowed(image)?;
    if windowed.is_empty() && had_whole {
        return Ok(result);
    }
    face_in_best(models, image, windowed)
}

/// Video mode: follows one face from frame to frame.
#[derive(Debug)]
pub struct FaceTracker {
    models: FaceModels,
    roi: Option<RotatedRect>,
}

impl FaceTracker {
    pub fn new(models: FaceModels) -> FaceTracker {
        FaceTracker { models, roi: None }
    }

    pub fn models_mut(&mut self) -> &mut FaceModels {
        &mut self.models
    }

    /// Forget the tracked region (a cut in the video, a new take): the next frame runs the detector.
    pub fn reset(&mut self) {
        self.roi = None;
    }

    pub fn is_tracking(&self) -> bool {
        self.roi.is_some()
    }

    /// The face in this frame, or `None`. A tracked region that lost the face falls back to the detector in
    /// the same frame, so a fast head turn costs one detector run, not a dropped frame.
    pub fn observe(&mut self, image: &RgbImage) -> Result<Option<FaceObservation>, FaceError> {
        if let Some(roi) = self.roi.take() {
            let (landmarks, blendshapes) = landmarks_and_blendshapes(&mut self.models, image, &roi)?;
            if let Some(blendshapes) = blendshapes {
                self.roi = roi_from_landmarks(&landmarks);
                return Ok(Some(FaceObservation { detection: None, landmarks, blendshapes }));
            }
        }
        let still = find_face(&mut self.models, image)?;
        if let Some(face) = &still.face {
            self.roi = roi_from_landmarks(&face.landmarks);
        }
        Ok(still.face)
    }
}
