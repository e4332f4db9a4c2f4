//! The synthetic actor (backend `synth`): a parametric head built on MediaPipe's canonical face, driven by
//! seeded, speech-like performances and rendered the way an Azure Kinect DK delivers captures (MJPEG colour
//! 1280×720, NFOV depth 640×576 in mm with the device's noise and holes, a plausible factory calibration,
//! 30 fps device timestamps), with the ground truth of every frame: mesh, head pose, expression, landmarks.
//!
//! Coordinate frames (see `frame.rs`): the actor is modelled in its **head frame** (metres, +X the subject's
//! left, +Y up, +Z out of the face — the canonical face model's axes); a [`HeadPose`] places it in the
//! **colour camera frame** of the calibration (OpenCV convention: x right, y down, z forward, metres), which
//! is where the calibration's extrinsics live.

pub mod actor;
pub mod avatars;
pub mod backend;
pub mod canonical;
pub mod entry;
pub mod frame;
pub mod ground_truth;
pub mod identity;
pub mod performance;
pub mod sensor;

pub use backend::{BACKEND_DESCRIPTION, BACKEND_NAME};
pub use entry::open_boxed;
pub use frame::{ActorFrame, Expression, HeadPose, Identity};
