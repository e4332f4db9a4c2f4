//! The capture backend API of vfad: the Backend trait, captures, images, IMU samples, Azure Kinect
//! calibration and camera models.
//!
//! A backend is opened by name from a registry (the table lives in the daemon, which knows which backends
//! are compiled in), reports its [`DeviceInfo`] and [`Calibration`], and then yields [`Capture`]s until the
//! stream ends:
//!
//! ```no_run
//! # fn demo(mut backend: Box<dyn vfa_backend::Backend>) -> Result<(), vfa_backend::BackendError> {
//! use std::time::Duration;
//! backend.start()?;
//! while let Some(capture) = backend.next_capture(Duration::from_secs(2))? {
//!     if let Some(depth) = &capture.depth {
//!         println!("depth {}x{} at {} ns", depth.width, depth.height, depth.timestamp.device_ns);
//!     }
//! }
//! backend.stop()?;
//! # Ok(()) }
//! ```

mod backend;
pub mod calibration;
mod capture;
mod error;
mod image;
mod imu;
pub mod testing;

pub use backend::{Backend, BackendEntry, BackendOptions, DeviceInfo, StreamInfo, StreamKind, DEFAULT_CAPTURE_TIMEOUT};
pub use calibration::Calibration;
pub use capture::{Capture, Timestamp};
pub use error::{BackendError, ErrorKind};
pub use image::{Image, PixelFormat};
pub use imu::ImuSample;
