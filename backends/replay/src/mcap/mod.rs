//! vfad's native recording format: MCAP with one channel per stream (`/color`, `/depth`, `/ir`, `/imu`),
//! each message one captured image (or IMU sample) exactly as the backend produced it, grouped into
//! captures by the message `sequence`; device facts as metadata, calibration as JSON attachments.
//! The byte-level description is docs/recording-format.md.
//!
//! ```no_run
//! # fn demo(capture: &vfa_backend::Capture, info: &vfa_backend::DeviceInfo, cal: &vfa_backend::Calibration)
//! # -> Result<(), vfa_backend::BackendError> {
//! use std::path::Path;
//! use vfa_replay::mcap::{McapReader, McapWriter};
//! use vfa_replay::RecordingReader;
//!
//! let mut writer = McapWriter::create(Path::new("take.mcap"), info, cal)?;
//! writer.write_capture(capture)?;
//! let summary = writer.finish()?;
//! println!("{} captures, {} bytes", summary.captures, summary.bytes);
//!
//! let mut reader = McapReader::open(Path::new("take.mcap"))?;
//! while let Some(capture) = reader.next_capture()? {
//!     println!("{:?}", capture.device_timestamp_ns());
//! }
//! # Ok(()) }
//! ```

mod reader;
mod records;
pub mod schema;
mod writer;

#[cfg(test)]
mod tests;

pub use reader::McapReader;
pub use writer::{McapWriter, RecordingSummary, CHUNK_TARGET_BYTES, DEFAULT_ZSTD_LEVEL};

use vfa_backend::{Capture, Image, ImuSample};

/// Whether two captures hold the same bytes: like `==`, but floats are compared by their bits, so a
/// NaN temperature (k4arecorder files store none) equals itself.
pub fn captures_identical(a: &Capture, b: &Capture) -> bool {
    fn images(a: &Option<Image>, b: &Option<Image>) -> bool {
        a == b
    }
    fn imu(a: &ImuSample, b: &ImuSample) -> bool {
        let bits = |s: &ImuSample| {
            (
                s.temperature_c.to_bits(),
                s.accel_m_per_s2.map(f32::to_bits),
                s.gyro_rad_per_s.map(f32::to_bits),
                s.accel_timestamp_ns,
                s.gyro_timestamp_ns,
            )
        };
        bits(a) == bits(b)
    }
    images(&a.color, &b.color)
        && images(&a.depth, &b.depth)
        && images(&a.ir, &b.ir)
        && a.imu.len() == b.imu.len()
        && a.imu.iter().zip(&b.imu).all(|(x, y)| imu(x, y))
}
