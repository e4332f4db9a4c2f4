//! The Azure Kinect factory calibration JSON (`CalibrationInformation`), read into plain values.
//!
//! The parser walks a `serde_json::Value` by hand rather than deriving serde structs so that every error
//! names the exact JSON path (`CalibrationInformation.Cameras[1].Intrinsics.ModelParameters`) and says what
//! was expected. It never panics: it is the entry point the fuzz target calls.

use serde_json::{Map, Value};

use super::types::{CalibrationError, DistortionModel, Extrinsics, Intrinsics};

/// `Location` of the depth camera.
pub const LOCATION_DEPTH: &str = "CALIBRATION_CameraLocationD0";
/// `Location` of the colour (photo/video) camera.
pub const LOCATION_COLOR: &str = "CALIBRATION_CameraLocationPV0";
/// `SensorType` of the gyroscope.
pub const SENSOR_TYPE_GYRO: &str = "CALIBRATION_InertialSensorType_Gyro";
/// `SensorType` of the accelerometer.
pub const SENSOR_TYPE_ACCEL: &str = "CALIBRATION_InertialSensorType_Accelerometer";

/// libk4a treats a metric radius at or below this as "not estimated" …
const METRIC_RADIUS_UNSET_MAX: f32 = 1e-4;
/// … and substitutes this one (about a 120° field of view).
const METRIC_RADIUS_DEFAULT: f32 = 1.7;

const UTF8_BOM: &[u8] = b"\xEF\xBB\xBF";

/// The whole factory calibration of one device, as the JSON states it (translations converted to mm).
#[derive(Debug, Clone, PartialEq)]
pub struct FactoryCalibration {
    pub cameras: Vec<FactoryCamera>,
    pub inertial_sensors: Vec<FactoryInertialSensor>,
    pub metadata: FactoryMetadata,
}

/// One entry of `CalibrationInformation.Cameras`.
#[derive(Debug, Clone, PartialEq)]
pub struct FactoryCamera {
    /// `Location`, e.g. [`LOCATION_DEPTH`] or [`LOCATION_COLOR`].
    pub location: String,
    /// `Purpose`, e.g. `CALIBRATION_CameraPurposeDepth`.
    pub purpose: String,
    /// `Intrinsics.ModelType` exactly as written.
    pub model_type: String,
    /// `Intrinsics.ModelParameters` as written (14 or 15 numbers, unitized, 0-cornered, p2 before p1).
    pub parameters: Vec<f32>,
    /// The raw calibration as libk4a holds it: unitized and 0-cornered (cx, fx divided by the sensor width,
    /// cy, fy by its height), `width`/`height` = sensor size, metric radius already substituted.
    pub intrinsics: Intrinsics,
    /// `MetricRadius` exactly as written (0 on many units); `intrinsics.metric_radius` is the one to use.
    pub metric_radius_raw: f32,
    /// `Rt`: depth (world) frame → this camera, translation in millimetres.
    pub extrinsics: Extrinsics,
    pub sensor_width: u32,
    pub sensor_height: u32,
}

/// One entry of `CalibrationInformation.InertialSensors`.
#[derive(Debug, Clone, PartialEq)]
pub struct FactoryInertialSensor {
    /// `SensorType`, e.g. [`SENSOR_TYPE_GYRO`] or [`SENSOR_TYPE_ACCEL`].
    pub sensor_type: String,
    /// `Id`, e.g. `CALIBRATION_InertialSensorId_LSM6DSM`.
    pub id: String,
    pub bias_temperature_model: [f32; 12],
    pub bias_uncertainty: [f32; 3],
    pub mixing_matrix_temperature_model: [f32; 36],
    pub model_type_mask: u32,
    pub noise: [f32; 6],
    /// `Rt`: depth frame → this sensor, translation in millimetres.
    pub extrinsics: Extrinsics,
    pub second_order_scaling: [f32; 9],
    pub temperature_bounds_c: [f32; 2],
    pub temperature_c: f32,
}

/// `CalibrationInformation.Metadata`; libk4a ignores it, so every field is optional.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FactoryMetadata {
    pub serial_id: Option<String>,
    pub factory_cal_date: Option<String>,
    pub device_name: Option<String>,
    pub notes: Option<String>,
    /// `Version` as (Major, Minor).
    pub version: Option<(u32, u32)>,
}

impl FactoryCalibration {
    /// The camera with this `Location`.
    pub fn camera(&self, location: &str) -> Option<&FactoryCamera> {
        self.cameras.iter().find(|c| c.location == location)
    }

    /// The inertial sensor with this `SensorType`.
    pub fn inertial_sensor(&self, sensor_type: &str) -> Option<&FactoryInertialSensor> {
        self.inertial_sensors.iter().find(|s| s.sensor_type == sensor_type)
    }
}

/// Parse factory calibration JSON (optionally with a UTF-8 BOM and trailing NULs, as devices return it).
/// Never panics, whatever the bytes.
pub fn parse_factory_json(bytes: &[u8]) -> Result<FactoryCalibration, CalibrationError> {
    let body = strip_framing(bytes);
    let root: Value = serde_json::from_slice(body).map_err(|e| CalibrationError::Json(e.to_string()))?;
    let root = as_object(&root, "")?;
    let info_path = "CalibrationInformation";
    let info = as_object(required(root, "", "CalibrationInformation")?, info_path)?;

    let cameras_path = format!("{info_path}.Cameras");
    let cameras = as_array(required(info, info_path, "Cameras")?, &cameras_path)?
        .iter()
        .enumerate()
        .map(|(i, v)| parse_camera(v, &format!("{cameras_path}[{i}]")))
        .collect::<Result<Vec<_>, _>>()?;

    let imus_path = format!("{info_path}.InertialSensors");
    let inertial_sensors = match info.get("InertialSensors") {
        None => Vec::new(),
        Some(v) => as_array(v, &imus_path)?
            .iter()
            .enumerate()
            .map(|(i, v)| parse_inertial_sensor(v, &format!("{imus_path}[{i}]")))
            .collect::<Result<Vec<_>, _>>()?,
    };

    let metadata = match info.get("Metadata") {
        None => FactoryMetadata::default(),
        Some(v) => parse_metadata(v, &format!("{info_path}.Metadata"))?,
    };

    Ok(FactoryCalibration { cameras, inertial_sensors, metadata })
}

/// Drop a leading UTF-8 BOM and trailing NULs/whitespace (`k4a_device_get_raw_calibration` appends a NUL).
pub(crate) fn strip_framing(bytes: &[u8]) -> &[u8] {
    let body = bytes.strip_prefix(UTF8_BOM).unwrap_or(bytes);
    let end = body.iter().rposition(|b| !matches!(b, 0 | b' ' | b'\t' | b'\r' | b'\n')).map_or(0, |i| i + 1);
    body.get(..end).unwrap_or(body)
}

fn parse_camera(value: &Value, path: &str) -> Result<FactoryCamera, CalibrationError> {
    let camera = as_object(value, path)?;
    let location = string(required(camera, path, "Location")?, &join(path, "Location"))?;
    let purpose = string(required(camera, path, "Purpose")?, &join(path, "Purpose"))?;

    let intr_path = join(path, "Intrinsics");
    let intr = as_object(required(camera, path, "Intrinsics")?, &intr_path)?;
    let model_type = string(required(intr, &intr_path, "ModelType")?, &join(&intr_path, "ModelType"))?;
    let model = distortion_model(&model_type).ok_or_else(|| CalibrationError::Field {
        field: join(&intr_path, "ModelType"),
        problem: format!("unknown lens distortion model {model_type:?}"),
    })?;
    let params_path = join(&intr_path, "ModelParameters");
    let parameters = f32_vec(required(intr, &intr_path, "ModelParameters")?, &params_path)?;
    if parameters.len() != 14 && parameters.len() != 15 {
        return Err(field_error(&params_path, format!("expected 14 or 15 numbers, got {}", parameters.len())));
    }
    let count_path = join(&intr_path, "ModelParameterCount");
    let count = unsigned(required(intr, &intr_path, "ModelParameterCount")?, &count_path)?;
    if count as usize != parameters.len() {
        return Err(field_error(
            &count_path,
            format!("says {count} but ModelParameters has {} numbers", parameters.len()),
        ));
    }

    let radius_path = join(path, "MetricRadius");
    let metric_radius_raw = f32_number(required(camera, path, "MetricRadius")?, &radius_path)?;
    // A factory radius of 0 means calibration did not estimate it; libk4a falls back to ~120° FOV.
    let metric_radius =
        if metric_radius_raw <= METRIC_RADIUS_UNSET_MAX { METRIC_RADIUS_DEFAULT } else { metric_radius_raw };

    let extrinsics = parse_rt(required(camera, path, "Rt")?, &join(path, "Rt"))?;
    let sensor_width = positive_size(required(camera, path, "SensorWidth")?, &join(path, "SensorWidth"))?;
    let sensor_height = positive_size(required(camera, path, "SensorHeight")?, &join(path, "SensorHeight"))?;

    let p = |i: usize| parameters.get(i).copied().unwrap_or(0.0);
    let intrinsics = Intrinsics {
        model,
        width: sensor_width,
        height: sensor_height,
        cx: p(0),
        cy: p(1),
        fx: p(2),
        fy: p(3),
        k1: p(4),
        k2: p(5),
        k3: p(6),
        k4: p(7),
        k5: p(8),
        k6: p(9),
        codx: p(10),
        cody: p(11),
        // The JSON (and libk4a's parameter union) stores p2 before p1.
        p2: p(12),
        p1: p(13),
        metric_radius,
    };

    Ok(FactoryCamera {
        location,
        purpose,
        model_type,
        parameters,
        intrinsics,
        metric_radius_raw,
        extrinsics,
        sensor_width,
        sensor_height,
    })
}

fn parse_inertial_sensor(value: &Value, path: &str) -> Result<FactoryInertialSensor, CalibrationError> {
    let s = as_object(value, path)?;
    let arr = |key: &str| -> Result<Vec<f32>, CalibrationError> { f32_vec(required(s, path, key)?, &join(path, key)) };
    Ok(FactoryInertialSensor {
        sensor_type: string(required(s, path, "SensorType")?, &join(path, "SensorType"))?,
        id: string(required(s, path, "Id")?, &join(path, "Id"))?,
        bias_temperature_model: fixed(arr("BiasTemperatureModel")?, &join(path, "BiasTemperatureModel"))?,
        bias_uncertainty: fixed(arr("BiasUncertainty")?, &join(path, "BiasUncertainty"))?,
        mixing_matrix_temperature_model: fixed(
            arr("MixingMatrixTemperatureModel")?,
            &join(path, "MixingMatrixTemperatureModel"),
        )?,
        model_type_mask: unsigned(required(s, path, "ModelTypeMask")?, &join(path, "ModelTypeMask"))?,
        noise: fixed(arr("Noise")?, &join(path, "Noise"))?,
        extrinsics: parse_rt(required(s, path, "Rt")?, &join(path, "Rt"))?,
        second_order_scaling: fixed(arr("SecondOrderScaling")?, &join(path, "SecondOrderScaling"))?,
        temperature_bounds_c: fixed(arr("TemperatureBounds")?, &join(path, "TemperatureBounds"))?,
        temperature_c: f32_number(required(s, path, "TemperatureC")?, &join(path, "TemperatureC"))?,
    })
}

fn parse_metadata(value: &Value, path: &str) -> Result<FactoryMetadata, CalibrationError> {
    let m = as_object(value, path)?;
    let opt_string = |key: &str| -> Result<Option<String>, CalibrationError> {
        m.get(key).map(|v| string(v, &join(path, key))).transpose()
    };
    let version = match m.get("Version") {
        None => None,
        Some(v) => {
            let vpath = join(path, "Version");
            let vo = as_object(v, &vpath)?;
            let major = unsigned(required(vo, &vpath, "Major")?, &join(&vpath, "Major"))?;
            let minor = unsigned(required(vo, &vpath, "Minor")?, &join(&vpath, "Minor"))?;
            Some((major, minor))
        }
    };
    Ok(FactoryMetadata {
        serial_id: opt_string("SerialId")?,
        factory_cal_date: opt_string("FactoryCalDate")?,
        device_name: opt_string("DeviceName")?,
        notes: opt_string("Notes")?,
        version,
    })
}

/// `Rt` {Rotation[9] row-major, Translation[3] metres} → [`Extrinsics`] in millimetres.
fn parse_rt(value: &Value, path: &str) -> Result<Extrinsics, CalibrationError> {
    let rt = as_object(value, path)?;
    let rotation: [f32; 9] =
        fixed(f32_vec(required(rt, path, "Rotation")?, &join(path, "Rotation"))?, &join(path, "Rotation"))?;
    let translation_m: [f32; 3] =
        fixed(f32_vec(required(rt, path, "Translation")?, &join(path, "Translation"))?, &join(path, "Translation"))?;
    // libk4a scales in f32, so do the same to get bit-identical millimetres.
    Ok(Extrinsics { rotation, translation_mm: translation_m.map(|t| t * 1000.0) })
}

fn distortion_model(name: &str) -> Option<DistortionModel> {
    match name {
        "CALIBRATION_LensDistortionModelTheta" => Some(DistortionModel::Theta),
        "CALIBRATION_LensDistortionModelPolynomial3K" => Some(DistortionModel::Polynomial3K),
        "CALIBRATION_LensDistortionModelRational6KT" => Some(DistortionModel::Rational6KT),
        "CALIBRATION_LensDistortionModelBrownConrady" => Some(DistortionModel::BrownConrady),
        _ => None,
    }
}

// ---- small typed accessors; each error names the full path ----

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_owned()
    } else {
        format!("{path}.{key}")
    }
}

fn field_error(path: &str, problem: impl Into<String>) -> CalibrationError {
    let field = if path.is_empty() { "(root)".to_owned() } else { path.to_owned() };
    CalibrationError::Field { field, problem: problem.into() }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn required<'a>(obj: &'a Map<String, Value>, path: &str, key: &str) -> Result<&'a Value, CalibrationError> {
    obj.get(key).ok_or_else(|| field_error(&join(path, key), "missing"))
}

fn as_object<'a>(v: &'a Value, path: &str) -> Result<&'a Map<String, Value>, CalibrationError> {
    v.as_object().ok_or_else(|| field_error(path, format!("expected an object, got {}", kind(v))))
}

fn as_array<'a>(v: &'a Value, path: &str) -> Result<&'a Vec<Value>, CalibrationError> {
    v.as_array().ok_or_else(|| field_error(path, format!("expected an array, got {}", kind(v))))
}

fn string(v: &Value, path: &str) -> Result<String, CalibrationError> {
    v.as_str().map(str::to_owned).ok_or_else(|| field_error(path, format!("expected a string, got {}", kind(v))))
}

fn f32_number(v: &Value, path: &str) -> Result<f32, CalibrationError> {
    let x = v.as_f64().ok_or_else(|| field_error(path, format!("expected a number, got {}", kind(v))))?;
    // Narrowing to f32 is what libk4a does; a value that overflows f32 is corrupt, not a calibration.
    let narrowed = x as f32;
    if narrowed.is_finite() {
        Ok(narrowed)
    } else {
        Err(field_error(path, format!("number {x} is out of f32 range")))
    }
}

/// A non-negative whole number that fits u32 (written either as `1024` or `1024.0`).
fn unsigned(v: &Value, path: &str) -> Result<u32, CalibrationError> {
    let as_u32 = match v {
        Value::Number(n) => n.as_u64().and_then(|u| u32::try_from(u).ok()).or_else(|| {
            n.as_f64().filter(|f| f.fract() == 0.0 && *f >= 0.0 && *f <= f64::from(u32::MAX)).map(|f| f as u32)
        }),
        _ => None,
    };
    as_u32.ok_or_else(|| match v {
        Value::Number(n) => field_error(path, format!("expected a whole number 0..=4294967295, got {n}")),
        other => field_error(path, format!("expected a whole number, got {}", kind(other))),
    })
}

fn positive_size(v: &Value, path: &str) -> Result<u32, CalibrationError> {
    match unsigned(v, path)? {
        0 => Err(field_error(path, "expected a positive size, got 0")),
        n => Ok(n),
    }
}

fn f32_vec(v: &Value, path: &str) -> Result<Vec<f32>, CalibrationError> {
    as_array(v, path)?.iter().enumerate().map(|(i, e)| f32_number(e, &format!("{path}[{i}]"))).collect()
}

fn fixed<const N: usize>(values: Vec<f32>, path: &str) -> Result<[f32; N], CalibrationError> {
    let got = values.len();
    values.try_into().map_err(|_| field_error(path, format!("expected {N} numbers, got {got}")))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::super::test_support::{assert_close, real_calibration_json, with_json_edit};
    use super::*;

    fn real_or_skip() -> Option<Vec<u8>> {
        real_calibration_json()
    }

    fn field_err(result: Result<FactoryCalibration, CalibrationError>) -> (String, String) {
        match result {
            Err(CalibrationError::Field { field, problem }) => (field, problem),
            other => panic!("expected a field error, got {other:?}"),
        }
    }

    #[test]
    fn shared_data_real_calibration_values() {
        let Some(json) = real_or_skip() else { return };
        let cal = parse_factory_json(&json).unwrap();
        assert_eq!(cal.cameras.len(), 2);
        assert_eq!(cal.inertial_sensors.len(), 2);

        let depth = cal.camera(LOCATION_DEPTH).unwrap();
        assert_eq!(depth.purpose, "CALIBRATION_CameraPurposeDepth");
        assert_eq!(depth.intrinsics.model, DistortionModel::BrownConrady);
        assert_eq!(depth.parameters.len(), 14);
        assert_eq!((depth.sensor_width, depth.sensor_height), (1024, 1024));
        assert_close(depth.intrinsics.cx, 0.512_969_8_f32);
        assert_close(depth.intrinsics.k1, 0.547_939_8_f32);
        // p2 is index 12, p1 index 13.
        assert_close(depth.intrinsics.p2, -7.210_416e-5_f32);
        assert_close(depth.intrinsics.p1, 2.055_753_4e-5_f32);
        assert_close(depth.intrinsics.metric_radius, 1.739_999_8_f32);
        assert_eq!(
            depth.extrinsics,
            Extrinsics { rotation: [1., 0., 0., 0., 1., 0., 0., 0., 1.], translation_mm: [0.; 3] }
        );

        let color = cal.camera(LOCATION_COLOR).unwrap();
        assert_eq!(color.purpose, "CALIBRATION_CameraPurposePhotoVideo");
        assert_eq!((color.sensor_width, color.sensor_height), (4096, 3072));
        assert_eq!(color.metric_radius_raw, 0.0);
        assert_eq!(color.intrinsics.metric_radius, 1.7);
        assert_close(color.intrinsics.fy, 0.637_423_9_f32);
        let t = color.extrinsics.translation_mm;
        assert!((t[0] + 32.083_43).abs() < 1e-4 && (t[1] + 2.205_373).abs() < 1e-4 && (t[2] - 3.883_693).abs() < 1e-4);
        assert_close(color.extrinsics.rotation[5], 0.086_160_325_f32);

        let gyro = cal.inertial_sensor(SENSOR_TYPE_GYRO).unwrap();
        assert_eq!(gyro.id, "CALIBRATION_InertialSensorId_LSM6DSM");
        assert_eq!(gyro.model_type_mask, 16);
        assert_close(gyro.bias_temperature_model[0], -0.000_388_402_5_f32);
        assert_eq!(gyro.temperature_bounds_c, [5.0, 60.0]);
        assert_close(gyro.noise[0], 0.000_95_f32);
        assert_eq!(gyro.extrinsics.translation_mm, [0.0; 3]);
        let accel = cal.inertial_sensor(SENSOR_TYPE_ACCEL).unwrap();
        assert_eq!(accel.model_type_mask, 56);
        assert_close(accel.mixing_matrix_temperature_model[16], 0.989_199_64_f32);
        assert!((accel.extrinsics.translation_mm[0] + 50.983_24).abs() < 1e-3);
        assert_eq!(accel.second_order_scaling, [0.0; 9]);
        assert_eq!(accel.temperature_c, 0.0);

        let m = &cal.metadata;
        assert_eq!(m.serial_id.as_deref(), Some("001514394512"));
        assert_eq!(m.factory_cal_date.as_deref(), Some("11/9/2019 10:32:12 AM GMT"));
        assert_eq!(m.device_name.as_deref(), Some("AzureKinect-PV"));
        assert_eq!(m.notes.as_deref(), Some("PV0_max_radius_invalid"));
        assert_eq!(m.version, Some((1, 2)));
    }

    #[test]
    fn shared_data_pretty_compact_and_bom_forms_parse_identically() {
        let Some(json) = real_or_skip() else { return };
        let pretty = parse_factory_json(&json).unwrap();
        let value: Value = serde_json::from_slice(&json).unwrap();
        let compact = serde_json::to_vec(&value).unwrap();
        assert!(compact.len() < json.len() / 2 + 200, "compact form is much shorter");
        assert_eq!(parse_factory_json(&compact).unwrap(), pretty);
        let mut framed = UTF8_BOM.to_vec();
        framed.extend_from_slice(&compact);
        framed.push(0);
        assert_eq!(parse_factory_json(&framed).unwrap(), pretty);
    }

    #[test]
    fn shared_data_wrong_parameter_count_names_the_path() {
        let Some(json) = real_or_skip() else { return };
        let bad = with_json_edit(&json, |v| {
            let params =
                v["CalibrationInformation"]["Cameras"][1]["Intrinsics"]["ModelParameters"].as_array_mut().unwrap();
            params.truncate(9);
        });
        let (field, problem) = field_err(parse_factory_json(&bad));
        assert_eq!(field, "CalibrationInformation.Cameras[1].Intrinsics.ModelParameters");
        assert_eq!(problem, "expected 14 or 15 numbers, got 9");
    }

    #[test]
    fn shared_data_missing_and_mistyped_fields_name_the_path() {
        let Some(json) = real_or_skip() else { return };
        let missing = with_json_edit(&json, |v| {
            v["CalibrationInformation"]["Cameras"][0].as_object_mut().unwrap().remove("SensorWidth");
        });
        assert_eq!(
            field_err(parse_factory_json(&missing)),
            ("CalibrationInformation.Cameras[0].SensorWidth".to_owned(), "missing".to_owned())
        );

        let mistyped = with_json_edit(&json, |v| {
            v["CalibrationInformation"]["InertialSensors"][1]["Rt"]["Translation"][2] = Value::from("x");
        });
        assert_eq!(
            field_err(parse_factory_json(&mistyped)),
            (
                "CalibrationInformation.InertialSensors[1].Rt.Translation[2]".to_owned(),
                "expected a number, got a string".to_owned()
            )
        );

        let short_rotation = with_json_edit(&json, |v| {
            v["CalibrationInformation"]["Cameras"][1]["Rt"]["Rotation"].as_array_mut().unwrap().pop();
        });
        assert_eq!(
            field_err(parse_factory_json(&short_rotation)),
            ("CalibrationInformation.Cameras[1].Rt.Rotation".to_owned(), "expected 9 numbers, got 8".to_owned())
        );

        let bad_model = with_json_edit(&json, |v| {
            v["CalibrationInformation"]["Cameras"][0]["Intrinsics"]["ModelType"] = Value::from("Fisheye");
        });
        let (field, problem) = field_err(parse_factory_json(&bad_model));
        assert_eq!(field, "CalibrationInformation.Cameras[0].Intrinsics.ModelType");
        assert!(problem.contains("Fisheye"), "{problem}");

        let count_mismatch = with_json_edit(&json, |v| {
            v["CalibrationInformation"]["Cameras"][0]["Intrinsics"]["ModelParameterCount"] = Value::from(15);
        });
        let (field, _) = field_err(parse_factory_json(&count_mismatch));
        assert_eq!(field, "CalibrationInformation.Cameras[0].Intrinsics.ModelParameterCount");

        let negative_size = with_json_edit(&json, |v| {
            v["CalibrationInformation"]["Cameras"][0]["SensorHeight"] = Value::from(-3);
        });
        let (field, _) = field_err(parse_factory_json(&negative_size));
        assert_eq!(field, "CalibrationInformation.Cameras[0].SensorHeight");

        let huge = with_json_edit(&json, |v| {
            v["CalibrationInformation"]["Cameras"][0]["MetricRadius"] = Value::from(1e300);
        });
        let (field, problem) = field_err(parse_factory_json(&huge));
        assert_eq!(field, "CalibrationInformation.Cameras[0].MetricRadius");
        assert!(problem.contains("f32 range"), "{problem}");
    }

    #[test]
    fn shared_data_rational_6kt_with_15_parameters() {
        let Some(json) = real_or_skip() else { return };
        let edited = with_json_edit(&json, |v| {
            let intr = &mut v["CalibrationInformation"]["Cameras"][0]["Intrinsics"];
            intr["ModelType"] = Value::from("CALIBRATION_LensDistortionModelRational6KT");
            intr["ModelParameterCount"] = Value::from(15);
            let params = intr["ModelParameters"].as_array_mut().unwrap();
            params[10] = Value::from(0.001);
            params[11] = Value::from(-0.002);
            params.push(Value::from(1.5));
        });
        let cal = parse_factory_json(&edited).unwrap();
        let depth = cal.camera(LOCATION_DEPTH).unwrap();
        assert_eq!(depth.intrinsics.model, DistortionModel::Rational6KT);
        assert_eq!(depth.parameters.len(), 15);
        assert_eq!(depth.parameters[14], 1.5);
        assert_eq!((depth.intrinsics.codx, depth.intrinsics.cody), (0.001, -0.002));
        // libk4a projects with the camera's MetricRadius field, not the 15th parameter.
        assert_close(depth.intrinsics.metric_radius, 1.739_999_8_f32);
    }

    #[test]
    fn metadata_is_optional_and_minimal_document_parses() {
        let doc = br#"{"CalibrationInformation": {"Cameras": []}}"#;
        let cal = parse_factory_json(doc).unwrap();
        assert!(cal.cameras.is_empty() && cal.inertial_sensors.is_empty());
        assert_eq!(cal.metadata, FactoryMetadata::default());
    }

    #[test]
    fn garbage_never_panics_and_reports_json_or_field_errors() {
        let samples: &[&[u8]] = &[
            b"",
            b"\xEF\xBB\xBF",
            b"\0\0\0",
            b"[]",
            b"null",
            b"{\"CalibrationInformation\": 3}",
            b"{\"CalibrationInformation\": {\"Cameras\": [1]}}",
            b"{\"CalibrationInformation\": {\"Cameras\": [{}]}}",
            b"\xff\xfe{",
            b"{\"CalibrationInformation\": {\"Cameras\": [], \"Metadata\": {\"Version\": {\"Major\": 1.5}}}}",
        ];
        for s in samples {
            assert!(parse_factory_json(s).is_err(), "{s:?}");
        }
        // Deep nesting hits serde_json's recursion limit instead of the stack.
        let deep = "[".repeat(100_000);
        assert!(matches!(parse_factory_json(deep.as_bytes()), Err(CalibrationError::Json(_))));
        assert_eq!(
            field_err(parse_factory_json(b"{\"CalibrationInformation\": {\"Cameras\": [{}]}}")).0,
            "CalibrationInformation.Cameras[0].Location"
        );
        assert_eq!(field_err(parse_factory_json(b"[]")).0, "(root)");
    }

    #[test]
    fn strip_framing_removes_bom_and_trailing_nul() {
        assert_eq!(strip_framing(b"\xEF\xBB\xBF{}\0\n"), b"{}");
        assert_eq!(strip_framing(b"{}"), b"{}");
        assert_eq!(strip_framing(b"\0"), b"");
    }
}
