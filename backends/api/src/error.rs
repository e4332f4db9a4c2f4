//! Backend errors, classified by what the caller can do about them.

use std::fmt;

/// What kind of failure happened, which decides whether retrying can help.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The device went away (unplugged, powered off). Reopening later may work.
    Unplugged,
    /// Another process holds the device.
    Busy,
    /// The OS refused access; usually a missing udev rule or group.
    Permission,
    /// Nothing arrived in time.
    Timeout,
    /// The device stalled a transfer; a reset or retry may clear it.
    Stall,
    /// The bytes we received or read are not what the format says they must be.
    BadData,
    /// The device, file or mode is valid but not something this backend supports.
    Unsupported,
    /// The input is not for this backend at all ("not mine"), so `--backend auto` may try the next one.
    NotMine,
    /// A file or device could not be opened or read.
    Io,
    /// The caller asked for something that makes no sense (bad option, wrong state).
    InvalidArgument,
}

impl ErrorKind {
    /// Whether trying again (the same call, or reopening the device) can succeed.
    pub fn retryable(self) -> bool {
        matches!(self, ErrorKind::Unplugged | ErrorKind::Busy | ErrorKind::Timeout | ErrorKind::Stall)
    }

    fn label(self) -> &'static str {
        match self {
            ErrorKind::Unplugged => "device unplugged",
            ErrorKind::Busy => "device busy",
            ErrorKind::Permission => "permission denied",
            ErrorKind::Timeout => "timed out",
            ErrorKind::Stall => "transfer stalled",
            ErrorKind::BadData => "bad data",
            ErrorKind::Unsupported => "unsupported",
            ErrorKind::NotMine => "not handled by this backend",
            ErrorKind::Io => "i/o error",
            ErrorKind::InvalidArgument => "invalid argument",
        }
    }
}

/// An error from a backend: its kind plus a message that names the file or device, the offset or field,
/// and what was expected.
#[derive(Debug)]
pub struct BackendError {
    kind: ErrorKind,
    message: String,
    source: Option<Box<dyn std::error::Error + Send + Sync + 'static>>,
}

impl BackendError {
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> Self {
        BackendError { kind, message: message.into(), source: None }
    }

    pub fn with_source(
        kind: ErrorKind,
        message: impl Into<String>,
        source: impl std::error::Error + Send + Sync + 'static,
    ) -> Self {
        BackendError { kind, message: message.into(), source: Some(Box::new(source)) }
    }

    pub fn bad_data(message: impl Into<String>) -> Self {
        Self::new(ErrorKind::BadData, message)
    }

    pub fn unsupported(message: impl Into<String>) -> Self {
        Self::new(ErrorKind::Unsupported, message)
    }

    pub fn io(message: impl Into<String>, source: std::io::Error) -> Self {
        let kind = match source.kind() {
            std::io::ErrorKind::PermissionDenied => ErrorKind::Permission,
            std::io::ErrorKind::TimedOut => ErrorKind::Timeout,
            _ => ErrorKind::Io,
        };
        Self::with_source(kind, message, source)
    }

    pub fn kind(&self) -> ErrorKind {
        self.kind
    }

    pub fn message(&self) -> &str {
        &self.message
    }

    pub fn retryable(&self) -> bool {
        self.kind.retryable()
    }

    /// Prefixes the message with more context (e.g. the file name), keeping kind and source.
    pub fn context(mut self, context: impl fmt::Display) -> Self {
        self.message = format!("{context}: {}", self.message);
        self
    }
}

impl fmt::Display for BackendError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({})", self.message, self.kind.label())?;
        if let Some(source) = &self.source {
            write!(f, ": {source}")?;
        }
        Ok(())
    }
}

impl std::error::Error for BackendError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.source.as_deref().map(|e| e as &(dyn std::error::Error + 'static))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn retryable_kinds_are_the_transient_ones() {
        assert!(ErrorKind::Timeout.retryable());
        assert!(ErrorKind::Unplugged.retryable());
        assert!(!ErrorKind::BadData.retryable());
        assert!(!ErrorKind::Unsupported.retryable());
    }

    #[test]
    fn context_prefixes_message_and_keeps_kind() {
        let e = BackendError::bad_data("cluster at offset 12: size runs past end of file").context("take.mkv");
        assert_eq!(e.kind(), ErrorKind::BadData);
        assert!(e.to_string().starts_with("take.mkv: cluster at offset 12"));
    }
}
