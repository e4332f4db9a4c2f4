//! `vfad inspect`: what a recording or a calibration file holds, as text or JSON (docs/inspect-json.md).

use std::path::Path;

use anyhow::{bail, Context};
use serde::Serialize;
use vfa_backend::calibration::{CameraCalibration, ColorResolution, DepthMode, Extrinsics};
use vfa_backend::{Calibration, DeviceInfo, StreamInfo};

use crate::cli::InspectArgs;

/// The `--json` document. Field names are the documented schema; add, never rename.
#[derive(Debug, Serialize)]
pub struct InspectReport {
    pub file: String,
    /// `recording` or `calibration`.
    pub kind: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub device: Option<DeviceReport>,
    pub streams: Vec<StreamInfo>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub captures: Option<u64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    pub calibration: CalibrationReport,
}

#[derive(Debug, Serialize)]
pub struct DeviceReport {
    pub backend: String,
    pub name: String,
    pub serial: String,
    pub firmware: std::collections::BTreeMap<String, String>,
    pub properties: std::collections::BTreeMap<String, String>,
}

#[derive(Debug, Serialize)]
pub struct CalibrationReport {
    pub depth_mode: DepthMode,
    pub color_resolution: ColorResolution,
    pub cameras: CamerasReport,
    /// Depth frame → colour frame.
    pub depth_to_color: ExtrinsicsReport,
    pub depth_to_gyro: ExtrinsicsReport,
    pub depth_to_accel: ExtrinsicsReport,
}

#[derive(Debug, Serialize)]
pub struct CamerasReport {
    pub depth: CameraReport,
    pub color: CameraReport,
}

#[derive(Debug, Serialize)]
pub struct CameraReport {
    pub width: u32,
    pub height: u32,
    pub fx: f32,
    pub fy: f32,
    pub cx: f32,
    pub cy: f32,
    pub model: vfa_backend::calibration::DistortionModel,
    pub distortion: Distortion,
    pub metric_radius: f32,
}

#[derive(Debug, Serialize)]
pub struct Distortion {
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
}

#[derive(Debug, Serialize)]
pub struct ExtrinsicsReport {
    /// Row-major 3×3.
    pub rotation: [f32; 9],
    pub translation_mm: [f32; 3],
}

impl From<&Extrinsics> for ExtrinsicsReport {
    fn from(e: &Extrinsics) -> Self {
        ExtrinsicsReport { rotation: e.rotation, translation_mm: e.translation_mm }
    }
}

impl From<&CameraCalibration> for CameraReport {
    fn from(c: &CameraCalibration) -> Self {
        let i = &c.intrinsics;
        CameraReport {
            width: i.width,
            height: i.height,
            fx: i.fx,
            fy: i.fy,
            cx: i.cx,
            cy: i.cy,
            model: i.model,
            distortion: Distortion {
                k1: i.k1,
                k2: i.k2,
                k3: i.k3,
                k4: i.k4,
                k5: i.k5,
                k6: i.k6,
                codx: i.codx,
                cody: i.cody,
                p1: i.p1,
                p2: i.p2,
            },
            metric_radius: i.metric_radius,
        }
    }
}

impl From<&Calibration> for CalibrationReport {
    fn from(c: &Calibration) -> Self {
        CalibrationReport {
            depth_mode: c.depth_mode,
            color_resolution: c.color_resolution,
            cameras: CamerasReport { depth: (&c.depth).into(), color: (&c.color).into() },
            depth_to_color: (&c.color.extrinsics).into(),
            depth_to_gyro: (&c.gyro_from_depth).into(),
            depth_to_accel: (&c.accel_from_depth).into(),
        }
    }
}

pub fn parse_depth_mode(text: &str) -> anyhow::Result<DepthMode> {
    DepthMode::from_k4a_tag(&text.to_ascii_uppercase()).with_context(|| {
        format!("depth mode `{text}`: expected NFOV_2X2BINNED, NFOV_UNBINNED, WFOV_2X2BINNED, WFOV_UNBINNED or PASSIVE_IR")
    })
}

pub fn parse_color_resolution(text: &str) -> anyhow::Result<ColorResolution> {
    let upper = text.to_ascii_uppercase();
    upper
        .strip_suffix('P')
        .and_then(|h| h.parse::<u32>().ok())
        .and_then(ColorResolution::from_height)
        .with_context(|| format!("colour resolution `{text}`: expected 720P, 1080P, 1440P, 1536P, 2160P or 3072P"))
}

/// `--depth-mode` and `--color-resolution`, each defaulting to the given mode when not given.
fn requested_modes(
    args: &InspectArgs,
    default_depth_mode: DepthMode,
    default_color_resolution: ColorResolution,
) -> anyhow::Result<(DepthMode, ColorResolution)> {
    let depth_mode = args.depth_mode.as_deref().map(parse_depth_mode).transpose()?.unwrap_or(default_depth_mode);
    let color_resolution =
        args.color_resolution.as_deref().map(parse_color_resolution).transpose()?.unwrap_or(default_color_resolution);
    Ok((depth_mode, color_resolution))
}

/// The calibration at the requested modes: re-derived from the factory JSON when a mode is overridden.
fn calibration_at(base: &Calibration, args: &InspectArgs, file: &Path) -> anyhow::Result<Calibration> {
    if args.depth_mode.is_none() && args.color_resolution.is_none() {
        return Ok(base.clone());
    }
    let (depth_mode, color_resolution) = requested_modes(args, base.depth_mode, base.color_resolution)?;
    let Some(json) = &base.factory_json else {
        bail!("{}: has no factory calibration (not recorded from an Azure Kinect), so other modes cannot be derived", file.display());
    };
    Calibration::from_factory_json(json.as_bytes(), depth_mode, color_resolution)
        .with_context(|| format!("{}: factory calibration", file.display()))
}

pub fn inspect(args: &InspectArgs) -> anyhow::Result<()> {
    let report = if let Some(path) = &args.calibration {
        let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        let (depth_mode, color_resolution) = requested_modes(args, DepthMode::NfovUnbinned, ColorResolution::R720p)?;
        // `from_factory_json` parses the JSON itself; its errors name the field that is wrong.
        let calibration = Calibration::from_factory_json(&bytes, depth_mode, color_resolution)
            .with_context(|| format!("{}: not a usable Azure Kinect calibration", path.display()))?;
        InspectReport {
            file: path.display().to_string(),
            kind: "calibration",
            device: None,
            streams: Vec::new(),
            captures: None,
            duration_s: None,
            calibration: (&calibration).into(),
        }
    } else {
        let Some(path) = &args.file else { bail!("inspect needs a FILE or --calibration FILE.json") };
        inspect_recording(path, args)?
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_text(&report);
    }
    Ok(())
}

fn inspect_recording(path: &Path, args: &InspectArgs) -> anyhow::Result<InspectReport> {
    let mut reader = vfa_replay::open_recording(path).with_context(|| format!("cannot open {}", path.display()))?;
    let info: DeviceInfo = reader.info().clone();
    let calibration = calibration_at(reader.calibration(), args, path)?;
    // Count by reading: exact even for files without an index, and it proves every capture decodes.
    let (mut count, mut first, mut last) = (0u64, None, 0u64);
    while let Some(capture) = reader.next_capture().with_context(|| format!("{}: after {count} captures", path.display()))? {
        count += 1;
        if let Some(ts) = capture.device_timestamp_ns() {
            first.get_or_insert(ts);
            last = last.max(ts);
        }
    }
    Ok(InspectReport {
        file: path.display().to_string(),
        kind: "recording",
        streams: info.streams.clone(),
        device: Some(DeviceReport {
            backend: info.backend,
            name: info.name,
            serial: info.serial,
            firmware: info.firmware,
            properties: info.properties,
        }),
        captures: Some(count),
        duration_s: Some(first.map_or(0.0, |f| (last - f) as f64 / 1e9)),
        calibration: (&calibration).into(),
    })
}

fn print_text(r: &InspectReport) {
    println!("{} ({})", r.file, r.kind);
    if let Some(d) = &r.device {
        println!("  device: {} `{}` serial {}", d.backend, d.name, if d.serial.is_empty() { "-" } else { &d.serial });
        for (component, version) in &d.firmware {
            println!("  firmware {component}: {version}");
        }
        for (key, value) in &d.properties {
            println!("  {key}: {value}");
        }
    }
    for s in &r.streams {
        let format = s.format.map_or("-", |f| f.name());
        println!("  stream {}: {} {}x{} @ {} fps", s.kind.name(), format, s.width, s.height, s.fps);
    }
    if let (Some(n), Some(d)) = (r.captures, r.duration_s) {
        println!("  captures: {n}, duration {d:.3} s");
    }
    let c = &r.calibration;
    println!("  calibration at depth mode {:?}, colour resolution {:?}:", c.depth_mode, c.color_resolution);
    for (name, cam) in [("depth", &c.cameras.depth), ("color", &c.cameras.color)] {
        let d = &cam.distortion;
        println!(
            "    {name}: {}x{} fx {:.4} fy {:.4} cx {:.4} cy {:.4} {:?} k1..k6 [{:.6} {:.6} {:.6} {:.6} {:.6} {:.6}] codx {} cody {} p1 {:.6e} p2 {:.6e} metric radius {:.4}",
            cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy, cam.model, d.k1, d.k2, d.k3, d.k4, d.k5, d.k6, d.codx, d.cody, d.p1, d.p2, cam.metric_radius
        );
    }
    let e = &c.depth_to_color;
    println!(
        "    depth→color: R [{:.6} {:.6} {:.6}; {:.6} {:.6} {:.6}; {:.6} {:.6} {:.6}] t [{:.3} {:.3} {:.3}] mm",
        e.rotation[0], e.rotation[1], e.rotation[2], e.rotation[3], e.rotation[4], e.rotation[5], e.rotation[6], e.rotation[7], e.rotation[8],
        e.translation_mm[0], e.translation_mm[1], e.translation_mm[2]
    );
}
