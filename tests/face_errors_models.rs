//! What a user sees when the runtime or a model is wrong: one clear message naming the file, no panic.

mod common;

use std::path::Path;

use common::{stderr, vfad};
use vfad::face::{FACE_BLENDSHAPES_FILE, FACE_DETECTOR_CONTRACT};
use vfad::inference::{InferenceError, Runtime, RuntimeConfig};

#[test]
fn a_graph_with_other_tensors_is_refused_with_every_mismatch_models() {
    let Some(models_dir) = common::models_dir() else { return };
    let runtime = Runtime::new(RuntimeConfig { models_dir, ..RuntimeConfig::default() }).unwrap();
    // The blendshapes graph offered as the face detector.
    let err = runtime.open(Path::new(FACE_BLENDSHAPES_FILE), &FACE_DETECTOR_CONTRACT).unwrap_err();
    let InferenceError::ContractMismatch { path, mismatches } = &err else { panic!("{err}") };
    assert!(path.ends_with(FACE_BLENDSHAPES_FILE));
    let text = err.to_string();
    assert!(text.contains("input 'input' [1, 128, 128, 3] is missing"), "{text}");
    assert!(text.contains("unexpected input 'serving_default_input_points:0' f32 [1, 146, 2]"), "{text}");
    assert!(text.contains("output 'regressors' [1, 896, 16] is missing"), "{text}");
    assert_eq!(mismatches.len(), 4, "{text}");

    let err = runtime.open(Path::new("no_such_model.onnx"), &FACE_DETECTOR_CONTRACT).unwrap_err().to_string();
    assert!(err.contains("no_such_model.onnx not found") && err.contains("scripts/setup-models"), "{err}");

    // A file that is not ONNX at all.
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.onnx");
    std::fs::write(&junk, b"this is not a protobuf").unwrap();
    let err = runtime.open(&junk, &FACE_DETECTOR_CONTRACT).unwrap_err().to_string();
    assert!(err.contains("junk.onnx could not be opened by ONNX Runtime"), "{err}");
}

fn astronaut_or_any_png() -> Option<String> {
    Some(common::test_image("astronaut.png")?.to_string_lossy().into_owned())
}

#[test]
fn landmarks_without_a_usable_runtime_fails_clearly_models() {
    let Some(image) = astronaut_or_any_png() else { return };
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("libonnxruntime.so.1");
    let out = vfad(&["landmarks", &image, "--ort-library", missing.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("ONNX Runtime library not found") && stderr(&out).contains("(configured) does not exist"), "{}", stderr(&out));

    let junk = dir.path().join("libjunk.so");
    std::fs::write(&junk, b"not an ELF file").unwrap();
    let out = vfad(&["landmarks", &image, "--ort-library", junk.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("libjunk.so could not be loaded"), "{}", stderr(&out));
    assert!(!stderr(&out).contains("panicked"), "{}", stderr(&out));
}

#[test]
fn landmarks_with_missing_models_or_a_gpu_provider_on_a_cpu_runtime_fails_clearly_models() {
    let (Some(models_dir), Some(image)) = (common::models_dir(), astronaut_or_any_png()) else { return };
    let library = models_dir.join("libonnxruntime.so.1");
    let empty = tempfile::tempdir().unwrap();
    let out = vfad(&[
        "landmarks",
        &image,
        "--ort-library",
        library.to_str().unwrap(),
        "--models-dir",
        empty.path().to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("face_detector.onnx not found") && stderr(&out).contains("scripts/setup-models"), "{}", stderr(&out));

    // The PyPI `onnxruntime` wheel is CPU-only: asking for CUDA must say so instead of silently using the CPU.
    let out = vfad(&["landmarks", &image, "--models-dir", models_dir.to_str().unwrap(), "--execution-provider", "cuda"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("execution provider CUDA is not available"), "{}", stderr(&out));
    let out = vfad(&["landmarks", &image, "--execution-provider", "metal"]);
    assert!(stderr(&out).contains("unknown execution provider 'metal'"), "{}", stderr(&out));
}

#[test]
fn landmarks_json_and_overlay_models() {
    let (Some(_), Some(image)) = (common::models_dir(), astronaut_or_any_png()) else { return };
    let dir = tempfile::tempdir().unwrap();
    let missing_image = dir.path().join("missing.png");
    let out = vfad(&["landmarks", &image, missing_image.to_str().unwrap(), "--json", "--overlay", dir.path().to_str().unwrap()]);
    // The unreadable second image is reported and fails the command, but the first one's result is printed.
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("missing.png"), "{}", stderr(&out));
    let line = common::stdout(&out);
    let json: serde_json::Value = serde_json::from_str(line.lines().next().unwrap()).unwrap();
    assert_eq!(json["face_found"], true);
    assert_eq!(json["landmarks"].as_array().unwrap().len(), 478);
    assert_eq!(json["blendshapes"].as_object().unwrap().len(), 52);
    assert!(json["blendshapes"]["mouthSmileLeft"].as_f64().unwrap() > 0.5);
    assert!(dir.path().join("astronaut.landmarks.png").is_file());
}
