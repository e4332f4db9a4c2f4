//! What the Matroska tracks, tags and attachments mean for an Azure Kinect recording: which track is
//! COLOR/DEPTH/IR/IMU, the pixel formats from the VfW BITMAPINFOHEADER, the start offset and depth delay,
//! the depth mode and colour resolution, and the calibration attachment.

use std::collections::BTreeMap;
use std::ops::Range;

use vfa_backend::calibration::{ColorResolution, DepthMode};
use vfa_backend::{BackendError, DeviceInfo, ErrorKind, PixelFormat, StreamInfo, StreamKind};

use super::segment::{AttachedFile, SegmentLayout, SimpleTag, TagTarget, TrackEntry};

/// The codec id k4arecorder writes for every video track (the pixel format is in CodecPrivate).
const VFW_CODEC_ID: &str = "V_MS/VFW/FOURCC";
const IMU_CODEC_ID: &str = "S_K4A/IMU";
/// Size of the BITMAPINFOHEADER in CodecPrivate.
const BITMAPINFOHEADER_BYTES: usize = 40;
/// Larger than any Azure Kinect image (4096 × 3072); bounds size arithmetic on corrupted headers.
const MAX_IMAGE_SIDE: u64 = 16_384;

/// A video track the reader plays.
#[derive(Debug, Clone, PartialEq)]
pub struct VideoTrack {
    pub number: u64,
    pub name: String,
    pub format: PixelFormat,
    pub width: u32,
    pub height: u32,
    /// DefaultDuration: 1e9 / fps.
    pub frame_period_ns: Option<u64>,
    /// Offset of the TrackEntry, for error messages.
    pub offset: usize,
}

/// An Azure Kinect recording's meaning, read once at open.
#[derive(Debug, Clone, PartialEq)]
pub struct K4aLayout {
    pub color: Option<VideoTrack>,
    pub depth: Option<VideoTrack>,
    pub ir: Option<VideoTrack>,
    pub imu_track: Option<u64>,
    pub timecode_scale_ns: u64,
    /// K4A_START_OFFSET_NS: device time of block time 0.
    pub start_offset_ns: u64,
    /// K4A_DEPTH_DELAY_NS: depth capture time minus colour capture time.
    pub depth_delay_ns: i64,
    pub depth_mode: DepthMode,
    pub color_resolution: ColorResolution,
    /// Every K4A_* tag by name (first occurrence wins).
    pub k4a_tags: BTreeMap<String, String>,
    /// The calibration JSON attachment's bytes and the offset of its AttachedFile element.
    pub calibration_json: Range<usize>,
    pub calibration_offset: usize,
}

/// The stream a block belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Color,
    Depth,
    Ir,
    Imu,
}

impl K4aLayout {
    pub fn role_of(&self, track: u64) -> Option<Role> {
        let is = |t: &Option<VideoTrack>| t.as_ref().is_some_and(|t| t.number == track);
        if is(&self.color) {
            Some(Role::Color)
        } else if is(&self.depth) {
            Some(Role::Depth)
        } else if is(&self.ir) {
            Some(Role::Ir)
        } else if self.imu_track == Some(track) {
            Some(Role::Imu)
        } else {
            None
        }
    }

    pub fn video(&self, role: Role) -> Option<&VideoTrack> {
        match role {
            Role::Color => self.color.as_ref(),
            Role::Depth => self.depth.as_ref(),
            Role::Ir => self.ir.as_ref(),
            Role::Imu => None,
        }
    }

    /// The nominal frame period shared by the video tracks (the shortest, should they disagree).
    pub fn frame_period_ns(&self) -> Option<u64> {
        [&self.color, &self.depth, &self.ir]
            .into_iter()
            .flatten()
            .filter_map(|t| t.frame_period_ns)
            .filter(|p| *p > 0)
            .min()
    }
}

fn bad_at(offset: usize, message: impl std::fmt::Display) -> BackendError {
    BackendError::bad_data(format!("at byte {offset}: {message}"))
}

/// Interprets the segment layout as an Azure Kinect recording.
pub fn interpret(buf: &[u8], layout: &SegmentLayout) -> Result<K4aLayout, BackendError> {
    let mut k4a_tags: BTreeMap<String, String> = BTreeMap::new();
    let mut tag_offsets: BTreeMap<String, usize> = BTreeMap::new();
    for tag in layout.tags.iter().filter(|t| t.name.starts_with("K4A_")) {
        k4a_tags
            .entry(tag.name.clone())
            .or_insert_with(|| tag.value.clone());
        tag_offsets.entry(tag.name.clone()).or_insert(tag.offset);
    }
    let find = |tag: &str, names: &[&str]| find_track(layout, tag, names);
    let color_entry = find("K4A_COLOR_TRACK", &["COLOR"])?;
    let depth_entry = find("K4A_DEPTH_TRACK", &["DEPTH"])?;
    let ir_entry = find("K4A_IR_TRACK", &["IR", "DEPTH_IR"])?;
    let imu_entry = find("K4A_IMU_TRACK", &["IMU"])?;
    if k4a_tags.is_empty()
        && color_entry.is_none()
        && depth_entry.is_none()
        && ir_entry.is_none()
        && imu_entry.is_none()
    {
        return Err(BackendError::new(
            ErrorKind::NotMine,
            "a Matroska file without K4A_* tags or COLOR/DEPTH/IR/IMU tracks: not an Azure Kinect recording",
        ));
    }
    let color = color_entry
        .map(|t| video_track(buf, t, Role::Color))
        .transpose()?;
    let depth = depth_entry
        .map(|t| video_track(buf, t, Role::Depth))
        .transpose()?;
    let ir = ir_entry
        .map(|t| video_track(buf, t, Role::Ir))
        .transpose()?;
    if let Some(imu) = imu_entry {
        if imu.codec_id != IMU_CODEC_ID {
            return Err(BackendError::unsupported(format!(
                "at byte {}: IMU track {} has codec id {:?}, expected {IMU_CODEC_ID}",
                imu.offset, imu.number, imu.codec_id
            )));
        }
    }

    let tag_offset = |name: &str| tag_offsets.get(name).copied().unwrap_or(0);
    let start_offset_ns = match k4a_tags.get("K4A_START_OFFSET_NS") {
        Some(v) => v.trim().parse::<u64>().map_err(|_| {
            bad_at(
                tag_offset("K4A_START_OFFSET_NS"),
                format!("K4A_START_OFFSET_NS {v:?}, expected a non-negative integer of ns"),
            )
        })?,
        None => 0,
    };
    let depth_delay_ns = match k4a_tags.get("K4A_DEPTH_DELAY_NS") {
        Some(v) => v.trim().parse::<i64>().map_err(|_| {
            bad_at(
                tag_offset("K4A_DEPTH_DELAY_NS"),
                format!("K4A_DEPTH_DELAY_NS {v:?}, expected an integer of ns"),
            )
        })?,
        None => 0,
    };
    let depth_mode = match k4a_tags.get("K4A_DEPTH_MODE") {
        Some(v) => DepthMode::from_k4a_tag(v.trim()).ok_or_else(|| {
            BackendError::unsupported(format!(
                "at byte {}: K4A_DEPTH_MODE {v:?}, expected NFOV_2X2BINNED, NFOV_UNBINNED, WFOV_2X2BINNED, WFOV_UNBINNED \
                 or PASSIVE_IR",
                tag_offset("K4A_DEPTH_MODE")
            ))
        })?,
        None if depth.is_none() && ir.is_none() => DepthMode::Off,
        None => return Err(bad_at(0, "recording has DEPTH/IR tracks but no K4A_DEPTH_MODE tag")),
    };
    let color_resolution = match k4a_tags.get("K4A_COLOR_MODE") {
        Some(v) => color_resolution_from_tag(v.trim()).ok_or_else(|| {
            BackendError::unsupported(format!(
                "at byte {}: K4A_COLOR_MODE {v:?}, expected <FORMAT>_<720|1080|1440|1536|2160|3072>P",
                tag_offset("K4A_COLOR_MODE")
            ))
        })?,
        None if color.is_none() => ColorResolution::Off,
        None => return Err(bad_at(0, "recording has a COLOR track but no K4A_COLOR_MODE tag")),
    };
    check_mode_sizes(&color, &depth, &ir, depth_mode, color_resolution)?;
    let calibration = find_calibration(layout)?;
    Ok(K4aLayout {
        color,
        depth,
        ir,
        imu_track: imu_entry.map(|t| t.number),
        timecode_scale_ns: layout.info.timecode_scale_ns,
        start_offset_ns,
        depth_delay_ns,
        depth_mode,
        color_resolution,
        k4a_tags,
        calibration_json: calibration.data.clone(),
        calibration_offset: calibration.offset,
    })
}

/// The images must have the size the modes imply, or the calibration would not describe them.
fn check_mode_sizes(
    color: &Option<VideoTrack>,
    depth: &Option<VideoTrack>,
    ir: &Option<VideoTrack>,
    depth_mode: DepthMode,
    color_resolution: ColorResolution,
) -> Result<(), BackendError> {
    let expect =
        |track: &Option<VideoTrack>, size: Option<(u32, u32)>, mode: &str| match (track, size) {
            (Some(t), Some((w, h))) if (t.width, t.height) != (w, h) => Err(bad_at(
                t.offset,
                format!(
                    "{} track is {}x{}, but {mode} images are {w}x{h}",
                    t.name, t.width, t.height
                ),
            )),
            _ => Ok(()),
        };
    let depth_size = depth_mode.width().zip(depth_mode.height());
    let depth_label = format!("K4A_DEPTH_MODE {}", depth_mode.name());
    expect(depth, depth_size, &depth_label)?;
    expect(ir, depth_size, &depth_label)?;
    let color_size = color_resolution.width().zip(color_resolution.height());
    expect(
        color,
        color_size,
        &format!("K4A_COLOR_MODE {}", color_resolution.name()),
    )
}

/// The track a K4A_*_TRACK tag names by TrackUID, else (older recordings) the track with one of `names`.
fn find_track<'a>(
    layout: &'a SegmentLayout,
    tag: &str,
    names: &[&str],
) -> Result<Option<&'a TrackEntry>, BackendError> {
    if let Some(t) = layout.tags.iter().find(|t| t.name == tag) {
        let uid: u64 = t.value.trim().parse().map_err(|_| {
            bad_at(
                t.offset,
                format!("tag {tag} value {:?}, expected a decimal TrackUID", t.value),
            )
        })?;
        return layout
            .tracks
            .iter()
            .find(|tr| tr.uid == uid)
            .map(Some)
            .ok_or_else(|| {
                bad_at(
                    t.offset,
                    format!("tag {tag} names TrackUID {uid}, but no track has that UID"),
                )
            });
    }
    Ok(layout
        .tracks
        .iter()
        .find(|tr| names.contains(&tr.name.as_str())))
}

fn video_track(buf: &[u8], t: &TrackEntry, role: Role) -> Result<VideoTrack, BackendError> {
    let is_color = role == Role::Color;
    let label = format!(
        "track {} ({})",
        t.number,
        if t.name.is_empty() {
            "unnamed"
        } else {
            t.name.as_str()
        }
    );
    if t.codec_id != VFW_CODEC_ID {
        return Err(BackendError::unsupported(format!(
            "at byte {}: {label} has codec id {:?}, expected {VFW_CODEC_ID}",
            t.offset, t.codec_id
        )));
    }
    let private = t.codec_private.clone().ok_or_else(|| {
        bad_at(t.offset, format!("{label} has no CodecPrivate, expected a {BITMAPINFOHEADER_BYTES}-byte BITMAPINFOHEADER"))
    })?;
    let bih = buf
        .get(private.clone())
        .filter(|b| b.len() >= BITMAPINFOHEADER_BYTES)
        .ok_or_else(|| {
            bad_at(
                private.start,
                format!("{label} CodecPrivate of {} bytes, expected a {BITMAPINFOHEADER_BYTES}-byte BITMAPINFOHEADER", private.len()),
            )
        })?;
    let le_u32 = |o: usize| u32::from_le_bytes([bih[o], bih[o + 1], bih[o + 2], bih[o + 3]]);
    let fourcc_bytes = [bih[16], bih[17], bih[18], bih[19]];
    let fourcc = String::from_utf8_lossy(&fourcc_bytes).into_owned();
    let format = if is_color {
        match &fourcc_bytes {
            b"MJPG" => PixelFormat::Mjpeg,
            b"NV12" => PixelFormat::Nv12,
            b"YUY2" => PixelFormat::Yuy2,
            b"BGRA" => PixelFormat::Bgra,
            _ => {
                return Err(BackendError::unsupported(format!(
                    "at byte {}: {label} has FOURCC {fourcc:?} (0x{:08X}), expected MJPG, NV12, YUY2 or BGRA",
                    private.start + 16,
                    le_u32(16)
                )))
            }
        }
    } else if &fourcc_bytes == b"b16g" {
        if role == Role::Depth {
            PixelFormat::Depth16
        } else {
            PixelFormat::Ir16
        }
    } else {
        return Err(BackendError::unsupported(format!(
            "at byte {}: {label} has FOURCC {fourcc:?} (0x{:08X}), expected b16g (16-bit big-endian)",
            private.start + 16,
            le_u32(16)
        )));
    };
    // BITMAPINFOHEADER height is signed (negative = top-down); the Video element sizes win when present.
    let bih_width = u64::from(le_u32(4));
    let bih_height = u64::from((le_u32(8) as i32).unsigned_abs());
    let width = t.pixel_width.unwrap_or(bih_width);
    let height = t.pixel_height.unwrap_or(bih_height);
    let side_ok = |s: u64| (1..=MAX_IMAGE_SIDE).contains(&s);
    if !side_ok(width) || !side_ok(height) {
        return Err(bad_at(
            t.offset,
            format!(
                "{label} is {width}x{height} pixels, expected 1..={MAX_IMAGE_SIDE} on each side"
            ),
        ));
    }
    if !is_color {
        let size_image = u64::from(le_u32(20));
        if size_image != 0 && size_image != width * height * 2 {
            return Err(bad_at(
                private.start + 20,
                format!("{label} BITMAPINFOHEADER sizeImage {size_image}, expected {width}·{height}·2 = {}", width * height * 2),
            ));
        }
    }
    Ok(VideoTrack {
        number: t.number,
        name: t.name.clone(),
        format,
        // Both are ≤ MAX_IMAGE_SIDE, so they fit a u32.
        width: width as u32,
        height: height as u32,
        frame_period_ns: t.default_duration_ns.filter(|d| *d > 0),
        offset: t.offset,
    })
}

/// The calibration attachment: the one K4A_CALIBRATION_FILE targets by AttachmentUID, else the one whose
/// FileName is the tag's value, else (as libk4a does) the one named `calibration.json`.
fn find_calibration(layout: &SegmentLayout) -> Result<&AttachedFile, BackendError> {
    let tag: Option<&SimpleTag> = layout
        .tags
        .iter()
        .find(|t| t.name == "K4A_CALIBRATION_FILE");
    let by_uid = tag.and_then(|t| match t.target {
        TagTarget::Attachment(uid) => layout.attachments.iter().find(|a| a.uid == uid),
        _ => None,
    });
    let by_name = || tag.and_then(|t| layout.attachments.iter().find(|a| a.name == t.value));
    let by_default = || {
        layout
            .attachments
            .iter()
            .find(|a| a.name == "calibration.json")
    };
    by_uid.or_else(by_name).or_else(by_default).ok_or_else(|| {
        BackendError::bad_data(
            "at byte 0: no calibration.json attachment (K4A_CALIBRATION_FILE) in the recording",
        )
    })
}

/// `MJPG_720P` → 720P, `OFF` → Off (the format part is checked against the track's FOURCC instead).
fn color_resolution_from_tag(tag: &str) -> Option<ColorResolution> {
    if tag == "OFF" {
        return Some(ColorResolution::Off);
    }
    ColorResolution::from_k4a_tag(tag).map(|(_, resolution)| resolution)
}

/// The DeviceInfo the replay backend reports for a k4arecorder file.
pub fn device_info(file_name: &str, k4a: &K4aLayout, layout: &SegmentLayout) -> DeviceInfo {
    let tag = |name: &str| k4a.k4a_tags.get(name).cloned();
    let mut firmware = BTreeMap::new();
    if let Some(v) = tag("K4A_COLOR_FIRMWARE_VERSION") {
        firmware.insert("color".to_string(), v);
    }
    if let Some(v) = tag("K4A_DEPTH_FIRMWARE_VERSION") {
        firmware.insert("depth".to_string(), v);
    }
    let mut streams = Vec::new();
    for (kind, track) in [
        (StreamKind::Color, &k4a.color),
        (StreamKind::Depth, &k4a.depth),
        (StreamKind::Ir, &k4a.ir),
    ] {
        if let Some(t) = track {
            let fps = t.frame_period_ns.map_or(0.0, |p| 1e9 / p as f64);
            streams.push(StreamInfo {
                kind,
                format: Some(t.format),
                width: t.width,
                height: t.height,
                fps,
            });
        }
    }
    if k4a.imu_track.is_some() {
        // The recording does not state the IMU rate (the sensor runs at about 1.6 kHz).
        streams.push(StreamInfo {
            kind: StreamKind::Imu,
            format: None,
            width: 0,
            height: 0,
            fps: 0.0,
        });
    }
    let mut properties: BTreeMap<String, String> = k4a
        .k4a_tags
        .iter()
        .map(|(k, v)| (k.trim_start_matches("K4A_").to_ascii_lowercase(), v.clone()))
        .collect();
    properties.insert("container".to_string(), "k4arecorder-mkv".to_string());
    if let Some(ticks) = layout.info.duration_ticks {
        let duration_ns = ticks * layout.info.timecode_scale_ns as f64;
        if duration_ns.is_finite() && duration_ns >= 0.0 {
            properties.insert(
                "duration_ns".to_string(),
                format!("{}", duration_ns.round() as u64),
            );
        }
    }
    if let Some(app) = &layout.info.writing_app {
        properties.insert("writing_app".to_string(), app.clone());
    }
    if let Some(app) = &layout.info.muxing_app {
        properties.insert("muxing_app".to_string(), app.clone());
    }
    if let Some(fps) = k4a.frame_period_ns() {
        properties.insert("fps".to_string(), format_fps(1e9 / fps as f64));
    }
    DeviceInfo {
        backend: "replay".to_string(),
        name: file_name.to_string(),
        serial: tag("K4A_DEVICE_SERIAL_NUMBER").unwrap_or_default(),
        firmware,
        streams,
        properties,
    }
}

/// 5 → "5", 29.97 → "29.97".
fn format_fps(fps: f64) -> String {
    let rounded = (fps * 1000.0).round() / 1000.0;
    if rounded.fract() == 0.0 {
        format!("{}", rounded as u64)
    } else {
        format!("{rounded}")
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort
mod tests {
    use super::*;

    #[test]
    fn colour_mode_tags_parse() {
        assert_eq!(
            color_resolution_from_tag("MJPG_720P"),
            Some(ColorResolution::R720p)
        );
        assert_eq!(color_resolution_from_tag("OFF"), Some(ColorResolution::Off));
        assert_eq!(color_resolution_from_tag("MJPG_999P"), None);
        assert_eq!(format_fps(1e9 / 200_000_000.0), "5");
        assert_eq!(format_fps(1e9 / 33_366_700.0), "29.97");
    }
}
