//! Tests of the MCAP recording format: round trips, chunking, damaged and hand-made files.
// A panic is how a test reports failure.
#![allow(clippy::unwrap_used)]

use std::collections::BTreeMap;
use std::io::Cursor;

use ::mcap::records::{MessageHeader, Metadata, Record};
use ::mcap::{Attachment, WriteOptions, Writer};
use vfa_backend::calibration::{
    CameraCalibration, ColorResolution, DepthMode, DistortionModel, Extrinsics, Intrinsics,
};
use vfa_backend::{
    Calibration, Capture, DeviceInfo, ErrorKind, Image, ImuSample, PixelFormat, StreamInfo, StreamKind, Timestamp,
};

use super::records::RecordCursor;
use super::schema::{self, ChannelSpec};
use super::writer::{write_preamble, CaptureWriter, DEFAULT_ZSTD_LEVEL};
use super::{captures_identical, McapReader, McapWriter};
use crate::source::RecordingReader;

// ---------------------------------------------------------------- fixtures

/// xorshift64*: deterministic test bytes without a dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
}

fn intrinsics(width: u32, height: u32, fx: f32, fy: f32, cx: f32, cy: f32) -> Intrinsics {
    Intrinsics {
        model: DistortionModel::BrownConrady,
        width,
        height,
        cx,
        cy,
        fx,
        fy,
        k1: 0.5479,
        k2: -0.02097,
        k3: -0.002652,
        k4: 0.8897,
        k5: 0.08613,
        k6: -0.01391,
        codx: 0.0,
        cody: 0.0,
        p1: 2.0558e-5,
        p2: -7.2104e-5,
        metric_radius: 1.74,
    }
}

fn calibration(factory_json: Option<&str>) -> Calibration {
    let identity = Extrinsics { rotation: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], translation_mm: [0.0; 3] };
    Calibration {
        depth_mode: DepthMode::NfovUnbinned,
        color_resolution: ColorResolution::R720p,
        depth: CameraCalibration { intrinsics: intrinsics(640, 576, 504.6, 504.7, 327.9, 329.3), extrinsics: identity },
        color: CameraCalibration {
            intrinsics: intrinsics(1280, 720, 611.8, 611.9, 639.3, 364.2),
            extrinsics: Extrinsics {
                rotation: [
                    0.999_999_2, 0.001_181_8, -0.000_448_1, -0.001_138_8, 0.996_280_6, 0.086_160_3,
                    0.000_548_3, -0.086_159_8, 0.996_281_2,
                ],
                translation_mm: [-32.083_4, -2.205_37, 3.883_69],
            },
        },
        gyro_from_depth: identity,
        accel_from_depth: Extrinsics { rotation: identity.rotation, translation_mm: [-50.983_2, 3.472_32, 1.327_78] },
        factory_json: factory_json.map(str::to_string),
    }
}

fn device_info(width: u32, height: u32) -> DeviceInfo {
    let image = |kind, format, w, h| StreamInfo { kind, format: Some(format), width: w, height: h, fps: 30.0 };
    DeviceInfo {
        backend: "k4a".to_string(),
        name: "Azure Kinect".to_string(),
        serial: "001514394512".to_string(),
        firmware: BTreeMap::from([("color".to_string(), "1.6.110".to_string()), ("depth".to_string(), "1.6.79".to_string())]),
        streams: vec![
            image(StreamKind::Color, PixelFormat::Mjpeg, 1280, 720),
            image(StreamKind::Depth, PixelFormat::Depth16, width, height),
            image(StreamKind::Ir, PixelFormat::Ir16, width, height),
            StreamInfo { kind: StreamKind::Imu, format: None, width: 0, height: 0, fps: 1666.0 },
        ],
        properties: BTreeMap::from([("depth_mode".to_string(), "NFOV_UNBINNED".to_string())]),
    }
}

/// Depth that looks like a scene: a smooth surface, a band of invalid pixels, a little noise.
fn depth_values(width: u32, height: u32, frame: u64, rng: &mut Rng) -> Vec<u16> {
    let mut v = Vec::with_capacity((width * height) as usize);
    for y in 0..height {
        for x in 0..width {
            let invalid = x < width / 16;
            let surface = 900 + 3 * x as u64 + 2 * y as u64 + frame;
            v.push(if invalid { 0 } else { (surface + rng.next() % 3) as u16 });
        }
    }
    v
}

/// Captures with every shape the format must keep apart: all streams, colour missing, IMU only, IMU
/// samples with NaN and finite temperatures.
fn captures(count: u64, width: u32, height: u32) -> Vec<Capture> {
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    (0..count)
        .map(|i| {
            let device_ns = 336_277_000 + i * 33_333_333;
            let ts = |offset: u64| Timestamp { device_ns: device_ns + offset, host_ns: 9_000_000_000 + device_ns + offset * 7 };
            let imu = (0..3)
                .map(|k| ImuSample {
                    temperature_c: if k == 1 { f32::NAN } else { 31.25 + k as f32 },
                    accel_m_per_s2: [-2.888_193, -0.193_805 + k as f32, -9.437_137],
                    accel_timestamp_ns: device_ns + k * 625_000,
                    gyro_rad_per_s: [-0.001_014_6, -0.001_947_8, 0.006_023_5 * i as f32],
                    gyro_timestamp_ns: device_ns + k * 625_000 + 1,
                })
                .collect();
            if i % 5 == 4 {
                return Capture { imu, ..Capture::default() };
            }
            let jpeg_len = 200 + (rng.next() % 300) as usize;
            let mut jpeg: Vec<u8> = (0..jpeg_len).map(|_| rng.next() as u8).collect();
            jpeg[..3].copy_from_slice(&[0xFF, 0xD8, 0xFF]);
            let color = (i % 3 != 1).then(|| Image {
                format: PixelFormat::Mjpeg,
                width: 1280,
                height: 720,
                data: jpeg,
                timestamp: ts(5),
            });
            let depth = Image::from_u16(PixelFormat::Depth16, width, height, &depth_values(width, height, i, &mut rng), ts(0))
                .unwrap();
            let ir_values: Vec<u16> = (0..width * height).map(|_| (rng.next() % 1024) as u16).collect();
            let ir = Image::from_u16(PixelFormat::Ir16, width, height, &ir_values, ts(0)).unwrap();
            Capture { color, depth: Some(depth), ir: Some(ir), imu }
        })
        .collect()
}

/// A recording in memory, closing chunks after `chunk_target` bytes.
fn record(captures: &[Capture], info: &DeviceInfo, calibration: &Calibration, chunk_target: u64) -> Vec<u8> {
    let mut writer = CaptureWriter::new(Cursor::new(Vec::new()), info, calibration, DEFAULT_ZSTD_LEVEL).unwrap().with_chunk_target(chunk_target);
    for c in captures {
        writer.write_capture(c).unwrap();
    }
    writer.finish().unwrap().0.into_inner()
}

fn read_all(reader: &mut McapReader) -> Result<Vec<Capture>, vfa_backend::BackendError> {
    let mut out = Vec::new();
    while let Some(c) = reader.next_capture()? {
        out.push(c);
    }
    Ok(out)
}

fn assert_identical(got: &[Capture], want: &[Capture]) {
    assert_eq!(got.len(), want.len(), "capture count");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(captures_identical(g, w), "capture {i} differs:\n got {g:?}\nwant {w:?}");
    }
}

/// Builds a file by hand: the standard preamble unless `preamble` is false, then what `body` writes.
fn craft(preamble: bool, body: impl FnOnce(&mut Writer<Cursor<Vec<u8>>>)) -> Vec<u8> {
    let mut w = WriteOptions::new().create(Cursor::new(Vec::new())).unwrap();
    if preamble {
        write_preamble(&mut w, &device_info(4, 2), &calibration(None)).unwrap();
    }
    body(&mut w);
    w.finish().unwrap();
    w.into_inner().into_inner()
}

fn add_channel(w: &mut Writer<Cursor<Vec<u8>>>, kind: StreamKind, metadata: &BTreeMap<String, String>) -> u16 {
    let schema_id = w.add_schema(schema::schema_name(kind), schema::ENCODING, schema::schema_text(kind).as_bytes()).unwrap();
    w.add_channel(schema_id, schema::topic(kind), schema::ENCODING, metadata).unwrap()
}

fn depth_spec(width: u32, height: u32) -> ChannelSpec {
    ChannelSpec { kind: StreamKind::Depth, format: Some(PixelFormat::Depth16), width, height, fps: 30.0 }
}

fn message(channel_id: u16, sequence: u32) -> MessageHeader {
    MessageHeader { channel_id, sequence, log_time: 1000 + u64::from(sequence), publish_time: 0 }
}

// ---------------------------------------------------------------- round trips

#[test]
fn round_trip_through_a_file_is_byte_identical() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("take.mcap");
    let info = device_info(64, 48);
    let cal = calibration(Some("{\"CalibrationInformation\": {}}"));
    let want = captures(23, 64, 48);

    let mut writer = McapWriter::create(&path, &info, &cal).unwrap();
    assert!(!path.exists(), "the final name appears only when the recording is complete");
    for c in &want {
        writer.write_capture(c).unwrap();
    }
    let summary = writer.finish().unwrap();
    assert!(path.exists());
    assert!(!dir.path().join("take.mcap.partial").exists());
    assert_eq!(summary.captures, 23);
    assert_eq!(summary.bytes, std::fs::metadata(&path).unwrap().len());
    let count = |f: fn(&Capture) -> usize| want.iter().map(f).sum::<usize>() as u64;
    assert_eq!(summary.messages[&StreamKind::Color], count(|c| usize::from(c.color.is_some())));
    assert_eq!(summary.messages[&StreamKind::Depth], count(|c| usize::from(c.depth.is_some())));
    assert_eq!(summary.messages[&StreamKind::Ir], count(|c| usize::from(c.ir.is_some())));
    assert_eq!(summary.messages[&StreamKind::Imu], 23 * 3);

    let mut reader = McapReader::open(&path).unwrap();
    assert_eq!(reader.info(), &info);
    assert_eq!(reader.calibration(), &cal);
    assert_eq!(reader.capture_count(), Some(23));
    let got = read_all(&mut reader).unwrap();
    assert_identical(&got, &want);
    // Plain equality holds wherever no NaN is involved.
    assert_eq!(got[0].depth, want[0].depth);
    assert_eq!(got[0].imu[0], want[0].imu[0]);
    assert!(got[0].imu[1].temperature_c.is_nan());
    assert_eq!(got[4].color, None, "an IMU-only capture stays IMU-only");
    assert!(reader.next_capture().unwrap().is_none(), "the end stays the end");

    reader.rewind().unwrap();
    assert_identical(&read_all(&mut reader).unwrap(), &want);
}

#[test]
fn many_small_chunks_still_group_captures() {
    let want = captures(40, 16, 8);
    let bytes = record(&want, &device_info(16, 8), &calibration(None), 2_000);
    let mut reader = McapReader::from_bytes("small.mcap", bytes.clone()).unwrap();
    assert_eq!(reader.capture_count(), Some(40));
    assert_identical(&read_all(&mut reader).unwrap(), &want);

    // Every chunk holds whole captures: the capture indices of consecutive chunks do not overlap.
    let summary = super::records::read_summary(&bytes).unwrap().unwrap();
    assert!(summary.chunk_indexes.len() >= 10, "{} chunks", summary.chunk_indexes.len());
    let mut previous_max: Option<u32> = None;
    for index in &summary.chunk_indexes {
        let (start, end) = super::records::span_in(bytes.len(), index.chunk_start_offset, index.chunk_length).unwrap();
        let mut cursor = RecordCursor::span(start, end);
        let mut sequences = Vec::new();
        while let Some(record) = cursor.next_record(&bytes) {
            if let Record::Message { header, .. } = record.unwrap() {
                sequences.push(header.sequence);
            }
        }
        let (lo, hi) = (*sequences.iter().min().unwrap(), *sequences.iter().max().unwrap());
        if let Some(p) = previous_max {
            assert!(lo > p, "chunk at {start} starts with capture {lo}, previous chunk ended with {p}");
        }
        previous_max = Some(hi);
    }
}

#[test]
fn empty_recording_has_zero_captures() {
    let bytes = record(&[], &device_info(4, 2), &calibration(None), 1 << 20);
    let mut reader = McapReader::from_bytes("empty.mcap", bytes).unwrap();
    assert_eq!(reader.capture_count(), Some(0));
    assert!(reader.next_capture().unwrap().is_none());
}

#[test]
fn empty_captures_are_not_written() {
    let want = captures(3, 4, 2);
    let mut input = want.clone();
    input.insert(1, Capture::default());
    let bytes = record(&input, &device_info(4, 2), &calibration(None), 1 << 20);
    let mut reader = McapReader::from_bytes("gaps.mcap", bytes).unwrap();
    assert_eq!(reader.capture_count(), Some(3));
    let got = read_all(&mut reader).unwrap();
    assert_identical(&got, &want);
}

#[test]
fn factory_calibration_keeps_its_exact_bytes() {
    // Odd spacing, a non-ASCII character and no trailing newline: none of it may be normalised.
    let factory = "{ \"CalibrationInformation\" :{\"Cameras\":[ ]},\n\t\"Notes\":\"PV0_max_radius_invalid µ\"}";
    let bytes = record(&captures(2, 4, 2), &device_info(4, 2), &calibration(Some(factory)), 1 << 20);
    let reader = McapReader::from_bytes("f.mcap", bytes.clone()).unwrap();
    assert_eq!(reader.calibration().factory_json.as_deref(), Some(factory));

    let summary = super::records::read_summary(&bytes).unwrap().unwrap();
    let names: Vec<&str> = summary.attachment_indexes.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(names, ["calibration.json", "factory_calibration.json"]);
    for index in &summary.attachment_indexes {
        let (start, end) = super::records::span_in(bytes.len(), index.offset, index.length).unwrap();
        let Some(Ok(Record::Attachment { header, data, .. })) = RecordCursor::span(start, end).next_record(&bytes) else {
            panic!("attachment expected at {start}");
        };
        assert_eq!(header.media_type, "application/json");
        if header.name == "factory_calibration.json" {
            assert_eq!(&data[..], factory.as_bytes());
        } else {
            let json: serde_json::Value = serde_json::from_slice(&data).unwrap();
            assert!(json.get("factory_json").is_none(), "calibration.json holds only the mode-specific part");
            assert_eq!(json["depth"]["intrinsics"]["width"], 640);
        }
    }
}

#[test]
fn imu_message_is_the_k4a_record_plus_temperature() {
    let sample = ImuSample {
        temperature_c: 31.5,
        accel_m_per_s2: [1.0, -2.0, 0.5],
        accel_timestamp_ns: 0x0102_0304_0506_0708,
        gyro_rad_per_s: [0.25, 4.0, -1.0],
        gyro_timestamp_ns: 0x1112_1314_1516_1718,
    };
    let bytes = schema::encode_imu(&sample);
    assert_eq!(bytes.len(), 44);
    // Hand-computed little-endian fields: u64 at 0, f32 1.0 = 0x3F800000, -2.0 = 0xC0000000, ...
    assert_eq!(&bytes[0..8], &[0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01]);
    assert_eq!(&bytes[8..12], &[0x00, 0x00, 0x80, 0x3F]);
    assert_eq!(&bytes[12..16], &[0x00, 0x00, 0x00, 0xC0]);
    assert_eq!(&bytes[16..20], &[0x00, 0x00, 0x00, 0x3F]);
    assert_eq!(&bytes[20..28], &[0x18, 0x17, 0x16, 0x15, 0x14, 0x13, 0x12, 0x11]);
    assert_eq!(&bytes[28..32], &[0x00, 0x00, 0x80, 0x3E]);
    assert_eq!(&bytes[40..44], &[0x00, 0x00, 0xFC, 0x41], "31.5 °C = 0x41FC0000");
    assert_eq!(schema::decode_imu(&bytes), Some(sample));
    assert_eq!(schema::decode_imu(&bytes[..40]), None);
}

#[test]
fn captures_identical_compares_nan_by_bits() {
    let c = captures(1, 4, 2).remove(0);
    assert_ne!(c, c.clone(), "PartialEq: NaN ≠ NaN");
    assert!(captures_identical(&c, &c.clone()));
    let mut other = c.clone();
    other.imu[1].temperature_c = 0.0;
    assert!(!captures_identical(&c, &other));
    let mut other = c.clone();
    if let Some(d) = other.depth.as_mut() {
        d.data[3] ^= 1;
    }
    assert!(!captures_identical(&c, &other));
}

// ---------------------------------------------------------------- unfinished and damaged files

#[test]
fn abandoned_writer_leaves_only_a_partial_file_that_replays() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("take.mcap");
    let want = captures(3, 8, 4);
    let mut writer = McapWriter::create(&path, &device_info(8, 4), &calibration(None)).unwrap();
    for c in &want {
        writer.write_capture(c).unwrap();
    }
    drop(writer);
    assert!(!path.exists());
    let mut reader = McapReader::open(&dir.path().join("take.mcap.partial")).unwrap();
    assert_identical(&read_all(&mut reader).unwrap(), &want);
}

#[test]
fn truncated_at_every_offset_replays_a_prefix_or_fails_clearly() {
    let want = captures(12, 8, 4);
    let bytes = record(&want, &device_info(8, 4), &calibration(None), 600);
    let data_end = bytes.len() / 2; // refined below: most cuts fall inside the data section
    let mut best_so_far = 0usize;
    let mut recovered_any = 0usize;
    for cut in 0..bytes.len() {
        let name = format!("cut{cut}.mcap");
        let result = McapReader::from_bytes(&name, bytes[..cut].to_vec());
        let mut reader = match result {
            Ok(reader) => reader,
            Err(e) => {
                assert!(e.to_string().starts_with(&name), "cut {cut}: {e}");
                assert!(matches!(e.kind(), ErrorKind::BadData | ErrorKind::NotMine), "cut {cut}: {e}");
                continue;
            }
        };
        match read_all(&mut reader) {
            Ok(got) => {
                assert!(got.len() <= want.len());
                assert_identical(&got, &want[..got.len()]);
                assert!(got.len() >= best_so_far, "cut {cut}: {} captures, an earlier cut gave {best_so_far}", got.len());
                best_so_far = got.len();
                if !got.is_empty() {
                    recovered_any += 1;
                }
            }
            Err(e) => panic!("cut {cut}: a cut-off file must replay its complete chunks, got {e}"),
        }
    }
    assert!(recovered_any > data_end / 4, "only {recovered_any} cuts replayed anything");
    // Cutting only the end magic (or the summary) loses no capture.
    let mut reader = McapReader::from_bytes("nomagic.mcap", bytes[..bytes.len() - 1].to_vec()).unwrap();
    assert_eq!(reader.capture_count(), None, "without a summary the count is unknown");
    assert_identical(&read_all(&mut reader).unwrap(), &want);
}

#[test]
fn corrupt_bytes_never_panic_and_never_change_images() {
    let want = captures(6, 8, 4);
    let bytes = record(&want, &device_info(8, 4), &calibration(None), 600);
    for at in (0..bytes.len()).step_by(3) {
        for flip in [0xFFu8, 0x01] {
            let mut damaged = bytes.clone();
            damaged[at] ^= flip;
            let name = format!("flip{at}.mcap");
            let Ok(mut reader) = McapReader::from_bytes(&name, damaged) else { continue };
            let mut index = 0;
            loop {
                match reader.next_capture() {
                    Ok(Some(c)) => {
                        // Image and IMU bytes sit in CRC-checked chunks: what comes back is right.
                        if index < want.len() && c.imu == want[index].imu {
                            assert_eq!(c.depth, want[index].depth, "flip at {at}: capture {index}");
                        }
                        index += 1;
                    }
                    Ok(None) => break,
                    Err(e) => {
                        assert!(e.to_string().starts_with(&name), "flip at {at}: {e}");
                        break;
                    }
                }
            }
        }
    }
}

#[test]
fn bytes_that_are_not_mcap_are_not_mine() {
    for bytes in [Vec::new(), b"\x1aE\xdf\xa3 matroska".to_vec(), vec![0u8; 100]] {
        let e = McapReader::from_bytes("x.mkv", bytes).err().unwrap();
        assert_eq!(e.kind(), ErrorKind::NotMine, "{e}");
        assert!(e.to_string().contains("x.mkv"), "{e}");
    }
    let e = McapReader::from_bytes("short.mcap", ::mcap::MAGIC[..3].to_vec()).err().unwrap();
    assert_eq!(e.kind(), ErrorKind::BadData, "{e}");
}

#[test]
fn mcap_without_vfad_metadata_is_unsupported() {
    let bytes = craft(false, |w| {
        let id = w.add_channel(0, "/chatter", "json", &BTreeMap::new()).unwrap();
        w.write_to_known_channel(&message(id, 0), b"{}").unwrap();
    });
    let e = McapReader::from_bytes("ros.mcap", bytes).err().unwrap();
    assert_eq!(e.kind(), ErrorKind::Unsupported);
    assert!(e.to_string().contains("vfad.recording"), "{e}");
}

#[test]
fn missing_calibration_attachment_is_named() {
    let bytes = craft(false, |w| {
        w.write_metadata(&Metadata { name: "vfad.recording".into(), metadata: schema::recording_metadata(0) }).unwrap();
        let device = schema::device_metadata(&device_info(4, 2)).unwrap();
        w.write_metadata(&Metadata { name: "vfad.device".into(), metadata: device }).unwrap();
    });
    let e = McapReader::from_bytes("nocal.mcap", bytes).err().unwrap();
    assert_eq!(e.kind(), ErrorKind::BadData);
    assert!(e.to_string().contains("nocal.mcap") && e.to_string().contains("calibration.json"), "{e}");
}

#[test]
fn unreadable_calibration_attachment_is_named() {
    let bytes = craft(false, |w| {
        w.write_metadata(&Metadata { name: "vfad.recording".into(), metadata: schema::recording_metadata(0) }).unwrap();
        let device = schema::device_metadata(&device_info(4, 2)).unwrap();
        w.write_metadata(&Metadata { name: "vfad.device".into(), metadata: device }).unwrap();
        w.attach(&Attachment {
            log_time: 0,
            create_time: 0,
            name: "calibration.json".into(),
            media_type: "application/json".into(),
            data: b"{\"depth_mode\": 7}".as_slice().into(),
        })
        .unwrap();
    });
    let e = McapReader::from_bytes("badcal.mcap", bytes).err().unwrap();
    assert!(e.to_string().contains("calibration.json"), "{e}");
}

#[test]
fn newer_format_version_is_unsupported() {
    let bytes = craft(false, |w| {
        let mut m = schema::recording_metadata(0);
        m.insert("format_version".into(), "2".into());
        w.write_metadata(&Metadata { name: "vfad.recording".into(), metadata: m }).unwrap();
    });
    let e = McapReader::from_bytes("v2.mcap", bytes).err().unwrap();
    assert_eq!(e.kind(), ErrorKind::Unsupported);
    assert!(e.to_string().contains("format_version 2"), "{e}");
}

#[test]
fn message_size_that_contradicts_channel_metadata_names_channel_and_message() {
    let bytes = craft(true, |w| {
        let depth = add_channel(w, StreamKind::Depth, &depth_spec(4, 2).to_metadata());
        w.write_to_known_channel(&message(depth, 0), &[0u8; 16]).unwrap();
        w.write_to_known_channel(&message(depth, 1), &[0u8; 16]).unwrap();
        w.write_to_known_channel(&message(depth, 2), &[0u8; 15]).unwrap();
    });
    let mut reader = McapReader::from_bytes("size.mcap", bytes).unwrap();
    assert!(reader.next_capture().unwrap().is_some());
    assert!(reader.next_capture().unwrap().is_some());
    let e = reader.next_capture().err().unwrap();
    assert_eq!(e.kind(), ErrorKind::BadData);
    let text = e.to_string();
    assert!(text.contains("size.mcap") && text.contains("/depth message 2") && text.contains("got 15"), "{text}");
    assert!(reader.next_capture().unwrap().is_none(), "nothing is read past bad bytes");
}

#[test]
fn imu_message_of_wrong_size_is_rejected() {
    let bytes = craft(true, |w| {
        let imu = add_channel(w, StreamKind::Imu, &BTreeMap::from([("fps".to_string(), "1666".to_string())]));
        w.write_to_known_channel(&message(imu, 0), &[0u8; 40]).unwrap();
    });
    let mut reader = McapReader::from_bytes("imu.mcap", bytes).unwrap();
    let e = reader.next_capture().err().unwrap();
    assert!(e.to_string().contains("/imu message 0") && e.to_string().contains("44 bytes"), "{e}");
}

#[test]
fn wrong_pixel_format_name_is_rejected_at_open() {
    for (kind, name) in [(StreamKind::Depth, "depth17"), (StreamKind::Depth, "mjpeg"), (StreamKind::Color, "depth16")] {
        let bytes = craft(true, |w| {
            let mut m = depth_spec(4, 2).to_metadata();
            m.insert("pixel_format".into(), name.into());
            let id = add_channel(w, kind, &m);
            w.write_to_known_channel(&message(id, 0), &[0u8; 16]).unwrap();
        });
        let e = McapReader::from_bytes("fmt.mcap", bytes).err().unwrap();
        let text = e.to_string();
        assert!(text.contains(schema::topic(kind)) && text.contains(&format!("pixel_format `{name}`")), "{text}");
    }
}

#[test]
fn missing_or_bad_channel_metadata_is_rejected() {
    for (key, value, expect) in [("width", "0", "width `0`"), ("height", "x", "height `x`"), ("fps", "-1", "fps `-1`")] {
        let bytes = craft(true, |w| {
            let mut m = depth_spec(4, 2).to_metadata();
            m.insert(key.into(), value.into());
            add_channel(w, StreamKind::Depth, &m);
        });
        let e = McapReader::from_bytes("meta.mcap", bytes).err().unwrap();
        assert!(e.to_string().contains("/depth") && e.to_string().contains(expect), "{e}");
    }
    let bytes = craft(true, |w| {
        let mut m = depth_spec(4, 2).to_metadata();
        m.remove("height");
        add_channel(w, StreamKind::Depth, &m);
    });
    let e = McapReader::from_bytes("meta.mcap", bytes).err().unwrap();
    assert!(e.to_string().contains("metadata `height` missing"), "{e}");
}

#[test]
fn wrong_schema_is_rejected() {
    let bytes = craft(true, |w| {
        let schema_id = w.add_schema("foxglove.RawImage", "jsonschema", b"{}").unwrap();
        w.add_channel(schema_id, "/depth", schema::ENCODING, &depth_spec(4, 2).to_metadata()).unwrap();
    });
    let e = McapReader::from_bytes("schema.mcap", bytes).err().unwrap();
    assert!(e.to_string().contains("foxglove.RawImage") && e.to_string().contains("vfad.Image.v1"), "{e}");
}

#[test]
fn unknown_topics_are_skipped() {
    let bytes = craft(true, |w| {
        let other = w.add_channel(0, "/debug/notes", "json", &BTreeMap::new()).unwrap();
        let depth = add_channel(w, StreamKind::Depth, &depth_spec(4, 2).to_metadata());
        w.write_to_known_channel(&message(other, 0), b"{}").unwrap();
        w.write_to_known_channel(&message(depth, 0), &[7u8; 16]).unwrap();
    });
    let mut reader = McapReader::from_bytes("extra.mcap", bytes).unwrap();
    let got = read_all(&mut reader).unwrap();
    assert_eq!(got.len(), 1);
    assert_eq!(got[0].depth.as_ref().map(|d| d.data.clone()), Some(vec![7u8; 16]));
}

#[test]
fn out_of_order_and_doubled_captures_are_rejected() {
    let bytes = craft(true, |w| {
        let depth = add_channel(w, StreamKind::Depth, &depth_spec(4, 2).to_metadata());
        for sequence in [0, 2, 1] {
            w.write_to_known_channel(&message(depth, sequence), &[0u8; 16]).unwrap();
        }
    });
    let mut reader = McapReader::from_bytes("order.mcap", bytes).unwrap();
    reader.next_capture().unwrap();
    let e = reader.next_capture().err().unwrap();
    assert!(e.to_string().contains("capture 1") && e.to_string().contains("after capture 2"), "{e}");

    let bytes = craft(true, |w| {
        let depth = add_channel(w, StreamKind::Depth, &depth_spec(4, 2).to_metadata());
        w.write_to_known_channel(&message(depth, 0), &[0u8; 16]).unwrap();
        w.write_to_known_channel(&message(depth, 0), &[0u8; 16]).unwrap();
    });
    let mut reader = McapReader::from_bytes("double.mcap", bytes).unwrap();
    let e = reader.next_capture().err().unwrap();
    assert!(e.to_string().contains("capture 0 has two depth images"), "{e}");
}

#[test]
fn writer_rejects_images_the_reader_would_reject() {
    let mut writer = CaptureWriter::new(Cursor::new(Vec::new()), &device_info(4, 2), &calibration(None), DEFAULT_ZSTD_LEVEL).unwrap();
    let ts = Timestamp::default();
    let short = Capture { depth: Some(Image { format: PixelFormat::Depth16, width: 4, height: 2, data: vec![0; 15], timestamp: ts }), ..Capture::default() };
    let e = writer.write_capture(&short).err().unwrap();
    assert_eq!(e.kind(), ErrorKind::InvalidArgument);
    assert!(e.to_string().contains("capture 0") && e.to_string().contains("must be 16 bytes, got 15"), "{e}");

    let ir_on_depth = Capture { depth: Some(Image::new(PixelFormat::Ir16, 4, 2, vec![0; 16], ts).unwrap()), ..Capture::default() };
    assert_eq!(writer.write_capture(&ir_on_depth).err().unwrap().kind(), ErrorKind::InvalidArgument);

    let good = Capture { depth: Some(Image::new(PixelFormat::Depth16, 4, 2, vec![0; 16], ts).unwrap()), ..Capture::default() };
    writer.write_capture(&good).unwrap();
    let resized = Capture { depth: Some(Image::new(PixelFormat::Depth16, 2, 2, vec![0; 8], ts).unwrap()), ..Capture::default() };
    let e = writer.write_capture(&resized).err().unwrap();
    assert!(e.to_string().contains("differs from the stream's earlier images"), "{e}");
}

// ---------------------------------------------------------------- real bytes

use vfa_backend::testing::shared_data;

/// Finds `needle` in `haystack`.
fn find(haystack: &[u8], needle: &[u8], from: usize) -> Option<usize> {
    haystack.get(from..)?.windows(needle.len()).position(|w| w == needle).map(|p| p + from)
}

#[test]
fn shared_data_real_k4a_frames_round_trip_and_depth_compresses() {
    let Some(mkv) = shared_data("k4a/pyk4a-recording/recording.mkv") else { return };
    let Some(json) = shared_data("k4a/pyk4a-recording/calibration.json") else { return };
    let mkv = std::fs::read(mkv).unwrap();
    let factory = std::fs::read_to_string(json).unwrap();
    // data.md §1.1–1.2: the colour block is a 217,095-byte JPEG (FF D8 FF DB … FF D9); the depth and IR
    // SimpleBlocks follow, each a 4-byte block header (track 0x82/0x83, timecode 0, flags 0x80) and
    // 737,280 bytes of big-endian u16.
    let jpeg_start = find(&mkv, &[0xFF, 0xD8, 0xFF, 0xDB], 0).unwrap();
    let jpeg = &mkv[jpeg_start..jpeg_start + 217_095];
    assert_eq!(&jpeg[jpeg.len() - 2..], &[0xFF, 0xD9]);
    let plane = |track: u8, from: usize| {
        let at = find(&mkv, &[track, 0x00, 0x00, 0x80], from).unwrap() + 4;
        let values: Vec<u16> = mkv[at..at + 737_280].chunks_exact(2).map(|b| u16::from_be_bytes([b[0], b[1]])).collect();
        (values, at + 737_280)
    };
    let (depth_mm, after_depth) = plane(0x82, jpeg_start + jpeg.len());
    let (ir, _) = plane(0x83, after_depth);
    assert_eq!(depth_mm[288 * 640 + 320], 1939, "data.md: depth at (320, 288)");
    assert_eq!(ir[288 * 640 + 320], 399, "data.md: IR at (320, 288)");

    let ts = Timestamp { device_ns: 463_945_000, host_ns: 0 };
    let capture = Capture {
        color: Some(Image::new(PixelFormat::Mjpeg, 1280, 720, jpeg.to_vec(), ts).unwrap()),
        depth: Some(Image::from_u16(PixelFormat::Depth16, 640, 576, &depth_mm, ts).unwrap()),
        ir: Some(Image::from_u16(PixelFormat::Ir16, 640, 576, &ir, ts).unwrap()),
        imu: vec![ImuSample {
            temperature_c: f32::NAN,
            accel_m_per_s2: [-2.888_193, -0.193_805, -9.437_137],
            accel_timestamp_ns: 336_277_000,
            gyro_rad_per_s: [-0.001_014_6, -0.001_947_8, 0.006_023_5],
            gyro_timestamp_ns: 336_277_000,
        }],
    };
    let want = vec![capture; 4];
    let bytes = record(&want, &device_info(640, 576), &calibration(Some(&factory)), super::CHUNK_TARGET_BYTES);
    let mut reader = McapReader::from_bytes("real.mcap", bytes.clone()).unwrap();
    assert_eq!(reader.calibration().factory_json.as_deref(), Some(factory.as_str()));
    assert_identical(&read_all(&mut reader).unwrap(), &want);

    let raw: usize = want.len() * (217_095 + 2 * 737_280 + 44) + factory.len();
    let ratio = bytes.len() as f64 / raw as f64;
    println!("4 real k4a captures: {raw} payload bytes -> {} file bytes ({:.1} %)", bytes.len(), 100.0 * ratio);
    assert!(ratio < 0.9, "zstd must shrink depth and IR: {:.1} %", 100.0 * ratio);

    // Depth alone: the file grows by this much per real depth frame.
    let depth_only = Capture { depth: want[0].depth.clone(), ..Capture::default() };
    let empty = record(&[], &device_info(640, 576), &calibration(None), super::CHUNK_TARGET_BYTES).len();
    let one = record(&[depth_only], &device_info(640, 576), &calibration(None), super::CHUNK_TARGET_BYTES).len();
    let depth_ratio = (one - empty) as f64 / 737_280.0;
    println!("one real depth frame: 737280 bytes -> {} bytes in the file ({:.1} %)", one - empty, 100.0 * depth_ratio);
    assert!(depth_ratio < 0.7, "zstd must shrink real depth: {:.1} %", 100.0 * depth_ratio);
}
