//! Helpers shared by the integration tests: the binary, temp dirs, and the shared-data rule.

#![allow(dead_code)]

use std::process::{Command, Output};

pub fn vfad(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vfad"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("vfad binary runs")
}

pub fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

pub fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

#[allow(unused_imports)] // not every test binary reads shared data
pub use vfa_backend::testing::shared_data;

pub const K4A_RECORDING: &str = "k4a/pyk4a-recording/recording.mkv";
pub const K4A_CALIBRATION: &str = "k4a/pyk4a-recording/calibration.json";
pub const DEFAULT_TAKE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/takes/default.mcap");

/// The installed models directory (scripts/setup-models), or `None` with a printed skip notice. With
/// `VFAD_REQUIRE_MODELS=1` (CI) a missing install fails the test instead: CI must never pass by skipping.
pub fn models_dir() -> Option<std::path::PathBuf> {
    let dir = vfad::inference::default_models_dir();
    let needed = ["face_detector.onnx", "face_landmarks_detector.onnx", "face_blendshapes.onnx", "libonnxruntime.so.1"];
    if needed.iter().all(|f| dir.join(f).is_file()) {
        return Some(dir);
    }
    skip_or_fail(&format!("face models not installed in {} (run scripts/setup-models)", dir.display()))
}

/// A photograph installed by scripts/setup-test-images, under the same skip/require rule as the models.
pub fn test_image(name: &str) -> Option<std::path::PathBuf> {
    let dir = vfad::inference::default_test_images_dir();
    let path = dir.join(name);
    if path.is_file() {
        return Some(path);
    }
    skip_or_fail(&format!("test image {} missing (run scripts/setup-test-images)", path.display()))
}

fn skip_or_fail<T>(why: &str) -> Option<T> {
    if std::env::var("VFAD_REQUIRE_MODELS").is_ok_and(|v| v == "1") {
        panic!("{why}; VFAD_REQUIRE_MODELS=1 forbids skipping");
    }
    eprintln!("SKIPPED: {why}");
    None
}
