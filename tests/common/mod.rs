//! Helpers shared by the integration tests: the binary, temp dirs, and the shared-data rule.

#![allow(dead_code)]

use std::path::PathBuf;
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

/// A file from `../shared/data`, or `None` (with a printed notice) when it is absent and
/// `VFAD_REQUIRE_SHARED_DATA` is not set; under `VFAD_REQUIRE_SHARED_DATA=1` a missing file fails the test.
pub fn shared_data(relative: &str) -> Option<PathBuf> {
    let path = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data")).join(relative);
    if path.exists() {
        return Some(path);
    }
    if std::env::var("VFAD_REQUIRE_SHARED_DATA").as_deref() == Ok("1") {
        panic!("VFAD_REQUIRE_SHARED_DATA=1 but {} is missing", path.display());
    }
    eprintln!("skipping: {} not found (../shared/data is not beside this checkout)", path.display());
    None
}

pub const K4A_RECORDING: &str = "k4a/pyk4a-recording/recording.mkv";
pub const K4A_CALIBRATION: &str = "k4a/pyk4a-recording/calibration.json";
pub const DEFAULT_TAKE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/takes/default.mcap");
