//! A plausible Azure Kinect factory calibration for the synthetic sensor, written as the device's JSON and
//! parsed with vfa-backend's parser, so the project's own camera model is what projects synthetic images.
//!
//! The numbers are invented but of the magnitudes a retail unit has (cf. the real unit in
//! shared/data/k4a/pyk4a-recording/calibration.json): Brown–Conrady intrinsics stored unitized and
//! 0-cornered (p2 before p1), a rational radial model on the colour lens, the colour camera ~32 mm to the
//! depth camera's left and tilted ~5.8° about x, and an LSM6DSM IMU rotated ~90° into the body frame.

use glam::{Mat3, Vec3};
use vfa_backend::calibration::{CalibrationError, ColorResolution, DepthMode};
use vfa_backend::Calibration;

/// The synthetic device's serial number (12 digits like a real unit; the 999 prefix marks it synthetic).
pub const SYNTHETIC_SERIAL: &str = "999000000001";

/// Depth camera, unitized by its 1024×1024 sensor: cx, cy, fx, fy, k1..k6, codx, cody, p2, p1.
const DEPTH_PARAMETERS: [f64; 14] = [
    0.508_94, 0.515_21, 0.492_45, 0.492_58, 0.5412, -0.0231, -0.0021, 0.8821, 0.0893, -0.0127, 0.0,
    0.0, -5.1e-5, 3.2e-5,
];
/// Colour camera, unitized by its 4096×3072 sensor (720P: fx ≈ 613 px, principal point ≈ (640.8, 364.4)).
const COLOR_PARAMETERS: [f64; 14] = [
    0.501_02, 0.505_12, 0.479_11, 0.638_85, 0.3412, -2.4517, 1.4188, 0.2205, -2.2693, 1.3445, 0.0,
    0.0, -1.7e-4, 2.6e-4,
];
/// Depth → colour: rotation about x (the depth camera looks ~6° further down), tiny yaw and roll.
const COLOR_TILT_DEG: [f32; 3] = [5.8, -0.035, 0.068];
/// Depth → colour translation, metres (the colour camera sits 32 mm along the depth camera's −x).
const COLOR_TRANSLATION_M: [f64; 3] = [-0.031_96, -0.001_87, 0.004_12];

/// The calibration at NFOV_UNBINNED depth and 720P colour, parsed from [`synthetic_calibration_json`].
pub fn synthetic_calibration() -> Calibration {
    // The JSON is a constant of this module and a unit test parses it, so failure here is a bug, not input.
    #[allow(clippy::expect_used)]
    try_synthetic_calibration().expect("the built-in synthetic calibration JSON parses")
}

/// [`synthetic_calibration`] without the panic path.
pub fn try_synthetic_calibration() -> Result<Calibration, CalibrationError> {
    Calibration::from_factory_json(
        synthetic_calibration_json().as_bytes(),
        DepthMode::NfovUnbinned,
        ColorResolution::R720p,
    )
}

fn rotation_xyz_deg(angles: [f32; 3]) -> Mat3 {
    let [x, y, z] = angles.map(f32::to_radians);
    Mat3::from_rotation_z(z) * Mat3::from_rotation_y(y) * Mat3::from_rotation_x(x)
}

/// Row-major 9 numbers of a rotation matrix.
fn rows(m: Mat3) -> [f64; 9] {
    let t = m.transpose(); // glam is column-major: the columns of mᵀ are the rows of m.
    let mut out = [0.0; 9];
    for (i, c) in [t.x_axis, t.y_axis, t.z_axis].iter().enumerate() {
        out[3 * i] = f64::from(c.x);
        out[3 * i + 1] = f64::from(c.y);
        out[3 * i + 2] = f64::from(c.z);
    }
    out
}

fn list(values: &[f64]) -> String {
    values
        .iter()
        .map(|v| format!("{v:e}"))
        .collect::<Vec<_>>()
        .join(", ")
}

#[allow(clippy::too_many_arguments)]
fn camera_json(
    location: &str,
    purpose: &str,
    params: &[f64; 14],
    radius: f64,
    rotation: [f64; 9],
    t: [f64; 3],
    w: u32,
    h: u32,
) -> String {
    format!(
        r#"{{
        "Intrinsics": {{ "ModelParameterCount": 14, "ModelParameters": [{}], "ModelType": "CALIBRATION_LensDistortionModelBrownConrady" }},
        "Location": "{location}",
        "Purpose": "{purpose}",
        "MetricRadius": {radius},
        "Rt": {{ "Rotation": [{}], "Translation": [{}] }},
        "SensorHeight": {h},
        "SensorWidth": {w},
        "Shutter": "CALIBRATION_ShutterTypeUndefined",
        "ThermalAdjustmentParams": {{ "Params": [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0] }}
      }}"#,
        list(params),
        list(&rotation),
        list(&t)
    )
}

/// One IMU entry: bias and mixing models constant in temperature (only the c0 terms set), like the factory.
fn imu_json(
    sensor_type: &str,
    mask: u32,
    bias: [f64; 3],
    noise: f64,
    uncertainty: f64,
    rotation: [f64; 9],
    t: [f64; 3],
) -> String {
    let mut bias_model = [0.0; 12];
    let mut mixing = [0.0; 36];
    for i in 0..3 {
        bias_model[4 * i] = bias[i];
    }
    for (k, v) in [
        1.0015, 0.0017, -0.0003, 0.0016, 0.9968, 0.0027, -0.0004, 0.0029, 1.0021,
    ]
    .iter()
    .enumerate()
    {
        mixing[4 * k] = *v;
    }
    format!(
        r#"{{
        "BiasTemperatureModel": [{}],
        "BiasUncertainty": [{uncertainty:e}, {uncertainty:e}, {uncertainty:e}],
        "Id": "CALIBRATION_InertialSensorId_LSM6DSM",
        "MixingMatrixTemperatureModel": [{}],
        "ModelTypeMask": {mask},
        "Noise": [{noise:e}, {noise:e}, {noise:e}, 0, 0, 0],
        "Rt": {{ "Rotation": [{}], "Translation": [{}] }},
        "SecondOrderScaling": [0, 0, 0, 0, 0, 0, 0, 0, 0],
        "SensorType": "{sensor_type}",
        "TemperatureBounds": [5, 60],
        "TemperatureC": 0
      }}"#,
        list(&bias_model),
        list(&mixing),
        list(&rotation),
        list(&t)
    )
}

/// The factory calibration JSON of the synthetic device (what the MCAP recorder stores).
pub fn synthetic_calibration_json() -> String {
    let identity = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    let depth = camera_json(
        "CALIBRATION_CameraLocationD0",
        "CALIBRATION_CameraPurposeDepth",
        &DEPTH_PARAMETERS,
        1.74,
        identity,
        [0.0; 3],
        1024,
        1024,
    );
    let color = camera_json(
        "CALIBRATION_CameraLocationPV0",
        "CALIBRATION_CameraPurposePhotoVideo",
        &COLOR_PARAMETERS,
        // Like most retail units: not estimated, so libk4a substitutes 1.7.
        0.0,
        rows(rotation_xyz_deg(COLOR_TILT_DEG)),
        COLOR_TRANSLATION_M,
        4096,
        3072,
    );
    // The IMU's axes are the body's rotated: x_imu = −z_depth, y_imu = −x_depth, z_imu = y_depth, then a
    // tilt of a few degrees about the depth camera's x.
    let body = Mat3::from_cols(
        Vec3::new(0.0, -1.0, 0.0),
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(-1.0, 0.0, 0.0),
    );
    let gyro_rotation = body * Mat3::from_rotation_x(-6.3_f32.to_radians());
    let accel_rotation = body * Mat3::from_rotation_x(-6.1_f32.to_radians());
    let gyro = imu_json(
        "CALIBRATION_InertialSensorType_Gyro",
        16,
        [-4.1e-4, 6.1e-3, 1.3e-3],
        9.5e-4,
        1e-4,
        rows(gyro_rotation),
        [0.0; 3],
    );
    let accel = imu_json(
        "CALIBRATION_InertialSensorType_Accelerometer",
        56,
        [0.127, 0.0061, -0.402],
        0.0107,
        0.01,
        rows(accel_rotation),
        [-0.051_12, 0.003_58, 0.001_41],
    );
    format!(
        r#"{{
  "CalibrationInformation": {{
    "Cameras": [
      {depth},
      {color}
    ],
    "InertialSensors": [
      {gyro},
      {accel}
    ],
    "Metadata": {{
      "SerialId": "{SYNTHETIC_SERIAL}",
      "FactoryCalDate": "1/1/2025 12:00:00 AM GMT",
      "Version": {{ "Major": 1, "Minor": 2 }},
      "DeviceName": "AzureKinect-PV",
      "Notes": "synthetic (vfa-synth)"
    }}
  }}
}}
"#
    )
}
