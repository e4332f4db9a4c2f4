//! The face front-end: detection, 478 landmarks, blendshapes, and the aligned RGBD crop the network eats.
//!
//! Models are MediaPipe's face-landmarker bundle converted to ONNX by `scripts/setup-models`; the pre- and
//! post-processing around them (anchors, NMS, regions of interest, landmark subsets) is ours and follows
//! MediaPipe's graphs, so results match MediaPipe's own pipeline.

mod align;
mod anchors;
mod blendshapes;
mod crop;
mod detector;
mod error;
mod landmarker;
pub mod landmarks;
mod nms;
pub mod overlay;
mod roi;
mod stage;
mod tracker;

pub use align::{AlignParams, Aligner};
pub use anchors::{face_detector_anchors, DETECTOR_INPUT_SIZE};
pub use blendshapes::{
    blendshape_input, BlendshapeModel, Blendshapes, BLENDSHAPE_COUNT, BLENDSHAPE_LANDMARKS, BLENDSHAPE_NAMES,
    FACE_BLENDSHAPES_CONTRACT, FACE_BLENDSHAPES_FILE,
};
pub use crop::{sample_rect, Border, RotatedRect};
pub use detector::{
    decode_detections, DetectorKeypoint, DetectorParams, FaceDetection, FaceDetector, FACE_DETECTOR_CONTRACT,
    FACE_DETECTOR_FILE,
};
pub use error::FaceError;
pub use landmarker::{
    landmarks_in_image, FaceLandmarker, FaceLandmarks, FACE_LANDMARKER_CONTRACT, FACE_LANDMARKER_FILE,
    LANDMARKER_INPUT_SIZE, LANDMARK_COUNT,
};
pub use roi::{roi_from_detection, roi_from_landmarks, ROI_SCALE};
pub use tracker::{find_face, FaceModelFiles, FaceModels, FaceObservation, FaceTracker, StillResult, MIN_PRESENCE};
pub use stage::{FaceFacts, FaceStage};
