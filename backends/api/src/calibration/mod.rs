//! Camera calibration: the Azure Kinect factory calibration JSON, the mode-specific intrinsics libk4a
//! derives from it, the Brown–Conrady projection and its iterative inverse, extrinsics between the depth,
//! colour, gyro and accelerometer frames, and depth → colour registration.
//!
//! Conventions follow libk4a: 3D points are in millimetres in a camera's frame (x right, y down, z forward);
//! pixel coordinates put (0, 0) at the centre of the top-left pixel; the depth camera is the world frame.

mod camera;
mod device;
mod extrinsics;
mod json;
mod modes;
mod registration;
#[cfg(test)]
mod test_support;
mod types;

pub use json::{
    parse_factory_json, FactoryCalibration, FactoryCamera, FactoryInertialSensor, FactoryMetadata, LOCATION_COLOR,
    LOCATION_DEPTH, SENSOR_TYPE_ACCEL, SENSOR_TYPE_GYRO,
};
pub use modes::ModeGeometry;
pub use registration::{ColorRegion, DepthToColor, RayTable};
pub use types::{
    CalibrationError, CameraCalibration, CameraId, ColorResolution, DepthMode, DistortionModel, Extrinsics, Intrinsics,
};

use serde::{Deserialize, Serialize};

/// The calibration of one device at one depth mode and colour resolution: what every consumer of a
/// capture needs to turn pixels into 3D points and to move points between cameras.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    pub depth_mode: DepthMode,
    pub color_resolution: ColorResolution,
    /// Depth camera at `depth_mode`; its extrinsics are the identity (it is the world frame).
    pub depth: CameraCalibration,
    /// Colour camera at `color_resolution`; extrinsics map depth-frame points into the colour frame.
    pub color: CameraCalibration,
    /// Depth frame → gyroscope frame.
    pub gyro_from_depth: Extrinsics,
    /// Depth frame → accelerometer frame.
    pub accel_from_depth: Extrinsics,
    /// The factory calibration JSON exactly as the device (or recording) gave it, where there is one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub factory_json: Option<String>,
}
