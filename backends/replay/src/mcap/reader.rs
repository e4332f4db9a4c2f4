//! Reads a vfad MCAP recording back into captures.
//!
//! The whole file is held in memory. Device facts and calibration come from the summary's metadata and
//! attachment indexes, or from a scan of the top-level records when the file has no summary (a take
//! that was never finished). Messages are read in file order, chunk by chunk, and consecutive messages
//! with the same `sequence` form one capture. A file cut short replays up to its last complete chunk
//! with a warning.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use ::mcap::records::Record;
use ::mcap::{McapError, Summary, MAGIC};
use vfa_backend::{BackendError, Calibration, Capture, DeviceInfo, ErrorKind, Image, ImuSample, StreamKind, Timestamp};

use super::records::{read_summary, span_in, RecordCursor};
use super::schema::{self, ChannelSpec};
use crate::file_bytes::RecordingBytes;
use crate::source::RecordingReader;

/// A vfad MCAP recording opened for reading.
pub struct McapReader {
    name: String,
    bytes: RecordingBytes,
    info: DeviceInfo,
    calibration: Calibration,
    capture_count: Option<u64>,
    /// Channels and schemas the summary declares; the message stream starts from these.
    seed: Declarations,
    has_summary: bool,
    stream: CaptureStream,
}

impl McapReader {
    pub fn open(path: &Path) -> Result<McapReader, BackendError> {
        McapReader::from_recording_bytes(&path.display().to_string(), RecordingBytes::map(path)?)
    }

    /// Opens a recording held in memory; `name` stands for the file in messages.
    pub fn from_bytes(name: &str, bytes: Vec<u8>) -> Result<McapReader, BackendError> {
        McapReader::from_recording_bytes(name, bytes.into())
    }

    fn from_recording_bytes(name: &str, bytes: RecordingBytes) -> Result<McapReader, BackendError> {
        if !bytes.starts_with(MAGIC) {
            if !bytes.is_empty() && bytes.len() < MAGIC.len() && MAGIC.starts_with(&bytes) {
                return Err(BackendError::bad_data(format!(
                    "{name}: file ends inside the MCAP magic ({} of {} bytes)",
                    bytes.len(),
                    MAGIC.len()
                )));
            }
            return Err(BackendError::new(ErrorKind::NotMine, format!("{name}: not an MCAP file (no MCAP magic at byte 0)")));
        }
        let summary = match read_summary(&bytes) {
            Ok(Some(summary)) => Some(summary),
            Ok(None) => {
                log::warn!("{name}: no MCAP summary (the recording was not finished); scanning the file");
                None
            }
            Err(e) => {
                log::warn!("{name}: MCAP summary unreadable ({e}); scanning the file");
                None
            }
        };
        let preamble = read_preamble(name, &bytes, summary.as_ref())?;
        let (info, calibration) = preamble.into_device(name)?;
        let seed = match &summary {
            Some(summary) => Declarations::from_summary(name, summary)?,
            None => Declarations::default(),
        };
        let capture_count = summary.as_ref().and_then(|s| capture_count(name, &bytes, s));
        let stream = CaptureStream::new(bytes.len(), &seed);
        Ok(McapReader {
            name: name.to_string(),
            bytes,
            info,
            calibration,
            capture_count,
            seed,
            has_summary: summary.is_some(),
            stream,
        })
    }
}

impl RecordingReader for McapReader {
    fn info(&self) -> &DeviceInfo {
        &self.info
    }

    fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    fn capture_count(&self) -> Option<u64> {
        self.capture_count
    }

    fn next_capture(&mut self) -> Result<Option<Capture>, BackendError> {
        let context = StreamContext { name: &self.name, bytes: &self.bytes, has_summary: self.has_summary };
        let result = self.stream.next_capture(&context);
        if result.is_err() {
            // The position after bad bytes means nothing; the recording ends here.
            self.stream.finished = true;
            self.stream.pending = None;
        }
        result
    }

    fn rewind(&mut self) -> Result<(), BackendError> {
        self.stream = CaptureStream::new(self.bytes.len(), &self.seed);
        Ok(())
    }
}

/// The records a recording starts with.
#[derive(Default)]
struct Preamble {
    recording: Option<BTreeMap<String, String>>,
    device: Option<BTreeMap<String, String>>,
    calibration: Option<Vec<u8>>,
    factory_calibration: Option<Vec<u8>>,
    /// Where the top-level scan met the end of a cut-off file, if it did.
    truncated_near_byte: Option<usize>,
}

impl Preamble {
    fn complete(&self) -> bool {
        self.recording.is_some() && self.device.is_some() && self.calibration.is_some()
    }

    fn take(&mut self, record: Record<'_>) {
        match record {
            Record::Metadata(m) if m.name == schema::METADATA_RECORDING => self.recording = Some(m.metadata),
            Record::Metadata(m) if m.name == schema::METADATA_DEVICE => self.device = Some(m.metadata),
            Record::Attachment { header, data, .. } if header.name == schema::ATTACHMENT_CALIBRATION => {
                self.calibration = Some(data.into_owned())
            }
            Record::Attachment { header, data, .. } if header.name == schema::ATTACHMENT_FACTORY_CALIBRATION => {
                self.factory_calibration = Some(data.into_owned())
            }
            _ => {}
        }
    }

    fn into_device(self, name: &str) -> Result<(DeviceInfo, Calibration), BackendError> {
        if let Some(byte) = self.truncated_near_byte.filter(|_| !self.complete()) {
            let missing = [
                (self.recording.is_none(), schema::METADATA_RECORDING),
                (self.device.is_none(), schema::METADATA_DEVICE),
                (self.calibration.is_none(), schema::ATTACHMENT_CALIBRATION),
            ];
            let missing: Vec<&str> = missing.iter().filter(|(m, _)| *m).map(|(_, what)| *what).collect();
            return Err(BackendError::bad_data(format!(
                "{name}: file is cut off near byte {byte}, before {} (a recording starts with them)",
                missing.join(", ")
            )));
        }
        let recording = self.recording.ok_or_else(|| {
            BackendError::unsupported(format!(
                "{name}: MCAP file has no `{}` metadata, so it is not a vfad recording",
                schema::METADATA_RECORDING
            ))
        })?;
        let version = recording.get("format_version").map_or("(missing)", String::as_str);
        if version != schema::FORMAT_VERSION {
            return Err(BackendError::unsupported(format!(
                "{name}: `{}` format_version {version}; this vfad reads version {}",
                schema::METADATA_RECORDING,
                schema::FORMAT_VERSION
            )));
        }
        let device = self.device.ok_or_else(|| {
            BackendError::bad_data(format!("{name}: metadata `{}` missing (the device description)", schema::METADATA_DEVICE))
        })?;
        let info = schema::device_from_metadata(&device).map_err(|e| BackendError::bad_data(format!("{name}: {e}")))?;
        let json = self.calibration.ok_or_else(|| {
            BackendError::bad_data(format!(
                "{name}: attachment `{}` missing (the recording's calibration)",
                schema::ATTACHMENT_CALIBRATION
            ))
        })?;
        let mut calibration: Calibration = serde_json::from_slice(&json).map_err(|e| {
            BackendError::bad_data(format!("{name}: attachment `{}` is not a vfad calibration: {e}", schema::ATTACHMENT_CALIBRATION))
        })?;
        if let Some(factory) = self.factory_calibration {
            let text = String::from_utf8(factory).map_err(|e| {
                BackendError::bad_data(format!(
                    "{name}: attachment `{}` is not UTF-8 text (byte {})",
                    schema::ATTACHMENT_FACTORY_CALIBRATION,
                    e.utf8_error().valid_up_to()
                ))
            })?;
            calibration.factory_json = Some(text);
        }
        Ok((info, calibration))
    }
}

/// Metadata and attachments through the summary's indexes, completed by a scan of the top-level records
/// where the summary is missing or does not point at them.
fn read_preamble(name: &str, bytes: &[u8], summary: Option<&Summary>) -> Result<Preamble, BackendError> {
    let mut preamble = Preamble::default();
    if let Some(summary) = summary {
        let metadata = summary.metadata_indexes.iter().map(|i| (i.name.as_str(), i.offset, i.length));
        let attachments = summary.attachment_indexes.iter().map(|i| (i.name.as_str(), i.offset, i.length));
        for (what, offset, length) in metadata.chain(attachments) {
            let wanted = [
                schema::METADATA_RECORDING,
                schema::METADATA_DEVICE,
                schema::ATTACHMENT_CALIBRATION,
                schema::ATTACHMENT_FACTORY_CALIBRATION,
            ];
            if !wanted.contains(&what) {
                continue;
            }
            let bad_index = |problem: String| {
                BackendError::bad_data(format!("{name}: summary index of `{what}` at byte {offset}: {problem}"))
            };
            let (start, end) = span_in(bytes.len(), offset, length)
                .ok_or_else(|| bad_index(format!("{length} bytes run past the end of the file ({} bytes)", bytes.len())))?;
            match RecordCursor::span(start, end).next_record(bytes) {
                Some(Ok(record)) => preamble.take(record),
                Some(Err(e)) => return Err(bad_index(e.to_string())),
                None => return Err(bad_index("no record there".to_string())),
            }
        }
    }
    if !preamble.complete() {
        let mut cursor = RecordCursor::top_level(bytes.len());
        // A file cut at a record boundary just ends; only a data end record says the data is whole.
        preamble.truncated_near_byte = Some(bytes.len());
        while let Some(record) = cursor.next_record(bytes) {
            match record {
                Ok(Record::DataEnd(_)) => {
                    preamble.truncated_near_byte = None;
                    break;
                }
                Ok(record) => preamble.take(record),
                // A cut-off file ends in a partial record; whatever came before it is all there is.
                Err(McapError::UnexpectedEof) => {
                    preamble.truncated_near_byte = Some(cursor.offset());
                    break;
                }
                // Damage after the preamble is the message stream's to report.
                Err(_) if preamble.complete() => break,
                Err(e) => {
                    return Err(BackendError::with_source(
                        ErrorKind::BadData,
                        format!("{name}: bad MCAP record near byte {}", cursor.offset()),
                        e,
                    ))
                }
            }
        }
    }
    Ok(preamble)
}

/// Capture count from the summary: the last chunk's highest capture index + 1 (captures are numbered
/// from 0 in file order). `None` when it cannot be known without reading everything.
fn capture_count(name: &str, bytes: &[u8], summary: &Summary) -> Option<u64> {
    if summary.stats.as_ref().is_some_and(|s| s.message_count == 0) {
        return Some(0);
    }
    let last = summary.chunk_indexes.iter().max_by_key(|c| c.chunk_start_offset)?;
    let (start, end) = span_in(bytes.len(), last.chunk_start_offset, last.chunk_length)?;
    let mut cursor = RecordCursor::span(start, end);
    let mut highest: Option<u32> = None;
    while let Some(record) = cursor.next_record(bytes) {
        match record {
            Ok(Record::Message { header, .. }) => {
                let ours = summary
                    .channels
                    .get(&header.channel_id)
                    .is_some_and(|c| schema::kind_from_topic(&c.topic).is_some());
                if ours {
                    highest = highest.max(Some(header.sequence));
                }
            }
            Ok(_) => {}
            Err(e) => {
                log::warn!("{name}: last chunk (byte {start}) unreadable ({e}); capture count unknown");
                return None;
            }
        }
    }
    highest.map(|s| u64::from(s) + 1)
}

/// Schemas (name, encoding) and channels known so far; `None` marks a channel vfad does not read.
#[derive(Default, Clone)]
struct Declarations {
    schemas: HashMap<u16, (String, String)>,
    channels: HashMap<u16, Option<ChannelSpec>>,
}

impl Declarations {
    fn from_summary(name: &str, summary: &Summary) -> Result<Declarations, BackendError> {
        let mut d = Declarations::default();
        for (id, s) in &summary.schemas {
            d.schemas.insert(*id, (s.name.clone(), s.encoding.clone()));
        }
        for (id, c) in &summary.channels {
            let schema = c.schema.as_ref().map(|s| (s.name.as_str(), s.encoding.as_str()));
            let spec = ChannelSpec::from_channel(&c.topic, schema, &c.message_encoding, &c.metadata)
                .map_err(|e| BackendError::bad_data(format!("{name}: {e}")))?;
            d.channels.insert(*id, spec);
        }
        Ok(d)
    }

    fn add_channel(&mut self, name: &str, c: ::mcap::records::Channel) -> Result<(), BackendError> {
        let schema = match c.schema_id {
            0 => None,
            id => Some(self.schemas.get(&id).ok_or_else(|| {
                BackendError::bad_data(format!("{name}: channel {} refers to schema {id}, which is not defined before it", c.topic))
            })?),
        };
        let spec = ChannelSpec::from_channel(&c.topic, schema.map(|(n, e)| (n.as_str(), e.as_str())), &c.message_encoding, &c.metadata)
            .map_err(|e| BackendError::bad_data(format!("{name}: {e}")))?;
        self.channels.insert(c.id, spec);
        Ok(())
    }
}

struct StreamContext<'a> {
    name: &'a str,
    bytes: &'a [u8],
    has_summary: bool,
}

/// One message of a vfad channel, decoded only when its capture is assembled (so a bad message fails
/// its own capture, not the one before it).
struct Part {
    sequence: u32,
    spec: ChannelSpec,
    /// Messages before it on its channel.
    index: u64,
    header: ::mcap::records::MessageHeader,
    data: Vec<u8>,
}

enum Item {
    Image(StreamKind, Image),
    Imu(ImuSample),
}

/// Where the message stream stands.
struct CaptureStream {
    cursor: RecordCursor,
    declarations: Declarations,
    /// Messages seen so far per channel, for messages that name the message.
    message_counts: HashMap<u16, u64>,
    /// The first message of the next capture, read while finding the end of the previous one.
    pending: Option<Part>,
    /// Sequence of the capture returned last; captures must come in increasing order.
    last_sequence: Option<u32>,
    /// An error met while looking for the end of the capture returned last; returned next.
    deferred_error: Option<BackendError>,
    finished: bool,
}

impl CaptureStream {
    fn new(len: usize, seed: &Declarations) -> CaptureStream {
        CaptureStream {
            cursor: RecordCursor::whole_file(len),
            declarations: seed.clone(),
            message_counts: HashMap::new(),
            pending: None,
            last_sequence: None,
            deferred_error: None,
            finished: false,
        }
    }

    fn next_capture(&mut self, cx: &StreamContext<'_>) -> Result<Option<Capture>, BackendError> {
        let mut capture = Capture::default();
        let mut sequence = None;
        if let Some(part) = self.pending.take() {
            sequence = Some(part.sequence);
            add_part(cx.name, &mut capture, part)?;
        }
        if sequence.is_none() {
            if let Some(e) = self.deferred_error.take() {
                return Err(e);
            }
        }
        loop {
            let part = if self.finished {
                None
            } else {
                match self.next_part(cx) {
                    Ok(part) => part,
                    // The capture read so far is whole (a later record broke); hand it out first.
                    Err(e) if sequence.is_some() => {
                        self.deferred_error = Some(e);
                        None
                    }
                    Err(e) => return Err(e),
                }
            };
            let Some(part) = part else {
                self.finished = true;
                return Ok(sequence.map(|_| capture));
            };
            match sequence {
                Some(current) if part.sequence == current => {}
                Some(current) if part.sequence > current => {
                    self.last_sequence = Some(current);
                    self.pending = Some(part);
                    return Ok(Some(capture));
                }
                Some(current) => return Err(out_of_order(cx.name, part.sequence, current)),
                None => {
                    if let Some(last) = self.last_sequence.filter(|last| part.sequence <= *last) {
                        return Err(out_of_order(cx.name, part.sequence, last));
                    }
                    sequence = Some(part.sequence);
                }
            }
            add_part(cx.name, &mut capture, part)?;
        }
    }

    /// The next vfad message, `None` at the end of the data (or of a cut-off file).
    fn next_part(&mut self, cx: &StreamContext<'_>) -> Result<Option<Part>, BackendError> {
        let name = cx.name;
        while let Some(record) = self.cursor.next_record(cx.bytes) {
            let record = match record {
                Ok(record) => record,
                Err(McapError::UnexpectedEof) if !cx.has_summary => {
                    log::warn!(
                        "{name}: recording ends inside a record near byte {} (it was not finished); replay stops at the last complete chunk",
                        self.cursor.offset()
                    );
                    return Ok(None);
                }
                Err(e) => {
                    return Err(BackendError::with_source(
                        ErrorKind::BadData,
                        format!("{name}: bad MCAP record near byte {}", self.cursor.offset()),
                        e,
                    ))
                }
            };
            match record {
                Record::Schema { header, .. } => {
                    self.declarations.schemas.insert(header.id, (header.name, header.encoding));
                }
                Record::Channel(channel) => self.declarations.add_channel(name, channel)?,
                Record::Message { header, data } => {
                    let spec = self.declarations.channels.get(&header.channel_id).ok_or_else(|| {
                        BackendError::bad_data(format!(
                            "{name}: message near byte {} is on channel {}, which is not defined before it",
                            self.cursor.offset(),
                            header.channel_id
                        ))
                    })?;
                    let Some(spec) = *spec else { continue };
                    let count = self.message_counts.entry(header.channel_id).or_default();
                    let index = *count;
                    *count += 1;
                    return Ok(Some(Part { sequence: header.sequence, spec, index, header, data: data.into_owned() }));
                }
                Record::DataEnd(_) => return Ok(None),
                _ => {}
            }
        }
        log::warn!("{name}: recording ends without a data end record (it was not finished); replay stops here");
        Ok(None)
    }
}

fn out_of_order(name: &str, sequence: u32, before: u32) -> BackendError {
    BackendError::bad_data(format!(
        "{name}: message of capture {sequence} (MCAP sequence) after capture {before}; captures must come in increasing order"
    ))
}

fn decode(spec: &ChannelSpec, header: &::mcap::records::MessageHeader, data: Vec<u8>) -> Result<Item, String> {
    let Some(format) = spec.format else {
        return schema::decode_imu(&data)
            .map(Item::Imu)
            .ok_or_else(|| format!("IMU message must be {} bytes, got {}", schema::IMU_MESSAGE_BYTES, data.len()));
    };
    if let Some(expected) = format.expected_len(spec.width, spec.height) {
        if data.len() != expected {
            return Err(format!(
                "{} {}x{} (channel metadata) must be {expected} bytes, got {}",
                format.name(),
                spec.width,
                spec.height,
                data.len()
            ));
        }
    }
    let timestamp = Timestamp { device_ns: header.log_time, host_ns: header.publish_time };
    Ok(Item::Image(spec.kind, Image { format, width: spec.width, height: spec.height, data, timestamp }))
}

fn add_part(name: &str, capture: &mut Capture, part: Part) -> Result<(), BackendError> {
    let item = decode(&part.spec, &part.header, part.data).map_err(|problem| {
        BackendError::bad_data(format!(
            "{name}: channel {} message {} (capture {}): {problem}",
            schema::topic(part.spec.kind),
            part.index,
            part.sequence
        ))
    })?;
    match item {
        Item::Imu(sample) => capture.imu.push(sample),
        Item::Image(kind, image) => {
            let slot = match kind {
                StreamKind::Color => &mut capture.color,
                StreamKind::Depth => &mut capture.depth,
                StreamKind::Ir => &mut capture.ir,
                StreamKind::Imu => return Err(BackendError::bad_data(format!("{name}: image on the IMU channel"))),
            };
            if slot.is_some() {
                return Err(BackendError::bad_data(format!(
                    "{name}: capture {} has two {} images",
                    part.sequence,
                    kind.name()
                )));
            }
            *slot = Some(image);
        }
    }
    Ok(())
}
