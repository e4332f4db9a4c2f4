//! Reader tests: synthetic recordings built with a tiny EBML writer, and damage done to the real one.
#![allow(clippy::unwrap_used)] // tests may abort

use vfa_backend::{ErrorKind, ImuSample, PixelFormat};

use super::segment::id;
use super::MkvReader;
use crate::source::RecordingReader;

// ---------------------------------------------------------------------------------------------------
// A minimal EBML/Matroska writer, just enough for k4arecorder-shaped files.

fn id_bytes(el_id: u32) -> Vec<u8> {
    let b = el_id.to_be_bytes();
    let skip = b.iter().position(|x| *x != 0).unwrap_or(3);
    b[skip..].to_vec()
}

/// An element with an 8-byte size field, as libmatroska writes many of them.
fn el(el_id: u32, body: &[u8]) -> Vec<u8> {
    let mut out = id_bytes(el_id);
    out.push(0x01);
    out.extend_from_slice(&(body.len() as u64).to_be_bytes()[1..]);
    out.extend_from_slice(body);
    out
}

fn unknown_size_el(el_id: u32, body: &[u8]) -> Vec<u8> {
    let mut out = id_bytes(el_id);
    out.push(0xFF);
    out.extend_from_slice(body);
    out
}

fn master(el_id: u32, children: &[Vec<u8>]) -> Vec<u8> {
    el(el_id, &children.concat())
}

fn uint(el_id: u32, v: u64) -> Vec<u8> {
    let b = v.to_be_bytes();
    let skip = b.iter().position(|x| *x != 0).unwrap_or(7);
    el(el_id, &b[skip..])
}

fn text(el_id: u32, s: &str) -> Vec<u8> {
    el(el_id, s.as_bytes())
}

fn bitmapinfoheader(
    width: u32,
    height: u32,
    bit_count: u16,
    fourcc: &[u8; 4],
    size_image: u32,
) -> Vec<u8> {
    let mut b = Vec::with_capacity(40);
    b.extend(40u32.to_le_bytes());
    b.extend(width.to_le_bytes());
    b.extend(height.to_le_bytes());
    b.extend(1u16.to_le_bytes());
    b.extend(bit_count.to_le_bytes());
    b.extend(fourcc);
    b.extend(size_image.to_le_bytes());
    b.extend([0u8; 16]);
    b
}

const COLOR_UID: u64 = 101;
const DEPTH_UID: u64 = 102;
const IR_UID: u64 = 103;
const IMU_UID: u64 = 104;
const CALIBRATION_UID: u64 = 7;
/// NFOV_2X2BINNED: small enough to write many test files.
const DEPTH_W: u32 = 320;
const DEPTH_H: u32 = 288;
const FRAME_PERIOD_NS: u64 = 200_000_000;

#[derive(Clone, Copy)]
enum Lacing {
    None,
    Xiph,
    Ebml,
    Fixed,
}

fn simple_block(track: u8, relative_ticks: i16, payload: &[u8]) -> Vec<u8> {
    let mut body = vec![0x80 | track];
    body.extend(relative_ticks.to_be_bytes());
    body.push(0x80);
    body.extend_from_slice(payload);
    el(id::SIMPLE_BLOCK, &body)
}

fn block_group(track: u8, relative_ticks: i16, frames: &[Vec<u8>], lacing: Lacing) -> Vec<u8> {
    let mut body = vec![0x80 | track];
    body.extend(relative_ticks.to_be_bytes());
    let n = frames.len();
    match lacing {
        Lacing::None => {
            assert_eq!(n, 1);
            body.push(0x00);
        }
        Lacing::Xiph => {
            body.extend([0x02, (n - 1) as u8]);
            for f in &frames[..n - 1] {
                let mut size = f.len();
                while size >= 255 {
                    body.push(255);
                    size -= 255;
                }
                body.push(size as u8);
            }
        }
        Lacing::Ebml => {
            body.extend([0x06, (n - 1) as u8]);
            // Sizes as 2-byte vints: first unsigned, then signed differences (bias 8191).
            body.extend((0x4000u16 | frames[0].len() as u16).to_be_bytes());
            for w in frames[..n - 1].windows(2) {
                let diff = w[1].len() as i32 - w[0].len() as i32;
                body.extend((0x4000u16 | (diff + 8191) as u16).to_be_bytes());
            }
        }
        Lacing::Fixed => body.extend([0x04, (n - 1) as u8]),
    }
    for f in frames {
        body.extend_from_slice(f);
    }
    master(id::BLOCK_GROUP, &[el(id::BLOCK, &body), uint(0x9B, 1)])
}

fn cluster(timecode_ticks: u64, blocks: &[Vec<u8>], unknown_size: bool) -> Vec<u8> {
    // CRC-32 and Void first, as k4arecorder writes them: the reader must skip both.
    let mut body = el(id::CRC32, &[1, 2, 3, 4]);
    body.extend(uint(id::TIMECODE, timecode_ticks));
    body.extend(el(id::VOID, &[0; 3]));
    body.extend(blocks.concat());
    if unknown_size {
        unknown_size_el(id::CLUSTER, &body)
    } else {
        el(id::CLUSTER, &body)
    }
}

fn imu_bytes(timestamp_ns: u64, accel_x: f32) -> Vec<u8> {
    ImuSample {
        temperature_c: f32::NAN,
        accel_m_per_s2: [accel_x, 0.5, -9.8],
        accel_timestamp_ns: timestamp_ns,
        gyro_rad_per_s: [0.01, 0.02, 0.03],
        gyro_timestamp_ns: timestamp_ns,
    }
    .to_k4a_bytes()
    .to_vec()
}

/// Depth/IR payload, big-endian like the real files: pixel (x, y) = base + x + y (mod 2^16).
fn b16g_payload(base: u16) -> Vec<u8> {
    let mut out = Vec::with_capacity((DEPTH_W * DEPTH_H * 2) as usize);
    for y in 0..DEPTH_H {
        for x in 0..DEPTH_W {
            out.extend(base.wrapping_add((x + y) as u16).to_be_bytes());
        }
    }
    out
}

struct Synth {
    color_fourcc: [u8; 4],
    depth_fourcc: [u8; 4],
    with_calibration: bool,
    with_k4a_tags: bool,
    start_offset_ns: u64,
    calibration_json: Vec<u8>,
    clusters: Vec<Vec<u8>>,
}

impl Synth {
    fn new(calibration_json: Vec<u8>) -> Synth {
        Synth {
            color_fourcc: *b"MJPG",
            depth_fourcc: *b"b16g",
            with_calibration: true,
            with_k4a_tags: true,
            start_offset_ns: 1_000_000_000,
            calibration_json,
            clusters: Vec::new(),
        }
    }

    fn build(&self) -> Vec<u8> {
        let header = master(
            id::EBML,
            &[
                uint(0x4286, 1),
                uint(0x42F7, 1),
                uint(0x42F2, 4),
                uint(0x42F3, 8),
                text(id::DOC_TYPE, "matroska"),
            ],
        );
        let info = master(
            id::INFO,
            &[
                uint(id::TIMECODE_SCALE, 1000),
                text(id::MUXING_APP, "test-mux"),
                text(id::WRITING_APP, "k4arecord-test"),
            ],
        );
        let video_track = |number: u64, uid: u64, name: &str, w: u32, h: u32, private: Vec<u8>| {
            master(
                id::TRACK_ENTRY,
                &[
                    uint(id::TRACK_NUMBER, number),
                    uint(id::TRACK_UID, uid),
                    uint(id::TRACK_TYPE, 1),
                    text(id::CODEC_ID, "V_MS/VFW/FOURCC"),
                    text(id::NAME, name),
                    el(id::CODEC_PRIVATE, &private),
                    uint(id::DEFAULT_DURATION, FRAME_PERIOD_NS),
                    master(
                        id::VIDEO,
                        &[
                            uint(id::PIXEL_WIDTH, u64::from(w)),
                            uint(id::PIXEL_HEIGHT, u64::from(h)),
                        ],
                    ),
                ],
            )
        };
        let depth_private = || {
            bitmapinfoheader(
                DEPTH_W,
                DEPTH_H,
                16,
                &self.depth_fourcc,
                DEPTH_W * DEPTH_H * 2,
            )
        };
        let tracks = master(
            id::TRACKS,
            &[
                video_track(
                    1,
                    COLOR_UID,
                    "COLOR",
                    1280,
                    720,
                    bitmapinfoheader(1280, 720, 24, &self.color_fourcc, 0),
                ),
                video_track(2, DEPTH_UID, "DEPTH", DEPTH_W, DEPTH_H, depth_private()),
                video_track(3, IR_UID, "IR", DEPTH_W, DEPTH_H, depth_private()),
                master(
                    id::TRACK_ENTRY,
                    &[
                        uint(id::TRACK_NUMBER, 4),
                        uint(id::TRACK_UID, IMU_UID),
                        uint(id::TRACK_TYPE, 17),
                        text(id::CODEC_ID, "S_K4A/IMU"),
                        text(id::NAME, "IMU"),
                    ],
                ),
            ],
        );
        let attachments = master(
            id::ATTACHMENTS,
            &[master(
                id::ATTACHED_FILE,
                &[
                    text(id::FILE_NAME, "calibration.json"),
                    text(id::FILE_MIME_TYPE, "application/octet-stream"),
                    el(id::FILE_DATA, &self.calibration_json),
                    uint(id::FILE_UID, CALIBRATION_UID),
                ],
            )],
        );
        let track_tag = |uid: u64, name: &str, value: &str| {
            master(
                id::TAG,
                &[
                    master(
                        id::TARGETS,
                        &[text(id::TARGET_TYPE, "TRACK"), uint(id::TAG_TRACK_UID, uid)],
                    ),
                    master(
                        id::SIMPLE_TAG,
                        &[text(id::TAG_NAME, name), text(id::TAG_STRING, value)],
                    ),
                ],
            )
        };
        let segment_tag = |name: &str, value: &str| {
            master(
                id::TAG,
                &[
                    master(id::TARGETS, &[]),
                    master(
                        id::SIMPLE_TAG,
                        &[text(id::TAG_NAME, name), text(id::TAG_STRING, value)],
                    ),
                ],
            )
        };
        let mut tags = vec![el(id::CRC32, &[0; 4])];
        if self.with_k4a_tags {
            tags.extend([
                track_tag(COLOR_UID, "K4A_COLOR_TRACK", &COLOR_UID.to_string()),
                track_tag(COLOR_UID, "K4A_COLOR_MODE", "MJPG_720P"),
                track_tag(DEPTH_UID, "K4A_DEPTH_TRACK", &DEPTH_UID.to_string()),
                track_tag(DEPTH_UID, "K4A_DEPTH_MODE", "NFOV_2X2BINNED"),
                track_tag(IR_UID, "K4A_IR_TRACK", &IR_UID.to_string()),
                track_tag(IR_UID, "K4A_IR_MODE", "ACTIVE"),
                track_tag(IMU_UID, "K4A_IMU_TRACK", &IMU_UID.to_string()),
                segment_tag("K4A_DEPTH_DELAY_NS", "0"),
                segment_tag("K4A_DEVICE_SERIAL_NUMBER", "SYNTH0001"),
                segment_tag("K4A_START_OFFSET_NS", &self.start_offset_ns.to_string()),
                master(
                    id::TAG,
                    &[
                        master(
                            id::TARGETS,
                            &[
                                text(id::TARGET_TYPE, "ATTACHMENT"),
                                uint(id::TAG_ATTACHMENT_UID, CALIBRATION_UID),
                            ],
                        ),
                        master(
                            id::SIMPLE_TAG,
                            &[
                                text(id::TAG_NAME, "K4A_CALIBRATION_FILE"),
                                text(id::TAG_STRING, "calibration.json"),
                            ],
                        ),
                    ],
                ),
            ]);
        } else {
            tags.push(segment_tag("ENCODER", "someone else"));
        }
        let mut segment_children = vec![el(id::VOID, &[0; 16]), info, tracks];
        if self.with_calibration {
            segment_children.push(attachments);
        }
        segment_children.push(master(id::TAGS, &tags));
        segment_children.extend(self.clusters.iter().cloned());
        let mut file = header;
        file.extend(master(id::SEGMENT, &segment_children));
        file
    }
}

fn open_err(bytes: Vec<u8>) -> vfa_backend::BackendError {
    MkvReader::from_bytes("synthetic.mkv", bytes).expect_err("must not open")
}

// ---------------------------------------------------------------------------------------------------
// Rejections that need no calibration JSON (they happen before it is parsed).

#[test]
fn garbage_is_not_mine_and_empty_is_bad_data() {
    let err = open_err(b"PK\x03\x04 this is a zip, not matroska".to_vec());
    assert_eq!(err.kind(), ErrorKind::NotMine, "{err}");
    assert!(err.to_string().contains("at byte 0"), "{err}");
    let err = open_err(Vec::new());
    assert_eq!(err.kind(), ErrorKind::BadData);
    assert!(
        err.to_string().contains("at byte 0: file is empty"),
        "{err}"
    );
    // A 2-byte prefix of the EBML magic is a cut-off Matroska file, not someone else's.
    let err = open_err(vec![0x1A, 0x45]);
    assert_eq!(err.kind(), ErrorKind::BadData, "{err}");
}

#[test]
fn other_doc_types_and_plain_matroska_are_not_mine() {
    let mut webm = master(id::EBML, &[text(id::DOC_TYPE, "webm")]);
    webm.extend(master(id::SEGMENT, &[]));
    let err = open_err(webm);
    assert_eq!(err.kind(), ErrorKind::NotMine);
    assert!(err.to_string().contains("DocType \"webm\""), "{err}");
    // Matroska, but no K4A tags and no Azure Kinect track names.
    let mut plain = master(id::EBML, &[text(id::DOC_TYPE, "matroska")]);
    plain.extend(master(
        id::SEGMENT,
        &[master(
            id::TRACKS,
            &[master(
                id::TRACK_ENTRY,
                &[
                    uint(id::TRACK_NUMBER, 1),
                    text(id::NAME, "Video"),
                    text(id::CODEC_ID, "V_VP9"),
                ],
            )],
        )],
    ));
    let err = open_err(plain);
    assert_eq!(err.kind(), ErrorKind::NotMine, "{err}");
    let mut synth = Synth::new(b"{}".to_vec());
    synth.with_k4a_tags = false;
    // Track names COLOR/DEPTH/IR/IMU still mark it as k4arecorder's: it fails later, on the missing modes.
    assert_ne!(open_err(synth.build()).kind(), ErrorKind::NotMine);
}

#[test]
fn unknown_colour_fourcc_is_unsupported_and_named() {
    let mut synth = Synth::new(b"{}".to_vec());
    synth.color_fourcc = *b"H264";
    let err = open_err(synth.build());
    assert_eq!(err.kind(), ErrorKind::Unsupported, "{err}");
    let msg = err.to_string();
    assert!(
        msg.contains("track 1 (COLOR)") && msg.contains("\"H264\"") && msg.contains("at byte "),
        "{msg}"
    );
    let mut synth = Synth::new(b"{}".to_vec());
    synth.depth_fourcc = *b"Y16 ";
    let err = open_err(synth.build());
    assert_eq!(err.kind(), ErrorKind::Unsupported, "{err}");
    assert!(
        err.to_string().contains("track 2 (DEPTH)") && err.to_string().contains("b16g"),
        "{err}"
    );
}

#[test]
fn missing_calibration_attachment_is_bad_data() {
    let mut synth = Synth::new(b"{}".to_vec());
    synth.with_calibration = false;
    let err = open_err(synth.build());
    assert_eq!(err.kind(), ErrorKind::BadData);
    assert!(
        err.to_string()
            .contains("no calibration.json attachment (K4A_CALIBRATION_FILE)"),
        "{err}"
    );
}

#[test]
fn invalid_calibration_json_names_the_attachment_offset() {
    let err = open_err(Synth::new(b"{ not json".to_vec()).build());
    assert_eq!(err.kind(), ErrorKind::BadData);
    assert!(
        err.to_string()
            .contains("calibration attachment (10 bytes)")
            && err.to_string().contains("at byte "),
        "{err}"
    );
}

// ---------------------------------------------------------------------------------------------------
// Shared data: the real calibration JSON for synthetic files, and the real recording itself.

/// Reads a file of the real pyk4a recording folder, or `None` (skip) when the shared data is absent
/// (see `vfa_backend::testing`).
fn shared_data(file: &str) -> Option<Vec<u8>> {
    vfa_backend::testing::shared_data_bytes(&format!("k4a/pyk4a-recording/{file}"))
}

/// A synthetic 3-capture recording exercising every block form; see the expectations in the test.
fn synthetic_recording(calibration_json: Vec<u8>) -> Vec<u8> {
    let mut synth = Synth::new(calibration_json);
    let jpeg = |tag: u8| vec![0xFF, 0xD8, tag, 0xFF, 0xD9];
    let s = 1_000_000_000u64; // start offset: device ns of block time 0
    synth.clusters = vec![
        // Cluster at 0 µs: a Xiph-laced IMU block of 3 samples, then the three images.
        cluster(
            0,
            &[
                block_group(
                    4,
                    0,
                    &[
                        imu_bytes(s, 1.0),
                        imu_bytes(s + 1_000_000, 2.0),
                        imu_bytes(s + 2_000_000, 3.0),
                    ],
                    Lacing::Xiph,
                ),
                simple_block(1, 0, &jpeg(1)),
                simple_block(2, 0, &b16g_payload(1000)),
                simple_block(3, 0, &b16g_payload(50)),
            ],
            false,
        ),
        // Unknown-size cluster at 200,000 µs: EBML-laced IMU before (negative relative time), depth 1 µs
        // late, a custom track 9 block to ignore, fixed-laced IMU straddling the capture time.
        cluster(
            200_000,
            &[
                block_group(
                    4,
                    -10_000,
                    &[
                        imu_bytes(s + 190_000_000, 4.0),
                        imu_bytes(s + 195_000_000, 5.0),
                    ],
                    Lacing::Ebml,
                ),
                simple_block(1, 0, &jpeg(2)),
                simple_block(2, 1, &b16g_payload(2000)),
                simple_block(9, 0, b"custom"),
                simple_block(3, 0, &b16g_payload(60)),
                block_group(
                    4,
                    1000,
                    &[
                        imu_bytes(s + 200_000_000, 6.0),
                        imu_bytes(s + 250_000_000, 7.0),
                    ],
                    Lacing::Fixed,
                ),
            ],
            true,
        ),
        // Cluster at 400,000 µs: colour only (depth and IR dropped), then one unlaced IMU sample after it.
        cluster(
            400_000,
            &[
                simple_block(1, 0, &jpeg(3)),
                block_group(4, 20_000, &[imu_bytes(s + 420_000_000, 8.0)], Lacing::None),
            ],
            false,
        ),
    ];
    synth.build()
}

#[test]
fn synthetic_shared_data_recording_regroups_every_block_form() {
    let Some(json) = shared_data("calibration.json") else {
        return;
    };
    let mut reader = MkvReader::from_bytes("synthetic.mkv", synthetic_recording(json)).unwrap();
    assert_eq!(reader.info().serial, "SYNTH0001");
    assert_eq!(reader.info().properties["depth_mode"], "NFOV_2X2BINNED");
    assert_eq!(reader.info().properties["fps"], "5");
    assert_eq!(reader.calibration().depth.intrinsics.width, DEPTH_W);

    let mut captures = Vec::new();
    while let Some(c) = reader.next_capture().unwrap() {
        captures.push(c);
    }
    assert_eq!(captures.len(), 4);
    let ts = |img: &Option<vfa_backend::Image>| img.as_ref().map(|i| i.timestamp.device_ns);
    let accel_x = |c: &vfa_backend::Capture| {
        c.imu
            .iter()
            .map(|s| s.accel_m_per_s2[0])
            .collect::<Vec<_>>()
    };

    let c = &captures[0];
    assert_eq!(
        (ts(&c.color), ts(&c.depth), ts(&c.ir)),
        (
            Some(1_000_000_000),
            Some(1_000_000_000),
            Some(1_000_000_000)
        )
    );
    // Only the sample at the capture time belongs to it; the later two wait for the next capture.
    assert_eq!(accel_x(c), vec![1.0]);
    let color = c.color.as_ref().unwrap();
    assert_eq!(
        (
            color.format,
            color.width,
            color.height,
            color.data.as_slice()
        ),
        (
            PixelFormat::Mjpeg,
            1280,
            720,
            &[0xFF, 0xD8, 1, 0xFF, 0xD9][..]
        )
    );
    let depth = c.depth.as_ref().unwrap();
    assert_eq!(depth.format, PixelFormat::Depth16);
    assert_eq!(depth.u16_at(0, 0), Some(1000));
    assert_eq!(depth.u16_at(300, 7), Some(1307));
    assert_eq!(c.ir.as_ref().unwrap().u16_at(5, 6), Some(61));
    assert_eq!(c.ir.as_ref().unwrap().format, PixelFormat::Ir16);

    let c = &captures[1];
    assert_eq!(
        (ts(&c.color), ts(&c.depth), ts(&c.ir)),
        (
            Some(1_200_000_000),
            Some(1_200_001_000),
            Some(1_200_000_000)
        )
    );
    assert_eq!(c.depth.as_ref().unwrap().u16_at(1, 1), Some(2002));
    // ≤ 1.200001 s: the two left over, both EBML-laced ones, and the first fixed-laced one.
    assert_eq!(accel_x(c), vec![2.0, 3.0, 4.0, 5.0, 6.0]);

    let c = &captures[2];
    assert_eq!(
        (ts(&c.color), c.depth.is_none(), c.ir.is_none()),
        (Some(1_400_000_000), true, true)
    );
    assert_eq!(c.color.as_ref().unwrap().data[2], 3);
    assert_eq!(accel_x(c), vec![7.0]);

    let c = &captures[3];
    assert!(c.color.is_none() && c.depth.is_none() && c.ir.is_none());
    assert_eq!(accel_x(c), vec![8.0]);
    assert_eq!(c.imu[0].accel_timestamp_ns, 1_420_000_000);

    reader.rewind().unwrap();
    let mut again = Vec::new();
    while let Some(c) = reader.next_capture().unwrap() {
        again.push(c);
    }
    assert_eq!(
        format!("{again:?}"),
        format!("{captures:?}"),
        "rewind must replay identically"
    );
}

#[test]
fn synthetic_shared_data_wrong_depth_payload_size_names_the_offset() {
    let Some(json) = shared_data("calibration.json") else {
        return;
    };
    let mut synth = Synth::new(json);
    synth.clusters = vec![cluster(0, &[simple_block(2, 0, &[0u8; 100])], false)];
    let mut reader = MkvReader::from_bytes("short.mkv", synth.build()).unwrap();
    let err = reader.next_capture().unwrap_err();
    assert_eq!(err.kind(), ErrorKind::BadData);
    assert!(
        err.to_string()
            .contains("DEPTH image of 100 bytes, expected 320·288·2 = 184320"),
        "{err}"
    );
    assert!(err.to_string().starts_with("short.mkv: at byte "), "{err}");
}

/// Opens and reads everything; Ok, or an error that names a byte offset. Panics propagate (fail the test).
fn open_and_read_all(bytes: Vec<u8>) -> Result<usize, String> {
    let mut reader = MkvReader::from_bytes("damaged.mkv", bytes).map_err(|e| e.to_string())?;
    let mut n = 0;
    loop {
        match reader.next_capture() {
            Ok(Some(_)) => n += 1,
            Ok(None) => return Ok(n),
            Err(e) => return Err(e.to_string()),
        }
    }
}

fn assert_ok_or_located(result: Result<usize, String>, what: &str) {
    if let Err(msg) = result {
        assert!(
            msg.contains("at byte "),
            "{what}: error without an offset: {msg}"
        );
    }
}

/// Offsets over the header region (everything before the first Cluster, at 7481) and spread over the file.
fn damage_offsets(len: usize, header_step: usize) -> Vec<usize> {
    let mut offsets: Vec<usize> = (0..7600).step_by(header_step).collect();
    offsets.extend((0..200).map(|i| i * len / 200 + i % 7));
    offsets.retain(|o| *o < len);
    offsets
}

#[test]
fn real_recording_truncated_anywhere_shared_data() {
    let Some(file) = shared_data("recording.mkv") else {
        return;
    };
    let mut ok = 0;
    let mut located = 0;
    for cut in damage_offsets(file.len(), 997).into_iter().chain([
        1,
        4,
        40,
        52,
        1338,
        7481,
        7546,
        7560,
        file.len() - 1,
    ]) {
        let result = open_and_read_all(file[..cut].to_vec());
        if result.is_ok() {
            ok += 1;
        } else {
            located += 1;
        }
        assert_ok_or_located(result, &format!("truncated at {cut}"));
    }
    // Cut inside the first cluster's data nothing is complete; a cut before the end is always an error.
    assert!(located > 200, "{ok} ok, {located} errors");
    // The complete file still reads.
    assert_eq!(open_and_read_all(file.clone()), Ok(1));
}

#[test]
fn real_recording_with_flipped_bytes_shared_data() {
    let Some(file) = shared_data("recording.mkv") else {
        return;
    };
    // Every byte of the EBML header, SeekHead, Info and Tracks, then every 7th through Tags.
    let mut offsets: Vec<usize> = (0..1700).collect();
    offsets.extend((1700..7600).step_by(7));
    offsets.extend(damage_offsets(file.len(), 7600));
    for at in offsets {
        let mut bytes = file.clone();
        bytes[at] ^= 0xFF;
        assert_ok_or_located(open_and_read_all(bytes), &format!("byte {at} flipped"));
    }
}

#[test]
fn real_recording_with_ff_runs_shared_data() {
    let Some(file) = shared_data("recording.mkv") else {
        return;
    };
    for at in damage_offsets(file.len(), 47) {
        for run in [1usize, 4, 9] {
            let mut bytes = file.clone();
            let end = (at + run).min(bytes.len());
            bytes[at..end].fill(0xFF);
            assert_ok_or_located(open_and_read_all(bytes), &format!("0xFF x{run} at {at}"));
        }
    }
}

#[test]
fn real_recording_without_attachments_id_shared_data() {
    let Some(mut file) = shared_data("recording.mkv") else {
        return;
    };
    // The Attachments element (1941A469) sits at byte 1692; a different 4-byte id makes it an unknown element.
    assert_eq!(&file[1692..1696], &[0x19, 0x41, 0xA4, 0x69]);
    file[1695] = 0x6A;
    let err = open_err(file);
    assert_eq!(err.kind(), ErrorKind::BadData);
    assert!(
        err.to_string()
            .contains("no calibration.json attachment (K4A_CALIBRATION_FILE)"),
        "{err}"
    );
}

#[test]
fn real_recording_truncated_mid_image_names_the_cluster_shared_data() {
    let Some(file) = shared_data("recording.mkv") else {
        return;
    };
    // Cut inside the colour block of cluster 2 (at 7546): the Segment is clamped, the Cluster overruns.
    let err = open_and_read_all(file[..100_000].to_vec()).unwrap_err();
    assert!(err.contains("at byte 7546: element 0x1F43B675"), "{err}");
}
