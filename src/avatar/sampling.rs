//! Controller sets for avatars without landmarks: farthest-point sampling over the vertices that face
//! the source camera and are visible in the source render.

use glam::Vec3;
use vfa_geometry::AvatarMesh;

use super::controllers::{ControllerBinding, ControllerSet};
use super::view::{SourceView, ViewError};

/// A vertex is a candidate when the cosine between its normal and the direction to the camera is at least
/// this: it faces the camera clearly, not at a grazing angle where flow is unreliable.
pub const MIN_FACING_COSINE: f32 = 0.3;

/// Per source vertex: whether its normal is at cos ≥ [`MIN_FACING_COSINE`] to the direction to `eye`.
pub fn facing_camera(avatar: &AvatarMesh, eye: Vec3) -> Vec<bool> {
    let normals = avatar.source.vertex_normals();
    avatar.source.positions.iter().zip(&normals).map(|(&p, n)| n.dot((eye - p).normalize_or_zero()) >= MIN_FACING_COSINE).collect()
}

#[derive(Debug, thiserror::Error)]
pub enum SampleError {
    #[error(transparent)]
    View(#[from] ViewError),
    #[error("asked for {asked} controllers, but only {candidates} vertices face the camera visibly")]
    TooFew { asked: usize, candidates: usize },
}

/// `count` controllers by farthest-point sampling (Euclidean, in the avatar's frame) over the visible,
/// camera-facing vertices of the source view at `size`². The first is the most forward vertex (largest
/// z, the avatar front being +Z); each next one is the candidate farthest from all chosen so far, ties to
/// the lower vertex index, so the result is deterministic. Landmark ids are labels 0..count in sampling
/// order.
pub fn sample_front_controllers(avatar: &AvatarMesh, count: usize, size: u32, note: &str) -> Result<ControllerSet, SampleError> {
    let view = SourceView::new(avatar, size)?;
    let positions = &avatar.source.positions;
    let facing = facing_camera(avatar, view.camera.eye());
    let candidates: Vec<u32> = (0..positions.len())
        .filter(|&v| facing[v] && view.locate(positions[v]).is_ok())
        .map(|v| v as u32)
        .collect();
    if candidates.len() < count || count == 0 {
        return Err(SampleError::TooFew { asked: count, candidates: candidates.len() });
    }
    let first = candidates
        .iter()
        .copied()
        .fold(candidates[0], |best, v| if positions[v as usize].z > positions[best as usize].z { v } else { best });
    let mut chosen = vec![first];
    let mut nearest: Vec<f32> = candidates.iter().map(|&v| positions[v as usize].distance(positions[first as usize])).collect();
    while chosen.len() < count {
        let mut best = 0;
        for i in 1..candidates.len() {
            if nearest[i] > nearest[best] {
                best = i;
            }
        }
        let next = candidates[best];
        chosen.push(next);
        let p: Vec3 = positions[next as usize];
        for (i, &v) in candidates.iter().enumerate() {
            nearest[i] = nearest[i].min(positions[v as usize].distance(p));
        }
    }
    let bindings = chosen.iter().enumerate().map(|(i, &v)| ControllerBinding { landmark: i as u32, vertex: v }).collect();
    Ok(ControllerSet::new(positions.len(), note, bindings))
}
