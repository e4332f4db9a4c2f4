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
