//! The retarget's output and the publisher's input: the deformed avatar for one frame.

use glam::{Quat, Vec3};

/// Per-frame quality flags: trouble is data, not an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MeshQuality {
    /// The driving face was not found; the mesh holds the last good (or rest) pose.
    pub face_lost: bool,
    /// Controllers whose motion could not be trusted this frame (left the image, jumped).
    pub untracked_controllers: u32,
    pub total_controllers: u32,
}

/// Vertex positions (and normals) of the avatar's source mesh in its own frame and units.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshFrame {
    pub frame_id: u64,
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    /// Global rigid head motion (rotation about the rig's head centre, then translation), identity when
    /// rigid tracking is off.
    pub head_rotation: Quat,
    pub head_translation: Vec3,
    pub capture_timestamp_ns: u64,
    pub publish_timestamp_ns: u64,
    pub quality: MeshQuality,
}
