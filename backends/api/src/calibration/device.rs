//! Building a [`Calibration`] — from the factory JSON at a depth mode and colour resolution, or from plain
//! pinhole parameters — and the frame lookups on it.

use super::json::{
    parse_factory_json, FactoryCalibration, FactoryCamera, LOCATION_COLOR, LOCATION_DEPTH, SENSOR_TYPE_ACCEL,
    SENSOR_TYPE_GYRO,
};
use super::types::{
    CalibrationError, CameraCalibration, CameraId, ColorResolution, DepthMode, DistortionModel, Extrinsics, Intrinsics,
};
use super::Calibration;

impl FactoryCalibration {
    /// The calibration libk4a would report at this depth mode and colour resolution. A camera that is
    /// `Off` gets all-zero intrinsics (it cannot project) but keeps its extrinsics. The factory JSON text
    /// is not kept here; [`Calibration::from_factory_json`] keeps it.
    pub fn at_mode(
        &self,
        depth_mode: DepthMode,
        color_resolution: ColorResolution,
    ) -> Result<Calibration, CalibrationError> {
        if depth_mode == DepthMode::Custom || color_resolution == ColorResolution::Custom {
            return Err(CalibrationError::Unsupported(
                "CUSTOM modes have no factory intrinsics; use Calibration::pinhole".to_owned(),
            ));
        }
        if depth_mode == DepthMode::Off && color_resolution == ColorResolution::Off {
            return Err(CalibrationError::Unsupported("both depth and colour are OFF".to_owned()));
        }
        let depth_cam = self.required_camera(LOCATION_DEPTH)?;
        let color_cam = self.required_camera(LOCATION_COLOR)?;
        let imu_extrinsics = |sensor_type: &str| {
            self.inertial_sensor(sensor_type).map(|s| s.extrinsics).ok_or_else(|| CalibrationError::Field {
                field: "CalibrationInformation.InertialSensors".to_owned(),
                problem: format!("no sensor with SensorType {sensor_type}"),
            })
        };

        let depth_intrinsics = match depth_mode {
            DepthMode::Off => zero_intrinsics(),
            mode => mode.intrinsics(&supported_model(depth_cam)?)?,
        };
        let color_intrinsics = match color_resolution {
            ColorResolution::Off => zero_intrinsics(),
            res => res.intrinsics(&supported_model(color_cam)?)?,
        };
        Ok(Calibration {
            depth_mode,
            color_resolution,
            // The depth camera is the world frame; its Rt is identity in every factory file.
            depth: CameraCalibration { intrinsics: depth_intrinsics, extrinsics: depth_cam.extrinsics },
            color: CameraCalibration { intrinsics: color_intrinsics, extrinsics: color_cam.extrinsics },
            gyro_from_depth: imu_extrinsics(SENSOR_TYPE_GYRO)?,
            accel_from_depth: imu_extrinsics(SENSOR_TYPE_ACCEL)?,
            factory_json: None,
        })
    }

    fn required_camera(&self, location: &str) -> Result<&FactoryCamera, CalibrationError> {
        self.camera(location).ok_or_else(|| CalibrationError::Field {
            field: "CalibrationInformation.Cameras".to_owned(),
            problem: format!("no camera with Location {location}"),
        })
    }
}

/// The unitized intrinsics, refusing models libk4a cannot project with.
fn supported_model(camera: &FactoryCamera) -> Result<Intrinsics, CalibrationError> {
    match camera.intrinsics.model {
        DistortionModel::BrownConrady | DistortionModel::Rational6KT => Ok(camera.intrinsics),
        _ => Err(CalibrationError::Unsupported(format!(
            "camera {} uses {}; only Brown–Conrady and Rational6KT can be projected",
            camera.location, camera.model_type
        ))),
    }
}

fn zero_intrinsics() -> Intrinsics {
    Intrinsics {
        model: DistortionModel::BrownConrady,
        width: 0,
        height: 0,
        cx: 0.0,
        cy: 0.0,
        fx: 0.0,
        fy: 0.0,
        k1: 0.0,
        k2: 0.0,
        k3: 0.0,
        k4: 0.0,
        k5: 0.0,
        k6: 0.0,
        codx: 0.0,
        cody: 0.0,
        p1: 0.0,
        p2: 0.0,
        metric_radius: 0.0,
    }
}

impl Calibration {
    /// Parse factory JSON (BOM and trailing NUL tolerated) and derive the calibration at this mode; the
    /// text is kept verbatim (minus trailing NULs) in `factory_json`.
    pub fn from_factory_json(
        json: &[u8],
        depth_mode: DepthMode,
        color_resolution: ColorResolution,
    ) -> Result<Calibration, CalibrationError> {
        let factory = parse_factory_json(json)?;
        let mut calibration = factory.at_mode(depth_mode, color_resolution)?;
        let end = json.iter().rposition(|&b| b != 0).map_or(0, |i| i + 1);
        let text = std::str::from_utf8(json.get(..end).unwrap_or(json))
            .map_err(|e| CalibrationError::Json(format!("calibration JSON is not UTF-8: {e}")))?;
        calibration.factory_json = Some(text.to_owned());
        Ok(calibration)
    }

    /// A calibration for a non-Kinect RGB-D camera given as two pinhole (or any) intrinsics and the
    /// depth → colour transform. Modes are `Custom`; the IMU frames are taken to be the depth frame.
    pub fn pinhole(depth: Intrinsics, color: Intrinsics, color_from_depth: Extrinsics) -> Calibration {
        Calibration {
            depth_mode: DepthMode::Custom,
            color_resolution: ColorResolution::Custom,
            depth: CameraCalibration { intrinsics: depth, extrinsics: Extrinsics::IDENTITY },
            color: CameraCalibration { intrinsics: color, extrinsics: color_from_depth },
            gyro_from_depth: Extrinsics::IDENTITY,
            accel_from_depth: Extrinsics::IDENTITY,
            factory_json: None,
        }
    }

    /// The depth camera or the colour camera; `None` for the IMU frames, which have no intrinsics.
    pub fn camera(&self, id: CameraId) -> Option<&CameraCalibration> {
        match id {
            CameraId::Depth => Some(&self.depth),
            CameraId::Color => Some(&self.color),
            CameraId::Gyro | CameraId::Accel => None,
        }
    }

    /// Depth (world) frame → `id`'s frame.
    pub fn from_depth(&self, id: CameraId) -> Extrinsics {
        match id {
            CameraId::Depth => self.depth.extrinsics,
            CameraId::Color => self.color.extrinsics,
            CameraId::Gyro => self.gyro_from_depth,
            CameraId::Accel => self.accel_from_depth,
        }
    }

    /// `source` frame → `target` frame: R = R_t·R_sᵀ, t = t_t − R_t·R_sᵀ·t_s (exactly identity when equal).
    pub fn extrinsics(&self, source: CameraId, target: CameraId) -> Extrinsics {
        if source == target {
            return Extrinsics::IDENTITY;
        }
        self.from_depth(target).compose(&self.from_depth(source).inverse())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::super::test_support::{real_calibration_json, with_json_edit};
    use super::*;

    #[test]
    fn shared_data_calibration_at_the_recording_mode() {
        let Some(json) = real_calibration_json() else { return };
        let cal = Calibration::from_factory_json(&json, DepthMode::NfovUnbinned, ColorResolution::R720p).unwrap();
        assert_eq!(cal.factory_json.as_deref().map(str::as_bytes), Some(&json[..]));
        assert_eq!((cal.depth.intrinsics.width, cal.depth.intrinsics.height), (640, 576));
        assert_eq!((cal.color.intrinsics.width, cal.color.intrinsics.height), (1280, 720));
        assert_eq!(cal.depth.extrinsics, Extrinsics::IDENTITY);
        // The MetricRadius-0 substitution reaches the mode calibration.
        assert_eq!(cal.color.intrinsics.metric_radius, 1.7);

        let color_from_depth = cal.extrinsics(CameraId::Depth, CameraId::Color);
        let t = color_from_depth.translation_mm;
        for (got, want) in t.iter().zip([-32.08, -2.205, 3.884]) {
            assert!((got - want).abs() < 5e-3, "{t:?}");
        }
        assert_eq!(color_from_depth, cal.color.extrinsics);
        let depth_from_color = cal.extrinsics(CameraId::Color, CameraId::Depth);
        let p = [100.0, -200.0, 1500.0];
        let back = depth_from_color.apply(color_from_depth.apply(p));
        assert!(back.iter().zip(p).all(|(a, b)| (a - b).abs() < 1e-3));

        // Gyro → accel equals accel ∘ gyro⁻¹ built by hand from the rows of data.md §1.3.
        let gyro_to_accel = cal.extrinsics(CameraId::Gyro, CameraId::Accel);
        let v = [0.3, -0.7, 0.2];
        let want = cal.accel_from_depth.apply(cal.gyro_from_depth.inverse().apply(v));
        let got = gyro_to_accel.apply(v);
        assert!(got.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-4), "{got:?} vs {want:?}");
        // Gyro translation is 0 and accel's is (−50.98, 3.47, 1.33) mm in the accel frame.
        assert!((cal.accel_from_depth.translation_mm[0] + 50.983).abs() < 1e-2);
        assert_eq!(cal.extrinsics(CameraId::Accel, CameraId::Accel), Extrinsics::IDENTITY);

        assert!(cal.camera(CameraId::Gyro).is_none());
        assert_eq!(cal.camera(CameraId::Color).unwrap().intrinsics, cal.color.intrinsics);

        // Serde round trip keeps everything, the factory text included.
        let text = serde_json::to_string(&cal).unwrap();
        assert_eq!(serde_json::from_str::<Calibration>(&text).unwrap(), cal);
    }

    #[test]
    fn shared_data_off_modes_and_missing_sensors() {
        let Some(json) = real_calibration_json() else { return };
        let cal = Calibration::from_factory_json(&json, DepthMode::Off, ColorResolution::R1080p).unwrap();
        assert_eq!(cal.depth.intrinsics.width, 0);
        assert_eq!(cal.depth.intrinsics.project([0.0, 0.0, 1.0]), None);
        assert_eq!(cal.color.intrinsics.width, 1920);
        assert!(Calibration::from_factory_json(&json, DepthMode::Off, ColorResolution::Off).is_err());
        assert!(Calibration::from_factory_json(&json, DepthMode::Custom, ColorResolution::R720p).is_err());

        let no_gyro = with_json_edit(&json, |v| {
            v["CalibrationInformation"]["InertialSensors"].as_array_mut().unwrap().remove(0);
        });
        let err = Calibration::from_factory_json(&no_gyro, DepthMode::NfovUnbinned, ColorResolution::R720p);
        assert!(matches!(err, Err(CalibrationError::Field { ref problem, .. }) if problem.contains("Gyro")), "{err:?}");

        let no_color = with_json_edit(&json, |v| {
            v["CalibrationInformation"]["Cameras"].as_array_mut().unwrap().remove(1);
        });
        let err = Calibration::from_factory_json(&no_color, DepthMode::NfovUnbinned, ColorResolution::R720p);
        assert!(matches!(err, Err(CalibrationError::Field { ref problem, .. }) if problem.contains("PV0")));

        let theta = with_json_edit(&json, |v| {
            v["CalibrationInformation"]["Cameras"][0]["Intrinsics"]["ModelType"] =
                "CALIBRATION_LensDistortionModelTheta".into();
        });
        let err = Calibration::from_factory_json(&theta, DepthMode::NfovUnbinned, ColorResolution::R720p);
        assert!(matches!(err, Err(CalibrationError::Unsupported(_))));

        let mut with_nul = json.clone();
        with_nul.push(0);
        let cal = Calibration::from_factory_json(&with_nul, DepthMode::NfovUnbinned, ColorResolution::R720p).unwrap();
        assert_eq!(cal.factory_json.as_deref().map(str::as_bytes), Some(&json[..]));
    }

    #[test]
    fn pinhole_calibration_extrinsics() {
        let depth = Intrinsics::pinhole(640, 480, 570.0, 570.0, 319.5, 239.5);
        let color = Intrinsics::pinhole(1280, 720, 900.0, 900.0, 639.5, 359.5);
        let color_from_depth = Extrinsics { translation_mm: [-25.0, 0.0, 0.0], ..Extrinsics::IDENTITY };
        let cal = Calibration::pinhole(depth, color, color_from_depth);
        assert_eq!(cal.depth_mode, DepthMode::Custom);
        assert_eq!(cal.extrinsics(CameraId::Depth, CameraId::Color), color_from_depth);
        assert_eq!(cal.extrinsics(CameraId::Color, CameraId::Depth).translation_mm, [25.0, 0.0, 0.0]);
        assert_eq!(cal.extrinsics(CameraId::Gyro, CameraId::Depth), Extrinsics::IDENTITY);
        let text = serde_json::to_string(&cal).unwrap();
        assert!(text.contains("\"CUSTOM\""));
        assert_eq!(serde_json::from_str::<Calibration>(&text).unwrap(), cal);
    }
}
