//! The one table of capture backends compiled into this binary: name, one-line description, and how to
//! open it. Each entry sits behind the cargo feature of the same name.

use vfa_backend::{Backend, BackendEntry, BackendError, BackendOptions, ErrorKind};

/// Every backend this build knows, in the order `--backend auto` would try them.
pub const BACKENDS: &[BackendEntry] = &[
    #[cfg(feature = "replay")]
    BackendEntry {
        name: "replay",
        description: "plays a recording: native MCAP (vfad record) or Azure Kinect k4arecorder .mkv",
        open: vfa_replay::ReplayBackend::open_boxed,
    },
    #[cfg(feature = "synth")]
    BackendEntry { name: vfa_synth::BACKEND_NAME, description: vfa_synth::BACKEND_DESCRIPTION, open: vfa_synth::open_boxed },
];

pub fn find(name: &str) -> Option<&'static BackendEntry> {
    BACKENDS.iter().find(|entry| entry.name == name)
}

/// Opens a backend by name; `auto` tries each in turn and skips those that say the input is not theirs.
pub fn open(name: &str, options: &BackendOptions) -> Result<Box<dyn Backend>, BackendError> {
    if name == "auto" {
        for entry in BACKENDS {
            match (entry.open)(options) {
                Ok(backend) => return Ok(backend),
                Err(e) if e.kind() == ErrorKind::NotMine || e.kind() == ErrorKind::InvalidArgument => {
                    log::debug!("backend {}: {e}", entry.name)
                }
                Err(e) => return Err(e),
            }
        }
        return Err(BackendError::new(ErrorKind::NotMine, "no compiled-in backend could open this input"));
    }
    let entry = find(name).ok_or_else(|| {
        let known: Vec<&str> = BACKENDS.iter().map(|e| e.name).collect();
        BackendError::new(
            ErrorKind::InvalidArgument,
            format!("unknown backend `{name}`; this build has: {} (and `auto`)", known.join(", ")),
        )
    })?;
    (entry.open)(options)
}
