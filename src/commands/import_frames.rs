//! `vfad import-frames`: an RGBD image sequence from any camera (phone depth exports, RealSense dumps)
//! into an MCAP take. JPEG colour is stored as it came (MJPEG); PNG colour as RGB8; depth as u16 mm.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, ensure, Context};
use vfa_backend::calibration::{Extrinsics, Intrinsics};
use vfa_backend::{Calibration, Capture, DeviceInfo, Image, PixelFormat, StreamInfo, StreamKind, Timestamp};
use vfa_replay::mcap::McapWriter;

use crate::cli::ImportFramesArgs;

/// Exactly `N` comma-separated numbers; `expected` says what they mean in the error message.
fn parse_numbers<const N: usize>(text: &str, what: &str, expected: &str) -> anyhow::Result<[f32; N]> {
    let values: Vec<f32> = text
        .split(',')
        .map(|v| v.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("{what} `{text}`: expected {expected}"))?;
    let count = values.len();
    values.try_into().map_err(|_| anyhow::anyhow!("{what} `{text}`: expected {expected}, got {count}"))
}

/// `fx,fy,cx,cy` in pixels.
pub fn parse_pinhole(text: &str, what: &str) -> anyhow::Result<[f32; 4]> {
    let [fx, fy, cx, cy] = parse_numbers(text, what, "four numbers fx,fy,cx,cy")?;
    ensure!(fx > 0.0 && fy > 0.0 && fx.is_finite() && fy.is_finite(), "{what} `{text}`: focal lengths must be positive");
    Ok([fx, fy, cx, cy])
}

fn parse_translation(text: &str) -> anyhow::Result<[f32; 3]> {
    parse_numbers(text, "--depth-to-color-mm", "three numbers x,y,z in millimetres")
}

fn sorted_glob(pattern: &str, what: &str) -> anyhow::Result<Vec<PathBuf>> {
    let mut paths: Vec<PathBuf> = glob::glob(pattern)
        .with_context(|| format!("{what} pattern `{pattern}` is not a valid glob"))?
        .collect::<Result<_, _>>()
        .with_context(|| format!("{what} pattern `{pattern}`"))?;
    paths.sort();
    ensure!(!paths.is_empty(), "{what} pattern `{pattern}` matches no files");
    Ok(paths)
}

/// One colour file as the image the camera would have delivered.
fn read_color(path: &Path, timestamp: Timestamp) -> anyhow::Result<Image> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let format = image::guess_format(&bytes).with_context(|| format!("{}: not a PNG or JPEG image", path.display()))?;
    match format {
        image::ImageFormat::Jpeg => {
            let (w, h) = image::ImageReader::with_format(std::io::Cursor::new(&bytes), format)
                .into_dimensions()
                .with_context(|| format!("{}: unreadable JPEG header", path.display()))?;
            Ok(Image::new(PixelFormat::Mjpeg, w, h, bytes, timestamp)?)
        }
        image::ImageFormat::Png => {
            let decoded = image::load_from_memory_with_format(&bytes, format)
                .with_context(|| format!("{}: cannot decode PNG", path.display()))?
                .into_rgb8();
            let (w, h) = decoded.dimensions();
            Ok(Image::new(PixelFormat::Rgb8, w, h, decoded.into_raw(), timestamp)?)
        }
        other => bail!("{}: {other:?} colour images are not supported; use PNG or JPEG", path.display()),
    }
}

/// One depth PNG (16- or 8-bit greyscale) in millimetres.
fn read_depth(path: &Path, mm_per_unit: f64, timestamp: Timestamp) -> anyhow::Result<(Image, u64)> {
    let decoded = image::open(path).with_context(|| format!("cannot read depth image {}", path.display()))?;
    let (w, h) = (decoded.width(), decoded.height());
    let units: Vec<u16> = match decoded {
        image::DynamicImage::ImageLuma16(img) => img.into_raw(),
        image::DynamicImage::ImageLuma8(img) => img.into_raw().into_iter().map(u16::from).collect(),
        other => bail!(
            "{}: depth must be a 16-bit or 8-bit greyscale PNG, found {:?}",
            path.display(),
            other.color()
        ),
    };
    let mut clipped = 0u64;
    let depth_mm: Vec<u16> = units
        .iter()
        .map(|&u| {
            let mm = (f64::from(u) * mm_per_unit).round();
            if mm > f64::from(u16::MAX) {
                clipped += 1;
                0
            } else {
                mm as u16
            }
        })
        .collect();
    Ok((Image::from_u16(PixelFormat::Depth16, w, h, &depth_mm, timestamp)?, clipped))
}

pub fn import_frames(args: &ImportFramesArgs) -> anyhow::Result<()> {
    ensure!(args.fps > 0.0 && args.fps.is_finite(), "--fps {}: must be a positive number", args.fps);
    ensure!(args.depth_scale > 0.0 && args.depth_scale.is_finite(), "--depth-scale {}: must be positive", args.depth_scale);
    let color_paths = sorted_glob(&args.color, "--color")?;
    let depth_paths = sorted_glob(&args.depth, "--depth")?;
    ensure!(
        color_paths.len() == depth_paths.len(),
        "--color matches {} files but --depth matches {}: each colour image needs one depth image",
        color_paths.len(),
        depth_paths.len()
    );
    let color_pinhole = parse_pinhole(&args.intrinsics, "--intrinsics")?;
    let depth_pinhole = args.depth_intrinsics.as_deref().map(|t| parse_pinhole(t, "--depth-intrinsics")).transpose()?;
    ensure!(
        depth_pinhole.is_some() || args.depth_to_color_mm.is_none(),
        "--depth-to-color-mm needs --depth-intrinsics (aligned depth shares the colour camera)"
    );
    let translation_mm = args.depth_to_color_mm.as_deref().map(parse_translation).transpose()?.unwrap_or([0.0; 3]);

    let frame_ns = 1e9 / args.fps;
    let timestamp = |i: usize| Timestamp { device_ns: (i as f64 * frame_ns).round() as u64, host_ns: 0 };
    let first_color = read_color(&color_paths[0], timestamp(0))?;
    let (first_depth, first_clipped) = read_depth(&depth_paths[0], args.depth_scale, timestamp(0))?;
    let (cw, ch) = (first_color.width, first_color.height);
    let (dw, dh) = (first_depth.width, first_depth.height);
    if depth_pinhole.is_none() {
        ensure!(
            (dw, dh) == (cw, ch),
            "depth {dw}x{dh} ({}) differs from colour {cw}x{ch} ({}): give --depth-intrinsics for depth with its own camera",
            depth_paths[0].display(),
            color_paths[0].display()
        );
    }
    let [fx, fy, cx, cy] = color_pinhole;
    let color_intrinsics = Intrinsics::pinhole(cw, ch, fx, fy, cx, cy);
    let depth_intrinsics = match depth_pinhole {
        Some([fx, fy, cx, cy]) => Intrinsics::pinhole(dw, dh, fx, fy, cx, cy),
        None => color_intrinsics,
    };
    let extrinsics = Extrinsics { translation_mm, ..Extrinsics::IDENTITY };
    let calibration = Calibration::pinhole(depth_intrinsics, color_intrinsics, extrinsics);
    let info = DeviceInfo {
        backend: "import".into(),
        name: args.color.clone(),
        serial: String::new(),
        firmware: BTreeMap::new(),
        streams: vec![
            StreamInfo { kind: StreamKind::Color, format: Some(first_color.format), width: cw, height: ch, fps: args.fps },
            StreamInfo { kind: StreamKind::Depth, format: Some(PixelFormat::Depth16), width: dw, height: dh, fps: args.fps },
        ],
        properties: BTreeMap::from([
            ("depth_scale_mm_per_unit".to_string(), args.depth_scale.to_string()),
            ("source_color".to_string(), args.color.clone()),
            ("source_depth".to_string(), args.depth.clone()),
        ]),
    };
    let mut writer = McapWriter::create(&args.out, &info, &calibration).with_context(|| format!("cannot create {}", args.out.display()))?;
    let color_format = first_color.format;
    // The first pair was read above to size the calibration; write it instead of reading it again.
    writer.write_capture(&Capture { color: Some(first_color), depth: Some(first_depth), ir: None, imu: Vec::new() })?;
    let mut clipped_total = first_clipped;
    for (i, (color_path, depth_path)) in color_paths.iter().zip(&depth_paths).enumerate().skip(1) {
        let color = read_color(color_path, timestamp(i))?;
        let (depth, clipped) = read_depth(depth_path, args.depth_scale, timestamp(i))?;
        ensure!(
            (color.width, color.height, color.format) == (cw, ch, color_format),
            "{}: {}x{} {} differs from the first colour image ({cw}x{ch} {})",
            color_path.display(),
            color.width,
            color.height,
            color.format.name(),
            color_format.name()
        );
        ensure!((depth.width, depth.height) == (dw, dh), "{}: {}x{} differs from the first depth image ({dw}x{dh})", depth_path.display(), depth.width, depth.height);
        clipped_total += clipped;
        writer.write_capture(&Capture { color: Some(color), depth: Some(depth), ir: None, imu: Vec::new() })?;
    }
    let summary = writer.finish()?;
    if clipped_total > 0 {
        log::warn!("{clipped_total} depth pixels exceeded 65535 mm after scaling and were stored as 0 (no measurement)");
    }
    println!(
        "imported {} RGBD frames ({} colour {cw}x{ch}, depth {dw}x{dh}) at {} fps into {} ({} bytes)",
        summary.captures,
        color_format.name(),
        args.fps,
        args.out.display(),
        summary.bytes
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn number_lists_name_the_flag_and_the_count() {
        assert_eq!(parse_pinhole("60, 61,32,24", "--intrinsics").expect("valid"), [60.0, 61.0, 32.0, 24.0]);
        let err = parse_pinhole("60,61,32", "--intrinsics").unwrap_err().to_string();
        assert!(err.contains("--intrinsics `60,61,32`") && err.contains("got 3"), "{err}");
        assert!(parse_pinhole("0,1,2,3", "--intrinsics").is_err());
        assert_eq!(parse_translation("-32,0,4.5").expect("valid"), [-32.0, 0.0, 4.5]);
        let err = parse_translation("1,x,2").unwrap_err().to_string();
        assert!(err.contains("--depth-to-color-mm `1,x,2`"), "{err}");
        assert!(parse_translation("1,2").unwrap_err().to_string().contains("got 2"));
    }
}
