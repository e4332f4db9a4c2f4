//! The binary on the real Azure Kinect recording and calibration in ../shared/data.

mod common;

use common::{shared_data, stderr, stdout, vfad, K4A_CALIBRATION, K4A_RECORDING};
use vfa_replay::mcap::captures_identical;

#[test]
fn inspect_json_shows_serial_and_one_capture_shared_data() {
    let Some(mkv) = shared_data(K4A_RECORDING) else { return };
    let out = vfad(&["inspect", "--json", mkv.to_str().expect("utf-8 path")]);
    assert!(out.status.success(), "{}", stderr(&out));
    let json: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("inspect prints JSON");
    assert_eq!(json["kind"], "recording");
    assert_eq!(json["device"]["serial"], "001514394512");
    assert_eq!(json["device"]["firmware"]["color"], "1.6.110");
    assert_eq!(json["device"]["firmware"]["depth"], "1.6.79");
    assert_eq!(json["captures"], 1);
    let cal = &json["calibration"];
    assert_eq!(cal["depth_mode"], "NFOV_UNBINNED");
    assert_eq!(cal["color_resolution"], "720P");
    let depth = &cal["cameras"]["depth"];
    assert_eq!((depth["width"].as_u64(), depth["height"].as_u64()), (Some(640), Some(576)));
    assert!((depth["fx"].as_f64().expect("fx") - 504.6076).abs() < 1e-3);
    assert!((depth["cx"].as_f64().expect("cx") - 332.7811).abs() < 1e-3);
    let color = &cal["cameras"]["color"];
    assert!((color["fy"].as_f64().expect("fy") - 611.9270).abs() < 1e-3);
    assert!((color["metric_radius"].as_f64().expect("radius") - 1.7).abs() < 1e-6, "MetricRadius 0 becomes 1.7");
    let t = &cal["depth_to_color"]["translation_mm"];
    assert!((t[0].as_f64().expect("tx") + 32.0834).abs() < 1e-3, "{t}");
    assert!((cal["depth_to_color"]["rotation"][4].as_f64().expect("r11") - 0.99628061).abs() < 1e-6);
}

#[test]
fn inspect_calibration_at_other_modes_shared_data() {
    let Some(json) = shared_data(K4A_CALIBRATION) else { return };
    let path = json.to_str().expect("utf-8 path");
    let out = vfad(&["inspect", "--calibration", path, "--depth-mode", "WFOV_UNBINNED", "--color-resolution", "1080P", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("JSON");
    let depth = &v["calibration"]["cameras"]["depth"];
    assert_eq!(depth["width"], 1024);
    assert!((depth["cx"].as_f64().expect("cx") - 524.7811).abs() < 1e-3);
    let color = &v["calibration"]["cameras"]["color"];
    assert_eq!((color["width"].as_u64(), color["height"].as_u64()), (Some(1920), Some(1080)));
    assert!((color["cy"].as_f64().expect("cy") - 549.0294).abs() < 1e-3);
    let text = vfad(&["inspect", "--calibration", path]);
    assert!(stdout(&text).contains("depth→color"), "{}", stdout(&text));
    let bad = vfad(&["inspect", "--calibration", path, "--depth-mode", "SIDEWAYS"]);
    assert!(!bad.status.success());
    assert!(stderr(&bad).contains("depth mode `SIDEWAYS`"), "{}", stderr(&bad));
}

#[test]
fn record_mkv_to_mcap_replays_byte_identical_shared_data() {
    let Some(mkv) = shared_data(K4A_RECORDING) else { return };
    let dir = tempfile::tempdir().expect("temp dir");
    let mcap = dir.path().join("take.mcap");
    let out = vfad(&["record", "--backend", "replay", "--input", mkv.to_str().expect("utf-8"), "--out", mcap.to_str().expect("utf-8")]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stdout(&out).contains("recorded 1 captures"), "{}", stdout(&out));
    let mut original = vfa_replay::open_recording(&mkv).expect("mkv opens");
    let mut replayed = vfa_replay::open_recording(&mcap).expect("mcap opens");
    assert_eq!(replayed.info().serial, "001514394512");
    assert_eq!(replayed.calibration(), original.calibration());
    let mut n = 0;
    loop {
        match (original.next_capture().expect("mkv reads"), replayed.next_capture().expect("mcap reads")) {
            (Some(a), Some(b)) => {
                assert!(captures_identical(&a, &b), "capture {n} differs after the MCAP round trip");
                n += 1;
            }
            (None, None) => break,
            (a, b) => panic!("capture counts differ at {n}: mkv {} mcap {}", a.is_some(), b.is_some()),
        }
    }
    assert_eq!(n, 1);
}

#[test]
fn replay_run_prints_facts_of_the_real_capture_shared_data() {
    let Some(mkv) = shared_data(K4A_RECORDING) else { return };
    let out = vfad(&["--backend", "replay", "--input", mkv.to_str().expect("utf-8"), "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let lines: Vec<serde_json::Value> = stdout(&out).lines().map(|l| serde_json::from_str(l).expect("JSON line")).collect();
    assert_eq!(lines.len(), 2, "one capture and a summary");
    let facts = &lines[0];
    assert_eq!(facts["device_timestamp_ns"], 800_222_000u64);
    assert_eq!(facts["color"]["format"], "mjpeg");
    assert_eq!(facts["color"]["bytes"], 217_095);
    assert!(facts["color_error"].is_null(), "the real JPEG decodes: {}", facts["color_error"]);
    assert_eq!(facts["depth"]["centre_mm"], 1939);
    assert_eq!(facts["depth"]["max_mm"], 3690);
    assert_eq!(facts["depth"]["median_mm"], 1491);
    assert_eq!(facts["imu_samples"], 1);
    assert_eq!(lines[1]["summary"]["captures_processed"], 1);
}

#[test]
fn export_frames_writes_registered_depth_shared_data() {
    let Some(mkv) = shared_data(K4A_RECORDING) else { return };
    let dir = tempfile::tempdir().expect("temp dir");
    let out = vfad(&["export-frames", mkv.to_str().expect("utf-8"), "--out", dir.path().to_str().expect("utf-8")]);
    assert!(out.status.success(), "{}", stderr(&out));
    for (name, w, h) in [
        ("000000_color.png", 1280, 720),
        ("000000_depth.png", 640, 576),
        ("000000_depth_mm.png", 640, 576),
        ("000000_depth_on_color.png", 1280, 720),
        ("000000_overlay.png", 1280, 720),
    ] {
        let img = image::open(dir.path().join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!((img.width(), img.height()), (w, h), "{name}");
    }
    // The 16-bit depth PNG keeps millimetres exactly.
    let depth = image::open(dir.path().join("000000_depth_mm.png")).expect("png").into_luma16();
    assert_eq!(depth.get_pixel(320, 288).0[0], 1939);
    // Registered depth covers a good part of the colour image (the desk scene fills the view).
    let registered = image::open(dir.path().join("000000_depth_on_color.png")).expect("png").into_rgb8();
    let covered = registered.pixels().filter(|p| p.0 != [0, 0, 0]).count() as f64 / (1280.0 * 720.0);
    assert!(covered > 0.4, "registered depth covers only {:.1}% of colour", covered * 100.0);
    if let Ok(keep) = std::env::var("VFAD_KEEP_PNG") {
        for entry in std::fs::read_dir(dir.path()).expect("dir") {
            let entry = entry.expect("entry");
            std::fs::copy(entry.path(), std::path::Path::new(&keep).join(entry.file_name())).expect("copy");
        }
    }
}
