//! `vfad export-frames`: PNGs of each capture's colour, colourised depth and depth registered onto colour.

use std::ops::Range;
use std::path::Path;

use anyhow::{bail, Context};
use vfa_backend::calibration::DepthToColor;

use super::export_aligned::AlignedExport;
use crate::cli::ExportFramesArgs;
use crate::color::{ColorDecoder, RgbImage};
use crate::viz::{colorize_depth, write_gray16_png, write_rgb_png, DepthRange};

/// Parses `a..b` (end exclusive), `a..`, `..b` or a single index `a`.
pub fn parse_frame_range(text: &str) -> anyhow::Result<Range<u64>> {
    let bad = || format!("frame range `{text}`: expected `a..b`, `a..`, `..b` or `a` with whole numbers");
    if let Some((a, b)) = text.split_once("..") {
        let start = if a.is_empty() { 0 } else { a.parse().with_context(bad)? };
        let end = if b.is_empty() { u64::MAX } else { b.parse().with_context(bad)? };
        if end < start {
            bail!("frame range `{text}`: end {end} is before start {start}");
        }
        Ok(start..end)
    } else {
        let index: u64 = text.parse().with_context(bad)?;
        Ok(index..index.saturating_add(1))
    }
}

pub fn export_frames(args: &ExportFramesArgs) -> anyhow::Result<()> {
    let range = args.frames.as_deref().map(parse_frame_range).transpose()?.unwrap_or(0..u64::MAX);
    let mut reader = vfa_replay::open_recording(&args.file).with_context(|| format!("cannot open {}", args.file.display()))?;
    super::create_dir(&args.out)?;
    let calibration = reader.calibration().clone();
    // A recording whose colour camera cannot be projected into (no colour stream) still exports colour
    // and depth; only the registered pictures are skipped.
    let registration = match DepthToColor::new(&calibration) {
        Ok(registration) => Some(registration),
        Err(e) => {
            log::warn!("{}: no depth → colour registration: {e}", args.file.display());
            None
        }
    };
    let mut aligned = if args.aligned { Some(AlignedExport::new(args, &calibration)?) } else { None };
    let decoder = ColorDecoder::new();
    let mut rgb = RgbImage::default();
    let mut written = 0usize;
    let mut index = 0u64;
    while let Some(capture) = reader.next_capture().with_context(|| format!("{}: capture {index}", args.file.display()))? {
        if index >= range.end {
            break;
        }
        if index < range.start {
            index += 1;
            continue;
        }
        let stem = args.out.join(format!("{index:06}"));
        let mut have_color = false;
        if let Some(color) = &capture.color {
            match decoder.decode_into(color, &mut rgb) {
                Ok(()) => {
                    write_rgb_png(&with_suffix(&stem, "color.png"), rgb.width, rgb.height, &rgb.data)?;
                    have_color = true;
                    written += 1;
                }
                Err(e) => log::warn!("capture {index}: colour not decoded: {e}"),
            }
        }
        let depth_values = match &capture.depth {
            Some(depth) => Some(depth.as_u16().with_context(|| format!("capture {index}: depth image is not 16-bit"))?),
            None => None,
        };
        if let (Some(export), true) = (aligned.as_mut(), have_color) {
            let timestamp = capture.color.as_ref().map_or(0, |c| c.timestamp.device_ns);
            written += export.write(&stem, index, timestamp, &rgb, depth_values.as_deref())?;
        }
        if let (Some(depth), Some(values)) = (&capture.depth, depth_values) {
            let range_mm = DepthRange::from_percentiles(&values);
            let colored = colorize_depth(&values, range_mm);
            write_rgb_png(&with_suffix(&stem, "depth.png"), depth.width, depth.height, &colored)?;
            write_gray16_png(&with_suffix(&stem, "depth_mm.png"), depth.width, depth.height, &values)?;
            written += 2;
            if let Some(registration) = &registration {
                let registered = registration
                    .register(&values)
                    .with_context(|| format!("capture {index}: depth → colour registration"))?;
                let (w, h) = registration.color_size();
                let colored = colorize_depth(&registered, range_mm);
                write_rgb_png(&with_suffix(&stem, "depth_on_color.png"), w, h, &colored)?;
                written += 1;
                if have_color && rgb.width == w && rgb.height == h {
                    let blend = overlay(&rgb.data, &colored, &registered);
                    write_rgb_png(&with_suffix(&stem, "overlay.png"), w, h, &blend)?;
                    written += 1;
                }
            }
        }
        index += 1;
    }
    if let Some(export) = &aligned {
        println!("{}", export.summary());
    }
    println!("wrote {written} PNGs to {}", args.out.display());
    Ok(())
}

pub(crate) fn with_suffix(stem: &Path, suffix: &str) -> std::path::PathBuf {
    let mut name = stem.as_os_str().to_owned();
    name.push("_");
    name.push(suffix);
    name.into()
}

/// Half colour, half colourised registered depth where depth exists, so misregistration shows as
/// doubled edges.
fn overlay(color: &[u8], depth_rgb: &[u8], registered_mm: &[u16]) -> Vec<u8> {
    let mut out = color.to_vec();
    for (i, &d) in registered_mm.iter().enumerate() {
        if d > 0 {
            for c in 0..3 {
                out[3 * i + c] = ((u16::from(color[3 * i + c]) + u16::from(depth_rgb[3 * i + c])) / 2) as u8;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_ranges() {
        assert_eq!(parse_frame_range("2..5").expect("valid"), 2..5);
        assert_eq!(parse_frame_range("3").expect("valid"), 3..4);
        assert_eq!(parse_frame_range("..4").expect("valid"), 0..4);
        assert_eq!(parse_frame_range("7..").expect("valid"), 7..u64::MAX);
        assert!(parse_frame_range("5..2").is_err());
        assert!(parse_frame_range("a..b").is_err());
    }
}
