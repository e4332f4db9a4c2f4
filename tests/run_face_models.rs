//! `vfad --backend replay` with the face front-end in the pipeline.

mod common;

use common::{stderr, stdout, vfad, DEFAULT_TAKE};

#[test]
fn replay_aligns_every_frame_of_the_default_take_models() {
    let Some(_) = common::models_dir() else { return };
    let out = vfad(&["--backend", "replay", "--input", DEFAULT_TAKE, "--speed", "max", "--frames", "4", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let lines: Vec<serde_json::Value> = stdout(&out).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 5, "4 captures and the summary");
    for (i, line) in lines[..4].iter().enumerate() {
        let face = &line["face"];
        // The take is the synthetic actor filmed by the simulated Kinect.
        assert_eq!(face["face_found"], true, "capture {i}: {face}");
        assert_eq!(face["locked_here"], i == 0, "the crop locks on the first frame only");
        assert!(face["error"].is_null());
        let window = face["depth_window_mm"].as_array().unwrap();
        // The actor's face is ~0.6–0.7 m from the colour camera (ground truth: fixtures/takes/default.gt).
        let centre = (window[0].as_f64().unwrap() + window[1].as_f64().unwrap()) / 2.0;
        assert!((650.0..800.0).contains(&centre), "capture {i}: depth window {window:?}");
    }
    // The crop stays where it was locked.
    assert_eq!(lines[0]["face"]["crop"], lines[3]["face"]["crop"]);
}

#[test]
fn face_on_without_a_runtime_fails_and_auto_goes_on_without_it() {
    let empty = tempfile::tempdir().unwrap();
    let dir = empty.path().to_str().unwrap();
    let out = vfad(&["--backend", "replay", "--input", DEFAULT_TAKE, "--speed", "max", "--frames", "2", "--face", "on", "--models-dir", dir, "--ort-library", dir]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("--face on") && stderr(&out).contains("ONNX Runtime library not found"), "{}", stderr(&out));
    let out = vfad(&["--backend", "replay", "--input", DEFAULT_TAKE, "--speed", "max", "--frames", "2", "--models-dir", dir, "--ort-library", dir]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("face front-end off"), "{}", stderr(&out));
    assert!(stdout(&out).contains("summary: 2 captures"));
    let out = vfad(&["--backend", "replay", "--input", DEFAULT_TAKE, "--speed", "max", "--frames", "2", "--face", "off"]);
    assert!(out.status.success() && !stdout(&out).contains("face"), "{}", stdout(&out));
}
