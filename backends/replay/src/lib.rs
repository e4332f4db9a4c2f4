//! Replay backend of vfad: plays native MCAP recordings and Azure Kinect k4arecorder .mkv files, and
//! writes MCAP recordings.
//!
//! [`open_recording`] sniffs the container from its first bytes; [`ReplayBackend`] wraps the reader with
//! pacing (`speed=realtime|max|<factor>`) and looping (`loop=true`) behind the `Backend` trait.

mod backend;
mod config;
mod file_bytes;
pub mod mcap;
pub mod mkv;
mod pacing;
mod source;

pub use backend::{open_recording, RecordingFormat, ReplayBackend};
pub use mcap::McapReader;
pub use mkv::MkvReader;
pub use config::ReplayConfig;
pub use pacing::{Pacer, Speed};
pub use source::RecordingReader;
