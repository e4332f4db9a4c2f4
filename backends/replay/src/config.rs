//! Replay settings, checked before anything is opened.

use std::path::PathBuf;

use vfa_backend::{BackendError, BackendOptions, ErrorKind};

use crate::pacing::Speed;

/// What the replay backend plays and how.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayConfig {
    pub input: PathBuf,
    pub speed: Speed,
    /// Start again from the first capture at the end instead of ending the stream.
    pub looping: bool,
}

impl ReplayConfig {
    /// Reads `input`, and the settings `speed` (`realtime` default, `max`, or a factor) and `loop`
    /// (`true`/`false`) from the generic backend options.
    pub fn from_options(options: &BackendOptions) -> Result<ReplayConfig, BackendError> {
        let input = options.input.clone().ok_or_else(|| {
            BackendError::new(ErrorKind::InvalidArgument, "the replay backend needs an input recording (--input FILE)")
        })?;
        let speed = match options.setting("speed") {
            None => Speed::Realtime(1.0),
            Some(text) => Speed::parse(text).ok_or_else(|| {
                BackendError::new(
                    ErrorKind::InvalidArgument,
                    format!("replay speed `{text}`: expected `realtime`, `max` or a factor such as `2x`"),
                )
            })?,
        };
        let looping = match options.setting("loop") {
            None | Some("false") => false,
            Some("true") => true,
            Some(other) => {
                return Err(BackendError::new(
                    ErrorKind::InvalidArgument,
                    format!("replay loop `{other}`: expected `true` or `false`"),
                ))
            }
        };
        Ok(ReplayConfig { input, speed, looping })
    }
}
