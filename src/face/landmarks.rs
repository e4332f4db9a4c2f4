//! Indices into the 478 landmarks that the code refers to by meaning (MediaPipe face-mesh topology: 468 mesh
//! points, then the subject's right iris 468..473 and left iris 473..478, each centre first).
//! "Right"/"left" are the subject's: the right eye is on the left of a frontal image.

pub const RIGHT_EYE_OUTER_CORNER: usize = 33;
pub const LEFT_EYE_OUTER_CORNER: usize = 263;
/// The most anterior point of the canonical face mesh (MediaPipe's docs use 1, which sits ~4 px lower on the
/// underside of the tip in a 90 px face).
pub const NOSE_TIP: usize = 4;
pub const RIGHT_IRIS_CENTER: usize = 468;
pub const LEFT_IRIS_CENTER: usize = 473;
pub const UPPER_LIP_TOP: usize = 0;
pub const LOWER_LIP_BOTTOM: usize = 17;
pub const CHIN: usize = 152;
pub const FOREHEAD_TOP: usize = 10;
pub const RIGHT_MOUTH_CORNER: usize = 61;
pub const LEFT_MOUTH_CORNER: usize = 291;

/// The outer lip contour as a closed loop: upper lip from the subject's right corner to the left, then the
/// lower lip back (MediaPipe `kLipsLandmarksIndicesMapping`).
pub const LIPS_OUTER: [usize; 20] =
    [61, 185, 40, 39, 37, 0, 267, 269, 270, 409, 291, 375, 321, 405, 314, 17, 84, 181, 91, 146];

/// The face silhouette as a closed loop from the top of the forehead (MediaPipe `FACEMESH_FACE_OVAL`).
pub const FACE_OVAL: [usize; 36] = [
    10, 338, 297, 332, 284, 251, 389, 356, 454, 323, 361, 288, 397, 365, 379, 378, 400, 377, 152, 148, 176, 149,
    150, 136, 172, 58, 132, 93, 234, 127, 162, 21, 54, 103, 67, 109,
];
