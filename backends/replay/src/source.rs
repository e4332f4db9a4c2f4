//! What a recording reader gives the replay backend: device facts, calibration, and captures in order.

use vfa_backend::{BackendError, Calibration, Capture, DeviceInfo};

/// A recording opened for reading. The replay backend wraps one of these with pacing and looping.
///
/// Readers return `Ok(None)` at the clean end of a recording and an error of kind `BadData` (naming the
/// file and byte offset) when the bytes are wrong; they never panic.
pub trait RecordingReader: Send {
    fn info(&self) -> &DeviceInfo;
    fn calibration(&self) -> &Calibration;
    /// Number of captures, where the reader knows it without reading the whole file.
    fn capture_count(&self) -> Option<u64>;
    /// The next capture in device-timestamp order.
    fn next_capture(&mut self) -> Result<Option<Capture>, BackendError>;
    /// Goes back to the first capture (for `--loop`).
    fn rewind(&mut self) -> Result<(), BackendError>;
}
