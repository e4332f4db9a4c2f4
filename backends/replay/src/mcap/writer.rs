//! Writes captures to a vfad MCAP recording.
//!
//! The file is written as `<path>.partial` and renamed to `<path>` by [`McapWriter::finish`], so a file
//! under the final name is always complete; after a crash the `.partial` file still replays up to its
//! last complete chunk (see docs/recording-format.md). Chunks are closed only between captures, so a
//! chunk never holds part of a capture.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use ::mcap::records::{MessageHeader, Metadata};
use ::mcap::{Attachment, Compression, McapError, WriteOptions, Writer};
use vfa_backend::{BackendError, Calibration, Capture, DeviceInfo, ErrorKind, Image, StreamKind};

use super::schema::{self, ChannelSpec};

/// Uncompressed bytes after which the current chunk is closed (at the next capture boundary).
pub const CHUNK_TARGET_BYTES: u64 = 4 << 20;
/// zstd level 1: fast enough to keep up with a live camera, and still shrinks depth and IR well. Offline
/// recordings (fixtures, a replay re-encoded) can afford more: level 19 makes noisy NFOV depth ~22 % smaller.
pub const DEFAULT_ZSTD_LEVEL: u32 = 1;

/// What a finished recording holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordingSummary {
    pub path: PathBuf,
    pub captures: u64,
    /// Size of the finished file.
    pub bytes: u64,
    /// Messages written per stream (IMU: one per sample).
    pub messages: BTreeMap<StreamKind, u64>,
}

/// Writes a vfad MCAP recording to a file.
pub struct McapWriter {
    path: PathBuf,
    partial_path: PathBuf,
    /// `None` once finished.
    inner: Option<CaptureWriter<BufWriter<File>>>,
}

impl McapWriter {
    /// Creates `<path>.partial` and writes the device metadata and calibration attachments.
    pub fn create(path: &Path, info: &DeviceInfo, calibration: &Calibration) -> Result<McapWriter, BackendError> {
        McapWriter::create_with_level(path, info, calibration, DEFAULT_ZSTD_LEVEL)
    }

    /// [`McapWriter::create`] with another zstd level (1 fast … 19 small; 20–22 are refused as too slow to be
    /// worth it).
    pub fn create_with_level(
        path: &Path,
        info: &DeviceInfo,
        calibration: &Calibration,
        zstd_level: u32,
    ) -> Result<McapWriter, BackendError> {
        if !(1..=19).contains(&zstd_level) {
            return Err(BackendError::new(
                ErrorKind::InvalidArgument,
                format!("zstd level {zstd_level} is out of range (1 fast … 19 small)"),
            ));
        }
        let partial_path = partial_path(path);
        let file = File::create(&partial_path)
            .map_err(|e| BackendError::io(format!("{}: cannot create recording", partial_path.display()), e))?;
        let inner = CaptureWriter::new(BufWriter::new(file), info, calibration, zstd_level)
            .map_err(|e| e.context(partial_path.display()))?;
        Ok(McapWriter { path: path.to_path_buf(), partial_path, inner: Some(inner) })
    }

    /// Appends one capture. An empty capture (no image, no IMU sample) writes nothing.
    pub fn write_capture(&mut self, capture: &Capture) -> Result<(), BackendError> {
        let inner = self.inner.as_mut().ok_or_else(|| {
            BackendError::new(ErrorKind::InvalidArgument, format!("{}: recording already finished", self.path.display()))
        })?;
        inner.write_capture(capture).map_err(|e| e.context(self.partial_path.display()))
    }

    /// Writes the summary, syncs the file and renames it to its final name.
    pub fn finish(mut self) -> Result<RecordingSummary, BackendError> {
        let inner = self.inner.take().ok_or_else(|| {
            BackendError::new(ErrorKind::InvalidArgument, format!("{}: recording already finished", self.path.display()))
        })?;
        let partial = self.partial_path.display().to_string();
        let (buffered, captures, messages) = inner.finish().map_err(|e| e.context(&partial))?;
        let file = buffered
            .into_inner()
            .map_err(|e| BackendError::io(format!("{partial}: cannot flush recording"), e.into_error()))?;
        file.sync_all().map_err(|e| BackendError::io(format!("{partial}: cannot sync recording"), e))?;
        let bytes = file.metadata().map_err(|e| BackendError::io(format!("{partial}: cannot stat"), e))?.len();
        drop(file);
        std::fs::rename(&self.partial_path, &self.path).map_err(|e| {
            BackendError::io(format!("{partial}: cannot rename to {}", self.path.display()), e)
        })?;
        Ok(RecordingSummary { path: self.path.clone(), captures, bytes, messages })
    }
}

impl Drop for McapWriter {
    fn drop(&mut self) {
        if self.inner.is_some() {
            // The mcap writer closes the file on drop; it keeps its `.partial` name so nobody
            // mistakes an abandoned take for a finished one.
            log::warn!("recording {} was not finished; left as {}", self.path.display(), self.partial_path.display());
        }
    }
}

fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".partial");
    PathBuf::from(name)
}

fn mcap_error(what: &str, e: McapError) -> BackendError {
    match e {
        McapError::Io(io) => BackendError::io(format!("cannot write {what}"), io),
        other => BackendError::with_source(ErrorKind::Io, format!("cannot write {what}"), other),
    }
}

/// The recording logic over any seekable sink (a file, or memory in tests).
pub(crate) struct CaptureWriter<W: Write + Seek> {
    writer: Writer<W>,
    info: DeviceInfo,
    /// Channel id and what it carries, per stream, created with the stream's first message.
    channels: BTreeMap<StreamKind, (u16, ChannelSpec)>,
    schemas: BTreeMap<&'static str, u16>,
    captures: u64,
    messages: BTreeMap<StreamKind, u64>,
    bytes_in_chunk: u64,
    chunk_target_bytes: u64,
}

impl<W: Write + Seek> CaptureWriter<W> {
    pub(crate) fn new(sink: W, info: &DeviceInfo, calibration: &Calibration, zstd_level: u32) -> Result<Self, BackendError> {
        let options = WriteOptions::new()
            .profile(schema::PROFILE)
            .compression(Some(Compression::Zstd))
            .compression_level(zstd_level)
            // The daemon already runs a thread per stage; compression stays on the writer's thread.
            .compression_threads(0)
            // We close chunks ourselves, only between captures.
            .chunk_size(None);
        let mut writer = options.create(sink).map_err(|e| mcap_error("MCAP header", e))?;
        write_preamble(&mut writer, info, calibration)?;
        Ok(CaptureWriter {
            writer,
            info: info.clone(),
            channels: BTreeMap::new(),
            schemas: BTreeMap::new(),
            captures: 0,
            messages: BTreeMap::new(),
            bytes_in_chunk: 0,
            chunk_target_bytes: CHUNK_TARGET_BYTES,
        })
    }

    /// Closes chunks after this many uncompressed bytes instead of [`CHUNK_TARGET_BYTES`] (tests use
    /// small chunks to get many of them).
    #[cfg(test)]
    pub(crate) fn with_chunk_target(mut self, bytes: u64) -> Self {
        self.chunk_target_bytes = bytes;
        self
    }

    pub(crate) fn write_capture(&mut self, capture: &Capture) -> Result<(), BackendError> {
        if capture.is_empty() {
            return Ok(());
        }
        let index = self.captures;
        let sequence = u32::try_from(index).map_err(|_| {
            BackendError::new(ErrorKind::Unsupported, format!("capture {index}: more captures than MCAP sequence numbers"))
        })?;
        // Check every image before writing any, so a rejected capture leaves nothing behind.
        let images = [(StreamKind::Color, &capture.color), (StreamKind::Depth, &capture.depth), (StreamKind::Ir, &capture.ir)];
        for (kind, image) in images {
            if let Some(image) = image {
                self.check_image(kind, image).map_err(|e| e.context(format!("capture {index}")))?;
            }
        }
        for (kind, image) in images {
            if let Some(image) = image {
                let channel_id = self.channel(kind, Some(image))?;
                let header = MessageHeader {
                    channel_id,
                    sequence,
                    log_time: image.timestamp.device_ns,
                    publish_time: image.timestamp.host_ns,
                };
                self.write_message(kind, &header, &image.data)?;
            }
        }
        for sample in &capture.imu {
            let channel_id = self.channel(StreamKind::Imu, None)?;
            // IMU samples have no host time; publish_time 0 means unknown, as in `Timestamp`.
            let header = MessageHeader { channel_id, sequence, log_time: sample.accel_timestamp_ns, publish_time: 0 };
            self.write_message(StreamKind::Imu, &header, &schema::encode_imu(sample))?;
        }
        self.captures += 1;
        if self.bytes_in_chunk >= self.chunk_target_bytes {
            // Also pushes the chunk to the file: what a crash can lose is the chunk being built.
            self.writer.flush().map_err(|e| mcap_error("chunk", e))?;
            self.bytes_in_chunk = 0;
        }
        Ok(())
    }

    /// The sink, the number of captures and messages per stream, after writing the summary.
    pub(crate) fn finish(mut self) -> Result<(W, u64, BTreeMap<StreamKind, u64>), BackendError> {
        self.writer.finish().map_err(|e| mcap_error("summary", e))?;
        Ok((self.writer.into_inner(), self.captures, self.messages))
    }

    fn write_message(&mut self, kind: StreamKind, header: &MessageHeader, data: &[u8]) -> Result<(), BackendError> {
        self.writer
            .write_to_known_channel(header, data)
            .map_err(|e| mcap_error(&format!("{} message", schema::topic(kind)), e))?;
        *self.messages.entry(kind).or_default() += 1;
        self.bytes_in_chunk += data.len() as u64;
        Ok(())
    }

    /// An image must have a format its stream allows, a size, the byte count its format implies, and
    /// the format and size of the stream's earlier images (the channel states them once).
    fn check_image(&self, kind: StreamKind, image: &Image) -> Result<(), BackendError> {
        let invalid = |m: String| BackendError::new(ErrorKind::InvalidArgument, format!("{} image: {m}", kind.name()));
        if !schema::format_fits(kind, image.format) {
            return Err(invalid(format!("pixel format {} does not belong on {}", image.format.name(), schema::topic(kind))));
        }
        if image.width == 0 || image.height == 0 {
            return Err(invalid(format!("zero size {}x{}", image.width, image.height)));
        }
        if let Some(expected) = image.format.expected_len(image.width, image.height) {
            if image.data.len() != expected {
                return Err(invalid(format!(
                    "{} {}x{} must be {expected} bytes, got {}",
                    image.format.name(),
                    image.width,
                    image.height,
                    image.data.len()
                )));
            }
        }
        if let Some((_, spec)) = self.channels.get(&kind) {
            if spec.format != Some(image.format) || spec.width != image.width || spec.height != image.height {
                return Err(invalid(format!(
                    "{} {}x{} differs from the stream's earlier images ({} {}x{})",
                    image.format.name(),
                    image.width,
                    image.height,
                    spec.format.map_or("?", |f| f.name()),
                    spec.width,
                    spec.height
                )));
            }
        }
        Ok(())
    }

    /// The channel of `kind`, created from its first image (or first IMU sample).
    fn channel(&mut self, kind: StreamKind, first_image: Option<&Image>) -> Result<u16, BackendError> {
        if let Some((id, _)) = self.channels.get(&kind) {
            return Ok(*id);
        }
        let fps = self.info.stream(kind).map_or(0.0, |s| s.fps);
        let fps = if fps.is_finite() && fps >= 0.0 { fps } else { 0.0 };
        let spec = ChannelSpec {
            kind,
            format: first_image.map(|i| i.format),
            width: first_image.map_or(0, |i| i.width),
            height: first_image.map_or(0, |i| i.height),
            fps,
        };
        let schema_name = schema::schema_name(kind);
        let schema_id = match self.schemas.get(schema_name) {
            Some(id) => *id,
            None => {
                let id = self
                    .writer
                    .add_schema(schema_name, schema::ENCODING, schema::schema_text(kind).as_bytes())
                    .map_err(|e| mcap_error("schema", e))?;
                self.schemas.insert(schema_name, id);
                id
            }
        };
        let id = self
            .writer
            .add_channel(schema_id, schema::topic(kind), schema::ENCODING, &spec.to_metadata())
            .map_err(|e| mcap_error("channel", e))?;
        self.channels.insert(kind, (id, spec));
        Ok(id)
    }
}

/// `vfad.recording` and `vfad.device` metadata, then the calibration attachments.
pub(crate) fn write_preamble<W: Write + Seek>(
    writer: &mut Writer<W>,
    info: &DeviceInfo,
    calibration: &Calibration,
) -> Result<(), BackendError> {
    let created_unix_ns = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos());
    writer
        .write_metadata(&Metadata {
            name: schema::METADATA_RECORDING.to_string(),
            metadata: schema::recording_metadata(created_unix_ns),
        })
        .map_err(|e| mcap_error(schema::METADATA_RECORDING, e))?;
    let device = schema::device_metadata(info).map_err(|e| {
        BackendError::with_source(ErrorKind::InvalidArgument, "device streams cannot be written as JSON", e)
    })?;
    writer
        .write_metadata(&Metadata { name: schema::METADATA_DEVICE.to_string(), metadata: device })
        .map_err(|e| mcap_error(schema::METADATA_DEVICE, e))?;

    // The factory JSON gets its own attachment with its exact bytes, so calibration.json holds only
    // the mode-specific part.
    let mode_specific = Calibration { factory_json: None, ..calibration.clone() };
    let json = serde_json::to_vec_pretty(&mode_specific).map_err(|e| {
        BackendError::with_source(ErrorKind::InvalidArgument, "calibration cannot be written as JSON", e)
    })?;
    attach(writer, schema::ATTACHMENT_CALIBRATION, created_unix_ns, json)?;
    if let Some(factory) = &calibration.factory_json {
        attach(writer, schema::ATTACHMENT_FACTORY_CALIBRATION, created_unix_ns, factory.as_bytes().to_vec())?;
    }
    Ok(())
}

fn attach<W: Write + Seek>(writer: &mut Writer<W>, name: &str, created_unix_ns: u128, data: Vec<u8>) -> Result<(), BackendError> {
    let time_ns = u64::try_from(created_unix_ns).unwrap_or(u64::MAX);
    writer
        .attach(&Attachment {
            log_time: time_ns,
            create_time: time_ns,
            name: name.to_string(),
            media_type: schema::ATTACHMENT_MEDIA_TYPE.to_string(),
            data: data.into(),
        })
        .map_err(|e| mcap_error(name, e))
}
