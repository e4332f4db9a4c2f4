//! The real pyk4a k4arecorder recording read through the public `MkvReader` API, against the values
//! pyk4a's own playback tests and ../shared/notes/data.md §1 state.
#![allow(clippy::unwrap_used)] // tests may abort

use std::path::PathBuf;

use vfa_backend::{PixelFormat, StreamKind};
use vfa_replay::mkv::MkvReader;
use vfa_replay::RecordingReader;

/// The real recording's path, or `None` (skip) when shared data is absent (see `vfa_backend::testing`).
fn shared_data_recording() -> Option<PathBuf> {
    vfa_backend::testing::shared_data("k4a/pyk4a-recording/recording.mkv")
}

fn close(actual: f32, expected: f32, tolerance: f32) -> bool {
    (actual - expected).abs() <= tolerance
}

#[test]
fn shared_data_recording_device_info_and_calibration() {
    let Some(path) = shared_data_recording() else {
        return;
    };
    let reader = MkvReader::open(&path).unwrap();
    let info = reader.info();
    assert_eq!(info.backend, "replay");
    assert_eq!(info.name, "recording.mkv");
    assert_eq!(info.serial, "001514394512");
    assert_eq!(
        info.firmware.get("color").map(String::as_str),
        Some("1.6.110")
    );
    assert_eq!(
        info.firmware.get("depth").map(String::as_str),
        Some("1.6.79")
    );
    let p = &info.properties;
    assert_eq!(p["container"], "k4arecorder-mkv");
    assert_eq!(p["depth_mode"], "NFOV_UNBINNED");
    assert_eq!(p["color_mode"], "MJPG_720P");
    assert_eq!(p["wired_sync_mode"], "STANDALONE");
    assert_eq!(p["start_offset_ns"], "336277000");
    assert_eq!(p["depth_delay_ns"], "0");
    assert_eq!(p["fps"], "5");
    // Info Duration 463945 ticks × TimecodeScale 1000 ns.
    assert_eq!(p["duration_ns"], "463945000");
    assert_eq!(p["writing_app"], "k4arecord-1.4.1");

    let color = info.stream(StreamKind::Color).unwrap();
    assert_eq!(
        (color.format, color.width, color.height, color.fps),
        (Some(PixelFormat::Mjpeg), 1280, 720, 5.0)
    );
    let depth = info.stream(StreamKind::Depth).unwrap();
    assert_eq!(
        (depth.format, depth.width, depth.height, depth.fps),
        (Some(PixelFormat::Depth16), 640, 576, 5.0)
    );
    let ir = info.stream(StreamKind::Ir).unwrap();
    assert_eq!(
        (ir.format, ir.width, ir.height),
        (Some(PixelFormat::Ir16), 640, 576)
    );
    assert!(info.stream(StreamKind::Imu).is_some());

    // Derived NFOV_UNBINNED intrinsics (data.md §1.3): fx 504.6076, fy 504.7325, cx 332.7811, cy 348.8297.
    let cal = reader.calibration();
    let k = &cal.depth.intrinsics;
    assert_eq!((k.width, k.height), (640, 576));
    assert!(
        close(k.fx, 504.6076, 1e-3) && close(k.fy, 504.7325, 1e-3),
        "{k:?}"
    );
    assert!(
        close(k.cx, 332.7811, 1e-3) && close(k.cy, 348.8297, 1e-3),
        "{k:?}"
    );
    assert!(
        close(cal.color.intrinsics.fx, 611.7953, 1e-3),
        "{:?}",
        cal.color.intrinsics
    );
    // The attachment is the compact 3,900-byte JSON, kept verbatim.
    assert_eq!(cal.factory_json.as_ref().map(String::len), Some(3900));
    assert_eq!(reader.capture_count(), None);
}

#[test]
fn shared_data_recording_has_one_capture_with_known_pixels() {
    let Some(path) = shared_data_recording() else {
        return;
    };
    let mut reader = MkvReader::open(&path).unwrap();
    let capture = reader.next_capture().unwrap().expect("one capture");
    assert!(
        reader.next_capture().unwrap().is_none(),
        "exactly one capture"
    );

    // 463945 µs cluster time + 336277 µs start offset.
    let color = capture.color.as_ref().unwrap();
    assert_eq!(
        (color.format, color.width, color.height),
        (PixelFormat::Mjpeg, 1280, 720)
    );
    assert_eq!(color.data.len(), 217_095);
    assert_eq!(&color.data[..4], &[0xFF, 0xD8, 0xFF, 0xDB]);
    assert_eq!(&color.data[color.data.len() - 2..], &[0xFF, 0xD9]);
    assert_eq!(color.timestamp.device_ns, 800_222_000);
    assert_eq!(color.timestamp.host_ns, 0);

    let depth = capture.depth.as_ref().unwrap();
    assert_eq!(
        (depth.format, depth.width, depth.height),
        (PixelFormat::Depth16, 640, 576)
    );
    assert_eq!(depth.timestamp.device_ns, 800_222_000);
    // Big-endian in the file; reading it without the swap would give 37639.
    assert_eq!(depth.u16_at(320, 288), Some(1939));
    assert_eq!(depth.u16_at(0, 0), Some(0));
    let values = depth.as_u16().unwrap();
    assert_eq!(values.iter().copied().max(), Some(3690));
    assert_eq!(values.iter().filter(|v| **v != 0).count(), 281_945);

    let ir = capture.ir.as_ref().unwrap();
    assert_eq!(
        (ir.format, ir.width, ir.height),
        (PixelFormat::Ir16, 640, 576)
    );
    assert_eq!(ir.u16_at(320, 288), Some(399));
    assert_eq!(
        ir.as_u16().unwrap().iter().filter(|v| **v == 65535).count(),
        9_809
    );
    assert_eq!(capture.device_timestamp_ns(), Some(800_222_000));

    assert_eq!(capture.imu.len(), 1);
    let s = &capture.imu[0];
    assert_eq!(
        (s.accel_timestamp_ns, s.gyro_timestamp_ns),
        (336_277_000, 336_277_000)
    );
    let expected_accel = [-2.888193f32, -0.193805, -9.437137];
    for (a, e) in s.accel_m_per_s2.iter().zip(expected_accel) {
        assert!(close(*a, e, 1e-5), "{:?}", s.accel_m_per_s2);
    }
    let expected_gyro = [-0.0010146f32, -0.0019478, 0.0060235];
    for (g, e) in s.gyro_rad_per_s.iter().zip(expected_gyro) {
        assert!(close(*g, e, 1e-6), "{:?}", s.gyro_rad_per_s);
    }
    assert!(s.temperature_c.is_nan());

    reader.rewind().unwrap();
    let again = reader
        .next_capture()
        .unwrap()
        .expect("capture after rewind");
    assert_eq!(again.color, capture.color);
    assert_eq!(again.depth, capture.depth);
    assert_eq!(again.ir, capture.ir);
    assert_eq!(again.imu.len(), 1);
    assert_eq!(again.imu[0].accel_m_per_s2, capture.imu[0].accel_m_per_s2);
    assert!(reader.next_capture().unwrap().is_none());
}

#[test]
fn shared_data_recording_from_bytes_matches_open() {
    let Some(path) = shared_data_recording() else {
        return;
    };
    let bytes = std::fs::read(&path).unwrap();
    let mut from_bytes = MkvReader::from_bytes("recording.mkv", bytes).unwrap();
    let mut opened = MkvReader::open(&path).unwrap();
    assert_eq!(from_bytes.info(), opened.info());
    assert_eq!(from_bytes.calibration(), opened.calibration());
    assert_eq!(
        from_bytes.next_capture().unwrap().unwrap().depth,
        opened.next_capture().unwrap().unwrap().depth
    );
}

#[test]
fn missing_file_is_an_io_error_naming_the_path() {
    let err = MkvReader::open(std::path::Path::new("/nonexistent/take.mkv")).unwrap_err();
    assert!(err.to_string().contains("/nonexistent/take.mkv"), "{err}");
}
