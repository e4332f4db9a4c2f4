//! Reader for Azure Kinect k4arecorder `.mkv` recordings (Matroska with COLOR/DEPTH/IR/IMU tracks, K4A_*
//! tags and a `calibration.json` attachment).
//!
//! ```no_run
//! use vfa_replay::mkv::MkvReader;
//! use vfa_replay::RecordingReader;
//! # fn demo() -> Result<(), vfa_backend::BackendError> {
//! let mut reader = MkvReader::open(std::path::Path::new("take.mkv"))?;
//! while let Some(capture) = reader.next_capture()? {
//!     println!("capture at {:?} ns", capture.device_timestamp_ns());
//! }
//! # Ok(()) }
//! ```
//!
//! Layers: [`ebml`] reads elements, `segment` gives the Matroska structure, `block` the blocks and lacing
//! of one Cluster, `k4a` what the tracks and tags mean, `group` rebuilds captures, `reader` ties them
//! together. Every error names the byte offset and what was expected there.

mod block;
pub mod ebml;
mod group;
mod k4a;
mod reader;
mod segment;

#[cfg(test)]
mod tests;

pub use reader::MkvReader;
