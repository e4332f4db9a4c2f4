//! The values passed between the actor model, the performance generator and the sensor simulation.

use std::sync::Arc;

use glam::{Affine3A, Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// Who the actor is: shape and look, fixed for a take. Every field is a plain number so identities can be
/// drawn from a seed and written into the ground truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Identity {
    pub seed: u64,
    /// Overall head scale (1 = the canonical face's adult proportions, ~0.15 m face height).
    pub scale: f32,
    /// Face width / height stretch (1 = canonical).
    pub width: f32,
    /// Jaw width, chin length, nose length / width, eye spacing, lip fullness, brow height: offsets in
    /// [-1, 1] applied as smooth, local deformations of the canonical shape.
    pub jaw_width: f32,
    pub chin_length: f32,
    pub nose_length: f32,
    pub nose_width: f32,
    pub eye_spacing: f32,
    pub lip_fullness: f32,
    pub brow_height: f32,
    /// Linear RGB in [0, 1].
    pub skin_rgb: [f32; 3],
    pub lip_rgb: [f32; 3],
    pub iris_rgb: [f32; 3],
    pub hair_rgb: [f32; 3],
    pub brow_rgb: [f32; 3],
    /// Hairline height on the forehead, 0 (low) … 1 (high / bald).
    pub hairline: f32,
    /// Strength of skin texture detail (pores, freckles), 0 … 1.
    pub skin_detail: f32,
    /// Held-out identities are never used for training (synth-dataset flags them).
    pub held_out: bool,
}

/// What the face does in one frame. 0 = neutral; most fields are in [0, 1], signed ones in [-1, 1].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Expression {
    pub jaw_open: f32,
    pub smile: f32,
    pub pucker: f32,
    pub lip_press: f32,
    pub brow_raise: f32,
    pub brow_furrow: f32,
    /// 1 = closed.
    pub blink_left: f32,
    pub blink_right: f32,
    pub cheek_puff: f32,
    /// Eye rotation, radians: x = yaw (positive towards the subject's left), y = pitch (positive up).
    pub gaze: Vec2,
}

/// Where the head is: head frame → colour camera frame (OpenCV convention, metres).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeadPose {
    pub camera_from_head: Affine3A,
}

/// One posed actor, ready for the sensor simulation, and the ground truth of that frame.
#[derive(Clone, Debug, PartialEq)]
pub struct ActorFrame {
    /// Vertex positions in the head frame, metres. Same count and order every frame of a take.
    pub positions: Vec<Vec3>,
    /// Triangles, counter-clockwise seen from outside. Same every frame.
    pub triangles: Vec<[u32; 3]>,
    /// Texture coordinates per vertex (the sensor samples `texture` with them).
    pub uvs: Vec<Vec2>,
    /// Albedo texture, linear RGB rows top first (`texture_size` × `texture_size`). Shared, not copied, from
    /// frame to frame: it is the identity's, 12 MB at 1024².
    pub texture: Arc<Vec<[f32; 3]>>,
    pub texture_size: u32,
    /// The 478 MediaPipe landmarks in the head frame: vertex i of the canonical face for i < 468, the iris
    /// centre and four iris edge points per eye after (468..473 the subject's right eye, 473..478 the left).
    pub landmarks: Vec<Vec3>,
    pub pose: HeadPose,
    pub expression: Expression,
}

impl ActorFrame {
    /// A point of the head frame in the colour camera frame.
    pub fn to_camera(&self, head: Vec3) -> Vec3 {
        self.pose.camera_from_head.transform_point3(head)
    }
}
