//! The binary on files the tests make themselves and on the shipped default take.

mod common;

use std::path::Path;

use common::{stderr, stdout, vfad, DEFAULT_TAKE};

/// Writes `n` frames: colour JPEG (or PNG) 64×48 and 16-bit depth PNG whose value encodes the frame.
fn write_sequence(dir: &Path, n: usize, jpeg: bool, depth_size: (u32, u32)) {
    std::fs::create_dir_all(dir.join("c")).expect("mkdir");
    std::fs::create_dir_all(dir.join("d")).expect("mkdir");
    for i in 0..n {
        let rgb: Vec<u8> = (0..64 * 48).flat_map(|p| [(p % 64 * 4) as u8, (i * 40) as u8, 100]).collect();
        if jpeg {
            let mut bytes = Vec::new();
            image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 90)
                .encode(&rgb, 64, 48, image::ExtendedColorType::Rgb8)
                .expect("jpeg");
            std::fs::write(dir.join(format!("c/{i:03}.jpg")), bytes).expect("write");
        } else {
            image::save_buffer(dir.join(format!("c/{i:03}.png")), &rgb, 64, 48, image::ExtendedColorType::Rgb8).expect("png");
        }
        let (w, h) = depth_size;
        let depth: Vec<u8> = (0..w * h).flat_map(|p| (if p == 0 { 0u16 } else { 1000 + i as u16 * 10 }).to_ne_bytes()).collect();
        image::save_buffer(dir.join(format!("d/{i:03}.png")), &depth, w, h, image::ExtendedColorType::L16).expect("png");
    }
}

#[test]
fn default_run_replays_the_shipped_take() {
    let out = vfad(&["--backend", "replay", "--speed", "max"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    // The shipped take: 15 captures (3 s at 5 fps) of the synthetic actor.
    assert!(text.contains("summary: 15 captures (0 dropped"), "{text}");
    assert!(!text.contains("COLOR DECODE FAILED"), "{text}");
    assert!(Path::new(DEFAULT_TAKE).exists());
}

#[test]
fn realtime_replay_takes_the_recorded_time() {
    // 4 captures at 5 fps span 3/5 s of device time; realtime pacing must not finish much sooner.
    let started = std::time::Instant::now();
    let out = vfad(&["--backend", "replay", "--frames", "4", "--face", "off"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(started.elapsed().as_secs_f64() >= 3.0 / 5.0 * 0.9, "took {:?}", started.elapsed());
    assert!(stdout(&out).contains("summary: 4 captures"), "{}", stdout(&out));
}

#[test]
fn import_frames_round_trips_through_replay() {
    let dir = tempfile::tempdir().expect("temp dir");
    write_sequence(dir.path(), 3, true, (64, 48));
    let take = dir.path().join("take.mcap");
    let out = vfad(&[
        "import-frames",
        "--color",
        dir.path().join("c/*.jpg").to_str().expect("utf-8"),
        "--depth",
        dir.path().join("d/*.png").to_str().expect("utf-8"),
        "--depth-scale",
        "0.5",
        "--intrinsics",
        "60,60,31.5,23.5",
        "--fps",
        "10",
        "--out",
        take.to_str().expect("utf-8"),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let mut reader = vfa_replay::open_recording(&take).expect("take opens");
    assert_eq!(reader.calibration().color.intrinsics.fx, 60.0);
    assert_eq!(reader.calibration().depth.intrinsics.width, 64);
    let mut i = 0u64;
    while let Some(capture) = reader.next_capture().expect("reads") {
        let depth = capture.depth.expect("depth");
        // 1000 + 10 i units at 0.5 mm per unit.
        assert_eq!(depth.u16_at(5, 5), Some(500 + 5 * i as u16));
        assert_eq!(depth.u16_at(0, 0), Some(0));
        let color = capture.color.expect("colour");
        assert_eq!(color.format, vfa_backend::PixelFormat::Mjpeg, "JPEG is stored as it came");
        assert_eq!(color.timestamp.device_ns, i * 100_000_000);
        i += 1;
    }
    assert_eq!(i, 3);
}

#[test]
fn import_frames_with_separate_depth_camera_and_png_colour() {
    let dir = tempfile::tempdir().expect("temp dir");
    write_sequence(dir.path(), 2, false, (32, 24));
    let take = dir.path().join("take.mcap");
    let color = dir.path().join("c/*.png");
    let depth = dir.path().join("d/*.png");
    let base = [
        "import-frames",
        "--color",
        color.to_str().expect("utf-8"),
        "--depth",
        depth.to_str().expect("utf-8"),
        "--depth-scale",
        "1",
        "--intrinsics",
        "60,60,31.5,23.5",
        "--fps",
        "30",
        "--out",
        take.to_str().expect("utf-8"),
    ];
    // Depth of another size without its own intrinsics is refused with a clear message.
    let out = vfad(&base);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("give --depth-intrinsics"), "{}", stderr(&out));
    let mut args = base.to_vec();
    args.extend(["--depth-intrinsics", "30,30,15.5,11.5", "--depth-to-color-mm", "-25,0,0"]);
    let out = vfad(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    let reader = vfa_replay::open_recording(&take).expect("take opens");
    let cal = reader.calibration();
    assert_eq!((cal.depth.intrinsics.width, cal.color.intrinsics.width), (32, 64));
    assert_eq!(cal.color.extrinsics.translation_mm, [-25.0, 0.0, 0.0]);
    assert_eq!(reader.info().stream(vfa_backend::StreamKind::Color).and_then(|s| s.format), Some(vfa_backend::PixelFormat::Rgb8));
}

#[test]
fn import_frames_refuses_mismatched_counts() {
    let dir = tempfile::tempdir().expect("temp dir");
    write_sequence(dir.path(), 2, true, (64, 48));
    std::fs::remove_file(dir.path().join("d/001.png")).expect("rm");
    let out = vfad(&[
        "import-frames",
        "--color",
        dir.path().join("c/*.jpg").to_str().expect("utf-8"),
        "--depth",
        dir.path().join("d/*.png").to_str().expect("utf-8"),
        "--depth-scale",
        "1",
        "--intrinsics",
        "60,60,31.5,23.5",
        "--fps",
        "30",
        "--out",
        dir.path().join("x.mcap").to_str().expect("utf-8"),
    ]);
    assert!(!out.status.success());
    assert!(stderr(&out).contains("--color matches 2 files but --depth matches 1"), "{}", stderr(&out));
}

#[test]
fn bad_recordings_give_clear_errors() {
    let dir = tempfile::tempdir().expect("temp dir");
    let junk = dir.path().join("junk.mcap");
    std::fs::write(&junk, b"hello, not a recording").expect("write");
    let out = vfad(&["inspect", junk.to_str().expect("utf-8")]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(err.contains("junk.mcap") && err.contains("not a recording"), "{err}");
    let missing = vfad(&["inspect", "/nonexistent/take.mcap"]);
    assert_eq!(missing.status.code(), Some(1));
    assert!(stderr(&missing).contains("/nonexistent/take.mcap"), "{}", stderr(&missing));
    // A truncated copy of the default take still replays what it holds, or says where it broke.
    let bytes = std::fs::read(DEFAULT_TAKE).expect("default take");
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).expect("write");
    let out = vfad(&["--backend", "replay", "--input", cut.to_str().expect("utf-8"), "--speed", "max"]);
    let text = stdout(&out) + &stderr(&out);
    assert!(!text.contains("panicked"), "{text}");
    assert!(out.status.success() || text.contains("cut.mcap"), "{text}");
}

#[test]
fn devices_lists_replay() {
    let out = vfad(&["devices"]);
    assert!(out.status.success());
    assert!(stdout(&out).starts_with("replay"), "{}", stdout(&out));
    let bad = vfad(&["--backend", "nonesuch"]);
    assert_eq!(bad.status.code(), Some(1));
    assert!(stderr(&bad).contains("unknown backend `nonesuch`"), "{}", stderr(&bad));
}

#[test]
fn export_frames_of_the_default_take() {
    let dir = tempfile::tempdir().expect("temp dir");
    let out = vfad(&["export-frames", DEFAULT_TAKE, "--out", dir.path().to_str().expect("utf-8"), "--frames", "3..5"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(dir.path().join("000003_color.png").exists());
    assert!(dir.path().join("000004_depth_on_color.png").exists());
    assert!(!dir.path().join("000005_color.png").exists());
    assert!(!dir.path().join("000002_color.png").exists());
}

#[test]
fn loop_replays_past_the_end() {
    let out = vfad(&["--backend", "replay", "--speed", "max", "--loop", "--frames", "20", "--json", "--face", "off"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let lines: Vec<serde_json::Value> = stdout(&out).lines().map(|l| serde_json::from_str(l).expect("JSON line")).collect();
    assert_eq!(lines.len(), 21, "20 captures and a summary");
    // Capture 15 is the first capture again, with the first capture's device time.
    assert_eq!(lines[15]["device_timestamp_ns"], lines[0]["device_timestamp_ns"]);
    assert_eq!(lines[20]["summary"]["captures_processed"], 20);
}

#[test]
fn calibration_json_with_a_missing_field_names_it() {
    let dir = tempfile::tempdir().expect("temp dir");
    let bad = dir.path().join("cal.json");
    std::fs::write(&bad, r#"{"CalibrationInformation": {"Cameras": [], "InertialSensors": [], "Metadata": {}}}"#).expect("write");
    let out = vfad(&["inspect", "--calibration", bad.to_str().expect("utf-8")]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(err.contains("cal.json") && err.contains("CalibrationInformation"), "{err}");
    std::fs::write(&bad, "{ not json").expect("write");
    let out = vfad(&["inspect", "--calibration", bad.to_str().expect("utf-8")]);
    assert!(stderr(&out).contains("not valid JSON"), "{}", stderr(&out));
}

#[test]
fn an_error_names_its_cause_once() {
    let out = vfad(&["inspect", "/nonexistent/take.mcap"]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert_eq!(err.matches("No such file or directory").count(), 1, "{err}");
}
