//! Where the models directory and the ONNX Runtime library are, when the user did not say.

use std::path::{Path, PathBuf};

use super::InferenceError;

/// The library file `scripts/setup-models` installs in the models directory (a symlink to the versioned file).
pub const ORT_LIBRARY_FILE: &str = "libonnxruntime.so.1";

/// The user's vfad cache: `$XDG_CACHE_HOME/vfad`, else `~/.cache/vfad` (where the setup scripts install).
pub fn user_cache_dir() -> PathBuf {
    let cache = std::env::var_os("XDG_CACHE_HOME")
        .filter(|d| !d.is_empty())
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|home| PathBuf::from(home).join(".cache")))
        .unwrap_or_else(|| PathBuf::from(".cache"));
    cache.join("vfad")
}

/// The models directory when none is configured: `$VFAD_MODELS_DIR`, else `<user cache>/models` — the same
/// rule as `scripts/setup-models`, so the two always agree.
pub fn default_models_dir() -> PathBuf {
    match std::env::var_os("VFAD_MODELS_DIR").filter(|d| !d.is_empty()) {
        Some(dir) => PathBuf::from(dir),
        None => user_cache_dir().join("models"),
    }
}

/// Where `scripts/setup-test-images` puts the test photographs: `$VFAD_TEST_IMAGES_DIR`, else
/// `<user cache>/test-images`.
pub fn default_test_images_dir() -> PathBuf {
    match std::env::var_os("VFAD_TEST_IMAGES_DIR").filter(|d| !d.is_empty()) {
        Some(dir) => PathBuf::from(dir),
        None => user_cache_dir().join("test-images"),
    }
}

/// Which rule found the runtime library (printed by `vfad landmarks` and in errors).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LibrarySource {
    /// `--ort-library` or the config file.
    Configured,
    /// The `ORT_DYLIB_PATH` environment variable (ort's own convention).
    Environment,
    /// The models directory, where `scripts/setup-models` puts it.
    ModelsDir,
}

/// A configured path may name the library or the directory holding it.
fn library_in(path: &Path) -> PathBuf {
    if path.is_dir() {
        path.join(ORT_LIBRARY_FILE)
    } else {
        path.to_path_buf()
    }
}

/// Finds the library by the first rule that names one: configured, then `ORT_DYLIB_PATH`, then the models
/// directory. A path that a rule names but that does not exist is an error, not a reason to try the next rule:
/// a studio that configured a CUDA build must not silently get the CPU one from the cache.
pub fn find_library(
    configured: Option<&Path>,
    env_value: Option<&std::ffi::OsStr>,
    models_dir: &Path,
) -> Result<(PathBuf, LibrarySource), InferenceError> {
    let (path, source) = if let Some(configured) = configured {
        (library_in(configured), LibrarySource::Configured)
    } else if let Some(env) = env_value.filter(|v| !v.is_empty()) {
        (library_in(Path::new(env)), LibrarySource::Environment)
    } else {
        (models_dir.join(ORT_LIBRARY_FILE), LibrarySource::ModelsDir)
    };
    if path.is_file() {
        return Ok((path, source));
    }
    let tried = match source {
        LibrarySource::Configured => format!("{} (configured) does not exist", path.display()),
        LibrarySource::Environment => format!("{} (from ORT_DYLIB_PATH) does not exist", path.display()),
        LibrarySource::ModelsDir => format!(
            "{} does not exist (no --ort-library given, ORT_DYLIB_PATH unset)",
            path.display()
        ),
    };
    Err(InferenceError::LibraryNotFound { tried })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn configured_path_wins_and_a_missing_one_is_an_error_not_a_fallback() {
        let dir = tempfile::tempdir().unwrap();
        let models = dir.path().join("models");
        std::fs::create_dir(&models).unwrap();
        std::fs::write(models.join(ORT_LIBRARY_FILE), b"x").unwrap();
        let custom = dir.path().join("custom.so");
        std::fs::write(&custom, b"x").unwrap();

        let (path, source) = find_library(Some(&custom), None, &models).unwrap();
        assert_eq!((path, source), (custom.clone(), LibrarySource::Configured));
        // A directory means the library inside it.
        let (path, _) = find_library(Some(&models), None, dir.path()).unwrap();
        assert_eq!(path, models.join(ORT_LIBRARY_FILE));

        let (path, source) = find_library(None, Some(custom.as_os_str()), &models).unwrap();
        assert_eq!((path, source), (custom, LibrarySource::Environment));
        let (path, source) = find_library(None, None, &models).unwrap();
        assert_eq!((path, source), (models.join(ORT_LIBRARY_FILE), LibrarySource::ModelsDir));

        let missing = dir.path().join("nope.so");
        let err = find_library(Some(&missing), None, &models).unwrap_err().to_string();
        assert!(err.contains("nope.so (configured) does not exist"), "{err}");
        assert!(err.contains("scripts/setup-models"), "{err}");
        let err = find_library(None, Some(missing.as_os_str()), &models).unwrap_err().to_string();
        assert!(err.contains("ORT_DYLIB_PATH"), "{err}");
        let err = find_library(None, None, dir.path()).unwrap_err().to_string();
        assert!(err.contains("no --ort-library given"), "{err}");
    }
}
