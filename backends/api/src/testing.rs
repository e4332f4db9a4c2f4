//! Test support shared by every crate of the workspace: the one rule for real test data.
//!
//! Tests that read `../shared/data` (beside the repository) find the file through [`shared_data`]: where
//! the folder is absent (a user's checkout) they skip with a printed notice, but under
//! `VFAD_REQUIRE_SHARED_DATA=1` (set by `.ci/run`) a missing file fails the test.

use std::path::PathBuf;

/// `../shared/data` of this checkout: every workspace crate is built from the same tree.
const SHARED_DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/data");

/// The path of `relative` inside `../shared/data`, or `None` (after printing why) when it is absent and
/// `VFAD_REQUIRE_SHARED_DATA` is not `1`.
///
/// # Panics
/// When the file is absent and `VFAD_REQUIRE_SHARED_DATA=1`: that is the test failing, on purpose.
pub fn shared_data(relative: &str) -> Option<PathBuf> {
    let path = PathBuf::from(SHARED_DATA).join(relative);
    if path.exists() {
        return Some(path);
    }
    if std::env::var("VFAD_REQUIRE_SHARED_DATA").as_deref() == Ok("1") {
        panic!("VFAD_REQUIRE_SHARED_DATA=1 but shared data {} is missing", path.display());
    }
    eprintln!("skipping: shared data {} not found (../shared/data is not beside this checkout)", path.display());
    None
}

/// [`shared_data`], read into memory.
///
/// # Panics
/// As [`shared_data`], and when the file exists but cannot be read.
pub fn shared_data_bytes(relative: &str) -> Option<Vec<u8>> {
    let path = shared_data(relative)?;
    Some(std::fs::read(&path).unwrap_or_else(|e| panic!("shared data {} exists but cannot be read: {e}", path.display())))
}
