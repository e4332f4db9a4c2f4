//! The `synth` backend with a stand-in actor (an ellipsoid that follows the performance's pose).

#![allow(clippy::unwrap_used)] // tests may abort on unexpected failures

mod sensor_support;

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use glam::Vec3;
use sensor_support::ellipsoid_frame;
use vfa_backend::{Backend, BackendOptions, ErrorKind, StreamKind};
use vfa_synth::backend::{ActorSource, SynthBackend, SynthConfig, SynthSpeed};
use vfa_synth::ground_truth::{GroundTruth, LANDMARK_COUNT};
use vfa_synth::{ActorFrame, Expression, HeadPose};

/// An ellipsoid "head" whose height grows with the jaw opening, so expression reaches the images.
struct Blob;

impl ActorSource for Blob {
    fn frame(&mut self, expression: &Expression, pose: HeadPose) -> ActorFrame {
        let mut frame = ellipsoid_frame(
            Vec3::new(0.075, 0.1 + 0.02 * expression.jaw_open, 0.09),
            pose,
        );
        frame.expression = *expression;
        frame
    }
}

fn options(pairs: &[(&str, &str)]) -> BackendOptions {
    let settings: BTreeMap<String, String> = pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    BackendOptions {
        settings,
        ..BackendOptions::default()
    }
}

fn open(pairs: &[(&str, &str)]) -> SynthBackend {
    SynthBackend::open_with(&options(pairs), |_| Ok(Box::new(Blob))).unwrap()
}

#[test]
fn backend_streams_n_frames_then_none() {
    let mut backend = open(&[
        ("seed", "3"),
        ("frames", "3"),
        ("speed", "max"),
        ("models_dir", "/nonexistent"),
    ]);
    assert_eq!(backend.info().backend, "synth");
    assert_eq!(
        backend
            .info()
            .stream(StreamKind::Depth)
            .map(|s| (s.width, s.height)),
        Some((640, 576))
    );
    assert_eq!(backend.calibration().color.intrinsics.width, 1280);
    assert_eq!(
        backend
            .next_capture(Duration::from_secs(1))
            .unwrap_err()
            .kind(),
        ErrorKind::InvalidArgument
    );
    backend.start().unwrap();
    assert_eq!(
        backend.start().unwrap_err().kind(),
        ErrorKind::InvalidArgument
    );
    let mut stamps = Vec::new();
    for _ in 0..3 {
        let capture = backend
            .next_capture(Duration::from_secs(5))
            .unwrap()
            .expect("a capture");
        assert!(capture.color.is_some() && capture.depth.is_some() && capture.ir.is_some());
        stamps.push(capture.device_timestamp_ns().unwrap());
        // The ellipsoid is 0.6–0.9 m away: the depth image sees it in range somewhere.
        let depth = capture
            .depth
            .as_ref()
            .unwrap()
            .as_u16()
            .unwrap()
            .into_owned();
        assert!(depth.iter().any(|&z| (500..950).contains(&z)));
    }
    assert_eq!(stamps, vec![0, 33_333_000, 66_666_000]);
    assert!(backend
        .next_capture(Duration::from_secs(1))
        .unwrap()
        .is_none());
    assert!(backend
        .next_capture(Duration::from_secs(1))
        .unwrap()
        .is_none());
    backend.stop().unwrap();
    backend.stop().unwrap();
}

#[test]
fn backend_settings_are_parsed_and_checked() {
    let config =
        SynthConfig::from_options(&options(&[("seed", "7"), ("models_dir", "/m")])).unwrap();
    assert_eq!(
        (config.seed, config.identity_seed, config.frames, config.fps),
        (7, 7, None, 30)
    );
    assert_eq!(config.speed, SynthSpeed::Realtime);
    assert_eq!(config.frame_period_us(), 33_333);
    assert_eq!(config.models_dir, std::path::PathBuf::from("/m"));
    let config = SynthConfig::from_options(&options(&[
        ("identity", "9"),
        ("fps", "15"),
        ("frames", "4"),
        ("models_dir", "/m"),
    ]))
    .unwrap();
    assert_eq!(
        (
            config.seed,
            config.identity_seed,
            config.frames,
            config.frame_period_us()
        ),
        (1, 9, Some(4), 66_667)
    );
    for (key, value, needle) in [
        ("seed", "-1", "seed=-1"),
        ("fps", "60", "5, 15 or 30"),
        ("speed", "2x", "realtime"),
        ("colour", "x", "unknown"),
    ] {
        let err =
            SynthConfig::from_options(&options(&[(key, value), ("models_dir", "/m")])).unwrap_err();
        assert_eq!(err.kind(), ErrorKind::InvalidArgument);
        assert!(err.to_string().contains(needle), "{err}");
    }
}

#[test]
fn backend_realtime_paces_to_the_device_clock() {
    let mut backend = open(&[("frames", "3"), ("fps", "5"), ("models_dir", "/m")]);
    backend.start().unwrap();
    let start = Instant::now();
    assert!(backend
        .next_capture(Duration::from_secs(5))
        .unwrap()
        .is_some());
    let first_done = start.elapsed();
    // Frame 1 is due 200 ms after start; short timeouts before then time out without producing it.
    let mut timeouts = 0;
    loop {
        match backend.next_capture(Duration::from_millis(10)) {
            Ok(Some(_)) => break,
            Ok(None) => panic!("stream ended early"),
            Err(e) => {
                assert_eq!(e.kind(), ErrorKind::Timeout, "{e}");
                timeouts += 1;
            }
        }
    }
    assert!(
        start.elapsed() >= Duration::from_millis(200),
        "{:?}",
        start.elapsed()
    );
    if first_done < Duration::from_millis(150) {
        assert!(timeouts > 0, "frame 1 came before it was due");
    }
    assert!(backend
        .next_capture(Duration::from_secs(5))
        .unwrap()
        .is_some());
    assert!(
        start.elapsed() >= Duration::from_millis(400),
        "{:?}",
        start.elapsed()
    );
    assert!(backend
        .next_capture(Duration::from_secs(5))
        .unwrap()
        .is_none());
}

#[test]
fn backend_writes_ground_truth_beside_the_stream() {
    let dir = tempfile::tempdir().unwrap();
    let gt = dir.path().join("take.gt");
    let mut backend = open(&[
        ("frames", "2"),
        ("speed", "max"),
        ("models_dir", "/m"),
        ("ground_truth", gt.to_str().unwrap()),
    ]);
    backend.start().unwrap();
    while backend
        .next_capture(Duration::from_secs(5))
        .unwrap()
        .is_some()
    {}
    backend.stop().unwrap();
    let truth = GroundTruth::read(&gt).unwrap();
    assert_eq!(truth.frames.len(), 2);
    assert_eq!(truth.frames[1].device_timestamp_ns, 33_333_000);
    let f = &truth.frames[0];
    assert_eq!(f.landmarks_visible.len(), LANDMARK_COUNT);
    // The landmarks are the ellipsoid's front half: those facing the camera are visible, and a
    // visible landmark projects inside the colour image.
    let visible = f.landmarks_visible.iter().filter(|&&v| v).count();
    assert!(visible > LANDMARK_COUNT / 2, "{visible}");
    for (v, px) in f.landmarks_visible.iter().zip(&f.landmarks_color_px) {
        if *v {
            let [u, w] = px.unwrap();
            assert!((0.0..1280.0).contains(&u) && (0.0..720.0).contains(&w));
        }
    }
    assert_eq!(truth.frame_vertices(1).unwrap().len(), truth.vertex_count());
}
