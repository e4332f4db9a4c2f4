//! Depth modes and colour resolutions: their k4a names, output sizes, and how libk4a turns the unitized
//! factory intrinsics into pixel intrinsics for each (azure-kinect.md §6.3, `mode_specific_calibration.c`).

use super::types::{CalibrationError, ColorResolution, DepthMode, Intrinsics};

/// How a mode's image relates to the calibrated sensor: the sensor image is scaled to `binned` pixels, then
/// the output is the `output`-sized window at `crop` (which may be negative: the legacy 16:9 re-base pads).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModeGeometry {
    pub binned_width: u32,
    pub binned_height: u32,
    pub crop_x: i32,
    pub crop_y: i32,
    pub output_width: u32,
    pub output_height: u32,
}

impl ModeGeometry {
    const fn new(binned: (u32, u32), crop: (i32, i32), output: (u32, u32)) -> Self {
        ModeGeometry {
            binned_width: binned.0,
            binned_height: binned.1,
            crop_x: crop.0,
            crop_y: crop.1,
            output_width: output.0,
            output_height: output.1,
        }
    }

    /// Legacy colour calibrations were made at 16:9; libk4a first re-expresses them on the 4:3 sensor
    /// (staying unitized) before applying the colour resolution's geometry.
    pub const LEGACY_COLOR_16_9: ModeGeometry = ModeGeometry::new((4096, 2304), (0, -384), (4096, 3072));

    /// Mode intrinsics from unitized, 0-cornered ones (`unitized` as in [`super::FactoryCamera::intrinsics`]).
    /// In pixel form: cx' = cx·Bw − ox − 0.5, fx' = fx·Bw, and likewise in y (OpenCV convention, (0, 0) is
    /// the centre of the top-left pixel); in unitized form the same values are divided by the output size.
    /// Distortion parameters and the metric radius are unchanged. Arithmetic is f32, as in libk4a.
    pub fn apply(&self, unitized: &Intrinsics, pixelized: bool) -> Intrinsics {
        let (bw, bh) = (self.binned_width as f32, self.binned_height as f32);
        let cx = unitized.cx * bw - self.crop_x as f32;
        let cy = unitized.cy * bh - self.crop_y as f32;
        let fx = unitized.fx * bw;
        let fy = unitized.fy * bh;
        let (cx, cy, fx, fy) = if pixelized {
            (cx - 0.5, cy - 0.5, fx, fy)
        } else {
            let (ow, oh) = (self.output_width as f32, self.output_height as f32);
            (cx / ow, cy / oh, fx / ow, fy / oh)
        };
        Intrinsics { cx, cy, fx, fy, width: self.output_width, height: self.output_height, ..*unitized }
    }
}

impl DepthMode {
    /// libk4a's tag spelling, as in the `K4A_DEPTH_MODE` recording tag (`"NFOV_UNBINNED"`).
    pub fn name(self) -> &'static str {
        match self {
            DepthMode::Off => "OFF",
            DepthMode::Nfov2x2Binned => "NFOV_2X2BINNED",
            DepthMode::NfovUnbinned => "NFOV_UNBINNED",
            DepthMode::Wfov2x2Binned => "WFOV_2X2BINNED",
            DepthMode::WfovUnbinned => "WFOV_UNBINNED",
            DepthMode::PassiveIr => "PASSIVE_IR",
            DepthMode::Custom => "CUSTOM",
        }
    }

    /// Parse a `K4A_DEPTH_MODE` tag; also accepts the lower-case-x spelling older recorders wrote.
    pub fn from_k4a_tag(tag: &str) -> Option<DepthMode> {
        match tag {
            "OFF" => Some(DepthMode::Off),
            "NFOV_2X2BINNED" | "NFOV_2x2BINNED" => Some(DepthMode::Nfov2x2Binned),
            "NFOV_UNBINNED" => Some(DepthMode::NfovUnbinned),
            "WFOV_2X2BINNED" | "WFOV_2x2BINNED" => Some(DepthMode::Wfov2x2Binned),
            "WFOV_UNBINNED" => Some(DepthMode::WfovUnbinned),
            "PASSIVE_IR" => Some(DepthMode::PassiveIr),
            _ => None,
        }
    }

    /// Sensor → output geometry; `None` for `Off` and `Custom`. The factory depth calibration is 1024×1024.
    pub fn geometry(self) -> Option<ModeGeometry> {
        match self {
            DepthMode::Nfov2x2Binned => Some(ModeGeometry::new((512, 512), (96, 90), (320, 288))),
            DepthMode::NfovUnbinned => Some(ModeGeometry::new((1024, 1024), (192, 180), (640, 576))),
            DepthMode::Wfov2x2Binned => Some(ModeGeometry::new((512, 512), (0, 0), (512, 512))),
            DepthMode::WfovUnbinned | DepthMode::PassiveIr => {
                Some(ModeGeometry::new((1024, 1024), (0, 0), (1024, 1024)))
            }
            DepthMode::Off | DepthMode::Custom => None,
        }
    }

    /// Output image width in pixels; `None` for `Off` and `Custom` (whose size is in the intrinsics).
    pub fn width(self) -> Option<u32> {
        self.geometry().map(|g| g.output_width)
    }

    /// Output image height in pixels; `None` for `Off` and `Custom`.
    pub fn height(self) -> Option<u32> {
        self.geometry().map(|g| g.output_height)
    }

    /// Pixel intrinsics at this mode from the unitized factory depth intrinsics (sensor must be 1024×1024).
    pub fn intrinsics(self, unitized: &Intrinsics) -> Result<Intrinsics, CalibrationError> {
        let geometry = self
            .geometry()
            .ok_or_else(|| CalibrationError::Unsupported(format!("depth mode {} has no intrinsics", self.name())))?;
        if (unitized.width, unitized.height) != (1024, 1024) {
            return Err(CalibrationError::Unsupported(format!(
                "depth calibration is for a {}×{} sensor; libk4a's depth modes need 1024×1024",
                unitized.width, unitized.height
            )));
        }
        Ok(geometry.apply(unitized, true))
    }
}

impl ColorResolution {
    /// libk4a's tag spelling without the format (`"720P"`).
    pub fn name(self) -> &'static str {
        match self {
            ColorResolution::Off => "OFF",
            ColorResolution::R720p => "720P",
            ColorResolution::R1080p => "1080P",
            ColorResolution::R1440p => "1440P",
            ColorResolution::R1536p => "1536P",
            ColorResolution::R2160p => "2160P",
            ColorResolution::R3072p => "3072P",
            ColorResolution::Custom => "CUSTOM",
        }
    }

    /// The resolution whose image is this many rows high (720, 1080, 1440, 1536, 2160, 3072).
    pub fn from_height(height: u32) -> Option<ColorResolution> {
        match height {
            720 => Some(ColorResolution::R720p),
            1080 => Some(ColorResolution::R1080p),
            1440 => Some(ColorResolution::R1440p),
            1536 => Some(ColorResolution::R1536p),
            2160 => Some(ColorResolution::R2160p),
            3072 => Some(ColorResolution::R3072p),
            _ => None,
        }
    }

    /// Parse a `K4A_COLOR_MODE` tag `<FORMAT>_<height>P` (`"MJPG_720P"` → `("MJPG", R720p)`). The format is
    /// returned as written, not checked against the formats libk4a allows at that resolution.
    pub fn from_k4a_tag(tag: &str) -> Option<(&str, ColorResolution)> {
        let (format, resolution) = tag.rsplit_once('_')?;
        let digits = resolution.strip_suffix('P')?;
        if format.is_empty() || digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        let height = digits.parse().ok()?;
        Some((format, ColorResolution::from_height(height)?))
    }

    /// Sensor (4:3, 4096×3072) → output geometry; `None` for `Off` and `Custom`.
    pub fn geometry(self) -> Option<ModeGeometry> {
        match self {
            ColorResolution::R720p => Some(ModeGeometry::new((1280, 960), (0, 120), (1280, 720))),
            ColorResolution::R1080p => Some(ModeGeometry::new((1920, 1440), (0, 180), (1920, 1080))),
            ColorResolution::R1440p => Some(ModeGeometry::new((2560, 1920), (0, 240), (2560, 1440))),
            ColorResolution::R1536p => Some(ModeGeometry::new((2048, 1536), (0, 0), (2048, 1536))),
            ColorResolution::R2160p => Some(ModeGeometry::new((3840, 2880), (0, 360), (3840, 2160))),
            ColorResolution::R3072p => Some(ModeGeometry::new((4096, 3072), (0, 0), (4096, 3072))),
            ColorResolution::Off | ColorResolution::Custom => None,
        }
    }

    /// Output image width in pixels; `None` for `Off` and `Custom`.
    pub fn width(self) -> Option<u32> {
        self.geometry().map(|g| g.output_width)
    }

    /// Output image height in pixels; `None` for `Off` and `Custom`.
    pub fn height(self) -> Option<u32> {
        self.geometry().map(|g| g.output_height)
    }

    /// Pixel intrinsics at this resolution from the unitized factory colour intrinsics. A 4:3 calibration is
    /// used as is; a legacy 16:9 one is first re-based onto the 4:3 sensor; other aspect ratios are refused.
    pub fn intrinsics(self, unitized: &Intrinsics) -> Result<Intrinsics, CalibrationError> {
        let geometry = self.geometry().ok_or_else(|| {
            CalibrationError::Unsupported(format!("colour resolution {} has no intrinsics", self.name()))
        })?;
        // libk4a decides the aspect ratio with integer arithmetic; u64 keeps the products from overflowing.
        let (w, h) = (u64::from(unitized.width), u64::from(unitized.height));
        let four_by_three = if w * 9 / 16 == h {
            ModeGeometry::LEGACY_COLOR_16_9.apply(unitized, false)
        } else if w * 3 / 4 == h {
            *unitized
        } else {
            return Err(CalibrationError::Unsupported(format!(
                "colour calibration aspect ratio {w}:{h}; expected 16:9 or 4:3"
            )));
        };
        Ok(geometry.apply(&four_by_three, true))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::super::json::{parse_factory_json, LOCATION_COLOR, LOCATION_DEPTH};
    use super::super::test_support::real_calibration_json;
    use super::super::types::DistortionModel;
    use super::*;

    const ALL_DEPTH: [DepthMode; 7] = [
        DepthMode::Off,
        DepthMode::Nfov2x2Binned,
        DepthMode::NfovUnbinned,
        DepthMode::Wfov2x2Binned,
        DepthMode::WfovUnbinned,
        DepthMode::PassiveIr,
        DepthMode::Custom,
    ];
    const ALL_COLOR: [ColorResolution; 8] = [
        ColorResolution::Off,
        ColorResolution::R720p,
        ColorResolution::R1080p,
        ColorResolution::R1440p,
        ColorResolution::R1536p,
        ColorResolution::R2160p,
        ColorResolution::R3072p,
        ColorResolution::Custom,
    ];

    #[test]
    fn depth_mode_tags_round_trip_and_match_serde() {
        for mode in ALL_DEPTH {
            if mode != DepthMode::Custom {
                assert_eq!(DepthMode::from_k4a_tag(mode.name()), Some(mode));
            }
            assert_eq!(serde_json::to_string(&mode).unwrap(), format!("\"{}\"", mode.name()));
        }
        assert_eq!(DepthMode::from_k4a_tag("NFOV_2x2BINNED"), Some(DepthMode::Nfov2x2Binned));
        assert_eq!(DepthMode::from_k4a_tag("WFOV_2x2BINNED"), Some(DepthMode::Wfov2x2Binned));
        assert_eq!(DepthMode::from_k4a_tag("nfov_unbinned"), None);
        assert_eq!(DepthMode::from_k4a_tag(""), None);
    }

    #[test]
    fn color_resolution_tags_heights_and_serde() {
        for res in ALL_COLOR {
            assert_eq!(serde_json::to_string(&res).unwrap(), format!("\"{}\"", res.name()));
            if let Some(h) = res.height() {
                assert_eq!(ColorResolution::from_height(h), Some(res));
                assert_eq!(format!("{h}P"), res.name());
            }
        }
        assert_eq!(ColorResolution::from_k4a_tag("MJPG_720P"), Some(("MJPG", ColorResolution::R720p)));
        assert_eq!(ColorResolution::from_k4a_tag("BGRA32_3072P"), Some(("BGRA32", ColorResolution::R3072p)));
        assert_eq!(ColorResolution::from_k4a_tag("NV12_1080P"), Some(("NV12", ColorResolution::R1080p)));
        for bad in ["MJPG_721P", "MJPG_720", "_720P", "MJPG_P", "720P", "MJPG_+720P", ""] {
            assert_eq!(ColorResolution::from_k4a_tag(bad), None, "{bad}");
        }
        assert_eq!(ColorResolution::from_height(0), None);
    }

    #[test]
    fn sizes_match_the_k4a_tables() {
        let depth: Vec<_> = ALL_DEPTH.iter().map(|m| m.width().zip(m.height())).collect();
        assert_eq!(
            depth,
            [None, Some((320, 288)), Some((640, 576)), Some((512, 512)), Some((1024, 1024)), Some((1024, 1024)), None]
        );
        let color: Vec<_> = ALL_COLOR.iter().map(|r| r.width().zip(r.height())).collect();
        assert_eq!(
            color,
            [
                None,
                Some((1280, 720)),
                Some((1920, 1080)),
                Some((2560, 1440)),
                Some((2048, 1536)),
                Some((3840, 2160)),
                Some((4096, 3072)),
                None
            ]
        );
        // Every crop keeps the output window inside the binned image; colour crops are centred (the NFOV
        // depth window is not: it sits 90/180 rows from the top of the sensor).
        for g in ALL_DEPTH.iter().filter_map(|m| m.geometry()).chain(ALL_COLOR.iter().filter_map(|r| r.geometry())) {
            assert!(g.crop_x >= 0 && g.crop_x as u32 + g.output_width <= g.binned_width);
            assert!(g.crop_y >= 0 && g.crop_y as u32 + g.output_height <= g.binned_height);
        }
        for g in ALL_COLOR.iter().filter_map(|r| r.geometry()) {
            assert_eq!(g.binned_height as i32 - 2 * g.crop_y, g.output_height as i32);
        }
    }

    fn unitized(width: u32, height: u32) -> Intrinsics {
        Intrinsics {
            model: DistortionModel::BrownConrady,
            width,
            height,
            cx: 0.5,
            cy: 0.5,
            fx: 0.5,
            fy: 0.75,
            k1: 0.1,
            k2: 0.0,
            k3: 0.0,
            k4: 0.0,
            k5: 0.0,
            k6: 0.0,
            codx: 0.0,
            cody: 0.0,
            p1: 0.0,
            p2: 0.0,
            metric_radius: 1.7,
        }
    }

    #[test]
    fn legacy_16_9_colour_is_rebased_onto_4_3() {
        // A 16:9 calibration with the principal point at the centre of the 2304-row image: after the re-base
        // it is at the centre of the 3072-row sensor, and fy shrinks by 2304/3072.
        let legacy = unitized(4096, 2304);
        let k = ColorResolution::R3072p.intrinsics(&legacy).unwrap();
        assert!((k.cy - (0.5 * 2304.0 + 384.0 - 0.5)).abs() < 1e-3, "{}", k.cy);
        assert!((k.fy - 0.75 * 2304.0).abs() < 1e-3, "{}", k.fy);
        assert!((k.cx - (0.5 * 4096.0 - 0.5)).abs() < 1e-3);
        assert_eq!(k.k1, 0.1);
        // Same at 720P: rebased cy_unit = (0.5·2304 + 384)/3072 = 0.5, then ·960 − 120 − 0.5.
        let k = ColorResolution::R720p.intrinsics(&legacy).unwrap();
        assert!((k.cy - 359.5).abs() < 1e-3 && (k.fy - 0.75 * 2304.0 / 3072.0 * 960.0).abs() < 1e-3);
        // 3840×2160 (the libk4a unit-test device) is also 16:9.
        assert!(ColorResolution::R720p.intrinsics(&unitized(3840, 2160)).is_ok());
        assert!(matches!(
            ColorResolution::R720p.intrinsics(&unitized(4000, 1000)),
            Err(CalibrationError::Unsupported(_))
        ));
        assert!(DepthMode::NfovUnbinned.intrinsics(&unitized(512, 512)).is_err());
        assert!(DepthMode::Off.intrinsics(&unitized(1024, 1024)).is_err());
    }

    #[test]
    fn shared_data_derived_intrinsics_table() {
        let Some(json) = real_calibration_json() else { return };
        let cal = parse_factory_json(&json).unwrap();
        let depth = cal.camera(LOCATION_DEPTH).unwrap().intrinsics;
        let color = cal.camera(LOCATION_COLOR).unwrap().intrinsics;
        // data.md §1.3: (cx, cy, fx, fy).
        let rows: [(Intrinsics, (u32, u32), [f32; 4]); 6] = [
            (DepthMode::NfovUnbinned.intrinsics(&depth).unwrap(), (640, 576), [332.7811, 348.8297, 504.6076, 504.7325]),
            (
                DepthMode::Nfov2x2Binned.intrinsics(&depth).unwrap(),
                (320, 288),
                [166.1405, 174.1649, 252.3038, 252.3663],
            ),
            (
                DepthMode::WfovUnbinned.intrinsics(&depth).unwrap(),
                (1024, 1024),
                [524.7811, 528.8297, 504.6076, 504.7325],
            ),
            (ColorResolution::R720p.intrinsics(&color).unwrap(), (1280, 720), [639.3043, 365.8529, 611.7953, 611.927]),
            (
                ColorResolution::R1080p.intrinsics(&color).unwrap(),
                (1920, 1080),
                [959.2065, 549.0294, 917.693, 917.8905],
            ),
            (
                ColorResolution::R3072p.intrinsics(&color).unwrap(),
                (4096, 3072),
                [2046.8739, 1555.8293, 1957.7451, 1958.1663],
            ),
        ];
        for (k, size, [cx, cy, fx, fy]) in rows {
            assert_eq!((k.width, k.height), size);
            for (got, want) in [(k.cx, cx), (k.cy, cy), (k.fx, fx), (k.fy, fy)] {
                assert!((got - want).abs() < 1e-3, "{size:?}: {got} vs {want}");
            }
            // Distortion is untouched by the mode.
            assert!(k.k1 == depth.k1 || k.k1 == color.k1);
        }
    }
}
