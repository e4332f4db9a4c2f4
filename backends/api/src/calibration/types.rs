//! The value types of the calibration module.

use serde::{Deserialize, Serialize};

/// Lens distortion model, as the `ModelType` string of the Azure Kinect JSON names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DistortionModel {
    Theta,
    Polynomial3K,
    /// Early internal devices: 15 parameters, the last one the metric radius.
    Rational6KT,
    /// Every retail Azure Kinect: 14 parameters.
    BrownConrady,
}

/// Which sensor of the device.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CameraId {
    Depth,
    Color,
    Gyro,
    Accel,
}

/// Azure Kinect depth modes (libk4a's `k4a_depth_mode_t`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "SCREAMING_SNAKE_CASE")]
pub enum DepthMode {
    Off,
    #[serde(rename = "NFOV_2X2BINNED")]
    Nfov2x2Binned,
    NfovUnbinned,
    #[serde(rename = "WFOV_2X2BINNED")]
    Wfov2x2Binned,
    WfovUnbinned,
    PassiveIr,
    /// Not an Azure Kinect mode: the intrinsics were given directly (e.g. [`super::Calibration::pinhole`]).
    Custom,
}

/// Azure Kinect colour resolutions (libk4a's `k4a_color_resolution_t`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ColorResolution {
    #[serde(rename = "OFF")]
    Off,
    #[serde(rename = "720P")]
    R720p,
    #[serde(rename = "1080P")]
    R1080p,
    #[serde(rename = "1440P")]
    R1440p,
    #[serde(rename = "1536P")]
    R1536p,
    #[serde(rename = "2160P")]
    R2160p,
    #[serde(rename = "3072P")]
    R3072p,
    /// Not an Azure Kinect resolution: the intrinsics were given directly (e.g. [`super::Calibration::pinhole`]).
    #[serde(rename = "CUSTOM")]
    Custom,
}

/// Pixel-space intrinsics of one camera at one mode (OpenCV convention: (0,0) is the centre of the
/// top-left pixel). Distortion parameters are the JSON's, unchanged by the mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    pub model: DistortionModel,
    pub width: u32,
    pub height: u32,
    pub cx: f32,
    pub cy: f32,
    pub fx: f32,
    pub fy: f32,
    pub k1: f32,
    pub k2: f32,
    pub k3: f32,
    pub k4: f32,
    pub k5: f32,
    pub k6: f32,
    pub codx: f32,
    pub cody: f32,
    pub p1: f32,
    pub p2: f32,
    /// Largest valid radius in normalised (z = 1) image coordinates.
    pub metric_radius: f32,
}

/// A rigid transform y = R·x + t, R row-major, t in millimetres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Extrinsics {
    pub rotation: [f32; 9],
    pub translation_mm: [f32; 3],
}

/// One camera: its intrinsics at the current mode and the transform from the depth frame into it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraCalibration {
    pub intrinsics: Intrinsics,
    /// Depth frame → this camera's frame.
    pub extrinsics: Extrinsics,
}

/// Why a calibration could not be read or used. Messages name the field and what was expected.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum CalibrationError {
    #[error("calibration JSON is not valid JSON: {0}")]
    Json(String),
    #[error("calibration field `{field}`: {problem}")]
    Field { field: String, problem: String },
    #[error("unsupported: {0}")]
    Unsupported(String),
    #[error("{what} has {got} pixels, expected {expected} ({width}×{height})")]
    ImageSize { what: &'static str, expected: usize, got: usize, width: u32, height: u32 },
    /// A caller's argument (a region, a size) that cannot be used with this calibration.
    #[error("{0}")]
    InvalidArgument(String),
}
