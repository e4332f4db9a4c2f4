//! The `Backend` trait every capture source implements, and what it reports about itself.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::calibration::Calibration;
use crate::capture::Capture;
use crate::error::BackendError;
use crate::image::PixelFormat;

/// Which stream of a device.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StreamKind {
    Color,
    Depth,
    Ir,
    Imu,
}

impl StreamKind {
    pub fn name(self) -> &'static str {
        match self {
            StreamKind::Color => "color",
            StreamKind::Depth => "depth",
            StreamKind::Ir => "ir",
            StreamKind::Imu => "imu",
        }
    }
}

/// One stream a device delivers: its format, size and nominal rate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StreamInfo {
    pub kind: StreamKind,
    /// `None` for IMU.
    pub format: Option<PixelFormat>,
    pub width: u32,
    pub height: u32,
    /// Nominal frames (or IMU packets) per second; 0 where unknown.
    pub fps: f64,
}

/// What a backend knows about the device (or recording) it opened.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DeviceInfo {
    /// The registry name of the backend that opened it (`replay`, `k4a`, …).
    pub backend: String,
    /// A human name: product name, or the recording's file name.
    pub name: String,
    pub serial: String,
    /// Firmware versions by component (`color`, `depth`, …).
    pub firmware: BTreeMap<String, String>,
    pub streams: Vec<StreamInfo>,
    /// Anything else worth showing (`depth_mode`, `wired_sync_mode`, recording tags, …).
    pub properties: BTreeMap<String, String>,
}

impl DeviceInfo {
    pub fn stream(&self, kind: StreamKind) -> Option<&StreamInfo> {
        self.streams.iter().find(|s| s.kind == kind)
    }
}

/// A capture source: a camera, a recording, a synthetic actor.
///
/// Lifecycle: open (through the registry) → `start` → `next_capture` until it returns `Ok(None)` (end of a
/// recording) or an error → `stop`. Errors carry an [`crate::ErrorKind`] that says whether a retry can help.
/// A backend never panics on bad bytes.
pub trait Backend: Send {
    fn info(&self) -> &DeviceInfo;
    fn calibration(&self) -> &Calibration;
    /// Starts streaming. Calling it twice is an error of kind `InvalidArgument`.
    fn start(&mut self) -> Result<(), BackendError>;
    /// The next capture, waiting at most `timeout`; `Ok(None)` when a finite source has ended.
    fn next_capture(&mut self, timeout: Duration) -> Result<Option<Capture>, BackendError>;
    /// Stops streaming; safe to call when not started.
    fn stop(&mut self) -> Result<(), BackendError>;
}

/// Options every backend understands; each backend ignores what does not apply to it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BackendOptions {
    /// A recording to play (replay) or a device path (v4l).
    pub input: Option<PathBuf>,
    /// A device serial number to pick one of several cameras.
    pub serial: Option<String>,
    /// Free-form `key=value` settings for the backend (pacing, seeds, modes).
    pub settings: BTreeMap<String, String>,
}

impl BackendOptions {
    pub fn setting(&self, key: &str) -> Option<&str> {
        self.settings.get(key).map(String::as_str)
    }
}

/// One row of the backend registry: a name, a one-line description and how to open it.
#[derive(Clone, Copy)]
pub struct BackendEntry {
    pub name: &'static str,
    pub description: &'static str,
    pub open: fn(&BackendOptions) -> Result<Box<dyn Backend>, BackendError>,
}

impl std::fmt::Debug for BackendEntry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BackendEntry").field("name", &self.name).finish()
    }
}

/// Waits no longer than this for a capture when the caller has no opinion.
pub const DEFAULT_CAPTURE_TIMEOUT: Duration = Duration::from_secs(2);
