//! 52 ARKit-named expression scores from the landmarks (MediaPipe `face_blendshapes.onnx`).
//!
//! The model reads the x, y image-pixel positions of a fixed subset of 146 landmarks; the subset and the order
//! of the names are MediaPipe's (`face_blendshapes_graph.cc`, `kLandmarksSubsetIdxs` / `kBlendshapeNames`).
//! The outputs are used raw, as MediaPipe does (no activation; they lie in [0, 1]).

use std::path::Path;

use super::landmarker::FaceLandmarks;
use super::FaceError;
use crate::inference::{Dim, Graph, GraphContract, GraphInput, Runtime, TensorContract};

pub const FACE_BLENDSHAPES_FILE: &str = "face_blendshapes.onnx";
pub const BLENDSHAPE_COUNT: usize = 52;

/// The landmarks the blendshape model reads, in the order it reads them.
pub const BLENDSHAPE_LANDMARKS: [usize; 146] = [
    0, 1, 4, 5, 6, 7, 8, 10, 13, 14, 17, 21, 33, 37, 39, 40, 46, 52, 53, 54, 55, 58, 61, 63, 65, 66, 67, 70, 78, 80,
    81, 82, 84, 87, 88, 91, 93, 95, 103, 105, 107, 109, 127, 132, 133, 136, 144, 145, 146, 148, 149, 150, 152, 153,
    154, 155, 157, 158, 159, 160, 161, 162, 163, 168, 172, 173, 176, 178, 181, 185, 191, 195, 197, 234, 246, 249,
    251, 263, 267, 269, 270, 276, 282, 283, 284, 285, 288, 291, 293, 295, 296, 297, 300, 308, 310, 311, 312, 314,
    317, 318, 321, 323, 324, 332, 334, 336, 338, 356, 361, 362, 365, 373, 374, 375, 377, 378, 379, 380, 381, 382,
    384, 385, 386, 387, 388, 389, 390, 397, 398, 400, 402, 405, 409, 415, 454, 466, 468, 469, 470, 471, 472, 473,
    474, 475, 476, 477,
];

/// Output names, in output order. Index 0 (`_neutral`) is MediaPipe's "ignore it" slot.
pub const BLENDSHAPE_NAMES: [&str; BLENDSHAPE_COUNT] = [
    "_neutral", "browDownLeft", "browDownRight", "browInnerUp", "browOuterUpLeft", "browOuterUpRight", "cheekPuff",
    "cheekSquintLeft", "cheekSquintRight", "eyeBlinkLeft", "eyeBlinkRight", "eyeLookDownLeft", "eyeLookDownRight",
    "eyeLookInLeft", "eyeLookInRight", "eyeLookOutLeft", "eyeLookOutRight", "eyeLookUpLeft", "eyeLookUpRight",
    "eyeSquintLeft", "eyeSquintRight", "eyeWideLeft", "eyeWideRight", "jawForward", "jawLeft", "jawOpen", "jawRight",
    "mouthClose", "mouthDimpleLeft", "mouthDimpleRight", "mouthFrownLeft", "mouthFrownRight", "mouthFunnel",
    "mouthLeft", "mouthLowerDownLeft", "mouthLowerDownRight", "mouthPressLeft", "mouthPressRight", "mouthPucker",
    "mouthRight", "mouthRollLower", "mouthRollUpper", "mouthShrugLower", "mouthShrugUpper", "mouthSmileLeft",
    "mouthSmileRight", "mouthStretchLeft", "mouthStretchRight", "mouthUpperUpLeft", "mouthUpperUpRight",
    "noseSneerLeft", "noseSneerRight",
];

const INPUT: &str = "serving_default_input_points:0";
const OUTPUT: &str = "StatefulPartitionedCall:0";

pub static FACE_BLENDSHAPES_CONTRACT: GraphContract = GraphContract {
    role: "face blendshapes model",
    inputs: &[TensorContract { name: INPUT, dims: &[Dim::Fixed(1), Dim::Fixed(146), Dim::Fixed(2)] }],
    outputs: &[TensorContract { name: OUTPUT, dims: &[Dim::Fixed(BLENDSHAPE_COUNT as i64)] }],
};

/// The 52 scores of one face, in [`BLENDSHAPE_NAMES`] order.
#[derive(Clone, Debug, PartialEq)]
pub struct Blendshapes {
    pub scores: [f32; BLENDSHAPE_COUNT],
}

impl Blendshapes {
    pub fn get(&self, name: &str) -> Option<f32> {
        BLENDSHAPE_NAMES.iter().position(|n| *n == name).map(|i| self.scores[i])
    }

    pub fn named(&self) -> impl Iterator<Item = (&'static str, f32)> + '_ {
        BLENDSHAPE_NAMES.iter().copied().zip(self.scores.iter().copied())
    }
}

/// The model input: x, y image pixels of the subset, flattened.
pub fn blendshape_input(landmarks: &FaceLandmarks) -> Option<Vec<f32>> {
    let mut input = Vec::with_capacity(2 * BLENDSHAPE_LANDMARKS.len());
    for &i in &BLENDSHAPE_LANDMARKS {
        let p = landmarks.points.get(i)?;
        input.push(p.x);
        input.push(p.y);
    }
    Some(input)
}

#[derive(Debug)]
pub struct BlendshapeModel {
    graph: Graph,
}

impl BlendshapeModel {
    pub fn open(runtime: &Runtime, file: &Path) -> Result<BlendshapeModel, FaceError> {
        Ok(BlendshapeModel { graph: runtime.open(file, &FACE_BLENDSHAPES_CONTRACT)? })
    }

    pub fn scores(&mut self, landmarks: &FaceLandmarks) -> Result<Blendshapes, FaceError> {
        let input = blendshape_input(landmarks).ok_or_else(|| {
            FaceError::Model(format!("blendshapes need 478 landmarks, got {}", landmarks.points.len()))
        })?;
        let outputs = self.graph.run(&[GraphInput { name: INPUT, shape: &[1, 146, 2], data: &input }])?;
        let raw = outputs.values(OUTPUT).unwrap_or_default();
        let scores: [f32; BLENDSHAPE_COUNT] = raw
            .try_into()
            .map_err(|_| FaceError::Model(format!("blendshapes returned {} values, expected 52", raw.len())))?;
        Ok(Blendshapes { scores })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subset_is_ascending_unique_and_in_range() {
        assert!(BLENDSHAPE_LANDMARKS.windows(2).all(|w| w[0] < w[1]));
        assert!(BLENDSHAPE_LANDMARKS.iter().all(|&i| i < 478));
        // Both irises (468..478) are part of it: gaze blendshapes need them.
        assert!((468..478).all(|i| BLENDSHAPE_LANDMARKS.contains(&i)));
        let mut names = BLENDSHAPE_NAMES.to_vec();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), BLENDSHAPE_COUNT);
    }
}
