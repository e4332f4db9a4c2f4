//! The vfad recording schema: topics, schema and encoding names, channel and record metadata keys, and
//! the IMU message layout. docs/recording-format.md describes the same thing for people; keep them equal.

use std::collections::BTreeMap;

use vfa_backend::{DeviceInfo, ImuSample, PixelFormat, StreamInfo, StreamKind};

/// `vfad.recording` → `format_version`. Bumped when a reader of the old version would misread a file.
pub const FORMAT_VERSION: &str = "1";
/// The MCAP header profile vfad writes.
pub const PROFILE: &str = "vfad";
/// `vfad.recording` → `writer`.
pub const WRITER: &str = concat!("vfad ", env!("CARGO_PKG_VERSION"));

pub const METADATA_RECORDING: &str = "vfad.recording";
pub const METADATA_DEVICE: &str = "vfad.device";
pub const ATTACHMENT_CALIBRATION: &str = "calibration.json";
pub const ATTACHMENT_FACTORY_CALIBRATION: &str = "factory_calibration.json";
pub const ATTACHMENT_MEDIA_TYPE: &str = "application/json";

pub const IMAGE_SCHEMA_NAME: &str = "vfad.Image.v1";
pub const IMU_SCHEMA_NAME: &str = "vfad.Imu.v1";
/// Schema encoding and message encoding of every vfad channel: bytes with a layout vfad defines.
pub const ENCODING: &str = "vfad-raw";
/// Schema data (UTF-8 text): what a message of the image channels holds.
pub const IMAGE_SCHEMA_TEXT: &str = "image bytes exactly as the backend produced them; pixel_format, width and height in channel metadata; log_time = device ns, publish_time = host ns, sequence = capture index";
/// Schema data (UTF-8 text): the IMU message layout.
pub const IMU_SCHEMA_TEXT: &str = "44 bytes little-endian: u64 accel_timestamp_ns, f32[3] accel_m_per_s2, u64 gyro_timestamp_ns, f32[3] gyro_rad_per_s, f32 temperature_c; sequence = capture index";

/// Channel metadata keys.
pub const KEY_PIXEL_FORMAT: &str = "pixel_format";
pub const KEY_WIDTH: &str = "width";
pub const KEY_HEIGHT: &str = "height";
pub const KEY_FPS: &str = "fps";

/// Bytes of one IMU message: the 40-byte k4a record plus f32 temperature.
pub const IMU_MESSAGE_BYTES: usize = ImuSample::K4A_RECORD_BYTES + 4;

pub const STREAM_KINDS: [StreamKind; 4] = [StreamKind::Color, StreamKind::Depth, StreamKind::Ir, StreamKind::Imu];

pub fn topic(kind: StreamKind) -> &'static str {
    match kind {
        StreamKind::Color => "/color",
        StreamKind::Depth => "/depth",
        StreamKind::Ir => "/ir",
        StreamKind::Imu => "/imu",
    }
}

pub fn kind_from_topic(topic_name: &str) -> Option<StreamKind> {
    STREAM_KINDS.into_iter().find(|k| topic(*k) == topic_name)
}

pub fn schema_name(kind: StreamKind) -> &'static str {
    match kind {
        StreamKind::Imu => IMU_SCHEMA_NAME,
        _ => IMAGE_SCHEMA_NAME,
    }
}

pub fn schema_text(kind: StreamKind) -> &'static str {
    match kind {
        StreamKind::Imu => IMU_SCHEMA_TEXT,
        _ => IMAGE_SCHEMA_TEXT,
    }
}

/// Whether `format` may appear on the channel of `kind` (depth is always Depth16, IR always Ir16).
pub fn format_fits(kind: StreamKind, format: PixelFormat) -> bool {
    match kind {
        StreamKind::Depth => format == PixelFormat::Depth16,
        StreamKind::Ir => format == PixelFormat::Ir16,
        StreamKind::Color => matches!(
            format,
            PixelFormat::Mjpeg | PixelFormat::Nv12 | PixelFormat::Yuy2 | PixelFormat::Bgra | PixelFormat::Rgb8
        ),
        StreamKind::Imu => false,
    }
}

/// What one channel carries, as its metadata states it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChannelSpec {
    pub kind: StreamKind,
    /// `None` for IMU.
    pub format: Option<PixelFormat>,
    pub width: u32,
    pub height: u32,
    pub fps: f64,
}

impl ChannelSpec {
    pub fn to_metadata(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        if let Some(format) = self.format {
            m.insert(KEY_PIXEL_FORMAT.to_string(), format.name().to_string());
            m.insert(KEY_WIDTH.to_string(), self.width.to_string());
            m.insert(KEY_HEIGHT.to_string(), self.height.to_string());
        }
        // `Display` for f64 prints the shortest text that parses back to the same value.
        m.insert(KEY_FPS.to_string(), self.fps.to_string());
        m
    }

    /// Reads a channel record. `Ok(None)` for a topic vfad does not know (skipped, so later versions
    /// may add channels); `Err` names what is wrong.
    pub fn from_channel(
        topic_name: &str,
        schema: Option<(&str, &str)>,
        message_encoding: &str,
        metadata: &BTreeMap<String, String>,
    ) -> Result<Option<ChannelSpec>, String> {
        let Some(kind) = kind_from_topic(topic_name) else {
            return Ok(None);
        };
        let expected_schema = schema_name(kind);
        match schema {
            Some((name, encoding)) if name == expected_schema && encoding == ENCODING => {}
            Some((name, encoding)) => {
                return Err(format!(
                    "channel {topic_name}: schema `{name}` (encoding `{encoding}`), expected `{expected_schema}` (encoding `{ENCODING}`)"
                ))
            }
            None => return Err(format!("channel {topic_name}: no schema, expected `{expected_schema}`")),
        }
        if message_encoding != ENCODING {
            return Err(format!(
                "channel {topic_name}: message encoding `{message_encoding}`, expected `{ENCODING}`"
            ));
        }
        let field = |key: &str| {
            metadata
                .get(key)
                .ok_or_else(|| format!("channel {topic_name}: metadata `{key}` missing"))
        };
        let fps_text = field(KEY_FPS)?;
        let fps: f64 = fps_text
            .parse()
            .ok()
            .filter(|f: &f64| f.is_finite() && *f >= 0.0)
            .ok_or_else(|| format!("channel {topic_name}: metadata fps `{fps_text}` is not a number ≥ 0"))?;
        if kind == StreamKind::Imu {
            return Ok(Some(ChannelSpec { kind, format: None, width: 0, height: 0, fps }));
        }
        let format_name = field(KEY_PIXEL_FORMAT)?;
        let format = PixelFormat::from_name(format_name)
            .filter(|f| format_fits(kind, *f))
            .ok_or_else(|| {
                format!("channel {topic_name}: metadata pixel_format `{format_name}` is not a {} format", kind.name())
            })?;
        let dimension = |key: &str| -> Result<u32, String> {
            let text = field(key)?;
            text.parse::<u32>()
                .ok()
                .filter(|v| *v > 0)
                .ok_or_else(|| format!("channel {topic_name}: metadata {key} `{text}` is not an integer ≥ 1"))
        };
        Ok(Some(ChannelSpec { kind, format: Some(format), width: dimension(KEY_WIDTH)?, height: dimension(KEY_HEIGHT)?, fps }))
    }
}

/// The 44-byte IMU message: k4a's 40-byte record, then f32 LE temperature (bits kept, NaN included).
pub fn encode_imu(sample: &ImuSample) -> [u8; IMU_MESSAGE_BYTES] {
    let mut out = [0u8; IMU_MESSAGE_BYTES];
    out[..ImuSample::K4A_RECORD_BYTES].copy_from_slice(&sample.to_k4a_bytes());
    out[ImuSample::K4A_RECORD_BYTES..].copy_from_slice(&sample.temperature_c.to_le_bytes());
    out
}

pub fn decode_imu(bytes: &[u8]) -> Option<ImuSample> {
    if bytes.len() != IMU_MESSAGE_BYTES {
        return None;
    }
    let (record, temperature) = bytes.split_at(ImuSample::K4A_RECORD_BYTES);
    let mut sample = ImuSample::from_k4a_bytes(record)?;
    sample.temperature_c = f32::from_le_bytes(temperature.try_into().ok()?);
    Some(sample)
}

/// `vfad.device`: backend, name, serial, `firmware.<component>`, `property.<key>`, and `streams` as the
/// JSON array of [`StreamInfo`].
pub fn device_metadata(info: &DeviceInfo) -> Result<BTreeMap<String, String>, serde_json::Error> {
    let mut m = BTreeMap::new();
    m.insert("backend".to_string(), info.backend.clone());
    m.insert("name".to_string(), info.name.clone());
    m.insert("serial".to_string(), info.serial.clone());
    for (component, version) in &info.firmware {
        m.insert(format!("firmware.{component}"), version.clone());
    }
    for (key, value) in &info.properties {
        m.insert(format!("property.{key}"), value.clone());
    }
    m.insert("streams".to_string(), serde_json::to_string(&info.streams)?);
    Ok(m)
}

pub fn device_from_metadata(m: &BTreeMap<String, String>) -> Result<DeviceInfo, String> {
    let field = |key: &str| m.get(key).cloned().ok_or_else(|| format!("{METADATA_DEVICE}: key `{key}` missing"));
    let streams_json = field("streams")?;
    let streams: Vec<StreamInfo> = serde_json::from_str(&streams_json)
        .map_err(|e| format!("{METADATA_DEVICE}: `streams` is not a JSON array of streams: {e}"))?;
    let prefixed = |prefix: &str| -> BTreeMap<String, String> {
        m.iter()
            .filter_map(|(k, v)| k.strip_prefix(prefix).map(|rest| (rest.to_string(), v.clone())))
            .collect()
    };
    Ok(DeviceInfo {
        backend: field("backend")?,
        name: field("name")?,
        serial: field("serial")?,
        firmware: prefixed("firmware."),
        streams,
        properties: prefixed("property."),
    })
}

/// `vfad.recording`: format_version, writer, created_unix_ns.
pub fn recording_metadata(created_unix_ns: u128) -> BTreeMap<String, String> {
    BTreeMap::from([
        ("format_version".to_string(), FORMAT_VERSION.to_string()),
        ("writer".to_string(), WRITER.to_string()),
        ("created_unix_ns".to_string(), created_unix_ns.to_string()),
    ])
}
